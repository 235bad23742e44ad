"""The sampled-data closed loop, compiled: control law, actuator clip, disturbance, RK4 plant.

One call runs a whole scenario for one controller, so that no Python runs per control period.
The control laws are the same equations as :mod:`stewart.control.laws` /
:mod:`stewart.control.controllers` (tests hold the two to 1e-9 along a run).

Controller description (from ``Controller.kernel_spec()``)
----------------------------------------------------------
``kind`` 0, the bounded family (17) (TCAC, AC, TPD); ``params`` =
``[LP1(6), LP2(6), LD(6), KP1(6), KP2(6), KD(6), alpha, epsilon, Gamma(3), phi_min(3), phi_max(3),
adaptive]``, ``state`` = ``phi_hat(3)``.
``kind`` 1, per-leg PID; ``params`` = ``[Kp, Ki, Kd, L_d(6)]``, ``state`` = ``[phi(3), integral(6)]``.
``kind`` 2, linear PD with exact gravity; ``params`` = ``[KP(6), KD(6)]``, ``state`` = ``phi(3)``.

Status codes: 0 completed, 1 singular (cond_F(J) above the threshold at a sample),
2 diverged (a non-finite state or force, a rate above RUNAWAY_RATE, or a leg outside its stroke), 3 stopped (the stop
condition: max |q - q_d| above ``stop_error`` at a sample).
"""

from __future__ import annotations

from math import sqrt, tanh

import numpy as np
from numba import njit

from .kernels import (_forward_dynamics, _gravity_from_regressor, _pose_geometry,
                      _regressor_from_geometry, _workspace)

STATUS_COMPLETED, STATUS_SINGULAR, STATUS_DIVERGED, STATUS_STOPPED = 0, 1, 2, 3


@njit(cache=True)
def control_step(kind, params, state, model, q, qdot, qd, dt, tau):
    """Leg forces at one sample into ``tau`` (before the clip); advances ``state`` by one period.

    Returns cond_F(J) = ||J||_F ||J^-1||_F at the pose the controller saw (inf if J is singular).
    cond_F bounds the 2-norm condition number: cond_2 <= cond_F <= 6 cond_2.
    """
    R, E, Iw, S, a, u, L, trig, c1, h, G, rhs, J, M, C, Y = _workspace()
    _pose_geometry(model, q, R, E, trig, a, L, u, J)
    if kind == 1:
        # PID on leg lengths: e = L_d - L, e' = -J q'.
        Kp, Ki, Kd = params[0], params[1], params[2]
        for i in range(6):
            e = params[3 + i] - L[i]
            Ldot = 0.0
            for j in range(6):
                Ldot += J[i, j] * qdot[j]
            tau[i] = Kp * e + Ki * state[3 + i] - Kd * Ldot
            state[3 + i] += dt * e
        return _cond_frobenius(J)
    Jinv = _inverse_or_none(J)
    if Jinv is None:
        tau[:] = np.nan
        return np.inf
    cond = _cond_frobenius_inv(J, Jinv)
    _regressor_from_geometry(model, E, a, L, u, Y)
    w = rhs
    if kind == 2:
        # PD with exact gravity: w = G(q) - KP dq - KD q'.
        _gravity_from_regressor(model, Y, G)
        for j in range(6):
            w[j] = G[j] - params[j] * (q[j] - qd[j]) - params[6 + j] * qdot[j]
    else:
        alpha, eps = params[36], params[37]
        adaptive = params[47] > 0.5
        for j in range(6):
            dq = q[j] - qd[j]  # (16)
            yphi = Y[j, 0] * state[0] + Y[j, 1] * state[1] + Y[j, 2] * state[2]
            sig = abs(dq) ** alpha * np.sign(dq)  # (7)
            # (17): Y phi_hat - LP1 Tanh(KP1 dq) - LP2 Tanh(KP2 sig(dq)^alpha) - LD Tanh(KD q')
            w[j] = (yphi - params[j] * tanh(params[18 + j] * dq)
                    - params[6 + j] * tanh(params[24 + j] * sig)
                    - params[12 + j] * tanh(params[30 + j] * qdot[j]))
        if adaptive:
            # (19)-(21): phi_hat += dt Omega, Omega = -Gamma Y^T (q' + eps Tanh(KP1 dq)), then clip.
            for k in range(3):
                acc = 0.0
                for j in range(6):
                    acc += Y[j, k] * (qdot[j] + eps * tanh(params[18 + j] * (q[j] - qd[j])))
                x = state[k] - dt * params[38 + k] * acc
                state[k] = min(max(x, params[41 + k]), params[44 + k])
    # tau = J^-T w   (erratum 1)
    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc += Jinv[j, i] * w[j]
        tau[i] = acc
    return cond


@njit(cache=True)
def _inverse_or_none(J):
    """J^-1, or None when J is exactly singular or not finite (LAPACK refuses it)."""
    for i in range(6):
        for j in range(6):
            if not np.isfinite(J[i, j]):
                return None
    try:
        return np.linalg.inv(J)
    except Exception:  # numba: LinAlgError from the LAPACK wrapper
        return None


@njit(cache=True, inline="always")
def _cond_frobenius_inv(J, Jinv):
    nJ, nI = 0.0, 0.0
    for i in range(6):
        for j in range(6):
            nJ += J[i, j] * J[i, j]
            nI += Jinv[i, j] * Jinv[i, j]
    c = sqrt(nJ * nI)
    return c if np.isfinite(c) else np.inf


@njit(cache=True)
def _cond_frobenius(J):
    Jinv = _inverse_or_none(J)
    if Jinv is None:
        return np.inf
    return _cond_frobenius_inv(J, Jinv)


#: Rates above this [m/s, rad/s] mean the integration has run away (no platform moves at 1 km/s):
#: the state after such an interval is not recorded and the run ends as diverged.
RUNAWAY_RATE = 1e3


@njit(cache=True)
def _runaway(x):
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
def _disturbance_at(t, d_start, d_stop, d_force, out):
    for i in range(6):
        out[i] = 0.0
    for k in range(d_start.shape[0]):
        if d_start[k] <= t < d_stop[k]:
            for i in range(6):
                out[i] += d_force[k, i]


@njit(cache=True)
def _rk4_segment(model, x, force, t0, t1, n, ws, k1, k2, k3, k4, xt):
    """n RK4 steps of x' = [q', q''(q, q', force)] over [t0, t1], in place. False if M failed."""
    dt = (t1 - t0) / n
    ok = True
    for _ in range(n):
        for stage in range(4):
            if stage == 0:
                xt[:] = x
                kk = k1
            elif stage == 1:
                for i in range(12):
                    xt[i] = x[i] + 0.5 * dt * k1[i]
                kk = k2
            elif stage == 2:
                for i in range(12):
                    xt[i] = x[i] + 0.5 * dt * k2[i]
                kk = k3
            else:
                for i in range(12):
                    xt[i] = x[i] + dt * k3[i]
                kk = k4
            kk[:6] = xt[6:]
            ok &= _forward_dynamics(model, xt[:6], xt[6:], force, ws, kk[6:])
        for i in range(12):
            x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    return ok


@njit(cache=True)
def run_rk4(model_ctrl, model_plant, kind, params, state, x0, qd, Tc, n_steps, substeps, force_limit,
            d_start, d_stop, d_force, edges, noise, singular_cond, L_min, L_max, stop_error,
            T, Q, QD, TAU_CMD, TAU, PHI, COND):
    """Run the sampled-data loop; fill rows 0..n of the output arrays. Returns (status, rows).

    Row k holds the state sampled at t_k = k Tc, the force the controller computed from it
    (``TAU_CMD``), the force applied over [t_k, t_k+1) after the clip (``TAU``, without the
    disturbance) and phi_hat as used at t_k.
    """
    ws = _workspace()
    R, E, Iw, S, a, u, L, trig, J = ws[0], ws[1], ws[2], ws[3], ws[4], ws[5], ws[6], ws[7], ws[12]
    x = x0.copy()
    k1, k2, k3, k4, xt = np.empty(12), np.empty(12), np.empty(12), np.empty(12), np.empty(12)
    qm, qdm, tau, force, dist = np.empty(6), np.empty(6), np.empty(6), np.empty(6), np.empty(6)
    for k in range(n_steps + 1):
        t = k * Tc
        T[k] = t
        for i in range(6):
            Q[k, i] = x[i]
            QD[k, i] = x[6 + i]
            qm[i] = x[i] + noise[k, i]
            qdm[i] = x[6 + i] + noise[k, 6 + i]
        for i in range(3):
            PHI[k, i] = state[i]
        cond = control_step(kind, params, state, model_ctrl, qm, qdm, qd, Tc, tau)
        COND[k] = cond
        finite = True
        for i in range(6):
            TAU_CMD[k, i] = tau[i]
            TAU[k, i] = min(max(tau[i], -force_limit), force_limit)  # the actuator limit
            finite &= np.isfinite(tau[i])
        status = STATUS_COMPLETED
        err = 0.0
        for i in range(6):
            err = max(err, abs(x[i] - qd[i]))
        if cond > singular_cond:
            status = STATUS_SINGULAR
        elif not finite:
            status = STATUS_DIVERGED
        elif err > stop_error:
            status = STATUS_STOPPED
        if status != STATUS_COMPLETED:
            for i in range(6):
                TAU[k, i] = np.nan  # a stop row's force is never applied
            return status, k + 1
        if k == n_steps:
            break
        # Integrate [t, t + Tc] with the held force, splitting at disturbance edges so that no
        # step straddles a corner.
        t_end = (k + 1) * Tc
        seg0 = t
        for e in range(edges.shape[0] + 1):
            seg1 = edges[e] if e < edges.shape[0] else t_end
            if seg1 <= seg0 + 1e-12 * Tc or seg1 > t_end - 1e-12 * Tc:
                if e < edges.shape[0]:
                    continue
            _disturbance_at(0.5 * (seg0 + seg1), d_start, d_stop, d_force, dist)
            for i in range(6):
                force[i] = TAU[k, i] + dist[i]
            ok = _rk4_segment(model_plant, x, force, seg0, seg1, substeps, ws, k1, k2, k3, k4, xt)
            if not ok:
                return STATUS_DIVERGED, k + 1
            seg0 = seg1
        if _runaway(x):
            return STATUS_DIVERGED, k + 1
        _pose_geometry(model_plant, x[:6], R, E, trig, a, L, u, J)
        for i in range(6):
            if L[i] < L_min or L[i] > L_max:
                # the row of the offending state is recorded before stopping
                T[k + 1] = t_end
                for j in range(6):
                    Q[k + 1, j] = x[j]
                    QD[k + 1, j] = x[6 + j]
                    TAU_CMD[k + 1, j] = np.nan
                    TAU[k + 1, j] = np.nan
                for j in range(3):
                    PHI[k + 1, j] = state[j]
                COND[k + 1] = np.nan
                return STATUS_DIVERGED, k + 2
    return STATUS_COMPLETED, n_steps + 1
