"""The adaptive high-order reference mode: the same loop as the compiled RK4 one, but the plant
is integrated by scipy's DOP853 one control interval (or disturbance piece) at a time, so that
the adaptive step never crosses a corner of the controller (scipy issue 18039)."""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from .._jit.closed_loop import STATUS_COMPLETED, STATUS_DIVERGED, disturbance_at
from .._jit.kernels import forward_dynamics_into
from .._jit.sampling import leg_lengths_into, record_stroke_violation, runaway, sample_step

__all__ = ["run_dop853", "interval_pieces"]


def interval_pieces(t: float, t_end: float, edges, Tc: float) -> list[tuple[float, float]]:
    """[t, t_end] cut at the disturbance edges strictly inside it."""
    cuts = [float(e) for e in edges if t + 1e-12 * Tc < e < t_end - 1e-12 * Tc]
    bounds = [t] + cuts + [t_end]
    return list(zip(bounds[:-1], bounds[1:]))


def run_dop853(model_ctrl, model_plant, kind, params, state, x0, qd, Tc, n_steps, substeps, TAU_LO, TAU_HI,
               d_start, d_stop, d_force, edges, noise, SRC, legs_mode, singular_cond, L_min, L_max, stop_error,
               T, Q, QD, TAU_CMD, TAU, PHI, COND, *, rtol=1e-10, atol=1e-12):
    """Same contract as :func:`stewart._jit.closed_loop.run_rk4` (``substeps`` is unused)."""
    x = np.array(x0, dtype=float)
    guess = x[:6].copy()
    scratch = np.empty((3, 6))
    qddot, dist, L = np.empty(6), np.empty(6), np.empty(6)

    def rhs(_t, y, force):
        forward_dynamics_into(model_plant, y[:6], y[6:], force, qddot)
        return np.concatenate([y[6:], qddot])

    for k in range(n_steps + 1):
        status = sample_step(k, Tc, x, kind, params, state, model_ctrl, qd, noise, SRC, legs_mode, guess, scratch,
                             TAU_LO, TAU_HI, singular_cond, stop_error, T, Q, QD, TAU_CMD, TAU, PHI, COND)
        if status != STATUS_COMPLETED:
            return status, k + 1
        if k == n_steps:
            break
        for a, b in interval_pieces(k * Tc, (k + 1) * Tc, edges, Tc):
            disturbance_at(0.5 * (a + b), d_start, d_stop, d_force, dist)
            sol = solve_ivp(rhs, (a, b), x, method="DOP853", rtol=rtol, atol=atol, args=(TAU[k] + dist,))
            if not sol.success:
                return STATUS_DIVERGED, k + 1
            x = sol.y[:, -1].copy()
        if runaway(x):
            return STATUS_DIVERGED, k + 1
        leg_lengths_into(model_plant, x[:6], L)
        if np.any(L < L_min) or np.any(L > L_max):
            record_stroke_violation(k + 1, Tc, x, state, T, Q, QD, TAU_CMD, TAU, PHI, COND)
            return STATUS_DIVERGED, k + 2
    return STATUS_COMPLETED, n_steps + 1
