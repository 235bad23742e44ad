"""The one term the task-space model leaves out: each leg's spin about its own axis.

A leg hangs on a universal joint at its base. With the first hinge axis ``a1_i`` fixed in the base
and the second ``a2_i`` perpendicular to both ``a1_i`` and the leg, the leg's angular velocity is
``theta1' a1 + theta2' a2``, so its spin about the leg axis is

    w_spin,i = theta1' (a1_i . u_i) = -(a1_i . u_i) / (|u_i x a1_i| L_i) a2_i^T s_i'.

The bodies' axial inertias then add ``1/2 (I_ad + I_au) w_spin,i^2`` to the kinetic energy, i.e.
``Delta M = sum_i (I_ad + I_au) w_i w_i^T``. We take ``a1_i`` horizontal and perpendicular to leg i at
home (``a1_i = e_z x u_i(home)``, normalised), the mounting the MuJoCo plant uses; then the spin
vanishes at home and grows with the tilt away from it. :func:`spin_inertia_ratio` measures the size
of the neglected term relative to M.
"""

from __future__ import annotations

import numpy as np

from ..kinematics import leg_geometry
from ..kinematics.arguments import finite_array
from ..platform import Platform
from .model import _mass_matrix, _top_vertex_jacobians

__all__ = ["universal_joint_axes", "spin_inertia", "spin_inertia_ratio"]


def universal_joint_axes(platform: Platform) -> np.ndarray:
    """First hinge axis of each base universal joint, shape (6, 3): horizontal, perpendicular to
    the leg at home."""
    u0 = leg_geometry(platform, np.zeros(6)).u
    a1 = np.cross([0.0, 0.0, 1.0], u0)
    return a1 / np.sqrt(np.sum(a1 * a1, axis=1))[:, None]


def spin_inertia(platform: Platform, q) -> np.ndarray:
    """Delta M(q), the inertia the neglected leg spin would add, shape (6, 6) [kg m^2 mixed].

    Unchecked and analytic in ``q``: the MuJoCo cross-check takes its derivatives by complex step.
    """
    g = leg_geometry(platform, q)
    a1 = universal_joint_axes(platform)
    cross = np.cross(g.u, a1)
    sin_ = np.sqrt(np.sum(cross * cross, axis=1))
    a2 = cross / sin_[:, None]
    coeff = -np.sum(a1 * g.u, axis=1) / (sin_ * g.L)
    Js = _top_vertex_jacobians(g.a, g.E)
    W = coeff[:, None] * np.einsum("na,nai->ni", a2, Js)  # (6 legs, 6): spin_i = W[i] . q'
    I_axial = platform.lower_leg.inertia_axial + platform.upper_leg.inertia_axial
    return I_axial * W.T @ W


def spin_inertia_ratio(platform: Platform, q) -> float:
    """Largest relative change of kinetic energy from the neglected spin at pose q:
    ``max_v (v^T Delta M v) / (v^T M v)``, the largest generalised eigenvalue of (Delta M, M)."""
    from scipy.linalg import eigh
    q = finite_array("q", q)
    return float(eigh(spin_inertia(platform, q), _mass_matrix(platform, q), eigvals_only=True)[-1])
