"""The named structures the sampled-data loop passes around, one per role, instead of long
positional argument lists. They are namedtuples of arrays and numbers, so that the compiled loop
(numba) takes them as they are and reads each field by name.

* :class:`Law`: what the controller is to the loop: a compiled kind, its parameters and its state
  (:mod:`stewart._jit.control_law`) and the packed model it knows.
* :class:`Problem`: everything fixed for a run, laid out per sample where it varies with time, in
  groups by role: the reference rows, the :class:`Sensor`, the :class:`Actuators`, the
  :class:`Disturbances` and the :class:`Stops`.
* :class:`Record`: the output rows the loop fills, one per sample.
* :class:`LoopState`: what carries over from one period to the next (besides the law's state).
"""

from __future__ import annotations

from collections import namedtuple

__all__ = ["Law", "Problem", "Sensor", "Actuators", "Disturbances", "Stops", "Record", "LoopState"]

#: ``kind`` (int), ``params`` (n,), ``state`` (m,) (advanced in place), ``model`` (packed
#: controller model).
Law = namedtuple("Law", ["kind", "params", "state", "model"])

#: The sensor: ``noise`` (rows, 12) the seeded noise and bias added to [q, q'] (or to [L, L'] in
#: legs mode) [m, rad, m/s, rad/s]; ``SRC`` (rows,) int64 the sample each row reports (k, or an
#: earlier one while the sensor is stale); ``legs_mode`` (bool) leg lengths and rates sensed, the
#: pose by forward kinematics.
Sensor = namedtuple("Sensor", ["noise", "SRC", "legs_mode"])

#: The actuators: ``TAU_LO``, ``TAU_HI`` (rows, 6) [N] the limit with the faults folded in;
#: ``lag`` [1/s] (0: none) and ``rate_limit`` [N/s] (inf: none), their dynamics.
Actuators = namedtuple("Actuators", ["TAU_LO", "TAU_HI", "lag", "rate_limit"])

#: The disturbances: ``d_start``, ``d_stop`` (n_d,) [s], ``d_force`` (n_d, 6) [N] and their
#: ``edges`` (sorted (n_e,) [s]), where an interval is cut.
Disturbances = namedtuple("Disturbances", ["d_start", "d_stop", "d_force", "edges"])

#: When a run stops: ``singular_cond`` (on cond_F(J)), ``L_min``, ``L_max`` [m] (the stroke;
#: -inf, inf: none), ``stop_error`` [m or rad] (on max |q - q_d|; inf: off), ``Ldot_max`` [m/s]
#: (the legs' speed limit on |J q'|; inf: none).
Stops = namedtuple("Stops", ["singular_cond", "L_min", "L_max", "stop_error", "Ldot_max"])

#: The run, fixed before it starts: ``control_period`` [s], ``n_steps`` (control periods),
#: ``substeps`` (RK4 steps a period), ``REF`` (rows, 5, 6) the reference rows of each sample
#: (``control_law.REF_ROWS``), and the :class:`Sensor`, :class:`Actuators`, :class:`Disturbances`
#: and :class:`Stops`.
Problem = namedtuple("Problem", ["control_period", "n_steps", "substeps", "REF", "sensor", "actuators", "disturbances",
                                 "stops"])

#: Rows per sample: ``T`` (rows,) [s]; ``Q``, ``QDOT`` (rows, 6) the true state; ``TAU_CMD``
#: (rows, 6) the controller's force; ``TAU`` (rows, 6) the force the actuators deliver at t_k
#: (after the limit and faults, before the disturbance); ``PHI`` (rows, 3); ``COND`` (rows,).
Record = namedtuple("Record", ["T", "Q", "QDOT", "TAU_CMD", "TAU", "PHI", "COND"])

#: ``x`` (12,) the plant state [q, q']; ``guess`` (6,) the forward-kinematics start (legs
#: sensing); ``u`` (6,) the actuators' input over the current period (the command after the
#: limit); ``F`` (6,) the actuators' output force (with actuator dynamics).
LoopState = namedtuple("LoopState", ["x", "guess", "u", "F"])
