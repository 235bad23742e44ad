"""The a-priori force bound (39) and its row-wise form, against the control law (17) itself."""

import dataclasses
import json

import numpy as np
import pytest
from conftest import random_poses

import stewart as st
from stewart.analysis.bounds import force_bound, force_bound_along, force_bound_over_box
from stewart.control.gains import BoundedGains
from stewart.control.laws import bounded_wrench, lift_to_legs

RTOL = 1e-12


def _gains(**kw):
    base = dict(LP1=1e6, LP2=1e6, LD=4.5e4, KP1=1, KP2=1, KD=1, alpha=0.6, Gamma=5, epsilon=500,
                phi_min=[1000, 62, 31], phi_max=[1300, 108, 72], phi0=[1000, 62, 31])
    base.update(kw)
    return BoundedGains(**base)


def _uneven_gains():
    rng = np.random.default_rng(7)
    return _gains(LP1=rng.uniform(1e4, 1e6, 6), LP2=rng.uniform(0, 1e6, 6), LD=rng.uniform(1e4, 1e5, 6),
                  KP1=rng.uniform(0.2, 5, 6), KP2=rng.uniform(0.2, 5, 6), KD=rng.uniform(0.1, 3, 6))


def _law_tau(platform, q, dq, qdot, phi_hat, g):
    """(17): tau = J^-T [Y phi_hat - LP1 Tanh(KP1 dq) - LP2 Tanh(KP2 sig(dq)^alpha) - LD Tanh(KD q')]."""
    w = bounded_wrench(st.gravity_regressor(platform, q), phi_hat, dq, qdot, g)
    return lift_to_legs(st.jacobian(platform, q), w)


@pytest.mark.parametrize("gains", [_gains(), _uneven_gains()], ids=["table1", "uneven"])
def test_bound_never_below_the_control_law(platform, gains):
    rng = np.random.default_rng(3)
    Q = random_poses(60, seed=11)
    worst_ratio = 0.0
    for q in Q:
        b39, row = force_bound(platform, q, gains)
        for _ in range(8):
            scale = rng.choice([0.01, 1.0, 1e3])  # inside the tanh's linear range, around it, saturated
            dq = rng.uniform(-1, 1, 6) * scale
            qdot = rng.uniform(-1, 1, 6) * scale
            phi_hat = rng.uniform(gains.phi_min, gains.phi_max)
            tau = _law_tau(platform, q, dq, qdot, phi_hat, gains)
            assert np.all(np.abs(tau) <= row * (1 + RTOL))
            assert np.abs(tau).max() <= b39 * (1 + RTOL)
            worst_ratio = max(worst_ratio, float(np.max(np.abs(tau) / row)))
    assert worst_ratio > 0.3  # the states reach a fair part of the bound: the check is not vacuous


def test_rowwise_never_above_bound39_along_a_trajectory(platform):
    g = _uneven_gains()
    Q = random_poses(200, seed=5, trans=0.4, rot=0.4)
    along = force_bound_along(platform, Q, g)
    assert along.bound39.shape == (200,) and along.rowwise.shape == (200, 6)
    assert np.all(along.rowwise.max(axis=1) <= along.bound39 * (1 + RTOL))
    for k in (0, 77, 199):  # the batch (compiled facade when present) agrees with one pose at a time
        one = force_bound(platform, Q[k], g)
        np.testing.assert_allclose(along.bound39[k], one.bound39, rtol=1e-10)
        np.testing.assert_allclose(along.rowwise[k], one.rowwise, rtol=1e-10)


def test_rowwise_matches_a_loop_oracle():
    p = st.presets.mathworks()
    g = _uneven_gains()
    q = np.array([0.1, -0.05, 0.2, 0.1, -0.1, 0.3])
    JinvT = np.linalg.inv(st.jacobian(p, q).T)
    Y = st.gravity_regressor(p, q)
    rows = []
    for i in range(6):
        s = 0.0
        for j in range(6):
            yj = sum(abs(Y[j, k]) * g.phi_max[k] for k in range(3))
            s += abs(JinvT[i, j]) * (yj + g.LP1[j] + g.LP2[j] + g.LD[j])
        rows.append(s)
    b39 = np.abs(JinvT).sum(axis=1).max() * (np.abs(Y).sum(axis=1).max() * 1300 + (g.LP1 + g.LP2 + g.LD).max())
    got = force_bound(p, q, g)
    np.testing.assert_allclose(got.rowwise, rows, rtol=1e-13)
    np.testing.assert_allclose(got.bound39, b39, rtol=1e-13)


def test_rowwise_attained_without_gravity(platform):
    """Hand-made case: with g = 0 (Y = 0) and every tanh saturated with the sign of (J^-T)_ij,
    the control law reaches the row-wise bound of leg i exactly; with equal L on all axes the
    largest row-wise bound is (39)."""
    p0 = dataclasses.replace(platform, gravity=0.0)
    g = _gains(LP1=2e5, LP2=3e5, LD=5e4)
    q = np.array([0.05, -0.1, 0.1, 0.05, 0.1, -0.2])
    JinvT = np.linalg.inv(st.jacobian(p0, q).T)
    b39, row = force_bound(p0, q, g)
    np.testing.assert_allclose(row, np.abs(JinvT).sum(axis=1) * 5.5e5, rtol=1e-13)
    np.testing.assert_allclose(b39, row.max(), rtol=1e-13)
    for i in range(6):
        s = np.sign(JinvT[i])
        dq = qdot = -1e4 * s  # each term -L Tanh(K x) = +L s_j exactly in floating point
        tau = _law_tau(p0, q, dq, qdot, g.phi0, g)
        np.testing.assert_allclose(abs(tau[i]), row[i], rtol=1e-12)


def test_bound_over_box_reports_a_consistent_worst_pose():
    p = st.presets.mathworks()
    g = _gains()
    center, half = np.zeros(6), np.array([0.2, 0.2, 0.2, 0.2, 0.2, 0.3])
    res = force_bound_over_box(p, center, half, g, samples=300, seed=0)
    json.dumps(res, allow_nan=False)
    assert "lower estimate" in res["note"]
    for key, field in (("q_worst_bound39", "bound39_max"), ("q_worst_rowwise", "rowwise_max")):
        qw = np.array(res[key])
        assert np.all(qw >= center - half - 1e-12) and np.all(qw <= center + half + 1e-12)
    np.testing.assert_allclose(force_bound(p, res["q_worst_bound39"], g).bound39, res["bound39_max"], rtol=1e-12)
    rw = force_bound(p, res["q_worst_rowwise"], g).rowwise
    np.testing.assert_allclose(rw.max(), res["rowwise_max"], rtol=1e-12)
    assert int(np.argmax(rw)) + 1 == res["leg_worst_rowwise"]
    assert res["rowwise_max"] <= res["bound39_max"] * (1 + RTOL)
    # never below the bound at the centre, and (up to sampling error) not below fresh samples
    assert res["bound39_max"] >= force_bound(p, center, g).bound39
    fresh = np.random.default_rng(99).uniform(center - half, center + half, (200, 6))
    along = force_bound_along(p, fresh, g)
    assert along.bound39.max() <= res["bound39_max"] * 1.02
    assert along.rowwise.max() <= res["rowwise_max"] * 1.02


def test_singular_jacobian_gives_inf(monkeypatch):
    import stewart.analysis.bounds as b

    p = st.presets.mathworks()
    monkeypatch.setattr(b, "jacobian", lambda platform, q: np.zeros((6, 6)))
    b39, row = b.force_bound(p, np.zeros(6), _gains())
    assert b39 == np.inf and np.all(row == np.inf)


def test_numpy_fallback_agrees_with_the_batch_path(monkeypatch):
    import sys

    p = st.presets.mathworks()
    g = _uneven_gains()
    Q = random_poses(20, seed=6)
    batch = force_bound_along(p, Q, g)
    monkeypatch.delattr(st, "fast", raising=False)
    monkeypatch.setitem(sys.modules, "stewart.fast", None)  # import stewart.fast now fails
    loop = force_bound_along(p, Q, g)
    np.testing.assert_allclose(loop.bound39, batch.bound39, rtol=1e-10)
    np.testing.assert_allclose(loop.rowwise, batch.rowwise, rtol=1e-10)


def test_terminal_pd_bound_uses_the_known_gravity_and_bounds_what_it_commands():
    """The terminal PD (tpd) commands the model's exact G; its bound must use the model's masses.
    Its raw gains carry a placeholder phi_max, with which the 'bound' falls below the real force."""
    from stewart.analysis import force_bound as float_bound
    from stewart.control import BoundedController
    from stewart.control.gains import BoundedGains
    p = st.presets.mathworks()
    g = BoundedGains(LP1=10.0, LP2=10.0, LD=10.0, KP1=1, KP2=1, KD=0.2, alpha=0.6, Gamma=0.0, epsilon=0.0,
                     phi_min=[1, 1, 1], phi_max=[1, 1, 1], phi0=[1, 1, 1])
    ctrl = BoundedController("tpd", g, adaptive=False, type="tpd")
    rng = np.random.default_rng(3)
    for q in rng.uniform(-0.2, 0.2, (20, 6)):
        ctrl.reset(p, q, np.zeros(6), 1e-3)
        tau = np.abs(ctrl.step(0.0, q, rng.uniform(-1, 1, 6)))
        assert np.all(tau <= float_bound(p, q, ctrl.bound_gains(p)).rowwise * (1 + 1e-12))
    assert np.any(tau > float_bound(p, q, g).rowwise)  # the placeholder understates the gravity term
