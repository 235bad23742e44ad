"""The sampled-data closed loop on the analytic plant, compiled: one call runs a whole scenario for
one controller (:func:`run_rk4`), or a few thousand periods of it (:func:`run_rk4_chunked`, which
is what :func:`stewart.simulate` uses, so that Ctrl-C and SIGTERM are handled within a tenth of a second),
and no Python runs per control period.

Each period: :func:`stewart._jit.sampling.sample_step` (record, sense, control, actuator limit and
faults, status), then :func:`advance_interval`: RK4 over the interval with the actuators' force plus
the disturbance, split at every disturbance edge so that no step straddles a corner. The same
:func:`advance_interval` is the RK4 plant of the stepwise loop (:mod:`stewart.simulation.loop`),
which runs Python controllers and the other plants.

The arguments are the named structures of :mod:`stewart._jit.loop_types`.

Status codes (:data:`stewart._jit.sampling.STATUS_NAMES`): 0 completed, 1 singular (cond_F(J)
above the threshold at a sample), 2 diverged (a non-finite state or force, or a rate above
RUNAWAY_RATE), 3 stopped (max |q - q_d| above ``stop_error``), 4 fk_failed (legs-mode sensing:
forward kinematics did not converge), 5 stroke_limit (a leg reached an end of its stroke), 6 speed_limit
(a leg moved faster than its speed limit).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .packed_dynamics import _forward_dynamics
from .packed_kinematics import _workspace
from .sampling import (
    RUNAWAY_RATE,
    STATUS_COMPLETED,
    STATUS_DIVERGED,
    STATUS_FK_FAILED,
    STATUS_NAMES,
    STATUS_SINGULAR,
    STATUS_SPEED,
    STATUS_STOPPED,
    STATUS_STROKE,
    actuator_forces,
    actuators_carry_over,
    check_state,
    sample_step,
)

__all__ = ["advance_interval", "advance_period", "run_rk4", "run_rk4_chunked", "run_rk4_periods", "CHUNK_RK4_STEPS",
           "disturbance_at", "RUNAWAY_RATE", "STATUS_NAMES", "STATUS_RUNNING", "STATUS_COMPLETED", "STATUS_SINGULAR",
           "STATUS_DIVERGED", "STATUS_STOPPED", "STATUS_FK_FAILED", "STATUS_STROKE", "STATUS_SPEED", "work_arrays",
           "stage_scratch"]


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
def _rk4_segment(model, st, lag, rate_limit, s0, t0, t1, n, work):
    """n RK4 steps of x' = [q', q''(q, q', force)] over [t0, t1], ``st.x`` (12,) in place: the one
    RK4 stage loop. The force at each stage is the actuators' (:func:`actuator_forces`, ``s0`` the
    period's start [s]) plus the disturbance ``work[7]``; ``work`` is :func:`work_arrays`. False if
    M failed on the way."""
    ws, k1, k2, k3, k4, xt, force, dist = work
    x, F, u = st.x, st.F, st.u
    h = (t1 - t0) / n
    ok = True
    dynamics = lag > 0.0 or np.isfinite(rate_limit)
    if not dynamics:  # the force is constant over the segment: once, not at every stage
        for i in range(6):
            force[i] = u[i] + dist[i]
    for step in range(n):
        ts = t0 + step * h
        for stage in range(4):
            if stage == 0:
                for i in range(12):
                    xt[i] = x[i]
                kk, tt = k1, ts
            elif stage == 1:
                for i in range(12):
                    xt[i] = x[i] + 0.5 * h * k1[i]
                kk, tt = k2, ts + 0.5 * h
            elif stage == 2:
                for i in range(12):
                    xt[i] = x[i] + 0.5 * h * k2[i]
                kk, tt = k3, ts + 0.5 * h
            else:
                for i in range(12):
                    xt[i] = x[i] + h * k3[i]
                kk, tt = k4, ts + h
            if dynamics:
                actuator_forces(F, u, lag, rate_limit, tt - s0, dist, force)
            for i in range(6):
                kk[i] = xt[6 + i]
            ok &= _forward_dynamics(model, xt[:6], xt[6:], force, ws, kk[6:])
        for i in range(12):
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    return ok


#: Returned by :func:`run_rk4_periods` when it stopped at ``k_end`` with the run still going.
STATUS_RUNNING = -1
#: RK4 steps per call of :func:`run_rk4_periods` in :func:`run_rk4_chunked`: 0.03 to 0.05 s of
#: wall time here, whatever the steps per period (the per-sample work makes one step a period the
#: dearest). A signal that arrives during a compiled call is handled when the call returns.
CHUNK_RK4_STEPS = 8192


def stage_scratch(ws):
    """Scratch for :func:`advance_interval` around the model workspace ``ws``
    (:func:`stewart._jit.packed_kinematics.workspace_views`): ``(ws, k1, k2, k3, k4, xt, force, dist)``,
    the RK4 stages and the stage state (12,), the force and the disturbance (6,). Plain Python, so
    that the warm-up builds the very tuple the compiled loop builds (:func:`work_arrays`)."""
    return (ws, np.empty(12), np.empty(12), np.empty(12), np.empty(12), np.empty(12), np.empty(6), np.empty(6))


_stage_scratch = njit(cache=True, inline="always")(stage_scratch)


@njit(cache=True)
def work_arrays():
    """:func:`stage_scratch` around a new model workspace. A function of its own (about a second to
    compile, for the 23 arrays it can return to Python), which the warm-up builds beside the
    per-sample work, while the RK4 step is compiled in the other helper."""
    return _stage_scratch(_workspace())


@njit(cache=True, inline="always")
def advance_interval(model_plant, k, control_period, substeps, disturbances, actuators, st, work):
    """Advance ``st.x`` (12,) in place over period k, [t_k, t_k+1], with the actuators' force
    (``st.u``, or its lagged and rate-limited output from ``st.F``, which is advanced to t_k+1) plus
    the disturbance, by RK4 (``substeps`` steps) on each piece that no disturbance edge splits.
    ``work`` is :func:`work_arrays`. False if the mass matrix failed on the way."""
    d_start, d_stop, d_force, edges = disturbances
    lag, rate_limit = actuators.lag, actuators.rate_limit
    dist = work[7]
    t, t_end = k * control_period, (k + 1) * control_period
    seg0 = t
    for e in range(edges.shape[0] + 1):
        seg1 = edges[e] if e < edges.shape[0] else t_end
        if e < edges.shape[0] and (seg1 <= seg0 + 1e-12 * control_period or seg1 > t_end - 1e-12 * control_period):
            continue
        disturbance_at(0.5 * (seg0 + seg1), d_start, d_stop, d_force, dist)
        if not _rk4_segment(model_plant, st, lag, rate_limit, t, seg0, seg1, substeps, work):
            return False
        seg0 = seg1
    if lag > 0.0 or np.isfinite(rate_limit):
        actuators_carry_over(st.F, st.u, lag, rate_limit, control_period)
    return True


@njit(cache=True)
def advance_period(model_plant, k, control_period, substeps, disturbances, actuators, st):
    """:func:`advance_interval` with its scratch made here: the stepwise loop's RK4 plant, called
    from Python, where each array and group that crosses costs its unboxing at every call (the
    whole problem would cost twice these)."""
    return advance_interval(model_plant, k, control_period, substeps, disturbances, actuators, st, work_arrays())


def run_rk4(law, model_plant, problem, rec, st):
    """Run the sampled-data loop in one compiled call from the loop state ``st``; fill rows
    0..n of ``rec``. Returns (status, rows).

    A Python function around :func:`run_rk4_periods`, not a compiled one: compiled, its call with
    the constant 0 made numba build a second, literal-typed copy of the whole loop (seconds of CPU).

    Row k holds the state sampled at t_k = k T_c, the force the controller computed from what its
    sensor reported (``TAU_CMD``), the force the actuators deliver at t_k (``TAU``, after the
    limit and actuator faults, without the disturbance) and phi_hat as used at t_k.
    :func:`run_rk4_chunked` gives the same numbers, bit for bit, in calls of bounded length.
    """
    return run_rk4_periods(0, problem.n_steps + 1, law, model_plant, problem, rec, st)


def run_rk4_chunked(law, model_plant, problem, rec, st, *, periods_per_call=None):
    """:func:`run_rk4` in compiled calls of a bounded number of periods, so that Python (and its
    signal handlers: Ctrl-C, SIGTERM) runs between them. Same arguments and results, bit for bit:
    the loop state and the controller state carry over from call to call.

    Parameters
    ----------
    periods_per_call : int, optional
        Control periods per compiled call; default ``CHUNK_RK4_STEPS // substeps`` (at least 1).
    """
    per_call = periods_per_call or max(1, CHUNK_RK4_STEPS // max(1, problem.substeps))
    k = 0
    while True:
        code, rows = run_rk4_periods(k, k + per_call, law, model_plant, problem, rec, st)
        if code != STATUS_RUNNING:
            return code, rows
        k = rows


@njit(cache=True)
def run_rk4_periods(k_begin, k_end, law, model_plant, problem, rec, st):
    """Samples k_begin <= k < min(k_end, n_steps + 1) of the loop, each with its interval after it,
    from the loop state ``st`` at t = k_begin T_c, updated in place (as is the law's state).

    Each period is the stepwise loop's (:func:`stewart.simulation.loop.run_loop`): the sample
    (:func:`~stewart._jit.sampling.sample_step`), the interval (:func:`advance_interval`), the
    check after it (:func:`~stewart._jit.sampling.check_state`).

    Returns
    -------
    status : int
        A final status (as :func:`run_rk4`), or ``STATUS_RUNNING`` if the run goes on at k_end.
    rows : int
        Rows filled so far (k_end while running).
    """
    work = work_arrays()
    scratch = np.empty((3, 6))
    L = np.empty(12)
    n_steps = problem.n_steps
    for k in range(k_begin, min(k_end, n_steps + 1)):
        status = sample_step(k, law, problem, rec, st, scratch)
        if status != STATUS_COMPLETED:
            return status, k + 1
        if k == n_steps:
            break
        if not advance_interval(model_plant, k, problem.control_period, problem.substeps, problem.disturbances,
                                problem.actuators, st, work):
            return STATUS_DIVERGED, k + 1
        status = check_state(k, st.x, model_plant, problem.stops, problem.control_period, law.state, rec, L)
        if status != STATUS_COMPLETED:
            # a stroke's or a speed limit's row k + 1 is recorded
            return status, k + (2 if status == STATUS_STROKE or status == STATUS_SPEED else 1)
    if k_end <= n_steps:
        return STATUS_RUNNING, k_end
    return STATUS_COMPLETED, n_steps + 1
