"""The checks at the public entry points of the model: real, finite arrays of the right shape.

The kinematics and dynamics are written to accept complex poses, because the dynamics takes
complex-step derivatives of M(q) internally. A caller of the public functions who passes complex
numbers, NaN or inf would otherwise get the imaginary part silently dropped or NaN back, so the
public functions (``stewart.leg_lengths``, ``jacobian``, ``mass_matrix``, ..., and
:mod:`stewart.fast`) refuse them with a :class:`~stewart.errors.ValidationError` naming the
argument. Internal callers use the unchecked functions.

Finite input can still give an answer float64 cannot hold, so two more rules keep the public
functions from returning a silently wrong number:

* a pose whose position ``X, Y, Z`` exceeds :data:`POSITION_LIMIT` in magnitude is refused up front
  (past about 1e154 m the squared leg lengths overflow, ``u = s / L`` becomes 0, and J, G and Y
  would come back as finite but wrong numbers);
* a result that is not finite (M at a huge pose, ``C q'`` at a huge velocity, ``q''`` from huge
  forces) raises instead of being returned (:func:`finite_result`), naming the argument.
"""

from __future__ import annotations

import numbers

import numpy as np

from ..errors import ValidationError

__all__ = ["real_array", "finite_array", "pose_array", "finite_result", "POSITION_LIMIT", "overflow_error",
           "position_error"]

#: Largest magnitude of a pose's position X, Y, Z the model evaluates [m]: far beyond any machine,
#: and small enough that the squared leg lengths stay finite in float64 (|s|^2 < 1.8e308).
POSITION_LIMIT = 1e150

#: What each argument is, for the messages.
MEANING = {"q": "a pose [m, rad]", "qdot": "a velocity [m/s, rad/s]", "qddot": "an acceleration [m/s^2, rad/s^2]",
           "tau": "leg forces [N]", "lengths": "leg lengths [m]", "q_guess": "a pose [m, rad]",
           "theta": "Euler angles [rad]", "theta_dot": "Euler rates [rad/s]", "q_start": "a pose [m, rad]",
           "q_end": "a pose [m, rad]"}


def _what(name: str, shape_text: str) -> str:
    meaning = MEANING.get(name)
    return f"{meaning}, real numbers of shape {shape_text}" if meaning else f"real numbers of shape {shape_text}"


def real_array(name: str, value, shape_text: str = "(6,)") -> np.ndarray:
    """``value`` as a float64 array, refusing what float64 cannot hold exactly.

    Complex input (whose imaginary part a cast would drop), strings, booleans and ragged
    sequences raise; the shape is left to the caller.

    Parameters
    ----------
    name : str
        The argument's name, for the message (``"q"``, ``"qdot"``, ``"tau"``, ``"lengths"``).
    value : array_like
    shape_text : str
        The accepted shape(s), for the message.

    Returns
    -------
    ndarray, float64
    """
    try:
        a = np.asarray(value)
        kind = a.dtype.kind
        if kind == "c":
            raise ValidationError(name, value, f"{_what(name, shape_text)}: complex input is refused "
                                               "(its imaginary part would be dropped)")
        if np.ma.is_masked(value):  # np.asarray drops the mask: the hidden entries are not numbers
            raise ValidationError(name, value, f"{_what(name, shape_text)}: masked entries are refused")
        if kind == "O":
            # Python numbers in an object array; complex or str raise in astype, None and True would not
            if not all(isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_)) for v in a.flat):
                raise TypeError
            a = a.astype(float)
        elif kind not in "fiu":
            raise TypeError
        elif kind == "f" and a.dtype.itemsize > 8:  # long double: a finite value may be past float64's range
            with np.errstate(over="ignore"):
                b = a.astype(float)
            if not np.array_equal(np.isfinite(a), np.isfinite(b)):
                raise ValidationError(name, value, f"{_what(name, shape_text)}, within float64's range "
                                                   f"(magnitude at most {np.finfo(float).max:.4g})")
            return b
        return a.astype(float, copy=False)
    except (TypeError, ValueError, OverflowError) as exc:
        if isinstance(exc, ValidationError):
            raise
        raise ValidationError(name, value, _what(name, shape_text)) from None


def finite_array(name: str, value, shape: tuple[int, ...] = (6,)) -> np.ndarray:
    """``value`` as a finite float64 array of exactly ``shape``, or a ValidationError naming it."""
    shape_text = str(shape)
    a = real_array(name, value, shape_text)
    if a.shape != shape:
        raise ValidationError(name, value, f"{_what(name, shape_text)}, got shape {a.shape}")
    if not np.isfinite(a).all():
        raise ValidationError(name, value, f"{_what(name, shape_text)}, finite (no NaN or inf)")
    return a


def pose_array(name: str, value) -> np.ndarray:
    """A pose ``value`` as six finite float64 numbers whose position is within :data:`POSITION_LIMIT`.

    Parameters
    ----------
    name : str
        The argument's name, for the message (``"q"``).
    value : array_like, shape (6,) [m, rad]

    Returns
    -------
    ndarray, shape (6,), float64

    Raises
    ------
    ValidationError
        If ``value`` is not six finite real numbers, or ``|X|``, ``|Y|`` or ``|Z|`` exceeds
        :data:`POSITION_LIMIT`.
    """
    q = finite_array(name, value)
    if not np.abs(q[:3]).max() <= POSITION_LIMIT:
        raise position_error(name, value)
    return q


def position_error(name: str, value) -> ValidationError:
    """The error for a pose (or a batch of poses) whose position is past :data:`POSITION_LIMIT`."""
    return ValidationError(name, value, f"{_what(name, '(6,)')}, positions X, Y, Z of magnitude at most "
                                        f"{POSITION_LIMIT:g} m (beyond, the squared leg lengths overflow float64)")


def overflow_error(what: str, arguments, state: int | None = None) -> ValidationError:
    """The error for finite arguments whose result ``what`` overflowed float64.

    It names the argument of largest magnitude, the one to make smaller.

    Parameters
    ----------
    what : str
        The result, in words (``"M(q)"``, ``"h = C(q, q') q'"``).
    arguments : sequence of (str, array_like, ndarray)
        Each argument's name, the value the caller gave and its float64 array.
    state : int, optional
        For a batch: the first state whose result is not finite.
    """
    def size(x: np.ndarray) -> float:
        x = x if state is None else x[state]
        return float(np.abs(x).max()) if x.size else 0.0

    name, raw, array = max(arguments, key=lambda arg: size(arg[2]))
    where = "" if state is None else f" at state {state}"
    meaning = MEANING.get(name, "values")
    return ValidationError(name, raw, f"{what} overflowed float64{where} (the result is not finite); "
                                      f"needs {meaning} small enough that it stays finite")


def finite_result(compute, what: str, *arguments):
    """``compute()``, when every entry of what it returns is finite, else :func:`overflow_error`.

    Float warnings are silenced while it runs: an overflow is reported once, by the error.

    Parameters
    ----------
    compute : callable
        Returns what a public function is about to return: an array, a float, or a tuple of arrays.
    what : str
        The result, in words, for the message.
    *arguments : (str, ndarray)
        Each argument's name and its checked float64 array (also the value shown).
    """
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        result = compute()
    parts = result if isinstance(result, tuple) else (result,)
    if all(np.isfinite(part).all() for part in parts):
        return result
    raise overflow_error(what, [(name, a, a) for name, a in arguments])
