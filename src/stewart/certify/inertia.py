"""Rigorous bounds on the eigenvalues of M(q) over a box of poses: Theorem 1's ``m_bar`` and ``m_low``.

One idea in one file (over 500 lines for that reason): the constants Theorem 1 takes from the
inertia over a box, ``m_bar``, ``m_low`` and ``xi_chi`` (below), all from the one enclosure of M
and of its derivatives per leaf, and the one branch and bound that refines it.

Theorem 1 needs ``m_bar >= lambda_max(M(q))`` and ``0 < m_low <= lambda_min(M(q))`` for every pose q
of a region (Properties 1-2). :func:`stewart.analysis.theorem.mass_bounds` estimates them by sampling,
which only ever sees the inside of the true range. Here they are proven, by branch and bound on
sub-boxes ("leaves"), every step with outward rounding.

Per leaf ``[lo, hi]`` (6,) [m, rad], with centre ``c = (lo + hi) / 2`` (floats):

1. **Direct enclosure of M.** The model's ``_mass_matrix`` runs on the ``arb`` balls that contain
   the leaf (:mod:`.arb`), as its twin :func:`~.ball_model.ball_mass_matrix` (the same ball operations
   in the same order, written out on lists: the very balls of ``_mass_matrix``); every operation of
   ball arithmetic rounds outward, so the result ``[M]_d`` (6, 6) satisfies ``M(q) in [M]_d``
   entrywise for every q of the leaf. It is run on the sparse dual numbers of :mod:`.dual` (value and
   gradient balls), which gives in the same pass ``[D_j] >= dM/dq_j(q)`` for every q of the leaf (the
   chain rule in ball arithmetic).
2. **Mean-value enclosure.** For q in the leaf, ``M(q) = M(c) + sum_j dM/dq_j(xi) (q_j - c_j)`` for
   some xi on the segment [c, q], which lies in the leaf (mean-value theorem, entrywise), so
   ``M(q) in [M]_mv = [M(c)] + sum_j [D_j] [q_j - c_j]`` with ``[M(c)]`` the model on the point
   balls of c and ``[q_j - c_j]`` the leaf's ball minus c_j. Its excess over the true range is
   second order in the leaf width, the direct form's first order: ``[M]`` is the entrywise
   intersection of the two. The true M(q) is symmetric, so ``M_ij(q)`` lies in both ``[M]_ij`` and
   ``[M]_ji``: each pair is replaced by their intersection too.
3. **Weyl's inequality.** ``M_c`` = the midpoints of ``[M]`` rounded to doubles (symmetric), and
   ``R >= |[M] - M_c|`` entrywise (ball arithmetic, rounded up), so ``M(q) = M_c + E(q)`` with E
   symmetric and ``|E| <= R``. For symmetric ``M_c`` and ``E``,
   ``lambda_i(M_c) - ||E||_2 <= lambda_i(M_c + E) <= lambda_i(M_c) + ||E||_2`` for every index i.
   For ``|E| <= R`` entrywise, ``||E||_2 <= || |E| ||_2 <= ||R||_2`` (the spectral norm is monotone
   on non-negative matrices), and for symmetric non-negative R, ``||R||_2 = rho(R)`` is at most
   the Collatz-Wielandt ratio ``max_i (R x)_i / x_i`` for any positive x (Perron-Frobenius) and at
   most ``||R||_inf``. x is numpy's Perron vector of R (floored to stay positive); the ratio and
   the row sums are evaluated in ball arithmetic and the smaller bound is taken. This gives
   ``lambda_max(M(q)) <= lambda_max(M_c)^+ + rho(R)`` and ``lambda_min(M(q)) >= lambda_min(M_c)^- - rho(R)``,
   with the eigenvalues of the float matrix M_c enclosed by step 4 applied to ``[B] = V^T M_c V``.
4. **Gershgorin in an eigenbasis, Ostrowski back.** numpy's ``eigh`` of the centre gives V, nearly
   orthogonal; ``eta >= ||V^T V - I||_F >= ||V^T V - I||_2`` in ball arithmetic. For every q of the
   leaf, ``B(q) = V^T M(q) V`` lies in ``[B] = V^T [M(c)] V + sum_j (V^T [D_j] V) [q_j - c_j]``
   (step 2 carried through the exact V; intersected with ``V^T [M] V``). Its diagonal follows the
   eigenvalues to first order and its off-diagonal entries are small. *Gershgorin* on
   ``S^-1 B S`` with ``S = diag(1 at k, eps elsewhere)`` (a similarity: the same eigenvalues), k the
   row of the largest (smallest) diagonal entry and eps over powers of two, bounds
   ``lambda_max(B(q)) <= b_hi`` and ``lambda_min(B(q)) >= b_lo``; with eps small, row k's radius
   shrinks by eps while the other rows' coupling to k grows by 1/eps, so an isolated extreme
   eigenvalue is bounded to second order in the off-diagonal entries. *Ostrowski's theorem*
   (``lambda_i(V^T A V) = theta_i lambda_i(A)``, ``theta_i`` in ``[sigma_min(V)^2, sigma_max(V)^2]``,
   inside ``[1 - eta, 1 + eta]``) carries them back to M(q): ``lambda_max <= b_hi / (1 - eta)`` if
   ``b_hi >= 0``, ``b_hi / (1 + eta)`` otherwise, and the mirror image for ``lambda_min``. For a
   leaf of zero width this reproduces numpy's eigenvalues to a few ulps.
5. **Leaf bounds.** The tighter of steps 3 and 4 on each side (both hold), rounded outward.

Over the box, ``m_bar`` is the largest leaf upper bound and ``m_low`` the smallest leaf lower bound:
the leaves cover the box, so these hold for every pose of it.

**Branch and bound.** The witness side is sampled: :func:`~stewart.analysis.theorem.mass_bounds`
(seeded samples, the corners, L-BFGS-B refinement) plus numpy's eigenvalues at every leaf centre
visited; they are values of the true function, so ``m_bar_sampled <= max lambda_max <= m_bar`` and
``m_low <= min lambda_min <= m_low_sampled`` (up to the rounding of numpy's eigenvalues at a point,
about 1e-13 relative). While ``m_bar > (1 + rel_gap) m_bar_sampled`` the leaf with the largest upper
bound is bisected, and while ``m_low_sampled > (1 + rel_gap) m_low`` the leaf with the smallest
lower bound is, until both gaps close or ``max_leaves`` is reached (the bounds stay valid either
way; only their tightness is at stake). A leaf is cut in half across the axis j with the largest
``half_width_j * ||[D_j]||_F`` (midpoint plus radius of the derivative enclosure): axis j's share of
the mean-value enclosure of step 2, which puts mixed units (m, rad) on a common footing. (Scoring by
the derivative at the centre alone ignores the radius, which dominates on wide leaves: on
half-width 0.05 boxes it left the gaps two to ten times wider for the same budget.)

``m_low > 0`` is needed for Theorem 1; if the bound does not reach it the result says so
(:attr:`MassConstants.m_low_proven`), it does not raise.

**xi_chi** (:func:`xi_chi_bound`). :mod:`stewart.analysis.theorem` writes ``chi = q'^T S(q) q'`` with
``S(q) = KP1 diag(Sech^2(KP1 dq)) M(q) + 1/2 sum_j Tanh(KP1 dq)_j dM/dq_j(q)``, ``dq = q - qd``, and
``xi_chi = max_q rho(sym S(q))`` (for each q the maximum of ``|chi| / ||q'||^2`` over q' is exactly
the spectral radius of the symmetric part). Per leaf: the dual numbers of :mod:`.dual` enclose
``dM/dq_j`` over the leaf (step 1 run with derivatives), ``Tanh`` and ``Sech^2`` of the ball
``KP1 dq`` are arb's own, so ``[S]`` encloses S(q) for every q of the leaf and
``[sym S] = ([S] + [S]^T) / 2`` encloses its symmetric part. The spectrum of every symmetric
matrix in that ball matrix lies in ``[lo, hi]`` by steps 3-4 (Weyl about its midpoint, and
Gershgorin in the midpoint's eigenbasis with Ostrowski, here on the entrywise enclosure; the tighter), so
``rho(sym S(q)) <= max(|lo|, |hi|)``; the largest over the leaves bounds xi_chi. The same branch
and bound runs against :func:`~stewart.analysis.theorem.xi_chi_estimate` plus the leaf centres.

The leg's axial spin inertia is not in the model (see :mod:`stewart.dynamics.model`): the bounds
are bounds on the model's M, which is what the controller and the theorem use.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass

import numpy as np
from flint import arb, arb_mat

from ..analysis.theorem import chi_matrix, mass_bounds, xi_chi_estimate
from ..control.gains import BoundedGains
from ..dynamics.model import _mass_matrix
from ..errors import ValidationError
from ..platform import Platform
from .arb import ball_lower, ball_upper, box_balls, check_box, lower_bound, midpoints, radii, to_arb_mat, upper_abs, upper_bound
from .ball_model import ball_leg_geometry, ball_mass_matrix
from .dual import SparseDual, sparse_dual_box
from .enclose import ByContent

__all__ = ["MassConstants", "mass_constants", "XiChiBound", "xi_chi_bound", "leaf_xi_chi_bound",
           "symmetric_ball_spectrum", "symmetric_eigen_range", "spectral_radius_bound",
           "leaf_eigen_bounds", "mass_enclosure"]

_SOURCE = "mass_constants"
_REAL_BOX = "two arrays of six real numbers [m, rad]"


@dataclass(frozen=True)
class MassConstants:
    """Proven eigenvalue bounds of M(q) over a box, with the sampled values beside them.

    Attributes
    ----------
    m_bar : float
        ``>= lambda_max(M(q))`` for every q of the box [kg, kg m, kg m^2 mixed].
    m_low : float
        ``<= lambda_min(M(q))`` for every q of the box; Theorem 1 needs it ``> 0``.
    m_bar_sampled, m_low_sampled : float
        The largest ``lambda_max`` and smallest ``lambda_min`` met at sampled poses of the box (the
        witness side: the true extremes lie between these and the proven bounds).
    q_m_bar_sampled, q_m_low_sampled : tuple of float, length 6
        The poses where they were met [m, rad].
    leaves : int
        Number of sub-boxes in the final partition.
    seconds : float
        Wall time of the call [s].
    converged : bool
        Both relative gaps reached ``rel_gap`` within ``max_leaves``.
    m_low_by, m_bar_by : str
        Which proof gave ``m_low`` and ``m_bar``: ``"leaf search"`` (the branch and bound above) or
        ``"structure"`` (:func:`stewart.certify.structure.structure_mass_bounds`, from M's congruence
        to the platform's spatial inertia); each is the better of the two.
    """

    m_bar: float
    m_low: float
    m_bar_sampled: float
    m_low_sampled: float
    q_m_bar_sampled: tuple
    q_m_low_sampled: tuple
    leaves: int
    seconds: float
    converged: bool
    m_low_by: str = "leaf search"
    m_bar_by: str = "leaf search"

    @property
    def m_low_proven(self) -> bool:
        """``m_low > 0``: M is proven positive definite over the box."""
        return self.m_low > 0

    @property
    def gap_bar(self) -> float:
        """``m_bar / m_bar_sampled`` (>= 1): how far the proof is from the witness."""
        return self.m_bar / self.m_bar_sampled

    @property
    def gap_low(self) -> float:
        """``m_low_sampled / m_low`` (>= 1 when m_low > 0)."""
        return self.m_low_sampled / self.m_low if self.m_low > 0 else float("inf")


def symmetric_eigen_range(A: np.ndarray) -> tuple[float, float]:
    """Floats ``(lo, hi)`` with ``lo <= lambda_min(A)`` and ``lambda_max(A) <= hi`` for a symmetric
    float matrix A (n, n): numpy's eigenvectors, Gershgorin on ``V^T A V`` and Ostrowski's theorem
    (module docstring, step 4), all in ball arithmetic.

    Returns ``(-inf, inf)`` if A is not finite or V is too far from orthogonal to conclude.
    """
    A = np.asarray(A, dtype=float)
    if not np.all(np.isfinite(A)):
        return -np.inf, np.inf
    n = A.shape[0]
    _, V = np.linalg.eigh(A)
    Va = to_arb_mat(V)
    B = _to_object(Va.transpose() * to_arb_mat(A) * Va)
    b_lo, b_hi = _scaled_gershgorin(_symmetric_enclosure(B))
    return _ostrowski(b_lo, b_hi, _orthogonality_defect(Va, n))


def spectral_radius_bound(R: np.ndarray) -> float:
    """A float ``>= rho(R) = ||R||_2`` for a symmetric non-negative float matrix R (n, n):
    the smaller of the Collatz-Wielandt ratio ``max_i (R x)_i / x_i`` at numpy's Perron vector
    and ``||R||_inf``, both evaluated in ball arithmetic and rounded up."""
    R = np.asarray(R, dtype=float)
    if not np.all(np.isfinite(R)):
        return np.inf
    if not np.any(R):
        return 0.0
    n = R.shape[0]
    row_sums = [sum((arb(R[i, j]) for j in range(n)), arb(0)) for i in range(n)]
    inf_norm = max(ball_upper(s) for s in row_sums)
    _, V = np.linalg.eigh(R)
    x = np.abs(V[:, -1])
    x = np.maximum(x, 1e-3 * x.max())  # any positive x gives an upper bound; keep it positive
    cw = max(ball_upper(sum((arb(R[i, j]) * arb(x[j]) for j in range(n)), arb(0)) / arb(x[i]))
             for i in range(n))
    return min(inf_norm, cw)


def _symmetric_enclosure(Mb: np.ndarray) -> np.ndarray:
    """Intersect ``[M]_ij`` with ``[M]_ji`` (both contain the same true value of a symmetric M)."""
    out = Mb.copy()
    n = Mb.shape[0]
    for i in range(n):
        for j in range(i + 1, n):
            out[i, j] = out[j, i] = _meet(Mb[i, j], Mb[j, i])
    return out


def _meet(x: arb, y: arb) -> arb:
    """The intersection of two balls that both contain the same number (the union if rounding made
    them disjoint, which a correct enclosure cannot do: staying safe costs nothing)."""
    return x.intersection(y) if x.overlaps(y) else x.union(y)


def _scaled_gershgorin(B: np.ndarray) -> tuple[float, float]:
    """Floats ``(lo, hi)`` around the spectrum of every symmetric matrix in the ball matrix B (n, n).

    Gershgorin's discs of ``S^-1 B S`` with ``S = diag(1 at k, eps elsewhere)`` (a similarity, the
    same eigenvalues): row k's radius shrinks by eps, the others' coupling to k grows by 1/eps.
    With k the extreme diagonal entry this is a second-order bound when lambda_k is isolated; eps
    runs over powers of two (eps = 1 is plain Gershgorin) and the best bound is kept.
    """
    n = B.shape[0]
    d_hi, d_lo = upper_bound(np.diag(B)), lower_bound(np.diag(B))
    a = upper_abs(B)
    np.fill_diagonal(a, 0.0)
    k_hi, k_lo = int(np.argmax(d_hi)), int(np.argmin(d_lo))
    best_hi, best_lo = np.inf, -np.inf
    # The sums do not depend on eps: each is formed once, in the same order as it would be per eps (the same
    # balls), for row k's whole radius and for every other row's radius without column k.
    whole = {k: sum((arb(x) for x in a[k]), arb(0)) for k in (k_hi, k_lo)}
    rest = {k: [sum((arb(a[i, j]) for j in range(n) if j != k), arb(0)) for i in range(n)] for k in (k_hi, k_lo)}
    centres = {1: [arb(x) for x in d_hi], -1: [-arb(x) for x in d_lo]}
    for eps in 2.0 ** -np.arange(0, 12):
        e = arb(eps)  # a power of two: exact
        for k, sign in ((k_hi, 1), (k_lo, -1)):
            ends = []
            for i in range(n):
                d = centres[sign][i]
                r = e * whole[k] if i == k else arb(a[i, k]) / e + rest[k][i]
                ends.append(ball_upper(d + r))
            if sign > 0:
                best_hi = min(best_hi, max(ends))
            else:
                best_lo = max(best_lo, -max(ends))
    return best_lo, best_hi


def _identity_mat(n: int) -> arb_mat:
    return arb_mat(n, n, [arb(1) if i == j else arb(0) for i in range(n) for j in range(n)])


def _orthogonality_defect(Va: arb_mat, n: int) -> arb:
    """A ball-exact float ``eta >= ||V^T V - I||_F >= ||V^T V - I||_2``."""
    G = Va.transpose() * Va - _identity_mat(n)
    # squared from |G_ij| rounded up: arb's ``x ** 2`` of a ball centred on 0 is nan (an exactly
    # orthogonal pair of columns), which made eta infinite and the whole spectrum (-inf, inf)
    g = upper_abs(_to_object(G))
    eta = sum((arb(x) * arb(x) for x in g.ravel()), arb(0)).sqrt()
    return arb(ball_upper(eta))


def _ostrowski(b_lo: float, b_hi: float, eta: arb) -> tuple[float, float]:
    """Bounds on the spectrum of A from bounds ``[b_lo, b_hi]`` on that of ``V^T A V``:
    ``lambda_i(V^T A V) = theta_i lambda_i(A)`` with ``theta_i in [1 - eta, 1 + eta]``."""
    if not eta < 1:
        return -np.inf, np.inf
    hi_A = arb(b_hi) / ((1 - eta) if b_hi >= 0 else (1 + eta))
    lo_A = arb(b_lo) / ((1 + eta) if b_lo >= 0 else (1 - eta))
    return ball_lower(lo_A), ball_upper(hi_A)


def _to_object(A: arb_mat) -> np.ndarray:
    return np.array([[A[i, j] for j in range(A.ncols())] for i in range(A.nrows())], dtype=object)


def mass_enclosure(platform: Platform, lo: np.ndarray, hi: np.ndarray):
    """The pieces of a leaf's enclosure of M (module docstring, steps 1-2).

    Returns
    -------
    M_box : ndarray of arb, (6, 6)
        Encloses M(q) for every q in [lo, hi] (the tighter of the direct and the mean-value forms,
        symmetrised).
    M_centre : ndarray of arb, (6, 6)
        Encloses M at the centre c (floats, ``0.5 (lo + hi)``).
    D : ndarray of arb, (6, 6, 6)
        ``D[j]`` encloses ``dM/dq_j`` over the box.
    dq : ndarray of arb, (6,)
        Encloses ``q - c`` over the box.

    The arrays are read-only: a leaf's enclosure is computed once per platform and kept.
    """
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    return _mass_enclosure(ByContent.of(platform), lo.tobytes(), hi.tobytes())


# The mass constants, xi_chi and the disturbance speeds bisect the same region (the first two across
# the same axes), and certify_scenario proves them again at each growth of the region and for each
# controller: a leaf's enclosure is the same whichever asks, so it is computed once. Keyed by the
# platform's content and the corners' exact bytes; the arrays are read-only.
@functools.lru_cache(maxsize=1024)
def _mass_enclosure(key: ByContent, lo_bytes: bytes, hi_bytes: bytes):
    platform = key.platform
    lo, hi = np.frombuffer(lo_bytes), np.frombuffer(hi_bytes)
    balls = box_balls(lo, hi)
    centre = 0.5 * (lo + hi)
    dq = np.array([b - arb(c) for b, c in zip(balls, centre)], dtype=object)
    # the model's _mass_matrix element by element on sparse dual numbers and on the centre's balls
    # (ball_model: the very balls of _mass_matrix on Dual numbers and on balls, at a fraction of the cost)
    M_dual = ball_mass_matrix(platform, ball_leg_geometry(platform, sparse_dual_box(list(balls))))
    M_direct = np.array([[x.val if type(x) is SparseDual else arb(x) for x in row] for row in M_dual], dtype=object)
    zero = [arb(0)] * 6  # the gradient of a constant entry
    grads = [[x.gradient() if type(x) is SparseDual else zero for x in row] for row in M_dual]
    D = np.array([[[g[k] for g in row] for row in grads] for k in range(6)], dtype=object)  # (6, 6, 6): D[k] = dM/dq_k
    M_centre = np.array([[x if type(x) is arb else arb(x) for x in row]
                         for row in ball_mass_matrix(platform, ball_leg_geometry(platform, list(box_balls(centre, centre))))],
                        dtype=object)
    M_mv = M_centre + sum(D[j] * dq[j] for j in range(6))
    M_box = np.array([[_meet(x, y) for x, y in zip(rx, ry)] for rx, ry in zip(M_direct, M_mv)], dtype=object)
    out = (_symmetric_enclosure(M_box), M_centre, D, dq)
    for arr in out:
        arr.setflags(write=False)
    return out


def _finite(balls) -> bool:
    return all(x.is_finite() for x in np.asarray(balls, dtype=object).ravel())


def symmetric_ball_spectrum(Sb: np.ndarray) -> tuple[float, float]:
    """Floats ``(lo, hi)`` around the spectrum of every symmetric matrix in the ball matrix Sb (n, n):
    the tighter of Weyl about the midpoint (steps 2-3) and Gershgorin in the midpoint's eigenbasis
    carried back by Ostrowski (step 4), which needs no derivative information."""
    if not _finite(Sb):
        return -np.inf, np.inf
    n = Sb.shape[0]
    Sc = np.array([[float(x.mid()) for x in row] for row in Sb])
    Sc = 0.5 * (Sc + Sc.T)  # exact in binary floating point (halving), symmetric by construction
    R = upper_bound(np.array([[abs(Sb[i, j] - arb(Sc[i, j])) for j in range(n)] for i in range(n)], dtype=object))
    R = np.maximum(R, R.T)  # |E_ij| <= R_ij and |E_ji| <= R_ji, E symmetric: both <= the larger
    rho = spectral_radius_bound(R)
    lam_lo, lam_hi = symmetric_eigen_range(Sc)
    weyl = (ball_lower(arb(lam_lo) - arb(rho)), ball_upper(arb(lam_hi) + arb(rho)))
    _, V = np.linalg.eigh(Sc)
    Va = to_arb_mat(V)
    b_lo, b_hi = _scaled_gershgorin(_symmetric_enclosure(_to_object(Va.transpose() * to_arb_mat(Sb) * Va)))
    basis = _ostrowski(b_lo, b_hi, _orthogonality_defect(Va, n))
    return max(weyl[0], basis[0]), min(weyl[1], basis[1])


def leaf_eigen_bounds(platform: Platform, lo: np.ndarray, hi: np.ndarray) -> tuple[float, float]:
    """``(lower, upper)`` floats with ``lower <= lambda_min(M(q))`` and ``lambda_max(M(q)) <= upper``
    for every q in the box [lo, hi] (module docstring, steps 1-5): the tighter of the Weyl bound
    and the eigenbasis bound."""
    return _mass_leaf(platform, lo, hi)[:2]


def _split_scores(D: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Per axis j, ``half_width_j * ||[D_j]||`` (midpoint plus radius, Frobenius): how much axis j
    contributes to the mean-value enclosure of step 2, the part a bisection across j shrinks.
    Zero-width axes score -1 (they cannot be split)."""
    half = 0.5 * (hi - lo)
    size = np.array([np.linalg.norm(midpoints(D[j])) + np.linalg.norm(radii(D[j])) for j in range(D.shape[0])])
    if not np.all(np.isfinite(size)):
        # An unbounded derivative enclosure (a wide leaf) ranks no axis: split the widest instead,
        # else axis 0 would be cut for ever and the enclosure would never become finite.
        return np.where(half > 0, half, -1.0)
    return np.where(half > 0, half * size, -1.0)


def _mass_leaf(platform: Platform, lo: np.ndarray, hi: np.ndarray) -> tuple[float, float, np.ndarray]:
    """:func:`leaf_eigen_bounds` and the leaf's split scores (:func:`_split_scores`)."""
    M_box, M_centre, D, dq = mass_enclosure(platform, lo, hi)
    scores = _split_scores(D, lo, hi)
    if not (_finite(M_box) and _finite(D) and _finite(M_centre)):
        return -np.inf, np.inf, scores
    # Weyl about the midpoint, and Gershgorin in its eigenbasis, on the entrywise enclosure.
    weyl = symmetric_ball_spectrum(M_box)
    # Eigenbasis: B(q) = V^T M(q) V in [V^T M(c) V + sum_j V^T D_j V (q_j - c_j)], V from M(c).
    Mcc = midpoints(M_centre)
    _, V = np.linalg.eigh(0.5 * (Mcc + Mcc.T))
    Va = to_arb_mat(V)
    Vt = Va.transpose()
    B = Vt * to_arb_mat(M_centre) * Va
    for j in range(6):
        B = B + (Vt * to_arb_mat(D[j]) * Va) * dq[j]
    B_direct = _to_object(Vt * to_arb_mat(M_box) * Va)
    B = np.array([[_meet(x, y) for x, y in zip(rx, ry)] for rx, ry in zip(_to_object(B), B_direct)],
                 dtype=object)
    b_lo, b_hi = _scaled_gershgorin(_symmetric_enclosure(B))
    basis = _ostrowski(b_lo, b_hi, _orthogonality_defect(Va, 6))
    return max(weyl[0], basis[0]), min(weyl[1], basis[1]), scores


def _bisect(lo: np.ndarray, hi: np.ndarray, scores: np.ndarray):
    """The two halves of [lo, hi] across the axis of the largest split score."""
    axis = int(np.argmax(scores))
    mid = 0.5 * (lo[axis] + hi[axis])
    hi_left, lo_right = hi.copy(), lo.copy()
    hi_left[axis] = lo_right[axis] = mid
    return (lo, hi_left), (lo_right, hi)


def _check_args(platform, lower, upper, max_leaves, rel_gap, samples, seed, source=_SOURCE):
    if not isinstance(platform, Platform):
        raise ValidationError("platform", type(platform).__name__, "a stewart Platform", source)
    if np.iscomplexobj(lower) or np.iscomplexobj(upper):  # refused, not truncated to the real part
        raise ValidationError("lower, upper", (lower, upper), _REAL_BOX, source)
    try:
        lo, hi = check_box(lower, upper, "lower, upper", source)
    except ValidationError:
        raise
    except (TypeError, ValueError):
        raise ValidationError("lower, upper", (lower, upper), _REAL_BOX, source) from None
    for name, value, low in (("max_leaves", max_leaves, 1), ("samples", samples, 0), ("seed", seed, 0)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
            raise ValidationError(name, value, f"an integer >= {low}", source)
    if isinstance(rel_gap, bool) or not isinstance(rel_gap, (int, float, np.floating, np.integer)) \
            or not np.isfinite(rel_gap) or rel_gap <= 0:
        raise ValidationError("rel_gap", rel_gap, "a finite number > 0", source)
    return lo, hi


def mass_constants(platform: Platform, lower, upper, max_leaves: int = 2000, rel_gap: float = 0.02,
                   samples: int = 500, seed: int = 0, structure: bool = True) -> MassConstants:
    """Proven ``m_bar >= max lambda_max(M)`` and ``m_low <= min lambda_min(M)`` over a box of poses.

    Each is the better of two proofs: the leaf search of this module and, with ``structure``, the
    bounds from M's structure (:func:`stewart.certify.structure.structure_mass_bounds`: no branch and
    bound, valid on boxes of any width clear of gimbal lock). Both hold, so the larger lower bound
    and the smaller upper bound hold; the leaf search refines only a side the structure has not
    already brought within ``rel_gap``.

    Parameters
    ----------
    platform : Platform
    lower, upper : array_like, shape (6,) [m, rad]
        The box ``lower <= q <= upper`` (an axis with ``lower == upper`` is a single value).
    max_leaves : int
        Budget: the largest number of sub-boxes the branch and bound may create.
    rel_gap : float
        Stop when ``m_bar <= (1 + rel_gap) m_bar_sampled`` and
        ``m_low_sampled <= (1 + rel_gap) m_low``.
    samples, seed : int
        Seeded samples of the witness side (:func:`stewart.analysis.theorem.mass_bounds`).
    structure : bool
        Also prove the structure bounds and keep the better of each pair (``False``: the leaf search
        alone, as before they existed).

    Notes
    -----
    A leaf costs about 5 ms of CPU (the model written out on sparse dual numbers of balls). On half-width
    0.05 boxes of the presets, 50 leaves give ``m_bar`` within 6-11 % and ``m_low`` within 26-52 % of the
    sampled values, 400 leaves within 3-5 % and 10-20 %.

    Returns
    -------
    MassConstants
        The bounds hold whatever the budget; ``converged`` says whether the gaps closed,
        ``m_low_proven`` whether M is proven positive definite over the box, and ``m_low_by``,
        ``m_bar_by`` which proof gave each bound.

    Raises
    ------
    ValidationError
        If an argument is out of range (names it).
    """
    t0 = time.perf_counter()
    lo, hi = _check_args(platform, lower, upper, max_leaves, rel_gap, samples, seed)
    if not isinstance(structure, (bool, np.bool_)):
        raise ValidationError("structure", structure, "True or False", _SOURCE)
    # a lower bound <= 0 proves nothing Theorem 1 can use: only a positive structural one competes
    shape_low, shape_bar = -np.inf, np.inf
    if structure:
        from .structure import structure_mass_bounds  # here, not at the top: structure imports this module

        shape = structure_mass_bounds(platform, lo, hi)
        shape_low, shape_bar = (shape.m_low if shape.m_low > 0 else -np.inf), shape.m_bar
    witness = mass_bounds(platform, lo, hi, samples=int(samples), seed=int(seed))
    best_max, q_max = float(witness["m_bar"]), np.asarray(witness["q_m_bar"], dtype=float)
    best_min, q_min = float(witness["m_low"]), np.asarray(witness["q_m_low"], dtype=float)

    def visit(a, b):
        nonlocal best_max, q_max, best_min, q_min
        centre = 0.5 * (a + b)
        w = np.linalg.eigvalsh(_mass_matrix(platform, centre))
        if w[-1] > best_max:
            best_max, q_max = float(w[-1]), centre
        if w[0] < best_min:
            best_min, q_min = float(w[0]), centre
        low, up, scores = _mass_leaf(platform, a, b)
        return [low, up, a, b, scores]

    leaves = [visit(lo, hi)]
    gap = 1.0 + float(rel_gap)
    while True:
        leaf_low, leaf_bar = min(leaf[0] for leaf in leaves), max(leaf[1] for leaf in leaves)
        m_low, m_bar = max(leaf_low, shape_low), min(leaf_bar, shape_bar)
        need_bar = not m_bar <= gap * best_max
        need_low = not best_min <= gap * m_low
        if not (need_bar or need_low) or len(leaves) >= max_leaves:
            break
        k = (max(range(len(leaves)), key=lambda i: leaves[i][1]) if need_bar
             else min(range(len(leaves)), key=lambda i: leaves[i][0]))
        _, _, a, b, scores = leaves[k]
        if not np.any(b > a):  # a point: nothing left to split
            break
        left, right = _bisect(a, b, scores)
        leaves[k] = visit(*left)
        leaves.append(visit(*right))
    converged = not (need_bar or need_low)
    low_by, bar_by = ("structure" if wins else "leaf search" for wins in (shape_low > leaf_low, shape_bar < leaf_bar))
    return MassConstants(m_bar=float(m_bar), m_low=float(m_low), m_bar_sampled=best_max, m_low_sampled=best_min,
                         q_m_bar_sampled=tuple(map(float, q_max)), q_m_low_sampled=tuple(map(float, q_min)),
                         leaves=len(leaves), seconds=time.perf_counter() - t0, converged=bool(converged),
                         m_low_by=low_by, m_bar_by=bar_by)


@dataclass(frozen=True)
class XiChiBound:
    """A proven upper bound of ``xi_chi`` over a box, with the sampled value beside it.

    Attributes
    ----------
    xi_chi : float
        ``>= rho(sym S(q))`` for every q of the box, so ``|chi| <= xi_chi ||q'||^2`` there
        [N, N m mixed per (m/s)^2].
    xi_chi_sampled : float
        The largest ``rho(sym S(q))`` met at sampled poses (the witness side).
    q_sampled : tuple of float, length 6
        Where it was met [m, rad].
    leaves : int
    seconds : float
    converged : bool
        ``xi_chi <= (1 + rel_gap) xi_chi_sampled`` within ``max_leaves``.
    """

    xi_chi: float
    xi_chi_sampled: float
    q_sampled: tuple
    leaves: int
    seconds: float
    converged: bool

    @property
    def gap(self) -> float:
        """``xi_chi / xi_chi_sampled`` (>= 1)."""
        return self.xi_chi / self.xi_chi_sampled if self.xi_chi_sampled > 0 else float("inf")


def leaf_xi_chi_bound(platform: Platform, gains: BoundedGains, qd: np.ndarray, lo: np.ndarray,
                      hi: np.ndarray) -> float:
    """A float ``>= rho(sym S(q))`` for every q in the box [lo, hi] (module docstring, xi_chi)."""
    return _xi_leaf(platform, gains, qd, lo, hi)[0]


def _xi_leaf(platform, gains, qd, lo, hi) -> tuple[float, np.ndarray]:
    """:func:`leaf_xi_chi_bound` and the leaf's split scores."""
    M_box, _, D, _ = mass_enclosure(platform, lo, hi)
    scores = _split_scores(D, lo, hi)
    if not (_finite(M_box) and _finite(D)):
        return np.inf, scores
    x = [arb(float(k)) * (b - arb(float(t))) for k, b, t in zip(gains.KP1, box_balls(lo, hi), qd)]
    row_scale = [arb(float(k)) * xi.sech() ** 2 for k, xi in zip(gains.KP1, x)]
    half_tanh = [xi.tanh() / 2 for xi in x]
    S = np.empty((6, 6), dtype=object)
    for i in range(6):
        for j in range(6):
            S[i, j] = row_scale[i] * M_box[i, j] + sum((half_tanh[k] * D[k, i, j] for k in range(6)), arb(0))
    sym = np.array([[(S[i, j] + S[j, i]) / 2 for j in range(6)] for i in range(6)], dtype=object)
    lo_s, hi_s = symmetric_ball_spectrum(sym)
    return ball_upper(abs(arb(lo_s)).max(abs(arb(hi_s)))), scores


def xi_chi_bound(platform: Platform, gains: BoundedGains, qd, lower, upper, max_leaves: int = 500,
                 rel_gap: float = 0.05, samples: int = 100, seed: int = 0) -> XiChiBound:
    """Proven ``xi_chi >= max_q rho(sym S(q))`` over a box of poses, by branch and bound.

    Parameters
    ----------
    platform : Platform
    gains : BoundedGains
        Only ``KP1`` enters S.
    qd : array_like, shape (6,) [m, rad]
        Desired pose (``dq = q - qd``).
    lower, upper : array_like, shape (6,) [m, rad]
    max_leaves : int
    rel_gap : float
        Stop when ``xi_chi <= (1 + rel_gap) xi_chi_sampled``.
    samples, seed : int
        Witness side: :func:`stewart.analysis.theorem.xi_chi_estimate`.

    Returns
    -------
    XiChiBound

    Raises
    ------
    ValidationError
        If an argument is out of range (names it).
    """
    t0 = time.perf_counter()
    if not isinstance(gains, BoundedGains):
        raise ValidationError("gains", type(gains).__name__, "BoundedGains", "xi_chi_bound")
    try:
        qd = np.asarray(qd, dtype=float)
    except (TypeError, ValueError):
        raise ValidationError("qd", qd, "six finite real numbers [m, rad]", "xi_chi_bound") from None
    if qd.shape != (6,) or not np.all(np.isfinite(qd)):
        raise ValidationError("qd", qd, "six finite real numbers [m, rad]", "xi_chi_bound")
    lo, hi = _check_args(platform, lower, upper, max_leaves, rel_gap, samples, seed, "xi_chi_bound")
    rho = lambda q: float(np.abs(np.linalg.eigvalsh(chi_matrix(platform, gains, q, qd))).max())  # noqa: E731
    best, q_best = xi_chi_estimate(platform, gains, qd, lo, hi, samples=int(samples), seed=int(seed))
    best, q_best = float(best), np.asarray(q_best, dtype=float)

    def visit(a, b):
        nonlocal best, q_best
        centre = 0.5 * (a + b)
        value = rho(centre)
        if value > best:
            best, q_best = value, centre
        return [*_xi_leaf(platform, gains, qd, a, b), a, b]

    leaves = [visit(lo, hi)]
    gap = 1.0 + float(rel_gap)
    while True:
        k = max(range(len(leaves)), key=lambda i: leaves[i][0])
        bound = leaves[k][0]
        done = bound <= gap * best
        _, scores, a, b = leaves[k]
        if done or len(leaves) >= max_leaves or not np.any(b > a):
            break
        left, right = _bisect(a, b, scores)
        leaves[k] = visit(*left)
        leaves.append(visit(*right))
    return XiChiBound(xi_chi=float(bound), xi_chi_sampled=best, q_sampled=tuple(map(float, q_best)),
                      leaves=len(leaves), seconds=time.perf_counter() - t0, converged=bool(done))
