"""Forward-mode derivatives on balls: dual numbers whose value and gradient parts are ``arb`` balls.

python-flint's own ``arb_series`` would carry the derivative, but NumPy takes it for a sequence (it
has ``len`` and indexing) and cannot put it in the object arrays the model builds, so this small
type carries a value ball and a gradient of balls through the model's NumPy code instead.

Rigour: each operation applies the chain rule in ball arithmetic, so if the input value balls
contain a pose q (and the input gradient is the identity), the outputs' value balls contain f(q)
and their gradient balls contain the exact gradient of f at q, for every q in the input balls: the
gradient parts enclose ``df/dq`` over the whole box, which is what a mean-value form needs.
Only the operations the kinematics and mass matrix use are provided (+, -, *, /, integer powers,
sqrt, sin, cos); anything else raises ``TypeError`` rather than silently dropping the derivative.
"""

from __future__ import annotations

import numpy as np
from flint import arb

__all__ = ["Dual", "dual_box", "values", "gradients"]

_SCALARS = (int, float, np.integer, np.floating, arb)


def _is_exact(x, c) -> bool:
    """``x`` is the plain number c (an int or float constant of the model, not a ball or a dual)."""
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool) and x == c


class Dual:
    """``val + sum_j der[j] eps_j`` with ``eps_i eps_j = 0``: value ball and gradient balls."""

    __slots__ = ("val", "der")

    def __init__(self, val, der):
        self.val = val if isinstance(val, arb) else arb(val)
        self.der = tuple(der)

    @staticmethod
    def _lift(other, n):
        if isinstance(other, Dual):
            return other
        if isinstance(other, _SCALARS):
            return Dual(arb(float(other)) if isinstance(other, (np.floating, np.integer)) else other,
                        (arb(0),) * n)
        return NotImplemented

    def __add__(self, other):
        if _is_exact(other, 0):  # x + 0 = x exactly: the model's structural zeros cost nothing
            return self
        o = self._lift(other, len(self.der))
        if o is NotImplemented:
            return o
        return Dual(self.val + o.val, (a + b for a, b in zip(self.der, o.der)))

    __radd__ = __add__

    def __neg__(self):
        return Dual(-self.val, (-a for a in self.der))

    def __sub__(self, other):
        o = self._lift(other, len(self.der))
        if o is NotImplemented:
            return o
        return Dual(self.val - o.val, (a - b for a, b in zip(self.der, o.der)))

    def __rsub__(self, other):
        o = self._lift(other, len(self.der))
        if o is NotImplemented:
            return o
        return o - self

    def __mul__(self, other):
        if _is_exact(other, 0):  # x * 0 = 0 exactly (value and gradient) for every finite x
            return 0
        if _is_exact(other, 1):
            return self
        o = self._lift(other, len(self.der))
        if o is NotImplemented:
            return o
        return Dual(self.val * o.val, (self.val * b + o.val * a for a, b in zip(self.der, o.der)))

    __rmul__ = __mul__

    def __truediv__(self, other):
        o = self._lift(other, len(self.der))
        if o is NotImplemented:
            return o
        inv = 1 / o.val
        quot = self.val * inv
        return Dual(quot, ((a - quot * b) * inv for a, b in zip(self.der, o.der)))

    def __rtruediv__(self, other):
        o = self._lift(other, len(self.der))
        if o is NotImplemented:
            return o
        return o / self

    def __pow__(self, k):
        if not isinstance(k, (int, np.integer)) or k < 0:
            raise TypeError("Dual supports non-negative integer powers only")
        k = int(k)
        if k == 0:
            return Dual(arb(1), (arb(0),) * len(self.der))
        scale = k * self.val ** (k - 1)
        return Dual(self.val ** k, (scale * a for a in self.der))

    def sqrt(self):
        root = self.val.sqrt()
        half_inv = 1 / (2 * root)
        return Dual(root, (half_inv * a for a in self.der))

    def sin(self):
        s, c = self.val.sin_cos()
        return Dual(s, (c * a for a in self.der))

    def cos(self):
        s, c = self.val.sin_cos()
        return Dual(c, (-s * a for a in self.der))

    def __repr__(self):
        return f"Dual({self.val}, {self.der})"


def dual_box(balls) -> np.ndarray:
    """The (n,) object array of independent variables: ball i with gradient e_i."""
    n = len(balls)
    return np.array([Dual(b, (arb(1) if j == i else arb(0) for j in range(n))) for i, b in enumerate(balls)],
                    dtype=object)


def values(duals) -> np.ndarray:
    """The value balls, same shape (non-dual entries, e.g. constant zeros, as balls)."""
    arr = np.asarray(duals, dtype=object)
    return np.array([x.val if isinstance(x, Dual) else arb(x) for x in arr.ravel()], dtype=object).reshape(arr.shape)


def gradients(duals, n: int) -> np.ndarray:
    """The gradient balls, shape ``(n,) + duals.shape``: entry ``[j, ...]`` encloses d(.)/dq_j."""
    arr = np.asarray(duals, dtype=object)
    out = np.empty((n,) + arr.shape, dtype=object)
    for idx, x in np.ndenumerate(arr):
        for j in range(n):
            out[(j,) + idx] = x.der[j] if isinstance(x, Dual) else arb(0)
    return out
