"""``type = "ac"``: adaptive control (22), the member of (17) with ``LP2 = 0``, lifted by J^-T.

Its scenario keys keep the paper's names: ``LP`` and ``KP`` are (17)'s LP1 and KP1. The compiled
kind ``KIND_BOUNDED`` (:mod:`stewart._jit.control_law`, ``BOUNDED_LAYOUT``).
"""

from __future__ import annotations

from pydantic import Field

from ..declaration import ControllerType, DesignSpace
from .bounded import bounded_maker
from .keys import FEEDFORWARD_DOC, Feedforward, Gain3, Gain6, Params, Vec3

__all__ = ["AC", "ACParams"]


class ACParams(Params):
    """The keys of ``type = "ac"``."""

    LP: Gain6 = Field(description="Bound of the term LP Tanh(KP e) [N, N m] (LP1 of (17)).")
    LD: Gain6 = Field(description="Bound of the damping term LD Tanh(KD e') [N, N m].")
    Gamma: Gain3 = Field(description="Adaptation gain of phi_hat (19)-(21).")
    epsilon: float = Field(description="Weight of Tanh(KP e) in the adaptation law (20), >= 0.")
    phi_min: Vec3 = Field(description="Lower bounds of [m_top, m_lower, m_upper] [kg] for phi_hat.")
    phi_max: Vec3 = Field(description="Upper bounds of [m_top, m_lower, m_upper] [kg] for phi_hat.")
    KP: Gain6 = Field(1.0, description="Slope of Tanh(KP e) [1/m, 1/rad] (KP1 of (17)).")
    KD: Gain6 = Field(1.0, description="Slope of Tanh(KD e') [s/m, s/rad].")
    phi0: Vec3 | None = Field(None, description="Initial phi_hat [kg]; unset: phi_min.")
    feedforward: Feedforward = Field("none", description=FEEDFORWARD_DOC)


#: BoundedGains field -> scenario key; (22) is (17) with LP2 = 0 (KP2 and alpha then play no part).
GAIN_KEYS = {
    "LP1": "LP",
    "LD": "LD",
    "KP1": "KP",
    "KD": "KD",
    "Gamma": "Gamma",
    "epsilon": "epsilon",
    "phi_min": "phi_min",
    "phi_max": "phi_max",
    "phi0": "phi0",
}

AC = ControllerType.from_params(
    "ac",
    ACParams,
    bounded_maker("ac", GAIN_KEYS, adaptive=True),
    "adaptive control (22): (17) with LP2 = 0",
    bounded=True,
    adaptive=True,
    certifiable=True,
    tracking=True,
    style="C0",
    compiled="KIND_BOUNDED",
    design_space=DesignSpace(("LP", "LD", "KP", "KD"), amplitude="LP", alpha=False),
    gain_keys=GAIN_KEYS,
    scaled_gains=("LP",),
)
