"""One control sample, compiled, shared by every plant driver (RK4, DOP853, MuJoCo):
record the row, sense, compute the control, apply the actuator limit and faults, decide the status.

Sensing (``SRC``, ``noise``, ``legs_mode``): the controller sees the sample ``SRC[k]`` (equal to k
unless the sensor is stale), plus ``noise[SRC[k]]`` (seeded noise and bias, already drawn). In
pose mode the sensor measures q and q' directly. In legs mode it measures leg lengths and rates,
and q comes from forward kinematics (damped Newton from the previous estimate), q' from
``J(q)^-1 L'``; a Newton solve that does not converge ends the run with ``STATUS_FK_FAILED``.

Actuation (``TAU_LO``, ``TAU_HI``, shape (rows, 6)): the applied force is the commanded one clipped
to ``[TAU_LO[k], TAU_HI[k]]``, which is the actuator limit with any actuator fault folded in (a leg
stuck at a force has lo = hi = that force; a capped leg a narrower band).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .control_law import control_step, inverse_or_none
from .kernels import _workspace
from .kernels import pose_geometry as _pose_geometry

__all__ = ["legs_along", "STATUS_COMPLETED", "STATUS_SINGULAR", "STATUS_DIVERGED", "STATUS_STOPPED", "STATUS_FK_FAILED",
           "RUNAWAY_RATE", "STATUS_NAMES", "sample_step", "runaway", "leg_lengths_into", "fk_newton"]

STATUS_COMPLETED, STATUS_SINGULAR, STATUS_DIVERGED, STATUS_STOPPED, STATUS_FK_FAILED = 0, 1, 2, 3, 4
STATUS_NAMES = {0: "completed", 1: "singular", 2: "diverged", 3: "stopped", 4: "fk_failed"}

#: Rates above this [m/s, rad/s] mean the integration has run away (no platform moves at 1 km/s):
#: the state after such an interval is not recorded and the run ends as diverged.
RUNAWAY_RATE = 1e3
#: Forward kinematics in the loop: residual tolerance [m] and the iteration cap.
FK_TOL, FK_MAX_ITER = 1e-11, 50


@njit(cache=True)
def runaway(x):
    """True if the state (12,) is non-finite or moves faster than RUNAWAY_RATE."""
    for i in range(12):
        if not np.isfinite(x[i]):
            return True
    for i in range(6, 12):
        if abs(x[i]) > RUNAWAY_RATE:
            return True
    return False


@njit(cache=True)
def leg_lengths_into(model, q, L):
    """Leg lengths at pose q into L (6,) [m]."""
    R, E, Iw, S, a, u, _L, trig, c1, h, G, rhs, J, M, C, Y = _workspace()
    _pose_geometry(model, q, R, E, trig, a, L, u, J)


@njit(cache=True)
def legs_along(model, Q, QD, L_out, Ldot_out):
    """Leg lengths L(q) [m] and rates J(q) q' [m/s] at every row of a run (Q, QD (n, 6)), into
    L_out, Ldot_out (n, 6); NaN on a row whose state is not finite."""
    R, E, Iw, S, a, u, L, trig, c1, h, G, rhs, J, M, C, Y = _workspace()
    for k in range(Q.shape[0]):
        ok = True
        for i in range(6):
            ok &= np.isfinite(Q[k, i]) and np.isfinite(QD[k, i])
        if not ok:
            L_out[k, :] = np.nan
            Ldot_out[k, :] = np.nan
            continue
        _pose_geometry(model, Q[k], R, E, trig, a, L, u, J)
        for i in range(6):
            L_out[k, i] = L[i]
            acc = 0.0
            for j in range(6):
                acc += J[i, j] * QD[k, j]
            Ldot_out[k, i] = acc


@njit(cache=True)
def fk_newton(model, lengths, q):
    """Forward kinematics in place: damped Newton from the pose in ``q`` (6,) to ``L(q) = lengths``.

    Each step solves J dq = r and is halved until the residual decreases (the damping). Returns
    True when max |L(q) - lengths| <= FK_TOL. The compiled twin of
    :func:`stewart.kinematics.forward_kinematics` (tests compare the two).
    """
    R, E, Iw, S, a, u, L, trig, c1, h, G, rhs, J, M, C, Y = _workspace()
    trial = np.empty(6)
    _pose_geometry(model, q, R, E, trig, a, L, u, J)
    res = 0.0
    for i in range(6):
        res = max(res, abs(L[i] - lengths[i]))
    for _ in range(FK_MAX_ITER):
        if res <= FK_TOL:
            return True
        Jinv = inverse_or_none(J)
        if Jinv is None:
            return False
        step = np.zeros(6)
        for i in range(6):
            for j in range(6):
                step[i] += Jinv[i, j] * (L[j] - lengths[j])
        alpha = 1.0
        while True:
            for i in range(6):
                trial[i] = q[i] - alpha * step[i]
            _pose_geometry(model, trial, R, E, trig, a, L, u, J)
            new = 0.0
            for i in range(6):
                new = max(new, abs(L[i] - lengths[i]))
            if new < res or alpha < 1e-4:
                break
            alpha *= 0.5
        if not new < res:
            return False
        q[:] = trial
        res = new
    return res <= FK_TOL


@njit(cache=True)
def _sense_legs(model, q, qdot, noise, guess, qm, qdm):
    """Leg-length sensing: L and L' at the true state plus noise, then FK and J^-1 L'."""
    R, E, Iw, S, a, u, L, trig, c1, h, G, rhs, J, M, C, Y = _workspace()
    _pose_geometry(model, q, R, E, trig, a, L, u, J)
    lengths, rates = np.empty(6), np.empty(6)
    for i in range(6):
        lengths[i] = L[i] + noise[i]
        acc = 0.0
        for j in range(6):
            acc += J[i, j] * qdot[j]
        rates[i] = acc + noise[6 + i]
    qm[:] = guess
    if not fk_newton(model, lengths, qm):
        return False
    guess[:] = qm
    _pose_geometry(model, qm, R, E, trig, a, L, u, J)
    Jinv = inverse_or_none(J)
    if Jinv is None:
        return False
    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc += Jinv[i, j] * rates[j]
        qdm[i] = acc
    return True


@njit(cache=True)
def sample_step(k, Tc, x, kind, params, state, model_ctrl, qd, noise, SRC, legs_mode, guess, scratch,
                TAU_LO, TAU_HI, singular_cond, stop_error, T, Q, QD, TAU_CMD, TAU, PHI, COND):
    """Row k at t_k = k Tc for the state x (12,): returns a status code (COMPLETED: go on).

    ``scratch`` is a (3, 6) work array. Fills T[k], Q[k], QD[k] (the true state), PHI[k] (phi_hat as used), TAU_CMD[k], TAU[k] (the
    applied force; NaN on a stop row, which is never applied) and COND[k].
    """
    T[k] = k * Tc
    for i in range(6):
        Q[k, i] = x[i]
        QD[k, i] = x[6 + i]
    for i in range(3):
        PHI[k, i] = state[i]
    j = SRC[k]  # the sample the sensor reports: k, or an earlier one while it is stale
    qm, qdm, tau = scratch[0], scratch[1], scratch[2]
    if legs_mode:
        if not _sense_legs(model_ctrl, Q[j], QD[j], noise[j], guess, qm, qdm):
            TAU_CMD[k, :] = np.nan
            TAU[k, :] = np.nan
            COND[k] = np.nan
            return STATUS_FK_FAILED
    else:
        for i in range(6):
            qm[i] = Q[j, i] + noise[j, i]
            qdm[i] = QD[j, i] + noise[j, 6 + i]
    cond = control_step(kind, params, state, model_ctrl, qm, qdm, qd, Tc, tau)
    COND[k] = cond
    finite = True
    err = 0.0
    for i in range(6):
        TAU_CMD[k, i] = tau[i]
        TAU[k, i] = min(max(tau[i], TAU_LO[k, i]), TAU_HI[k, i])  # the actuator limit and faults
        finite &= np.isfinite(tau[i])
        err = max(err, abs(x[i] - qd[i]))
    status = STATUS_COMPLETED
    if cond > singular_cond:
        status = STATUS_SINGULAR
    elif not finite:
        status = STATUS_DIVERGED
    elif err > stop_error:
        status = STATUS_STOPPED
    if status != STATUS_COMPLETED:
        TAU[k, :] = np.nan  # a stop row's force is never applied
    return status


@njit(cache=True)
def record_stroke_violation(k, Tc, x, state, T, Q, QD, TAU_CMD, TAU, PHI, COND):
    """Record the state that left the stroke as row k (no force), before the run stops."""
    T[k] = k * Tc
    for j in range(6):
        Q[k, j] = x[j]
        QD[k, j] = x[6 + j]
        TAU_CMD[k, j] = np.nan
        TAU[k, j] = np.nan
    for j in range(3):
        PHI[k, j] = state[j]
    COND[k] = np.nan
