"""The adaptive high-order reference mode: the same loop as the compiled RK4 one, but the plant
is integrated by scipy's DOP853 one control interval (or disturbance piece) at a time, so that
the adaptive step never crosses a corner of the controller (scipy issue 18039)."""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from .._jit.closed_loop import (STATUS_COMPLETED, STATUS_DIVERGED, STATUS_SINGULAR, STATUS_STOPPED, control_step,
                                RUNAWAY_RATE, leg_lengths_into)
from .._jit.kernels import forward_dynamics_into

__all__ = ["run_dop853"]


def run_dop853(model_ctrl, model_plant, kind, params, state, x0, qd, Tc, n_steps, substeps, force_limit,
               d_start, d_stop, d_force, edges, noise, singular_cond, L_min, L_max, stop_error,
               T, Q, QD, TAU_CMD, TAU, PHI, COND, *, rtol=1e-10, atol=1e-12):
    """Same contract as :func:`stewart._jit.closed_loop.run_rk4` (``substeps`` is unused)."""
    x = np.array(x0, dtype=float)
    tau = np.empty(6)
    qddot = np.empty(6)

    def rhs(_t, y, force):
        forward_dynamics_into(model_plant, y[:6], y[6:], force, qddot)
        return np.concatenate([y[6:], qddot])

    for k in range(n_steps + 1):
        t = k * Tc
        T[k], Q[k], QD[k], PHI[k] = t, x[:6], x[6:], state[:3]
        COND[k] = control_step(kind, params, state, model_ctrl, x[:6] + noise[k, :6], x[6:] + noise[k, 6:],
                               qd, Tc, tau)
        TAU_CMD[k] = tau
        TAU[k] = np.clip(tau, -force_limit, force_limit)
        status = (STATUS_SINGULAR if COND[k] > singular_cond else
                  STATUS_DIVERGED if not np.all(np.isfinite(tau)) else
                  STATUS_STOPPED if np.max(np.abs(x[:6] - qd)) > stop_error else STATUS_COMPLETED)
        if status != STATUS_COMPLETED:
            TAU[k] = np.nan  # a stop row's force is never applied
            return status, k + 1
        if k == n_steps:
            break
        t_end = (k + 1) * Tc
        cuts = [e for e in edges if t + 1e-12 * Tc < e < t_end - 1e-12 * Tc]
        for a, b in zip([t] + cuts, cuts + [t_end]):
            mid = 0.5 * (a + b)
            active = (d_start <= mid) & (mid < d_stop)
            force = TAU[k] + d_force[active].sum(axis=0)
            sol = solve_ivp(rhs, (a, b), x, method="DOP853", rtol=rtol, atol=atol, args=(force,))
            if not sol.success:
                return STATUS_DIVERGED, k + 1
            x = sol.y[:, -1].copy()
        if not np.all(np.isfinite(x)) or np.max(np.abs(x[6:])) > RUNAWAY_RATE:
            return STATUS_DIVERGED, k + 1
        L = np.empty(6)
        leg_lengths_into(model_plant, x[:6], L)
        if np.any(L < L_min) or np.any(L > L_max):
            T[k + 1], Q[k + 1], QD[k + 1], PHI[k + 1] = t_end, x[:6], x[6:], state[:3]
            TAU_CMD[k + 1] = TAU[k + 1] = np.nan
            COND[k + 1] = np.nan
            return STATUS_DIVERGED, k + 2
    return STATUS_COMPLETED, n_steps + 1

