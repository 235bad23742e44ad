"""Ball arithmetic over boxes of poses: the model's own NumPy code, evaluated on python-flint ``arb``.

The kinematics and dynamics are written as plain NumPy on arrays, so they run unchanged on object
arrays of :class:`flint.arb` balls (midpoint, radius), whose every operation rounds outward. A box
of poses becomes a (6,) array of balls; ``J``, ``Y`` or ``M`` evaluated on it is an enclosure of
the set of their values over the box. This module converts between boxes, ball arrays and float
bounds that are rounded outward too.

Platform constants (points, masses) are doubles and enter exactly: the certified model is the
model the code computes with.
"""

from __future__ import annotations

import math

import numpy as np
from flint import arb, arb_mat, ctx

from ..errors import ValidationError
from ..platform.bodies import MAX_MAGNITUDE

__all__ = ["box_balls", "upper_abs", "lower_bound", "upper_bound", "ball_upper", "ball_lower", "to_arb_mat",
           "midpoints", "radii", "mat_upper_abs", "mat_upper_bound", "mat_lower_bound", "mat_bounds", "mat_midpoints",
           "check_box", "WORKING_PREC"]

#: Working precision of the balls [bits]. Doubles carry 53; a few more keep the radii from growing
#: by rounding alone, so that they measure the box, not the arithmetic.
WORKING_PREC = 64
ctx.prec = WORKING_PREC


def check_box(lower, upper, name: str = "box", source: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Validate a box ``lower <= upper``, both (6,) finite floats of magnitude at most
    :data:`~stewart.platform.MAX_MAGNITUDE` [m, rad]; return them as arrays. ``source`` (optional)
    names the caller in the error message."""
    try:
        lo = np.asarray(lower, dtype=float)
        hi = np.asarray(upper, dtype=float)
    except (TypeError, ValueError):
        raise ValidationError(name, (lower, upper), "lower and upper of six numbers each [m, rad]", source) from None
    if lo.shape != (6,) or hi.shape != (6,):
        raise ValidationError(name, (np.shape(lower), np.shape(upper)), "lower and upper of shape (6,)", source)
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise ValidationError(name, (lo.tolist(), hi.tolist()), "finite bounds", source)
    if max(np.abs(lo).max(), np.abs(hi).max()) > MAX_MAGNITUDE:
        # past it, J and M at the box's poses lose every digit (and the squared leg lengths overflow)
        raise ValidationError(name, (lo.tolist(), hi.tolist()),
                              f"bounds of magnitude at most {MAX_MAGNITUDE:g} [m, rad], as for a platform's numbers", source)
    if np.any(lo > hi):
        raise ValidationError(name, (lo.tolist(), hi.tolist()), "lower <= upper on every axis", source)
    return lo, hi


def box_balls(lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """The box [lower, upper] (6,) as a (6,) object array of balls that contain it."""
    # Python floats: the same doubles as NumPy's, at a fraction of the cost per operation
    return np.array([arb(0.5 * (lo + hi)).union(arb(lo)).union(arb(hi))
                     for lo, hi in zip(np.asarray(lower, dtype=float).tolist(), np.asarray(upper, dtype=float).tolist())],
                    dtype=object)


def _as_ball(x) -> arb:
    return x if type(x) is arb else arb(x)


def _rounded_up(ends: list[float], shape) -> np.ndarray:
    """Floats >= the given ends (rounded to nearest by ``float``): one step up, and ``inf`` for
    an end that is not finite (a ball of infinite radius or a NaN midpoint: nothing is bounded)."""
    out = np.array(ends, dtype=float).reshape(shape)
    return np.where(np.isfinite(out), np.nextafter(out, np.inf), np.inf)


def upper_bound(balls) -> np.ndarray:
    """Floats >= every value of each ball (rounded up), same shape."""
    arr = np.asarray(balls, dtype=object)
    # one list comprehension and one vectorised rounding: the model's matrices are converted by
    # the thousand per box, and a per-entry NumPy call cost five times as much
    return _rounded_up([float(_as_ball(x).upper()) for x in arr.ravel()], arr.shape)


def lower_bound(balls) -> np.ndarray:
    """Floats <= every value of each ball (rounded down), same shape."""
    return -upper_bound(-np.asarray(balls, dtype=object))


def ball_upper(x) -> float:
    """The upper end of one ball, as a float rounded up (:func:`upper_bound` of one ball, without
    the array: the eigenvalue bounds call it by the ten thousand)."""
    end = float(_as_ball(x).upper())
    return math.nextafter(end, math.inf) if math.isfinite(end) else math.inf


def ball_lower(x) -> float:
    """The lower end of one ball, as a float rounded down."""
    return -ball_upper(-_as_ball(x))


def upper_abs(balls) -> np.ndarray:
    """Floats >= |x| for every value x of each ball (rounded up), same shape."""
    arr = np.asarray(balls, dtype=object)
    # abs_upper is abs(x).upper() in one call: |mid| + rad rounded up at the working precision either way
    return _rounded_up([float(_as_ball(x).abs_upper()) for x in arr.ravel()], arr.shape)


def midpoints(balls) -> np.ndarray:
    """The balls' midpoints as floats (not a bound: for numerical work on the centre)."""
    arr = np.asarray(balls, dtype=object)
    return np.array([float(_as_ball(x).mid()) for x in arr.ravel()]).reshape(arr.shape)


def radii(balls) -> np.ndarray:
    """Floats >= each ball's radius (rounded up)."""
    arr = np.asarray(balls, dtype=object)
    return np.nextafter(np.array([float(_as_ball(x).rad()) for x in arr.ravel()]), np.inf).reshape(arr.shape)


def to_arb_mat(balls) -> arb_mat:
    """A 2-D object array of balls as a python-flint ``arb_mat`` (for rigorous linear algebra)."""
    arr = np.asarray(balls, dtype=object)
    return arb_mat([[_as_ball(x) for x in row] for row in arr])


# The same bounds for an ``arb_mat``, read entry by entry without the object array in between (the
# leaf enclosures convert a few dozen matrices per leaf): the same floats as the functions above.
def mat_upper_abs(m: arb_mat) -> np.ndarray:
    """:func:`upper_abs` of an ``arb_mat``: floats >= |x| for every value of each entry, shape (nrows, ncols)."""
    return _rounded_up([float(x.abs_upper()) for x in m.entries()], (m.nrows(), m.ncols()))


def mat_upper_bound(m: arb_mat) -> np.ndarray:
    """:func:`upper_bound` of an ``arb_mat``, shape (nrows, ncols)."""
    return _rounded_up([float(x.upper()) for x in m.entries()], (m.nrows(), m.ncols()))


def mat_lower_bound(m: arb_mat) -> np.ndarray:
    """:func:`lower_bound` of an ``arb_mat``, shape (nrows, ncols)."""
    return -mat_upper_bound(-m)


def mat_bounds(m: arb_mat) -> tuple[np.ndarray, np.ndarray]:
    """``(mat_lower_bound(m), mat_upper_bound(m))`` from one pass over the entries: the upper end of
    -x is minus the lower end of x exactly, and the conversion to a double is symmetric under
    negation, so the floats are the same."""
    entries = m.entries()
    shape = (m.nrows(), m.ncols())
    return (-_rounded_up([-float(x.lower()) for x in entries], shape),
            _rounded_up([float(x.upper()) for x in entries], shape))


def mat_midpoints(m: arb_mat) -> np.ndarray:
    """:func:`midpoints` of an ``arb_mat`` (floats, not bounds), shape (nrows, ncols)."""
    return np.array([float(x) for x in m.entries()]).reshape(m.nrows(), m.ncols())  # float(x) is float(x.mid())
