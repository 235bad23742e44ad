"""The closed loop on the MuJoCo plant: the same sampled-data semantics as the compiled RK4 loop
and the DOP853 reference mode, with the plant integrated by MuJoCo.

The controller is the compiled ``control_step`` (exactly as :func:`.reference.run_dop853` calls
it), so only the plant differs. Each control interval is split at disturbance edges; MuJoCo takes
``substeps`` equal steps per interval (fewer, shorter-or-equal ones on a piece cut by an edge).
The worst top-joint gap over the samples is recorded as a health metric.

MuJoCo is imported only inside :mod:`stewart.mujoco_plant`, which this module loads lazily.
"""

from __future__ import annotations

import numpy as np

from .._jit.closed_loop import STATUS_COMPLETED, STATUS_DIVERGED, disturbance_at
from .._jit.sampling import leg_lengths_into, record_stroke_violation, runaway, sample_step
from .reference import interval_pieces

__all__ = ["run_mujoco"]


def run_mujoco(model_ctrl, model_plant, kind, params, state, x0, qd, Tc, n_steps, substeps, TAU_LO, TAU_HI,
               d_start, d_stop, d_force, edges, noise, SRC, legs_mode, singular_cond, L_min, L_max, stop_error,
               T, Q, QD, TAU_CMD, TAU, PHI, COND, *, platform=None, plant=None, integrator=None, stats=None):
    """Same positional contract as :func:`stewart._jit.closed_loop.run_rk4` and
    :func:`.reference.run_dop853`; the plant is MuJoCo.

    Parameters
    ----------
    (positional) :
        As ``run_rk4``: packed controller model and plant model (the latter is used for the
        stroke check only), controller kind / params / state, initial state x0 (12,), q_d (6,),
        control period Tc [s], number of periods, MuJoCo steps per period, the applied-force
        bounds TAU_LO, TAU_HI (rows, 6) [N], disturbances, the sensor (noise (rows, 12), SRC,
        legs_mode), the singularity threshold, stroke limits [m], the stop error, and the output arrays T, Q, QD, TAU_CMD, TAU, PHI, COND (filled in place).
    platform : Platform
        The plant to build the MuJoCo model from (required unless ``plant`` is given).
    plant : MujocoPlant, optional
        A ready plant (its control period and substeps are used as they are).
    integrator : str, optional
        MuJoCo integrator for a plant built here (see :mod:`stewart.mujoco_plant.mjcf`).
    stats : dict, optional
        Filled with ``worst_constraint_violation`` (largest top-joint gap over the samples [m]),
        ``mujoco_bad_qacc_warnings`` (MuJoCo's count of bad accelerations; a completed run with any
        is reported as diverged), ``mujoco_timestep`` [s], ``mujoco_integrator`` and
        ``mujoco_version``.

    Returns
    -------
    status : int
        0 completed, 1 singular, 2 diverged (a non-finite state or force, a rate above
        ``RUNAWAY_RATE``, a leg outside its stroke, or MuJoCo flagged a bad acceleration),
        3 stopped. As in the other drivers, a stop row's applied force is NaN.
    rows : int
        Rows filled.
    """
    from ..mujoco_plant import MujocoPlant, mujoco_version
    if plant is None:
        if platform is None:
            raise ValueError("run_mujoco needs the plant's Platform (platform=...) or a MujocoPlant (plant=...)")
        kw = {} if integrator is None else {"integrator": integrator}
        plant = MujocoPlant(platform, Tc, substeps, **kw)
    stats = {} if stats is None else stats
    stats.update(worst_constraint_violation=0.0, mujoco_timestep=plant.timestep,
                 mujoco_integrator=plant.integrator, mujoco_version=mujoco_version())
    x = np.array(x0, dtype=float)
    guess = x[:6].copy()
    scratch = np.empty((3, 6))
    dist, L = np.empty(6), np.empty(6)
    plant.set_state(x[:6], x[6:])
    worst = plant.constraint_violation()
    check_stroke = np.isfinite(L_min) or np.isfinite(L_max)

    def _done(code, rows):
        stats["worst_constraint_violation"] = worst
        stats["mujoco_bad_qacc_warnings"] = plant.bad_qacc_warnings()
        if code == STATUS_COMPLETED and not plant.healthy():
            code = STATUS_DIVERGED
        return code, rows

    for k in range(n_steps + 1):
        status = sample_step(k, Tc, x, kind, params, state, model_ctrl, qd, noise, SRC, legs_mode, guess, scratch,
                             TAU_LO, TAU_HI, singular_cond, stop_error, T, Q, QD, TAU_CMD, TAU, PHI, COND)
        if status != STATUS_COMPLETED:
            return _done(status, k + 1)
        if k == n_steps:
            break
        # Integrate [t, t + Tc] with the held force, split at disturbance edges so that no MuJoCo
        # step straddles a corner.
        pieces = interval_pieces(k * Tc, (k + 1) * Tc, edges, Tc)
        for a, b in pieces:
            disturbance_at(0.5 * (a + b), d_start, d_stop, d_force, dist)
            plant.advance(TAU[k] + dist, None if len(pieces) == 1 else b - a)
        plant.read_state_into(x)
        if runaway(x):
            return _done(STATUS_DIVERGED, k + 1)
        worst = max(worst, plant.sampled_violation())
        if check_stroke:
            leg_lengths_into(model_plant, x[:6], L)
            if np.any(L < L_min) or np.any(L > L_max):
                record_stroke_violation(k + 1, Tc, x, state, T, Q, QD, TAU_CMD, TAU, PHI, COND)
                return _done(STATUS_DIVERGED, k + 2)
    return _done(STATUS_COMPLETED, n_steps + 1)
