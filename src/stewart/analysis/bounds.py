"""A-priori bounds on the leg forces of the bounded-input family (17).

(39) with erratum 4 (the paper's ``L_PD`` is ``L_D``) and erratum 1 (``J^-T``, not ``J^-1``)::

    ||tau||_inf <= ||J^-T||_inf ( ||Y||_inf ||phi_max||_inf + max_i (LP1 + LP2 + LD)_ii )

and a tighter row-wise form, leg by leg::

    |tau_i| <= sum_j |(J^-T)_ij| ( sum_k |Y_jk| phi_max_k + LP1_j + LP2_j + LD_j )

Both hold for every state because each tanh term of (17) is bounded by its L, and the projection
(21) keeps every ``phi_hat_k`` in ``[phi_min_k, phi_max_k]`` with ``phi_min_k > 0``, so
``|(Y phi_hat)_j| <= sum_k |Y_jk| phi_max_k``. They hold before the actuator clip; the clip can
only lower ``|tau|``. Taking the row sums of the row-wise form shows ``max_i rowwise_i <= (39)``.

Both take the absolute values of J^-T and of Y apart, so the gravity term ``J^-T Y phi_hat`` loses
its signs: the products ``(J^-T)_ij Y_jk``, which can cancel in the sum over j, are added in
absolute value, and every estimate is taken at phi_max whatever the sign of its coefficient. (The
top's column of Y is ``g e_z``, a single product per leg: the loss comes from the legs' columns and
from the estimate's box.) The peak form keeps the signs. With ``A = J^-T Y`` (6, 3), the holding-force
map, and ``ff`` the feedforward wrench of ``feedforward = "reference"`` (the law adds it inside the
bracket) in a box ``[ff_lower, ff_upper]``::

    peak_i(q) = max over phi_hat in [phi_min, phi_max], ff in the box of |(A phi_hat + J^-T ff)_i|
                + sum_j |(J^-T)_ij| (LP1_j + LP2_j + LD_j)

is the supremum of ``|tau_i|`` at the pose q over every value of the three saturated terms (each
in ``(-1, 1)`` per axis, independently), every estimate in the projection box and every ff in its
box. The first term is linear in ``(phi_hat, ff)``, so its maximum over the box is the interval
product ``sum_k A_ik [phi_min_k, phi_max_k] + sum_j (J^-T)_ij [ff_lower_j, ff_upper_j]``, whose ends
are taken at a vertex of the box. ``peak_i <= rowwise_i`` at every pose (the triangle inequality).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.optimize import minimize

from ..control.gains import BoundedGains
from ..dynamics import gravity_regressor, mass_matrix
from ..kinematics import jacobian
from ..platform import Platform

__all__ = ["ForceBound", "force_bound", "force_bound_along", "force_bound_over_box", "peak_force", "peak_force_along",
           "peak_from"]

_NUMPY_BATCH = {"jacobian": jacobian, "gravity_regressor": gravity_regressor, "mass_matrix": mass_matrix}

SAMPLING_NOTE = ("The maximum over the box is estimated by seeded random sampling plus the box's corners, "
                 "refined by a local optimiser: it is a lower estimate of the true maximum over the box.")


def _batched(name: str, platform: Platform, Q: np.ndarray) -> np.ndarray:
    """``name(platform, q)`` for every row of Q (N, 6): the compiled :mod:`stewart.fast` facade
    when it is importable, otherwise a loop over the NumPy reference."""
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    try:
        from .. import fast  # optional compiled facade
    except ImportError:
        fast = None
    if fast is not None and hasattr(fast, name):
        return np.asarray(getattr(fast, name)(platform, Q))
    return np.array([_NUMPY_BATCH[name](platform, q) for q in Q])


class ForceBound(NamedTuple):
    """Force bounds at one pose (floats, (6,)) or along a trajectory ((N,), (N, 6))."""

    bound39: np.ndarray | float  #: (39): bound on ||tau||_inf [N]
    rowwise: np.ndarray  #: row-wise bound on |tau_i| [N]


def _inverse_transpose(J: np.ndarray) -> np.ndarray:
    """J^-T for a stack J (N, 6, 6); ``inf`` where J is singular ((17) is not defined there)."""
    JinvT = np.full(J.shape, np.inf)
    ok = np.linalg.svd(J, compute_uv=False)[:, -1] > 0
    JinvT[ok] = np.linalg.inv(np.transpose(J[ok], (0, 2, 1)))
    return JinvT


def _bounds_from(J: np.ndarray, Y: np.ndarray, gains: BoundedGains) -> tuple[np.ndarray, np.ndarray]:
    """Both bounds from stacks J (N, 6, 6) and Y (N, 6, 3): shapes (N,) and (N, 6) [N].

    A singular J gives ``inf``: (17) is not defined there.
    """
    A = np.abs(_inverse_transpose(J))
    L = gains.LP1 + gains.LP2 + gains.LD  # (6,) each tanh term's amplitude, summed per axis
    # (39): ||J^-T||_inf (||Y||_inf ||phi_max||_inf + max_i (LP1 + LP2 + LD)_ii)
    norm_JinvT = A.sum(axis=2).max(axis=1)
    norm_Y = np.abs(Y).sum(axis=2).max(axis=1)
    bound39 = norm_JinvT * (norm_Y * np.abs(gains.phi_max).max() + L.max())
    # row-wise: |tau_i| <= sum_j |(J^-T)_ij| (sum_k |Y_jk| phi_max_k + L_j)
    wrench_bound = np.abs(Y) @ gains.phi_max + L  # (N, 6)
    rowwise = np.einsum("nij,nj->ni", A, wrench_bound)
    return bound39, rowwise


def peak_from(JinvT: np.ndarray, A: np.ndarray, gains: BoundedGains, feedforward: np.ndarray | None = None) -> np.ndarray:
    """The peak form (module docstring) from stacks of values at poses, shape (N, 6) [N].

    Parameters
    ----------
    JinvT : ndarray, shape (N, 6, 6)
        J^-T at each pose (signed).
    A : ndarray, shape (N, 6, 3) [N/kg]
        J^-T Y at each pose (signed).
    gains : BoundedGains
        LP1, LP2, LD, phi_min and phi_max enter.
    feedforward : ndarray, shape (2, 6) or (N, 2, 6), optional [N, N m]
        The box ``[lower; upper]`` of the feedforward wrench (for all poses, or one per pose).
    """
    L = gains.LP1 + gains.LP2 + gains.LD
    with np.errstate(invalid="ignore"):  # inf * 0 at a singular pose: inf there anyway
        # the max and min of (A phi_hat)_i over the box of phi_hat (phi_min > 0): each term at its
        # own vertex, the positive entries of A times phi_max for the max, times phi_min for the min
        positive, negative = np.maximum(A, 0.0), np.minimum(A, 0.0)
        high = positive @ gains.phi_max + negative @ gains.phi_min
        low = positive @ gains.phi_min + negative @ gains.phi_max
        if feedforward is not None:
            ff = np.broadcast_to(np.asarray(feedforward, dtype=float), (JinvT.shape[0], 2, 6))
            at_lower, at_upper = JinvT * ff[:, None, 0, :], JinvT * ff[:, None, 1, :]
            high = high + np.maximum(at_lower, at_upper).sum(axis=2)
            low = low + np.minimum(at_lower, at_upper).sum(axis=2)
        peak = np.maximum(high, -low) + np.abs(JinvT) @ L
    return np.where(np.isnan(peak), np.inf, peak)


def peak_force_along(platform: Platform, Q, gains: BoundedGains, feedforward=None) -> np.ndarray:
    """The peak form at every pose of a trajectory: ``sup |tau_i|`` of (17) there (module docstring).

    Parameters
    ----------
    platform : Platform
    Q : array_like, shape (N, 6) [m, rad]
    gains : BoundedGains
    feedforward : array_like, shape (2, 6), optional [N, N m]
        The box ``[lower; upper]`` the feedforward wrench lies in (none: no feedforward).

    Returns
    -------
    ndarray, shape (N, 6) [N]
        ``inf`` where J is singular.
    """
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    JinvT = _inverse_transpose(_batched("jacobian", platform, Q))
    with np.errstate(invalid="ignore"):
        A = JinvT @ _batched("gravity_regressor", platform, Q)
    return peak_from(JinvT, A, gains, feedforward)


def peak_force(platform: Platform, q, gains: BoundedGains, feedforward=None) -> np.ndarray:
    """The peak form at one pose q (6,) [m, rad]: shape (6,) [N] (:func:`peak_force_along`)."""
    return peak_force_along(platform, np.asarray(q, dtype=float)[None], gains, feedforward)[0]


def force_bound(platform: Platform, q, gains: BoundedGains) -> ForceBound:
    """(39) and the row-wise bound at one pose.

    Parameters
    ----------
    platform : Platform
    q : array_like, shape (6,) [m, rad]
    gains : BoundedGains
        Only LP1, LP2, LD and phi_max enter.

    Returns
    -------
    ForceBound
        ``bound39`` : float [N], bound on ``max_i |tau_i|``; ``rowwise`` : ndarray, shape (6,) [N],
        bound on each ``|tau_i|``. ``inf`` where J is singular.
    """
    q = np.asarray(q, dtype=float)
    b39, row = _bounds_from(jacobian(platform, q)[None], gravity_regressor(platform, q)[None], gains)
    return ForceBound(float(b39[0]), row[0])


def force_bound_along(platform: Platform, Q, gains: BoundedGains) -> ForceBound:
    """(39) and the row-wise bound at every pose of a trajectory.

    Parameters
    ----------
    platform : Platform
    Q : array_like, shape (N, 6) [m, rad]
    gains : BoundedGains

    Returns
    -------
    ForceBound
        ``bound39`` : ndarray, shape (N,) [N]; ``rowwise`` : ndarray, shape (N, 6) [N].
    """
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    J = _batched("jacobian", platform, Q)
    Y = _batched("gravity_regressor", platform, Q)
    b39, row = _bounds_from(J, Y, gains)
    return ForceBound(b39, row)


def box_corners(lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """The 2^6 corners of the box [lower, upper], shape (64, 6)."""
    bits = (np.arange(64)[:, None] >> np.arange(6)) & 1
    return np.where(bits == 1, upper, lower)


def refine_max(f, q_start: np.ndarray, lower: np.ndarray, upper: np.ndarray, batch=None) -> tuple[float, np.ndarray]:
    """Locally maximise a scalar f(q) over the box from ``q_start`` (L-BFGS-B on ``-f``,
    forward-difference gradient). Returns ``(f_max, q_max)``, never below ``f(q_start)``.

    ``batch``, optional: ``batch(Q)`` gives f at each pose of ``Q`` (n, 6), shape (n,). Each value and
    its gradient then come from one call at seven poses (q and a step along each axis) instead of
    seven calls of f, which is most of the time where f has a compiled or stacked twin. The step is
    scipy's two-point one, ``sqrt(eps) max(1, |q_k|)``, taken backwards where it would leave the box.
    """
    f0 = float(f(q_start))
    if not np.isfinite(f0):
        return f0, q_start
    scale = max(abs(f0), 1e-300)
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)

    def neg(q):
        v = f(q)
        return -v / scale if np.isfinite(v) else -1e6

    def neg_and_gradient(q):
        h = _STEP * np.maximum(1.0, np.abs(q))
        h = np.where(q + h > upper, -h, h)  # stay inside the box, as scipy's bounded two-point step does
        values = np.asarray(batch(np.vstack([q, q + np.diag(h)])), dtype=float)
        values = np.where(np.isfinite(values), -values / scale, -1e6)
        return values[0], (values[1:] - values[0]) / h

    if batch is None:
        res = minimize(neg, q_start, method="L-BFGS-B", bounds=list(zip(lower, upper)), options={"maxiter": 60})
    else:
        res = minimize(neg_and_gradient, q_start, method="L-BFGS-B", jac=True, bounds=list(zip(lower, upper)),
                       options={"maxiter": 60})
    f1 = float(f(res.x))
    if np.isfinite(f1) and f1 > f0:
        return f1, np.asarray(res.x)
    return f0, q_start


#: The forward-difference step's relative size (scipy's for two points: the square root of eps).
_STEP = float(np.sqrt(np.finfo(float).eps))


def force_bound_over_box(platform: Platform, center, half_widths, gains: BoundedGains,
                         samples: int = 2000, seed: int = 0) -> dict:
    """Worst (39) and worst row-wise bound over the workspace box ``center +- half_widths``.

    The box is searched by ``samples`` seeded uniform samples plus its 64 corners; the worst
    sample of each bound is then refined by L-BFGS-B (bounded, on the negative bound). The result
    is a lower estimate of the true maximum over the box (``note`` says so).

    Parameters
    ----------
    platform : Platform
    center, half_widths : array_like, shape (6,) [m, rad]
    gains : BoundedGains
    samples : int
    seed : int

    Returns
    -------
    dict
        JSON-serialisable: ``bound39_max`` [N] and ``q_worst_bound39`` (6 numbers) [m, rad];
        ``rowwise_max`` [N] (the largest single-leg bound), ``leg_worst_rowwise`` (1-based) and
        ``q_worst_rowwise``; ``box_lower``, ``box_upper``, ``samples``, ``seed``, ``note``.
    """
    center = np.asarray(center, dtype=float)
    half = np.abs(np.asarray(half_widths, dtype=float))
    lower, upper = center - half, center + half
    rng = np.random.default_rng(seed)
    Q = np.vstack([box_corners(lower, upper), rng.uniform(lower, upper, (int(samples), 6))])
    b39, row = force_bound_along(platform, Q, gains)
    rowmax = row.max(axis=1)

    def f39(q):
        return force_bound(platform, q, gains).bound39

    def frow(q):
        return float(force_bound(platform, q, gains).rowwise.max())

    v39, q39 = refine_max(f39, Q[int(np.argmax(b39))], lower, upper,
                          batch=lambda P: force_bound_along(platform, P, gains).bound39)
    vrow, qrow = refine_max(frow, Q[int(np.argmax(rowmax))], lower, upper,
                            batch=lambda P: force_bound_along(platform, P, gains).rowwise.max(axis=1))
    return {
        "bound39_max": float(v39),
        "q_worst_bound39": np.asarray(q39, dtype=float).tolist(),
        "rowwise_max": float(vrow),
        "leg_worst_rowwise": int(np.argmax(force_bound(platform, qrow, gains).rowwise)) + 1,
        "q_worst_rowwise": np.asarray(qrow, dtype=float).tolist(),
        "box_lower": lower.tolist(),
        "box_upper": upper.tolist(),
        "samples": int(samples),
        "seed": int(seed),
        "note": SAMPLING_NOTE,
    }
