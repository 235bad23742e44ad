"""The certified envelope, checked by simulation: runs from the certified initial state never command
more than the certified force and never leave the certified region, on the analytic plant and on
MuJoCo, with and without the impulse. And the failures: each is named by the link that fails."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from conftest import CachedCliRunner

import stewart as st
from stewart.analysis.theorem import xi_chi_estimate
from stewart.certify.design_region import DesignRegion
from stewart.certify.envelope import SAMPLED_LINK, certify_scenario
from stewart.cli import app
from stewart.simulation import AXES, build_controller

ROOT = Path(__file__).parents[1]
CERTIFIED = ROOT / "scenarios" / "certified.toml"
runner = CachedCliRunner()


@pytest.fixture(scope="module")
def scenario():
    return st.load_scenario(CERTIFIED)


@pytest.fixture(scope="module")
def envelopes(scenario):
    return {name: certify_scenario(scenario, name, theorem=False, max_leaves=256) for name in ("TCAC", "AC")}


def _extremes(scenario, name):
    """Largest commanded |tau_i| [N] and largest |dq_i| per axis over the run."""
    res = st.simulate(scenario, name)
    assert res.status == "completed", res.message
    t = res.table
    tau = np.max(np.abs(np.column_stack([t[f"tau_cmd_{i}"] for i in range(1, 7)])))
    err = np.array([np.max(np.abs(t[f"e_{a}"])) for a in AXES])
    return float(tau), err


#: Each controller on the analytic plant with and without the impulse, and on MuJoCo with it. A MuJoCo
#: run without the impulse (2 s each) took the MuJoCo path of the run with it and the undisturbed path
#: of the analytic run, and met the same extremes as both, to four digits: the initial transient, not
#: the impulse at 4 s, sets the largest force and error of these runs.
RUNS = [(name, impulse, engine) for name in ("TCAC", "AC")
        for impulse, engine in ((True, "analytic"), (False, "analytic"), (True, "mujoco"))]


@pytest.mark.slow
@pytest.mark.parametrize("name, impulse, engine", RUNS)
def test_runs_stay_inside_the_certified_envelope(scenario, envelopes, name, engine, impulse):
    """The continuous-time loop (23) is certified; the sampled-data loop at 0.5 ms over 8 s is not
    (its link fails, with numbers: tests/test_certify_sampled.py). The runs, sampled, stay inside the
    continuous chain's box anyway: a check by simulation, not a proof."""
    env = envelopes[name]
    assert env.continuous_certified and not env.certified and env.failed_link.name == SAMPLED_LINK, env.verdict
    sc = replace(scenario, engine=engine)
    if not impulse:
        sc = sc.without_disturbances()
    tau, err = _extremes(sc, name)
    assert tau <= env.force_bound
    assert np.all(err <= env.radius)
    # not vacuous: the run uses a fair share of the region and of the force bound
    assert np.max(err / env.radius) > 0.1 and tau > 0.1 * env.force_bound


@pytest.mark.slow
def test_design_region_certificate_holds_in_simulation(scenario, envelopes):
    """A gain set certified by the fast DesignRegion path (kept enclosures, a looser xi_chi) is
    also a true certificate: the runs stay inside its region and under its force."""
    env = envelopes["AC"]
    region = DesignRegion.build(scenario, "AC", *env.region, max_leaves=256)
    gains = build_controller(scenario.controller("AC")).bound_gains(scenario.model)
    fast = region.envelope(gains)
    assert fast.certified, fast.verdict
    xi_sampled = xi_chi_estimate(scenario.plant, gains, scenario.qd, *env.region, samples=100)[0]
    assert fast.xi_chi >= xi_sampled
    tau, err = _extremes(scenario, "AC")
    assert tau <= fast.force_bound and np.all(err <= fast.radius)
    assert region.envelope(replace(gains, LD=gains.LD * 100)).failed_link.name == "force under the limit"


@pytest.mark.slow
def test_paper_gains_fail_condition_1(tmp_path):
    sc = st.load_scenario(ROOT / "scenarios" / "paper.toml")
    env = certify_scenario(sc, "AC", theorem=False, mass_leaves=20)
    assert not env.certified
    assert env.failed_link.name in ("condition 1 (per axis)", "mass")
    if env.failed_link.name == "condition 1 (per axis)":  # eps = 500: eps^2 m_bar KP1 / LP1 >> 1
        assert env.failed_link.violation > 100
    assert env.verdict.startswith(f"not certified: {env.failed_link.name}")


def test_broken_assumptions_are_named_without_any_proof(scenario):
    noisy = replace(scenario, noise_q=np.full(6, 1e-4))
    env = certify_scenario(noisy, "TCAC")
    assert not env.certified and env.failed_link.name == "assumptions"
    assert "sensor" in env.verdict and env.seconds < 1.0
    heavy = replace(scenario, plant=replace(scenario.plant, top=replace(scenario.plant.top, mass=2000.0)))
    env = certify_scenario(heavy, "AC")
    assert "outside the projection bounds" in env.verdict


def test_design_region_refuses_bad_input(scenario):
    with pytest.raises(st.errors.ValidationError, match="box"):
        DesignRegion.build(scenario, "AC", lower=scenario.qd - 0.001, upper=scenario.qd + 0.001)  # q0 outside
    with pytest.raises(st.errors.ValidationError, match="controller"):
        certify_scenario(scenario, "nope")


@pytest.mark.slow
def test_cli_envelope_exit_codes(tmp_path):
    # at 10 ms the sampled run leaves the continuous chain's box: the sampled-data link fails, named
    res = runner.invoke(app, ["certify", str(CERTIFIED), "--controller", "AC", "--set", "task.control_period=0.01"])
    assert res.exit_code == 3, res.output
    text = " ".join(res.output.split())
    assert f"not certified: {SAMPLED_LINK}: at T_c = 10 ms over 801 periods, V <=" in text
    assert "the continuous-time closed loop (23) alone is certified: |tau_i| <=" in text
    assert "largest control period for which the chain closes:" in text and "does not close" in text
    assert "for every motion from this initial state" not in text
    assert "V' <= 0 on the sublevel set: holds" in res.output
    noisy = tmp_path / "noisy.toml"
    noisy.write_text(CERTIFIED.read_text() + "\n[sensor]\nnoise_q = 1e-4\n")
    res = runner.invoke(app, ["certify", str(noisy), "--controller", "TCAC"])
    assert res.exit_code == 3, res.output
    assert "not certified: assumptions" in res.output


def test_bounded_gains_type_is_checked():
    region = object.__new__(DesignRegion)  # the type check comes before any use of the region
    with pytest.raises(st.errors.ValidationError, match="gains"):
        DesignRegion.envelope(region, {"LP1": 1.0})


def test_the_sampled_data_fixed_point_steps_by_the_secant_and_stops_where_no_level_is_within_reach():
    """``raised_level`` on link levels f(V_c) of known shape: for f = 0.5 + 0.5 V_c (fixed point 1) the secant
    through two iterations lands on the fixed point (plus 5 %), where f is below the level, so the next iteration
    closes; a first step takes the link's level plus 5 %; a steep secant is capped at SAMPLED_JUMP times the link;
    a ratio f / V_c that does not fall, a link that is not finite, or an overshoot of 1 or more with V_s far above
    the tube all stop the iteration."""
    from stewart.certify.envelope import REGION_GROWTH, SAMPLED_JUMP, raised_level

    def f(level):
        return 0.5 + 0.5 * level

    first = raised_level([(0.1, f(0.1))])
    assert first == pytest.approx(f(0.1) * (1 + REGION_GROWTH))
    second = raised_level([(0.1, f(0.1)), (first, f(first))])
    assert second == pytest.approx(1.0 * (1 + REGION_GROWTH)) and f(second) < second
    steep = [(1.0, 10.0), (2.0, 10.99)]  # slope 0.99: its fixed point, about 1000, is capped
    assert raised_level(steep) == pytest.approx(SAMPLED_JUMP * 10.99 * (1 + REGION_GROWTH))
    assert raised_level([(1.0, 10.0), (10.0, 100.0)]) is None  # the ratio stays at 10
    assert raised_level([(1.0, float("inf"))]) is None
    assert raised_level([(1.0, 2.0)], overshoot=1.2, sum_level=50.0) is None
    assert raised_level([(1.0, 2.0)], overshoot=1.2, sum_level=3.0) == pytest.approx(2.0 * (1 + REGION_GROWTH))
    assert raised_level([(1.0, 2.0)], overshoot=0.5, sum_level=50.0) == pytest.approx(2.0 * (1 + REGION_GROWTH))
