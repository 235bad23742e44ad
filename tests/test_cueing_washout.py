"""The classical washout's pieces against closed forms: each filter's step and ramp response, the tilt's limits,
the delivered specific force against finite differences, and the whole chain's steady states."""

from __future__ import annotations

import numpy as np
import pytest

from stewart.cueing import VehicleLog, WashoutParams, classical_washout, delivered, washout_params_from_dict
from stewart.cueing.washout import rate_limited, rotation_system, run_channels, tilt_system, translation_system
from stewart.errors import ValidationError
from stewart.kinematics.rotation import rotations

T = np.arange(0.0, 8.0, 0.01)


def test_order_2_translation_step_and_ramp_are_the_closed_forms():
    """x = a / (s + w)^2 at zeta = 1: a step a0 gives a0 / w^2 (1 - e^-wt (1 + wt)), a ramp c t gives
    c (t / w^2 - 2 / w^3 + e^-wt (t / w^2 + 2 / w^3)); the velocity and acceleration outputs are their derivatives."""
    w, a0, c = 2.0, 1.5, 0.7
    y = run_channels([translation_system(2, w, 1.0, 1.0)], np.full((len(T), 1), a0), T)
    e = np.exp(-w * T)
    np.testing.assert_allclose(y[:, 0], a0 / w**2 * (1 - e * (1 + w * T)), atol=1e-12)
    np.testing.assert_allclose(y[:, 1], a0 * T * e, atol=1e-12)
    np.testing.assert_allclose(y[:, 2], a0 * e * (1 - w * T), atol=1e-12)
    y = run_channels([translation_system(2, w, 1.0, 1.0)], (c * T)[:, None], T)
    np.testing.assert_allclose(y[:, 0], c * (T / w**2 - 2 / w**3 + e * (T / w**2 + 2 / w**3)), atol=1e-12)


def test_order_3_translation_step_comes_back_to_rest():
    """x = a0 / ((s + w)^2 (s + b)) for a step: A (e^-bt - e^-wt) + C t e^-wt, A = 1 / (w - b)^2, C = 1 / (b - w);
    no standing offset, unlike order 2."""
    w, b, a0 = 2.5, 0.5, 2.0
    t = np.arange(0.0, 40.0, 0.01)
    y = run_channels([translation_system(3, w, 1.0, b)], np.full((len(t), 1), a0), t)
    A, C = 1 / (w - b) ** 2, 1 / (b - w)
    np.testing.assert_allclose(y[:, 0], a0 * (A * (np.exp(-b * t) - np.exp(-w * t)) + C * t * np.exp(-w * t)),
                               atol=1e-12)
    assert abs(y[-1, 0]) < 1e-7 * a0


def test_rotation_and_tilt_filters_are_the_closed_forms():
    w, r0 = 1.3, 0.2
    y = run_channels([rotation_system(1, w, 1.0)], np.full((len(T), 1), r0), T)  # angle = r0 / w (1 - e^-wt), rate r0 e^-wt
    np.testing.assert_allclose(y[:, 0], r0 / w * (1 - np.exp(-w * T)), atol=1e-12)
    np.testing.assert_allclose(y[:, 1], r0 * np.exp(-w * T), atol=1e-12)
    y = run_channels([rotation_system(2, w, 1.0)], np.full((len(T), 1), r0), T)  # angle = r0 s / (s + w)^2 / s = r0 t e^-wt
    np.testing.assert_allclose(y[:, 0], r0 * T * np.exp(-w * T), atol=1e-12)
    y = run_channels([tilt_system(w, 1.0)], np.ones((len(T), 1)), T)  # 1 - e^-wt (1 + wt)
    np.testing.assert_allclose(y[:, 0], 1 - np.exp(-w * T) * (1 + w * T), atol=1e-12)


def test_the_tilts_rate_and_acceleration_limits_hold_and_it_reaches_its_target():
    h, rate, acc = 0.01, 0.05, 0.2
    target = np.zeros((1500, 2))
    target[100:, 0] = 0.3
    target[200:, 1] = -0.1
    target[900:, 1] = 0.05 * np.sin(np.arange(600) * 0.05)
    y, acted = rate_limited(target, rate, acc, h)
    w = np.diff(y, axis=0) / h
    assert np.all(np.abs(w) <= rate * (1 + 1e-12))
    assert np.all(np.abs(np.diff(w, axis=0)) <= acc * h * (1 + 1e-9))
    assert abs(y[899, 0] - 0.3) < 1e-9 and abs(y[899, 1] + 0.1) < 1e-9  # reached, without overshoot beyond rounding
    assert np.all(y[:899, 0] <= 0.3 + 1e-12) and acted[101:110, 0].all()


def test_the_tilts_smoothing_keeps_its_limits_and_bounds_its_jerk():
    """``tilt.smoothing = w``: the limited tilt passes w^2 / (s + w)^2, whose impulse response is positive with unit
    area, so the rate and the angular acceleration keep their limits, and the jerk is at most 2 w / e times the
    acceleration limit (the response's total variation; here with the sampling's slack w h), where the limits alone
    let it reach acceleration_limit / h or more. The steady tilt is the unsmoothed one."""
    t = np.arange(0.0, 30.0, 0.01)
    f = np.tile([0.0, 0.0, 9.80665], (len(t), 1))
    f[(t >= 1.0) & (t < 12.0), 0] = 2.0
    f[t >= 6.0, 1] = -1.5
    base = WashoutParams()
    tl = base.tilt
    w = 5.0
    smooth = base.model_copy(update={"tilt": tl.model_copy(update={"smoothing": w})})
    raw, soft = (classical_washout(_log(t, f), p, 9.81).tilt for p in (base, smooth))
    h = 0.01

    def derivatives(y):
        return [np.abs(np.diff(y, n, axis=0)).max() / h**n for n in (1, 2, 3)]

    rate, acc, jerk = derivatives(soft)
    assert rate <= tl.rate_limit * (1 + 1e-9) and acc <= tl.acceleration_limit * (1 + w * h)
    assert jerk <= 2 * w / np.e * tl.acceleration_limit * (1 + w * h)
    raw_jerk = derivatives(raw)[2]
    assert raw_jerk >= tl.acceleration_limit / h * (1 - 1e-9) > 10 * jerk
    np.testing.assert_allclose(soft[-1], raw[-1], atol=1e-9)


def _log(t, f=None, omega=None):
    f0 = np.tile([0.0, 0.0, 9.80665], (len(t), 1)) if f is None else f
    return VehicleLog("test", t, f0, np.zeros((len(t), 3)) if omega is None else omega)


def test_at_rest_the_platform_stays_at_home():
    cue = classical_washout(_log(T), WashoutParams(), 9.81)
    assert np.array_equal(cue.q, np.zeros_like(cue.q))
    np.testing.assert_array_equal(cue.f_demanded, np.tile([0.0, 0.0, 9.81], (len(T), 1)))


def test_a_sustained_acceleration_ends_delivered_by_the_tilt_alone():
    """A step of f_x: once the filters settle, the tilt delivers k_f f_x through gravity (g sin|gamma| = k_f f_x),
    the translation has washed out (order 3), and the eye point feels the demanded force."""
    t = np.arange(0.0, 60.0, 0.01)
    f = np.tile([0.0, 0.0, 9.80665], (len(t), 1))
    f[t >= 1.0, 0] = 2.0
    params = WashoutParams()
    cue = classical_washout(_log(t, f), params, 9.81)
    k = params.specific_force.scale[0]
    assert cue.q[-1, 4] == pytest.approx(-np.arcsin(k * 2.0 / 9.81), abs=1e-9)
    np.testing.assert_allclose(cue.f_tilt[-1, 0], k * 2.0, atol=1e-9)
    q = cue.q[-3:]
    f_end, _ = delivered(q, np.zeros_like(q), np.zeros_like(q), cue.eye_point, 9.81)
    np.testing.assert_allclose(f_end[-1, 0], k * 2.0, atol=1e-6)
    # the eye point has come back (the platform's reference point sits where the tilt about the eye puts it)
    eye = q[-1, :3] + rotations(q[-1:, 3:])[0] @ cue.eye_point - cue.eye_point
    np.testing.assert_allclose(eye, 0.0, atol=2e-3)


def test_the_delivered_force_and_rate_are_the_finite_differences_of_the_eye_points_motion():
    rng = np.random.default_rng(5)
    amp, w, ph = rng.uniform(0.02, 0.2, 6), rng.uniform(0.5, 3.0, 6), rng.uniform(0, 6, 6)
    t = np.linspace(0.5, 3.0, 60)
    q = amp * np.sin(w * t[:, None] + ph)
    qd = amp * w * np.cos(w * t[:, None] + ph)
    qdd = -amp * w**2 * np.sin(w * t[:, None] + ph)
    eye = np.array([0.1, -0.2, 0.8])
    f, omega = delivered(q, qd, qdd, eye, 9.81)

    def eye_at(s):
        qs = amp * np.sin(w * s[:, None] + ph)
        return qs[:, :3] + np.einsum("nij,j->ni", rotations(qs[:, 3:]), eye), rotations(qs[:, 3:])

    h = 1e-4
    (p_m, _), (p_0, R), (p_p, _) = eye_at(t - h), eye_at(t), eye_at(t + h)
    a = (p_p - 2 * p_0 + p_m) / h**2
    np.testing.assert_allclose(f, np.einsum("nji,nj->ni", R, a + [0, 0, 9.81]), atol=2e-5)
    (_, R_m), (_, R_p) = eye_at(t - h), eye_at(t + h)
    skew = np.einsum("nji,njk->nik", R, (R_p - R_m) / (2 * h))  # R^T R' = [omega_body]x
    np.testing.assert_allclose(omega, np.stack([skew[:, 2, 1], skew[:, 0, 2], skew[:, 1, 0]], axis=1), atol=1e-7)


def test_parameters_are_checked_by_name():
    with pytest.raises(ValidationError, match=r"tilt\.zeta"):
        washout_params_from_dict({"tilt": {"zeta": 0.5}}, "p.toml")
    with pytest.raises(ValidationError, match=r"translation\.omga.*omega_n"):
        washout_params_from_dict({"translation": {"omga": 1.0}}, "p.toml")
    with pytest.raises(ValidationError, match=r"translation\.order"):
        washout_params_from_dict({"translation": {"order": 4}}, "p.toml")
    params = washout_params_from_dict({"specific_force": {"limit": [8.0, 8.0, 3.0]}}, "p.toml")
    with pytest.raises(ValidationError, match=r"specific_force\.limit.*g\^2"):
        classical_washout(_log(T), params, 9.81)
