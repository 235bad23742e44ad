"""The base class of every reference trajectory, and the small checks the reference types share.

A reference maps the run's sample times to the desired pose and its first two time derivatives,
``q_d(t)``, ``q_d'(t)``, ``q_d''(t)``, each row ``[X, Y, Z, beta, gamma, delta]`` in the conventions
of docs/model.md (displacement from home [m]; R = Ry(gamma) Rx(beta) Rz(delta) [rad]).
"""

from __future__ import annotations

import dataclasses
from abc import ABC, abstractmethod
from pathlib import Path, PurePath
from typing import Annotated, Any, ClassVar

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from ..errors import ValidationError

__all__ = ["AXES", "Reference", "ReferenceParams", "Vec6", "check_times", "json_ready", "six_numbers"]

#: The six pose axes, in the order of q (and of the columns of a reference table).
AXES = ("X", "Y", "Z", "beta", "gamma", "delta")

#: Six numbers in a scenario file (exactly six: pydantic names the key when the length is wrong).
Vec6 = Annotated[list[float], Field(min_length=6, max_length=6)]


class ReferenceParams(BaseModel):
    """Base of the pydantic model of a reference type's ``[task.reference]`` keys (``type`` excluded).

    Strict like the scenario's own models: ``"0.2"`` or ``true`` is not a number (an integer for a
    float is fine), unknown keys are refused, and so are ``inf`` and ``nan``.
    """

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)


class Reference(ABC):
    """A desired motion q_d(t); subclasses are frozen dataclasses.

    A subclass sets the class attribute ``type`` (its name in scenario files) and implements
    :meth:`compute`. To be usable from a scenario it also defines ``Params`` (a
    :class:`ReferenceParams` subclass) and is decorated with
    :func:`stewart.trajectory.register_reference` (see docs/trajectories.md).
    """

    type: ClassVar[str]
    #: The pydantic model of the scenario keys (set by the types a scenario may name).
    Params: ClassVar[type[ReferenceParams]]

    @classmethod
    def from_params(cls, params: ReferenceParams, *, base_dir: Path | None, duration: float) -> Reference:
        """Build the reference from its validated scenario keys (called by ``reference_from_dict``).

        The default passes the keys on as the dataclass fields of the same names. A type whose keys
        are not its fields (a file to read), or which must cover the run (``duration`` [s]),
        overrides it. A :class:`ValidationError` raised here should name the key (``"ramp"``): the
        caller adds the ``task.reference.`` prefix and the scenario file.
        """
        return cls(**params.model_dump())

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The reference at the times ``t``.

        Parameters
        ----------
        t : array_like, shape (n,) [s]
            Finite sample times (any order; the closed loop passes ``t_k = k T_c``).

        Returns
        -------
        qd, qd_dot, qd_ddot : ndarray, each float64, shape (n, 6), C-contiguous
            q_d [m, rad], q_d' [m/s, rad/s] and q_d'' [m/s^2, rad/s^2] at each time.

        Raises
        ------
        ValidationError
            If ``t`` is not a 1-D array of finite real numbers, or (for a reference with a finite
            span, such as a table) reaches outside that span.
        """
        times = check_times(t)
        out = tuple(np.ascontiguousarray(a, dtype=np.float64) for a in self.compute(times))
        shape = (times.shape[0], 6)
        if len(out) != 3 or any(a.shape != shape for a in out):
            raise TypeError(f"{type(self).__name__}.compute returned shapes {[a.shape for a in out]}, "
                            f"expected three arrays of shape {shape}")
        for a in out:
            if not np.isfinite(a).all():  # the common case in one pass; the first bad time only on failure
                bad = ~np.all(np.isfinite(a), axis=1)
                raise ValidationError("t", float(times[np.argmax(bad)]),
                                      f"times at which the {self.type} reference is finite")
        return out  # type: ignore[return-value]

    @abstractmethod
    def compute(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(qd, qd_dot, qd_ddot)``, each shape (n, 6), at the checked times ``t`` (float64, shape (n,)).

        Called by :meth:`evaluate`, which has already checked ``t`` and checks the result's shapes.
        """

    @property
    def constant(self) -> bool:
        """True only for a set point (q_d constant, its derivatives zero)."""
        return False

    def check_sampling(self, control_period: float) -> None:
        """Refuse a reference the sampled loop cannot see at ``control_period`` [s]: the controllers
        read q_d only at t_k = k T_c, so a frequency at or above the Nyquist limit pi / T_c [rad/s]
        aliases (a sine at exactly pi / T_c is sampled at its zeros: q_d(t_k) constant while q_d'
        flips sign every period). The default accepts everything (a type that knows no frequency).

        Raises
        ------
        ValidationError
            Naming the type's own key (``"omega"``), or a ``task.`` field.
        """

    def describe(self) -> dict[str, Any]:
        """A small JSON-ready summary for output metadata: ``type`` and the parameters."""
        out: dict[str, Any] = {"type": self.type}
        if dataclasses.is_dataclass(self):
            out.update({f.name: json_ready(getattr(self, f.name)) for f in dataclasses.fields(self) if f.repr})
        return out


def check_times(t) -> np.ndarray:
    """``t`` as a float64 array of shape (n,), refusing anything but finite real numbers.

    Raises
    ------
    ValidationError
        Field ``t``, if ``t`` is not a 1-D array of finite real numbers.
    """
    try:
        raw = np.asarray(t)
        ok = raw.dtype.kind in "iuf" and raw.ndim == 1
    except (TypeError, ValueError):  # ragged nesting
        ok = False
    if not ok:
        raise ValidationError("t", t, "a 1-D array of real sample times [s]")
    times = raw.astype(np.float64)
    if not np.all(np.isfinite(times)):
        raise ValidationError("t", times, "finite sample times [s]")
    return times


def six_numbers(field: str, value, source: str | None = None) -> np.ndarray:
    """``value`` as a read-only float64 array of shape (6,) of finite numbers.

    Raises
    ------
    ValidationError
        Naming ``field``, if ``value`` is not six finite real numbers.
    """
    try:
        raw = np.asarray(value)
        ok = raw.dtype.kind in "iuf" and raw.shape == (6,)
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ValidationError(field, value, "six numbers", source)
    arr = raw.astype(np.float64)  # a copy: the caller's array may change, this one may not
    if not np.all(np.isfinite(arr)):
        raise ValidationError(field, arr, "six finite numbers", source)
    arr.setflags(write=False)
    return arr


def json_ready(value: Any) -> Any:
    """Arrays and numpy scalars as lists and Python numbers, paths as strings (for JSON metadata)."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, PurePath):
        return str(value)
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    return value
