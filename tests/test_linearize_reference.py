"""The closed loop's response to its reference against closed forms (the identity at DC, the second-order loop at
its natural frequency, perfect tracking with the feedforward), finite differences of the holding force, and the
nonlinear simulator's steady-state sine."""

import sys
from pathlib import Path

import numpy as np
import pytest

import stewart as st
from stewart.analysis.linearize import linearize
from stewart.design.tune import tune
from stewart.errors import ValidationError
from stewart.report.bode import reference_bode_figure, tracking_bandwidth
from stewart.simulation import build_controller, scenario_from_dict, simulate

sys.path.insert(0, str(Path(__file__).parent))
from test_design_tune import _set_point  # noqa: E402  (the simulator platform at a set point, four laws)


def _tuned(name, feedforward="none", bandwidth=2.0):
    """The set point with ``name``'s gains from tune at ``bandwidth``, linearised at q_d (estimate frozen)."""
    data = _set_point()
    sc = scenario_from_dict(data)
    res = tune(sc, name, bandwidth)
    table = next(c for c in data["controller"] if c["name"] == name)
    table.update(res.params)
    if feedforward != "none":
        table["feedforward"] = feedforward
    sc = scenario_from_dict(data)
    return sc, linearize(sc.model, sc.qd, build_controller(sc.controller(name)), adaptation="frozen",
                         fractional="drop")


@pytest.mark.parametrize("name", ["PD", "PID", "TCAC", "AC"])
def test_at_dc_the_pose_follows_the_reference_exactly(name):
    _, lin = _tuned(name)
    pose, _ = lin.reference_response([0.0])
    np.testing.assert_allclose(pose[0], np.eye(6), atol=1e-9)


def test_the_pd_loop_at_its_natural_frequency_is_the_second_order_closed_form():
    """Each axis is (K_d s + K_p) / (m s^2 + K_d s + K_p): at w_n its gain is sqrt(1 + 4 zeta^2) / (2 zeta)."""
    _, lin = _tuned("PD")
    pose, _ = lin.reference_response([2 * np.pi * 2.0])
    gain = np.sqrt(1 + 4 * 0.7**2) / (2 * 0.7)
    np.testing.assert_allclose(np.abs(np.diag(pose[0])), gain, rtol=1e-3)  # M is near diagonal here


def test_with_the_feedforward_the_model_is_tracked_at_every_frequency():
    _, lin = _tuned("PD", feedforward="reference")
    pose, _ = lin.reference_response(2 * np.pi * np.array([0.1, 1.0, 5.0, 30.0]))
    for p in pose:
        np.testing.assert_allclose(p, np.eye(6), atol=1e-9)


def test_the_force_at_dc_is_the_holding_force_moving_with_the_set_point():
    sc, lin = _tuned("AC")
    _, force = lin.reference_response([0.0])

    def hold(q):
        return np.linalg.solve(st.jacobian(sc.model, q).T, st.gravity(sc.model, q))
    h = 1e-6
    fd = np.column_stack([(hold(sc.qd + h * e) - hold(sc.qd - h * e)) / (2 * h) for e in np.eye(6)])
    np.testing.assert_allclose(force[0].real, fd, rtol=1e-5, atol=1e-4 * np.abs(fd).max())


def test_the_simulator_s_steady_sine_has_the_linear_gain_and_phase():
    """A 1 mm heave at 3 Hz through the nonlinear sampled loop at 0.1 ms: its steady amplitude and phase, fitted
    over the last second, are the linearisation's |H_q[Z, Z]| and arg within 1 % and 0.02 rad."""
    data = _set_point(period=1e-4, duration=3.0)
    sc0 = scenario_from_dict(data)
    res = tune(sc0, "PD", 2.0)
    w = 2 * np.pi * 3.0
    data["task"].pop("q0")
    data["task"].pop("qd")
    data["task"]["reference"] = {"type": "sine", "offset": [0.0] * 6, "amplitude": [0.0, 0.0, 1e-3, 0.0, 0.0, 0.0],
                                 "omega": [0.0, 0.0, w, 0.0, 0.0, 0.0], "phase": [0.0] * 6}
    data["controller"] = [{"name": "PD", "type": "pd", "KP": res.params["KP"], "KD": res.params["KD"]}]
    sc = scenario_from_dict(data)
    run = simulate(sc, "PD")
    assert run.status == "completed"
    last = run.t >= 2.0
    t, z = run.t[last], run.q[last, 2]
    basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    a, b, _ = np.linalg.lstsq(basis, z, rcond=None)[0]
    measured = (a + 1j * b) / 1e-3  # z = Re(H e^{j w t}) amplitude 1 mm: H = (a + j b) / A for a sine input
    lin = linearize(sc.model, np.zeros(6), build_controller(sc.controller("PD")))
    H = lin.reference_response([w])[0][0][2, 2]
    assert abs(abs(measured) - abs(H)) < 0.01 * abs(H)
    assert abs(np.angle(measured) - np.angle(H)) < 0.02


def test_the_open_loop_has_no_reference_and_the_figure_is_byte_stable(tmp_path):
    sc, lin = _tuned("PD")
    with pytest.raises(ValidationError) as err:
        linearize(sc.model, sc.qd).reference_response([1.0])
    assert err.value.field == "controller"
    with pytest.raises(ValidationError):
        lin.reference_response([-1.0])
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    reference_bode_figure(lin, a)
    reference_bode_figure(lin, b)
    assert a.read_bytes() == b.read_bytes() and a.stat().st_size > 20_000
    f = np.logspace(-2, 2, 400)
    pose, _ = lin.reference_response(2 * np.pi * f)
    bw = tracking_bandwidth(f, pose)
    mag = np.abs(pose[:, 2, 2])
    k = int(np.searchsorted(f, bw[2]))
    assert mag[k] < 1 / np.sqrt(2) <= mag[k - 1]  # the first point 3 dB down
