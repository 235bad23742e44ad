"""The sampled-data loop for a controller written in Python: any object with ``reset`` and ``step``.

It keeps the compiled loop's semantics (:mod:`stewart._jit.sampling`, :mod:`stewart._jit.closed_loop`)
sample by sample: row k holds the true state at t_k = k T_c; the sensor reports sample ``SRC[k]``
plus its seeded noise (pose mode), or leg lengths and rates through forward kinematics (legs mode,
the compiled sensing routine itself); the controller's force is clipped to the actuator limit and
the faults, held over the period, and the disturbance is added after the clip; the plant is
advanced by the compiled RK4 step over each piece of the period that no disturbance edge splits;
the statuses (singular at ``cond_F(J) > singular_cond`` of the pose the controller saw, diverged,
stopped, a leg outside its stroke) end the run with the rows so far.

Only the controller runs in Python; the plant and the sensor are the compiled ones. So a built-in
controller run here gives the compiled loop's numbers (``tests/test_python_loop.py`` checks 1e-9),
and a user's controller needs nothing compiled. The cost is the controller's own Python code plus
about 40 us a period for the loop (``benchmarks/bench_python_loop.py``). The analytic plant with
fixed-step RK4 only: a MuJoCo or DOP853 scenario is refused with a clear error.
"""

from __future__ import annotations

import numpy as np

from .._jit.closed_loop import advance_interval
from .._jit.control_law import _cond_frobenius
from .._jit.kernels import _workspace, jacobian_into
from .._jit.sampling import (STATUS_COMPLETED, STATUS_DIVERGED, STATUS_FK_FAILED, STATUS_SINGULAR, STATUS_STOPPED,
                             _sense_legs, leg_lengths_into, record_stroke_violation, runaway)

__all__ = ["run_python", "is_python_controller"]


def is_python_controller(obj) -> bool:
    """An object the Python loop can run: callable ``reset`` and ``step``."""
    return callable(getattr(obj, "reset", None)) and callable(getattr(obj, "step", None))


def _phi_hat(ctrl) -> np.ndarray:
    phi = getattr(ctrl, "phi_hat", None)
    try:
        out = np.asarray(phi, dtype=float).reshape(3)
    except (TypeError, ValueError):
        return np.full(3, np.nan)
    return out


def run_python(ctrl, model_ctrl, model_plant, x0, qd, Tc, n_steps, substeps, TAU_LO, TAU_HI,
               d_start, d_stop, d_force, edges, noise, SRC, legs_mode, singular_cond, L_min, L_max, stop_error,
               T, Q, QD, TAU_CMD, TAU, PHI, COND):
    """Run the loop with the Python controller ``ctrl`` (already reset); same arrays and return value
    as :func:`stewart._jit.closed_loop.run_rk4`, with ``model_ctrl`` and ``model_plant`` packed
    (:func:`stewart._jit.pack`)."""
    ws = _workspace()
    k1, k2, k3, k4, xt = (np.empty(12) for _ in range(5))
    x = np.array(x0, dtype=float)
    guess = x[:6].copy()
    force, dist, L = np.empty(6), np.empty(6), np.empty(6)
    qm, qdm, J = np.empty(6), np.empty(6), np.empty((6, 6))
    for k in range(n_steps + 1):
        t = k * Tc
        T[k], Q[k], QD[k], PHI[k] = t, x[:6], x[6:], _phi_hat(ctrl)
        j = SRC[k]
        if legs_mode:
            if not _sense_legs(model_ctrl, Q[j], QD[j], noise[j], guess, qm, qdm):
                TAU_CMD[k], TAU[k], COND[k] = np.nan, np.nan, np.nan
                return STATUS_FK_FAILED, k + 1
        else:
            qm[:], qdm[:] = Q[j] + noise[j, :6], QD[j] + noise[j, 6:]
        jacobian_into(model_ctrl, qm, J)  # compiled: the loop's own cost stays small
        COND[k] = cond = float(_cond_frobenius(J))
        tau = np.asarray(ctrl.step(t, qm.copy(), qdm.copy()), dtype=float).reshape(6)
        TAU_CMD[k] = tau
        TAU[k] = np.minimum(np.maximum(tau, TAU_LO[k]), TAU_HI[k])
        status = STATUS_COMPLETED
        if cond > singular_cond:
            status = STATUS_SINGULAR
        elif not np.all(np.isfinite(tau)):
            status = STATUS_DIVERGED
        elif np.max(np.abs(x[:6] - qd)) > stop_error:
            status = STATUS_STOPPED
        if status != STATUS_COMPLETED:
            TAU[k] = np.nan  # a stop row's force is never applied
            return status, k + 1
        if k == n_steps:
            break
        if not advance_interval(model_plant, x, TAU[k], t, (k + 1) * Tc, Tc, substeps, d_start, d_stop, d_force,
                                edges, ws, k1, k2, k3, k4, xt, force, dist):
            return STATUS_DIVERGED, k + 1
        if runaway(x):
            return STATUS_DIVERGED, k + 1
        leg_lengths_into(model_plant, x[:6], L)
        if np.any(L < L_min) or np.any(L > L_max):
            record_stroke_violation(k + 1, Tc, x, _phi_hat(ctrl), T, Q, QD, TAU_CMD, TAU, PHI, COND)
            return STATUS_DIVERGED, k + 2
    return STATUS_COMPLETED, n_steps + 1
