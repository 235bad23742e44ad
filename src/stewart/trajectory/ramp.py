"""The smooth start of a reference: a quintic smoothstep from 0 to 1."""

from __future__ import annotations

import numpy as np

__all__ = ["smooth_ramp"]


def smooth_ramp(t, ramp: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """s(t) = 10 x^3 - 15 x^4 + 6 x^5 with x = clip(t / ramp, 0, 1), and its first two derivatives.

    The quintic is the lowest-degree polynomial with s = s' = s'' = 0 at x = 0 and s = 1,
    s' = s'' = 0 at x = 1, so the ramp (0 before t = 0, 1 after t = ramp) is twice continuously
    differentiable everywhere; its third derivative jumps at both ends.

    Parameters
    ----------
    t : array_like, shape (n,) [s]
    ramp : float [s]
        Rise time, > 0.

    Returns
    -------
    s, s_dot, s_ddot : ndarray, each shape (n,)
        s [-], s' [1/s], s'' [1/s^2]. At t = 0 all three are exactly 0.0; at t >= ramp they are
        exactly 1.0, 0.0, 0.0.
    """
    x = np.clip(np.asarray(t, dtype=np.float64) / ramp, 0.0, 1.0)
    u = 1.0 - x
    s = x**3 * (10.0 - 15.0 * x + 6.0 * x**2)
    s_dot = 30.0 * x**2 * u**2 / ramp
    with np.errstate(over="ignore"):  # a ramp past 1e154 s: ramp**2 is inf, and s'' 0, its limit
        s_ddot = 60.0 * x * u * (1.0 - 2.0 * x) / np.float64(ramp) ** 2
    return s, s_dot, s_ddot
