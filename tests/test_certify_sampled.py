"""The sampled-data links of the certified envelope (stewart.certify.sampled) against independent truths.

The truth between samples is the exact ODE of the plant, ``M q'' = J^T tau_k - C q' - G``, integrated
by SciPy's DOP853 from each recorded sample (q_k, q'_k) with the recorded held force tau_k (not the
simulator's RK4): along it the hold error ``J^T(q(t)) tau_k - w(t)`` and ``q''`` are measured at
points inside every period and compared with the proven bounds, evaluated on a tube measured from
that same motion (the bounds' hypotheses, asserted first). V (24) is evaluated along the recorded run
by :func:`stewart.analysis.lyapunov.lyapunov_24` and must never grow faster than the proven rate.
The chain on ``scenarios/certified.toml`` (about 12 s of CPU) is marked slow.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from stewart import simulate
from stewart.analysis.lyapunov import lyapunov_24
from stewart.certify.decay import decay_level
from stewart.certify.decrease import lyapunov_start_upper
from stewart.certify.envelope import DECAY_LINK, SAMPLED_LINK, certify_scenario, scenario_assumptions
from stewart.certify.inertia import mass_constants
from stewart.certify.region import mass_partial_norms
from stewart.certify.sampled import (
    TubeConstants,
    acceleration_bound,
    hold_error_bound,
    jacobian_partials,
    regressor_partials,
    sampled_level,
)
from stewart.control.functions import Tanh
from stewart.control.laws import bounded_wrench
from stewart.dynamics import forward_dynamics, gravity_regressor
from stewart.kinematics.legs import jacobian
from stewart.report.overrides import load_with_overrides
from stewart.simulation import build_controller

ROOT = Path(__file__).resolve().parents[1]
CERTIFIED = ROOT / "scenarios" / "certified.toml"
#: Points per control period at which the exact motion is compared with the bounds.
POINTS = 8


@pytest.fixture(scope="module")
def motion():
    """TCAC on the certified scenario at a 10 ms hold (large hold errors) for 0.2 s, and the exact
    motion between its samples: per period, s (POINTS,), q, q' (POINTS, 6) and q'' (POINTS, 6)."""
    sc = load_with_overrides(
        CERTIFIED, ["task.control_period=0.01", "task.duration=0.2", "simulation.substeps=20", "disturbance=[]"]
    )
    res = simulate(sc, "TCAC")
    assert res.status == "completed"
    T = sc.control_period
    s = np.linspace(0.0, T, POINTS)
    periods = []
    for k in range(len(res.t) - 1):
        tau = res.tau[k]

        def rhs(_, x, tau=tau):
            return np.concatenate([x[6:], forward_dynamics(sc.plant, x[:6], x[6:], tau)])

        sol = solve_ivp(rhs, (0.0, T), np.concatenate([res.q[k], res.qdot[k]]), method="DOP853", rtol=1e-10, atol=1e-12, t_eval=s)
        X = sol.y.T
        # the simulator's RK4 and DOP853 agree on the next sample: the same loop
        assert np.allclose(X[-1, :6], res.q[k + 1], atol=1e-7) and np.allclose(X[-1, 6:], res.qdot[k + 1], atol=1e-5)
        acc = np.array([forward_dynamics(sc.plant, x[:6], x[6:], tau) for x in X])
        periods.append((X[:, :6], X[:, 6:], acc))
    gains = build_controller(sc.controller("TCAC")).bound_gains(sc.model)
    return sc, res, gains, periods


@pytest.fixture(scope="module")
def tube(motion):
    """Proven constants over a box around the motion, with its radii, speeds and forces measured on it
    (widened by 20 %): the hypotheses of the sampled links, true along this motion."""
    sc, res, gains, periods = motion
    Q = np.concatenate([p[0] for p in periods])
    Qd = np.concatenate([p[1] for p in periods])
    dq = np.abs(Q - sc.qd).max(axis=0)
    r = 1.2 * dq
    lo, hi = sc.qd - r, sc.qd + r
    m_low = mass_constants(sc.plant, lo, hi, max_leaves=8, rel_gap=0.5, samples=20).m_low
    assert m_low > 0
    Jbar, DJ = jacobian_partials(sc.plant, lo, hi)
    Ybar, DY = regressor_partials(sc.plant, lo, hi)
    z = Qd + gains.epsilon * Tanh(gains.KP1 * (Q - sc.qd))
    zeta = 1.2 * float(np.linalg.norm(z, axis=1).max())
    X = 1.2 * np.abs(res.tau_cmd).max(axis=0)
    return TubeConstants(
        1.0,
        r,
        1.2 * np.abs(Qd).max(axis=0),
        zeta,
        X,
        m_low,
        mass_partial_norms(sc.plant, lo, hi, 1),
        Jbar,
        DJ,
        Ybar,
        DY,
        np.zeros(6),
        0.0,
    )


@pytest.mark.slow
def test_acceleration_bound_holds_along_the_exact_motion(motion, tube):
    sc, _, gains, periods = motion
    a = acceleration_bound(gains, tube, sc.control_period)
    seen = max(float(np.linalg.norm(p[2], axis=1).max()) for p in periods)
    assert 0 < seen <= a


@pytest.mark.slow
def test_hold_error_bound_holds_inside_every_period(motion, tube):
    """|J^T(q(t)) tau_k - w(t)|, w(t) the law (17) at the current state with the held phi_hat_k, at
    POINTS instants of every period, against the proven bound at the same s = t - t_k."""
    sc, res, gains, periods = motion
    a = acceleration_bound(gains, tube, sc.control_period)
    s = np.linspace(0.0, sc.control_period, POINTS)
    bounds = np.array([hold_error_bound(gains, tube, a, x) for x in s])
    worst = 0.0
    for k, (Q, Qd, _) in enumerate(periods):
        for i in range(POINTS):
            w = bounded_wrench(gravity_regressor(sc.model, Q[i]), res.phi_hat[k], Q[i] - sc.qd, Qd[i], gains)
            err = np.abs(jacobian(sc.plant, Q[i]).T @ res.tau[k] - w)
            if i == 0:  # at the sample itself J^T J^-T w - w is float rounding only
                assert np.all(err <= 1e-12 * np.abs(w).max() + bounds[0]), (k, err)
                continue
            assert np.all(err <= bounds[i]), (k, i, err, bounds[i])
            worst = max(worst, float(np.max(err / bounds[i])))
    assert bounds[0].max() < 1e-300 and worst > 1e-3  # no error at the sample itself; a real one inside


def test_V_never_grows_faster_than_the_proven_rate(motion, tube):
    """V (24) at the samples of the recorded run: over every stretch of n periods it grows by at most
    n proven per-period growths plus the once-only part (no disturbance in this window), and at every
    sample it stays below the proven level."""
    sc, res, gains, _ = motion
    V = lyapunov_24(sc.plant, gains, res.q, res.qdot, sc.qd, res.phi_hat, sc.plant.phi)
    lvl = sampled_level(gains, tube, float(V[0]), sc.control_period, sc.duration)
    per, once = lvl.per_period, lvl.once
    assert lvl.rate == pytest.approx(per / sc.control_period)
    n = len(V)
    for i in range(n):
        grown = V[i + 1 :] - V[i]
        assert np.all(grown <= once + per * (np.arange(1, n - i) + 1)), i
    assert np.all(V <= lvl.level) and np.max(np.diff(V)) > 0  # V does rise between samples


def test_sampled_level_reduces_to_the_continuous_chain_as_the_period_vanishes(tube):
    """With no hold and no adaptation step (T -> 0), the level is V(0) plus the disturbance's
    growth of sqrt(V), the continuous chain's (sqrt(V0) + D / sqrt(2))^2."""
    sc = load_with_overrides(CERTIFIED)
    gains = build_controller(sc.controller("AC")).bound_gains(sc.model)
    D = 3.0
    t = TubeConstants(**{**tube.__dict__, "disturbance": D})
    lvl = sampled_level(gains, t, 100.0, 1e-15, 1.0)
    assert lvl.level == pytest.approx((10.0 + D / np.sqrt(2)) ** 2, rel=1e-6)
    assert sampled_level(gains, t, 100.0, 1e-3, 1.0).level > lvl.level


#: A smaller proof budget than the default (a looser force bound, the same links): each fixture's
#: certificate in a few seconds of CPU instead of about twenty.
BUDGET = {"theorem": False, "max_leaves": 32, "rel_gap": 0.5}


@pytest.fixture(scope="module")
def envelope():
    sc = load_with_overrides(CERTIFIED)
    return sc, certify_scenario(sc, "AC", **BUDGET)


@pytest.mark.slow
def test_certified_scenario_at_its_period_fails_the_sampled_link_with_its_numbers(envelope):
    """At 0.5 ms over 8 s the chain does not close: the continuous-time loop (23) is certified, the
    sampled-data loop is not, and the verdict names the sampled link with the numbers it failed by."""
    sc, env = envelope
    assert env.continuous_certified and not env.certified
    assert env.failed_link.name == SAMPLED_LINK
    s = env.sampled
    assert s.period == sc.control_period and s.periods == int(sc.duration / sc.control_period) + 1
    assert not s.holds and s.level > s.candidate
    assert env.verdict.startswith(f"not certified: {SAMPLED_LINK}: at T_c = 0.5 ms over {s.periods} periods")
    assert "the continuous-time closed loop (23) alone is certified" in env.verdict
    d = env.to_dict()
    assert d["covers"] is None and d["sampled"]["holds"] is False and d["continuous_certified"] is True


def _decay_at(sc, env, name, period):
    """The decay link of ``env``'s last tube at ``period``, recomputed from the envelope's proven numbers (with the
    hold error bounded in the state too, as the envelope does on a set point)."""
    pb, _ = scenario_assumptions(sc, name)
    V0x = float(lyapunov_start_upper(pb.gains, pb.q0 - pb.qd, np.zeros(3)).upper())
    return decay_level(pb.gains, env.tube, env.m_bar, env.xi_chi, V0x, period, phi_true=sc.plant.phi,
                       phi_tilde0=pb.phi_tilde0, state_hold=True)


def _closes(sc, env, name, period):
    """Either sampled-data link closes on ``env``'s last tube at ``period``: over [0, duration] or for every t >= 0."""
    g = build_controller(sc.controller(name)).bound_gains(sc.model)
    return sampled_level(g, env.tube, env.V0, period, sc.duration).holds or _decay_at(sc, env, name, period).holds


@pytest.mark.slow
def test_largest_period_is_proven_and_twice_it_is_not(envelope):
    sc, env = envelope
    p, res = env.largest_period, env.period_resolution
    assert 0 < p < sc.control_period and 0 < res < 1e-4  # 16 bisections of the logarithm from a factor 16
    assert _closes(sc, env, "AC", p)
    assert not _closes(sc, env, "AC", p * (1 + res)) and not _closes(sc, env, "AC", 2 * p)
    # the decay link is what closes there: over 8 s the finite-horizon link needs a period 1e4 times shorter
    assert _decay_at(sc, env, "AC", p).holds and p > 1e-8
    # at the scenario's period it fails by orders of magnitude, and says so with its numbers
    d = env.decay
    assert d is not None and not d.holds and d.level > 100 * d.candidate and d.rate > 0
    assert "for every t >= 0: V_x <= " in env.failed_link.text
    # the audit's 10 ms hold: far from closing on this tube
    assert not _closes(sc, env, "AC", 0.01)


#: The certified scenario cut to 10 ms at a 0.2 ms hold, without its impulse (at 4 s): a horizon and a
#: period at which AC's sampled-data chain closes (two iterations).
SHORT = ["task.duration=0.01", "task.control_period=0.0002", "disturbance=[]"]


@pytest.fixture(scope="module")
def short():
    sc = load_with_overrides(CERTIFIED, SHORT)
    return sc, certify_scenario(sc, "AC", theorem=False, max_leaves=256, rel_gap=0.1)


@pytest.mark.slow
@pytest.mark.parametrize("engine", ["analytic", "mujoco"])
def test_runs_at_a_certified_period_stay_inside_the_tube(short, engine):
    sc, env = short
    assert env.certified and env.failed_link is None, env.verdict
    assert env.verdict.startswith("certified for the sampled-data loop at T_c = 0.2 ms over t in [0, 0.01] s: |tau_i|")
    res = simulate(replace(sc, engine=engine), "AC")
    assert res.status == "completed", res.message
    err, tau = np.abs(res.q - sc.qd), np.abs(res.tau_cmd)
    assert np.all(err <= env.radius) and tau.max() <= env.force_bound
    # not vacuous: the run uses a fair share of the tube (65 %), and of the force bound (the first 10 ms
    # of the transient command about 6 % of it)
    assert np.max(err / env.radius) > 0.3 and tau.max() > 0.05 * env.force_bound
    if engine == "analytic":  # the proven level bounds V (24) along the run itself
        g = build_controller(sc.controller("AC")).bound_gains(sc.model)
        V = lyapunov_24(sc.plant, g, res.q, res.qdot, sc.qd, res.phi_hat, sc.plant.phi)
        assert V[0] <= env.V0 and np.all(V <= env.sampled.level)


@pytest.mark.slow
def test_a_certified_period_is_below_the_largest_one_found(short):
    sc, env = short
    p = env.largest_period
    assert sc.control_period <= p < 2 * sc.control_period and 0 < env.period_resolution < 1e-3
    assert _closes(sc, env, "AC", p) and not _closes(sc, env, "AC", 2 * p)


#: The certified scenario without its impulse at a 10 us hold: AC's decay link closes (the tube for every t >= 0).
ALWAYS = ["task.duration=0.01", "task.control_period=0.00001", "disturbance=[]"]


@pytest.fixture(scope="module")
def always():
    sc = load_with_overrides(CERTIFIED, ALWAYS)
    return sc, certify_scenario(sc, "AC", theorem=False, max_leaves=128, rel_gap=0.2)


@pytest.mark.slow
def test_a_period_the_decay_link_certifies_keeps_runs_longer_than_the_duration_inside_the_tube(always):
    """The decay link covers every t >= 0: a run five times the scenario's duration stays in the tube, its
    force under the bound, and V_x (24 without the estimate's term) under the proven level throughout."""
    sc, env = always
    assert env.certified and env.always and env.links[-1].name == DECAY_LINK, env.verdict
    assert env.verdict.startswith("certified for the sampled-data loop at T_c = 0.01 ms for every t >= 0: |tau_i|")
    d = env.to_dict()
    assert d["decay"]["holds"] is True and d["covers"].endswith("(T_c = 0.01 ms, every t >= 0)")
    res = simulate(replace(sc, duration=5 * sc.duration), "AC")
    assert res.status == "completed", res.message
    err, tau = np.abs(res.q - sc.qd), np.abs(res.tau_cmd)
    assert np.all(err <= env.radius) and tau.max() <= env.force_bound
    g = build_controller(sc.controller("AC")).bound_gains(sc.model)
    V_x = lyapunov_24(sc.plant, g, res.q, res.qdot, sc.qd, np.asarray(sc.plant.phi, float), sc.plant.phi)
    assert V_x[0] <= env.decay.V0 and np.all(V_x <= env.decay.level)
    assert np.max(err / env.radius) > 0.3  # not vacuous: the run uses a fair share of the tube


@pytest.mark.slow
def test_a_run_with_uniform_noise_at_a_certified_period_stays_in_the_tube(always):
    """The chain with the noise wired in (the force over the measured box, the law's and the update's errors in
    both sampled-data links) certifies the loop of ``always`` with uniform sensor noise for every t >= 0; a run
    with the noise, five times as long as the scenario, stays in the tube under the force bound, and the verdict
    says what the sensor may do. The exact sensor's certificate is ``always``'s (the same budget)."""
    _, exact = always
    sc = load_with_overrides(CERTIFIED, [*ALWAYS, "sensor.noise_q=1e-05", "sensor.noise_qdot=0.0001",
                                         "sensor.noise_distribution=uniform"])
    env = certify_scenario(sc, "AC", theorem=False, max_leaves=128, rel_gap=0.2)
    assert env.certified and env.always and env.links[-1].name == DECAY_LINK, env.verdict
    assert "with measurements within +-a of the true state (uniform sensor noise, a_q = [1e-05" in env.verdict
    assert "from measurements of q and q' within +-a of the true state" in env.to_dict()["covers"]
    assert env.force_bound > exact.force_bound and env.decay.ultimate > exact.decay.ultimate  # the noise is counted
    res = simulate(replace(sc, duration=5 * sc.duration), "AC")
    assert res.status == "completed", res.message
    err, tau = np.abs(res.q - sc.qd), np.abs(res.tau_cmd)
    assert np.all(err <= env.radius) and tau.max() <= env.force_bound
    assert np.max(err / env.radius) > 0.3  # not vacuous: the run uses a fair share of the tube


@pytest.mark.slow
def test_a_certificate_over_a_payload_range_says_the_range_it_covers(short):
    """``short`` with the top's mass anywhere in [1100, 1300] kg (a smaller force-bound search): certified, the
    verdict and the document name the range, which the exact plant's (``short``) do not; the range's mass bounds
    hold against M itself at the range's masses (tests/test_payload_range.py)."""
    _, exact = short
    sc = load_with_overrides(CERTIFIED, [*SHORT, "plant.m_top_range=[1100.0, 1300.0]"])
    env = certify_scenario(sc, "AC", theorem=False, max_iterations=2, max_leaves=64)
    assert env.certified, env.verdict
    assert "for every top mass m_top in [1100, 1300] kg" in env.verdict
    doc = env.to_dict()
    assert doc["m_top_range"] == [1100.0, 1300.0] and "[1100, 1300] kg" in doc["covers"]
    assert exact.to_dict()["m_top_range"] is None and "m_top" not in exact.verdict
    assert env.m_bar > exact.m_bar  # the heavier payloads raise lambda_max(M) above the exact plant's


@pytest.mark.slow  # about 7 s of CPU: two tubes' proofs at a small budget
def test_a_raised_tube_that_fails_a_continuous_link_keeps_the_last_tube_whose_chain_held():
    """Over 50 ms (no impulse) the first tube's sampled-data level is within reach, so the chain raises the tube; the
    raised tube's force bound is over the limit. The envelope is then the first tube's: its continuous-time
    chain certified (it used to be lost with the raised tube's failing force link), its sampled-data link
    failing with the numbers of that tube."""
    sc = load_with_overrides(CERTIFIED, ["task.duration=0.05", "disturbance=[]"])
    env = certify_scenario(sc, "AC", theorem=False, max_leaves=64, rel_gap=0.3, mass_leaves=20, xi_leaves=20)
    assert env.iterations == 2, env.verdict  # the tube was raised once
    assert env.continuous_certified and not env.certified, env.verdict
    assert env.failed_link.name == SAMPLED_LINK and env.force_bound < env.force_limit
    assert env.sampled.candidate == pytest.approx(env.V_bar, rel=1e-12)  # the link was evaluated on this tube
    assert "the continuous-time closed loop (23) alone is certified" in env.verdict
