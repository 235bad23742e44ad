"""Every link of the certified envelope against an independent truth.

Truths used: scipy's quadrature for the LP2 integral, the Lyapunov function (24) as
:mod:`stewart.analysis.lyapunov` evaluates it, numpy's eigenvalues and solves at sampled poses, the
time derivative of (24) along the continuous closed loop by central differences, and the law's own
force at sampled states.
"""

import numpy as np
import pytest
from conftest import PAPER_QD, table1_gains
from flint import arb
from scipy.integrate import quad

import stewart as st
from stewart.analysis.lyapunov import lyapunov_24
from stewart.certify.arb import upper_bound
from stewart.certify.decrease import (
    condition1_margin,
    dissipation_margin,
    disturbance_growth,
    effective_gains,
    integral_bounds,
    lyapunov_start_upper,
    potential_lower,
    speed_bound,
    sublevel_radius,
    sublevel_value,
)
from stewart.certify.inertia import mass_constants
from stewart.certify.region import disturbance_speed, legs_within_stroke
from stewart.control.functions import Tanh, sig
from stewart.control.laws import adaptive_rate, bounded_wrench, lift_to_legs

QD = PAPER_QD
W = 0.03  # half-width of the test region around q_d [m, rad]
GAINS = table1_gains(LP1=1.5e4, LP2=1.5e4, LD=3e4, KD=0.2, epsilon=0.1, Gamma=5000.0)


@pytest.fixture(scope="module")
def plant():
    return st.presets.mathworks()


@pytest.fixture(scope="module")
def mass(plant):
    return mass_constants(plant, QD - W, QD + W, max_leaves=40, samples=100)


def _p_float(g, m_bar, i, x):
    """p_i(x) by scipy quadrature (the truth for the proven bounds)."""
    k1 = g.KP1[i]
    integral = quad(lambda r: np.tanh(g.KP2[i] * r ** g.alpha), 0, abs(x), epsabs=1e-14, epsrel=1e-13)[0]
    return (g.LP1[i] / k1 * np.log(np.cosh(k1 * x)) - 0.5 * g.epsilon ** 2 * m_bar * np.tanh(k1 * x) ** 2
            + g.LP2[i] * integral)


def _states(n, seed, r, v, phi_box):
    rng = np.random.default_rng(seed)
    Q = QD + rng.uniform(-1, 1, (n, 6)) * r
    Qdot = rng.uniform(-1, 1, (n, 6)) * v
    PHI = rng.uniform(phi_box[0], phi_box[1], (n, 3))
    return Q, Qdot, PHI


def test_integral_bounds_enclose_quadrature():
    for x, k, a in ((0.05, 1.0, 0.6), (-0.3, 2.0, 0.8), (1.2, 0.5, 1.0)):
        lo, hi = integral_bounds(x, k, a)
        truth = quad(lambda r: np.tanh(k * r ** a), 0, abs(x), epsabs=1e-15)[0]
        assert float(lo.mid()) <= truth <= float(hi.mid())
        assert float(hi.mid()) - float(lo.mid()) < 0.01 * truth  # a 256-step sum is tight


def test_v0_upper_bounds_lyapunov_24_at_rest(plant):
    dq0 = np.array([0.02, -0.01, 0.03, 0.01, -0.02, 0.015])
    phi_true = plant.phi
    V = lyapunov_24(plant, GAINS, QD + dq0, np.zeros(6), QD, GAINS.phi0, phi_true)[0]
    up = float(upper_bound([lyapunov_start_upper(GAINS, dq0, GAINS.phi0 - phi_true)])[0])
    assert V <= up <= V * (1 + 5e-3)  # the upper Riemann sum of the LP2 integral: 256 steps


def test_v0_upper_bound_of_a_start_on_the_target_is_an_exact_nonnegative_ball():
    """A start on its target up to rounding (4e-17 m off, as a sine's q_d(0) in floats), the estimate exact: V(0) =
    sum LP1/KP1 ln cosh(KP1 x) is about 1e-28 J, and ln cosh's ball there straddles zero, so its square root, which
    every level of the chain takes, is not a number. The bound is an exact ball at or above V(0) (the series u^2/2
    of ln cosh, exact here far below a rounding), and its square root is finite."""
    from dataclasses import replace

    from flint import arb

    g = replace(GAINS, LP2=np.zeros(6))  # the ln cosh terms alone
    dq0 = np.array([0.0, 0.0, 4.16e-17, 0.0, 2.78e-17, 0.0])
    u = np.asarray(g.KP1, float) * dq0
    V = float(np.sum(np.asarray(g.LP1, float) / np.asarray(g.KP1, float) * u**2 / 2))
    straddling = (arb(float(u[2])).cosh().log())
    assert straddling.lower() < 0 < straddling.upper() and not straddling.sqrt().is_finite()
    bound = lyapunov_start_upper(g, dq0, np.zeros(3))
    assert bound.rad() == 0 and V <= float(bound.mid()) < 1e-15 and bound.sqrt().is_finite()


def test_condition1_margin_closed_form():
    m_bar = 1700.0
    c = condition1_margin(GAINS, m_bar)
    assert np.allclose(c, GAINS.epsilon ** 2 * m_bar * GAINS.KP1 / GAINS.LP1, rtol=1e-15)
    assert np.all(c >= GAINS.epsilon ** 2 * m_bar * GAINS.KP1 / GAINS.LP1)


@pytest.mark.slow
def test_potential_lower_and_radius_against_quadrature(mass):
    V_bar = arb(200.0)
    r = sublevel_radius(GAINS, mass.m_bar, V_bar)
    for i in range(6):
        assert potential_lower(GAINS, mass.m_bar, i, 0.07) <= _p_float(GAINS, mass.m_bar, i, 0.07)
        assert _p_float(GAINS, mass.m_bar, i, r[i]) >= 200.0  # p_i(r_i) >= V_bar: the radius is safe
        assert _p_float(GAINS, mass.m_bar, i, r[i] * (1 - 1e-2)) < 200.0  # ... and tight (the lower Riemann sum)


@pytest.mark.slow
def test_lyapunov_lower_bound_on_sampled_states(plant, mass):
    """V >= m_low ||z||^2 / 2 + sum_i p_i(dq_i) + phi~ term (the bound every later link rests on)."""
    Q, Qdot, PHI = _states(300, 1, W, 0.5, (GAINS.phi_min, GAINS.phi_max))
    V = lyapunov_24(plant, GAINS, Q, Qdot, QD, PHI, plant.phi)  # (300,): the states in one batched call
    DQ = Q - QD
    Z = Qdot + GAINS.epsilon * Tanh(GAINS.KP1 * DQ)
    lower = 0.5 * mass.m_low * (Z ** 2).sum(axis=1)
    lower += np.array([sum(_p_float(GAINS, mass.m_bar, i, d[i]) for i in range(6)) for d in DQ])
    lower += 0.5 * ((PHI - plant.phi) ** 2 / GAINS.Gamma).sum(axis=1)
    assert np.all(V >= lower * (1 - 1e-12))


@pytest.mark.slow
def test_speed_bound_holds_on_the_sublevel_set(plant, mass):
    """States on the level set V = V_bar (velocity scaled along random directions) obey the speed bound.

    (24) is exactly quadratic in the velocity, V(q, s u) = a + b s + c s^2, so the level crossing
    along each direction comes from three batched evaluations instead of a root search; V at the
    crossing is evaluated once more to check it."""
    level = 150.0
    r = sublevel_radius(GAINS, mass.m_bar, arb(level))
    v = speed_bound(GAINS, arb(level), mass.m_low, r)
    rng = np.random.default_rng(2)
    Q, U, PH = [], [], []
    for _ in range(60):
        Q.append(QD + rng.uniform(-1, 1, 6) * np.minimum(r, W) / 4)
        u = rng.normal(size=6)
        U.append(u / np.linalg.norm(u))
        PH.append(rng.uniform(GAINS.phi_min, GAINS.phi_max))
    Q, U, PH = map(np.array, (Q, U, PH))
    V0, V1, Vm1 = (lyapunov_24(plant, GAINS, Q, s * U, QD, PH, plant.phi) - level for s in (0.0, 1.0, -1.0))
    inside = V0 < 0
    a, b, c = V0[inside], 0.5 * (V1 - Vm1)[inside], (0.5 * (V1 + Vm1) - V0)[inside]
    s = (-b + np.sqrt(b * b - 4 * a * c)) / (2 * c)  # the positive root (a < 0 < c)
    crossing = lyapunov_24(plant, GAINS, Q[inside], s[:, None] * U[inside], QD, PH[inside], plant.phi)
    np.testing.assert_allclose(crossing, level, rtol=1e-9)
    ratios = np.max(np.abs(s[:, None] * U[inside]) / v, axis=1)
    assert len(ratios) > 20
    assert max(ratios) <= 1.0
    assert max(ratios) > 0.2  # the bound is not vacuous


def _closed_loop_rate(plant, g, q, qdot, phi_hat):
    """(q', q'', phi_hat') of the continuous closed loop (23) (no clip, interior estimates)."""
    Y = st.gravity_regressor(plant, q)
    tau = lift_to_legs(st.jacobian(plant, q), bounded_wrench(Y, phi_hat, q - QD, qdot, g))
    return qdot, st.forward_dynamics(plant, q, qdot, tau), adaptive_rate(Y, q - QD, qdot, g)


@pytest.mark.slow
def test_dissipation_link_implies_v_dot_nonpositive(plant, mass):
    """Where the link holds, dV/dt along the closed loop (central differences of (24)) is <= 0."""
    from stewart.certify.inertia import xi_chi_bound
    xi = xi_chi_bound(plant, GAINS, QD, QD - W, QD + W, max_leaves=20, samples=30).xi_chi
    v = np.full(6, 0.4)
    assert np.all(dissipation_margin(GAINS, xi, v) >= 0)
    Q, Qdot, PHI = _states(150, 3, W, v, (GAINS.phi_min + 1, GAINS.phi_max - 1))
    h = 1e-6
    D, Ddot, DPH = map(np.array, zip(*(_closed_loop_rate(plant, GAINS, q, qd_, ph) for q, qd_, ph in zip(Q, Qdot, PHI))))
    Vp = lyapunov_24(plant, GAINS, Q + h * D, Qdot + h * Ddot, QD, PHI + h * DPH, plant.phi)
    Vm = lyapunov_24(plant, GAINS, Q - h * D, Qdot - h * Ddot, QD, PHI - h * DPH, plant.phi)
    scale = 1.0 + np.abs((Qdot * (GAINS.LD * Tanh(GAINS.KD * Qdot))).sum(axis=1))
    assert np.max((Vp - Vm) / (2 * h) / scale) <= 1e-6


def test_dissipation_link_fails_for_a_large_epsilon():
    """h_i(KD_i) = LD KD - eps LD^2 KD^2 / (4 LP1) < eps xi for eps = 500 (the `paper` value)."""
    g = table1_gains(LP1=1.5e4, LP2=1.5e4, LD=3e4, KD=0.2, epsilon=500.0)
    h = g.LD * g.KD - g.epsilon * g.LD ** 2 * g.KD ** 2 / (4 * g.LP1)
    dm = dissipation_margin(g, 2000.0, np.full(6, 0.1))
    assert np.all(dm < 0) and np.all(dm <= h - g.epsilon * 2000.0)


@pytest.mark.slow
def test_disturbance_speed_bounds_sampled_poses(plant, mass):
    d = np.array([1e3, -5e2, 1e3, 2e2, 1e3, -1e3])
    s = disturbance_speed(plant, plant, QD - W, QD + W, d, mass.m_low)
    rng = np.random.default_rng(4)
    sampled = 0.0
    for q in QD + rng.uniform(-W, W, (300, 6)):
        f = st.jacobian(plant, q).T @ d
        sampled = max(sampled, float(np.sqrt(f @ np.linalg.solve(st.mass_matrix(plant, q), f))))
    assert sampled <= s <= 3 * sampled


def test_disturbance_growth_and_level_closed_form():
    g = disturbance_growth([(2.0, 2.01, 100.0), (3.0, 3.5, 4.0)])
    assert float(g.mid()) == pytest.approx((0.01 * 100.0 + 0.5 * 4.0) / np.sqrt(2), rel=1e-14)
    V = sublevel_value(arb(100.0), g, 1e-6)
    assert float(V.mid()) == pytest.approx((10.0 + float(g.mid())) ** 2 * (1 + 1e-6), rel=1e-14)


def test_effective_gains_bound_the_law_on_the_set(plant):
    r, v = np.full(6, W), np.full(6, 0.3)
    eff = effective_gains(GAINS, r, v)
    Q, Qdot, _ = _states(500, 5, r, v, (GAINS.phi_min, GAINS.phi_max))
    for q, qd_ in zip(Q, Qdot):
        dq = q - QD
        assert np.all(np.abs(GAINS.LP1 * Tanh(GAINS.KP1 * dq)) <= eff.LP1)
        assert np.all(np.abs(GAINS.LP2 * Tanh(GAINS.KP2 * sig(dq, GAINS.alpha))) <= eff.LP2)
        assert np.all(np.abs(GAINS.LD * Tanh(GAINS.KD * qd_)) <= eff.LD)
    assert np.all(eff.LP1 < GAINS.LP1) and np.all(eff.LD < GAINS.LD)


def test_legs_within_stroke_against_sampled_lengths(plant):
    from dataclasses import replace
    L = np.array([st.leg_lengths(plant, q) for q in QD + np.random.default_rng(6).uniform(-W, W, (300, 6))])
    wide = replace(plant, stroke=(float(L.min()) - 0.05, float(L.max()) + 0.05))
    narrow = replace(plant, stroke=(float(L.min()) + 0.01, float(L.max()) + 0.05))
    assert legs_within_stroke(wide, QD - W, QD + W)[0]
    assert not legs_within_stroke(narrow, QD - W, QD + W)[0]  # a sampled pose is outside: never proven
    assert legs_within_stroke(plant, QD - W, QD + W) == (True, "the platform has no stroke limits")


def test_leg_length_bounds_of_one_leaf_and_of_the_grid_both_hold_the_sampled_lengths(plant):
    """The tracking chain proves the stroke with one mean-value leaf first and the grid only where that fails:
    both enclosures hold every sampled leg length (the box's corners among them), the grid's lies inside the
    single leaf's, and the single leaf's excess over the sampled range stays of the order of the box's curvature."""
    from stewart.certify.region import leg_length_bounds

    rng = np.random.default_rng(11)
    poses = QD + rng.uniform(-W, W, (400, 6))
    poses[:64] = QD + W * np.array([[(k >> i & 1) * 2 - 1 for i in range(6)] for k in range(64)])
    L = np.array([st.leg_lengths(plant, q) for q in poses])
    one, grid = leg_length_bounds(plant, QD - W, QD + W, 1), leg_length_bounds(plant, QD - W, QD + W)
    for lo, hi in (one, grid):
        assert lo <= L.min() and L.max() <= hi
    assert one[0] <= grid[0] and grid[1] <= one[1]
    assert one[1] - L.max() < 0.1 * (L.max() - L.min()) and L.min() - one[0] < 0.1 * (L.max() - L.min())
