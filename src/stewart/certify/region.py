"""Proven facts about a region R of poses that the certified envelope needs besides M's eigenvalues:
``|J|`` (for the disturbance), the norms of ``dM/dq_j`` (for a gain-dependent bound of xi_chi) and
the leg lengths against the stroke. Each is enclosed leaf by leaf on a uniform grid of sub-boxes
with the model's own functions on ``arb`` balls (:mod:`.arb`)."""

from __future__ import annotations

import itertools

import numpy as np
from flint import arb, arb_mat

from ..kinematics.legs import _jacobian, leg_geometry
from ..platform import Platform
from .arb import box_balls, lower_bound, upper_abs, upper_bound
from .inertia import mass_enclosure, spectral_radius_bound, symmetric_ball_spectrum

__all__ = ["grid_leaves", "jacobian_abs_bound", "mass_partial_norms", "legs_within_stroke", "leg_length_bounds", "stroke_text",
           "disturbance_speed"]

#: Sub-boxes per axis of the grid (2^6 = 64 leaves).
GRID_PER_AXIS = 2


def grid_leaves(lower, upper, per_axis: int = GRID_PER_AXIS):
    """The ``per_axis^k`` sub-boxes (lo, hi) of a uniform grid on the box (k = axes of non-zero width)."""
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    cuts = [np.linspace(a, b, per_axis + 1) if b > a else np.array([a, a]) for a, b in zip(lower, upper)]
    for idx in itertools.product(*[range(len(c) - 1) for c in cuts]):
        yield (np.array([c[i] for c, i in zip(cuts, idx)]), np.array([c[i + 1] for c, i in zip(cuts, idx)]))


def jacobian_abs_bound(platform: Platform, lower, upper, per_axis: int = GRID_PER_AXIS) -> np.ndarray:
    """Floats (6, 6) >= ``|J(q)|`` entrywise for every q of the box (J = dL/dq) [m/m, m/rad]."""
    out = np.zeros((6, 6))
    for lo, hi in grid_leaves(lower, upper, per_axis):
        out = np.maximum(out, upper_abs(_jacobian(platform, box_balls(lo, hi))))
    return out


def mass_partial_norms(platform: Platform, lower, upper, per_axis: int = GRID_PER_AXIS) -> np.ndarray:
    """Floats (6,) >= ``||dM/dq_j||_2`` over the box, per j (``inf`` if a leaf's enclosure is unbounded).

    ``dM/dq_j`` is symmetric, so its 2-norm is its spectral radius, at most that of its entrywise
    magnitude, at most the largest row sum of an entrywise upper bound (Perron-Frobenius)."""
    out = np.zeros(6)
    for lo, hi in grid_leaves(lower, upper, per_axis):
        D = mass_enclosure(platform, lo, hi)[2]
        for j in range(6):
            A = upper_abs(D[j])
            out[j] = max(out[j], float(np.nextafter(A.sum(axis=1).max(), np.inf)) if np.all(np.isfinite(A)) else np.inf)
    return out


def legs_within_stroke(platform: Platform, lower, upper, per_axis: int = GRID_PER_AXIS,
                       stroke: tuple[float, float] | None = None) -> tuple[bool, str]:
    """Is every leg length inside the stroke for every pose of the box? ``(proven, text)``.

    ``stroke`` is the pair of end-stops [L_min, L_max] [m] the run enforces (a scenario's
    ``[actuator] stroke``); None: the platform's own. ``False`` means *not proven*: the enclosure
    of some leaf reaches past an end (it may be a pose that does, or only the enclosure's
    overestimate)."""
    stroke = platform.stroke if stroke is None else stroke
    if stroke is None:
        return True, "the platform has no stroke limits"
    lo_all, hi_all = leg_length_bounds(platform, lower, upper, per_axis)
    return stroke_text(lo_all, hi_all, stroke)


def stroke_text(lo_all: float, hi_all: float, stroke: tuple[float, float]) -> tuple[bool, str]:
    """``(proven, text)`` of leg lengths enclosed in [lo_all, hi_all] [m] against the stroke [L_min, L_max]."""
    L_min, L_max = stroke
    ok = bool(L_min <= lo_all and hi_all <= L_max)
    text = (f"leg lengths proven within [{lo_all:.6g}, {hi_all:.6g}] m, inside the stroke [{L_min:.6g}, {L_max:.6g}] m"
            if ok else f"leg lengths enclosed in [{lo_all:.6g}, {hi_all:.6g}] m, not proven inside the stroke "
            f"[{L_min:.6g}, {L_max:.6g}] m")
    return ok, text


def leg_length_bounds(platform: Platform, lower, upper, per_axis: int = GRID_PER_AXIS) -> tuple[float, float]:
    """Floats ``(lo, hi)`` [m] with every leg length in [lo, hi] for every pose of the box (outward rounded)."""
    lo_all, hi_all = np.inf, -np.inf
    for lo, hi in grid_leaves(lower, upper, per_axis):
        # mean-value form: L(q) = L(c) + J(xi) (q - c), J = dL/dq enclosed over the leaf; the
        # direct evaluation on balls loses much more to the rotation's wrapping
        c, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        J = _jacobian(platform, box_balls(lo, hi))
        L_c = leg_geometry(platform, box_balls(c, c)).L
        L = np.array([L_c[i] + sum((J[i, k] * arb(0, float(np.nextafter(half[k], np.inf))) for k in range(6)), arb(0))
                      for i in range(6)], dtype=object)
        lo_all = min(lo_all, float(lower_bound(L).min()))
        hi_all = max(hi_all, float(upper_bound(L).max()))
    return lo_all, hi_all


def _inverse_form_upper(M_box: np.ndarray, M_centre: np.ndarray, f: list) -> float:
    """A float ``>= f^T M^-1 f`` for every M of the ball matrix ``M_box`` and f of the balls ``f``
    (``inf`` when it cannot be shown), preconditioned at the centre ``Mc`` (balls ``M_centre``).

    With ``||M - Mc||_2 <= delta < lambda_min(Mc)``: ``M >= Mc - delta I >= (1 - delta / lambda_min(Mc)) Mc``
    (Loewner order), so ``M^-1 <= Mc^-1 / (1 - delta / lambda_min(Mc))`` and
    ``f^T M^-1 f <= f^T Mc^-1 f / (1 - delta / lambda_min(Mc))``. delta bounds the spectral radius of
    the entrywise magnitude of ``M_box - M_centre`` (Perron-Frobenius)."""
    n = len(f)
    diff = upper_abs(np.array([[M_box[i, j] - M_centre[i, j] for j in range(n)] for i in range(n)], dtype=object))
    if not np.all(np.isfinite(diff)):
        return np.inf
    delta = spectral_radius_bound(np.maximum(diff, diff.T))
    lam = symmetric_ball_spectrum(M_centre)[0]
    if not lam > delta:
        return np.inf
    try:
        Minv = arb_mat([[M_centre[i, j] for j in range(n)] for i in range(n)]).inv()
    except ZeroDivisionError:
        return np.inf
    form = sum((f[i] * Minv[i, j] * f[j] for i in range(n) for j in range(n)), arb(0))
    value = form / (1 - arb(float(delta)) / arb(float(lam)))
    return float(upper_bound([value])[0])


def _leaf_form_upper(model: Platform, plant: Platform, lo, hi, d: list, m_low: float) -> tuple[float, float]:
    """``(bound, value at the centre)`` of ``f^T M^-1 f`` over a leaf, ``f = J^T d``."""
    J = _jacobian(model, box_balls(lo, hi))
    f = [sum((J[i, j] * d[i] for i in range(6)), arb(0)) for j in range(6)]
    M_box, M_centre = mass_enclosure(plant, lo, hi)[:2]
    low = max(symmetric_ball_spectrum(M_box)[0], m_low)
    by_norm = float(upper_bound([sum((x ** 2 for x in f), arb(0)) / arb(float(low))])[0]) if low > 0 else np.inf
    c = 0.5 * (lo + hi)
    fc = _jacobian(model, c).T @ np.array([float(x) for x in d])
    Mc = np.array([[float(x.mid()) for x in row] for row in M_centre])
    return min(_inverse_form_upper(M_box, M_centre, f), by_norm), float(fc @ np.linalg.solve(Mc, fc))


def disturbance_speed(model: Platform, plant: Platform, lower, upper, force, m_low: float,
                      max_leaves: int = 32, rel_gap: float = 0.25) -> float:
    """A float ``>= sqrt(f^T M^-1 f)`` for every pose of the box, with ``f = J^T d`` the task-space
    force of the leg force ``d`` (6,) [N] [sqrt(J)/s].

    Per leaf: f is enclosed from the ball J of the model, and ``f^T M^-1 f`` by the plant's M
    preconditioned at the leaf's centre (:func:`_inverse_form_upper`), or else by ``||f||^2`` over
    the leaf's proven smallest eigenvalue (at least ``m_low``). The worst leaf is bisected across
    its widest axis until its bound is within ``rel_gap`` of the largest centre value, or
    ``max_leaves`` leaves exist; the bound holds at any budget."""
    d = [arb(float(x)) for x in np.asarray(force, dtype=float)]
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    leaves = [(lower, upper, *_leaf_form_upper(model, plant, lower, upper, d, m_low))]
    while True:
        k = max(range(len(leaves)), key=lambda i: leaves[i][2])
        lo, hi, bound, _ = leaves[k]
        best = max(leaf[3] for leaf in leaves)
        if bound <= (1 + rel_gap) ** 2 * best or len(leaves) >= max_leaves or not np.any(hi > lo):
            break
        axis = int(np.argmax(hi - lo))
        mid = 0.5 * (lo[axis] + hi[axis])
        left_hi, right_lo = hi.copy(), lo.copy()
        left_hi[axis], right_lo[axis] = mid, mid
        leaves[k] = (lo, left_hi, *_leaf_form_upper(model, plant, lo, left_hi, d, m_low))
        leaves.append((right_lo, hi, *_leaf_form_upper(model, plant, right_lo, hi, d, m_low)))
    worst = max(leaf[2] for leaf in leaves)
    return float(np.nextafter(np.sqrt(max(worst, 0.0)), np.inf)) if np.isfinite(worst) else np.inf
