"""One drawing style per controller, the same in every figure (runs, the reproduction, campaigns,
the animation): the paper's two laws keep fixed colours, the other built-in types theirs, a
feedforward variant (a name ending in ``-ff``) its base's colour dash-dotted, and any other name a
colour of its own from a fixed cycle, chosen by the name (so that it does not depend on the order
in which controllers are drawn)."""

from __future__ import annotations

import zlib

__all__ = ["controller_style", "controller_color", "set_type_color", "LIMIT_STYLE"]

#: By controller name (the paper's and the shipped scenarios'), else by type.
_BY_NAME = {"TCAC": ("C3", "--"), "AC": ("C0", "-"), "TPD": ("C4", "-"), "PD": ("C1", "-"), "PID": ("C2", "-"),
            "PIDf": ("C2", ":")}
#: By controller type: each type's declared colour (``ControllerType.style``), set when the type is
#: registered or found (stewart.control.registry); this layer knows no type itself.
_BY_TYPE: dict[str, str] = {}
_CYCLE = ("C5", "C6", "C7", "C8", "C9", "#8c564b", "#17becf", "#bcbd22")
#: Force limits: thin black lines.
LIMIT_STYLE = {"color": "k", "lw": 0.9, "ls": "-"}


def controller_style(name: str, type_: str | None = None) -> dict:
    """Matplotlib keyword arguments ``color`` and ``ls`` for controller ``name`` (of ``type_``)."""
    if name in _BY_NAME:
        color, ls = _BY_NAME[name]
        return {"color": color, "ls": ls}
    for suffix in ("-ff", "_ff", "-FF"):
        if name.endswith(suffix):
            base = controller_style(name[: -len(suffix)], type_)
            return {"color": base["color"], "ls": "-."}
    if type_ in _BY_TYPE:
        return {"color": _BY_TYPE[type_], "ls": ":"}
    return {"color": _CYCLE[zlib.crc32(name.encode()) % len(_CYCLE)], "ls": ":"}


def set_type_color(type_: str, color: str) -> None:
    """Draw the controllers of type ``type_`` in ``color`` (a matplotlib colour spec) unless their
    name has a style of its own."""
    _BY_TYPE[type_] = color


def controller_color(name: str, type_: str | None = None) -> str:
    """The colour alone (for plotly and other non-matplotlib drawing), as a matplotlib colour spec."""
    return controller_style(name, type_)["color"]
