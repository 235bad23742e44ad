"""Reference trajectories: set point, sine and the MathWorks demo motion, each against an
independent truth (closed forms worked by hand, central differences of ``evaluate``, the rotation
identity through :func:`stewart.kinematics.rotation`)."""

import json
import math

import numpy as np
import pytest

from stewart.errors import ValidationError
from stewart.kinematics import euler_rate_matrix, rotation
from stewart.trajectory import Demo, SetPoint, Sine, smooth_ramp

EPS = np.finfo(float).eps


def central_difference(f, t, h):
    """(f(t + h) - f(t - h)) / 2h, for f returning an array of shape (n, 6)."""
    return (f(t + h) - f(t - h)) / (2 * h)


def derivative_errors(ref, t, h):
    """max |q' - D_h q| and max |q'' - D_h q'|, D_h the central difference of step h, and the scale of q', q''."""
    q_dot, q_ddot = ref.evaluate(t)[1:]
    fd_dot = central_difference(lambda s: ref.evaluate(s)[0], t, h)
    fd_ddot = central_difference(lambda s: ref.evaluate(s)[1], t, h)
    return (np.max(np.abs(q_dot - fd_dot)), np.max(np.abs(q_ddot - fd_ddot)),
            np.max(np.abs(q_dot)), np.max(np.abs(q_ddot)))


def demo_matrix(roll, pitch, yaw):
    """Rx(roll) Ry(pitch) Rz(yaw), written out here (not the code's builder)."""
    cr, sr, cp, sp, cy, sy = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw), math.sin(yaw)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rx @ Ry @ Rz


def demo_angles(t):
    """The demo's roll, pitch, yaw [rad] and their rates at time t."""
    s, c = math.sin(3 * t), math.cos(3 * t)
    return np.array([-0.3, 0.3, 0.3]) * s, np.array([-0.3, 0.3, 0.3]) * 3 * c


# ---------------------------------------------------------------- the evaluate contract

@pytest.mark.parametrize("ref", [SetPoint([0.1, 0, 0.2, 0, 0.1, 0]), Sine([0] * 6, [0.1] * 6, [2] * 6), Demo(),
                                 Demo(centred=False)], ids=["setpoint", "sine", "demo", "demo-literal"])
def test_evaluate_returns_three_contiguous_float64_arrays(ref):
    out = ref.evaluate([0.0, 0.25, 0.5])  # a list is array_like
    assert len(out) == 3
    for a in out:
        assert a.shape == (3, 6) and a.dtype == np.float64 and a.flags.c_contiguous
    assert all(a.shape == (0, 6) for a in ref.evaluate(np.empty(0)))
    json.dumps(ref.describe())  # JSON-ready
    assert ref.describe()["type"] == ref.type


@pytest.mark.parametrize("t", [[[0.0, 1.0]], 0.5, [0.0, float("nan")], [0.0, float("inf")], ["0.1"], [True, False]],
                         ids=["2-D", "scalar", "nan", "inf", "text", "bool"])
def test_evaluate_refuses_bad_times(t):
    with pytest.raises(ValidationError) as info:
        Sine([0] * 6, [0.1] * 6, [2] * 6).evaluate(t)
    assert info.value.field == "t"


def test_setpoint_is_constant_with_zero_derivatives():
    qd = np.array([0.3, 0.2, 0.6, 0.2, 0.5, 1.0])
    ref = SetPoint(qd)
    q, q_dot, q_ddot = ref.evaluate(np.linspace(0, 4, 9))
    assert np.array_equal(q, np.tile(qd, (9, 1)))
    assert not q_dot.any() and not q_ddot.any()
    assert ref.constant and not Sine([0] * 6, [0.1] * 6, [2] * 6).constant and not Demo().constant
    q[0, 0] = 99.0  # the caller owns its arrays: the reference does not change
    assert ref.evaluate([0.0])[0][0, 0] == 0.3
    assert ref.describe() == {"type": "setpoint", "qd": qd.tolist()}
    with pytest.raises(ValidationError) as info:
        SetPoint([0.0] * 5)
    assert info.value.field == "qd"


# ---------------------------------------------------------------- sine

SINE = Sine(offset=[0.1, -0.2, 0.05, 0.02, -0.03, 0.4], amplitude=[0.3, 0.2, 0.1, 0.15, 0.1, 0.2],
            omega=[2.0, 1.5, 3.0, 2.5, 1.0, 2.0], phase=[0.0, 0.3, -1.0, 2.0, 0.5, -0.2])


def test_sine_values_at_hand_picked_times():
    # X at omega t = pi/2: 0.1 + 0.3; rate 0; acceleration -0.3 * 4
    q, q_dot, q_ddot = SINE.evaluate([math.pi / 4])
    assert q[0, 0] == pytest.approx(0.4, abs=1e-15)
    assert q_dot[0, 0] == pytest.approx(0.0, abs=1e-15)
    assert q_ddot[0, 0] == pytest.approx(-1.2, abs=1e-15)
    # Y at t = 0: -0.2 + 0.2 sin(0.3), rate 0.2 * 1.5 cos(0.3), acceleration -0.2 * 2.25 sin(0.3)
    q, q_dot, q_ddot = SINE.evaluate([0.0])
    assert q[0, 1] == pytest.approx(-0.2 + 0.2 * math.sin(0.3), abs=1e-15)
    assert q_dot[0, 1] == pytest.approx(0.3 * math.cos(0.3), abs=1e-15)
    assert q_ddot[0, 1] == pytest.approx(-0.45 * math.sin(0.3), abs=1e-15)
    assert Sine([1] * 6, [2] * 6, [3] * 6).describe()["phase"] == [0.0] * 6


def test_sine_derivatives_match_central_differences():
    # step 1e-5: truncation h^2/6 |q'''| <= 1e-10/6 * 0.1 * 27 ~ 5e-11 (|q''''| as much for q''),
    # rounding ~ eps |q| / h ~ 1e-16 * 0.6 / 1e-5 ~ 1e-11: the error is far below 1e-9
    t = np.random.default_rng(3).uniform(0, 10, 200)
    e1, e2, scale1, scale2 = derivative_errors(SINE, t, 1e-5)
    assert e1 < 1e-9 and e2 < 1e-9
    assert scale1 > 0.3 and scale2 > 0.5  # the derivatives are not trivially zero


@pytest.mark.parametrize("key, value", [("offset", [0.0] * 5), ("amplitude", [0.0] * 7), ("omega", [[1.0] * 6]),
                                        ("phase", [0, 0, 0, 0, 0, float("nan")]), ("amplitude", ["a"] * 6)])
def test_sine_refuses_bad_vectors(key, value):
    args = {"offset": [0.0] * 6, "amplitude": [0.1] * 6, "omega": [1.0] * 6}
    args[key] = value
    with pytest.raises(ValidationError) as info:
        Sine(**args)
    assert info.value.field == key


def test_sine_refuses_overflowing_acceleration():
    with pytest.raises(ValidationError) as info:
        Sine([0.0] * 6, [1e200] * 6, [1e60] * 6)
    assert info.value.field == "omega" and "omega**2" in str(info.value)


# ---------------------------------------------------------------- the smooth ramp

def test_ramp_starts_and_ends_at_rest_exactly():
    for ramp in (1.0, 0.3, 2.5):
        s, s_dot, s_ddot = smooth_ramp(np.array([0.0, ramp, 2 * ramp, -1.0]), ramp)
        assert s.tolist() == [0.0, 1.0, 1.0, 0.0]
        assert s_dot.tolist() == [0.0, 0.0, 0.0, 0.0] and s_ddot.tolist() == [0.0, 0.0, 0.0, 0.0]


def test_ramp_midpoint_values_by_hand():
    # x = 1/2: s = 10/8 - 15/16 + 6/32 = 1/2; s' = 30 (1/4)(1/4) / ramp; s'' = 0 by symmetry
    s, s_dot, s_ddot = smooth_ramp([1.0], 2.0)
    assert s[0] == 0.5 and s_dot[0] == pytest.approx(1.875 / 2.0, rel=1e-15) and abs(s_ddot[0]) < 1e-15


def test_ramp_is_continuous_through_its_ends():
    # from inside, s'' -> 0 like 60 x (1 - x) (1 - 2x) / ramp^2, x = t / ramp: within eps of an end it is
    # below 60 eps / ramp^3
    ramp, eps = 0.7, 1e-9
    s, s_dot, s_ddot = smooth_ramp(np.array([eps, ramp - eps, ramp + eps]), ramp)
    assert s[0] < 1e-20 and s_dot[0] < 1e-15 and abs(s_ddot[0]) < 60 * eps / ramp**3
    assert abs(s[1] - 1.0) < 1e-15 and abs(s_dot[1]) < 1e-15 and abs(s_ddot[1]) < 60 * eps / ramp**3
    assert (s[2], s_dot[2], s_ddot[2]) == (1.0, 0.0, 0.0)


def test_ramp_derivatives_match_central_differences():
    # step 1e-6 on a polynomial of degree 5: truncation h^2/6 |s'''| <= 1e-12/6 * 60/ramp^3 ~ 3e-11
    ramp, h = 0.7, 1e-6
    t = np.linspace(0.01, ramp - 0.01, 50)
    s, s_dot, s_ddot = smooth_ramp(t, ramp)
    fd_dot = (smooth_ramp(t + h, ramp)[0] - smooth_ramp(t - h, ramp)[0]) / (2 * h)
    fd_ddot = (smooth_ramp(t + h, ramp)[1] - smooth_ramp(t - h, ramp)[1]) / (2 * h)
    assert np.max(np.abs(s_dot - fd_dot)) < 1e-8 and np.max(np.abs(s_ddot - fd_ddot)) < 1e-7
    assert np.all(np.diff(s) > 0) and np.max(s_dot) > 1.0


# ---------------------------------------------------------------- the demo

def test_demo_literal_values_by_hand():
    t = math.pi / 6  # 3t = pi/2: sin 1, cos 0
    q, q_dot, q_ddot = Demo(centred=False).evaluate([t])
    roll, pitch, yaw = -0.3, 0.3, 0.3
    # Ry(g) Rx(b) Rz(d) = Rx(r) Ry(p) Rz(y), element by element: R[1,2] = -sin b = -sin r cos p,
    # R[0,2] / R[2,2] = tan g = sin p / (cos r cos p), R[1,0] / R[1,1] = tan d
    sr, cr, sp, cp, sy, cy = math.sin(roll), math.cos(roll), math.sin(pitch), math.cos(pitch), math.sin(yaw), math.cos(yaw)
    beta = math.asin(sr * cp)
    gamma = math.atan2(sp, cr * cp)
    delta = math.atan2(sr * sp * cy + cr * sy, cr * cy - sr * sp * sy)
    expected = [0.5, 0.0, 1.25, beta, gamma, delta]  # Z = 3 + 0.25 above the base, home 2.0 m up
    assert np.allclose(q[0], expected, rtol=0, atol=1e-15)
    assert np.allclose(q_dot[0, :3], [0.0, -0.75, 0.0], rtol=0, atol=1e-15)
    assert np.allclose(q_ddot[0, :3], [-4.5, 0.0, -2.25], rtol=0, atol=1e-15)
    # at the stationary point of the angles (3t = pi/2) the angular velocity is zero
    assert np.max(np.abs(q_dot[0, 3:])) < 1e-15


@pytest.mark.parametrize("t, sign", [(0.0, 1.0), (math.pi / 3, -1.0)])  # 3t = 0 or pi: sin 0, cos +-1
def test_demo_literal_at_zero_angles_by_hand(t, sign):
    q, q_dot, q_ddot = Demo(centred=False).evaluate([t])
    assert np.allclose(q[0], [0, 0.25 * sign, 1.0, 0, 0, 0], rtol=0, atol=1e-15)
    # at zero angles both rate maps are the identity, so theta' = [roll', pitch', yaw'] = 0.9 cos(3t) [-1, 1, 1]
    assert np.allclose(q_dot[0], sign * np.array([1.5, 0, 0.75, -0.9, 0.9, 0.9]), rtol=0, atol=1e-15)
    # the angles' own accelerations vanish (sin 3t = 0); what is left is quadratic in the rates, so
    # the same at both times: omega' = p' r' e_z - y' r' e_y + y' p' e_x = [0.81, 0.81, -0.81] (the
    # rotating axes, worked by hand); stewart's E' theta' at zero angles is
    # delta' gamma' e_x - delta' beta' e_y - beta' gamma' e_z = [0.81] * 3, so
    # theta'' = omega' - E' theta' = [0, 0, -1.62]
    assert np.allclose(q_ddot[0], [0, -2.25 * sign, 0, 0, 0, -1.62], rtol=0, atol=1e-14)


def test_demo_angles_satisfy_the_rotation_identity():
    t = np.random.default_rng(7).uniform(0, 10, 400)
    q = Demo(centred=False).evaluate(t)[0]
    worst = 0.0
    for tk, qk in zip(t, q):
        phi, _ = demo_angles(tk)
        worst = max(worst, np.max(np.abs(rotation(qk[3:]) - demo_matrix(*phi))))
    assert worst < 1e-12


def test_demo_angle_rates_give_the_demo_angular_velocity():
    # the same motion in either parametrisation: E(theta) theta' = the demo's omega, which is
    # roll' e_x + pitch' Rx(roll) e_y + yaw' Rx(roll) Ry(pitch) e_z
    t = np.random.default_rng(8).uniform(0, 10, 100)
    q, q_dot, _ = Demo(centred=False).evaluate(t)
    for tk, qk, vk in zip(t, q, q_dot):
        (r, p, _y), rate = demo_angles(tk)
        Rx, Rxy = demo_matrix(r, 0, 0), demo_matrix(r, p, 0)
        omega = rate[0] * np.array([1, 0, 0]) + rate[1] * Rx[:, 1] + rate[2] * Rxy[:, 2]
        assert np.max(np.abs(euler_rate_matrix(qk[3:]) @ vk[3:] - omega)) < 1e-14


@pytest.mark.parametrize("centred", [False, True])
def test_demo_derivatives_match_central_differences(centred):
    # step 3e-6: truncation h^2/6 |q''''| <= 1.5e-12 * 400 = 6e-10, with |q'''|, |q''''| < 400 (the
    # motion's 81 * 0.5, the ramp's s'''' <= 360 / ramp^4 times |q| <= 0.5, and the cross terms);
    # rounding ~ eps |q'| / h ~ 2e-16 * 7.5 / 3e-6 ~ 5e-10. Together well below 1e-8. Times within
    # 10 h of t = 0 or t = ramp are left out: s''' jumps there.
    h = 3e-6
    t = np.random.default_rng(11).uniform(0, 4, 300)
    t = t[(np.abs(t) > 10 * h) & (np.abs(t - 1.0) > 10 * h)]
    e1, e2, scale1, scale2 = derivative_errors(Demo(centred=centred), t, h)
    assert e1 < 1e-8 and e2 < 1e-8
    assert scale1 > 1.0 and scale2 > 3.0


def test_demo_centred_starts_at_rest_at_home():
    for ramp in (1.0, 0.25):
        q, q_dot, q_ddot = Demo(centred=True, ramp=ramp).evaluate([0.0])
        assert not q.any() and not q_dot.any() and not q_ddot.any()


def test_demo_centred_is_the_literal_motion_about_home_times_the_ramp():
    ramp = 1.0
    t = np.array([0.5, 1.0, 1.7, 3.2])  # s(0.5) = 1/2 (by hand); s = 1 from t = ramp
    centred = Demo(centred=True, ramp=ramp).evaluate(t)
    literal = Demo(centred=False).evaluate(t)
    about_home = literal[0] - [0, 0, 1.0, 0, 0, 0]  # the literal centre is 3 - 2 = 1 m above home
    assert np.allclose(centred[0][0], 0.5 * about_home[0], rtol=0, atol=1e-15)
    assert np.allclose(centred[0][1:], about_home[1:], rtol=0, atol=1e-15)
    for k in (1, 2):  # the rates, unchanged once the ramp is over
        assert np.allclose(centred[k][1:], literal[k][1:], rtol=0, atol=1e-15)
    assert Demo(centred=False, home_height=2.5).evaluate([0.0])[0][0, 2] == pytest.approx(0.5, abs=1e-15)


def test_demo_centred_is_twice_differentiable_through_the_ramp_end():
    # either side of t = ramp, q'' differs by at most 2 dt |q'''| (|q'''| < 200); a ramp whose s''
    # did not vanish at its end (a cubic smoothstep has s''(1) = -6 / ramp^2) would jump by ~ 3
    ramp, dt = 1.0, 1e-7
    before, after = (Demo(ramp=ramp).evaluate([ramp + d]) for d in (-dt, dt))
    for k in range(3):
        assert np.max(np.abs(before[k] - after[k])) < 2 * dt * 200


@pytest.mark.parametrize("kwargs, field", [({"ramp": 0.0}, "ramp"), ({"ramp": -1.0}, "ramp"),
                                           ({"ramp": float("inf")}, "ramp"), ({"ramp": 1e-200}, "ramp"),
                                           ({"ramp": "1"}, "ramp"), ({"centred": 1}, "centred"),
                                           ({"home_height": float("nan")}, "home_height")])
def test_demo_refuses_bad_parameters(kwargs, field):
    with pytest.raises(ValidationError) as info:
        Demo(**kwargs)
    assert info.value.field == field


def test_demo_describes_itself():
    assert Demo(ramp=0.5).describe() == {"type": "demo", "centred": True, "ramp": 0.5}
    assert Demo(centred=False).describe() == {"type": "demo", "centred": False, "home_height": 2.0}


@pytest.mark.parametrize("ref", [Demo(), Demo(centred=False), Demo(ramp=0.3), Demo(centred=False, home_height=2.5)],
                         ids=["centred", "literal", "short-ramp", "literal-higher-home"])
def test_the_demo_in_c_is_its_numpy_form_to_rounding(ref):
    """The simulator and an exported controller evaluate the demo with the C core; its NumPy form (the Euler
    conversion solved with numpy.linalg) is the oracle: equal to a few units in the last place."""
    t = np.linspace(0.0, 10.0, 2001)
    for got, want in zip(ref.evaluate(t), ref.numpy_motion(t)):
        np.testing.assert_allclose(got, want, rtol=0, atol=4 * np.finfo(float).eps * np.max(np.abs(want)))
    assert not np.array_equal(ref.evaluate(t)[2], np.zeros((t.size, 6)))
