"""Orientation: R = Ry(gamma) Rx(beta) Rz(delta) and its Euler-rate map (SPEC conventions).

All functions are written with plain arithmetic so that they also accept complex input; the
dynamics uses that for complex-step derivatives of M(q).
"""

from __future__ import annotations

import numpy as np

__all__ = ["rotation", "euler_rate_matrix", "euler_rate_matrix_dot"]


def rotation(theta) -> np.ndarray:
    """R = Ry(gamma) Rx(beta) Rz(delta), the platform orientation of (A7)-(A15).

    Parameters
    ----------
    theta : array_like, shape (3,) [rad]
        ``[beta, gamma, delta]`` = ``q[3:6]``.

    Returns
    -------
    R : ndarray, shape (3, 3)
        Maps platform-frame vectors to the world frame.
    """
    beta, gamma, delta = theta
    cb, sb = np.cos(beta), np.sin(beta)
    cg, sg = np.cos(gamma), np.sin(gamma)
    cd, sd = np.cos(delta), np.sin(delta)
    Rx = np.array([[1, 0, 0], [0, cb, -sb], [0, sb, cb]])
    Ry = np.array([[cg, 0, sg], [0, 1, 0], [-sg, 0, cg]])
    Rz = np.array([[cd, -sd, 0], [sd, cd, 0], [0, 0, 1]])
    return Ry @ Rx @ Rz


def euler_rate_matrix(theta) -> np.ndarray:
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
    """
    beta, gamma, _ = theta
    cb, sb = np.cos(beta), np.sin(beta)
    cg, sg = np.cos(gamma), np.sin(gamma)
    return np.array([[cg, 0, sg * cb], [0, 1, -sb], [-sg, 0, cg * cb]])


def euler_rate_matrix_dot(theta, theta_dot) -> np.ndarray:
    """dE/dt along ``theta_dot``, shape (3, 3). Gives the angular acceleration
    ``omega_dot = E theta_ddot + Edot theta_dot``."""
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
