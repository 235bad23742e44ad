"""Small vector helpers for the NumPy model, where it is evaluated one pose at a time."""

from __future__ import annotations

import numpy as np

__all__ = ["cross"]


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` over the last axis (length 3), broadcasting the others, shape broadcast(a, b).

    The same products and differences as :func:`numpy.cross`, so the same bits, for any dtype the
    model is evaluated in (float, complex for the complex-step derivatives, objects for the dual
    numbers of :mod:`stewart.certify`). What it leaves out is numpy's axis handling, which costs
    about 20 us a call: most of a cross product of six vectors, and three of them a period in a
    Python controller.
    """
    a, b = np.asarray(a), np.asarray(b)
    out = np.empty(np.broadcast_shapes(a.shape, b.shape), dtype=np.result_type(a, b))
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out
