"""The controller types a scenario can name, each declared once, in one :class:`ControllerType`:
its ``type`` string, its scenario keys (a pydantic params model, or the required and optional keys
with their defaults), how the keys build the controller, the families it belongs to (bounded,
adaptive, certifiable, designable, tracking), its design space, its plot colour and its compiled
kind (or none: its Python ``step`` runs).

The built-in types are the modules of :mod:`stewart.control.types`, one a type. A plug-in type is
found, on first use, by :func:`lookup`:

* ``type = "package.module:NAME"`` in a scenario: ``NAME`` in that importable module is a
  :class:`ControllerType`;
* ``type = "smc"``, the name of an entry point of the group ``stewart.controllers`` (an installed
  package's ``[project.entry-points."stewart.controllers"] smc = "smc_law:SMC"``);
* or a type registered at run time with :func:`register`.

The scenario reader, the error messages, the docs' key tables and every family test
(:func:`family`) read these declarations; nothing else lists types.
"""

from __future__ import annotations

import importlib
import re
from collections.abc import Callable, Iterator, Mapping
from typing import Any

from ..errors import ValidationError
from .controllers import BoundedController, Controller
from .declaration import FLAGS, ControllerType, DesignSpace

__all__ = ["ControllerType", "DesignSpace", "CONTROLLER_TYPES", "ENTRY_POINT_GROUP", "FLAGS", "register", "build",
           "lookup", "family", "is_a"]

#: The entry-point group an installed package declares its controller types in.
ENTRY_POINT_GROUP = "stewart.controllers"
#: ``package.module:NAME``: dotted Python identifiers, a colon, one identifier.
_QUALIFIED = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*:[A-Za-z_][A-Za-z0-9_]*")
_MAX_TYPE_LENGTH = 200


CONTROLLER_TYPES: dict[str, ControllerType] = {}
#: Plug-in types found by :func:`lookup` ("module:NAME" and entry points), by the scenario's string.
_FOUND: dict[str, ControllerType] = {}


def register(kind: ControllerType) -> ControllerType:
    """Add a controller type (its name must be new)."""
    if kind.name in CONTROLLER_TYPES:
        raise ValueError(f"controller type {kind.name!r} is already registered")
    CONTROLLER_TYPES[kind.name] = kind
    if kind.style is not None:
        from .._internal.styles import set_type_color
        set_type_color(kind.name, kind.style)
    return kind


def _entry_points():
    from importlib.metadata import entry_points
    return entry_points(group=ENTRY_POINT_GROUP)


def _allowed() -> str:
    names = list(CONTROLLER_TYPES)
    names += [ep.name for ep in _entry_points() if ep.name not in CONTROLLER_TYPES]
    return (f"one of {', '.join(names)}, or a plug-in: 'package.module:NAME' naming a ControllerType, "
            f"or an entry point of the group {ENTRY_POINT_GROUP!r}")


def _declared(obj, where: str, field_name: str, type_: str, source) -> ControllerType:
    if not isinstance(obj, ControllerType):
        raise ValidationError(field_name, type_, f"a stewart.control.ControllerType at {where}; found "
                              f"{type(obj).__name__}", source)
    if obj.style is not None:  # the scenario's string and the controllers' label, never a registered type's
        from .._internal.styles import set_type_color
        for label in {type_, obj.name} - set(CONTROLLER_TYPES):
            set_type_color(label, obj.style)
    return obj


def _load(what: str, load: Callable[[], Any], field_name: str, type_: str, source) -> Any:
    """``load()``, with any exception of the plug-in's own code as one ValidationError."""
    try:
        return load()
    except ValidationError:
        raise
    except (Exception, SystemExit) as exc:  # a plug-in's import may raise anything: say which and why
        raise ValidationError(field_name, type_, f"an importable plug-in; loading {what} raised "
                              f"{type(exc).__name__}: {exc}", source) from None


def _import(module_name: str, field_name: str, type_: str, source):
    try:
        return importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name == module_name or module_name.startswith(f"{exc.name}."):  # the module itself, not one it imports
            raise ValidationError(field_name, type_, f"an importable module: {module_name!r} is not found on the "
                                  "Python path (sys.path, PYTHONPATH)", source) from None
        raise


def lookup(type_: Any, field_name: str = "controller.type", source: str | None = None) -> ControllerType:
    """The declaration of the controller type ``type_``: a registered name, ``"package.module:NAME"``
    or the name of an entry point of :data:`ENTRY_POINT_GROUP` (found once, then kept).

    Raises
    ------
    ValidationError
        On ``field_name``: not a string, an unknown name, a module that cannot be imported or an
        attribute that is missing or not a :class:`ControllerType`.
    """
    if not isinstance(type_, str):
        raise ValidationError(field_name, type_, "a string: " + _allowed(), source)
    if type_ in CONTROLLER_TYPES:
        return CONTROLLER_TYPES[type_]
    if type_ in _FOUND:
        return _FOUND[type_]
    if ":" in type_:
        if len(type_) > _MAX_TYPE_LENGTH or not _QUALIFIED.fullmatch(type_):
            raise ValidationError(field_name, type_, "'package.module:NAME' (dotted Python names, a colon, one name; "
                                  f"at most {_MAX_TYPE_LENGTH} characters)", source)
        module_name, attr = type_.split(":")
        module = _load(f"module {module_name!r}", lambda: _import(module_name, field_name, type_, source), field_name,
                       type_, source)
        if not hasattr(module, attr):
            raise ValidationError(field_name, type_, f"a name defined in module {module_name!r}: it has no {attr!r}",
                                  source)
        kind = _declared(getattr(module, attr), type_, field_name, type_, source)
    else:
        found = [ep for ep in _entry_points() if ep.name == type_]
        if not found:
            raise ValidationError(field_name, type_, _allowed(), source)
        ep = found[0]
        kind = _declared(_load(f"entry point {ep.value!r}", ep.load, field_name, type_, source), ep.value, field_name,
                         type_, source)
    _FOUND[type_] = kind
    return kind


def is_a(type_: str, flag: str) -> bool:
    """Whether the controller type ``type_`` declares the family flag ``flag`` (one of :data:`FLAGS`);
    False for a type that cannot be found."""
    if flag not in FLAGS:
        raise ValueError(f"flag {flag!r}: one of {FLAGS}")
    try:
        return bool(getattr(lookup(type_), flag))
    except ValidationError:
        return False


class _Family:
    """The controller types with one flag: ``type_ in family`` looks the flag up (plug-ins too);
    iterating gives the registered types that have it, in their order (for messages)."""

    def __init__(self, flag: str):
        if flag not in FLAGS:
            raise ValueError(f"flag {flag!r}: one of {FLAGS}")
        self.flag = flag

    def __contains__(self, type_) -> bool:
        return isinstance(type_, str) and is_a(type_, self.flag)

    def __iter__(self) -> Iterator[str]:
        return iter([k for k, v in CONTROLLER_TYPES.items() if getattr(v, self.flag)])

    def __repr__(self) -> str:
        return f"family({self.flag!r}): {', '.join(self)}"


def family(flag: str) -> _Family:
    """The controller types that declare ``flag`` (:data:`FLAGS`), as a container: ``"tcac" in
    family("adaptive")``; ``", ".join(family("bounded"))`` lists the registered ones."""
    return _Family(flag)


def build(name: str, type_: str, given: Mapping[str, Any]) -> Controller:
    """A fresh controller of ``type_`` from the keys ``given`` (validated by the controller itself,
    so that errors name the key)."""
    kind = lookup(type_)
    ctrl = kind.make(name, {**kind.defaults, **given})
    if kind.bounded and type(ctrl) is not BoundedController:
        # the bound (39) and the certificates are proven for BoundedController's own law (17): a
        # declaration of the family whose make builds another class (or a subclass, whose step may
        # differ) would be certified for a law it does not run
        raise ValidationError("type", type_, "a type declared bounded builds a stewart.control.BoundedController "
                              f"itself (the law (17) the bounds are proven for); its make built {type(ctrl).__name__}")
    return ctrl


def _register_built_ins() -> None:
    from .types import BUILT_IN
    for kind in BUILT_IN:
        register(kind)


_register_built_ins()
