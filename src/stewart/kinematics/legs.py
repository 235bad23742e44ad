"""Inverse kinematics and the Jacobian J = dL/dq (SPEC; the appendix's (A16)-(A25) generalised).

Leg i joins base point b_i to top vertex ``p + R r_i``:

    s_i = p + R r_i - b_i,   L_i = |s_i|,   u_i = s_i / L_i.

Its rate is ``L_i' = u_i . (p' + omega x a_i)`` with ``a_i = R r_i`` and ``omega = E theta'``,
so row i of J is ``[u_i^T, (a_i x u_i)^T E]``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..platform import Platform
from .rotation import euler_rate_matrix, rotation

__all__ = ["LegGeometry", "leg_geometry", "leg_vectors", "leg_lengths", "leg_unit_vectors",
           "jacobian", "inverse_kinematics", "pose_position"]


class LegGeometry(NamedTuple):
    """Everything the kinematics and dynamics need at one pose (shapes for six legs)."""

    R: np.ndarray  #: (3, 3) platform orientation
    E: np.ndarray  #: (3, 3) Euler-rate map
    a: np.ndarray  #: (6, 3) top vertices relative to the centre of mass, world frame, R r_i [m]
    s: np.ndarray  #: (6, 3) leg vectors [m]
    L: np.ndarray  #: (6,) leg lengths [m]
    u: np.ndarray  #: (6, 3) unit leg vectors


def pose_position(platform: Platform, q) -> np.ndarray:
    """World position of the platform's centre of mass, ``p = (X, Y, h0 + Z)``, shape (3,) [m]."""
    return np.asarray(q[:3]) + platform.home_position


def leg_geometry(platform: Platform, q) -> LegGeometry:
    """Leg vectors, lengths and directions at pose ``q``.

    Parameters
    ----------
    platform : Platform
    q : array_like, shape (6,) [m, rad]
        ``[X, Y, Z, beta, gamma, delta]``, displacement from home.
    """
    q = np.asarray(q)
    R = rotation(q[3:])
    E = euler_rate_matrix(q[3:])
    a = platform.top_points @ R.T
    s = pose_position(platform, q) + a - platform.base_points
    L = np.sqrt(np.sum(s * s, axis=1))  # not np.linalg.norm: keeps complex-step input analytic
    return LegGeometry(R, E, a, s, L, s / L[:, None])


def leg_vectors(platform: Platform, q) -> np.ndarray:
    """Leg vectors ``s_i = p + R r_i - b_i``, shape (6, 3) [m]."""
    return leg_geometry(platform, q).s


def leg_lengths(platform: Platform, q) -> np.ndarray:
    """Leg lengths ``L_i``, shape (6,) [m]: the inverse kinematics."""
    return leg_geometry(platform, q).L


inverse_kinematics = leg_lengths


def leg_unit_vectors(platform: Platform, q) -> np.ndarray:
    """Unit leg vectors ``u_i`` (base to top), shape (6, 3)."""
    return leg_geometry(platform, q).u


def jacobian(platform: Platform, q) -> np.ndarray:
    """J = dL/dq in closed form, shape (6, 6): ``L' = J q'``.

    Row i is ``[u_i^T, (a_i x u_i)^T E]`` (the appendix's (A25) with erratum 2, for any geometry).
    """
    g = leg_geometry(platform, q)
    return np.hstack([g.u, np.cross(g.a, g.u) @ g.E])
