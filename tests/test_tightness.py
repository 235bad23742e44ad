"""The Monte Carlo of a certificate's tightness (stewart.campaign.tightness): the draws are seeded and inside the
certificate's assumptions, each run's maxima are its table's, the ratios are the bound over those maxima, a run
outside its certificate is flagged loudly, the same inputs give the same bytes, and bad arguments are refused by
name. Runs of 0.05 s (100 periods) keep the file cheap; the one real envelope (8 s of proofs) is marked slow."""

import json
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from stewart.campaign import tightness as T
from stewart.certify.envelope import Envelope, Link
from stewart.errors import ValidationError
from stewart.simulation import AXES, load_scenario, simulate
from stewart.simulation.scenario import MAX_SEED

ROOT = Path(__file__).parents[1]
CERTIFIED = ROOT / "scenarios" / "certified.toml"
#: A payload range about certified.toml's plant (m_top 1216.9 kg +- 10 %).
RANGE = (1095.2, 1338.6)
NOISE_Q, NOISE_QDOT = 1e-4, 1e-3


@pytest.fixture(scope="module")
def scenario():
    """certified.toml cut to 0.05 s, with a payload range and bounded (uniform) sensor noise; its impulse at 4 s
    lies past the end, so every draw's shift brings it into the run."""
    sc = load_scenario(CERTIFIED)
    return replace(sc, duration=0.05, m_top_range=RANGE, noise_q=NOISE_Q, noise_qdot=NOISE_QDOT, noise_distribution="uniform")


def _envelope(sc, name="AC", force=1.3e5, radius=0.06, **kw) -> Envelope:
    """An envelope with the given bounds (its chain's numbers are not what these tests are about: the Monte Carlo
    reads the loop it covers, the force bound per leg and the tube)."""
    lo, hi = sc.qd - 0.1, sc.qd + 0.1
    kw = {"continuous_certified": True, **kw}
    return Envelope(
        name,
        kw.pop("certified", False),
        (Link("sampled-data tube over [0, duration]", False, 1.0, "fails"),),
        (lo, hi),
        np.broadcast_to(np.asarray(radius, float), (6,)).copy(),
        np.full(6, 1.0),
        100.0,
        200.0,
        1500.0,
        200.0,
        1.0,
        SimpleNamespace(upper=np.broadcast_to(np.asarray(force, float), (6,)).copy()),
        float(sc.force_limit),
        np.asarray(sc.qd, float),
        control_period=float(sc.control_period),
        duration=float(sc.duration),
        **kw,
    )


@pytest.fixture(scope="module")
def measured(scenario):
    """Three draws of AC on both plants against a loose envelope."""
    return T.measure_tightness(scenario, "AC", _envelope(scenario), runs=3, seed=7, workers=1)


def _recomputed(scenario, draw, engine):
    """The run of ``draw`` simulated again, and its maxima taken from its table here."""
    res = simulate(T.drawn_scenario(scenario, draw, engine), "AC")
    assert res.meta["engine"] == engine
    table = res.table
    force = np.max(np.abs(np.column_stack([table[f"tau_cmd_{i}"] for i in range(1, 7)])), axis=0)
    error = np.max(np.abs(np.column_stack([table[f"e_{a}"] for a in AXES])), axis=0)
    return force, error


# -- the draws ---------------------------------------------------------------------------------------


def test_draws_are_seeded_reproducible_and_inside_the_certificates_assumptions(scenario):
    draws = T.draw_runs(scenario, 64, seed=11)
    assert draws == T.draw_runs(scenario, 64, seed=11)
    assert draws != T.draw_runs(scenario, 64, seed=12)
    m = np.array([d.m_top for d in draws])
    assert np.all((m >= RANGE[0]) & (m <= RANGE[1]))
    assert m.min() < RANGE[0] + 0.2 * np.diff(RANGE)[0] and m.max() > RANGE[1] - 0.2 * np.diff(RANGE)[0]  # spread
    a, b = T.shift_range(scenario)
    assert (a, b) == (-4.0, pytest.approx(0.05 - 4.01))
    seeds = {d.noise_seed for d in draws}
    assert len(seeds) == 64 and all(0 <= s <= MAX_SEED for s in seeds)
    for d in draws[:8]:
        sc = T.drawn_scenario(scenario, d, "analytic")
        assert sc.plant.top.mass == d.m_top and sc.model.top.mass == scenario.model.top.mass  # the plant's payload
        assert a <= d.shift <= b
        (w,) = sc.disturbances
        assert 0.0 <= w.start and w.stop <= scenario.duration + 1e-12
        assert w.stop - w.start == pytest.approx(0.01, rel=1e-9)  # the window's length and force kept
        np.testing.assert_array_equal(w.force, scenario.disturbances[0].force)
        assert sc.seed == d.noise_seed
        noise = sc.sensor.for_loop(scenario.n_steps + 1, scenario.control_period).noise  # what the run adds
        assert np.all(np.abs(noise[:, :6]) <= NOISE_Q) and np.all(np.abs(noise[:, 6:]) <= NOISE_QDOT)
    assert T.drawn_scenario(scenario, draws[0], "mujoco").engine == "mujoco"
    fixed = replace(scenario, m_top_range=None)  # no range: the scenario's own payload
    assert {d.m_top for d in T.draw_runs(fixed, 8, seed=11)} == {scenario.plant.top.mass}


# -- the runs and the ratios -------------------------------------------------------------------------


def test_each_runs_maxima_equal_those_recomputed_from_its_table(scenario, measured):
    assert [(r.index, r.engine) for r in measured.runs] == [(i, e) for i in range(3) for e in T.ENGINES]
    for run in measured.runs:
        force, error = _recomputed(scenario, measured.draws[run.index], run.engine)
        np.testing.assert_array_equal(run.force, force)
        np.testing.assert_array_equal(run.error, error)
        assert run.status == "completed" and run.finite and run.outside == ()
        # the figure's traces: each bucket's largest value, so their maximum is the run's
        assert np.nanmax(run.trace_force) == np.max(force)
        np.testing.assert_array_equal(np.nanmax(run.trace_error, axis=0), error)


def test_the_ratios_of_a_known_case_computed_two_ways(scenario, measured):
    env = _envelope(scenario)
    for engine in T.ENGINES:
        peaks = [_recomputed(scenario, d, engine) for d in measured.draws]
        force_seen = max(float(np.max(f)) for f, _ in peaks)
        error_seen = np.max([e for _, e in peaks], axis=0)
        p = measured.plant(engine)
        assert p.force_seen == force_seen
        assert p.force_ratio == pytest.approx(np.max(env.force.upper) / force_seen, rel=1e-15)
        np.testing.assert_allclose(p.tube_ratio, env.radius / error_seen, rtol=1e-15)
        assert p.runs == p.completed == 3 and p.outside == ()
    # the runs start 0.04 rad off q_d on delta: that axis's ratio is radius / |e_delta(0)|
    assert measured.plant("analytic").tube_ratio[5] == pytest.approx(0.06 / 0.04, rel=1e-3)
    assert measured.loop == T.CONTINUOUS and "check of that envelope by simulation" in measured.note


def test_a_shrunk_force_bound_or_tube_is_flagged_as_a_run_outside_its_certificate(scenario, measured):
    seen = measured.plant("analytic").force_seen
    small = T.measure_tightness(scenario, "AC", _envelope(scenario, force=0.5 * seen), runs=1, seed=7, engines=["analytic"])
    (run,) = small.runs
    assert run.outside and all("> the envelope's bound" in why for why in run.outside)
    assert small.outside == (("analytic", 0, run.outside),)
    lines = small.report()
    assert lines[0].startswith("OUTSIDE ITS CERTIFICATE: AC run 0 on the analytic plant") and "tau_cmd" in lines[0]
    assert small.to_dict()["outside"] == [{"engine": "analytic", "index": 0, "reasons": list(run.outside)}]
    tight = T.measure_tightness(
        scenario, "AC", _envelope(scenario, radius=[0.06] * 5 + [0.02]), runs=1, seed=7, engines=["analytic"]
    )
    assert tight.runs[0].outside == (f"|e_delta| reached {tight.runs[0].error[5]:.6g} > the tube's radius 0.02 [m, rad]",)
    stopped = T.measure_tightness(
        replace(scenario, stop_error=1e-3), "AC", _envelope(scenario), runs=1, seed=7, engines=["analytic"]
    )
    assert stopped.runs[0].status == "stopped" and "ended 'stopped'" in stopped.runs[0].outside[0]


def test_the_loop_the_envelope_covers_is_said(scenario):
    sampled = _envelope(scenario, certified=True, sampled=SimpleNamespace())
    assert T._loop(sampled)[0] == T.SAMPLED and "MuJoCo runs check it by simulation" in T._loop(sampled)[1]
    assert T._loop(_envelope(scenario))[0] == T.CONTINUOUS
    none = T._loop(_envelope(scenario, continuous_certified=False))
    assert none[0] == T.NONE and "no proof backs" in none[1]


# -- same inputs, same bytes -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def again(scenario):
    return T.measure_tightness(scenario, "AC", _envelope(scenario), runs=3, seed=7, workers=1)


def test_same_inputs_give_the_same_document(measured, again):
    assert json.dumps(again.to_dict()) == json.dumps(measured.to_dict())
    assert len(measured.to_dict()["runs"]) == 6


@pytest.mark.slow
def test_same_runs_give_the_same_figure_bytes(measured, again, tmp_path):
    """Two figures of the same runs (about 3 s: two renders of 7 panels, PNG and SVG)."""
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    names = T.tightness_figure([measured], tmp_path / "a" / "fig")
    T.tightness_figure([again], tmp_path / "b" / "fig")
    assert names == ["fig.png", "fig.svg"]
    for name in names:
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()


# -- bad arguments -----------------------------------------------------------------------------------

BAD = [
    ("runs", {"runs": 0}),
    ("runs", {"runs": -1}),
    ("runs", {"runs": True}),
    ("runs", {"runs": 2.0}),
    ("runs", {"runs": "3"}),
    ("runs", {"runs": T.MAX_RUNS + 1}),
    ("seed", {"seed": -1}),
    ("seed", {"seed": True}),
    ("seed", {"seed": 2**63}),
    ("seed", {"seed": 0.5}),
    ("engines", {"engines": "mujoco"}),
    ("engines", {"engines": []}),
    ("engines", {"engines": ["analytic", "analytic"]}),
    ("engines", {"engines": ["ode"]}),
    ("engines", {"engines": None}),
    ("workers", {"workers": 0}),
    ("workers", {"workers": False}),
    ("controller", {"controller": "NOPE"}),
    ("controller", {"controller": 3}),
    ("envelope", {"envelope": None}),
    ("envelope", {"envelope": "TCAC"}),
    ("envelope.control_period", {"envelope": {"control_period": 0.001}}),
    ("envelope.duration", {"envelope": {"duration": 8.0}}),
    ("envelope.qd", {"envelope": {"qd": np.zeros(6)}}),
    ("scenario", {"scenario": "certified.toml"}),
]


@pytest.mark.parametrize("key, change", BAD, ids=[f"{k}={list(c.values())[0]!r}"[:48] for k, c in BAD])
def test_bad_arguments_are_refused_naming_the_argument_before_any_run(scenario, key, change, monkeypatch):
    monkeypatch.setattr(T, "simulate", lambda *a, **k: pytest.fail("a run started although an argument is refused"))
    env = _envelope(scenario)
    if change.get("envelope") == "TCAC":  # the envelope of another controller, period, duration or set point
        change = {"envelope": _envelope(scenario, name="TCAC")}
    elif isinstance(change.get("envelope"), dict):
        change = {"envelope": replace(env, **change["envelope"])}
    args = {"scenario": scenario, "controller": "AC", "envelope": env, "runs": 2, **change}
    with pytest.raises(ValidationError) as err:
        T.measure_tightness(**args)
    assert err.value.field == key and "\n" not in str(err.value)
    assert err.value.allowed  # says what is allowed


# -- a real envelope ---------------------------------------------------------------------------------


@pytest.mark.slow
def test_certified_toml_ac_envelope_checked_by_simulation():
    """certified.toml's own AC envelope (a few seconds of proofs at a smaller force-bound search): the
    continuous-time chain holds, the sampled-data link does not, so the runs check the envelope by simulation;
    the ratio is the proven bound over the largest commanded force of the run's table."""
    from stewart.certify.envelope import certify_scenario

    sc = load_scenario(CERTIFIED)
    env = certify_scenario(sc, "AC", theorem=False, max_leaves=64, rel_gap=0.3)
    res = T.measure_tightness(sc, "AC", env, runs=1, seed=0, engines=["analytic"])
    assert res.loop == (T.SAMPLED if env.certified else T.CONTINUOUS if env.continuous_certified else T.NONE)
    table = simulate(T.drawn_scenario(sc, res.draws[0], "analytic"), "AC").table
    seen = np.max(np.abs(np.column_stack([table[f"tau_cmd_{i}"] for i in range(1, 7)])))
    assert res.plant("analytic").force_ratio == pytest.approx(env.force_bound / seen, rel=1e-15)
    assert res.outside == ()


def test_the_figure_never_replaces_a_file_unless_told(tmp_path):
    """An existing PNG or SVG at the figure's names is refused, naming it, and left as it was; force replaces
    a regular file, never a folder or a link."""
    stem = tmp_path / "fig"
    (tmp_path / "fig.svg").write_bytes(b"mine")
    with pytest.raises(ValidationError) as err:
        T.tightness_figure([object()], stem)
    assert err.value.field == "stem" and "fig.svg" in str(err.value) and "force=True" in str(err.value)
    assert (tmp_path / "fig.svg").read_bytes() == b"mine" and not (tmp_path / "fig.png").exists()
    (tmp_path / "fig.png").mkdir()
    with pytest.raises(ValidationError, match="not a regular file"):
        T.tightness_figure([object()], stem, force=True)
    assert (tmp_path / "fig.png").is_dir() and (tmp_path / "fig.svg").read_bytes() == b"mine"
