"""The members of the bounded family (17): what builds a :class:`~stewart.control.BoundedController`
from a type's scenario keys, so that a member's module declares only its keys and how they name
the gains."""

from __future__ import annotations

from collections.abc import Mapping

from ..controllers import BoundedController
from ..gains import BoundedGains

__all__ = ["PHI_UNUSED", "bounded_maker"]

#: The terminal PD uses the model's G, not phi_hat: any valid bounds [kg].
PHI_UNUSED = (1.0, 1.0, 1.0)
#: The gains of (17) a member may leave out, and the value that leaves their term out.
_FIXED = {"LP2": 0.0, "KP2": 1.0, "alpha": 1.0, "Gamma": 0.0, "epsilon": 0.0, "phi_min": PHI_UNUSED, "phi_max": PHI_UNUSED}


def bounded_maker(type_: str, gain_keys: Mapping[str, str], adaptive: bool):
    """``make(name, params)`` for a member of the family (17).

    Parameters
    ----------
    type_ : str
        The controllers' ``type`` label.
    gain_keys : mapping
        Each :class:`~stewart.control.BoundedGains` field the member sets -> its scenario key
        (AC names LP1 ``LP``); the others take the value that leaves their term out (LP2 = 0,
        KP2 = alpha = 1, no adaptation).
    adaptive : bool
        Gravity through ``Y phi_hat`` with the adaptive law (19)-(21); False: the model's exact G.
    """
    unknown = set(gain_keys) - set(BoundedGains.__dataclass_fields__)
    if unknown:
        raise ValueError(f"{type_}: {sorted(unknown)} are not BoundedGains fields")

    def make(name: str, p: dict) -> BoundedController:
        gains = {f: v for f, v in _FIXED.items() if f not in gain_keys}
        gains.update({f: p[key] for f, key in gain_keys.items() if f != "phi0"})
        phi0 = p.get(gain_keys["phi0"]) if "phi0" in gain_keys else None
        gains["phi0"] = gains["phi_min"] if phi0 is None else phi0  # Section 4: phi_hat starts at phi_min
        return BoundedController(
            name, BoundedGains(**gains), adaptive=adaptive, type=type_, feedforward=p.get("feedforward", "none")
        )

    return make
