"""The control laws, compiled: the same equations as :mod:`stewart.control.laws` and
:mod:`stewart.control.controllers` (tests hold the two to 1e-9 along a run).

Controller description (from ``Controller.kernel_spec()``)
----------------------------------------------------------
``kind`` 0, the bounded family (17) (TCAC, AC, TPD); ``params`` =
``[LP1(6), LP2(6), LD(6), KP1(6), KP2(6), KD(6), alpha, epsilon, Gamma(3), phi_min(3), phi_max(3),
adaptive]``, ``state`` = ``phi_hat(3)``.
``kind`` 1, per-leg PID; ``params`` = ``[Kp, Ki, Kd, L_d(6)]``, ``state`` = ``[phi(3), integral(6)]``.
``kind`` 2, linear PD with exact gravity; ``params`` = ``[KP(6), KD(6)]``, ``state`` = ``phi(3)``.
"""

from __future__ import annotations

from math import sqrt, tanh

import numpy as np
from numba import njit

from .kernels import _gravity_from_regressor, _regressor_from_geometry, _workspace
from .kernels import pose_geometry as _pose_geometry

__all__ = ["control_step", "inverse_or_none"]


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
    Jinv = inverse_or_none(J)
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
def inverse_or_none(J):
    """J^-1 (6x6) by Gauss-Jordan elimination with partial pivoting, or None when J is singular
    to working precision or not finite.

    Why not np.linalg.inv: inside numba it goes through the LAPACK getrf/getri wrappers with
    their copies and allocations, about 1.5 us at 6x6, which was an eighth of a whole control
    period of the closed loop. Tests compare this with np.linalg.inv.
    """
    n = 6
    A = np.empty((n, 2 * n))
    scale = 0.0
    for i in range(n):
        for j in range(n):
            v = J[i, j]
            if not np.isfinite(v):
                return None
            A[i, j] = v
            A[i, n + j] = 1.0 if i == j else 0.0
            scale = max(scale, abs(v))
    if scale == 0.0:
        return None
    for c in range(n):
        p = c
        for r in range(c + 1, n):
            if abs(A[r, c]) > abs(A[p, c]):
                p = r
        if abs(A[p, c]) <= 1e-15 * scale:
            return None
        if p != c:
            for j in range(2 * n):
                A[c, j], A[p, j] = A[p, j], A[c, j]
        inv_pivot = 1.0 / A[c, c]
        for j in range(2 * n):
            A[c, j] *= inv_pivot
        for r in range(n):
            if r != c:
                f = A[r, c]
                if f != 0.0:
                    for j in range(2 * n):
                        A[r, j] -= f * A[c, j]
    out = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            out[i, j] = A[i, n + j]
    return out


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
    Jinv = inverse_or_none(J)
    if Jinv is None:
        return np.inf
    return _cond_frobenius_inv(J, Jinv)
