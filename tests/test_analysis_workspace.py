"""Workspace maps against the model's own functions at the grid's poses, and `stewart workspace`."""

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import stewart as st
from stewart.certify.workspace import workspace_figure, workspace_slice
from stewart.cli import app
from stewart.errors import ValidationError

PLATFORM = st.presets.mathworks(stroke=(2.4, 4.6))


@pytest.fixture(scope="module")
def tilted():
    return workspace_slice(PLATFORM, z=0.0, tilt=(0.5, 0.5, 1.2), x_range=(-2, 2), y_range=(-2, 2), n=41)


def _q(sl, i, j):
    return np.array([sl.x[i], sl.y[j], sl.z, *sl.tilt])


def test_maps_equal_the_model_at_the_grid_poses(tilted):
    rng = np.random.default_rng(0)
    for i, j in rng.integers(0, 41, (12, 2)):
        q = _q(tilted, i, j)
        J = st.jacobian(PLATFORM, q)
        assert tilted.cond[j, i] == pytest.approx(np.linalg.cond(J), rel=1e-9)
        assert tilted.det_sign[j, i] == np.sign(np.linalg.det(J))
        tau = np.linalg.solve(J.T, st.gravity(PLATFORM, q))
        assert tilted.holding[j, i] == pytest.approx(np.max(np.abs(tau)), rel=1e-9)
        L = st.leg_lengths(PLATFORM, q)
        assert tilted.legs_ok[j, i] == bool(np.all((L >= 2.4) & (L <= 4.6)))
        assert tilted.reachable[j, i] == (tilted.legs_ok[j, i] and tilted.cond[j, i] < 1e6
                                          and tilted.holding[j, i] <= PLATFORM.force_limit)


def test_the_singular_locus_lies_where_cond_blows_up(tilted):
    flips = np.flatnonzero(np.diff(tilted.det_sign, axis=1) != 0)
    assert flips.size > 10  # det J changes sign across this slice
    rows, cols = np.nonzero(np.diff(tilted.det_sign, axis=1) != 0)
    near = np.maximum(tilted.cond[rows, cols], tilted.cond[rows, cols + 1])
    assert np.median(near) > 20 * np.median(tilted.cond)  # the locus is where J is nearly singular


def test_a_payload_adds_its_weight_to_the_holding_force():
    base = workspace_slice(PLATFORM, n=5, x_range=(-0.5, 0.5), y_range=(-0.5, 0.5))
    heavy = workspace_slice(PLATFORM, n=5, payload=1000.0, x_range=(-0.5, 0.5), y_range=(-0.5, 0.5))
    q = _q(base, 2, 2)  # home: G changes by the payload's weight along Z
    J = st.jacobian(PLATFORM, q)
    extra = np.linalg.solve(J.T, np.array([0, 0, 1000.0 * 9.81, 0, 0, 0]))
    tau0 = np.linalg.solve(J.T, st.gravity(PLATFORM, q))
    assert heavy.holding[2, 2] == pytest.approx(np.max(np.abs(tau0 + extra)), rel=1e-9)
    assert heavy.holding[2, 2] > base.holding[2, 2]


def test_bad_arguments_are_named():
    for kw, field in (({"n": 1}, "n"), ({"tilt": (0, 0)}, "tilt"), ({"tilt": (np.pi / 2, 0, 0)}, "tilt"),
                      ({"x_range": (1, -1)}, "x_range"), ({"payload": -1.0}, "payload")):
        with pytest.raises(ValidationError) as err:
            workspace_slice(PLATFORM, **kw)
        assert err.value.field == field


@pytest.mark.slow
def test_the_figure_is_byte_stable(tmp_path, tilted):
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    workspace_figure([tilted], a, "t")
    workspace_figure([tilted], b, "t")
    assert a.read_bytes() == b.read_bytes() and a.stat().st_size > 10_000


@pytest.mark.slow
def test_the_command_writes_a_new_file_only(tmp_path):
    """In this process (CliRunner): the output and the refusals are tested, not the process. Slow: the
    first figure costs seconds (matplotlib)."""
    out = tmp_path / "ws.png"
    args = ["workspace", "mathworks", "--out", str(out), "--n", "21", "--z", "0", "--z", "0.5", "--tilt", "0,0,0",
            "--stroke", "2.4", "4.6"]
    runner = CliRunner()
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    assert out.stat().st_size > 10_000 and res.output.count(": reachable ") == 2  # one line per slice
    before = out.read_bytes()
    again = runner.invoke(app, args)
    assert again.exit_code == 2 and "--force" in again.output and out.read_bytes() == before
    bad = runner.invoke(app, args[:3] + [str(tmp_path / "x.png"), "--tilt", "1,2"])
    assert bad.exit_code == 2 and "--tilt" in bad.output and not (tmp_path / "x.png").exists()


@pytest.mark.slow
def test_the_certified_map_bounds_the_law_everywhere_in_each_cell():
    from stewart.analysis import force_bound
    from stewart.certify.workspace import certified_force_map
    from stewart.simulation import build_controller
    sc = st.load_scenario(Path(__file__).parents[1] / "scenarios" / "paper.toml")
    gains = build_controller(sc.controller("TCAC")).bound_gains(sc.model)
    cm = certified_force_map(sc.model, gains, "TCAC", x_range=(-1.0, 1.0), y_range=(-1.0, 1.0), cells=2)
    assert cm.upper.shape == (2, 2) and np.all(np.isfinite(cm.upper))
    rng = np.random.default_rng(1)
    for j in range(2):
        for i in range(2):
            pts = rng.uniform([cm.x_edges[i], cm.y_edges[j]], [cm.x_edges[i + 1], cm.y_edges[j + 1]], (40, 2))
            sampled = max(np.max(force_bound(sc.model, [x, y, 0, 0, 0, 0], gains).rowwise) for x, y in pts)
            assert sampled <= cm.upper[j, i] <= 1.25 * sampled  # proven above every sample, within the gap
    assert cm.certified_fraction == float(np.mean(cm.upper <= sc.model.force_limit))
