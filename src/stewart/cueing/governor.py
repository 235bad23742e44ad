"""The governor: where a cued motion would leave the platform's limits, the smallest scaling towards home that
brings it back.

The governed pose is ``q_g(t) = kappa(t) q(t)`` (q: the pose from home, as cued), with one scale kappa(t) in
[0, 1] for all six axes, so the motion keeps its direction and every cue keeps its sign and timing; where nothing
is left, kappa = 1 and the cue is untouched. It is found in three steps:

1. **The largest scale of each pose.** ``kappa_max(t_k)``: the largest kappa such that every pose ``s q(t_k)``,
   s in [0, kappa], keeps its legs within the stroke shrunk by ``stroke_margin`` at each end (home is inside it):
   a scan of 33 scales, then bisection (40 halvings) between the last inside and the first outside.
2. **Smooth, and never above.** kappa(t) is the running minimum of kappa_max over ``width`` either side, smoothed by
   a Hann window of the same half-width. Each smoothed value is an average of minima over windows that all contain
   t, so ``kappa(t) <= kappa_max(t)`` everywhere, and kappa is continuously differentiable with a bounded second
   derivative (its rate is about 1 / width): the governed motion's rates and accelerations stay bounded.
3. **Check, and tighten.** The governed table is checked (:func:`stewart.cueing.check.check_motion`: stroke, leg
   speed, singularity margin, force of exact tracking). Where a limit is still left, kappa_max is lowered by 15 %
   within ``width`` of each sample that leaves it, and steps 2 and 3 run again, up to ``max_rounds`` times.

The cut is reported per axis (the largest and the RMS displacement removed, ``(1 - kappa) |q_j|``) and over time
(kappa(t) in the signals table).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Governed", "govern", "pose_scale_limit", "smooth_below", "SCAN", "BISECTIONS", "TIGHTEN"]

#: Scales scanned, bisections after the scan, and the factor a round of step 3 applies.
SCAN, BISECTIONS, TIGHTEN = 33, 40, 0.85


@dataclass(frozen=True, eq=False)
class Governed:
    """The governor's result: ``kappa`` (n,) at the log's times, the governed pose ``q`` (n, 6), its table and
    check, the rounds it took, and whether the last check is inside every limit."""

    kappa: np.ndarray = field(repr=False)
    q: np.ndarray = field(repr=False)
    table: object
    check: object
    rounds: int
    feasible: bool


def _legs_inside(platform, Q: np.ndarray, lo: float, hi: float) -> np.ndarray:
    from .._jit.packed_model import pack
    from .._jit.sampling import legs_along

    L, L_dot = np.empty_like(Q), np.empty_like(Q)
    legs_along(pack(platform), np.ascontiguousarray(Q), np.zeros_like(Q), L, L_dot)
    return np.all((L >= lo) & (L <= hi), axis=1)


def pose_scale_limit(platform, q: np.ndarray, stroke_margin: float) -> np.ndarray:
    """Step 1 of the module: ``kappa_max`` (n,) for the poses ``q`` (n, 6) from home. 1 where the whole segment from
    home is inside the shrunk stroke; 1 everywhere for a platform without a stroke."""
    n = q.shape[0]
    if platform.stroke is None:
        return np.ones(n)
    lo, hi = platform.stroke[0] + stroke_margin, platform.stroke[1] - stroke_margin
    scales = np.linspace(0.0, 1.0, SCAN)
    inside = np.stack([_legs_inside(platform, s * q, lo, hi) for s in scales], axis=1)  # (n, SCAN)
    first_out = np.where(inside.all(axis=1), SCAN, np.argmin(inside, axis=1))
    good = scales[np.maximum(first_out - 1, 0)]
    kappa = np.where(first_out == SCAN, 1.0, good)
    todo = first_out < SCAN
    low, high = good[todo], scales[np.minimum(first_out[todo], SCAN - 1)]
    for _ in range(BISECTIONS):
        mid = 0.5 * (low + high)
        ok = _legs_inside(platform, mid[:, None] * q[todo], lo, hi)
        low, high = np.where(ok, mid, low), np.where(ok, high, mid)
    kappa[todo] = low
    return kappa


def smooth_below(kappa_max: np.ndarray, half_width: int) -> np.ndarray:
    """Step 2 of the module: the running minimum over ``half_width`` samples either side, smoothed by a Hann window
    of that half-width; never above ``kappa_max``."""
    from scipy.ndimage import minimum_filter1d
    from scipy.signal.windows import hann

    if half_width < 1:
        return np.array(kappa_max, dtype=float)
    low = minimum_filter1d(kappa_max, size=2 * half_width + 1, mode="nearest")
    kernel = hann(2 * half_width + 3)[1:-1]  # 2 half_width + 1 positive weights
    kernel /= kernel.sum()
    padded = np.pad(low, half_width, mode="edge")
    smooth = np.convolve(padded, kernel, mode="valid")
    return np.minimum(smooth, kappa_max)  # equal to smooth up to rounding (the module's argument)


def govern(platform, t: np.ndarray, q: np.ndarray, eye_point, governor, max_cond: float) -> Governed:
    """The governed motion of the cued poses ``q`` (n, 6) at the log's times ``t`` (module docstring).

    Parameters
    ----------
    governor : stewart.cueing.params.Governor
        ``width`` [s], ``stroke_margin`` [m], ``max_rounds``.
    """
    from ..trajectory.table import Table
    from .check import check_motion

    step = float(t[1] - t[0])
    half = int(round(governor.width / step))
    kappa_max = pose_scale_limit(platform, q, governor.stroke_margin)
    rounds = 0
    while True:
        kappa = smooth_below(kappa_max, half) if (kappa_max < 1).any() else np.ones_like(kappa_max)
        qg = kappa[:, None] * q
        table = Table("governed cue", t, qg)
        check = check_motion(platform, table, eye_point, max_cond, governor.stroke_margin)
        bad = _violating(check, platform, max_cond, governor.stroke_margin)
        if not bad.any() or rounds >= governor.max_rounds:
            break
        rounds += 1
        near = np.zeros(len(t), dtype=bool)
        for tb in check.t[bad]:
            near |= np.abs(t - tb) <= governor.width
        kappa_max = np.where(near, kappa_max * TIGHTEN, kappa_max)
    for a in (kappa, qg):
        a.setflags(write=False)
    return Governed(kappa, qg, table, check, rounds, not bad.any())


def _violating(check, platform, max_cond: float, stroke_margin: float) -> np.ndarray:
    """The check's samples (its times) that leave any limit (the stroke less ``stroke_margin`` at each end)."""
    bad = ~(check.cond <= max_cond) | ~(np.abs(check.tau).max(axis=1) <= platform.force_limit)
    if platform.stroke is not None:
        lo, hi = platform.stroke[0] + stroke_margin, platform.stroke[1] - stroke_margin
        bad |= ((check.L < lo) | (check.L > hi)).any(axis=1)
    if platform.leg_speed_limit is not None:
        bad |= np.abs(check.L_dot).max(axis=1) > platform.leg_speed_limit
    return bad
