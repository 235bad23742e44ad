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

_NUMBERS = (int, float, np.integer, np.floating)


def _is_exact(x, c) -> bool:
    """``x`` is the plain number c (an int or float constant of the model, not a ball or a dual)."""
    return isinstance(x, _NUMBERS) and not isinstance(x, bool) and x == c


def _constant(x) -> arb | None:
    """A constant operand (ball or plain number) as a ball, or None for anything else."""
    if type(x) is arb:
        return x
    if isinstance(x, _NUMBERS) and not isinstance(x, bool):
        return arb(float(x)) if isinstance(x, (np.floating, np.integer)) else arb(x)
    return None


def _dual(val: arb, der: list) -> Dual:
    """A Dual from a value ball and a list of gradient balls, unchecked (the operations' own results)."""
    d = object.__new__(Dual)
    d.val = val
    d.der = der
    return d


class Dual:
    """``val + sum_j der[j] eps_j`` with ``eps_i eps_j = 0``: value ball and gradient balls.

    A constant operand (a ball or a plain number) has a zero gradient, so it only scales or passes
    on the other operand's gradient: the operations below apply the chain rule to the non-zero
    terms alone, which is exact (a product by an exact zero is zero) and about twice as fast as
    lifting the constant to a Dual first.
    """

    __slots__ = ("val", "der")

    def __init__(self, val, der):
        self.val = val if isinstance(val, arb) else arb(val)
        self.der = list(der)

    def __add__(self, other):
        if type(other) is Dual:
            return _dual(self.val + other.val, [a + b for a, b in zip(self.der, other.der)])
        if _is_exact(other, 0):  # x + 0 = x exactly: the model's structural zeros cost nothing
            return self
        c = _constant(other)
        if c is None:
            return NotImplemented
        return _dual(self.val + c, self.der)

    __radd__ = __add__

    def __neg__(self):
        return _dual(-self.val, [-a for a in self.der])

    def __sub__(self, other):
        if type(other) is Dual:
            return _dual(self.val - other.val, [a - b for a, b in zip(self.der, other.der)])
        c = _constant(other)
        if c is None:
            return NotImplemented
        return _dual(self.val - c, self.der)

    def __rsub__(self, other):
        c = _constant(other)
        if c is None:
            return NotImplemented
        return _dual(c - self.val, [-a for a in self.der])

    def __mul__(self, other):
        if type(other) is Dual:
            u, v = self.val, other.val
            return _dual(u * v, [u * b + v * a for a, b in zip(self.der, other.der)])
        if _is_exact(other, 0):  # x * 0 = 0 exactly (value and gradient) for every finite x
            return 0
        if _is_exact(other, 1):
            return self
        c = _constant(other)
        if c is None:
            return NotImplemented
        return _dual(self.val * c, [c * a for a in self.der])

    __rmul__ = __mul__

    def __truediv__(self, other):
        if type(other) is Dual:
            inv = 1 / other.val
            quot = self.val * inv
            return _dual(quot, [(a - quot * b) * inv for a, b in zip(self.der, other.der)])
        c = _constant(other)
        if c is None:
            return NotImplemented
        inv = 1 / c
        return _dual(self.val * inv, [a * inv for a in self.der])

    def __rtruediv__(self, other):
        c = _constant(other)
        if c is None:
            return NotImplemented
        inv = 1 / self.val
        quot = c * inv
        return _dual(quot, [-(quot * a) * inv for a in self.der])  # d(c/x) = -(c/x) dx / x

    def __pow__(self, k):
        if not isinstance(k, (int, np.integer)) or k < 0:
            raise TypeError("Dual supports non-negative integer powers only")
        k = int(k)
        if k == 0:
            return _dual(arb(1), [arb(0)] * len(self.der))
        scale = k * self.val ** (k - 1)
        return _dual(self.val ** k, [scale * a for a in self.der])

    def sqrt(self):
        root = self.val.sqrt()
        half_inv = 1 / (2 * root)
        return _dual(root, [half_inv * a for a in self.der])

    def sin(self):
        s, c = self.val.sin_cos()
        return _dual(s, [c * a for a in self.der])

    def cos(self):
        s, c = self.val.sin_cos()
        return _dual(c, [-s * a for a in self.der])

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
