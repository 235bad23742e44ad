"""Single-axis excursions against a closed form (the heave of a symmetric platform) and against the NumPy
model at and just beyond each boundary: the named constraint is the one that fails there."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import stewart as st
from stewart.certify.excursions import BISECT_TOL, excursions
from stewart.certify.workspace import _fitted_norm
from stewart.cli import app
from stewart.errors import ValidationError
from stewart.platform.toml_file import platform_from_spec

ROOT = Path(__file__).resolve().parents[1]
SIMULATOR = platform_from_spec(str(ROOT / "scenarios" / "platforms" / "simulator.toml"))


def _pose(e, s):
    q = np.zeros(6)
    q[e.axis] = e.direction * s
    return q


def _fails(platform, q, payload=0.0, limit=None, max_cond=1e6):
    """What fails at q by the NumPy model: 'stroke', 'singularity', 'force', or None; and the legs
    (1-based) at fault."""
    limit = platform.force_limit if limit is None else limit
    L = st.leg_lengths(platform, q)
    lo, hi = platform.stroke
    if np.any((L < lo) | (L > hi)):
        return "stroke", set(np.flatnonzero((L < lo) | (L > hi)) + 1)
    J = st.jacobian(platform, q)
    if not np.linalg.cond(J) < max_cond:
        return "singularity", set()
    tau = np.linalg.solve(J.T, st.gravity(platform.with_masses(m_top=platform.top.mass + payload), q))
    if np.max(np.abs(tau)) > limit:
        return "force", set(np.flatnonzero(np.abs(tau) > limit) + 1)
    return None


def _named(e, found) -> bool:
    """The excursion names the constraint that fails beyond it, and one of the legs at fault."""
    return found is not None and found[0] == e.limited_by and (e.leg in found[1] if e.leg else not found[1])


def test_the_heave_of_a_symmetric_platform_meets_its_closed_form():
    """At home every leg has the same length L0 and horizontal reach r, r^2 = L0^2 - h^2; a pure heave keeps
    r, so the stroke [L_min, L_max] ends it at Z = sqrt(L^2 - r^2) - h."""
    L0 = st.leg_lengths(SIMULATOR, np.zeros(6))
    assert np.ptp(L0) < 1e-12
    h = SIMULATOR.home_height
    r2 = L0[0] ** 2 - h**2
    lo, hi = SIMULATOR.stroke
    ex = {(e.axis, e.direction): e for e in excursions(SIMULATOR)}
    down, up = ex[(2, -1)], ex[(2, 1)]
    assert down.limited_by == up.limited_by == "stroke"
    assert down.extent == pytest.approx(h - np.sqrt(lo**2 - r2), abs=2 * BISECT_TOL * down.search_limit)
    assert up.extent == pytest.approx(np.sqrt(hi**2 - r2) - h, abs=2 * BISECT_TOL * up.search_limit)


@pytest.mark.parametrize(("payload", "limit"), [(0.0, None), (1000.0, 5000.0)])
def test_each_boundary_holds_inside_and_fails_just_beyond_by_the_named_constraint(payload, limit):
    table = excursions(SIMULATOR, payload=payload, force_limit=limit)
    assert len(table) == 12 and {(e.axis, e.direction) for e in table} == {(j, d) for j in range(6) for d in (-1, 1)}
    reasons = set()
    for e in table:
        assert 0 < e.extent < e.search_limit
        assert _fails(SIMULATOR, _pose(e, e.extent), payload, limit) is None
        beyond = _fails(SIMULATOR, _pose(e, e.extent + 4 * BISECT_TOL * e.search_limit), payload, limit)
        assert _named(e, beyond), (e, beyond)
        reasons.add(e.limited_by)
    assert reasons == ({"stroke"} if limit is None else {"stroke", "force"})  # the light load never hits the force


def test_nothing_in_the_way_is_reported_as_the_search_limit():
    free = replace(SIMULATOR, stroke=None)
    up = next(e for e in excursions(free, force_limit=1e12) if (e.axis, e.direction) == (2, 1))
    assert up.limited_by == "search limit" and up.extent == up.search_limit and up.leg is None
    down = next(e for e in excursions(free, force_limit=1e12) if (e.axis, e.direction) == (2, -1))
    # the top passes through the base's plane, where every leg is horizontal: no sample lands close enough
    # for cond_2(J) to pass 1e6, but det J changes sign there
    assert down.limited_by == "singularity" and down.leg is None
    assert SIMULATOR.home_height - 1e-5 < down.extent <= SIMULATOR.home_height  # cond_2(J) passes 1e6 just before


def test_from_another_pose():
    start = np.array([0.1, 0.0, -0.1, 0.0, 0.05, 0.0])
    for e in excursions(SIMULATOR, start):
        q = start.copy()
        q[e.axis] += e.direction * e.extent
        assert _fails(SIMULATOR, q) is None
        q[e.axis] += e.direction * 4 * BISECT_TOL * e.search_limit
        assert _named(e, _fails(SIMULATOR, q))


@pytest.mark.parametrize(("kw", "field", "words"), [
    ({"start": [0.0] * 5}, "start", "6 finite numbers"),
    ({"start": [0.0, 0.0, 0.6, 0.0, 0.0, 0.0]}, "start", "a reachable pose (there stroke fails, leg 1)"),
    ({"start": [0.0, 0.0, 0.0, np.pi / 2, 0.0, 0.0]}, "start", "beta away from"),
    ({"max_cond": 1.0}, "max_cond", "a finite number > 1"),
    ({"payload": -1.0}, "payload", "a mass >= 0"),
])
def test_bad_arguments_are_named(kw, field, words):
    with pytest.raises(ValidationError) as err:
        excursions(SIMULATOR, **kw)
    assert err.value.field == field and words in str(err.value)


def test_the_command_prints_the_table_in_degrees_and_writes_nothing_without_out(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = CliRunner().invoke(app, ["workspace", str(ROOT / "scenarios" / "platforms" / "simulator.toml")])
    assert res.exit_code == 0, res.output
    roll = next(e for e in excursions(SIMULATOR) if (e.axis, e.direction) == (3, 1))
    assert f"{np.degrees(roll.extent):.4g} deg" in res.output and "heave" in res.output and "leg 3 stroke" in res.output
    assert list(tmp_path.iterdir()) == []
    bad = CliRunner().invoke(app, ["workspace", str(ROOT / "scenarios" / "platforms" / "simulator.toml"),
                                   "--from", "0,0,0.6,0,0,0"])
    assert bad.exit_code == 2 and "--from" in bad.output and "reachable pose" in bad.output


def test_the_colour_scale_is_fitted_to_the_data():
    narrow = np.array([[1.7, 2.4], [3.5, np.inf]])
    norm = _fitted_norm(np.where(np.isfinite(narrow), narrow, np.nan))
    assert type(norm).__name__ == "Normalize" and (norm.vmin, norm.vmax) == (1.7, 3.5)
    wide = _fitted_norm(np.array([1.2, 50.0, 3e4]))
    assert type(wide).__name__ == "LogNorm" and (wide.vmin, wide.vmax) == (1.2, 3e4)


def test_the_docs_table_is_the_shipped_platforms():
    """docs/workspace.md quotes the table for `simulator`: each of its numbers as the function gives it."""
    text = (ROOT / "docs" / "workspace.md").read_text()
    rows = [line for line in text.splitlines() if line.startswith("| ") and "(" in line.split("|")[1]]
    assert len(rows) == 6
    by = {(e.axis, e.direction): e for e in excursions(SIMULATOR)}
    for j, row in enumerate(rows):
        cells = [c.strip() for c in row.strip("|").split("|")]
        for d, value, why in ((-1, cells[1], cells[2]), (1, cells[3], cells[4])):
            e = by[(j, d)]
            shown = f"{e.extent:.4g} m" if j < 3 else f"{np.degrees(e.extent):.4g} deg"
            assert (value, why) == (shown, f"leg {e.leg} {e.limited_by}"), row
