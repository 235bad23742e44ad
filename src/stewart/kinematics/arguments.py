"""The checks at the public entry points of the model: real, finite arrays of the right shape.

The kinematics and dynamics are written to accept complex poses, because the dynamics takes
complex-step derivatives of M(q) internally. A caller of the public functions who passes complex
numbers, NaN or inf would otherwise get the imaginary part silently dropped or NaN back, so the
public functions (``stewart.leg_lengths``, ``jacobian``, ``mass_matrix``, ..., and
:mod:`stewart.fast`) refuse them with a :class:`~stewart.errors.ValidationError` naming the
argument. Internal callers use the unchecked functions.
"""

from __future__ import annotations

import numpy as np

from ..errors import ValidationError

__all__ = ["real_array", "finite_array"]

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
        if kind == "O":
            a = a.astype(float)  # Python numbers in an object array; complex or str raise here
        elif kind not in "fiu":
            raise TypeError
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
