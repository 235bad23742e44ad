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

:class:`SparseDual` is the same arithmetic with the structural zeros of the gradient left out (the
same balls, fewer operations): the leaf enclosures of :mod:`.enclose` and of M in :mod:`.inertia`
run on it (:mod:`.ball_model`).
"""

from __future__ import annotations

import numpy as np
from flint import arb

__all__ = ["Dual", "dual_box", "values", "gradients", "SparseDual", "sparse_dual_box"]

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


class SparseDual:
    """:class:`Dual` with structural zeros: a gradient entry ``None`` is an exact zero, and the
    operations skip the products and sums it takes part in.

    The model's position coordinates enter only the leg vectors and R depends on the angles alone,
    so a third of the gradient entries upstream of the leg lengths are structurally zero. Each
    operation here performs, on the entries that are not zero, exactly the ball operations of the
    same :class:`Dual` operation in the same order; the ones it skips are those with an exact zero
    operand, whose results arb gives exactly (``0 * x = 0``, ``x + 0 = x``, ``0 - x = -x`` bit for
    bit, for finite x): the value and gradient balls are the same balls as :class:`Dual`'s. Where a
    ball is not finite, :class:`Dual` may carry a NaN where this keeps the zero; the zero is then the
    exact derivative (the quantity does not depend on that coordinate), so both enclose it. Plain
    numbers (the model's constants) are treated as :class:`Dual` treats them (``x * 0`` is the int 0,
    ``x * 1`` is x). The divisor of a quotient keeps the reciprocal of its value once computed, the
    same ball each time.
    """

    __slots__ = ("val", "der", "_inv")

    def __init__(self, val, der):
        self.val = val if isinstance(val, arb) else arb(val)
        self.der = list(der)

    def __add__(self, other):
        if type(other) is SparseDual:
            return _sparse(self.val + other.val,
                           [b if a is None else (a if b is None else a + b) for a, b in zip(self.der, other.der)])
        c = _plain(other)
        if c is _IS_ZERO:  # x + 0 = x exactly, as Dual has it
            return self
        if c is _IS_ONE:  # Dual adds the ball 1
            c = _ONE
        if c is None:
            return NotImplemented
        return _sparse(self.val + c, self.der)

    __radd__ = __add__

    def __neg__(self):
        return _sparse(-self.val, [None if a is None else -a for a in self.der])

    def __sub__(self, other):
        if type(other) is SparseDual:
            return _sparse(self.val - other.val,
                           [(None if b is None else -b) if a is None else (a if b is None else a - b)
                            for a, b in zip(self.der, other.der)])
        c = _constant(other)
        if c is None:
            return NotImplemented
        return _sparse(self.val - c, self.der)

    def __rsub__(self, other):
        c = _constant(other)
        if c is None:
            return NotImplemented
        return _sparse(c - self.val, [None if a is None else -a for a in self.der])

    def __mul__(self, other):
        if type(other) is SparseDual:
            u, v = self.val, other.val
            # Dual's u * b + v * a, entry by entry, with its exact zeros left out
            return _sparse(u * v, [(None if b is None else u * b) if a is None else (v * a if b is None else u * b + v * a)
                                   for a, b in zip(self.der, other.der)])
        c = _plain(other)
        if c is _IS_ZERO:  # x * 0 is the int 0 and x * 1 is x, as Dual has them
            return 0
        if c is _IS_ONE:
            return self
        if c is None:
            return NotImplemented
        return _sparse(self.val * c, [None if a is None else c * a for a in self.der])

    __rmul__ = __mul__

    def reciprocal(self) -> arb:
        """``1 / val``, computed once."""
        try:
            return self._inv
        except AttributeError:
            self._inv = inv = 1 / self.val
            return inv

    def __truediv__(self, other):
        if type(other) is SparseDual:
            inv = other.reciprocal()
            quot = self.val * inv
            # Dual's (a - quot * b) * inv; with a = 0 the difference is -(quot * b), exactly
            return _sparse(quot, [(None if b is None else -(quot * b) * inv) if a is None
                                  else (a * inv if b is None else (a - quot * b) * inv)
                                  for a, b in zip(self.der, other.der)])
        c = _constant(other)
        if c is None:
            return NotImplemented
        inv = 1 / c
        return _sparse(self.val * inv, [None if a is None else a * inv for a in self.der])

    def __rtruediv__(self, other):
        c = _constant(other)
        if c is None:
            return NotImplemented
        inv = self.reciprocal()
        quot = c * inv
        return _sparse(quot, [None if a is None else -(quot * a) * inv for a in self.der])

    def __pow__(self, k):
        if not isinstance(k, (int, np.integer)) or k < 0:
            raise TypeError("SparseDual supports non-negative integer powers only")
        k = int(k)
        if k == 0:  # Dual's constant 1 with a zero gradient
            return _sparse(arb(1), [None] * len(self.der))
        scale = k * self.val ** (k - 1)  # Dual's k x^(k-1) dx, the same balls
        return _sparse(self.val ** k, [None if a is None else scale * a for a in self.der])

    def sqrt(self):
        root = self.val.sqrt()
        half_inv = 1 / (2 * root)
        return _sparse(root, [None if a is None else half_inv * a for a in self.der])

    def cos_sin(self) -> tuple[SparseDual, SparseDual]:
        """``(cos x, sin x)``: :meth:`Dual.cos` and :meth:`Dual.sin` from one ``sin_cos`` of the value."""
        s, c = self.val.sin_cos()
        neg_s = -s
        return (_sparse(c, [None if a is None else neg_s * a for a in self.der]),
                _sparse(s, [None if a is None else c * a for a in self.der]))

    def cos(self):
        return self.cos_sin()[0]

    def sin(self):
        return self.cos_sin()[1]

    def gradient(self) -> list:
        """The six gradient balls, exact zeros as ``arb(0)``."""
        return [_ZERO if a is None else a for a in self.der]

    def __repr__(self):
        return f"SparseDual({self.val}, {self.der})"


_IS_ZERO, _IS_ONE = object(), object()


def _plain(x):
    """A plain operand of + or *: ``_IS_ZERO`` or ``_IS_ONE`` for the exact numbers 0 and 1 (which
    Dual shortcuts), else :func:`_constant` of it. Floats first: they are the model's constants."""
    if type(x) is float or type(x) is int:
        return _IS_ZERO if x == 0 else (_IS_ONE if x == 1 else arb(x))
    if _is_exact(x, 0):
        return _IS_ZERO
    if _is_exact(x, 1):
        return _IS_ONE
    return _constant(x)


_ZERO, _ONE = arb(0), arb(1)


_new_sparse = object.__new__


def _sparse(val: arb, der: list) -> SparseDual:
    """A SparseDual from a value ball and a list of gradient balls (or None), unchecked."""
    d = _new_sparse(SparseDual)
    d.val = val
    d.der = der
    return d


def sparse_dual_box(balls) -> list:
    """The six independent variables as SparseDuals: ball i with gradient e_i (a list, shape (n,))."""
    n = len(balls)
    return [SparseDual(b, [arb(1) if j == i else None for j in range(n)]) for i, b in enumerate(balls)]
