"""The sampled-data closed loop on the analytic plant, compiled: one call runs a whole scenario for
one controller (:func:`run_rk4`), or a few thousand periods of it (:func:`run_rk4_chunked`, which
is what :func:`stewart.simulate` uses, so that Ctrl-C and SIGTERM are handled within a tenth of a second),
and no Python runs per control period.

Each period: :func:`stewart._jit.sampling.sample_step` (record, sense, control, actuator limit and
faults, status), then RK4 over the interval with the held force plus the disturbance, split at
every disturbance edge so that no step straddles a corner.

Status codes (:data:`stewart._jit.sampling.STATUS_NAMES`): 0 completed, 1 singular (cond_F(J)
above the threshold at a sample), 2 diverged (a non-finite state or force, a rate above
RUNAWAY_RATE, or a leg outside its stroke), 3 stopped (max |q - q_d| above ``stop_error``),
4 fk_failed (legs-mode sensing: forward kinematics did not converge).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .control_law import control_step
from .kernels import _forward_dynamics, _workspace
from .sampling import (RUNAWAY_RATE, STATUS_COMPLETED, STATUS_DIVERGED, STATUS_FK_FAILED, STATUS_NAMES,
                       STATUS_SINGULAR, STATUS_STOPPED, leg_lengths_into, record_stroke_violation, runaway,
                       sample_step)

__all__ = ["advance_interval", "run_rk4", "run_rk4_chunked", "run_rk4_periods", "CHUNK_RK4_STEPS", "control_step",
           "disturbance_at",
           "leg_lengths_into", "RUNAWAY_RATE", "STATUS_NAMES", "STATUS_RUNNING", "STATUS_COMPLETED",
           "STATUS_SINGULAR", "STATUS_DIVERGED", "STATUS_STOPPED", "STATUS_FK_FAILED"]


@njit(cache=True)
def disturbance_at(t, d_start, d_stop, d_force, out):
    """Sum of the disturbances active at t (``start <= t < stop``) into out (6,) [N]."""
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
def warm_segment(model):
    """One tiny RK4 step, only to build (or load) :func:`_rk4_segment` ahead of the loop
    (:mod:`stewart._jit.warmup`); the scratch comes from the same ``_workspace`` as in the loop."""
    x = np.zeros(12)
    _rk4_segment(model, x, np.zeros(6), 0.0, 1e-4, 1, _workspace(), np.empty(12), np.empty(12),
                 np.empty(12), np.empty(12), np.empty(12))
    return x[2]


#: Returned by :func:`run_rk4_periods` when it stopped at ``k_end`` with the run still going.
STATUS_RUNNING = -1
#: RK4 steps per call of :func:`run_rk4_periods` in :func:`run_rk4_chunked`: 0.03 to 0.05 s of
#: wall time here, whatever the steps per period (the per-sample work makes one step a period the
#: dearest). A signal that arrives during a compiled call is handled when the call returns.
CHUNK_RK4_STEPS = 8192


@njit(cache=True)
def advance_interval(model_plant, x, tau, t, t_end, Tc, substeps, d_start, d_stop, d_force, edges, ws,
                     k1, k2, k3, k4, xt, force, dist):
    """Advance the state x (12,) in place over [t, t_end] with the held leg force ``tau`` (6,) plus
    the disturbance, by RK4 (``substeps`` steps) on each piece that no disturbance edge splits.
    ``force`` and ``dist`` (6,) are work arrays. False if the mass matrix failed on the way."""
    seg0 = t
    for e in range(edges.shape[0] + 1):
        seg1 = edges[e] if e < edges.shape[0] else t_end
        if e < edges.shape[0] and (seg1 <= seg0 + 1e-12 * Tc or seg1 > t_end - 1e-12 * Tc):
            continue
        disturbance_at(0.5 * (seg0 + seg1), d_start, d_stop, d_force, dist)
        for i in range(6):
            force[i] = tau[i] + dist[i]
        if not _rk4_segment(model_plant, x, force, seg0, seg1, substeps, ws, k1, k2, k3, k4, xt):
            return False
        seg0 = seg1
    return True


@njit(cache=True)
def run_rk4(model_ctrl, model_plant, kind, params, state, x0, qd, Tc, n_steps, substeps, TAU_LO, TAU_HI,
            d_start, d_stop, d_force, edges, noise, SRC, legs_mode, singular_cond, L_min, L_max, stop_error,
            T, Q, QD, TAU_CMD, TAU, PHI, COND):
    """Run the sampled-data loop in one compiled call; fill rows 0..n of the output arrays.
    Returns (status, rows).

    Row k holds the state sampled at t_k = k Tc, the force the controller computed from what its
    sensor reported (``TAU_CMD``), the force applied over [t_k, t_k+1) (``TAU``, after the limit
    and actuator faults, without the disturbance) and phi_hat as used at t_k.
    :func:`run_rk4_chunked` gives the same numbers, bit for bit, in calls of bounded length.
    """
    x = x0.copy()
    guess = x0[:6].copy()
    return run_rk4_periods(0, n_steps + 1, x, guess, model_ctrl, model_plant, kind, params, state, qd, Tc,
                           n_steps, substeps, TAU_LO, TAU_HI, d_start, d_stop, d_force, edges, noise, SRC,
                           legs_mode, singular_cond, L_min, L_max, stop_error, T, Q, QD, TAU_CMD, TAU, PHI, COND)


def run_rk4_chunked(model_ctrl, model_plant, kind, params, state, x0, qd, Tc, n_steps, substeps, TAU_LO, TAU_HI,
                    d_start, d_stop, d_force, edges, noise, SRC, legs_mode, singular_cond, L_min, L_max,
                    stop_error, T, Q, QD, TAU_CMD, TAU, PHI, COND, *, periods_per_call=None):
    """:func:`run_rk4` in compiled calls of a bounded number of periods, so that Python (and its
    signal handlers: Ctrl-C, SIGTERM) runs between them. Same arguments and results, bit for bit:
    the state, the forward-kinematics guess and the controller state carry over from call to call.

    Parameters
    ----------
    periods_per_call : int, optional
        Control periods per compiled call; default ``CHUNK_RK4_STEPS // substeps`` (at least 1).
    """
    per_call = periods_per_call or max(1, CHUNK_RK4_STEPS // max(1, substeps))
    x = np.array(x0, dtype=np.float64)
    guess = x[:6].copy()
    k = 0
    while True:
        code, rows = run_rk4_periods(k, k + per_call, x, guess, model_ctrl, model_plant, kind, params, state, qd,
                                     Tc, n_steps, substeps, TAU_LO, TAU_HI, d_start, d_stop, d_force, edges, noise,
                                     SRC, legs_mode, singular_cond, L_min, L_max, stop_error,
                                     T, Q, QD, TAU_CMD, TAU, PHI, COND)
        if code != STATUS_RUNNING:
            return code, rows
        k = rows


@njit(cache=True)
def run_rk4_periods(k_begin, k_end, x, guess, model_ctrl, model_plant, kind, params, state, qd, Tc, n_steps,
                    substeps, TAU_LO, TAU_HI, d_start, d_stop, d_force, edges, noise, SRC, legs_mode,
                    singular_cond, L_min, L_max, stop_error, T, Q, QD, TAU_CMD, TAU, PHI, COND):
    """Samples k_begin <= k < min(k_end, n_steps + 1) of the loop, each with its interval after it,
    from the state ``x`` (12,) at t = k_begin Tc and the forward-kinematics guess ``guess`` (6,),
    both updated in place (as is the controller ``state``).

    Returns
    -------
    status : int
        A final status (as :func:`run_rk4`), or ``STATUS_RUNNING`` if the run goes on at k_end.
    rows : int
        Rows filled so far (k_end while running).
    """
    ws = _workspace()
    scratch = np.empty((3, 6))
    k1, k2, k3, k4, xt = np.empty(12), np.empty(12), np.empty(12), np.empty(12), np.empty(12)
    force, dist, L = np.empty(6), np.empty(6), np.empty(6)
    for k in range(k_begin, min(k_end, n_steps + 1)):
        status = sample_step(k, Tc, x, kind, params, state, model_ctrl, qd, noise, SRC, legs_mode, guess, scratch,
                             TAU_LO, TAU_HI, singular_cond, stop_error, T, Q, QD, TAU_CMD, TAU, PHI, COND)
        if status != STATUS_COMPLETED:
            return status, k + 1
        if k == n_steps:
            break
        # advance_interval, written out: calling it here made the set-point loop 7 % slower
        # (benchmarks/bench_sim.py), inlined or not; tests/test_python_loop.py holds the two equal
        t, t_end = k * Tc, (k + 1) * Tc
        seg0 = t
        for e in range(edges.shape[0] + 1):
            seg1 = edges[e] if e < edges.shape[0] else t_end
            if e < edges.shape[0] and (seg1 <= seg0 + 1e-12 * Tc or seg1 > t_end - 1e-12 * Tc):
                continue
            disturbance_at(0.5 * (seg0 + seg1), d_start, d_stop, d_force, dist)
            for i in range(6):
                force[i] = TAU[k, i] + dist[i]
            if not _rk4_segment(model_plant, x, force, seg0, seg1, substeps, ws, k1, k2, k3, k4, xt):
                return STATUS_DIVERGED, k + 1
            seg0 = seg1
        if runaway(x):
            return STATUS_DIVERGED, k + 1
        leg_lengths_into(model_plant, x[:6], L)
        for i in range(6):
            if L[i] < L_min or L[i] > L_max:
                record_stroke_violation(k + 1, Tc, x, state, T, Q, QD, TAU_CMD, TAU, PHI, COND)
                return STATUS_DIVERGED, k + 2
    if k_end <= n_steps:
        return STATUS_RUNNING, k_end
    return STATUS_COMPLETED, n_steps + 1
