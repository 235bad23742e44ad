"""``type = "tcac"``: terminal converging adaptive control, (17) with the adaptive law (19)-(21).

``tau = J^-T [Y phi_hat + ff - LP1 Tanh(KP1 e) - LP2 Tanh(KP2 sig(e)^alpha) - LD Tanh(KD e')]``;
the compiled kind ``KIND_BOUNDED`` (:mod:`stewart._jit.control_law`, ``BOUNDED_LAYOUT``).
"""

from __future__ import annotations

from pydantic import Field

from ..declaration import ControllerType, DesignSpace
from .bounded import bounded_maker
from .keys import FEEDFORWARD_DOC, Feedforward, Gain3, Gain6, Params, Vec3

__all__ = ["TCAC", "TCACParams"]


class TCACParams(Params):
    """The keys of ``type = "tcac"``."""

    LP1: Gain6 = Field(description="Bound of the term LP1 Tanh(KP1 e) [N, N m].")
    LP2: Gain6 = Field(description="Bound of the terminal term LP2 Tanh(KP2 sig(e)^alpha) [N, N m].")
    LD: Gain6 = Field(description="Bound of the damping term LD Tanh(KD e') [N, N m].")
    alpha: float = Field(description="Exponent of sig(e)^alpha, in (0, 1].")
    Gamma: Gain3 = Field(description="Adaptation gain of phi_hat (19)-(21).")
    epsilon: float = Field(description="Weight of Tanh(KP1 e) in the adaptation law (20), >= 0.")
    phi_min: Vec3 = Field(description="Lower bounds of [m_top, m_lower, m_upper] [kg] for phi_hat.")
    phi_max: Vec3 = Field(description="Upper bounds of [m_top, m_lower, m_upper] [kg] for phi_hat.")
    KP1: Gain6 = Field(1.0, description="Slope of Tanh(KP1 e) [1/m, 1/rad].")
    KP2: Gain6 = Field(1.0, description="Slope of the terminal term [1/m, 1/rad].")
    KD: Gain6 = Field(1.0, description="Slope of Tanh(KD e') [s/m, s/rad].")
    phi0: Vec3 | None = Field(None, description="Initial phi_hat [kg]; unset: phi_min.")
    feedforward: Feedforward = Field("none", description=FEEDFORWARD_DOC)


#: BoundedGains field -> scenario key: TCAC sets every gain of (17) under its own name.
GAIN_KEYS = {k: k for k in ("LP1", "LP2", "LD", "KP1", "KP2", "KD", "alpha", "Gamma", "epsilon", "phi_min", "phi_max", "phi0")}

TCAC = ControllerType.from_params(
    "tcac",
    TCACParams,
    bounded_maker("tcac", GAIN_KEYS, adaptive=True),
    "terminal converging adaptive control, (17) with (19)-(21)",
    bounded=True,
    adaptive=True,
    certifiable=True,
    tracking=True,
    style="C3",
    compiled="KIND_BOUNDED",
    design_space=DesignSpace(("LP1", "LP2", "LD", "KP1", "KP2", "KD"), amplitude="LP1", alpha=True),
    gain_keys=GAIN_KEYS,
    scaled_gains=("LP1", "LP2"),
)
