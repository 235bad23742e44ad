"""The reference types a scenario may name, and the reader of its ``[task.reference]`` table.

A reference type registers itself with :func:`register_reference`, which reads two class
attributes: ``type`` (the scenario's name for it) and ``Params`` (the pydantic model of its keys).
:func:`reference_from_dict` looks the type up, validates the keys with that model and builds the
reference with the class method ``from_params``. Nothing here lists the types, so a new one is one
new file in this package (which imports every module in it): docs/trajectories.md has an example.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from pydantic import BaseModel
from pydantic import ValidationError as PydanticValidationError

from ..errors import ValidationError
from ..platform.toml_file import raise_from_pydantic
from .base import Reference

__all__ = ["FIELD", "REFERENCE_TYPES", "reference_from_dict", "register_reference"]

#: The scenario key every error of this module is named under.
FIELD = "task.reference"

#: Scenario ``type`` string -> reference class, filled by :func:`register_reference`.
REFERENCE_TYPES: dict[str, type[Reference]] = {}


def register_reference(cls: type[Reference]) -> type[Reference]:
    """Class decorator: make ``cls`` available to scenarios as ``[task.reference] type = cls.type``.

    ``cls`` must be a :class:`Reference` subclass with a string ``type`` and a ``Params`` pydantic
    model (the keys besides ``type``). It may override the class method
    ``from_params(params, *, base_dir, duration)``; the default is ``cls(**params.model_dump())``.

    Raises
    ------
    TypeError
        If ``cls`` lacks either attribute, or another class already holds its ``type``.
    """
    name = getattr(cls, "type", None)
    params = getattr(cls, "Params", None)
    if not (isinstance(cls, type) and issubclass(cls, Reference)):
        raise TypeError(f"{cls!r} is not a Reference subclass")
    if not isinstance(name, str) or not name:
        raise TypeError(f"{cls.__qualname__}.type must be a non-empty string, not {name!r}")
    if not (isinstance(params, type) and issubclass(params, BaseModel)):
        raise TypeError(f"{cls.__qualname__}.Params must be a pydantic model of its scenario keys")
    if "type" in params.model_fields:
        raise TypeError(f"{cls.__qualname__}.Params must not declare 'type' (the registry reads it)")
    held = REFERENCE_TYPES.get(name)
    # the same class imported again (a module reload) may take its own place back; another may not
    if held is not None and (held.__module__, held.__qualname__) != (cls.__module__, cls.__qualname__):
        raise TypeError(f"reference type {name!r} is already {held.__module__}.{held.__qualname__}")
    REFERENCE_TYPES[name] = cls
    return cls


def reference_from_dict(data: Mapping, *, source: str | None, base_dir: Path | None, duration: float) -> Reference:
    """Validate a scenario's ``[task.reference]`` table and build its reference.

    Parameters
    ----------
    data : Mapping
        The parsed table: ``type`` and that type's keys.
    source : str or None
        The scenario file, for error messages.
    base_dir : Path or None
        The scenario's folder: relative file paths (``table``'s ``file``) are taken from there
        (from the working directory when None).
    duration : float [s]
        The run's length: a reference with a finite span must cover ``[0, duration]``.

    Returns
    -------
    Reference

    Raises
    ------
    ValidationError
        Field ``task.reference.<key>``, naming the value and what is allowed.
    """
    if not isinstance(data, Mapping):
        raise ValidationError(FIELD, data, "a table with a 'type' key", source)
    if not (isinstance(duration, numbers.Real) and not isinstance(duration, (bool, np.bool_))
            and math.isfinite(duration) and duration > 0):
        raise ValidationError("task.duration", duration, "a finite number > 0", source)
    known = ", ".join(sorted(REFERENCE_TYPES))
    if "type" not in data:
        raise ValidationError(f"{FIELD}.type", "<missing>", f"a required key: one of {known}", source)
    name = data["type"]
    if not isinstance(name, str) or name not in REFERENCE_TYPES:
        raise ValidationError(f"{FIELD}.type", name, f"one of {known}", source)
    cls = REFERENCE_TYPES[name]
    try:
        params = cls.Params.model_validate({k: v for k, v in data.items() if k != "type"})
    except PydanticValidationError as err:
        raise_from_pydantic(err, cls.Params, source, prefix=f"{FIELD}.")
    try:
        return cls.from_params(params, base_dir=base_dir, duration=float(duration))
    except ValidationError as err:  # the class names its own key ("ramp"): name the scenario's
        field = err.field if err.field.startswith(f"{FIELD}.") else f"{FIELD}.{err.field}"
        raise ValidationError(field, err.value, err.allowed, source) from None
