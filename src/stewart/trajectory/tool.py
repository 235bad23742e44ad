"""A tool point: poses given for a point fixed on the top (a cockpit's eye point, a tool tip), turned into the
poses of the top's reference point that the model and the laws use.

With ``r`` the point in the top frame [m] and the orientation ``R = R(theta)`` shared by both, the point is at
``p_t = p + R r``. So a pose ``[p_t, theta]`` of the point is the top's pose ``[p_t - R r, theta]``, and along a
motion (``omega = E(theta) theta'``, world frame; ``alpha = E theta'' + E' theta'``):

    p'  = p_t'  - omega x (R r),
    p'' = p_t'' - alpha x (R r) - omega x (omega x (R r)).

:class:`ToolPoint` wraps any reference so; :func:`frame_pose` turns one pose; :func:`point_error` is the point's
position error of a run, from its table's ``q`` and ``q_d``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..errors import ValidationError
from ..kinematics.rotation import euler_rate_matrices, euler_rate_matrix_dots, rotation, rotations
from .base import Reference

__all__ = ["ToolPoint", "frame_pose", "point_error", "check_point", "point_terms"]


def check_point(point, field: str = "task.tool_point") -> np.ndarray:
    """``point`` as three finite numbers [m] in the top frame, read-only."""
    try:
        r = np.array(point, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValidationError(field, point, "three finite numbers [m], the point in the top frame") from None
    if r.shape != (3,) or not np.all(np.isfinite(r)):
        raise ValidationError(field, point, "three finite numbers [m], the point in the top frame")
    r.setflags(write=False)
    return r


def frame_pose(pose, point) -> np.ndarray:
    """The top's pose (6,) [m, rad] whose ``point`` (3,) [m] is at ``pose``'s position, with its orientation."""
    pose = np.asarray(pose, dtype=float)
    out = pose.copy()
    out[:3] = pose[:3] - rotation(pose[3:]) @ np.asarray(point, dtype=float)
    return out


def point_error(q: np.ndarray, qd: np.ndarray, point) -> np.ndarray:
    """The point's position error ``(p + R r) - (p_d + R_d r)`` at each row of ``q``, ``qd`` (n, 6), shape (n, 3) [m]
    (rows that are not finite give NaN)."""
    r = np.asarray(point, dtype=float)
    out = np.full((q.shape[0], 3), np.nan)
    for k in range(q.shape[0]):
        if np.all(np.isfinite(q[k])) and np.all(np.isfinite(qd[k])):
            out[k] = (q[k, :3] + rotation(q[k, 3:]) @ r) - (qd[k, :3] + rotation(qd[k, 3:]) @ r)
    return out


def point_terms(theta, theta_dot, theta_ddot, point) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The terms a point ``r`` (3,) [m] fixed on the top adds to the reference point's motion, at each row of the
    orientation ``theta`` and its rates (n, 3): ``a = R r``, ``omega x a`` and ``alpha x a + omega x (omega x a)``
    (module docstring), each (n, 3) [m, m/s, m/s^2]. The point's position, velocity and acceleration are the
    reference point's plus these."""
    R, E = rotations(theta), euler_rate_matrices(theta)
    a = np.einsum("nij,j->ni", R, np.asarray(point, dtype=float))
    w = np.einsum("nij,nj->ni", E, theta_dot)
    alpha = np.einsum("nij,nj->ni", E, theta_ddot) + np.einsum("nij,nj->ni", euler_rate_matrix_dots(theta, theta_dot),
                                                               theta_dot)
    return a, np.cross(w, a), np.cross(alpha, a) + np.cross(w, np.cross(w, a))


@dataclass(frozen=True, eq=False)
class ToolPoint(Reference):
    """The top's reference whose ``point`` follows ``inner`` (module docstring).

    Parameters
    ----------
    inner : Reference
        The motion of the point: its position and the top's orientation.
    point : array_like, shape (3,) [m]
        The point in the top frame.
    """

    type: ClassVar[str] = "tool_point"

    inner: Reference
    point: np.ndarray

    def __post_init__(self):
        if not isinstance(self.inner, Reference):
            raise ValidationError("inner", self.inner, "a stewart.trajectory.Reference")
        object.__setattr__(self, "point", check_point(self.point, "point"))

    def describe(self) -> dict:
        return {"type": self.type, "point": self.point.tolist(), "reference": self.inner.describe()}

    def check_sampling(self, control_period: float) -> None:
        self.inner.check_sampling(control_period)

    def compute(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The inner motion turned by the C core's ``stewart_tool_point_rows``, the function an exported controller
        runs on board (:meth:`numpy_motion` is its oracle)."""
        from .._jit.c_core import call_rows

        out = tuple(np.array(a, dtype=np.float64, order="C") for a in self.inner.evaluate(t))
        return call_rows("stewart_tool_point_rows", out[0].shape[0], self.point, out[0].shape[0], out=out)

    def numpy_motion(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The same in NumPy through :func:`point_terms`: the C core's oracle (equal to rounding)."""
        pt, pt1, pt2 = self.inner.evaluate(t)
        a, a1, a2 = point_terms(pt[:, 3:], pt1[:, 3:], pt2[:, 3:], self.point)
        q, q1, q2 = pt.copy(), pt1.copy(), pt2.copy()
        q[:, :3] -= a
        q1[:, :3] -= a1
        q2[:, :3] -= a2
        return q, q1, q2
