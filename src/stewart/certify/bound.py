"""Force bounds proven over a box of poses, by branch and bound on the leaves of :mod:`.enclose`.

The row-wise bound of :mod:`stewart.analysis.bounds`, leg by leg,

    rowwise_i(q) = sum_j |(J^-T)_ij| w_j(q),   w_j = sum_k |Y_jk| phi_max_k + LP1_j + LP2_j + LD_j,

and (39) are increasing in ``|J^-T|`` and ``|Y|``, so on every leaf they are bounded by the same
formulas evaluated on the leaf's upper bounds of ``|J^-T|`` and ``|Y|``. The maximum over the
leaves bounds the maximum over the box. Those float formulas are evaluated in ordinary
(vectorised) floating point and then inflated by :data:`ROUNDING_FACTOR`, which covers their
rounding (see :func:`_round_up`): the certificate for a new gain set costs a few NumPy operations.

The peak form of :mod:`stewart.analysis.bounds` keeps the signs of the gravity and feedforward
terms. On a leaf where ``A = J^-T Y`` lies in ``[A_lower, A_upper]`` and ``J^-T`` in
``[JinvT_lower, JinvT_upper]`` (entrywise, :mod:`.enclose`), and the feedforward wrench in
``[ff_lower, ff_upper]`` (given by the caller; none without a feedforward),

    |tau_i| <= max |[G_i] + [F_i]| + sum_j |(J^-T)_ij| (LP1_j + LP2_j + LD_j),
    [G_i] = sum_k [A_lower_ik, A_upper_ik] [phi_min_k, phi_max_k],
    [F_i] = sum_j [JinvT_lower_ij, JinvT_upper_ij] [ff_lower_j, ff_upper_j],

in interval arithmetic: ``(A phi_hat + J^-T ff)_i`` is a sum of products of one entry of A or
J^-T and one of phi_hat or ff, each factor in its interval, so the sum lies in the sum of the
interval products (the interval product of two intervals is exactly the range of the product of
two numbers in them; with ``phi_min > 0``, ``[a, b] [phi_min_k, phi_max_k]`` is
``[a+ phi_min_k + a- phi_max_k, b+ phi_max_k + b- phi_min_k]`` with ``x+ = max(x, 0)``,
``x- = min(x, 0)``). The leaf's bound is the smaller of this one and the row-wise one (both hold).

Rounding (:func:`_peak_uppers`): the ends of ``[G_i] + [F_i]`` are sums of n <= 12 signed products,
evaluated in floats. A computed sum of n products differs from the exact one by at most
``gamma_n`` times the sum of the products' magnitudes (Higham, 3.1: signed terms as well), and
``gamma_12 < 7 eps``; the magnitudes are bounded by ``size_i = sum_k max(|A_lower_ik|, |A_upper_ik|)
phi_max_k (+ the same for J^-T and ff)``, so ``max(hi_i, -lo_i, 0) + 32 eps size_i`` bounds the
exact ``max |[G_i] + [F_i]|`` with room. The sum with the saturated terms' row sums is a sum of
non-negative terms, inflated by :data:`ROUNDING_FACTOR` as above.
"""

from __future__ import annotations

import heapq
import time
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from ..analysis.bounds import box_corners, peak_force, peak_force_along, peak_from, refine_max
from ..control.gains import BoundedGains
from ..errors import ValidationError
from ..platform import Platform
from .arb import check_box
from .enclose import (
    _PER_LEAF,
    MIN_SCALED_WIDTH,
    BoxEnclosure,
    LeafBounds,
    axis_scale,
    enclosure_from_leaves,
    leaf_bounds,
    scaled_width,
    split_leaf,
)

__all__ = ["Certificate", "enclose_box", "certify_gains", "force_bound", "ROUNDING_FACTOR"]

_EPS = np.finfo(float).eps
#: Each bound is a sum of at most 6 non-negative products whose factors are themselves sums of at
#: most 7 non-negative terms (w_j: 3 products, the three L's and the feedforward's magnitude). With unit roundoff
#: u = eps/2, a computed sum of n non-negative products is >= (1 - gamma_n) times the exact one,
#: gamma_n = n u / (1 - n u) (Higham, *Accuracy and Stability of Numerical Algorithms*, 3.1), in
#: any order and with or without FMA. Two nested levels and the few extra products and maxima of
#: (39) lose less than 16 u = 8 eps; the factor 1 + 16 eps covers that with room, and the product
#: by the factor is rounded up by one more ulp (np.nextafter).
ROUNDING_FACTOR = 1.0 + 16.0 * _EPS
#: Covers underflow of tiny products (absolute error <= 2^-1074 per product) [N].
_UNDERFLOW_PAD = 1e-300


def _round_up(x: np.ndarray) -> np.ndarray:
    """A computed non-negative sum of products, inflated to an upper bound of the exact one."""
    return np.nextafter(np.asarray(x) * ROUNDING_FACTOR + _UNDERFLOW_PAD, np.inf)


@dataclass(frozen=True)
class Certificate:
    """A proven force bound over a box of poses.

    Attributes
    ----------
    upper : ndarray, shape (6,) [N]
        Proven ``>=`` every ``|tau_i|`` the law (17) can command at a pose of the box, per leg: the
        maximum over the leaves of the smaller of the peak and the row-wise bound (module
        docstring); ``inf`` if a leaf could not be proven free of singular poses.
    upper39 : float [N]
        Proven ``>=`` the maximum of (39) over the box (the paper's formula: with a feedforward box
        it bounds the force without the feedforward only).
    lower : ndarray, shape (6,) [N]
        The peak form (:func:`stewart.analysis.bounds.peak_force`) at ``witness`` (floats): the
        largest ``|tau_i|`` the law can command there, so the true maximum over the box lies in
        ``[max(lower), max(upper)]``.
    witness : ndarray, shape (6,) [m, rad]
        The pose with the largest peak force found (over all legs).
    gap : float
        ``max(upper) / max(lower)``, >= 1.
    leaves : int
        Number of leaves the box was cut into.
    seconds : float
        Wall time of the certificate [s] (of the enclosure and the search, for :func:`force_bound`;
        of the gain step alone, for :func:`certify_gains`).
    singular_leaf : tuple of two ndarrays (6,), or None
        ``(lower, upper)`` of the smallest leaf not proven free of singular poses.
    upper_rowwise : ndarray, shape (6,) [N]
        Proven ``>=`` the maximum over the box of the row-wise bound alone, per leg, with the
        feedforward box's magnitude added to each ``w_j`` when there is one (reported beside
        ``upper``; the search is not steered by it).
    """

    upper: np.ndarray
    upper39: float
    lower: np.ndarray
    witness: np.ndarray
    gap: float
    leaves: int
    seconds: float
    singular_leaf: tuple[np.ndarray, np.ndarray] | None
    upper_rowwise: np.ndarray


def _check_gains(gains) -> BoundedGains:
    if not isinstance(gains, BoundedGains):
        raise ValidationError("gains", type(gains).__name__, "a stewart.BoundedGains")
    return gains


def _check_positive(name: str, value) -> float:
    """A finite float > 0 (booleans and strings refused)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not (np.isfinite(value) and value > 0):
        raise ValidationError(name, value, "a finite number > 0")
    return float(value)


def _check_count(name: str, value, minimum: int) -> int:
    """An integer >= minimum (booleans, floats and strings refused)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValidationError(name, value, f"an integer >= {minimum}")
    return int(value)


#: Covers the rounding of the signed sums of the peak bound, relative to the sum of their terms'
#: magnitudes (at most 12 terms: gamma_12 < 7 eps; module docstring).
_SIGNED_SUM_PAD = 32.0 * _EPS


def _peak_uppers(enc, gains: BoundedGains, feedforward: np.ndarray | None) -> np.ndarray:
    """The rounded-up peak bound (n, 6) per leaf (module docstring): ``max |[G_i] + [F_i]|`` plus
    the saturated terms' row sums, from the stacked enclosures of ``enc``."""
    A_lo, A_hi = enc.A_lower, enc.A_upper
    phi_min, phi_max = gains.phi_min, gains.phi_max  # phi_min > 0 (BoundedGains checks it)
    with np.errstate(invalid="ignore"):  # inf * 0 on an irregular leaf: NaN, made inf below
        # each entry at its own vertex of the box of phi_hat: the positive part times phi_max
        hi = np.maximum(A_hi, 0.0) @ phi_max + np.minimum(A_hi, 0.0) @ phi_min
        lo = np.maximum(A_lo, 0.0) @ phi_min + np.minimum(A_lo, 0.0) @ phi_max
        size = np.maximum(-A_lo, A_hi) @ phi_max  # >= the sum of the terms' magnitudes
        if feedforward is not None:
            ff = np.broadcast_to(feedforward, (A_lo.shape[0], 2, 6))
            J_lo, J_hi, f_lo, f_hi = enc.JinvT_lower, enc.JinvT_upper, ff[:, None, 0, :], ff[:, None, 1, :]
            ends = (J_lo * f_lo, J_lo * f_hi, J_hi * f_lo, J_hi * f_hi)
            hi = hi + np.maximum.reduce(ends).sum(axis=2)
            lo = lo + np.minimum.reduce(ends).sum(axis=2)
            size = size + (np.maximum(-J_lo, J_hi) * np.maximum(-f_lo, f_hi)).sum(axis=2)
        saturated = enc.JinvT_abs @ (gains.LP1 + gains.LP2 + gains.LD)  # a sum of non-negative products
        peak = np.maximum(np.maximum(hi, -lo), 0.0) + _SIGNED_SUM_PAD * size + saturated
    return _round_up(np.where(np.isnan(peak), np.inf, peak))


def _leaf_uppers(enc, gains: BoundedGains, feedforward: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rounded-up bounds per leaf from the stacked enclosures of ``enc`` (n leaves: a
    :class:`BoxEnclosure` or the same fields of one leaf with a leading axis of 1): the peak
    bound (n, 6), the row-wise bound (n, 6) and (39) (n,) (module docstring). ``feedforward``:
    the ff box, shape (2, 6) for every leaf or (n, 2, 6) [N, N m]; the row-wise bound adds its
    magnitude ``max(|ff_lower_j|, |ff_upper_j|)`` to ``w_j``, (39) (the paper's formula) leaves it out."""
    L = gains.LP1 + gains.LP2 + gains.LD  # (6,)
    w = enc.Y_abs @ gains.phi_max + L  # (n, 6)
    if feedforward is not None:  # the row-wise form bounds the feedforward wrench by its magnitude
        w = w + np.maximum(-feedforward[..., 0, :], feedforward[..., 1, :])
    with np.errstate(invalid="ignore"):  # inf * 0 on an irregular leaf: inf there anyway
        row = np.einsum("nij,nj->ni", enc.JinvT_abs, w)
        row = np.where(np.isnan(row), np.inf, row)
        L_max = float(np.max(L))
        b39 = enc.JinvT_abs.sum(axis=2).max(axis=1) * (enc.Y_abs.sum(axis=2).max(axis=1)
                                                       * float(np.max(np.abs(gains.phi_max))) + L_max)
        b39 = np.where(np.isnan(b39), np.inf, b39)
    return _peak_uppers(enc, gains, feedforward), _round_up(row), _round_up(b39)


def _centre_peak(enc, gains: BoundedGains, feedforward: np.ndarray | None = None) -> np.ndarray:
    """Float peak form (n, 6) at the leaves' centres, from their J^-T and A there (a value, not a bound)."""
    return peak_from(enc.centre_JinvT, enc.centre_A, gains, feedforward)


def _check_feedforward(feedforward, n_leaves: int | None = None) -> np.ndarray | None:
    """None, or a box of the feedforward wrench: shape (2, 6) [lower; upper], or (n_leaves, 2, 6)
    one per leaf when ``n_leaves`` is given; finite, lower <= upper [N, N m]."""
    if feedforward is None:
        return None
    shapes = "(2, 6)" + (f" or ({n_leaves}, 2, 6), one per leaf" if n_leaves is not None else "")
    try:
        ff = np.array(feedforward, dtype=float)
    except (TypeError, ValueError):
        raise ValidationError("feedforward", feedforward, f"an array of shape {shapes} [lower; upper] [N, N m]") from None
    if ff.shape != (2, 6) and (n_leaves is None or ff.shape != (n_leaves, 2, 6)):
        raise ValidationError("feedforward", f"an array of shape {ff.shape}", f"an array of shape {shapes} [N, N m]")
    if not np.all(np.isfinite(ff)):
        raise ValidationError("feedforward", ff.tolist(), "finite numbers [N, N m]")
    if np.any(ff[..., 0, :] > ff[..., 1, :]):
        raise ValidationError("feedforward", ff.tolist(), "lower <= upper on every axis ([lower; upper])")
    ff.setflags(write=False)
    return ff


def certify_gains(enclosure: BoxEnclosure, gains: BoundedGains, feedforward=None, mask=None) -> Certificate:
    """The certificate of ``gains`` on an enclosed box, in milliseconds (vectorised over leaves).

    ``lower`` and ``witness`` come from the leaves' centres only (no local search): the gap is
    a little looser than :func:`force_bound`'s, ``upper`` is the same proven bound.

    Parameters
    ----------
    enclosure : BoxEnclosure
    gains : BoundedGains
    feedforward : array_like, shape (2, 6) or (n, 2, 6), optional [N, N m]
        A proven box ``[lower; upper]`` of the feedforward wrench the law adds (for example from
        :func:`.enclose.enclose_feedforward`), for every leaf or one per leaf of ``enclosure``;
        none: no feedforward.
    mask : ndarray of bool, shape (n,), optional
        Bound over these leaves only: over a smaller box inside the enclosed one, the leaves that
        meet it (they cover it). Every leaf is evaluated and the maximum taken over the masked
        ones, which is cheaper than copying them out (:meth:`.BoxEnclosure.subset`).

    Raises
    ------
    ValidationError
        If ``enclosure`` is not a :class:`BoxEnclosure`, ``gains`` not a :class:`BoundedGains`,
        ``feedforward`` not such a box, or ``mask`` not n booleans with one true.
    """
    t0 = time.perf_counter()
    if not isinstance(enclosure, BoxEnclosure):
        raise ValidationError("enclosure", type(enclosure).__name__, "a BoxEnclosure (from enclose_box)")
    gains = _check_gains(gains)
    ff = _check_feedforward(feedforward, enclosure.n_leaves)
    if mask is None:
        keep = slice(None)
    else:
        keep = np.asarray(mask)
        if keep.dtype != bool or keep.shape != (enclosure.n_leaves,) or not keep.any():
            raise ValidationError("mask", f"an array of {keep.dtype} of shape {keep.shape}",
                                  f"a boolean array of shape ({enclosure.n_leaves},) with at least one true")
    peak, row, b39 = _leaf_uppers(enclosure, gains, ff)
    centre = _centre_peak(enclosure, gains, ff)
    centre = np.where(np.isfinite(centre), centre, -np.inf)[keep]
    best = int(np.argmax(centre.max(axis=1)))
    return _certificate(np.minimum(peak, row)[keep].max(axis=0), row[keep].max(axis=0), float(b39[keep].max()),
                        centre[best], enclosure.centres[keep][best],
                        enclosure.n_leaves if mask is None else int(np.count_nonzero(keep)), time.perf_counter() - t0,
                        enclosure.singular_leaf)


def _certificate(upper, upper_rowwise, upper39, lower, witness, leaves, seconds, singular) -> Certificate:
    top = float(np.max(lower))
    gap = float(np.max(upper)) / top if 0 < top < np.inf else np.inf  # no finite witness: no gap
    sing = None if singular is None else (np.array(singular[0], float), np.array(singular[1], float))
    return Certificate(np.asarray(upper, float), float(upper39), np.asarray(lower, float),
                       np.asarray(witness, float), gap, int(leaves), float(seconds), sing,
                       np.asarray(upper_rowwise, float))


def _branch_and_bound(platform: Platform, lower: np.ndarray, upper: np.ndarray, score, rel_gap: float,
                      max_leaves: int, best_lower: float,
                      min_width: float) -> tuple[list[LeafBounds], float, np.ndarray | None]:
    """Bisect the leaf with the largest proven score until ``max score <= (1 + rel_gap) best_lower``.

    ``score(leaf) -> (upper, value_at_centre)`` (floats). Leaves not proven regular score ``inf``
    and are split first, deepest first, until narrower than ``min_width``: then the search stops
    (the bound is ``inf`` whatever else is done). Returns the leaves, the best centre value and
    the centre where it was found.
    """
    scale = axis_scale(platform)
    root = leaf_bounds(platform, lower, upper)
    heap, count = [], 0
    best_q = None

    def push(leaf, depth):
        nonlocal count, best_lower, best_q
        up, val = score(leaf)
        if np.isfinite(val) and val > best_lower:
            best_lower, best_q = val, 0.5 * (leaf.lower + leaf.upper)
        # the key: largest bound first; among unproven leaves, the deepest, then the most nearly singular
        heapq.heappush(heap, (-up, -depth, leaf.centre_sigma_min, count, leaf))
        count += 1

    push(root, 0)
    while len(heap) < max_leaves:
        neg_up, neg_depth, _, _, leaf = heap[0]
        up = -neg_up
        if up <= (1.0 + rel_gap) * best_lower:
            break
        if not leaf.regular and scaled_width(leaf, scale) < min_width:
            break  # possibly singular: no refinement can make the bound finite
        heapq.heappop(heap)
        for child in split_leaf(platform, leaf, scale):
            push(child, 1 - neg_depth)
    return [entry[-1] for entry in heap], best_lower, best_q


def enclose_box(platform: Platform, lower, upper, rel_gap: float = 0.05, max_leaves: int = 4096,
                gains: BoundedGains | None = None, min_width: float = MIN_SCALED_WIDTH) -> BoxEnclosure:
    """Bisect the box ``[lower, upper]`` and enclose ``J^-T``, ``Y`` and ``A = J^-T Y`` on every leaf.

    The refinement is steered by the force bound of ``gains`` when given (this is what
    :func:`force_bound` does), otherwise by the row sums of ``|J^-T|`` (the row-wise bound with
    a unit wrench bound on every axis). It stops when that bound's proven maximum is within
    ``1 + rel_gap`` of its largest value at a leaf centre, or at ``max_leaves`` leaves.

    Parameters
    ----------
    platform : Platform
    lower, upper : array_like, shape (6,) [m, rad]
    rel_gap : float, > 0
    max_leaves : int, >= 1
    gains : BoundedGains, optional
    min_width : float, > 0 [m]
        Scaled width below which a leaf not proven regular is reported as possibly singular.

    Returns
    -------
    BoxEnclosure

    Raises
    ------
    ValidationError
        On a bad box, rel_gap, max_leaves, min_width or gains.
    """
    enc, _, _ = _enclose(platform, lower, upper, rel_gap, max_leaves, gains, min_width)
    return enc


def _one_leaf(leaf: LeafBounds) -> SimpleNamespace:
    """A leaf's enclosures with a leading axis of one, as :func:`_leaf_uppers` takes them."""
    return SimpleNamespace(**{name: getattr(leaf, name)[None] for name in _PER_LEAF})


def _enclose(platform, lower, upper, rel_gap, max_leaves, gains, min_width, best_lower=0.0, feedforward=None):
    t0 = time.perf_counter()
    if not isinstance(platform, Platform):
        raise ValidationError("platform", type(platform).__name__, "a stewart.Platform")
    lo, hi = check_box(lower, upper)
    rel_gap = _check_positive("rel_gap", rel_gap)
    max_leaves = _check_count("max_leaves", max_leaves, 1)
    min_width = _check_positive("min_width", min_width)
    if gains is not None:
        gains = _check_gains(gains)

        def score(leaf):
            one = _one_leaf(leaf)
            peak, row, _ = _leaf_uppers(one, gains, feedforward)
            return float(np.minimum(peak, row).max()), float(_centre_peak(one, gains, feedforward).max())
    else:
        def score(leaf):
            with np.errstate(invalid="ignore"):
                return (float(_round_up(leaf.JinvT_abs.sum(axis=1)).max()),
                        float(leaf.centre_JinvT_abs.sum(axis=1).max()))
    leaves, best, best_q = _branch_and_bound(platform, lo, hi, score, rel_gap, max_leaves, best_lower, min_width)
    scale = axis_scale(platform)
    return enclosure_from_leaves(lo, hi, leaves, scale, time.perf_counter() - t0), best, best_q


def _sampled_witness(platform: Platform, lo: np.ndarray, hi: np.ndarray, gains: BoundedGains,
                     samples: int, seed: int, feedforward=None) -> tuple[float, np.ndarray]:
    """Largest float peak force over the box's corners and seeded uniform samples."""
    rng = np.random.default_rng(seed)
    Q = np.vstack([0.5 * (lo + hi), box_corners(lo, hi), rng.uniform(lo, hi, (samples, 6))])
    row = peak_force_along(platform, Q, gains, feedforward).max(axis=1)
    row = np.where(np.isfinite(row), row, -np.inf)
    k = int(np.argmax(row))
    return float(row[k]), Q[k]


def force_bound(platform: Platform, lower, upper, gains: BoundedGains, rel_gap: float = 0.05,
                max_leaves: int = 4096, samples: int = 256, seed: int = 0, feedforward=None) -> Certificate:
    """Prove a bound on every leg force the law (17) can command over the box ``[lower, upper]``
    (the smaller of the peak and the row-wise bound per leaf, module docstring), and on (39).

    Branch and bound on the maximum over the legs: the leaf with the largest proven bound is
    bisected until that maximum is within ``1 + rel_gap`` of the best peak force found (seeded
    sampling of the box, every leaf's centre, then a local search with L-BFGS-B from the best),
    or until ``max_leaves`` leaves. The per-leg ``upper`` is proven too, but only its maximum is
    driven to the gap.

    Parameters
    ----------
    platform : Platform
    lower, upper : array_like, shape (6,) [m, rad]
    gains : BoundedGains
        Only LP1, LP2, LD, phi_min and phi_max enter.
    rel_gap : float, > 0
    max_leaves : int, >= 1
    samples : int, >= 0
        Seeded uniform samples (plus the 64 corners and the centre) for the first lower estimate.
    seed : int
    feedforward : array_like, shape (2, 6), optional [N, N m]
        A proven box ``[lower; upper]`` of the feedforward wrench the law adds at every pose of the
        box (for example from :func:`.enclose.enclose_feedforward`); none: no feedforward.

    Returns
    -------
    Certificate
        ``upper`` is ``inf`` and ``singular_leaf`` set when a leaf could not be proven free of
        singular poses down to the minimum width.

    Raises
    ------
    ValidationError
        On a bad platform, box, gains, rel_gap, max_leaves, samples, seed or feedforward.
    """
    t0 = time.perf_counter()
    if not isinstance(platform, Platform):
        raise ValidationError("platform", type(platform).__name__, "a stewart.Platform")
    gains = _check_gains(gains)
    lo, hi = check_box(lower, upper)
    samples = _check_count("samples", samples, 0)
    seed = _check_count("seed", seed, 0)
    ff = _check_feedforward(feedforward)

    def peak_max(q):
        return float(peak_force(platform, q, gains, ff).max())

    def peak_maxima(Q):
        return peak_force_along(platform, Q, gains, ff).max(axis=1)

    start_val, start_q = _sampled_witness(platform, lo, hi, gains, samples, seed, ff)
    val, q = refine_max(peak_max, start_q, lo, hi, batch=peak_maxima) if np.isfinite(start_val) else (start_val, start_q)
    enc, best, best_q = _enclose(platform, lo, hi, rel_gap, max_leaves, gains, MIN_SCALED_WIDTH,
                                 best_lower=max(val, 0.0), feedforward=ff)
    if best_q is not None and best > val:  # a leaf centre beat the sampling: search from there too
        val2, q2 = refine_max(peak_max, best_q, lo, hi, batch=peak_maxima)
        if val2 > val:
            val, q = val2, q2
    peak, row, b39 = _leaf_uppers(enc, gains, ff)
    return _certificate(np.minimum(peak, row).max(axis=0), row.max(axis=0), float(b39.max()),
                        peak_force(platform, q, gains, ff), q, enc.n_leaves, time.perf_counter() - t0,
                        enc.singular_leaf)
