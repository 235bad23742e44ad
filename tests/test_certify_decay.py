"""The decay link (stewart.certify.decay) against independent truths.

* The rate: along the continuous-time closed loop (23) with the true masses (no perturbation), ``V_x' = -W``;
  its central difference along the flow at seeded states of a box, divided by V_x (24), is never below the
  proven ``lambda`` (an estimate never below a proof), and not far above it somewhere (the proof is not vacuous).
* The perturbation: along the exact motion of the sampled-data loop (SciPy's DOP853 between the samples of a
  ``stewart.simulate`` run, with the recorded held force), the central differences of V_x never exceed the
  link's inequality ``V_x' <= -lambda V_x + sqrt(2 V_x / m_low) ||u^max||``, on a tube measured from that motion.
* The level: with an update that only adds energy removed (``Gamma -> 0``) and no perturbation the level is
  ``V_x(0)``; it does not depend on the duration.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from stewart import simulate
from stewart.analysis.lyapunov import lyapunov_24
from stewart.certify.decay import absorbed_share, decay_level, decay_rate, perturbation_bound, state_hold_bound
from stewart.certify.inertia import mass_constants, xi_chi_bound
from stewart.certify.region import mass_partial_norms
from stewart.certify.sampled import (
    TubeConstants,
    acceleration_bound,
    hold_error_bound,
    jacobian_partials,
    regressor_partials,
    regressor_rates,
)
from stewart.control.functions import Tanh
from stewart.control.laws import bounded_wrench
from stewart.dynamics import forward_dynamics, gravity_regressor
from stewart.kinematics.legs import jacobian
from stewart.report.overrides import load_with_overrides
from stewart.simulation import build_controller

ROOT = Path(__file__).resolve().parents[1]
CERTIFIED = ROOT / "scenarios" / "certified.toml"
#: Half-widths of the box of poses [m, rad] and speeds [m/s, rad/s] the rate is proven and sampled on.
RADIUS, SPEED = 0.02, 0.2


_PROVEN = {}


def _proven(sc, gains, lo, hi):
    """Proven m_bar, m_low, xi_chi over the box (small budgets: loose, still bounds), kept per box and gains."""
    key = (lo.tobytes(), hi.tobytes(), gains.KP1.tobytes(), float(gains.epsilon))
    if key not in _PROVEN:
        mass = mass_constants(sc.plant, lo, hi, max_leaves=8, rel_gap=0.5, samples=20)
        xi = xi_chi_bound(sc.plant, gains, sc.qd, lo, hi, max_leaves=2, rel_gap=0.5, samples=20).xi_chi
        assert mass.m_low > 0 and np.isfinite(mass.m_bar) and np.isfinite(xi)
        _PROVEN[key] = (mass.m_bar, mass.m_low, xi)
    return _PROVEN[key]


def _flow(sc, gains, q, qdot):
    """The continuous-time loop (23) with phi_hat = phi: q'' [m/s^2, rad/s^2]."""
    w = bounded_wrench(gravity_regressor(sc.model, q), sc.plant.phi, q - sc.qd, qdot, gains)
    tau = np.linalg.solve(jacobian(sc.model, q).T, w)
    return forward_dynamics(sc.plant, q, qdot, tau)


def _V_x(sc, gains, q, qdot):
    """V (24) without the estimate's term (phi_hat = phi) [J], shape (n,)."""
    return lyapunov_24(sc.plant, gains, q, qdot, sc.qd, np.asarray(sc.plant.phi, float), sc.plant.phi)


@pytest.mark.parametrize("name", ["AC", "TCAC"])
@pytest.mark.slow  # about a second or more: out of the quick subset
def test_the_proven_rate_is_below_every_central_difference_of_V_x_along_the_loop(name):
    sc = load_with_overrides(CERTIFIED)
    gains = build_controller(sc.controller(name)).bound_gains(sc.model)
    r, v = np.full(6, RADIUS), np.full(6, SPEED)
    lo, hi = sc.qd - r, sc.qd + r
    m_bar, _, xi = _proven(sc, gains, lo, hi)
    rates = decay_rate(gains, m_bar, xi, r, v)
    lam = rates[0].rate
    assert lam > 0 and all(d.rate <= lam for d in rates)
    rng = np.random.default_rng(0)
    n, h = 200, 1e-6
    Q = sc.qd + rng.uniform(-1, 1, (n, 6)) * r
    Qd = rng.uniform(-1, 1, (n, 6)) * v
    # a quarter of the states at rest: the position dissipation alone must carry the rate there
    Qd[: n // 4] = 0.0
    A = np.array([_flow(sc, gains, q, qd) for q, qd in zip(Q, Qd)])
    dV = (_V_x(sc, gains, Q + h * Qd, Qd + h * A) - _V_x(sc, gains, Q - h * Qd, Qd - h * A)) / (2 * h)
    ratio = -dV / _V_x(sc, gains, Q, Qd)
    print(f"{name}: proven rate {lam:.4g} /s, smallest sampled -V_x' / V_x {ratio.min():.4g} /s")
    assert ratio.min() >= lam * (1 - 1e-4), (ratio.min(), lam)
    # the rate is a proof, not a vacuous zero: the sampled ratio comes within a modest factor of it
    assert ratio.min() <= 50 * lam, (ratio.min(), lam)


def test_a_rate_needs_the_position_dissipation_eps():
    sc = load_with_overrides(CERTIFIED)
    gains = build_controller(sc.controller("AC")).bound_gains(sc.model)
    d = decay_rate(replace(gains, epsilon=0.0), 1500.0, 0.0, np.full(6, RADIUS), np.full(6, SPEED))
    assert d[0].rate == 0.0 and d[0].limited_by == "eps = 0"


#: Points per control period at which the exact motion's V_x is differenced (away from the samples).
POINTS = 6


def _exact_motion(duration: float, qdot0=None):
    """AC on the certified scenario at a 2 ms hold for ``duration`` [s] (from rest, or from ``qdot0`` (6,)), and
    the exact motion between its samples: per period, DOP853's dense output from the recorded sample."""
    sc = load_with_overrides(
        CERTIFIED, ["task.control_period=0.002", f"task.duration={duration}", "simulation.substeps=20", "disturbance=[]"]
    )
    if qdot0 is not None:
        sc = replace(sc, qdot0=np.asarray(qdot0, float))
    res = simulate(sc, "AC")
    assert res.status == "completed"
    T = sc.control_period
    periods = []
    for k in range(len(res.t) - 1):
        tau = res.tau[k]

        def rhs(_, x, tau=tau):
            return np.concatenate([x[6:], forward_dynamics(sc.plant, x[:6], x[6:], tau)])

        sol = solve_ivp(
            rhs, (0.0, T), np.concatenate([res.q[k], res.qdot[k]]), method="DOP853", rtol=1e-11, atol=1e-13, dense_output=True
        )
        assert np.allclose(sol.y[:6, -1], res.q[k + 1], atol=1e-7)  # the simulator's RK4 and DOP853: one loop
        periods.append(sol.sol)
    gains = build_controller(sc.controller("AC")).bound_gains(sc.model)
    return sc, res, gains, periods


@pytest.fixture(scope="module")
def motion():
    """AC at a 2 ms hold for 40 ms from rest, and the exact motion between its samples."""
    return _exact_motion(0.04)


@pytest.fixture(scope="module")
def moving():
    """AC at a 2 ms hold for 20 ms from a speed of 0.3 m/s, rad/s on every axis: the hold error's state part
    (which scales with q') is then most of it."""
    return _exact_motion(0.02, qdot0=[0.3, -0.3, 0.3, 0.3, -0.3, 0.3])


def _measured_tube(motion):
    """Proven constants over a box around the exact motion, with its radii, speeds, ||z|| and forces measured on
    it (widened by 20 %): the hypotheses of the link's bounds, true along this motion. Returns the instants s
    inside each period, the tube, m_bar, xi_chi."""
    sc, res, gains, periods = motion
    s = np.linspace(0.0, sc.control_period, POINTS + 2)[1:-1]
    X = np.concatenate([p(s).T for p in periods])
    Q, Qd = X[:, :6], X[:, 6:]
    r, v = 1.2 * np.abs(Q - sc.qd).max(axis=0), 1.2 * np.abs(Qd).max(axis=0)
    lo, hi = sc.qd - r, sc.qd + r
    m_bar, m_low, xi = _proven(sc, gains, lo, hi)
    Jbar, DJ = jacobian_partials(sc.plant, lo, hi)
    Ybar, DY = regressor_partials(sc.plant, lo, hi)
    z = Qd + gains.epsilon * Tanh(gains.KP1 * (Q - sc.qd))
    tube = TubeConstants(
        1.0,
        r,
        v,
        1.2 * float(np.linalg.norm(z, axis=1).max()),
        1.2 * np.abs(res.tau_cmd).max(axis=0),
        m_low,
        mass_partial_norms(sc.plant, lo, hi, 1),
        Jbar,
        DJ,
        Ybar,
        DY,
        np.zeros(6),
        0.0,
    )
    return s, tube, m_bar, xi


@pytest.mark.slow  # about a second or more: out of the quick subset
def test_V_x_along_the_sampled_loop_obeys_the_links_inequality(motion):
    sc, res, gains, periods = motion
    T = sc.control_period
    s, tube, m_bar, xi = _measured_tube(motion)
    m_low, r, v = tube.m_low, tube.radius, tube.speed
    lam = decay_rate(gains, m_bar, xi, r, v)[0].rate
    u = perturbation_bound(gains, tube, T, phi_true=sc.plant.phi)
    assert lam > 0 and np.all(u > 0)
    h = 1e-7
    slack, share = [], []
    for p in periods:
        for t in s:
            ahead, back = p(t + h), p(t - h)
            dV = (_V_x(sc, gains, ahead[:6], ahead[6:])[0] - _V_x(sc, gains, back[:6], back[6:])[0]) / (2 * h)
            x = p(t)
            V = _V_x(sc, gains, x[:6], x[6:])[0]
            push = np.sqrt(2 * V / m_low) * np.linalg.norm(u)
            slack.append(dV - (-lam * V + push))
            share.append((dV + lam * V) / push)  # how much of the perturbation's allowance the motion uses
    assert max(slack) <= 1e-6, max(slack)
    # not vacuous: the decay alone does not bound V_x' (the perturbation's term is needed), and the motion uses
    # a measurable share of it
    print(f"largest share of the perturbation's allowance used: {max(share):.3g}")
    assert max(share) > 1e-3, max(share)


def test_the_level_does_not_grow_with_the_duration_and_starts_at_V_x0(motion):
    """The link takes no duration: with the hold and the estimate's error gone (a tiny period, Gamma -> 0 so
    nothing is adapted) the level is V_x(0), the start, and the ultimate level is below it."""
    sc, res, gains, _ = motion
    r, v = np.full(6, RADIUS), np.full(6, SPEED)
    lo, hi = sc.qd - r, sc.qd + r
    m_bar, m_low, xi = _proven(sc, gains, lo, hi)
    still = replace(gains, Gamma=np.zeros(3), phi0=np.asarray(sc.plant.phi, float))
    Jbar, DJ = jacobian_partials(sc.plant, lo, hi)
    Ybar, DY = regressor_partials(sc.plant, lo, hi)
    tube = TubeConstants(
        300.0, r, v, 1.0, np.full(6, 2e5), m_low, mass_partial_norms(sc.plant, lo, hi, 1), Jbar, DJ, Ybar, DY, np.zeros(6), 0.0
    )
    d = decay_level(still, tube, m_bar, xi, 100.0, 1e-12)
    assert d.level == pytest.approx(100.0, rel=1e-9) and d.ultimate < 1.0 and d.holds
    assert d.to_dict()["holds"] is True and d.to_dict()["level"] == d.level
    # a law error is a perturbation like any other: it raises the ultimate level, here above the start
    worse = decay_level(still, tube, m_bar, xi, 100.0, 1e-12, law_error=np.full(6, 2e3))
    assert worse.ultimate > 100.0 and worse.level == pytest.approx(worse.ultimate, rel=1e-9) and not worse.holds


def test_the_overshoot_share_is_its_closed_form_and_scales_with_the_period_and_gamma(motion):
    """DecayLevel.overshoot is the update's overshoot bounded over the tube, T Gamma_c G_c^2 / 2 a second with the
    chain's own G_c >= |Y_c^T z| (regressor_rates), over the kept dissipation lambda V_c, lambda the largest proven
    rate; twice the period or twice Gamma doubles it, and nothing adapted leaves it undefined (NaN)."""
    sc, res, gains, _ = motion
    s, tube, m_bar, xi = _measured_tube(motion)
    rates = decay_rate(gains, m_bar, xi, tube.radius, tube.speed)
    lam = max(d.rate for d in rates if d.rate > 0)
    T = sc.control_period
    d = decay_level(gains, tube, m_bar, xi, 1.0, T, rates=rates)
    G = [float(g.mid()) for g, _ in regressor_rates(gains, tube, acceleration_bound(gains, tube, T))]
    per_second = sum(T * gains.Gamma[c] * G[c] ** 2 / 2 for c in range(3) if gains.Gamma[c] > 0)
    assert d.overshoot == pytest.approx(per_second / (lam * tube.level), rel=1e-9) and d.overshoot > 0
    assert decay_level(gains, tube, m_bar, xi, 1.0, 2 * T, rates=rates).overshoot == pytest.approx(2 * d.overshoot)
    twice = replace(gains, Gamma=2 * np.asarray(gains.Gamma, float))
    assert decay_level(twice, tube, m_bar, xi, 1.0, T, rates=rates).overshoot == pytest.approx(2 * d.overshoot)
    still = replace(gains, Gamma=np.zeros(3), phi0=np.asarray(sc.plant.phi, float))
    assert np.isnan(decay_level(still, tube, m_bar, xi, 1.0, T, rates=rates).overshoot)
    assert d.to_dict()["overshoot"] == d.overshoot


def _dissipation_kept(sc, gains, rate, q, qdot):
    """``W~`` (the dissipation the decay link keeps) at one state, with ``rate``'s theta and margins c_i [W]."""
    g = gains
    dq = q - sc.qd
    T, S = Tanh(g.KP1 * dq), Tanh(g.KP2 * np.sign(dq) * np.abs(dq) ** g.alpha)
    return float(np.sum(rate.margin * qdot**2 + rate.theta * g.epsilon * g.LP1 * T**2 + g.epsilon * g.LP2 * T * S))


@pytest.mark.slow  # about a second or more: out of the quick subset
def test_hold_errors_along_the_sampled_loop_stay_under_the_state_bound(moving):
    """The hold error ``J^T(q(t)) tau_k - w(t)`` (w the law at the current state with the held phi_hat_k) along the
    exact motion between samples, against :func:`state_hold_bound` at the same state and the same time s = t - t_k
    into the period (its proof holds for every s up to the period it is given): never above it, a real share of it
    used, and below the tube's worst case (:func:`.sampled.hold_error_bound`) there. The bound's constant grows
    like s^2 and its state part like s: early in a period the state part is what bounds the error."""
    sc, res, gains, periods = moving
    s, tube, _, _ = _measured_tube(moving)
    s = np.concatenate([sc.control_period * np.array([0.002, 0.01, 0.05]), s])  # early instants too
    a = acceleration_bound(gains, tube, sc.control_period)
    holds = [state_hold_bound(gains, tube, x, phi_true=sc.plant.phi) for x in s]
    worst_case = [hold_error_bound(gains, tube, a, x) for x in s]
    used, tighter, beyond = [], [], []
    for k, p in enumerate(periods):
        for i, t in enumerate(s):
            hold = holds[i]
            x = p(t)
            q, qdot = x[:6], x[6:]
            w = bounded_wrench(gravity_regressor(sc.model, q), res.phi_hat[k], q - sc.qd, qdot, gains)
            err = np.abs(jacobian(sc.plant, q).T @ res.tau[k] - w)
            bound = hold.bound(qdot, Tanh(gains.KP1 * (q - sc.qd)))
            assert np.all(err <= bound), (k, t, err, bound)
            used.append(float(np.max(err / bound)))
            beyond.append(float(np.max(err / hold.constant)))
            tighter.append(float(np.max(bound / worst_case[i])))
    print(f"largest share of the state bound used: {max(used):.3g}; state bound / tube's, smallest {min(tighter):.3g}")
    assert max(used) > 0.2, max(used)
    assert min(tighter) < 0.9, min(tighter)
    assert max(beyond) > 1.0, max(beyond)  # the state part is needed: the constant alone is beaten


def test_V_x_along_the_sampled_loop_obeys_the_state_inequality(motion):
    """Central differences of V_x along the exact motion never above the state form's right side,
    ``V_x' <= -W~ + sum_j |z_j| (hold bound_j + sum_c Ybar_jc e_c) <= -(1 - nu) W~ + |z|^T u0`` (steps H1-H5), with
    W~ at the current state; and the second form's absorbed share nu is proven below 1 at a 0.1 ms hold on the
    same tube (where it is what makes the decay link's level small)."""
    sc, res, gains, periods = motion
    T = sc.control_period
    s, tube, m_bar, xi = _measured_tube(motion)
    rate = decay_rate(gains, m_bar, xi, tube.radius, tube.speed)[0]
    hold = state_hold_bound(gains, tube, T, phi_true=sc.plant.phi)
    nu = absorbed_share(gains, rate, hold)
    u0 = perturbation_bound(gains, tube, T, phi_true=sc.plant.phi, hold=hold)  # the constant, plus Ybar e
    estimate = u0 - hold.constant
    at = [state_hold_bound(gains, tube, x, phi_true=sc.plant.phi) for x in s]  # the first form at s = t - t_k
    h = 1e-7
    slack, share = [], []
    for p in periods:
        for i, t in enumerate(s):
            ahead, back = p(t + h), p(t - h)
            dV = (_V_x(sc, gains, ahead[:6], ahead[6:])[0] - _V_x(sc, gains, back[:6], back[6:])[0]) / (2 * h)
            x = p(t)
            q, qdot = x[:6], x[6:]
            T_ = Tanh(gains.KP1 * (q - sc.qd))
            z = np.abs(qdot + gains.epsilon * T_)
            W = _dissipation_kept(sc, gains, rate, q, qdot)
            first = -W + z @ (at[i].bound(qdot, T_) + estimate)
            second = -(1 - nu) * W + z @ u0
            slack.append(max(dV - first, dV - second))
            share.append((dV + W) / (z @ (at[i].bound(qdot, T_) + estimate)))  # the perturbation's share used
    assert max(slack) <= 1e-6, max(slack)
    print(f"nu = {nu:.3g} at {T * 1e3:g} ms; largest share of the perturbation's allowance used: {max(share):.3g}")
    assert max(share) > 1e-3, max(share)
    # the share scales with the period: at 0.1 ms it is proven below 1, so the link can use the state form
    assert absorbed_share(gains, rate, state_hold_bound(gains, tube, 1e-4, phi_true=sc.plant.phi)) < 1 < nu * 1e3
