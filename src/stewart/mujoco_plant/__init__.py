"""The MuJoCo plant: the same platform as an independent closed-chain multibody simulation.

This package is the only place that imports :mod:`mujoco`.

* :mod:`.mjcf`: the MJCF model, generated from a Platform and a timestep;
* :mod:`.state`: pose <-> qpos / qvel, Euler angles <-> MuJoCo quaternions;
* :mod:`.plant`: :class:`MujocoPlant`, stepped one control interval at a time;
* :mod:`.requirements`: :func:`check_platform_for_mujoco`, what MuJoCo needs of a platform.

See docs/mujoco.md for the cross-checks against the analytic model.
"""

from .mjcf import DEFAULT_INTEGRATOR, SOLIMP_D, build_mjcf, leg_frames
from .plant import ASSEMBLY_TOL, AssemblyError, MujocoPlant
from .requirements import MAX_TOP_TO_UPPER_MASS_RATIO, MJ_MAXVAL, MJ_MINVAL, check_platform_for_mujoco
from .state import (euler_to_quat, pose_to_qpos, qddot_from_qacc, qdot_from_qvel, qpos_to_pose, quat_to_euler,
                    qvel_free_from_qdot)

__all__ = ["DEFAULT_INTEGRATOR", "SOLIMP_D", "build_mjcf", "leg_frames", "ASSEMBLY_TOL", "AssemblyError",
           "MujocoPlant", "euler_to_quat", "pose_to_qpos", "qddot_from_qacc", "qdot_from_qvel", "qpos_to_pose",
           "quat_to_euler", "qvel_free_from_qdot", "mujoco_version", "check_platform_for_mujoco", "MJ_MINVAL",
           "MJ_MAXVAL", "MAX_TOP_TO_UPPER_MASS_RATIO"]


def mujoco_version() -> str:
    """The version of the MuJoCo library in use."""
    import mujoco
    return mujoco.__version__
