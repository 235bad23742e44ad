"""The bounds of a scenario's numbers, the checks of one value against them (a number in a range,
a count, six numbers, one of a few words), each error naming the scenario key, and how two values compare."""

from __future__ import annotations

import functools
import os

import numpy as np

from ...errors import ValidationError
from ...platform.bodies import MAX_MAGNITUDE

__all__ = [
    "ROW_BYTES",
    "MIN_RTOL",
    "MIN_ATOL",
    "MAX_SEED",
    "MAX_STALE_PERIODS",
    "MAX_PRESET_CHARS",
    "MAX_PATH_CHARS",
    "default_max_rows",
    "physical_memory",
    "real",
    "number",
    "at_most",
    "count",
    "vector",
    "six",
]

#: Memory a run takes per control period [bytes]. tracemalloc on ``simulate`` with sensor noise
#: measured a peak of 760 B a row: the loop's output arrays (232 B), noise (96 B, plus temporaries
#: while it is drawn), force bounds (96 B), the sensor's source index (8 B) and the result table
#: (280 B, which the run keeps); the reference rows add 240 B and the sampled reference 144 B.
#: Rounded up for the metrics and the CSV writer.
ROW_BYTES = 1280
#: Smallest relative tolerance accepted for DOP853 (scipy raises anything below 100 eps = 2.2e-14 to
#: that, with a warning; 1e-13 keeps clear of it).
MIN_RTOL = 1e-13
#: Smallest absolute tolerance accepted for DOP853 [m, rad, m/s, rad/s]. On a state component near
#: zero the error test is ``|err| <= atol``, and DOP853's error estimate there is rounding noise of
#: about eps h |f| (h the step, f the state's rate, eps = 2.2e-16): the step shrinks in proportion
#: to atol, about h = atol / (eps |f|), with no floor (scipy's smallest step is ten ulps of t). At
#: atol = 1e-30 that is 1e-15 s for |f| ~ 1, some 1e11 steps a period: a run that never ends.
#: 1e-15, a few ulps of a state of order 1, keeps h near 1 s for |f| ~ 1 and above a control
#: period up to |f| ~ 1e4 (a pure-heave run at 1e-15 takes 5 % more steps than at 1e-12).
MIN_ATOL = 1e-15
#: Largest seed: numpy's generators take any integer >= 0, the compiled code an int64.
MAX_SEED = 2**63 - 1
#: Largest count of stale periods (an int32: any real run is far shorter).
MAX_STALE_PERIODS = 2**31 - 1
#: Longest preset name or plant file path accepted (a preset name is a word; PATH_MAX is 4096).
MAX_PRESET_CHARS, MAX_PATH_CHARS = 64, 4096


@functools.cache
def default_max_rows() -> int:
    """Default row budget of a run: a quarter of the machine's physical memory at :data:`ROW_BYTES` a row.

    A run of k controllers keeps k result tables (280 B a row each) until its figure is drawn: the
    quarter leaves room for that and for everything else on the machine.
    """
    return max(1, physical_memory() // 4 // ROW_BYTES)


@functools.cache
def physical_memory() -> int:
    """The machine's physical memory [bytes]."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # no sysconf (not POSIX): assume a small machine
        return 4 * 2**30


def real(key: str, value) -> float:
    """``value`` as a float, NaN and inf included (the caller compares); booleans and strings refused."""
    if isinstance(value, (bool, np.bool_, str, bytes)) or not isinstance(value, (int, float, np.number)):
        raise ValidationError(key, value, "a number")
    return float(value)


def number(key: str, value, *, low: float, high: float = np.inf, closed: bool = False, finite: bool = True) -> float:
    """A float in (low, high) ([low, high) with ``closed``); booleans and strings refused."""
    if isinstance(value, (bool, np.bool_, str, bytes)) or not isinstance(value, (int, float, np.number)):
        raise ValidationError(key, value, "a number")
    x = float(value)
    inside = (x >= low if closed else x > low) and (x < high or high == np.inf) and (np.isfinite(x) or not finite)
    if not inside:
        bounds = f"{'>=' if closed else '>'} {low:g}" + (f" and < {high:g}" if np.isfinite(high) else "")
        raise ValidationError(key, value, f"a {'finite ' if finite else ''}number {bounds}")
    return x


def at_most(key: str, x: float, more: str = "") -> float:
    """``x`` (already checked > 0) if it is at most :data:`~stewart.platform.MAX_MAGNITUDE`, the bound of a file's
    [actuator] numbers."""
    if not x <= MAX_MAGNITUDE:
        raise ValidationError(key, x, f"a number > 0 and <= {MAX_MAGNITUDE:g}{more}")
    return x


def count(key: str, value, low: int, high: int | None = None) -> int:
    """An integer in [low, high]; booleans and floats refused."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValidationError(key, value, "an integer")
    if value < low or (high is not None and value > high):
        raise ValidationError(key, value, f"an integer >= {low}" + (f" and <= {high}" if high is not None else ""))
    return int(value)


def _real_array(key: str, value, allowed: str) -> np.ndarray:
    try:
        raw = np.asarray(value)
        if raw.dtype.kind not in "iuf":
            raise TypeError
        return raw.astype(float)
    except (TypeError, ValueError):
        raise ValidationError(key, value, allowed) from None


def vector(key: str, value, nonnegative: bool = False) -> np.ndarray:
    """Six finite numbers, as a float array of shape (6,)."""
    try:
        arr = _real_array(key, value, "six numbers").reshape(6)
    except ValueError:
        raise ValidationError(key, value, "six numbers") from None
    if not np.all(np.isfinite(arr)) or (nonnegative and np.any(arr < 0)):
        raise ValidationError(key, arr, "six finite numbers" + (" >= 0" if nonnegative else ""))
    return arr


def six(key: str, value, what: str, nonnegative: bool = False) -> np.ndarray:
    """One number (on every axis) or six, as a float array of shape (6,): a sensor's noise or bias.

    ``what`` names the values in the message ("standard deviations"); with ``nonnegative`` they
    must be >= 0. The value refused is the one given (a scalar stays a scalar in the message).
    """
    allowed = f"{what}: one number (every axis) or six" + (", each >= 0" if nonnegative else "")
    arr = _real_array(key, value, allowed)
    if arr.shape not in ((), (6,)) or not np.all(np.isfinite(arr)) or (nonnegative and np.any(arr < 0)):
        raise ValidationError(key, value, allowed)
    return np.broadcast_to(arr, (6,)).copy()


def choice(key: str, value, allowed: tuple[str, ...]) -> str:
    """``value`` if it is one of the words ``allowed``."""
    if not (isinstance(value, str) and value in allowed):
        raise ValidationError(key, value, f"one of {', '.join(allowed)}")
    return value


def equal(a, b) -> bool:
    """Two field values alike: arrays element by element, anything else by ``==`` (a value that
    cannot say, such as a reference holding arrays, only when it is the same object)."""
    if a is b:
        return True
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(a, b)
    try:
        return bool(a == b)
    except (ValueError, TypeError):
        return False
