"""The one exception family stewart raises for bad input and numerical failure.

Every message names the field, the value it got and what is allowed, so that a user can fix a
scenario or platform file without reading a traceback.
"""

from __future__ import annotations

__all__ = ["StewartError", "ValidationError", "ForwardKinematicsError", "SingularPoseError", "printable"]


class StewartError(Exception):
    """Base class of every error stewart raises on purpose."""


class ValidationError(StewartError, ValueError):
    """An input value is outside what the model allows.

    Parameters
    ----------
    field : str
        Dotted name of the offending field, e.g. ``"top.inertia"`` or ``"lower_leg.mass"``.
    value : object
        The value that was refused.
    allowed : str
        What would have been accepted, in words.
    source : str, optional
        The file the value came from, when there is one.
    """

    def __init__(self, field: str, value: object, allowed: str, source: str | None = None):
        self.field = field
        self.value = value
        self.allowed = allowed
        self.source = source
        # field and source may quote the user's keys and paths: one line, bounded length
        where = f"{printable(source, 400)}: " if source else ""
        super().__init__(f"{where}{printable(field, 200)} = {_short(value)}: {printable(allowed, 2000)}")


class ForwardKinematicsError(StewartError):
    """The forward-kinematics solve did not reach the requested residual."""

    def __init__(self, message: str, q: object = None, residual: float = float("nan"), iterations: int = 0):
        self.q = q
        self.residual = residual
        self.iterations = iterations
        super().__init__(message)


class SingularPoseError(StewartError):
    """The Jacobian is singular (or numerically so) where an inverse was required."""


def _short(value: object, limit: int = 120) -> str:
    if isinstance(value, (str, bytes)) and len(value) > limit:
        value = value[:limit]  # repr of a megabyte string costs a megabyte: cut it first
    try:
        text = repr(value.tolist() if hasattr(value, "tolist") else value)
    except (RecursionError, ValueError):  # a deeply nested value; an int past CPython's digit limit
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def printable(text: object, limit: int) -> str:
    """``text`` on one line (control characters escaped), cut to ``limit`` characters."""
    text = str(text)
    if len(text) > limit:
        text = text[: limit - 3] + "..."
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)
