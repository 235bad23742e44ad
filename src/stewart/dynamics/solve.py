"""Forward and inverse dynamics of M q'' + h(q, q') + G(q) = J^T tau (erratum 1: J^T, not J)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..kinematics import jacobian
from ..platform import Platform
from .model import bias_forces, gravity, mass_matrix

__all__ = ["forward_dynamics", "inverse_dynamics", "InverseDynamicsResult", "SINGULAR_COND"]

#: cond(J) above which J^T is treated as singular and inverse dynamics falls back to least squares.
SINGULAR_COND = 1e8


def forward_dynamics(platform: Platform, q, qdot, tau) -> np.ndarray:
    """q'' from leg forces: ``M q'' = J^T tau - C q' - G``.

    Parameters
    ----------
    platform : Platform
    q : array_like, shape (6,) [m, rad]
    qdot : array_like, shape (6,) [m/s, rad/s]
    tau : array_like, shape (6,) [N], positive extends the leg

    Returns
    -------
    qddot : ndarray, shape (6,) [m/s^2, rad/s^2]
    """
    rhs = jacobian(platform, q).T @ np.asarray(tau, dtype=float) - bias_forces(platform, q, qdot) - gravity(platform, q)
    return np.linalg.solve(mass_matrix(platform, q), rhs)


class InverseDynamicsResult(NamedTuple):
    tau: np.ndarray  #: (6,) leg forces [N]
    singular: bool  #: True when J was (numerically) singular and tau is a least-squares fit
    residual: float  #: ||J^T tau - (M q'' + C q' + G)|| [N, N m]; zero unless singular


def inverse_dynamics(platform: Platform, q, qdot, qddot) -> InverseDynamicsResult:
    """Leg forces producing ``q''``: solve ``J^T tau = M q'' + C q' + G``.

    Where cond(J) exceeds :data:`SINGULAR_COND` the system has no exact solution in general; the
    minimum-norm least-squares tau is returned with ``singular=True`` and its residual.
    """
    J = jacobian(platform, q)
    wrench = mass_matrix(platform, q) @ np.asarray(qddot, dtype=float) + bias_forces(platform, q, qdot) + gravity(platform, q)
    if np.linalg.cond(J) <= SINGULAR_COND:
        return InverseDynamicsResult(np.linalg.solve(J.T, wrench), False, 0.0)
    tau, *_ = np.linalg.lstsq(J.T, wrench, rcond=None)
    return InverseDynamicsResult(tau, True, float(np.linalg.norm(J.T @ tau - wrench)))
