"""Orientation: R = Ry(gamma) Rx(beta) Rz(delta) and its Euler-rate map (the conventions of docs/model.md).

The underscored functions are written with plain arithmetic so that they also accept complex
input; the dynamics uses that for complex-step derivatives of M(q). The public ones check their
arguments first (three finite real numbers: :mod:`.arguments`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .arguments import finite_array

__all__ = ["rotation", "euler_rate_matrix", "euler_rate_matrix_dot", "EULER_SINGULAR_COS", "rotations",
           "euler_rate_matrices", "euler_rate_matrix_dots"]

#: ``|cos(beta)| = |det E|`` at or below which E, and the mass matrix with it, counts as singular:
#: M's smallest eigenvalue scales as cos(beta)^2, so below 1e-6 it sinks towards the rounding of
#: M's large ones (about 1e-13 of them on the presets) and q'' would be noise. Both
#: :func:`stewart.forward_dynamics` and :func:`stewart.fast.forward_dynamics` refuse such poses.
EULER_SINGULAR_COS = 1e-6


def rotation(theta: ArrayLike) -> np.ndarray:
    """R = Ry(gamma) Rx(beta) Rz(delta), the platform orientation of (A7)-(A15).

    Parameters
    ----------
    theta : array_like, shape (3,) [rad]
        ``[beta, gamma, delta]`` = ``q[3:6]``.

    Returns
    -------
    R : ndarray, shape (3, 3)
        Maps platform-frame vectors to the world frame.

    Raises
    ------
    ValidationError
        If ``theta`` is not three finite real numbers.
    """
    return _rotation(finite_array("theta", theta, (3,)))


def _rotation(theta) -> np.ndarray:
    """:func:`rotation` without the checks (accepts complex angles)."""
    beta, gamma, delta = theta
    cb, sb = np.cos(beta), np.sin(beta)
    cg, sg = np.cos(gamma), np.sin(gamma)
    cd, sd = np.cos(delta), np.sin(delta)
    # Ry(gamma) Rx(beta) Rz(delta) multiplied out (one array, not two 3x3 products: a third of the
    # time, and the same expression for the interval and dual numbers the certifier passes)
    sb_sd, sb_cd = sb * sd, sb * cd
    return np.array([[cg * cd + sg * sb_sd, sg * sb_cd - cg * sd, sg * cb],
                     [cb * sd, cb * cd, -sb],
                     [cg * sb_sd - sg * cd, sg * sd + cg * sb_cd, cg * cb]])


def euler_rate_matrix(theta: ArrayLike) -> np.ndarray:
    """E(theta), the map from Euler rates to world-frame angular velocity: omega = E theta_dot.

    Column k is the world-frame axis of the k-th rate: ``e_beta = Ry(gamma) e_x``,
    ``e_gamma = e_y``, ``e_delta = Ry(gamma) Rx(beta) e_z``. ``det E = cos(beta)``, so the
    parametrisation is singular at beta = +-pi/2.

    Parameters
    ----------
    theta : array_like, shape (3,) [rad]

    Returns
    -------
    E : ndarray, shape (3, 3)

    Raises
    ------
    ValidationError
        If ``theta`` is not three finite real numbers.
    """
    return _euler_rate_matrix(finite_array("theta", theta, (3,)))


def _euler_rate_matrix(theta) -> np.ndarray:
    """:func:`euler_rate_matrix` without the checks (accepts complex angles)."""
    beta, gamma, _ = theta
    cb, sb = np.cos(beta), np.sin(beta)
    cg, sg = np.cos(gamma), np.sin(gamma)
    zero = 0 * cb  # of the angles' shape and type, so that (3, n) angles give (3, 3, n)
    one = zero + 1
    return np.array([[cg, zero, sg * cb], [zero, one, -sb], [-sg, zero, cg * cb]])


def euler_rate_matrix_dot(theta, theta_dot) -> np.ndarray:
    """dE/dt along ``theta_dot``, shape (3, 3). Gives the angular acceleration
    ``omega_dot = E theta_ddot + Edot theta_dot``.

    Parameters
    ----------
    theta : array_like, shape (3,) [rad]
    theta_dot : array_like, shape (3,) [rad/s]

    Raises
    ------
    ValidationError
        If either is not three finite real numbers.
    """
    return _euler_rate_matrix_dot(finite_array("theta", theta, (3,)), finite_array("theta_dot", theta_dot, (3,)))


def _euler_rate_matrix_dot(theta, theta_dot) -> np.ndarray:
    """:func:`euler_rate_matrix_dot` without the checks (accepts complex input)."""
    beta, gamma, _ = theta
    bd, gd, _ = theta_dot
    cb, sb = np.cos(beta), np.sin(beta)
    cg, sg = np.cos(gamma), np.sin(gamma)
    zero = 0 * bd
    return np.array([
        [-sg * gd, zero, -sb * sg * bd + cb * cg * gd],
        [zero, zero, -cb * bd],
        [-cg * gd, zero, -sb * cg * bd - cb * sg * gd],
    ])


def rotations(theta) -> np.ndarray:
    """:func:`rotation` at each row of ``theta`` (n, 3) [rad]: shape (n, 3, 3). No checks (finite angles are the
    caller's)."""
    return np.moveaxis(_rotation(np.asarray(theta, dtype=float).T), -1, 0)


def euler_rate_matrices(theta) -> np.ndarray:
    """:func:`euler_rate_matrix` at each row of ``theta`` (n, 3) [rad]: shape (n, 3, 3). No checks."""
    return np.moveaxis(_euler_rate_matrix(np.asarray(theta, dtype=float).T), -1, 0)


def euler_rate_matrix_dots(theta, theta_dot) -> np.ndarray:
    """:func:`euler_rate_matrix_dot` at each row of ``theta``, ``theta_dot`` (n, 3): shape (n, 3, 3). No checks."""
    return np.moveaxis(_euler_rate_matrix_dot(np.asarray(theta, dtype=float).T, np.asarray(theta_dot, dtype=float).T),
                       -1, 0)
