"""The base class of every reference trajectory, and the small checks the reference types share.

A reference maps the run's sample times to the desired pose and its first two time derivatives,
``q_d(t)``, ``q_d'(t)``, ``q_d''(t)``, each row ``[X, Y, Z, beta, gamma, delta]`` in the conventions
of docs/model.md (displacement from home [m]; R = Ry(gamma) Rx(beta) Rz(delta) [rad]).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from abc import ABC, abstractmethod
from pathlib import Path, PurePath
from typing import Annotated, Any, ClassVar

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from ..errors import ValidationError

__all__ = ["AXES", "MAX_BOUND_ORDER", "Reference", "ReferenceBounds", "ReferenceParams", "Vec6", "check_times",
           "check_window", "json_ready", "six_numbers"]

#: The six pose axes, in the order of q (and of the columns of a reference table).
AXES = ("X", "Y", "Z", "beta", "gamma", "delta")

#: Six numbers in a scenario file (exactly six: pydantic names the key when the length is wrong).
Vec6 = Annotated[list[float], Field(min_length=6, max_length=6)]

#: The highest time derivative of q_d a bound is given for: q_d''' tells how fast the feedforward's
#: q_d'' changes within a control period.
MAX_BOUND_ORDER = 3


@dataclasses.dataclass(frozen=True, eq=False)
class ReferenceBounds:
    """Bounds of a reference and of its time derivatives over a window of time, per axis.

    For every t in ``[t0, t1]`` (every t >= ``t0`` when ``t1`` is ``inf``), every order
    n = 0 ... ``order`` and every axis j: ``lower[n, j] <= d^n q_d,j / dt^n (t) <= upper[n, j]``.
    Where q_d^(n) jumps (a table's q_d''' at a row, a ramp's at its ends) the bound holds for both
    one-sided values.

    Parameters
    ----------
    t0 : float [s]
        Start of the window, finite.
    t1 : float [s]
        End of the window, ``>= t0``; ``inf`` for every t >= ``t0``.
    lower, upper : array_like, shape (order + 1, 6)
        Row n bounds q_d^(n), in [m, rad] / s^n: q_d [m, rad], q_d' [m/s, rad/s], q_d'' [m/s^2,
        rad/s^2], q_d''' [m/s^3, rad/s^3]. ``lower <= upper`` everywhere; stored as read-only
        float64 copies.
    """

    t0: float
    t1: float
    lower: np.ndarray
    upper: np.ndarray

    def __post_init__(self):
        t0, t1, _ = check_window(self.t0, self.t1, 0)
        object.__setattr__(self, "t0", t0)
        object.__setattr__(self, "t1", t1)
        for key in ("lower", "upper"):
            try:
                arr = np.array(getattr(self, key), dtype=np.float64)  # a copy the caller cannot change
            except (TypeError, ValueError):
                arr = np.empty(0)
            if arr.ndim != 2 or arr.shape[1] != 6 or not 1 <= arr.shape[0] <= MAX_BOUND_ORDER + 1:
                raise ValidationError(key, getattr(self, key), f"an array of shape (order + 1, 6), order 0 to "
                                      f"{MAX_BOUND_ORDER}: one row per derivative order, one column per axis")
            arr.setflags(write=False)
            object.__setattr__(self, key, arr)
        if self.lower.shape != self.upper.shape:
            raise ValidationError("upper", self.upper.shape, f"the shape of lower, {self.lower.shape}")
        ordered = self.lower <= self.upper  # NaN on either side fails too
        if not ordered.all():
            n, j = np.argwhere(~ordered)[0]
            raise ValidationError(f"lower[{n}, {j}]", float(self.lower[n, j]),
                                  f"a number <= upper[{n}, {j}] = {float(self.upper[n, j])!r} (neither NaN)")

    @property
    def order(self) -> int:
        """The highest derivative order bounded (the rows are orders 0 ... order)."""
        return self.lower.shape[0] - 1

    @property
    def abs_max(self) -> np.ndarray:
        """``max(|lower|, |upper|)``, shape (order + 1, 6): a bound of ``|q_d^(n)|`` over the window."""
        return np.maximum(np.abs(self.lower), np.abs(self.upper))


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

    def derivative_bounds(self, t0: float, t1: float, order: int = MAX_BOUND_ORDER) -> ReferenceBounds:
        """Proven bounds of q_d and its derivatives of orders 0 ... ``order`` over ``[t0, t1]``.

        A certificate of tracking trusts these numbers as proven: they must hold at every t of the
        window (every t >= ``t0`` when ``t1`` is ``inf``) for the function :meth:`compute` samples,
        rounding included (docs/trajectories.md). A certificate calls
        ``stewart.certify.reference.reference_bounds``, which proves the built-in types' bounds with
        ball arithmetic (python-flint belongs to the certify layer, so they are not computed here)
        and calls this method for any other type. A plug-in type that is to be certified overrides
        it; the default declares no bounds.

        Parameters
        ----------
        t0 : float [s]
            Start of the window, finite.
        t1 : float [s]
            End of the window, ``>= t0``; ``math.inf`` asks for every t >= ``t0`` (a reference that
            does not hold its end refuses it).
        order : int, default 3
            The highest derivative bounded, 0 to :data:`MAX_BOUND_ORDER`.

        Returns
        -------
        ReferenceBounds
            With exactly this ``t0``, ``t1`` and ``order``.

        Raises
        ------
        ValidationError
            Field ``task.reference.type``: this type declares no bounds (the default).
        """
        cls = type(self)
        raise ValidationError("task.reference.type", getattr(self, "type", cls.__name__),
                              f"a reference type that declares bounds on its derivatives: {cls.__module__}."
                              f"{cls.__qualname__} defines no derivative_bounds(t0, t1, order) (the built-in types "
                              "are bounded by stewart.certify.reference.reference_bounds; any other type must declare "
                              "its own to be certified: docs/trajectories.md says what the method returns)")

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


def check_window(t0, t1, order) -> tuple[float, float, int]:
    """A window of time ``[t0, t1]`` and a derivative order, checked: ``(t0, t1, order)`` as floats and an int.

    Raises
    ------
    ValidationError
        Field ``t0`` unless it is a finite real number [s]; ``t1`` unless it is a real number
        ``>= t0`` (``inf`` allowed: every t >= t0); ``order`` unless it is an integer from 0 to
        :data:`MAX_BOUND_ORDER`.
    """
    def real(x) -> bool:
        return isinstance(x, numbers.Real) and not isinstance(x, (bool, np.bool_))

    if not (real(t0) and math.isfinite(t0)):
        raise ValidationError("t0", t0, "a finite time [s]: the start of the window")
    if not (real(t1) and (math.isfinite(t1) or t1 == math.inf) and t1 >= t0):
        raise ValidationError("t1", t1, f"a time >= t0 = {float(t0)!r} s, or inf for every t >= t0: the end of the window")
    if not (isinstance(order, numbers.Integral) and not isinstance(order, (bool, np.bool_))
            and 0 <= int(order) <= MAX_BOUND_ORDER):
        raise ValidationError("order", order, f"an integer from 0 to {MAX_BOUND_ORDER}: the highest derivative bounded "
                              "(0: q_d, 1: q_d', 2: q_d'', 3: q_d''')")
    return float(t0), float(t1), int(order)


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
