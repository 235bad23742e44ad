"""Model-predictive cueing: its prediction model against an independent discretisation, the placement's Jacobian
against finite differences, a sustained acceleration delivered by tilt within the stroke, and its refusals."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from stewart.cueing import VehicleLog, WashoutParams, check_motion, washout_params_from_dict
from stewart.cueing.mpc import TH, W, mpc_cueing, placement, prediction_model
from stewart.errors import ValidationError
from stewart.platform.toml_file import load_platform
from stewart.trajectory.table import Table

PLATFORM = load_platform(Path(__file__).parents[1] / "src" / "stewart" / "scenarios" / "platforms" / "simulator.toml")


def test_the_prediction_model_is_scipys_zero_order_hold_discretisation():
    from scipy.signal import cont2discrete

    A, B, Ad, Bd, Cy = prediction_model(WashoutParams(), 9.81, 0.1)
    Ad2, Bd2, *_ = cont2discrete((A, B, np.eye(len(A)), np.zeros(B.shape)), 0.1, method="zoh")
    np.testing.assert_allclose(Ad, Ad2, rtol=0, atol=1e-12)
    np.testing.assert_allclose(Bd, Bd2, rtol=0, atol=1e-12)
    # a held tilt: the perceived force settles at g times it (the otoliths' unit gain), the canals at nothing
    x = np.zeros(len(A))
    x[TH] = [0.01, -0.02, 0.0]
    for _ in range(2000):
        x = Ad @ x
    np.testing.assert_allclose(Cy @ x, [9.81 * 0.02, 9.81 * 0.01, 0.0, 0.0, 0.0, 0.0], atol=1e-9)


def test_the_stacked_prediction_is_the_model_stepped_one_period_at_a_time():
    """x_k = Phi_k x0 + Gamma_k U, the condensed form the optimisation uses, against x_(k+1) = Ad x_k + Bd u_k."""
    from stewart.cueing.mpc import _stacked

    _, _, Ad, Bd, _ = prediction_model(WashoutParams(), 9.81, 0.1)
    rng = np.random.default_rng(8)
    x0, U = rng.normal(size=24), rng.normal(size=6 * 7)
    Phi, Gam = _stacked(Ad, Bd, 7)
    x = x0
    for k in range(7):
        x = Ad @ x + Bd @ U[6 * k:6 * k + 6]
        np.testing.assert_allclose(Phi[k] @ x0 + Gam[k] @ U, x, rtol=1e-12, atol=1e-12)


def test_the_placements_jacobian_and_rate_map_are_its_finite_differences():
    rng = np.random.default_rng(3)
    eye = np.array([0.1, -0.2, 0.8])
    x = rng.normal(scale=0.1, size=(5, 24))
    q, Jf, Jv = placement(x, eye)
    h = 1e-6
    for i in range(24):
        dx = np.zeros(24)
        dx[i] = h
        num = (placement(x + dx, eye)[0] - placement(x - dx, eye)[0]) / (2 * h)
        np.testing.assert_allclose(Jf[:, :, i], num, atol=1e-8)
    # the rate map: q' along x' = (velocity into position, rates into angles)
    xdot = np.zeros_like(x)
    xdot[:, 0:3], xdot[:, TH] = x[:, 3:6], x[:, W]
    qp, qm = placement(x + h * xdot, eye)[0], placement(x - h * xdot, eye)[0]
    np.testing.assert_allclose(np.einsum("nij,nj->ni", Jv, x), (qp - qm) / (2 * h), atol=1e-8)


def _step_log(duration=30.0, fx=3.0):
    t = np.arange(0.0, duration, 0.01)
    f = np.tile([0.0, 0.0, 9.80665], (len(t), 1))
    f[t >= 1.0, 0] += fx
    return VehicleLog("step", t, f, np.zeros((len(t), 3)))


def test_a_sustained_acceleration_is_tilted_and_stays_inside_the_stroke():
    """A step of f_x: the MPC tilts (pitch gamma < 0 makes g sin|gamma| forward) so the perceived force is held, and
    the legs stay inside the stroke its linearised constraints keep (the exact check agrees)."""
    params = WashoutParams()
    cue, stats = mpc_cueing(_step_log(12.0), params, PLATFORM)
    assert stats.unsolved == 0 and len(stats.status) == 120
    k = params.specific_force.scale[0] * 3.0
    assert cue.q[-1, 4] < -0.5 * np.arcsin(k / 9.81)
    assert cue.f_tilt[-1, 0] > 0.5 * k
    check = check_motion(PLATFORM, Table("step", cue.t, cue.q), cue.eye_point)
    assert check.violations["stroke"] is None
    lo, hi = PLATFORM.stroke
    assert check.L.min() >= lo and check.L.max() <= hi


def test_a_tight_stroke_margin_holds_the_legs_further_in():
    """The same log with the stroke's margin widened: the longest leg is shorter, and still inside."""
    wide = washout_params_from_dict({"specific_force": {"scale": [1.0, 1.0, 1.0], "limit": [6.0, 6.0, 4.0]},
                                     "mpc": {"stroke_margin": 0.2}})
    narrow = washout_params_from_dict({"specific_force": {"scale": [1.0, 1.0, 1.0], "limit": [6.0, 6.0, 4.0]},
                                       "mpc": {"stroke_margin": 0.0}})
    log = _step_log(6.0, 5.0)
    longest = []
    for params in (narrow, wide):
        cue, _ = mpc_cueing(log, params, PLATFORM)
        check = check_motion(PLATFORM, Table("step", cue.t, cue.q), cue.eye_point)
        longest.append(check.L.max())
    hi = PLATFORM.stroke[1]
    assert longest[1] < longest[0] and longest[1] <= hi - 0.2 + 0.01


@pytest.mark.parametrize(("mpc", "key"), [({"horizon": 0.05}, "mpc.horizon"), ({"update_rate": 200.0}, "mpc.update_rate")])
def test_it_refuses_a_horizon_shorter_than_a_period_and_updates_faster_than_the_log(mpc, key):
    with pytest.raises(ValidationError, match=key):
        mpc_cueing(_step_log(5.0), washout_params_from_dict({"mpc": mpc}), PLATFORM)
