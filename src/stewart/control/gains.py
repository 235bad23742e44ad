"""Gains of the bounded-input family (17): named as in the paper, diagonals stored as vectors."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ValidationError

__all__ = ["BoundedGains", "diagonal", "real"]


def real(name: str, value) -> float:
    """``value`` as a float; booleans and strings are refused (``float`` would take True and "5")."""
    if isinstance(value, (bool, np.bool_, str, bytes)):
        raise ValidationError(name, value, "a number")
    try:
        return float(value)
    except (TypeError, ValueError, OverflowError):
        raise ValidationError(name, value, "a number") from None


def diagonal(name: str, value, n: int, *, positive: bool = True, allow_zero: bool = False) -> np.ndarray:
    """A scalar (times the identity) or a list of n numbers, as the diagonal, shape (n,)."""
    try:
        raw = np.asarray(value)
        if raw.dtype.kind not in "iuf":  # booleans, strings, ragged lists: not gains
            raise TypeError
        arr = raw.astype(float)
    except (TypeError, ValueError, OverflowError):
        raise ValidationError(name, value, f"a scalar or a list of {n} numbers") from None
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValidationError(name, value, f"a scalar or a list of {n} numbers")
    if not np.all(np.isfinite(arr)):
        raise ValidationError(name, value, "finite numbers")
    if positive and not allow_zero and np.any(arr <= 0):
        raise ValidationError(name, value, "positive numbers (a positive definite diagonal gain)")
    if positive and allow_zero and np.any(arr < 0):
        raise ValidationError(name, value, "non-negative numbers")
    arr = arr.copy()
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class BoundedGains:
    """Gains of ``tau = J^-T [Y phi_hat - LP1 Tanh(KP1 dq) - LP2 Tanh(KP2 sig(dq)^alpha) - LD Tanh(KD q')]``
    and the adaptive law (19)-(21).

    AC (22) is the member with ``LP2 = 0`` (then ``LP1 = LP``, ``KP1 = KP``).

    Attributes
    ----------
    LP1, LP2, LD : ndarray, shape (6,) [N, N m]
        Force amplitudes of the three saturated terms (diagonals). LP2 may be zero.
    KP1, KP2 : ndarray, shape (6,) [1/m, 1/rad]
        Slopes inside the tanh of the proportional terms.
    KD : ndarray, shape (6,) [s/m, s/rad]
        Slope inside the tanh of the damping term.
    alpha : float
        Fractional power of (7), in (0, 1].
    Gamma : ndarray, shape (3,) [kg^2 / (N s) units mixed]
        Adaptation gains.
    epsilon : float
        Weight of the position term in the adaptive law (20).
    phi_min, phi_max, phi0 : ndarray, shape (3,) [kg]
        Projection bounds (21) and the initial estimate.
    """

    LP1: np.ndarray
    LP2: np.ndarray
    LD: np.ndarray
    KP1: np.ndarray
    KP2: np.ndarray
    KD: np.ndarray
    alpha: float
    Gamma: np.ndarray
    epsilon: float
    phi_min: np.ndarray
    phi_max: np.ndarray
    phi0: np.ndarray

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        for k in ("LP1", "LD", "KP1", "KP2", "KD"):
            set_(k, diagonal(k, getattr(self, k), 6))
        set_("LP2", diagonal("LP2", self.LP2, 6, allow_zero=True))
        set_("Gamma", diagonal("Gamma", self.Gamma, 3, allow_zero=True))
        for k in ("phi_min", "phi_max", "phi0"):
            set_(k, diagonal(k, getattr(self, k), 3, positive=False))
        alpha = real("alpha", self.alpha)
        if not (0 < alpha <= 1):
            raise ValidationError("alpha", self.alpha, "a number in (0, 1]")
        set_("alpha", alpha)
        eps = real("epsilon", self.epsilon)
        if not (np.isfinite(eps) and eps >= 0):
            raise ValidationError("epsilon", self.epsilon, "a finite number >= 0")
        set_("epsilon", eps)
        if np.any(self.phi_min > self.phi_max):
            raise ValidationError("phi_min", self.phi_min.tolist(), f"element-wise <= phi_max = {self.phi_max.tolist()}")
        if np.any(self.phi_min <= 0):
            raise ValidationError("phi_min", self.phi_min.tolist(), "positive masses [kg]")
        if np.any(self.phi0 < self.phi_min) or np.any(self.phi0 > self.phi_max):
            raise ValidationError("phi0", self.phi0.tolist(),
                                  f"within [phi_min, phi_max] = [{self.phi_min.tolist()}, {self.phi_max.tolist()}]")

    @property
    def adaptive(self) -> bool:
        return bool(np.any(self.Gamma > 0))
