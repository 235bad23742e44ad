"""What `stewart model` prints: a platform's geometry and its static and inertial facts at home."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..dynamics import inverse_dynamics, mass_matrix
from ..kinematics import leg_unit_vectors, singularity_measures
from ..platform import Platform

__all__ = ["PlantSummary", "plant_summary"]


class PlantSummary(NamedTuple):
    name: str
    base_points: np.ndarray  #: (6, 3) [m]
    top_points: np.ndarray  #: (6, 3) [m], platform frame
    home_height: float  #: [m]
    home_leg_lengths: np.ndarray  #: (6,) [m]
    holding_forces: np.ndarray  #: (6,) leg forces that hold the platform still at home [N]
    cond2_J: float  #: cond_2(J) at home, the 2-norm condition number
    sigma_min_J: float  #: smallest singular value of J at home
    mass_eigenvalues: np.ndarray  #: (6,) eigenvalues of M at home, ascending [kg, kg m^2 mixed]
    total_weight: float  #: weight of all 13 bodies [N]
    supported_weight: float  #: vertical sum of the holding forces, sum_i tau_i u_iz [N]
    force_limit: float  #: [N]


def plant_summary(platform: Platform) -> PlantSummary:
    """Home-pose facts about ``platform``.

    ``supported_weight`` is what the actuators carry vertically. It is less than
    ``total_weight`` because the base joints carry part of each leg's own weight.
    """
    q0 = np.zeros(6)
    tau = inverse_dynamics(platform, q0, q0, q0).tau
    sm = singularity_measures(platform, q0)
    u = leg_unit_vectors(platform, q0)
    return PlantSummary(
        name=platform.name,
        base_points=platform.base_points,
        top_points=platform.top_points,
        home_height=platform.home_height,
        home_leg_lengths=platform.home_leg_lengths,
        holding_forces=tau,
        cond2_J=sm.cond,
        sigma_min_J=sm.sigma_min,
        mass_eigenvalues=np.linalg.eigvalsh(mass_matrix(platform, q0)),
        total_weight=platform.total_mass * platform.gravity,
        supported_weight=float(tau @ u[:, 2]),
        force_limit=platform.force_limit,
    )
