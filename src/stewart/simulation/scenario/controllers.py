"""The controllers a scenario names: :class:`ControllerSpec` (a name, a type, its keys), the
check of a ``[[controller]]`` table, and :func:`build_controller`, which makes a fresh controller
from a spec for each run."""

from __future__ import annotations

from dataclasses import dataclass
from difflib import get_close_matches
from typing import Any

from ..._internal.names import check_name
from ...control import Controller
from ...control.registry import build as build_registered
from ...control.registry import lookup as lookup_type
from ...errors import ValidationError

__all__ = ["ControllerSpec", "build_controller", "controller_spec"]


@dataclass(frozen=True)
class ControllerSpec:
    """A controller as the scenario names it; :func:`build_controller` makes a fresh instance."""

    name: str
    type: str
    params: dict[str, Any]

    def __post_init__(self):
        check_name(self.name, "controller.name")
        lookup_type(self.type)  # a ValidationError on controller.type for a type that cannot be found


def build_controller(spec: ControllerSpec) -> Controller:
    """A fresh controller from its spec (gains are validated here, so errors name the key)."""
    return build_registered(spec.name, spec.type, spec.params)


def controller_spec(name: str, type_: str, given: dict[str, Any], index: int, source: str | None) -> ControllerSpec:
    """The spec of the file's ``[[controller]]`` table number ``index``, its keys ``given`` checked.

    The keys are checked against the type's declaration: each known (a misspelt key with a hint),
    the required ones given, and their types through the type's pydantic params model, all without
    building anything. The values' ranges and relations are the controller's own (positive gains,
    alpha in (0, 1], phi_min <= phi0 <= phi_max, the PID's Ki > 0, whatever a plug-in's make
    checks, and that a type declared bounded builds a BoundedController): the params models hold
    the keys' types only, so these are checked by building the controller once, here, where the
    error can name the table.

    Raises
    ------
    ValidationError
        On ``controller[index].KEY`` (or ``.type``), with ``source``.
    """
    key = f"controller[{index}]"
    kind = lookup_type(type_, f"{key}.type", source)
    allowed = set(kind.keys)
    for k in given:  # an unknown key first: a misspelt key is also a missing one
        if k not in allowed:
            near = get_close_matches(k, sorted(allowed), n=1)
            hint = f" (did you mean {near[0]!r}?)" if near else ""
            raise ValidationError(
                f"{key}.{k}",
                given[k],
                f"not a gain of type {type_!r}{hint}; allowed: {', '.join(sorted(allowed)) or 'none'}",
                source,
            )
    for k in kind.required:
        if k not in given:
            raise ValidationError(f"{key}.{k}", "<missing>", f"required for type {type_!r}", source)
    kind.check_params(given, f"{key}.", source)
    spec = ControllerSpec(name, type_, given)
    try:
        build_controller(spec)
    except ValidationError as err:
        raise ValidationError(f"{key}.{err.field}", err.value, err.allowed, source) from None
    except Exception as exc:  # a plug-in's make may raise anything: one line naming the type, no traceback
        raise ValidationError(
            f"{key}.type",
            type_,
            f"a type whose make builds the controller from these keys; it raised {type(exc).__name__}: {exc}",
            source,
        ) from None
    return spec
