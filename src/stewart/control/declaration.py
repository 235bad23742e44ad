"""What a controller type declares, once: :class:`ControllerType` (its ``type`` string, its
scenario keys, how they build the controller, its families, design space, colour and compiled kind)
and :class:`DesignSpace` (the gains a design study searches).

The built-in types (:mod:`stewart.control.types`) and plug-ins declare themselves with these;
:mod:`stewart.control.registry` finds and builds them.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from pydantic import BaseModel
from pydantic import ValidationError as PydanticValidationError

from .controllers import Controller

__all__ = ["ControllerType", "DesignSpace", "FLAGS"]

#: The family flags a type declares.
FLAGS = ("bounded", "adaptive", "certifiable", "designable", "tracking")


@dataclass(frozen=True)
class DesignSpace:
    """What ``stewart design`` searches for a type of the bounded family (17) (:mod:`stewart.design.space`).

    Attributes
    ----------
    vectors : tuple of str
        The six-vector gain keys, each searched as one value for the translation axes and one for
        the rotation axes, log-uniform around the scenario's value.
    amplitude : str
        The key whose group a zero group (``LP2 = 0``) is centred on.
    alpha : bool
        Whether the fractional power ``alpha`` is searched (uniform).

    The adaptation scale of ``Gamma`` and ``epsilon`` are always searched: a design space is for an
    adaptive member of the family (its payload draws lie within the projection bounds).
    """

    vectors: tuple[str, ...]
    amplitude: str
    alpha: bool = False


@dataclass(frozen=True)
class ControllerType:
    """One controller type of the scenario files.

    Attributes
    ----------
    name : str
        The scenario's ``type``.
    required, optional : tuple of str
        The keys it needs and the ones it may take.
    defaults : mapping
        The value of each optional key it does not get (documentation and :func:`build`).
    make : callable
        ``make(name, params) -> Controller``, with ``params`` the keys given plus the defaults.
    summary : str
        One line for the docs and the error messages.
    params : pydantic model class or None
        The keys' types, units (in each field's description) and defaults; the scenario reader
        validates a ``[[controller]]`` table's keys with it. None: ``make`` checks the values.
    bounded : bool
        Of the bounded family (17): ``make`` returns a :class:`~stewart.control.BoundedController`,
        so the force bound (39) and the box certificate apply.
    adaptive : bool
        It estimates the gravity parameters (phi_hat, the projection (21)).
    certifiable : bool
        ``stewart certify`` proves its envelope and force bound (a member of the bounded family).
    tracking : bool
        It follows a reference (``[task.reference]``); False: set points only.
    design_space : DesignSpace or None
        What ``stewart design`` searches; None: the type is not designable.
    style : str or None
        Its matplotlib colour in every figure (:mod:`stewart._internal.styles`); None: one from a cycle.
    compiled : str or None
        The name of its compiled kind in :mod:`stewart._jit.control_law` (``"KIND_BOUNDED"``), the
        code its controller's ``kernel_spec`` returns; None: its Python ``step`` runs.
    gain_keys : mapping
        For the bounded family: each :class:`~stewart.control.BoundedGains` field it sets -> its
        scenario key (what the advice names).
    scaled_gains : tuple of str
        The force amplitudes of its proportional terms (what the reproduction's sensitivity grid scales).
    """

    name: str
    required: tuple[str, ...]
    optional: tuple[str, ...]
    defaults: Mapping[str, Any]
    make: Callable[[str, dict], Controller]
    summary: str
    params: type[BaseModel] | None = None
    bounded: bool = False
    adaptive: bool = False
    certifiable: bool = False
    tracking: bool = True
    design_space: DesignSpace | None = None
    style: str | None = None
    compiled: str | None = None
    gain_keys: Mapping[str, str] = field(default_factory=dict)
    scaled_gains: tuple[str, ...] = ()

    def __post_init__(self):
        if self.certifiable and not self.bounded:  # the certificates bound the BoundedGains' terms
            raise ValueError(f"controller type {self.name!r}: certifiable needs bounded (the family (17))")
        if self.design_space is not None and not (self.bounded and self.adaptive):
            raise ValueError(f"controller type {self.name!r}: a design space needs an adaptive member of (17)")
        if self.params is not None:
            fields = self.params.model_fields
            if set(fields) != set(self.keys):
                raise ValueError(f"controller type {self.name!r}: params {sorted(fields)} != keys {sorted(self.keys)}")

    @classmethod
    def from_params(cls, name: str, params: type[BaseModel], make: Callable[[str, dict], Controller], summary: str,
                    **declared) -> "ControllerType":
        """A type whose keys, their order and defaults are those of the pydantic model ``params``
        (a field without a default is required); ``declared`` are the other attributes."""
        fields = params.model_fields
        required = tuple(k for k, f in fields.items() if f.is_required())
        optional = tuple(k for k, f in fields.items() if not f.is_required())
        defaults = {k: fields[k].default for k in optional}
        return cls(name, required, optional, defaults, make, summary, params=params, **declared)

    @property
    def keys(self) -> tuple[str, ...]:
        return self.required + self.optional

    @property
    def designable(self) -> bool:
        return self.design_space is not None

    def check_params(self, given: Mapping[str, Any], field_prefix: str = "", source: str | None = None) -> None:
        """Validate ``given`` (the keys a scenario gives) with :attr:`params`; a ValidationError
        names ``field_prefix + key``, the value and what is allowed."""
        if self.params is None:
            return
        from ..platform.toml_file import raise_from_pydantic
        try:
            self.params.model_validate(dict(given))
        except PydanticValidationError as err:
            raise_from_pydantic(err, self.params, source, prefix=field_prefix)
