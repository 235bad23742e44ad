"""The sensitivity of C1 to the gains: the grid, the verdict at each point, its figure and section."""

from collections import Counter
from dataclasses import fields, replace

import numpy as np
import pytest

from stewart.errors import ValidationError
from stewart.reproduce import figures as F
from stewart.reproduce import sensitivity as S
from stewart.reproduce import verdicts as V
from stewart.reproduce.document import to_html, to_markdown
from stewart.reproduce.evidence import run_numbers
from stewart.reproduce.pool import run_jobs
from stewart.reproduce.runs import SCENARIO_DIR
from stewart.reproduce.sensitivity import sensitivity_section
from stewart.simulation import ControllerSpec, load_scenario, simulate

#: A reduced grid around the paper's gains (Gamma = 5, epsilon = 500, scale 1), and a short run.
SMALL = S.Grid(gamma=(0.5, 5.0), epsilon=(500.0,), lp_scale=(1.0, 2.0))
SHORT = 1.5  # [s]: TCAC and AC settle to 1e-2 within it at the paper's gains


@pytest.fixture(scope="module")
def calm():
    return load_scenario(SCENARIO_DIR / "paper.toml").without_disturbances()


@pytest.fixture(scope="module")
def small(calm, tmp_path_factory):
    """The reduced grid on a shortened `paper`, run through the reproduction's pool."""
    short = replace(calm, duration=SHORT)
    runs = tmp_path_factory.mktemp("sens") / "runs"
    run_jobs(S.grid_jobs(S.grid_points(short, SMALL)), runs)
    return short, runs, S.sensitivity_numbers(runs, short, SMALL)


def _same(a, b) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(a, b)
    return a == b


def _expected_c1(scenario) -> dict:
    """C1 at a grid point, independently: full tables simulated here, settling by run_numbers."""
    res = {name: simulate(scenario, name) for name in ("TCAC", "AC")}
    settle = {k: run_numbers(r.table, scenario.force_limit, r.status)["settling"] for k, r in res.items()}
    return {"settling": settle,
            "verdict": V.verdict_c1(settle["TCAC"], settle["AC"], all(r.status == "completed" for r in res.values()))}


# -- the grid ---------------------------------------------------------------------------------------

def test_every_grid_point_differs_from_paper_only_in_the_three_gains(calm):
    points = S.grid_points(calm)
    assert len(points) == S.DEFAULT_GRID.size == 27
    assert len({p.key for p in points}) == 27
    assert {(p.gamma, p.epsilon, p.lp_scale) for p in points} == {
        (g, e, s) for g in (0.5, 5.0, 50.0) for e in (0.1, 10.0, 500.0) for s in (0.5, 1.0, 2.0)}
    for p in points:
        sc = p.scenario
        for f in fields(sc):
            if f.name != "controllers":
                assert _same(getattr(sc, f.name), getattr(calm, f.name)), (p.key, f.name)
        assert sc.disturbances == () and sc.engine == "analytic"
        assert [c.name for c in sc.controllers] == ["TCAC", "AC"]
        for spec in sc.controllers:
            own = calm.controller(spec.name)
            assert spec.type == own.type and set(spec.params) == set(own.params)
            scaled = S.SCALED_GAINS[spec.type]
            for k, v in spec.params.items():
                if k == "Gamma":
                    assert v == p.gamma
                elif k == "epsilon":
                    assert v == p.epsilon
                elif k in scaled:
                    assert v == pytest.approx(p.lp_scale * own.params[k], rel=1e-15)
                else:
                    assert v == own.params[k], (p.key, spec.name, k)


def test_the_paper_point_is_in_the_grid_with_the_scenario_own_gains(calm):
    key = S.own_point(calm)
    assert key == "Gamma5_eps500_LP1"
    (point,) = [p for p in S.grid_points(calm) if p.key == key]
    assert [c.params for c in point.scenario.controllers] == [calm.controller(n).params for n in ("TCAC", "AC")]
    # off the grid, or Gamma per axis: no point is the scenario's own
    assert S.own_point(calm, S.Grid(gamma=(1.0, 2.0))) is None
    tcac = calm.controller("TCAC")
    per_axis = replace(calm, controllers=(replace(tcac, params={**tcac.params, "Gamma": [5.0, 5.0, 5.0]}),
                                          calm.controller("AC")))
    assert S.own_point(per_axis) is None


def test_other_controllers_are_left_out_of_the_grid(calm):
    with_pd = replace(calm, controllers=calm.controllers + (ControllerSpec("PD", "pd", {"KP": 2e5, "KD": 5e4}),))
    jobs = S.grid_jobs(S.grid_points(with_pd, SMALL))
    assert len(jobs) == 2 * SMALL.size and {j.controller for j in jobs} == {"TCAC", "AC"}
    assert all(j.columns == S.COLUMNS and j.folder.startswith("sensitivity/") for j in jobs)


@pytest.mark.parametrize("axes", [{"gamma": ()}, {"epsilon": (10.0, -1.0)}, {"lp_scale": (1.0, 1.0)},
                                  {"gamma": (float("nan"),)}, {"epsilon": "many"}])
def test_a_bad_grid_axis_is_refused_naming_it(axes):
    with pytest.raises(ValidationError) as err:
        S.Grid(**axes)
    assert err.value.field == f"sensitivity.{next(iter(axes))}"


# -- the verdicts, the figure and the section ---------------------------------------------------------

def test_each_point_verdict_is_verdict_c1_on_its_runs(small):
    short, runs, numbers = small
    assert numbers["total"] == len(numbers["points"]) == SMALL.size
    points = {p.key: p for p in S.grid_points(short, SMALL)}
    for row in numbers["points"]:
        assert (runs / "sensitivity" / row["key"] / "TCAC.csv").exists()
        expected = _expected_c1(points[row["key"]].scenario)
        assert row["settling"] == expected["settling"], row["key"]
        assert row["verdict"] == expected["verdict"]["verdict"] and row["why"] == expected["verdict"]["why"]
        assert row["own"] == (row["key"] == "Gamma5_eps500_LP1")
    assert numbers["counts"] == {v: sum(r["verdict"] == v for r in numbers["points"]) for v in S.VERDICTS}
    assert sum(numbers["counts"].values()) == numbers["total"]
    assert numbers["counts"][V.HOLDS] + numbers["counts"][V.FAILS] >= 1  # something was decided
    assert numbers["scaled_gains"] == {"TCAC": {"LP1": 5e4, "LP2": 5e4}, "AC": {"LP": 1e5}}


def test_the_figure_is_written_and_the_same_numbers_give_the_same_bytes(small, tmp_path):
    _, _, numbers = small
    names = []
    for sub in ("a", "b"):
        (tmp_path / sub).mkdir()
        names.append(F.fig_sensitivity(numbers, tmp_path / sub / "fig_sensitivity", "C1 across the grid"))
    assert names[0] == names[1] == ["fig_sensitivity.png", "fig_sensitivity.svg"]
    for name in names[0]:
        data = (tmp_path / "a" / name).read_bytes()
        assert len(data) > 10_000 and data == (tmp_path / "b" / name).read_bytes()


def test_the_section_states_the_counts_of_the_numbers(small, tmp_path):
    _, _, numbers = small
    F.fig_sensitivity(numbers, tmp_path / "fig_sensitivity", "C1 across the grid")
    blocks = sensitivity_section(numbers, "fig_sensitivity.png")
    md, html = to_markdown(blocks), to_html(blocks, tmp_path, "t")
    c = Counter(r["verdict"] for r in numbers["points"])
    sentence = (f"C1 holds at {c[V.HOLDS]} of the {len(numbers['points'])} grid points, fails at {c[V.FAILS]} "
                f"and undecided at {c[V.UNDECIDED]}")
    assert md.startswith("## Sensitivity of C1 to the gains") and sentence in md and sentence in html
    own = next(r for r in numbers["points"] if r["own"])
    assert f"LP scale 1) it {own['verdict']}." in md
    assert "![" in md and "fig_sensitivity.png" in md and html.count("<img ") == 1
    table = [line for line in md.splitlines() if line.startswith("| ") and not line.startswith("| ---")]
    assert len(table) == 1 + len(numbers["points"])  # the header and one row per point


@pytest.mark.slow
def test_the_full_grid_on_paper_against_verdict_c1(calm, tmp_path):
    """All 27 points at the scenario's own duration, run through the pool, each verdict checked
    against an independent in-process run; the scenario's own point gives `paper`'s C1."""
    runs = tmp_path / "runs"
    run_jobs(S.grid_jobs(S.grid_points(calm)), runs)
    numbers = S.sensitivity_numbers(runs, calm)
    points = {p.key: p for p in S.grid_points(calm)}
    assert numbers["total"] == 27 and numbers["duration"] == calm.duration
    for row in numbers["points"]:
        expected = _expected_c1(points[row["key"]].scenario)
        assert row["settling"] == expected["settling"] and row["verdict"] == expected["verdict"]["verdict"], row["key"]
    own = next(r for r in numbers["points"] if r["own"])
    assert own["verdict"] == _expected_c1(calm)["verdict"]["verdict"]
