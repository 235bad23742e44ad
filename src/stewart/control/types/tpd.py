"""``type = "tpd"``: the terminal PD with gravity compensation of ref. [23], TCAC's feedback with
the model's exact G(q) and no adaptation.

``tau = J^-T [G(q) + ff - LP1 Tanh(KP1 e) - LP2 Tanh(KP2 sig(e)^alpha) - LD Tanh(KD e')]``; the
compiled kind ``KIND_BOUNDED`` (:mod:`stewart._jit.control_law`, ``BOUNDED_LAYOUT``, ``adaptive = 0``).
"""

from __future__ import annotations

from pydantic import Field

from ..declaration import ControllerType
from .bounded import bounded_maker
from .keys import FEEDFORWARD_DOC, Feedforward, Gain6, Params

__all__ = ["TPD", "TPDParams"]


class TPDParams(Params):
    """The keys of ``type = "tpd"``."""

    LP1: Gain6 = Field(description="Bound of the term LP1 Tanh(KP1 e) [N, N m].")
    LP2: Gain6 = Field(description="Bound of the terminal term LP2 Tanh(KP2 sig(e)^alpha) [N, N m].")
    LD: Gain6 = Field(description="Bound of the damping term LD Tanh(KD e') [N, N m].")
    alpha: float = Field(description="Exponent of sig(e)^alpha, in (0, 1].")
    KP1: Gain6 = Field(1.0, description="Slope of Tanh(KP1 e) [1/m, 1/rad].")
    KP2: Gain6 = Field(1.0, description="Slope of the terminal term [1/m, 1/rad].")
    KD: Gain6 = Field(1.0, description="Slope of Tanh(KD e') [s/m, s/rad].")
    feedforward: Feedforward = Field("none", description=FEEDFORWARD_DOC)


#: BoundedGains field -> scenario key: no adaptation, so no Gamma, epsilon or projection bounds.
GAIN_KEYS = {k: k for k in ("LP1", "LP2", "LD", "KP1", "KP2", "KD", "alpha")}

TPD = ControllerType.from_params(
    "tpd",
    TPDParams,
    bounded_maker("tpd", GAIN_KEYS, adaptive=False),
    "terminal PD with the model's gravity (ref. [23])",
    bounded=True,
    adaptive=False,
    certifiable=True,
    tracking=True,
    style="C4",
    compiled="KIND_BOUNDED",
    gain_keys=GAIN_KEYS,
    scaled_gains=("LP1", "LP2"),
)  # no design space: design searches adaptive laws
