"""Forward and inverse dynamics of M q'' + h(q, q') + G(q) = J^T tau (erratum 1: J^T, not J)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ..errors import SingularPoseError
from ..kinematics.arguments import finite_array, finite_result, pose_array
from ..kinematics.legs import _jacobian
from ..kinematics.rotation import EULER_SINGULAR_COS
from ..platform import Platform
from .model import _bias_forces, _gravity, _mass_matrix

__all__ = ["forward_dynamics", "inverse_dynamics", "InverseDynamicsResult", "SINGULAR_COND"]

#: cond_2(J) above which J^T is treated as singular and inverse dynamics falls back to least squares.
SINGULAR_COND = 1e8


def forward_dynamics(platform: Platform, q: ArrayLike, qdot: ArrayLike, tau: ArrayLike) -> np.ndarray:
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

    Raises
    ------
    ValidationError
        If ``q``, ``qdot`` or ``tau`` is not six finite real numbers, or q'' overflows float64
        (huge forces or velocities; the error names the largest argument).
    SingularPoseError
        If M is not numerically positive definite: E singular to working precision,
        ``|cos(beta)| <=`` :data:`~stewart.kinematics.rotation.EULER_SINGULAR_COS`, or the Cholesky
        factorisation fails. :func:`stewart.fast.forward_dynamics` refuses the same poses.
    """
    # here, not at the top: scipy.linalg costs a large part of a second to import
    from scipy.linalg import LinAlgError, cho_factor, cho_solve
    q, qdot, tau = pose_array("q", q), finite_array("qdot", qdot), finite_array("tau", tau)
    if not abs(np.cos(q[3])) > EULER_SINGULAR_COS:
        raise _singular(q)

    def solve() -> np.ndarray:
        rhs = _jacobian(platform, q).T @ tau - _bias_forces(platform, q, qdot) - _gravity(platform, q)
        try:
            factor = cho_factor(_mass_matrix(platform, q), lower=True, check_finite=False)
        except LinAlgError:
            raise _singular(q) from None
        return cho_solve(factor, rhs, check_finite=False)

    return finite_result(solve, "q''", ("q", q), ("qdot", qdot), ("tau", tau))


def _singular(q: np.ndarray) -> SingularPoseError:
    return SingularPoseError(f"mass matrix not positive definite at q = {q.tolist()} "
                             f"(|cos(beta)| <= {EULER_SINGULAR_COS:g}: the Euler-rate map is singular)")


class InverseDynamicsResult(NamedTuple):
    tau: np.ndarray  #: (6,) leg forces [N]
    singular: bool  #: True when J was (numerically) singular and tau is a least-squares fit
    residual: float  #: ||J^T tau - (M q'' + C q' + G)|| [N, N m]; zero unless singular


def inverse_dynamics(platform: Platform, q: ArrayLike, qdot: ArrayLike, qddot: ArrayLike) -> InverseDynamicsResult:
    """Leg forces producing ``q''``: solve ``J^T tau = M q'' + C q' + G``.

    Where cond_2(J) exceeds :data:`SINGULAR_COND` the system has no exact solution in general; the
    minimum-norm least-squares tau is returned with ``singular=True`` and its residual (a result,
    not an error: the flag is the contract).

    Parameters
    ----------
    platform : Platform
    q : array_like, shape (6,) [m, rad]
    qdot : array_like, shape (6,) [m/s, rad/s]
    qddot : array_like, shape (6,) [m/s^2, rad/s^2]

    Raises
    ------
    ValidationError
        If ``q``, ``qdot`` or ``qddot`` is not six finite real numbers, or tau overflows float64.
    """
    q, qdot, qddot = pose_array("q", q), finite_array("qdot", qdot), finite_array("qddot", qddot)
    return finite_result(lambda: _inverse(platform, q, qdot, qddot), "tau",
                         ("q", q), ("qdot", qdot), ("qddot", qddot))


def _inverse(platform: Platform, q: np.ndarray, qdot: np.ndarray, qddot: np.ndarray) -> InverseDynamicsResult:
    J = _jacobian(platform, q)
    wrench = _mass_matrix(platform, q) @ qddot + _bias_forces(platform, q, qdot) + _gravity(platform, q)
    if not np.isfinite(wrench).all():  # cond and lstsq raise on NaN: the caller reports the overflow
        return InverseDynamicsResult(wrench, False, 0.0)
    if np.linalg.cond(J) <= SINGULAR_COND:
        return InverseDynamicsResult(np.linalg.solve(J.T, wrench), False, 0.0)
    tau, *_ = np.linalg.lstsq(J.T, wrench, rcond=None)
    return InverseDynamicsResult(tau, True, float(np.linalg.norm(J.T @ tau - wrench)))
