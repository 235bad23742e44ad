"""Per-leaf enclosures of ``J^-T``, ``Y`` and the holding-force map ``A = J^-T Y`` over a box of poses,
and the bisection that makes them.

One leaf is a box ``[lower, upper]`` (6,) [m, rad]. The model's kinematics and regressor evaluated
on its balls give enclosures ``[J]`` (6, 6) and ``[Y]`` (6, 3) of every value over the leaf, and on
dual numbers of its balls enclosures of their gradients (:mod:`.ball_model`: the expressions of the
model's NumPy code written out on balls, the same balls at a fraction of the cost; :mod:`.arb`).
``[Y]`` gives ``|Y|`` at once. ``J^-1`` needs care: plain interval elimination
fails on the wide entries of ``[J]`` (a product of pivots straddles zero), so the inverse is
bounded through a float preconditioner instead:

* ``C = inv(mid [J])`` in floats; its entries are doubles, hence exact as balls.
* ``[E] = I - C [J]`` in ball arithmetic encloses ``E = I - C J`` for every J of the leaf;
  ``|E| <= P`` with ``P`` (6, 6) rounded up.
* ``I - P`` is a Z-matrix. If its ball inverse ``N`` is proven entrywise ``>= 0`` then ``I - P``
  is a nonsingular M-matrix, i.e. ``rho(P) < 1`` (Berman & Plemmons, *Nonnegative Matrices in the
  Mathematical Sciences*, Thm 6.2.3, N38), so ``rho(E) <= rho(|E|) <= rho(P) < 1`` and
  ``A = C J = I - E`` is invertible, J with it, and ``A^-1 = sum_k E^k``, ``|A^-1| <= N``.
* ``A^-1 = I + E + E A^-1 E`` (E commutes with A^-1), so, exactly,
  ``J^-1 = A^-1 C = C + E C + E A^-1 (E C)`` and

      |J^-1| <= |C + E C| + P N |E C|,

  with ``C + E C`` and ``E C`` evaluated as balls over the leaf. The first term is a first-order
  enclosure (one interval Newton step from C), the second is quadratic in the leaf's width: the
  bound is as tight as ``[J]`` itself is, up to second order. ``|J^-T|`` is its transpose.

A leaf where ``rho(P) < 1`` cannot be proven may hold a singular pose: it is bisected further,
and below a minimum width it is reported as possibly singular.

Bisection splits a leaf along its widest axis, rotation widths weighed by the platform's top
radius (a rotation of ``dtheta`` moves the top joints by about ``r_top dtheta``), so that both
kinds of width are metres of joint motion. A child inherits its parent's bounds where they are
tighter (they hold over the child too): refining never raises a bound.

The holding-force map ``A = J^-T Y`` (6, 3) is enclosed as the intersection of the ball product
``[J^-1]^T [Y]`` and its mean-value form around the leaf's centre c,

    A(q) in A(c) + sum_k ( -[d_k J^-1]^T [Y] + [J^-1]^T [d_k Y] ) [q_k - c_k],
    d_k J^-1 = -J^-1 (d_k J) J^-1,

with every bracket a ball enclosure over the leaf (``d_k Y`` from the regressor run on dual
numbers, :mod:`.dual`); ``[Y]`` itself is intersected with ``Y(c) + sum_k [d_k Y] [q_k - c_k]``.
The sums over k are formed before the products, ``-(sum_k T_k)^T [Y] + [J^-T] (sum_k [d_k Y] [q_k - c_k])``
with ``T_k = [J^-1] [d_k J] [J^-1] [q_k - c_k]`` (the terms of J^-1's mean-value form): a re-association
that holds the same point values (distributivity), in two products instead of twelve, and, ball
products being subdistributive, no wider up to rounding.
The product keeps the signs that ``|J^-T| |Y|`` drops (the products in the legs' columns of A
partly cancel), and the force bound of :mod:`.bound` uses it for the gravity term. The mean-value
form removes the product's dependency (``J^-T`` and ``Y`` vary together with q).

:func:`enclose_feedforward` encloses the feedforward wrench ``M(q_d) q_d'' + C(q_d, q_d') q_d'``
over boxes of ``q_d``, ``q_d'`` and ``q_d''`` (M and its partials on balls, C from them).
"""

from __future__ import annotations

import functools
import pickle
import weakref
from dataclasses import dataclass, fields, replace

import numpy as np
from flint import arb, arb_mat

from ..dynamics.model import _gravity_regressor_from
from ..errors import ValidationError
from ..kinematics.legs import _jacobian_from, leg_geometry
from ..platform import Platform
from .arb import (
    ball_upper,
    box_balls,
    check_box,
    lower_bound,
    mat_bounds,
    mat_midpoints,
    mat_upper_abs,
    mat_upper_bound,
    upper_bound,
)
from .ball_model import (
    DualLeaf,
    ball_gravity_regressor,
    ball_jacobian,
    ball_leg_geometry,
    ball_point_model,
    dual_leaf,
    gradient_matrices,
    value_matrix,
)
from .dual import sparse_dual_box

__all__ = ["LeafBounds", "BoxEnclosure", "leaf_bounds", "axis_scale", "split_leaf", "enclose_feedforward",
           "MIN_SCALED_WIDTH"]

#: Scaled width [m] below which a leaf that cannot be proven regular is reported as possibly
#: singular instead of being bisected further.
MIN_SCALED_WIDTH = 1e-6

_EYE6 = arb_mat([[1.0 if i == j else 0.0 for j in range(6)] for i in range(6)])


@dataclass(frozen=True)
class LeafBounds:
    """Proven float bounds over one leaf, and float values at its centre (not bounds).

    ``regular`` False means rho(|I - C J|) < 1 was not proven: J may be singular in the leaf,
    ``JinvT_abs`` and ``A_upper``, ``JinvT_upper`` are ``inf`` and ``A_lower``, ``JinvT_lower`` ``-inf``.
    """

    lower: np.ndarray  #: (6,) leaf's lower corner [m, rad]
    upper: np.ndarray  #: (6,) leaf's upper corner [m, rad]
    regular: bool
    JinvT_abs: np.ndarray  #: (6, 6) >= |J^-T| over the leaf
    Y_abs: np.ndarray  #: (6, 3) >= |Y| over the leaf [N/kg]
    centre_JinvT_abs: np.ndarray  #: (6, 6) |J^-T| at the centre, floats (inf if singular there)
    centre_Y_abs: np.ndarray  #: (6, 3) |Y| at the centre, floats
    centre_sigma_min: float  #: smallest singular value of J at the centre
    JinvT_lower: np.ndarray  #: (6, 6) <= J^-T over the leaf, entrywise
    JinvT_upper: np.ndarray  #: (6, 6) >= J^-T over the leaf, entrywise
    A_lower: np.ndarray  #: (6, 3) <= A = J^-T Y over the leaf, entrywise [N/kg]
    A_upper: np.ndarray  #: (6, 3) >= A = J^-T Y over the leaf, entrywise [N/kg]
    centre_JinvT: np.ndarray  #: (6, 6) J^-T at the centre, floats (inf if singular there)
    centre_A: np.ndarray  #: (6, 3) J^-T Y at the centre, floats [N/kg]
    split_axis: int | None = None  #: axis with the largest share of the mean-value width, if known


def _regular_inverse(J: arb_mat) -> arb_mat | None:
    """A ball matrix containing ``J^-1`` for every J in the ball matrix (6, 6), or None if
    rho(|I - C J|) < 1 is not proven."""
    Jmid = mat_midpoints(J)
    if not np.all(np.isfinite(Jmid)):
        return None
    try:
        C = np.linalg.inv(Jmid)
    except np.linalg.LinAlgError:
        return None
    if not np.all(np.isfinite(C)):
        return None
    Cm = arb_mat(C.tolist())  # doubles: exact
    E = _EYE6 - Cm * J
    P = mat_upper_abs(E)
    if not np.all(np.isfinite(P)):
        return None
    P_mat = arb_mat(P.tolist())  # floats: exact
    try:
        N_balls = (_EYE6 - P_mat).inv()
    except ZeroDivisionError:  # "matrix is singular": I - P not proven invertible
        return None
    if not all(x.is_finite() and x >= 0 for x in N_balls.entries()):  # inverse-positive <=> rho(P) < 1
        return None
    EC = E * Cm
    # J^-1 = C + E C + E A^-1 (E C), |E A^-1 (E C)| <= P N |E C|: a ball of that radius
    R = mat_upper_bound(P_mat * arb_mat(mat_upper_bound(N_balls).tolist()) * arb_mat(mat_upper_abs(EC).tolist()))
    return (Cm + EC) + arb_mat([[_centred_ball(r) for r in row] for row in R.tolist()])


def _centred_ball(r: float) -> arb:
    """The ball [-r, r]."""
    return arb(-r).union(arb(r))


def _half_widths(lower: np.ndarray, centre: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Floats >= max(centre - lower, upper - centre) (6,), rounded up."""
    # ball_upper is upper_bound of one ball: the same floats, without an array per axis
    return np.maximum([ball_upper(arb(h) - arb(c)) for c, h in zip(centre.tolist(), upper.tolist())],
                      [ball_upper(arb(c) - arb(lo)) for lo, c in zip(lower.tolist(), centre.tolist())])


def _intersect(a: arb_mat, b: arb_mat) -> arb_mat:
    """Entrywise intersection of two ball matrices that both contain the same value."""
    return arb_mat(a.nrows(), a.ncols(), [x.intersection(y) for x, y in zip(a.entries(), b.entries())])


def _mean_value_inverse(Jc: arb_mat, Jinv_box: arb_mat, dJ: list, r: np.ndarray, radius: list,
                        sweeps: int = 2) -> tuple[arb_mat, np.ndarray, arb_mat, list] | None:
    """Mean-value enclosure of J^-1 over the leaf, each axis's share of its width, the ball of
    J^-1 at the centre, and the last sweep's terms (``[d_k J^-1] [-r_k, r_k]``, None where r_k = 0).

    ``J^-1(q) = J^-1(c) + sum_k d_k J^-1(xi) (q_k - c_k)`` for some xi in the leaf, with
    ``d_k J^-1 = -J^-1 (d_k J) J^-1`` enclosed from the leaf's enclosures of J^-1 and d_k J.
    The result, intersected with the box enclosure, encloses J^-1 over the leaf again, so it can
    replace ``Jinv_box`` in the derivative: ``sweeps`` passes. The width share (6,) of each axis
    is the sum of the upper bounds of ``|d_k J^-1| r_k``. The terms, ``[J^-1] (d_k J) [J^-1]`` times
    ``[-r_k, r_k]``, hold ``-(d_k J^-1)(xi) (q_k - c_k)`` for every q and xi of the leaf: the
    mean-value form of ``A = J^-T Y`` reuses them. ``Jc`` (6, 6) is the ball of J at the centre,
    ``radius`` the balls ``[-r_k, r_k]`` (6,).
    """
    try:
        # J at the centre is a point up to rounding: arb's own elimination proves its inverse (a
        # ball that contains it, or ZeroDivisionError) in a twentieth of the preconditioned route's time
        Jinv_c = Jc.inv()
    except ZeroDivisionError:
        Jinv_c = _regular_inverse(Jc)
    if Jinv_c is None:
        return None
    box = Jinv_box
    share = np.zeros(6)
    terms: list = [None] * 6
    for sweep in range(sweeps):
        out = Jinv_c
        for k in range(6):
            if r[k] == 0:
                continue
            term = terms[k] = (box * dJ[k] * box) * radius[k]
            if sweep == sweeps - 1:  # the last sweep's shares steer the split; earlier ones are overwritten
                share[k] = float(np.sum(mat_upper_abs(term)))
            out = out - term
        box = _intersect(out, Jinv_box)
    return box, share, Jinv_c, terms


def leaf_bounds(platform: Platform, lower: np.ndarray, upper: np.ndarray) -> LeafBounds:
    """Enclose ``J^-T``, ``Y`` and ``A = J^-T Y`` over the leaf ``[lower, upper]`` (6,) [m, rad] (unchecked).

    ``|J^-1|`` is bounded by the intersection of the preconditioned enclosure over the leaf and
    the mean-value form around its centre (both hold), ``A`` as in the module docstring. The
    result's arrays are read-only: a leaf's bounds are computed once per platform and kept.
    """
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    return _leaf_bounds(ByContent.of(platform), lower.tobytes(), upper.tobytes())


class ByContent:
    """A platform as a cache key: equal when the platforms' pickles are (the same numbers, so the
    same enclosures), whichever object holds them: a scenario loaded twice shares its leaves."""

    __slots__ = ("platform", "key", "__weakref__")
    _known: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # platform -> its key, pickled once

    def __init__(self, platform: Platform):
        self.platform = platform
        try:
            self.key = pickle.dumps(platform)
        except (pickle.PicklingError, TypeError, AttributeError):  # a platform that will not pickle: itself
            self.key = platform

    @classmethod
    def of(cls, platform: Platform) -> ByContent:
        found = cls._known.get(platform)
        if found is None:
            found = cls._known[platform] = cls(platform)
        return found

    def __hash__(self) -> int:
        return hash(self.key)

    def __eq__(self, other) -> bool:
        return isinstance(other, ByContent) and self.key == other.key


# The bisection's tree does not depend on the gains (a leaf's split axis is its own), only the
# order of the splits does: the force certificates of several controllers over one region, the
# gain-free enclosure of a design region over it, and the chain's next iteration share most of
# their leaves. Keyed by the platform's content and the corners' exact bytes.
@functools.lru_cache(maxsize=8192)
def _leaf_bounds(key: ByContent, lower_bytes: bytes, upper_bytes: bytes) -> LeafBounds:
    platform = key.platform
    lower, upper = np.frombuffer(lower_bytes), np.frombuffer(upper_bytes)
    balls = box_balls(lower, upper)
    # J and Y with their gradients over the leaf, forward mode on dual numbers of its balls
    # (:func:`.ball_model.dual_leaf`; the general route where its shortcut does not apply)
    duals = dual_leaf(platform, balls)
    if duals is None:
        dual_geometry = ball_leg_geometry(platform, sparse_dual_box(list(balls)))
        J_duals = ball_jacobian(dual_geometry)
        Y_duals = ball_gravity_regressor(platform, dual_geometry)
        duals = DualLeaf(value_matrix(J_duals), gradient_matrices(J_duals), value_matrix(Y_duals),
                         gradient_matrices(Y_duals))
    centre = 0.5 * (lower + upper)
    r = _half_widths(lower, centre, upper)
    radius = [_centred_ball(float(rk)) for rk in r]
    dJ = duals.dJ
    # [J] is the intersection of the direct enclosure and the mean-value form around the centre
    Jc, Yc = ball_point_model(platform, box_balls(centre, centre))  # J and Y on the centre's balls
    J_mean = Jc
    J_terms = [dJ[k] * radius[k] for k in range(6)]
    for term in J_terms:
        J_mean = J_mean + term
    J_mat = _intersect(duals.J, J_mean)
    Jinv_box = _regular_inverse(J_mat)
    regular = Jinv_box is not None
    if regular:  # [Y] likewise, and d_k Y for A's mean-value form: the regressor on dual numbers
        dY = duals.dY
        Y_mean = Yc
        Y_terms = [dY[k] * radius[k] for k in range(6)]  # A's mean-value form takes them again
        for term in Y_terms:
            Y_mean = Y_mean + term
        Y_mat = _intersect(duals.Y, Y_mean)
    else:  # every bound of the leaf is inf but |Y|'s: the direct enclosure on the leaf's balls suffices
        Y_mat = ball_point_model(platform, balls)[1]
    Y_abs = mat_upper_abs(Y_mat)
    mean = _mean_value_inverse(Jc, Jinv_box, dJ, r, radius) if regular else None
    if mean is not None:
        split_hint = int(np.argmax(mean[1]))  # the axis J^-1 varies most along
    else:  # where J varies most (only needed here: computed here)
        split_hint = int(np.argmax([np.sum(mat_upper_abs(term)) for term in J_terms]))
    if regular:
        Jinv = mat_upper_abs(Jinv_box)
        Jinv_mat = Jinv_box
        if mean is not None:
            Jinv = np.minimum(Jinv, mat_upper_abs(mean[0]))
            Jinv_mat = mean[0]  # already intersected with Jinv_box
        JinvT = Jinv.T.copy()
        JinvT_mat = Jinv_mat.transpose()
        # A = J^-T Y: the ball product, intersected with its mean-value form (module docstring)
        A_mat = JinvT_mat * Y_mat
        if mean is not None:
            _, _, Jinv_c, terms = mean
            A_mean = Jinv_c.transpose() * Yc
            present = [k for k in range(6) if terms[k] is not None]  # terms[k] holds -(d_k J^-1)(xi) (q_k - c_k)
            if present:  # the sums over k first: one product each (module docstring)
                T_sum, DY_sum = terms[present[0]], Y_terms[present[0]]
                for k in present[1:]:
                    T_sum, DY_sum = T_sum + terms[k], DY_sum + Y_terms[k]
                A_mean = A_mean - T_sum.transpose() * Y_mat + JinvT_mat * DY_sum
            A_mat = _intersect(A_mat, A_mean)
        JinvT_lo, JinvT_hi = mat_bounds(JinvT_mat)
        A_lo, A_hi = mat_bounds(A_mat)
    else:
        JinvT = np.full((6, 6), np.inf)
        JinvT_lo, JinvT_hi = np.full((6, 6), -np.inf), np.full((6, 6), np.inf)
        A_lo, A_hi = np.full((6, 3), -np.inf), np.full((6, 3), np.inf)
    # the centre's values in floats, from one float geometry (what _jacobian and _gravity_regressor compute)
    centre_float_geometry = leg_geometry(platform, centre)
    Jc = _jacobian_from(centre_float_geometry)
    sigma = float(np.linalg.svd(Jc, compute_uv=False)[-1])
    try:
        centre_JinvT_signed = np.linalg.inv(Jc.T) if sigma > 0 else np.full((6, 6), np.inf)
    except np.linalg.LinAlgError:
        centre_JinvT_signed = np.full((6, 6), np.inf)
    centre_Y_signed = _gravity_regressor_from(platform, centre_float_geometry)
    with np.errstate(invalid="ignore"):
        centre_A = centre_JinvT_signed @ centre_Y_signed
    arrays = dict(lower=np.array(lower, float), upper=np.array(upper, float), JinvT_abs=JinvT, Y_abs=Y_abs,
                  centre_JinvT_abs=np.abs(centre_JinvT_signed), centre_Y_abs=np.abs(centre_Y_signed),
                  JinvT_lower=JinvT_lo, JinvT_upper=JinvT_hi, A_lower=A_lo, A_upper=A_hi,
                  centre_JinvT=centre_JinvT_signed, centre_A=centre_A)
    for arr in arrays.values():
        arr.setflags(write=False)
    return LeafBounds(regular=regular, centre_sigma_min=sigma, split_axis=split_hint, **arrays)


def axis_scale(platform: Platform) -> np.ndarray:
    """Weights (6,) turning widths [m, rad] into metres of joint motion: 1 for translations,
    the largest top-joint radius [m] for rotations."""
    r_top = float(np.max(np.linalg.norm(platform.top_points, axis=1)))
    return np.array([1.0, 1.0, 1.0, r_top, r_top, r_top])


def split_leaf(platform: Platform, leaf: LeafBounds, scale: np.ndarray) -> tuple[LeafBounds, LeafBounds]:
    """Bisect a leaf along its widest scaled axis; each child keeps the tighter of its own and
    its parent's bounds."""
    widths = (leaf.upper - leaf.lower) * scale
    axis = int(np.argmax(widths))
    # the axis J^-1 varies most along, unless the leaf is already much thinner there
    if leaf.split_axis is not None and widths[leaf.split_axis] > 0.25 * widths[axis]:
        axis = leaf.split_axis
    mid = 0.5 * (leaf.lower[axis] + leaf.upper[axis])
    lo_hi = leaf.upper.copy()
    lo_hi[axis] = mid
    hi_lo = leaf.lower.copy()
    hi_lo[axis] = mid
    children = []
    for lo, hi in ((leaf.lower, lo_hi), (hi_lo, leaf.upper)):
        c = leaf_bounds(platform, lo, hi)
        children.append(replace(
            c, regular=c.regular or leaf.regular,
            JinvT_abs=np.minimum(c.JinvT_abs, leaf.JinvT_abs), Y_abs=np.minimum(c.Y_abs, leaf.Y_abs),
            JinvT_lower=np.maximum(c.JinvT_lower, leaf.JinvT_lower), JinvT_upper=np.minimum(c.JinvT_upper, leaf.JinvT_upper),
            A_lower=np.maximum(c.A_lower, leaf.A_lower), A_upper=np.minimum(c.A_upper, leaf.A_upper)))
    return children[0], children[1]


def scaled_width(leaf: LeafBounds, scale: np.ndarray) -> float:
    return float(np.max((leaf.upper - leaf.lower) * scale))


@dataclass(frozen=True)
class BoxEnclosure:
    """Gain-independent proven bounds over a box, leaf by leaf (n leaves).

    Attributes
    ----------
    lower, upper : ndarray, shape (6,) [m, rad]
        The box.
    leaves : ndarray, shape (n, 2, 6) [m, rad]
        Each leaf's lower and upper corner; the leaves tile the box.
    JinvT_abs : ndarray, shape (n, 6, 6)
        Floats >= ``|J^-T|`` over each leaf (``inf`` on a leaf not proven regular).
    Y_abs : ndarray, shape (n, 6, 3) [N/kg]
        Floats >= ``|Y|`` over each leaf.
    centre_JinvT_abs, centre_Y_abs : ndarray, shapes (n, 6, 6), (n, 6, 3)
        The same at each leaf's centre, in floats (values, not bounds: for the lower estimate).
    singular_leaf : ndarray, shape (2, 6), or None
        The smallest leaf that could not be proven free of singular poses, if any.
    seconds : float
        Wall time spent enclosing [s].
    JinvT_lower, JinvT_upper : ndarray, shape (n, 6, 6)
        Floats bounding J^-T over each leaf from below and above, entrywise (``-inf``, ``inf`` on a
        leaf not proven regular).
    A_lower, A_upper : ndarray, shape (n, 6, 3) [N/kg]
        The same for the holding-force map ``A = J^-T Y``.
    centre_JinvT, centre_A : ndarray, shapes (n, 6, 6), (n, 6, 3)
        J^-T and A at each leaf's centre, in floats (values, not bounds).
    """

    lower: np.ndarray
    upper: np.ndarray
    leaves: np.ndarray
    JinvT_abs: np.ndarray
    Y_abs: np.ndarray
    centre_JinvT_abs: np.ndarray
    centre_Y_abs: np.ndarray
    singular_leaf: np.ndarray | None
    seconds: float
    JinvT_lower: np.ndarray
    JinvT_upper: np.ndarray
    A_lower: np.ndarray
    A_upper: np.ndarray
    centre_JinvT: np.ndarray
    centre_A: np.ndarray

    @property
    def n_leaves(self) -> int:
        return int(self.leaves.shape[0])

    @property
    def centres(self) -> np.ndarray:
        """Leaf centres, shape (n, 6) [m, rad]."""
        return 0.5 * (self.leaves[:, 0] + self.leaves[:, 1])

    def subset(self, keep: np.ndarray) -> BoxEnclosure:
        """The leaves selected by ``keep`` (a boolean mask or indices over the n leaves), every
        per-leaf array with them; the box, ``singular_leaf`` and ``seconds`` are kept as they are."""
        per_leaf = {f.name: getattr(self, f.name)[keep] for f in fields(self) if f.name in ("leaves",) + _PER_LEAF}
        return replace(self, **per_leaf)


#: The fields of :class:`BoxEnclosure` that hold one entry per leaf, and of :class:`LeafBounds` they stack.
_PER_LEAF = ("JinvT_abs", "Y_abs", "centre_JinvT_abs", "centre_Y_abs", "JinvT_lower", "JinvT_upper", "A_lower",
             "A_upper", "centre_JinvT", "centre_A")


def enclosure_from_leaves(lower, upper, leaves: list[LeafBounds], scale: np.ndarray, seconds: float) -> BoxEnclosure:
    """Stack leaves into a :class:`BoxEnclosure` (leaves in a deterministic order: by corner)."""
    leaves = sorted(leaves, key=lambda lf: tuple(lf.lower) + tuple(lf.upper))
    irregular = [lf for lf in leaves if not lf.regular]
    singular = None
    if irregular:
        worst = min(irregular, key=lambda lf: (scaled_width(lf, scale), lf.centre_sigma_min))
        singular = np.stack([worst.lower, worst.upper])
    return BoxEnclosure(
        lower=np.array(lower, float), upper=np.array(upper, float),
        leaves=np.stack([np.stack([lf.lower, lf.upper]) for lf in leaves]),
        singular_leaf=singular, seconds=float(seconds),
        **{name: np.stack([getattr(lf, name) for lf in leaves]) for name in _PER_LEAF})


def enclose_feedforward(platform: Platform, qd_lower, qd_upper, qd_dot_lower, qd_dot_upper, qd_ddot_lower,
                        qd_ddot_upper) -> np.ndarray:
    """A proven box of the feedforward wrench ``ff = M(q_d) q_d'' + C(q_d, q_d') q_d'`` over boxes of
    the reference's pose, velocity and acceleration.

    The model is an exact Lagrangian system (:mod:`stewart.dynamics.model`), so its bias force, which
    the law adds with ``feedforward = "reference"`` (:mod:`stewart.control.tracking`), is
    ``C(q, v) v`` with C from the Christoffel symbols of M (:mod:`stewart.dynamics.christoffel`):

        h_k(q, v) = sum_i (d_i M_ki - d_k M_ii / 2) v_i^2 + sum_(i<j) (d_i M_kj + d_j M_ki - d_k M_ij) v_i v_j,

    a quadratic form in v whose coefficients come from M's partial derivatives ``d_i M`` over the pose
    box. Both M and its partials are the leaf enclosures of :mod:`.inertia` (the model's
    ``_mass_matrix`` written out on sparse dual numbers of balls, :func:`.ball_model.ball_mass_matrix`,
    intersected with its mean-value form), and ``v_i^2``
    is a ball square (never below zero). Evaluating the Kane form of the bias force on balls instead
    loses every digit to cancellation (about 40 times the true range at 0.1 m/s). The box holds ff
    for every combination of a pose, a velocity and an acceleration in the three boxes; its excess
    width is first order in the boxes' widths: cover a path with small boxes for a tight bound.

    Parameters
    ----------
    platform : Platform
        The controller's model.
    qd_lower, qd_upper : array_like, shape (6,) [m, rad]
    qd_dot_lower, qd_dot_upper : array_like, shape (6,) [m/s, rad/s]
    qd_ddot_lower, qd_ddot_upper : array_like, shape (6,) [m/s^2, rad/s^2]

    Returns
    -------
    ndarray, shape (2, 6) [N, N m]
        ``[lower; upper]``, floats rounded outward (``-inf``, ``inf`` where nothing is bounded, e.g.
        a box that reaches gimbal lock).

    Raises
    ------
    ValidationError
        If ``platform`` is not a Platform, or a box is not six finite numbers a side with
        lower <= upper (named ``qd``, ``qd_dot`` or ``qd_ddot``).
    """
    from .inertia import mass_enclosure  # the leaf enclosures of M; inertia imports this module
    if not isinstance(platform, Platform):
        raise ValidationError("platform", type(platform).__name__, "a stewart.Platform", "enclose_feedforward")
    (q_lo, q_hi), (v_lo, v_hi), (a_lo, a_hi) = (
        check_box(lo, hi, name, "enclose_feedforward")
        for name, lo, hi in (("qd", qd_lower, qd_upper), ("qd_dot", qd_dot_lower, qd_dot_upper),
                             ("qd_ddot", qd_ddot_lower, qd_ddot_upper)))
    M, _, D, _ = mass_enclosure(platform, q_lo, q_hi)
    v, a = box_balls(v_lo, v_hi), box_balls(a_lo, a_hi)
    ff = M.dot(a)
    for k in range(6):
        for i in range(6):
            ff[k] += (D[i][k, i] - D[k][i, i] / 2) * v[i] ** 2
            for j in range(i + 1, 6):
                ff[k] += (D[i][k, j] + D[j][k, i] - D[k][i, j]) * (v[i] * v[j])
    return np.stack([lower_bound(ff), upper_bound(ff)])
