"""C(q, q') from the Christoffel symbols of M, so that M' - 2C is skew-symmetric (Property 5).

    c_ijk = 1/2 (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k),   C_kj = sum_i c_ijk q'_i,

which with ``A[:, j] = (dM/dq_j) q'`` is ``C = 1/2 (M' + A - A^T)``, and so
``M' - 2C = A^T - A``.

The partial derivatives dM/dq_j are taken by complex step, ``Im M(q + i h e_j) / h``
(Squire and Trapp 1998): no subtraction, so they are exact to rounding for h = 1e-30. The mass
matrix is written with analytic operations only, which is what makes this valid.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..kinematics.arguments import finite_array, finite_result, pose_array
from ..platform import Platform
from .model import _mass_matrices

__all__ = ["mass_matrix_partials", "coriolis_matrix"]

_COMPLEX_STEP = 1e-30


def mass_matrix_partials(platform: Platform, q) -> np.ndarray:
    """dM/dq_j for j = 0..5, shape (6, 6, 6): ``out[j] = dM/dq_j``, at pose ``q`` (6,) [m, rad].

    Raises
    ------
    ValidationError
        If ``q`` is not six finite real numbers (the complex step is taken here, not by the caller),
        or the partials overflow float64.
    """
    q = pose_array("q", q)
    return finite_result(lambda: _partials(platform, q), "dM/dq", ("q", q))


def _partials(platform: Platform, q: np.ndarray) -> np.ndarray:
    # the six complex steps as one stack of poses: q + i h e_j in row j
    Q = np.repeat(q.astype(complex)[None, :], 6, axis=0) + 1j * _COMPLEX_STEP * np.eye(6)
    return _mass_matrices(platform, Q).imag / _COMPLEX_STEP


def coriolis_matrix(platform: Platform, q: ArrayLike, qdot: ArrayLike) -> np.ndarray:
    """C(q, q') built from Christoffel symbols of M, shape (6, 6).

    Parameters
    ----------
    platform : Platform
    q : array_like, shape (6,) [m, rad]
    qdot : array_like, shape (6,) [m/s, rad/s]

    Raises
    ------
    ValidationError
        If ``q`` or ``qdot`` is not six finite real numbers, or C overflows float64.
    """
    q, qdot = pose_array("q", q), finite_array("qdot", qdot)
    return finite_result(lambda: _coriolis(platform, q, qdot), "C(q, q')", ("q", q), ("qdot", qdot))


def _coriolis(platform: Platform, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
    dM = _partials(platform, q)
    M_dot = np.tensordot(qdot, dM, axes=1)  # sum_i q'_i dM/dq_i
    A = np.einsum("jkl,l->kj", dM, qdot)  # A[:, j] = dM/dq_j q'
    return 0.5 * (M_dot + A - A.T)
