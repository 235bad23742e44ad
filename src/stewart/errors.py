"""The one exception family stewart raises for bad input and numerical failure.

Every message names the field, the value it got and what is allowed, so that a user can fix a
scenario or platform file without reading a traceback.
"""

from __future__ import annotations

__all__ = ["StewartError", "ValidationError", "ForwardKinematicsError", "SingularPoseError"]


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
        where = f"{source}: " if source else ""
        super().__init__(f"{where}{field} = {_short(value)}: {allowed}")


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
    text = repr(value)
    if hasattr(value, "tolist"):
        text = repr(value.tolist())
    return text if len(text) <= limit else text[: limit - 3] + "..."
