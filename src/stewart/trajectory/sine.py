"""A sinusoid on each axis."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..errors import ValidationError
from .base import Reference, ReferenceParams, Vec6, six_numbers
from .registry import register_reference

__all__ = ["Sine"]


class SineParams(ReferenceParams):
    """``[task.reference]`` keys of ``type = "sine"``."""

    offset: Vec6
    amplitude: Vec6
    omega: Vec6
    phase: Vec6 = [0.0] * 6


@register_reference
@dataclass(frozen=True, eq=False)
class Sine(Reference):
    """q_d(t) = offset + amplitude sin(omega t + phase), per axis; q_d' and q_d'' analytic.

    Parameters
    ----------
    offset, amplitude : array_like, shape (6,) [m, rad]
    omega : array_like, shape (6,) [rad/s]
    phase : array_like, shape (6,) [rad], default zeros

    Raises
    ------
    ValidationError
        Naming the field, if one is not six finite numbers, or if ``amplitude * omega**2`` overflows
        (then q_d'' would not be finite).
    """

    type: ClassVar[str] = "sine"
    Params: ClassVar = SineParams

    offset: np.ndarray
    amplitude: np.ndarray
    omega: np.ndarray
    phase: np.ndarray = field(default_factory=lambda: np.zeros(6))

    def __post_init__(self):
        for key in ("offset", "amplitude", "omega", "phase"):
            object.__setattr__(self, key, six_numbers(key, getattr(self, key)))
        a, w = np.abs(self.amplitude), np.abs(self.omega)
        with np.errstate(over="ignore"):  # the largest |q_d|, |q_d'|, |q_d''| must be finite numbers
            if not np.all(np.isfinite(np.abs(self.offset) + a)):
                raise ValidationError("amplitude", self.amplitude, "values whose |offset| + |amplitude| is finite")
            # omega**2 of an axis that does not move may overflow (0 * inf is NaN): it is 0 there
            object.__setattr__(self, "_omega2", np.where(self.amplitude != 0, self.omega, 0.0) ** 2)
            # q_d'' is computed as amplitude * omega**2: that product (and omega**2 itself) must be finite
            if not np.all(np.isfinite(a * w * np.maximum(w, 1.0))) or not np.all(np.isfinite(a * self._omega2)):
                raise ValidationError("omega", self.omega, "rates whose |amplitude| * omega**2 is finite "
                                      f"(amplitude = {self.amplitude.tolist()})")

    def check_sampling(self, control_period: float) -> None:
        """Every moving axis's ``|omega|`` below the Nyquist limit pi / ``control_period`` [rad/s]."""
        nyquist = np.pi / control_period
        moving = self.amplitude != 0
        if np.any(np.abs(self.omega[moving]) >= nyquist):
            raise ValidationError("omega", self.omega.tolist(), f"frequencies below the Nyquist limit of the "
                                  f"sampling, pi / task.control_period = pi / {control_period:g} s = {nyquist:.6g} "
                                  "rad/s, on every axis whose amplitude is not 0 (the controllers read q_d only "
                                  "at t_k = k T_c: a faster sine aliases)")

    @property
    def c_params(self) -> np.ndarray:
        """The C core's parameters of this sine: offset, amplitude, omega, phase, omega^2 (30,)."""
        return np.ascontiguousarray(np.concatenate([self.offset, self.amplitude, self.omega, self.phase, self._omega2]))

    def compute(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The C core's ``stewart_sine_rows``: the very function an exported controller evaluates on board."""
        from .._jit.c_core import call_rows

        t = np.ascontiguousarray(t, dtype=np.float64)
        return call_rows("stewart_sine_rows", t.shape[0], self.c_params, t, t.shape[0])
