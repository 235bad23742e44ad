"""Proven bounds of a reference q_d(t) and of its time derivatives over a window of time.

:func:`reference_bounds` returns, for t in ``[t0, t1]`` (every t >= ``t0`` when ``t1`` is
``inf``), a lower and an upper bound of each axis of q_d, q_d', q_d'' and q_d''', in ball arithmetic
(python-flint ``arb``, outward rounding) from each type's own definition, the function its
``compute`` samples:

* **set point**: q_d = qd, every derivative 0, for all time.
* **sine**: q_d,j^(n) = [n = 0] offset_j + A_j w_j^n sin(w_j t + p_j + n pi / 2). The argument runs
  over an interval I; sin over I is the hull of its values at the two ends and of +-1 where I may
  hold pi / 2 + 2 pi k or -pi / 2 + 2 pi k (the only interior extrema): the exact range, up to the
  rounding of the balls. An interval of 2 pi or more, or ``t1 = inf``, gives [-1, 1].
* **table**: the not-a-knot spline is the piecewise cubic of scipy's coefficients (``c[k, i, j]``
  multiplies (t - x_i)^(3 - k)); on each piece the window meets, each derivative is a polynomial of
  degree at most 3 whose range is taken by :func:`polynomial_range` (ends and critical points).
  Both pieces at a row count, so a jump of q_d''' there is covered on both sides.
* **demo**: no closed form of the Euler conversion's range exists, so each derivative is bounded by
  a Taylor model with an enclosed Lagrange remainder. With c the centre of a sub-window and
  s = t - c in ``[s_lo, s_hi]``, for K = :data:`TAYLOR_TERMS`:

      q^(n)(c + s) = sum_{k<K} q^(n+k)(c) s^k / k!  +  q^(n+K)(xi) s^K / K!,   xi in [a, b],

  the polynomial's range by :func:`polynomial_range`, the remainder from the Taylor coefficients of
  q over the ball [a, b]. Both sets of coefficients come from ``arb_series`` (Taylor arithmetic on
  balls) run through the demo's definition: X = 0.5 sin 3t, Y = 0.25 cos 3t, Z = 0.25 sin 3t (+ 3 -
  home height when not centred), roll = -0.3 sin 3t, pitch = yaw = 0.3 sin 3t, R = Rx Ry Rz, and
  beta = atan(-R12 / sqrt(R02^2 + R22^2)), gamma = atan(R02 / R22), delta = atan(R10 / R11), which
  equal the ``atan2`` forms of ``compute`` because R22 = cos(gamma) cos(beta) and R11 =
  cos(beta) cos(delta) are proven > 0 on every sub-window. When centred, the six axes are
  multiplied by the quintic ramp s(t) (0 before t = 0, 1 after t = ramp): the window is cut at 0
  and at the ramp so that each piece has one formula. A sub-window is halved until each remainder
  is below :data:`REMAINDER_TOLERANCE` times the scale of its order, 0.25 * 3^n, or its bounds lie
  within that of values the motion takes (at most :data:`MAX_PIECES` sub-windows: past it the
  bound stays proven, only looser). Past the ramp (from the start when not centred) the demo
  repeats, so a longer stretch of it, ``t1 = inf`` included, is bounded by one period 2 pi / 3.

The bounds are proven for the exact function; ``compute`` evaluates it in floats, so its samples
may differ from the exact values by rounding (about 1e-16 relative to the values involved).
"""

from __future__ import annotations

import functools
import math
from collections import deque
from collections.abc import Callable

import numpy as np
from flint import arb, arb_series

from ..errors import ValidationError
from ..trajectory import Demo, Reference, ReferenceBounds, SetPoint, Sine, Table
from ..trajectory.base import check_window
from ..trajectory.demo import DEMO_HEIGHT, DEMO_OMEGA
from ..trajectory.table import SPAN_TOLERANCE
from .arb import ball_lower, ball_upper

__all__ = ["REMAINDER_TOLERANCE", "TAYLOR_TERMS", "polynomial_range", "reference_bounds"]

#: Terms of the demo's Taylor polynomial before its remainder (the series holds order + K + 1 <= 10
#: coefficients, python-flint's default cap).
TAYLOR_TERMS = 6
#: A demo sub-window is halved until each remainder's magnitude is at most this times 0.25 * 3^n,
#: the smallest amplitude of order n of the demo's motion.
REMAINDER_TOLERANCE = 1e-11
#: Most sub-windows the demo's bound is split into; past it the bound stays proven, only looser.
MAX_PIECES = 2048
#: Interval halvings a polynomial's range tries where its monotonicity is not proven at once.
_MAX_DEPTH = 4

Range = tuple[float, float]


def reference_bounds(reference: Reference, t0: float, t1: float, order: int = 3) -> ReferenceBounds:
    """Proven bounds of ``reference``'s q_d and its derivatives of orders 0 ... ``order`` over ``[t0, t1]``.

    Parameters
    ----------
    reference : Reference
        A built-in type (exactly :class:`SetPoint`, :class:`Sine`, :class:`Table`, :class:`Demo`),
        or any type that overrides ``Reference.derivative_bounds`` (whose numbers are trusted).
    t0, t1 : float [s]
        The window; ``t1 = math.inf`` for every t >= ``t0`` (a set point, a sine and the demo hold
        for all time; a table ends at its last row and refuses).
    order : int, default 3
        The highest derivative bounded, 0 to 3.

    Returns
    -------
    ReferenceBounds
        ``lower``, ``upper`` of shape (order + 1, 6) [m, rad] / s^n.

    Raises
    ------
    ValidationError
        ``t0``, ``t1`` or ``order`` out of range; ``t0``/``t1`` outside a table's span;
        ``task.reference.type`` for a type that declares no bounds (naming its class).
    TypeError
        If a plug-in's ``derivative_bounds`` returns something else than a :class:`ReferenceBounds`
        of the window and order asked for.
    """
    t0, t1, order = check_window(t0, t1, order)
    cls = type(reference)
    if cls.derivative_bounds is not Reference.derivative_bounds or cls not in _BUILT_IN:
        out = reference.derivative_bounds(t0, t1, order)  # the default raises, naming the class
        if not (isinstance(out, ReferenceBounds) and out.t0 == t0 and out.t1 == t1 and out.order == order):
            got = (
                f"t0 = {out.t0!r}, t1 = {out.t1!r}, order = {out.order}"
                if isinstance(out, ReferenceBounds)
                else type(out).__name__
            )
            raise TypeError(
                f"{cls.__qualname__}.derivative_bounds({t0!r}, {t1!r}, {order}) returned {got}, "
                f"expected a ReferenceBounds with t0 = {t0!r}, t1 = {t1!r}, order = {order}"
            )
        return out
    lower, upper = _BUILT_IN[cls](reference, t0, t1, order)
    return ReferenceBounds(t0, t1, lower, upper)


# --- ranges as pairs of floats --------------------------------------------------------------------
# A range is kept as (lower, upper) floats, each end rounded outward from a tight ball. A wide
# ball would not do: arb keeps a radius to 30 bits, so the ball [0.5, 2] is already 1e-9 too wide.


def _ends(x: arb) -> Range:
    return ball_lower(x), ball_upper(x)


def _hull(*ranges: Range) -> Range:
    return min(r[0] for r in ranges), max(r[1] for r in ranges)


def _scaled(coefficient: arb, r: Range, shift: arb | None = None) -> Range:
    """The range ``coefficient * [r] + shift`` (a product is linear in each end: its ends are extreme)."""
    ends = [coefficient * arb(x) + (shift if shift is not None else 0) for x in r]
    return min(ball_lower(e) for e in ends), max(ball_upper(e) for e in ends)


def _span(lo: float, hi: float) -> arb:
    """A ball containing [lo, hi] (floats); its radius may exceed the half-width by 1e-9 relative."""
    return arb(lo).union(arb(hi))


# --- polynomials ----------------------------------------------------------------------------------


def _horner(coeffs: list[arb], x: arb) -> arb:
    out = arb(0)
    for c in reversed(coeffs):
        out = out * x + c
    return out


def _derivative(coeffs: list[arb]) -> list[arb]:
    return [coeffs[k] * k for k in range(1, len(coeffs))]


def polynomial_range(coeffs: list[arb], lo: float, hi: float, depth: int = 0) -> Range:
    """Proven bounds of ``p(s) = sum_k coeffs[k] s^k`` over ``s`` in ``[lo, hi]`` (floats, lo <= hi).

    A polynomial's extrema over an interval are at its ends or at roots of p'. The roots of the
    midpoint polynomial of p' are found in floats; around each root r inside the interval, a small
    interval ``[r - d, r + d]`` (d = 1e-7 of the width) is bounded by the mean-value form
    ``p(r) + p'([r - d, r + d]) [-d, d]``, whose excess is of order |p''| d^2. On each piece between
    those, p' is proven of one sign by its own range (this function, one degree lower), so p is
    monotone there and its ends bound it. Where that fails (a double root, a root the floats
    misplaced) the piece is halved up to 4 times, then bounded by the mean-value form over the
    piece: always a bound, only looser. The coefficients are balls; every value is a ball
    evaluation (Horner), rounded outward.
    """
    if not coeffs:
        return 0.0, 0.0
    out = _hull(_ends(_horner(coeffs, arb(lo))), _ends(_horner(coeffs, arb(hi))))
    if len(coeffs) <= 2 or lo == hi or all(c.is_zero() for c in coeffs[1:]):  # a constant or a line: its ends
        return out
    d = _derivative(coeffs)
    slope = _horner(d, _span(lo, hi))
    if slope > 0 or slope < 0:  # p' of one sign over the whole interval (the usual case): monotone
        return out
    mid = np.array([float(c.mid()) for c in d])
    if not np.all(np.isfinite(mid)):  # coefficients past the float range: the mean-value form alone
        whole, centre = _span(lo, hi), arb(0.5 * (lo + hi))
        return _hull(out, _ends(_horner(coeffs, centre) + _horner(d, whole) * (whole - centre)))
    with np.errstate(all="ignore"):  # a ratio of coefficients may overflow: a root at inf is no candidate
        roots = np.roots(mid[::-1]) if np.any(mid != 0) else np.empty(0)
    roots = roots[np.isfinite(roots)]
    # near-real complex roots are kept too: an extra candidate only costs a small interval
    crit = sorted(float(r.real) for r in roots if abs(r.imag) <= hi - lo and lo < r.real < hi)
    cuts = [lo]
    delta = 1e-7 * (hi - lo)
    for r in crit:
        u, v = max(lo, r - delta), min(hi, r + delta)
        near = _span(u, v)
        out = _hull(out, _ends(_horner(coeffs, arb(r)) + _horner(d, near) * (near - r)))
        cuts += [u, v]
    cuts.append(hi)
    for u, v in zip(cuts[::2], cuts[1::2]):
        if not u < v:
            continue
        out = _hull(out, _ends(_horner(coeffs, arb(u))), _ends(_horner(coeffs, arb(v))))
        d_lo, d_hi = polynomial_range(d, u, v, depth + 1)
        if d_lo > 0 or d_hi < 0:  # monotone on [u, v]: its ends are its extremes
            continue
        if depth < _MAX_DEPTH:
            m = 0.5 * (u + v)
            out = _hull(out, polynomial_range(coeffs, u, m, depth + 1), polynomial_range(coeffs, m, v, depth + 1))
        else:
            piece, middle = _span(u, v), arb(0.5 * (u + v))
            out = _hull(out, _ends(_horner(coeffs, middle) + _horner(d, piece) * (piece - middle)))
    return out


# --- set point ------------------------------------------------------------------------------------


def _setpoint_bounds(ref: SetPoint, t0: float, t1: float, order: int) -> tuple[np.ndarray, np.ndarray]:
    bounds = np.zeros((order + 1, 6))
    bounds[0] = ref.qd
    return bounds, bounds.copy()


# --- sine -----------------------------------------------------------------------------------------


def _sin_range(a: arb, b: arb) -> Range:
    """Bounds of sin(x) over x in [a, b] (balls, a <= b): the ends, and +-1 where an extremum may lie."""
    pi = arb.pi()
    two_pi = 2 * pi
    if not (b - a < two_pi):
        return -1.0, 1.0
    out = _hull(_ends(a.sin()), _ends(b.sin()))
    # the float estimates of k below may be off by about |x| 2^-52 / (2 pi): a margin covers that
    margin = 1 + int(max(abs(float(a.mid())), abs(float(b.mid()))) * 2.0**-50)
    if margin > 1000:  # arguments near 1e19 (b - a < 2 pi still proven): not worth the search
        return -1.0, 1.0
    for target, extreme in ((pi / 2, 1.0), (-pi / 2, -1.0)):
        # the integers k with target + 2 pi k in [a, b] lie between these (a few, as b - a < 2 pi)
        k_lo = math.floor((float(a.mid()) - float(target.mid())) / (2 * math.pi)) - margin
        k_hi = math.ceil((float(b.mid()) - float(target.mid())) / (2 * math.pi)) + margin
        for k in range(k_lo, k_hi + 1):
            x = target + two_pi * k
            if not (x < a) and not (x > b):  # not proven outside: it may be inside
                out = _hull(out, (extreme, extreme))
                break
    return out


def _sine_bounds(ref: Sine, t0: float, t1: float, order: int) -> tuple[np.ndarray, np.ndarray]:
    lower, upper = np.zeros((order + 1, 6)), np.zeros((order + 1, 6))
    pi = arb.pi()
    for j in range(6):
        offset, amplitude, omega, phase = (float(v[j]) for v in (ref.offset, ref.amplitude, ref.omega, ref.phase))
        for n in range(order + 1):
            if amplitude == 0 or (n > 0 and omega == 0):  # compute returns the offset, or exact zeros
                lower[n, j] = upper[n, j] = offset if n == 0 else 0.0
                continue
            shift = arb(phase) + n * pi / 2
            if omega == 0:
                wave = _ends(shift.sin())
            elif t1 == math.inf:
                wave = (-1.0, 1.0)
            else:
                ends = sorted((arb(omega) * arb(t) + shift for t in (t0, t1)), key=lambda x: float(x.mid()))
                wave = _sin_range(ends[0], ends[1])
            coefficient = arb(amplitude) * arb(omega) ** n
            lower[n, j], upper[n, j] = _scaled(coefficient, wave, arb(offset) if n == 0 else None)
    return lower, upper


# --- table ----------------------------------------------------------------------------------------


def _table_bounds(ref: Table, t0: float, t1: float, order: int) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = ref.span
    slack = SPAN_TOLERANCE * max(1.0, abs(lo), abs(hi))  # compute's own slack, then its clip
    for key, t in (("t0", t0), ("t1", t1)):
        if not lo - slack <= t <= hi + slack:
            raise ValidationError(
                key,
                t,
                f"a time within the table's span [{lo:g}, {hi:g}] s ({ref.path}): a table ends "
                "at its last row and is not defined past it",
            )
    a, b = min(max(t0, lo), hi), min(max(t1, lo), hi)
    spline = ref._spline  # the very spline compute evaluates
    x, c = spline.x, spline.c  # c[k, i, j] multiplies (t - x_i)^(3 - k)
    # every piece [x_i, x_(i+1)] that meets [a, b], also one that only touches it at a row
    first = min(max(int(np.searchsorted(x, a, side="left")) - 1, 0), len(x) - 2)
    last = min(max(int(np.searchsorted(x, b, side="right")) - 1, 0), len(x) - 2)
    lower, upper = np.full((order + 1, 6), np.inf), np.full((order + 1, 6), -np.inf)
    for i in range(first, last + 1):
        u, v = max(a, float(x[i])), min(b, float(x[i + 1]))
        if u > v:
            continue
        # s = t - x_i, rounded outward: the range over a slightly larger s-interval still bounds it
        s_lo, s_hi = math.nextafter(u - float(x[i]), -math.inf), math.nextafter(v - float(x[i]), math.inf)
        lo_i, hi_i = _piece_bounds(np.ascontiguousarray(c[:, i, :]).tobytes(), s_lo, s_hi)
        lower, upper = np.minimum(lower, lo_i[: order + 1]), np.maximum(upper, hi_i[: order + 1])
    return lower, upper


@functools.lru_cache(maxsize=8192)
def _piece_bounds(coefficients: bytes, s_lo: float, s_hi: float) -> tuple[np.ndarray, np.ndarray]:
    """The proven ranges (4, 6) of one cubic piece and its first three derivatives over s in [s_lo, s_hi], the
    piece given by its coefficients' bytes ((4, 6) float64, highest power first). A pure function of its
    arguments, so it is kept: a path's windows meet the same pieces again (every level of the split, then the
    hold's third derivative)."""
    c = np.frombuffer(coefficients, dtype=np.float64).reshape(4, 6)
    lower, upper = np.empty((4, 6)), np.empty((4, 6))
    for j in range(6):
        coeffs = [arb(float(c[3 - k, j])) for k in range(4)]
        for n in range(4):
            lower[n, j], upper[n, j] = polynomial_range(coeffs, s_lo, s_hi)
            coeffs = _derivative(coeffs)
    lower.setflags(write=False)
    upper.setflags(write=False)
    return lower, upper


# --- demo -----------------------------------------------------------------------------------------


def _coefficient(series: arb_series, k: int) -> arb:
    return series[k] if k < len(series) else arb(0)


def _demo_series(ref: Demo, t: arb, piece: str, length: int) -> list[arb_series]:
    """The Taylor series of the six axes of the demo's q_d at ``t`` (a point or a ball), in s = time - t.

    ``piece``: where the ramp is ("before": s = 0, "rise": the quintic, "after": s = 1).
    """
    if piece == "before":
        return [arb_series([arb(0)], prec=length)] * 6
    time = arb_series([t, 1], prec=length)
    sn, cs = (DEMO_OMEGA * time).sin(), (DEMO_OMEGA * time).cos()
    height = DEMO_HEIGHT - ref.home_height if not ref.centred else 0.0
    position = [0.5 * sn, 0.25 * cs, 0.25 * sn + height]  # the module's _POSITION_AMPLITUDE, Y a cosine
    roll, pitch, yaw = -0.3 * sn, 0.3 * sn, 0.3 * sn  # its _ANGLE_AMPLITUDE
    sa, ca, sb, cb, sc, cc = roll.sin(), roll.cos(), pitch.sin(), pitch.cos(), yaw.sin(), yaw.cos()
    # entries of R = Rx(roll) Ry(pitch) Rz(yaw), multiplied out
    r02, r12, r22 = sb, -sa * cb, ca * cb
    r10, r11 = sa * sb * cc + ca * sc, ca * cc - sa * sb * sc
    if not (r22[0] > 0 and r11[0] > 0):  # |roll|, |pitch|, |yaw| <= 0.3 rad keep both above 0.88
        raise ArithmeticError(f"R22 = {r22[0]} and R11 = {r11[0]} of the demo not proven positive on {t}")
    beta = (-r12 / (r02 * r02 + r22 * r22).sqrt()).atan()
    gamma, delta = (r02 / r22).atan(), (r10 / r11).atan()
    axes = position + [beta, gamma, delta]
    if piece == "rise":
        x = time / ref.ramp
        ramp = x * x * x * (10 - 15 * x + 6 * x * x)
        axes = [ramp * q for q in axes]
    return axes


def _demo_window(ref: Demo, a: float, b: float, piece: str, order: int) -> tuple[np.ndarray, ...]:
    """Taylor-model bounds over [a, b] inside one ramp piece.

    Returns ``lower``, ``upper`` (order + 1, 6), the value at the centre as ``centre_lo``,
    ``centre_hi`` (a true value of q^(n) lies between them) and ``remainder`` (order + 1, 6), an
    upper bound of each remainder's magnitude.
    """
    K = TAYLOR_TERMS
    length = order + K + 1
    c = min(max(0.5 * (a + b), a), b)
    s_lo, s_hi = math.nextafter(a - c, -math.inf), math.nextafter(b - c, math.inf)  # outward: contains t - c
    at_centre = _demo_series(ref, arb(c), piece, length)
    over = _demo_series(ref, _span(a, b), piece, length)
    # |s|^K <= h^K: a ball about 0 (arb's power of a ball holding 0 is not defined)
    power = arb(0, ball_upper(arb(max(-s_lo, s_hi)) ** K))
    out = [np.empty((order + 1, 6)) for _ in range(5)]
    lower, upper, centre_lo, centre_hi, remainder = out
    for j in range(6):
        for n in range(order + 1):
            # series coefficient m is q^(m) / m!, so q^(n+k)(c) / k! is coefficient n + k times (n + k)! / k!
            poly = [_coefficient(at_centre[j], n + k) * (math.factorial(n + k) // math.factorial(k)) for k in range(K)]
            rest = _coefficient(over[j], n + K) * (math.factorial(n + K) // math.factorial(K)) * power
            p_lo, p_hi = polynomial_range(poly, s_lo, s_hi)
            lower[n, j], upper[n, j] = ball_lower(arb(p_lo) + rest), ball_upper(arb(p_hi) + rest)
            centre_lo[n, j], centre_hi[n, j] = _ends(poly[0])
            remainder[n, j] = ball_upper(abs(rest))
    return tuple(out)


def _demo_bounds(ref: Demo, t0: float, t1: float, order: int) -> tuple[np.ndarray, np.ndarray]:
    ramp = ref.ramp if ref.centred else None
    # past the ramp (from the start when not centred) the motion repeats every 2 pi / 3: a longer
    # stretch of it, or all of t >= t0, is bounded by one period
    period = ball_upper(2 * arb.pi() / DEMO_OMEGA)
    pieces = []  # (a, b, piece) with one formula of the ramp each
    for lo, hi, name in (
        ((-math.inf, 0.0, "before"), (0.0, ramp, "rise"), (ramp, math.inf, "after"))
        if ramp is not None
        else ((-math.inf, math.inf, "after"),)
    ):
        u, v = max(t0, lo), min(t1, hi)
        if name == "after" and v - u > period:
            v = u + period
        if u <= v:
            pieces.append((u, v, name))
    # A sub-window is final once each (order, axis) either has a small remainder or lies within the
    # tolerance of values q_d^(n) is known to take (at the centres seen so far): halving it further
    # could not move the union's ends by more than the tolerance. Breadth first, so that the known
    # values spread over the window before the pieces near its extremes are refined.
    tolerance = REMAINDER_TOLERANCE * 0.25 * DEMO_OMEGA ** np.arange(order + 1)[:, None]
    known_lo, known_hi = np.full((order + 1, 6), np.inf), np.full((order + 1, 6), -np.inf)
    lower, upper = known_lo.copy(), known_hi.copy()
    queue: deque = deque()
    evaluated = 0

    def evaluate(a: float, b: float, name: str) -> None:
        nonlocal known_lo, known_hi, evaluated
        lo, hi, centre_lo, centre_hi, remainder = _demo_window(ref, a, b, name, order)
        known_lo, known_hi = np.minimum(known_lo, centre_hi), np.maximum(known_hi, centre_lo)
        queue.append((a, b, name, lo, hi, remainder))
        evaluated += 1

    for a, b, name in pieces:
        evaluate(a, b, name)
    while queue:
        a, b, name, lo, hi, remainder = queue.popleft()
        settled = (remainder <= tolerance) | ((hi <= known_hi + tolerance) & (lo >= known_lo - tolerance))
        m = 0.5 * (a + b)
        if settled.all() or not a < m < b or evaluated + 2 > MAX_PIECES:
            lower, upper = np.minimum(lower, lo), np.maximum(upper, hi)
            continue
        evaluate(a, m, name)
        evaluate(m, b, name)
    return lower, upper


#: The built-in types, by exact class, and the function that bounds each.
_BUILT_IN: dict[type, Callable[..., tuple[np.ndarray, np.ndarray]]] = {
    SetPoint: _setpoint_bounds,
    Sine: _sine_bounds,
    Table: _table_bounds,
    Demo: _demo_bounds,
}
