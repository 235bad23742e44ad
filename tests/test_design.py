"""stewart.design: the search space, the objectives, the constraint, storage and resume.

The certified envelope's gain-independent part is replaced here by a small stand-in region
(:class:`StandInRegion`) wherever a test needs feasible trials: its certificate is (39) at q0
against the limit, cheap and gain-dependent. The real region (stewart.certify.envelope) is used by
the command-line tests.
"""

from __future__ import annotations

import csv
import json
import math
import sqlite3
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import optuna
import pytest
from scipy.integrate import trapezoid

from stewart.analysis import force_bound
from stewart.control import BoundedGains
from stewart.design import (
    DesignOptions,
    design,
    evaluate,
    payload_draws,
    plant_scenarios,
    search_space,
    tolerance,
)
from stewart.design.objective import FORCE_CAP, ITAE_PENALTY, VIOLATION_CAP, constraints
from stewart.design.space import designed_gains, designed_spec
from stewart.design.storage import check_storage, default_storage
from stewart.design.study import sampler_seed, shares
from stewart.errors import ValidationError
from stewart.platform.toml_file import read_toml
from stewart.simulation import (
    build_controller,
    load_scenario,
    scenario_from_dict,
    simulate,
)

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper.toml"


def short_scenario_file(folder: Path, duration: float = 1.0, extra_controllers=(), move: float = 1.0) -> Path:
    """`paper` over ``duration`` seconds (its disturbance moved inside the run), as a new file.

    ``move`` < 1 brings q0 that fraction of the way from q_d (``q0 = q_d + move (q0 - q_d)``): the
    region the envelope is proven over shrinks with the maneuver, and its proof from about 20 s to
    a few seconds, for tests of the command's processes rather than of its certificates."""
    data = read_toml(PAPER, "scenario")
    data["task"]["duration"] = duration
    if move != 1.0:
        data["task"]["q0"] = [d + move * (q - d) for q, d in zip(data["task"]["q0"], data["task"]["qd"])]
    data["disturbance"] = [{"start": duration / 2, "stop": duration / 2 + 0.01, "force": [5e4] * 6}]
    data["controller"] += list(extra_controllers)
    import tomli_w
    path = folder / "short.toml"
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    return path


@dataclass(frozen=True)
class StandInEnvelope:
    certified: bool
    force_bound: float
    violation: float
    failed_link: str | None
    verdict: str


class StandInRegion:
    """Certifies a gain set when (39) at q0 is under ``fraction`` of the limit (a stand-in for
    DesignRegion: same interface, a cheap gain-dependent answer)."""

    def __init__(self, scenario, fraction: float = 1.0):
        self.scenario, self.limit = scenario, fraction * scenario.force_limit

    def envelope(self, gains: BoundedGains) -> StandInEnvelope:
        b = force_bound(self.scenario.model, self.scenario.q0, gains).bound39
        ok = b < self.limit
        return StandInEnvelope(ok, b, b / self.limit - 1, None if ok else "force",
                               f"{'certified' if ok else 'not certified'}: (39) = {b:.6g} N")


@pytest.fixture
def stand_in(monkeypatch):
    """Use StandInRegion (fraction settable) for the search and the final check."""
    settings = {"fraction": 1.0}

    def build(scenario, controller, box=None):
        settings["box"] = box
        return StandInRegion(scenario, settings["fraction"])

    def certify_scenario(scenario, controller):
        if "recheck" in settings:  # an envelope of the test's own, for every recheck
            return settings["recheck"]
        gains = build_controller(scenario.controller(controller)).gains
        return StandInRegion(scenario, settings["fraction"]).envelope(gains)
    from stewart.certify import envelope
    from stewart.design import study
    monkeypatch.setattr(study, "build_region", build)
    monkeypatch.setattr("stewart.design.api.build_region", build)
    monkeypatch.setattr(envelope, "certify_scenario", certify_scenario)
    return settings


# --- the search space -------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["TCAC", "AC"])
def test_search_space_round_trips_into_valid_gains(name):
    sc = load_scenario(PAPER)
    space = search_space(sc, name)
    spec = sc.controller(name)
    rng = np.random.default_rng(11)
    for _ in range(20):
        values = {a.name: float(np.exp(rng.uniform(np.log(a.low), np.log(a.high))) if a.log
                                else rng.uniform(a.low, a.high)) for a in space.axes}
        gains = designed_gains(designed_spec(spec, space, values))
        assert isinstance(gains, BoundedGains)
        for key, attr in ((("LP1", "LP1"), ("LD", "LD"), ("KP1", "KP1"), ("KD", "KD")) if name == "TCAC" else
                          (("LP", "LP1"), ("LD", "LD"), ("KP", "KP1"), ("KD", "KD"))):
            np.testing.assert_array_equal(getattr(gains, attr), [values[f"{key}_trans"]] * 3 + [values[f"{key}_rot"]] * 3)
        np.testing.assert_allclose(gains.Gamma, values["gamma_scale"] * gains.phi0 ** 2, rtol=1e-15)
        assert gains.epsilon == values["epsilon"]
        if name == "TCAC":
            np.testing.assert_array_equal(gains.LP2, [values["LP2_trans"]] * 3 + [values["LP2_rot"]] * 3)
            assert gains.alpha == values["alpha"]
        else:
            assert np.all(gains.LP2 == 0) and gains.alpha == 1.0
        # the projection bounds are the scenario's
        np.testing.assert_array_equal(gains.phi_max, build_controller(spec).gains.phi_max)


def test_search_space_is_centred_on_the_scenario_gains():
    sc = load_scenario(PAPER)
    space = search_space(sc, "TCAC")
    own = build_controller(sc.controller("TCAC")).gains
    centre = space.centre()
    gains = designed_gains(designed_spec(sc.controller("TCAC"), space, centre))
    for k in ("LP1", "LP2", "LD", "KP1", "KP2", "KD"):
        np.testing.assert_allclose(getattr(gains, k), getattr(own, k), rtol=1e-12)
    assert gains.epsilon == pytest.approx(own.epsilon) and gains.alpha == own.alpha
    # Gamma = 5 on every parameter: g0 is the geometric mean of 5 / phi0_k^2
    assert centre["gamma_scale"] == pytest.approx(np.exp(np.mean(np.log(5.0 / own.phi0 ** 2))), rel=1e-12)
    lp1 = next(a for a in space.axes if a.name == "LP1_rot")
    assert (lp1.low, lp1.high) == pytest.approx((5e3, 5e5))


def test_search_space_refuses_values_outside_it():
    sc = load_scenario(PAPER)
    space = search_space(sc, "AC")
    values = space.centre()
    values["LD_rot"] = 1e12
    with pytest.raises(ValidationError) as err:
        space.gain_params(values)
    assert err.value.field == "design.LD_rot"


def test_search_space_refuses_unknown_and_non_bounded_controllers(tmp_path):
    path = short_scenario_file(tmp_path, extra_controllers=[{"name": "PD", "type": "pd", "KP": 1e5, "KD": 1e4}])
    sc = load_scenario(path)
    for name, words in (("nope", "one of the scenario's controllers"), ("PD", "a type with a design space (tcac, ac")):
        with pytest.raises(ValidationError) as err:
            search_space(sc, name)
        assert err.value.field == "--controller" and words in err.value.allowed


# --- objectives and constraint -------------------------------------------------------------------------

def test_payload_draws_are_seeded_and_within_the_projection_bounds():
    spec = load_scenario(PAPER).controller("TCAC")
    a, b = payload_draws(spec, 5, 3), payload_draws(spec, 5, 3)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, payload_draws(spec, 5, 4))
    g = build_controller(spec).gains
    assert a.shape == (5, 3) and np.all(a >= g.phi_min) and np.all(a <= g.phi_max)


AXES = ("X", "Y", "Z", "beta", "gamma", "delta")


def _hand_settling(t: np.ndarray, E: np.ndarray, tol: np.ndarray) -> float | None:
    """Overall settling time under one tolerance per axis, by numpy from the table: each axis from
    the sample after its last |e_j| >= tol_j (0 if none), None if the last sample is outside."""
    outside = ~(np.abs(E) < tol)  # (N, 6)
    if outside[-1].any():
        return None
    last = [np.flatnonzero(outside[:, j]) for j in range(6)]
    return max((float(t[k[-1] + 1] - t[0]) if k.size else 0.0) for k in last)


def _direct(sc, spec, tol):
    """Status, settling time (None: unsettled), ITAE and table of one run, computed here from the table."""
    res = simulate(sc, build_controller(spec))
    t = res.table["t"]
    E = np.column_stack([res.table[f"e_{a}"] for a in AXES])
    itae = sum(trapezoid((t - t[0]) * np.abs(E[:, j]), t) for j in range(6))
    return res.status, _hand_settling(t, E, np.asarray(tol)), itae, (t, E)


def test_objectives_are_the_worst_direct_simulation_over_the_plants(tmp_path):
    sc = load_scenario(short_scenario_file(tmp_path, duration=2.0))
    space, spec = search_space(sc, "TCAC"), sc.controller("TCAC")
    draws = payload_draws(spec, 2, 0)
    scs = plant_scenarios(sc, draws)
    tol = tolerance(sc)
    # paper moves 0.6 m (Z) and 1.0 rad (delta) at most: 2 % of each unit group's largest move
    np.testing.assert_allclose(tol, [0.012] * 3 + [0.02] * 3, rtol=1e-15)
    assert len(scs) == 3 and scs[0].plant is sc.plant
    np.testing.assert_allclose(scs[2].plant.phi, draws[1])
    values = space.centre()
    out = evaluate(scs, spec, space, values, StandInRegion(sc), axis_tolerance=tol)
    new = designed_spec(spec, space, values)
    direct = [_direct(s, new, tol) for s in scs]
    assert all(d[0] == "completed" for d in direct) and out.statuses == ("completed",) * 3
    assert all(d[1] is not None for d in direct)  # the centre settles within 2 s on every plant
    assert out.settling_time == max(d[1] for d in direct)
    assert out.itae == pytest.approx(max(d[2] for d in direct), rel=1e-12)
    b = force_bound(sc.model, sc.q0, build_controller(new).gains).bound39
    assert out.force_bound == b and out.force_objective == b
    assert out.values == (out.settling_time, out.itae, out.force_objective)


def rotation_scenario_file(folder: Path, duration: float = 2.0, tolerance=None) -> Path:
    """`paper` with q0 = q_d but gamma 0.05 rad off, no disturbance, the controllers' phi0 the
    plant's masses (so that the translation errors, kicked only by the rotation, die out)."""
    data = read_toml(PAPER, "scenario")
    q0 = list(data["task"]["qd"])
    q0[4] += 0.05
    data["task"].update(q0=q0, duration=duration)
    if tolerance is not None:
        data["task"]["tolerance"] = list(tolerance)
    data.pop("disturbance")
    phi = [float(m) for m in load_scenario(PAPER).plant.phi]
    for table in data["controller"]:
        table["phi0"] = phi
    import tomli_w
    path = folder / "rotation.toml"
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    return path


def test_a_pure_rotation_is_judged_in_metres_to_the_floor_and_in_radians_to_2_percent(tmp_path):
    sc = load_scenario(rotation_scenario_file(tmp_path))
    tol = tolerance(sc)
    move = abs(sc.q0[4] - sc.qd[4])  # 0.05 rad, to rounding
    assert move == pytest.approx(0.05, rel=1e-14) and np.all(sc.q0[[0, 1, 2, 3, 5]] == sc.qd[[0, 1, 2, 3, 5]])
    np.testing.assert_array_equal(tol, [1e-6] * 3 + [0.02 * move] * 3)  # the floor on X, Y, Z
    space, spec = search_space(sc, "TCAC"), sc.controller("TCAC")
    new = designed_spec(spec, space, space.centre())
    status, settle, _, (t, E) = _direct(sc, new, tol)
    assert status == "completed" and settle is not None
    out = evaluate(plant_scenarios(sc, np.zeros((0, 3))), spec, space, space.centre(), StandInRegion(sc), tol)
    assert out.settling_time == settle
    assert out.settling_time == evaluate(plant_scenarios(sc, np.zeros((0, 3))), spec, space, space.centre(),
                                         StandInRegion(sc)).settling_time  # None: the scenario's own, the same
    # the rotation kicks the translation well past 1 um: a tolerance of 1e-3 on every axis (m and rad
    # alike) would settle at another time
    assert np.abs(E[:, :3]).max() > 10 * tol[0]
    assert _hand_settling(t, E, np.full(6, 1e-3)) < settle / 2


def test_an_unsettled_run_scores_its_final_error_in_tolerances(tmp_path):
    sc = load_scenario(rotation_scenario_file(tmp_path, duration=1.0))
    space, spec = search_space(sc, "AC"), sc.controller("AC")
    new = designed_spec(spec, space, space.centre())
    tol = np.array([1e-4] * 3 + [2e-4] * 3)
    _, settle, _, (_, E) = _direct(sc, new, tol)
    assert settle is None  # AC's Z error is still some mm after 1 s
    miss = np.max(np.abs(E[-1]) / tol)
    out = evaluate(plant_scenarios(sc, np.zeros((0, 3))), spec, space, space.centre(), StandInRegion(sc), tol)
    assert out.settling_time == pytest.approx(sc.duration * (1 + min(1.0, miss / 50)), rel=1e-15)
    tight = evaluate(plant_scenarios(sc, np.zeros((0, 3))), spec, space, space.centre(), StandInRegion(sc), tol / 1e3)
    assert tight.settling_time == 2 * sc.duration  # 1000 times further in tolerances: capped at 2 T


def test_a_scenario_tolerance_is_used_exactly(tmp_path):
    given = [2e-5, 3e-5, 4e-5, 5e-4, 6e-4, 7e-4]
    sc = load_scenario(rotation_scenario_file(tmp_path, tolerance=given))
    tol = tolerance(sc)
    assert tol.tolist() == given
    space, spec = search_space(sc, "TCAC"), sc.controller("TCAC")
    _, settle, _, _ = _direct(sc, designed_spec(spec, space, space.centre()), np.array(given))
    out = evaluate(plant_scenarios(sc, np.zeros((0, 3))), spec, space, space.centre(), StandInRegion(sc))
    assert settle is not None and out.settling_time == settle


def test_a_run_that_ends_early_gets_a_finite_penalty(tmp_path):
    sc = load_scenario(short_scenario_file(tmp_path, duration=0.5))
    sc = replace(sc, singular_cond=2.0)  # cond_F(J) >= 6 always: every run stops at its first sample
    space, spec = search_space(sc, "AC"), sc.controller("AC")
    out = evaluate(plant_scenarios(sc, payload_draws(spec, 1, 0)), spec, space, space.centre(),
                   StandInRegion(sc), tolerance(sc))
    assert out.statuses == ("singular", "singular")
    assert out.settling_time == 2 * sc.duration
    assert out.itae == pytest.approx(ITAE_PENALTY * np.sum(np.abs(sc.q0 - sc.qd)) * sc.duration ** 2 / 2)
    assert all(math.isfinite(v) for v in out.values)


def test_unbounded_force_bound_is_capped_and_recorded_as_none(tmp_path):
    sc = load_scenario(short_scenario_file(tmp_path, duration=0.5))

    class Unbounded:
        def envelope(self, gains):
            return StandInEnvelope(False, math.inf, math.nan, "force", "not certified: unbounded")
    space, spec = search_space(sc, "AC"), sc.controller("AC")
    out = evaluate(plant_scenarios(sc, np.zeros((0, 3))), spec, space, space.centre(), Unbounded(), tolerance(sc))
    assert out.force_objective == FORCE_CAP * sc.force_limit
    assert out.violation == VIOLATION_CAP  # NaN violation: recorded as the cap, never as feasible
    assert out.attrs()["force_bound"] is None and not out.certified


def test_constraints_func_sign():
    dist = {"x": optuna.distributions.FloatDistribution(0, 1)}

    def frozen(attrs):
        return optuna.trial.create_trial(params={"x": 0.5}, distributions=dist, values=[1, 2, 3], user_attrs=attrs)
    assert constraints(frozen({"violation": -0.25})) == (-0.25,)
    assert constraints(frozen({"violation": 0.5})) == (0.5,)
    assert constraints(frozen({"violation": 0.0})) == (0.0,)  # on the boundary: feasible for Optuna
    assert constraints(frozen({})) == (VIOLATION_CAP,)  # no measurement: infeasible


# --- storage -------------------------------------------------------------------------------------

def test_storage_default_is_beside_the_output_folder(tmp_path):
    url = default_storage(tmp_path / "out")
    assert url == f"sqlite:///{tmp_path}/out.optuna.db"
    assert check_storage(url, tmp_path / "out") == url


@pytest.mark.parametrize("case", ["not-a-url", "memory", "inside-out", "folder", "foreign-file", "missing-folder",
                                  "empty-file"])
def test_storage_refusals_touch_nothing(tmp_path, case):
    out = tmp_path / "out"
    foreign = tmp_path / "notes.db"
    foreign.write_text("my notes\n")
    empty = tmp_path / "placeholder.db"
    empty.touch()
    url = {"not-a-url": "no such url", "memory": "sqlite://", "inside-out": f"sqlite:///{out}/study.db",
           "folder": f"sqlite:///{tmp_path}", "foreign-file": f"sqlite:///{foreign}",
           "missing-folder": f"sqlite:///{tmp_path}/nope/study.db", "empty-file": f"sqlite:///{empty}"}[case]
    before = sorted(p.name for p in tmp_path.iterdir())
    with pytest.raises(ValidationError) as err:
        check_storage(url, out)
    assert err.value.field == "--storage"
    assert sorted(p.name for p in tmp_path.iterdir()) == before and foreign.read_text() == "my notes\n"
    assert empty.stat().st_size == 0


def test_storage_accepts_an_existing_optuna_database(tmp_path):
    db = tmp_path / "s.db"
    optuna.create_study(storage=f"sqlite:///{db}", study_name="x")
    assert check_storage(f"sqlite:///{db}", tmp_path / "out") == f"sqlite:///{db}"


def test_seeds_and_shares():
    assert shares(10, 3) == [4, 3, 3] and shares(2, 4) == [1, 1] and sum(shares(199, 2)) == 199
    assert sampler_seed(0, 0, 0) == sampler_seed(0, 0, 0)
    assert len({sampler_seed(0, 0, 0), sampler_seed(0, 0, 1), sampler_seed(0, 5, 0), sampler_seed(1, 0, 0)}) == 4


# --- whole runs (stand-in region) -------------------------------------------------------------------

def _complete(db: Path) -> int:
    with sqlite3.connect(db) as con:
        return con.execute("SELECT COUNT(*) FROM trials WHERE state = 'COMPLETE'").fetchone()[0]


@pytest.mark.e2e
def test_design_chooses_the_fastest_feasible_trial_and_writes_a_loadable_scenario(tmp_path, stand_in):
    path = short_scenario_file(tmp_path, duration=0.5)
    stand_in["fraction"] = 6.0  # (39) of these gains spans ~1e6..6e6 N: some certified, some not
    res = design(path, tmp_path / "out", DesignOptions(controller="TCAC", trials=14, draws=1, workers=1))
    out = tmp_path / "out"
    assert res.status == "designed" and res.exit_code == 0 and res.trials == 14 and res.new_trials == 14
    assert sorted(p.name for p in out.iterdir()) == sorted([".stewart-output", "trials.csv", "pareto.png",
                                                             "design.json", "paper-TCAC-designed.toml"])
    rows = list(csv.DictReader((out / "trials.csv").open()))
    assert len(rows) == 14 and all(r["state"] == "COMPLETE" for r in rows)
    feasible = [r for r in rows if r["feasible"] == "true"]
    assert feasible and len(feasible) < len(rows)
    for r in rows:  # the table's feasibility is the violation's sign, and the violation is the stand-in's
        assert (float(r["violation"]) <= 0) == (r["feasible"] == "true") == (float(r["force_bound_N"]) < 3e6)
    best = min(feasible, key=lambda r: (float(r["settling_time_s"]), float(r["itae"])))
    assert res.chosen["number"] == int(best["number"])
    designed = load_scenario(out / "paper-TCAC-designed.toml")
    gains = build_controller(designed.controller("TCAC")).gains
    assert gains.LP1[0] == float(best["LP1_trans"]) and gains.LD[5] == float(best["LD_rot"])
    assert gains.epsilon == float(best["epsilon"]) and gains.alpha == float(best["alpha"])
    # the other controller is untouched
    assert designed.controller("AC").params == load_scenario(path).controller("AC").params
    study = optuna.load_study(study_name=res.study_name, storage=res.storage)
    assert study.trials[0].params == search_space(load_scenario(path), "TCAC").centre()  # the scenario's own gains
    info = json.loads((out / "design.json").read_text())
    assert info["status"] == "designed" and info["chosen"]["number"] == res.chosen["number"]
    assert stand_in["box"] is None and info["box"] is None  # DesignRegion's own region
    assert info["rechecks"][-1]["certified"] is True
    # Optuna holds the same constraint: feasible for Optuna <=> violation <= 0
    study = optuna.load_study(study_name=res.study_name, storage=res.storage)
    for t in study.trials:
        assert all(v == t.user_attrs["violation"] for v in t.constraints.values())
        assert (max(t.constraints.values()) <= 0) == (t.user_attrs["violation"] <= 0)


def test_no_feasible_trial_exits_3_names_the_link_and_still_writes_the_table(tmp_path, stand_in):
    path = short_scenario_file(tmp_path, duration=0.5)
    stand_in["fraction"] = 1e-6  # nothing is certified
    res = design(path, tmp_path / "out", DesignOptions(controller="AC", trials=4, draws=0, workers=1))
    assert res.status == "infeasible" and res.exit_code == 3
    assert "fails at force" in res.verdict and f"trial {res.closest['number']}" in res.verdict
    names = sorted(p.name for p in (tmp_path / "out").iterdir())
    assert names == [".stewart-output", "design.json", "pareto.png", "trials.csv"]
    assert len(list(csv.DictReader((tmp_path / "out" / "trials.csv").open()))) == 4


def _sampled_refusal(sc):
    """An envelope as certify_scenario gives one whose continuous-time links all hold and whose sampled-data
    link fails (the numbers of AC on certified.toml, over the short scenario's 0.5 s): built with the chain's
    own link and Envelope, so that its verdict is the real sentence."""
    from types import SimpleNamespace

    from stewart.certify.envelope import Envelope, _link, _sampled_link
    from stewart.certify.sampled import SampledLevel
    level = SampledLevel(sc.control_period, sc.duration, 1001, 630.0, 1.53, np.array([0.79, 0.22, 0.37]),
                         np.array([1.64, 0.66, 1.40]), ("A", "A", "A"), 514.2, 181.9, 4.73e4, 215.3)
    links = (_link("mass", -1.0, "m_low = 346.9 > 0 and m_bar = 1527.8 proven over R"),
             _link("force under the limit", -0.65, "proven |tau_i| <= 176380 N over the sublevel box; limit 500000 N"),
             _sampled_link(level))
    r = np.full(6, 0.0556)
    return Envelope("AC", False, links, (sc.qd - 2 * r, sc.qd + 2 * r), r, np.full(6, 1.18), 181.9, 215.3, 1527.8,
                    346.9, 16683.9, SimpleNamespace(upper=np.full(6, 176380.0)), sc.force_limit, sc.qd, None, 1, 0.0,
                    sc.control_period, sc.duration, level, True)


@pytest.mark.slow
def test_a_recheck_that_fails_at_the_sampled_data_link_names_it_and_both_loops(tmp_path, stand_in):
    """The search's constraint (DesignRegion) is a certificate of the continuous-time loop (23); the recheck
    (certify_scenario) is the verdict on the sampled-data loop the simulator runs. When the recheck refuses
    every feasible trial at its sampled-data link, `stewart design` exits 3 (not_recertified) and says
    which loop each verdict is about, with the link and its numbers; design.json's rechecks record the link."""
    from typer.testing import CliRunner

    from stewart.certify.envelope import SAMPLED_LINK
    from stewart.cli import app
    from stewart.design.api import RECHECK_MAX
    path = short_scenario_file(tmp_path, duration=0.5)
    sc = load_scenario(path)
    stand_in["fraction"] = 1e6  # every trial feasible for the search
    stand_in["recheck"] = env = _sampled_refusal(sc)
    out = tmp_path / "out"
    res = CliRunner().invoke(app, ["design", str(path), "--controller", "AC", "--out", str(out), "--trials", "4",
                                   "--draws", "0", "--workers", "1", "--no-progress"])
    assert res.exit_code == 3, res.output
    text = " ".join(res.output.split())  # the console may wrap the verdict
    assert ("4 trials are certified for the continuous-time loop (23), the search's constraint (DesignRegion), but "
            "certify_scenario, the certificate of the sampled-data loop the simulator runs (zero-order hold at T_c = "
            f"0.5 ms, t in [0, 0.5] s), did not confirm the best {RECHECK_MAX}: trial ") in text
    assert f"not certified: {SAMPLED_LINK}: {env.links[-1].text}" in text
    assert "V <= 47300 J must stay below the tube's level 215.3 J" in text
    assert "(the continuous-time closed loop (23) alone is certified: |tau_i| <= 176380 N" in text
    info = json.loads((out / "design.json").read_text())
    assert info["status"] == "not_recertified" and info["designed_scenario"] is None
    assert [(c["certified"], c["continuous_certified"], c["failed_link"]) for c in info["rechecks"]] == [
        (False, True, SAMPLED_LINK)] * RECHECK_MAX
    assert sorted(p.name for p in out.iterdir()) == [".stewart-output", "design.json", "pareto.png", "trials.csv"]


@pytest.mark.e2e
def test_a_serial_run_is_reproducible(tmp_path, stand_in):
    path = short_scenario_file(tmp_path, duration=0.5)
    params = []
    for k in range(2):
        res = design(path, tmp_path / f"out{k}", DesignOptions(controller="AC", trials=12, draws=1, workers=1, seed=7))
        study = optuna.load_study(study_name=res.study_name, storage=res.storage)
        params.append([(t.params, t.values) for t in study.trials])
    assert len(params[0]) == 12 and params[0] == params[1]  # past the 10 random startup trials too


@pytest.mark.slow
def test_box_reaches_the_region_and_is_part_of_the_study(tmp_path, stand_in):
    path = short_scenario_file(tmp_path, duration=0.5)
    sc = load_scenario(path)
    box = ((np.minimum(sc.q0, sc.qd) - 0.1).tolist(), (np.maximum(sc.q0, sc.qd) + 0.1).tolist())
    res = design(path, tmp_path / "out", DesignOptions(controller="AC", trials=1, draws=0, workers=1, box=box))
    np.testing.assert_array_equal(stand_in["box"][0], box[0])
    np.testing.assert_array_equal(stand_in["box"][1], box[1])
    assert json.loads((tmp_path / "out" / "design.json").read_text())["box"] == [list(box[0]), list(box[1])]
    with pytest.raises(ValidationError) as err:  # another region is another problem: not the same study
        design(path, tmp_path / "out", DesignOptions(controller="AC", trials=2, draws=0, workers=1))
    assert err.value.field == "--study-name" and "'box'" in err.value.allowed
    assert res.trials == 1


@pytest.mark.e2e
def test_a_rerun_resumes_the_study_and_a_changed_one_is_refused(tmp_path, stand_in):
    path = short_scenario_file(tmp_path, duration=0.5)
    out = tmp_path / "out"
    first = design(path, out, DesignOptions(controller="AC", trials=3, draws=0, workers=1))
    again = design(path, out, DesignOptions(controller="AC", trials=5, draws=0, workers=1))
    assert (first.new_trials, again.trials, again.new_trials) == (3, 5, 2)
    assert _complete(tmp_path / "out.optuna.db") == 5
    same = design(path, out, DesignOptions(controller="AC", trials=4, draws=0, workers=1))
    assert (same.trials, same.new_trials) == (5, 0)  # already there: nothing run
    with pytest.raises(ValidationError) as err:
        design(path, out, DesignOptions(controller="AC", trials=6, draws=2, workers=1))
    assert err.value.field == "--study-name" and "'draws'" in err.value.allowed
    assert _complete(tmp_path / "out.optuna.db") == 5


@pytest.mark.slow
@pytest.mark.parametrize("given", [None, [2e-5, 3e-5, 4e-5, 5e-4, 6e-4, 7e-4]])
def test_design_json_and_the_study_record_the_tolerance_per_axis(tmp_path, stand_in, given):
    path = rotation_scenario_file(tmp_path, duration=0.5, tolerance=given)
    stand_in["fraction"] = 10.0  # everything certified
    res = design(path, tmp_path / "out", DesignOptions(controller="AC", trials=1, draws=0, workers=1))
    want = given if given is not None else [1e-6] * 3 + [0.02 * 0.05] * 3  # the floor; 2 % of gamma's 0.05 rad
    info = json.loads((tmp_path / "out" / "design.json").read_text())["tolerance"]
    np.testing.assert_allclose(info["values"], want, rtol=1e-14)
    assert info["units"] == ["m", "m", "m", "rad", "rad", "rad"]
    assert info["axes"] == list(AXES)
    assert info["source"] == ("scenario" if given is not None else "2% of the maneuver")
    study = optuna.load_study(study_name=res.study_name, storage=res.storage)
    assert study.user_attrs["stewart_design"]["tolerance"] == info["values"]


@pytest.mark.slow
def test_a_study_begun_with_one_tolerance_for_all_axes_is_refused(tmp_path, stand_in):
    path = short_scenario_file(tmp_path, duration=0.5)
    out = tmp_path / "out"
    res = design(path, out, DesignOptions(controller="AC", trials=1, draws=0, workers=1))
    study = optuna.load_study(study_name=res.study_name, storage=res.storage)
    old = dict(study.user_attrs["stewart_design"], tolerance=0.02)  # what stewart design recorded before
    study.set_user_attr("stewart_design", old)
    with pytest.raises(ValidationError) as err:
        design(path, out, DesignOptions(controller="AC", trials=2, draws=0, workers=1))
    assert err.value.field == "--study-name"
    assert "older stewart design" in err.value.allowed and "one tolerance for all six axes" in err.value.allowed
    assert _complete(tmp_path / "out.optuna.db") == 1


@pytest.mark.slow
def test_scenario_from_designed_toml_keeps_a_relative_plant_file_working(tmp_path, stand_in):
    from stewart.platform.presets import by_name
    from stewart.platform.toml_file import save_platform
    (tmp_path / "plants").mkdir()
    save_platform(by_name("mathworks"), tmp_path / "plants" / "m.toml")
    data = read_toml(short_scenario_file(tmp_path, duration=0.5), "scenario")
    data["plant"] = {"file": "plants/m.toml"}
    import tomli_w
    path = tmp_path / "rel.toml"
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    stand_in["fraction"] = 10.0  # everything certified
    res = design(path, tmp_path / "elsewhere" / "out", DesignOptions(controller="AC", trials=2, draws=0, workers=1))
    assert res.status == "designed"
    designed = tmp_path / "elsewhere" / "out" / "paper-AC-designed.toml"
    assert scenario_from_dict(read_toml(designed, "scenario")).controller("AC").type == "ac"


@pytest.mark.slow
def test_set_overrides_reach_the_study_the_summary_and_the_designed_toml(tmp_path, stand_in):
    path = short_scenario_file(tmp_path, duration=0.5)
    stand_in["fraction"] = 10.0  # everything certified
    sets = ("task.duration=0.4", "controller.TCAC.LP1=4e4", "controller.AC.LP=1.5e5")
    res = design(path, tmp_path / "out", DesignOptions(controller="TCAC", trials=2, draws=0, workers=1, sets=sets))
    assert res.status == "designed"
    designed = read_toml(tmp_path / "out" / "paper-TCAC-designed.toml", "scenario")
    assert designed["task"]["duration"] == 0.4  # the file says 0.5
    assert next(c for c in designed["controller"] if c["name"] == "AC")["LP"] == 1.5e5  # the file says 1e5
    info = json.loads((tmp_path / "out" / "design.json").read_text())
    assert info["overrides"] == list(sets)
    study = optuna.load_study(study_name=res.study_name, storage=res.storage)
    assert study.user_attrs["stewart_design"]["duration"] == 0.4
    assert study.user_attrs["stewart_design"]["overrides"] == list(sets)
    # the first trial is the overridden scenario's own gains: LP1 = 4e4 on the translation axes
    assert study.trials[0].params["LP1_trans"] == pytest.approx(4e4)
    assert read_toml(path, "scenario")["task"]["duration"] == 0.5  # the input file is untouched
    with pytest.raises(ValidationError) as err:  # other overrides are another problem: not the same study
        design(path, tmp_path / "out", DesignOptions(controller="TCAC", trials=3, draws=0, workers=1))
    assert err.value.field == "--study-name"


def test_a_bad_set_path_is_refused_before_anything_is_written(tmp_path):
    path = short_scenario_file(tmp_path, duration=0.5)
    with pytest.raises(ValidationError) as err:
        design(path, tmp_path / "out", DesignOptions(controller="TCAC", trials=2, sets=("controller.XX.LP=1",)))
    assert err.value.field == "--set controller.XX.LP" and "no table named 'XX'" in err.value.allowed
    assert sorted(p.name for p in tmp_path.iterdir()) == ["short.toml"]
