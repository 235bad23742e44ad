"""The MuJoCo plant: the same platform as an independent closed-chain multibody simulation.

This package is the only place that imports :mod:`mujoco`.

* :mod:`.mjcf`: the MJCF model, generated from a Platform and a timestep;
* :mod:`.state`: pose <-> qpos / qvel, Euler angles <-> MuJoCo quaternions;
* :mod:`.plant`: :class:`MujocoPlant`, stepped one control interval at a time;
* :mod:`.requirements`: :func:`check_platform_for_mujoco`, what MuJoCo needs of a platform.

See docs/mujoco.md for the cross-checks against the analytic model.
"""

import sys

from .._internal.lazy import lazy_names

#: Where each name lives; imported on first use, so that importing the package loads neither
#: mujoco nor numba.
_WHERE = {**dict.fromkeys(("DEFAULT_INTEGRATOR", "SOLIMP_D", "build_mjcf", "leg_frames"), "mjcf"),
          **dict.fromkeys(("ASSEMBLY_TOL", "AssemblyError", "MujocoPlant"), "plant"),
          **dict.fromkeys(("MAX_TOP_TO_UPPER_MASS_RATIO", "MJ_MAXVAL", "MJ_MINVAL", "check_platform_for_mujoco"),
                          "requirements"),
          **dict.fromkeys(("euler_to_quat", "pose_to_qpos", "qddot_from_qacc", "qdot_from_qvel", "qpos_to_pose",
                           "quat_to_euler", "qvel_free_from_qdot"), "state")}

__all__ = ["DEFAULT_INTEGRATOR", "SOLIMP_D", "build_mjcf", "leg_frames", "ASSEMBLY_TOL", "AssemblyError",
           "MujocoPlant", "euler_to_quat", "pose_to_qpos", "qddot_from_qacc", "qdot_from_qvel", "qpos_to_pose",
           "quat_to_euler", "qvel_free_from_qdot", "mujoco_version", "check_platform_for_mujoco", "MJ_MINVAL",
           "MJ_MAXVAL", "MAX_TOP_TO_UPPER_MASS_RATIO"]


def mujoco_version() -> str:
    """The version of the MuJoCo library in use."""
    import mujoco
    return mujoco.__version__


if "mujoco" in sys.modules:  # a caller already using mujoco: route its warnings now, as .plant does
    from . import plant  # noqa: F401  (MuJoCo's own handler appends to MUJOCO_LOG.TXT in the working folder)


__getattr__, __dir__ = lazy_names(__name__, _WHERE, __all__)
