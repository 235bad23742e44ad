"""``type = "pid"``: the MathWorks demo's PID on each leg's length, ``Kp e_L + Ki int e_L + Kd e_L'``
with ``e_L = L_d - L``. The compiled kind ``KIND_PID`` (:mod:`stewart._jit.control_law`, ``PID_LAYOUT``)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from ..controllers import LegPID
from ..declaration import ControllerType
from .keys import Params

__all__ = ["PID", "PIDParams"]


class PIDParams(Params):
    """The keys of ``type = "pid"``."""

    Kp: float = Field(4e6, description="Proportional gain on each leg's length error [N/m], >= 0.")
    Ki: float = Field(1e6, description="Integral gain [N/(m s)], > 0.")
    Kd: float = Field(1e4, description="Derivative gain [N s/m], >= 0.")
    rate: Literal["analytic", "filtered"] = Field(
        "analytic", description="The legs' reference rate L_d': analytic, or a first-order filter of L_d."
    )


def _make(name: str, p: dict) -> LegPID:
    return LegPID(name, Kp=p["Kp"], Ki=p["Ki"], Kd=p["Kd"], rate=p["rate"])


PID = ControllerType.from_params(
    "pid", PIDParams, _make, "the MathWorks demo's per-leg PID on leg lengths", tracking=True, style="C2", compiled="KIND_PID"
)
