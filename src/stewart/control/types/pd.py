"""``type = "pd"``: PD with exact gravity compensation, ``tau = J^-T [G(q) + ff - KP e - KD e']``
(linear, unsaturated: outside the bounded family). The compiled kind ``KIND_LINEAR_PD``
(:mod:`stewart._jit.control_law`, ``PD_LAYOUT``)."""

from __future__ import annotations

from pydantic import Field

from ..controllers import LinearPD
from ..declaration import ControllerType
from .keys import FEEDFORWARD_DOC, Feedforward, Gain6, Params

__all__ = ["PD", "PDParams"]


class PDParams(Params):
    """The keys of ``type = "pd"``."""

    KP: Gain6 = Field(description="The proportional gain [N/m, N m/rad].")
    KD: Gain6 = Field(description="The derivative gain [N s/m, N m s/rad].")
    feedforward: Feedforward = Field("none", description=FEEDFORWARD_DOC)


def _make(name: str, p: dict) -> LinearPD:
    return LinearPD(name, KP=p["KP"], KD=p["KD"], feedforward=p["feedforward"])


PD = ControllerType.from_params(
    "pd", PDParams, _make, "linear PD with the model's gravity", tracking=True, style="C1", compiled="KIND_LINEAR_PD"
)
