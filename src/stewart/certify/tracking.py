"""The certified tube along a reference: the continuous-time loop (23) tracking q_d(t).

With a moving reference the laws (17) read the error ``e = q - q_d(t)`` and its rate ``e' = q' - q_d'(t)``
(:mod:`stewart.control.controllers`), and ``feedforward = "reference"`` adds ``ff = M(q_d) q_d'' +
C(q_d, q_d') q_d'`` of the controller's model. V (24) with e in place of dq and e' in place of q' is the
function this chain bounds (docs/certify.md, "Tracking a reference"). Along the closed loop, with the
Christoffel C of the plant (``C(q, a) b = C(q, b) a``, ``M'(v) = C(q, v) + C(q, v)^T``),

    M e'' = -C(q, q') e' - C(q, q_d') e' + Y phi~ - LP1 T - LP2 S - LD D + delta,
    delta = ff - M(q) q_d'' - C(q, q_d') q_d',

and V' is the set point's (30) with e and e' in place of dq and q' (its chi is ``chi(e') <= xi_chi ||e'||^2``, with
xi_chi proven for errors that do not depend on the pose: :func:`tracking_xi_chi`), plus what the moving reference
adds. ``eps T^T (M'(q') - C(q, q')) e' = eps T^T C(q, q')^T e'`` splits along ``q' = e' + q_d'`` into chi's part and
``eps T^T C_d^T e'`` (``C_d = C(q, q_d')``), and ``z^T M e''`` holds ``-z^T C_d e'``; together

    -e'^T C_d e' + eps T^T (C_d^T - C_d) e' + z^T delta:

* ``-e'^T C_d e' = -e'^T M'(q_d') e' / 2 <= c_M ||e'||^2 / 2`` with ``c_M >= sum_k ||dM/dq_k|| |q_d'_k|``: it is
  taken from the damping margin (link "V' <= 0 on the sublevel set");
* with ``e' = z - eps T`` and ``T^T (C_d^T - C_d) T = 0`` (a skew form), ``eps T^T (C_d^T - C_d) e' =
  z^T eps (C_d - C_d^T) T``: it joins delta in a force ``f = delta + eps (C_d - C_d^T) T`` acting on z, with
  ``||C_d - C_d^T||_2 <= 2 ||n|| ||q_d'||`` (:func:`coriolis_norm`);
* ``z^T f <= sqrt(2 V) ||f|| / sqrt(m_low)`` (``z^T M z <= 2 V`` and ``lambda_min(M) >= m_low``).

So ``V' <= sqrt(2 V) s`` with ``s = sup ||f|| / sqrt(m_low)`` (plus the disturbance windows' speeds), and
``sqrt(V(t)) <= sqrt(V(0)) + s t / sqrt(2) + growth`` for t in [0, duration]: the tube's level.

The tube covers the path by windows of time (:func:`path_windows`), each with the proven bounds of q_d, q_d' and
q_d'' over it (:func:`~.reference.reference_bounds`); the region of window k is its box of q_d widened by the tube's
half-width w, and every constant is proven over each window's region as the set point's chain proves it over R.
While ``|e_i| < w_i`` the pose lies in the region of the current window, so the invariance argument is the set
point's with e in place of dq (docs/certify.md).

The verdict is about the sampled-data loop the simulator runs: the law reads q_d(t_k), q_d'(t_k) and ff(t_k) at each
sample and holds them. On the tube the chain proves, the sampled-data links of :mod:`.sampled` and :mod:`.decay` run
with the reference's terms (:func:`reference_hold`: the held feedforward ``|ff(t) - ff(t_k)| <= o + rho (t - t_k)``,
the error's acceleration ``||q''|| + ||q_d''||``, the pose's speed ``|e'| + |q_d'|``) in the tube's constants
(:func:`_tracking_tube`), and the reference's force ``z^T f <= sqrt(2 V) s`` joins the disturbances' growth over
[0, duration]. Both links are about [0, duration] here (:func:`_tracking_sampled_link`); where neither closes the tube
is raised to the better level and proven again, as for a set point.
"""

from __future__ import annotations

import contextlib
import math
import pickle
import time
from collections import deque
from dataclasses import dataclass, replace

import numpy as np
from flint import arb

from ..analysis.theorem import chi_matrix
from ..control import lookup
from ..control.gains import BoundedGains
from ..dynamics.model import _bias_forces
from ..simulation import Scenario, build_controller
from ..trajectory import Reference, ReferenceBounds
from .arb import ball_lower, ball_upper, box_balls, upper_abs
from .bound import Certificate, _certificate, force_bound
from .decay import DecayLevel, decay_level, decay_rate
from .decrease import (
    condition1_margin,
    dissipation_margin,
    disturbance_growth,
    effective_gains,
    lyapunov_start_upper,
    speed_bound,
    sublevel_radius,
)
from .dual import dual_box
from .enclose import enclose_feedforward
from .envelope import (
    FIRST_GROWTH,
    LEVEL_MARGIN,
    REGION_GROWTH,
    SAMPLED_LINK,
    UNBOUNDED_VIOLATION,
    Envelope,
    Link,
    _continuous_holds,
    _decay_text,
    _envelope,
    _initial_halfwidth,
    _link,
    _proven_mass,
    _sampled_link,
    _strict,
    raised_level,
    scenario_assumptions,
)
from .inertia import _bisect, _finite, _split_scores, mass_enclosure, symmetric_ball_spectrum
from .noise import law_noise_bound, noisy_box, update_noise_bound
from .reference import reference_bounds
from .region import (
    disturbance_speed,
    grid_leaves,
    leg_length_bounds,
    legs_within_stroke,
    mass_partial_norms,
    stroke_text,
)
from .sampled import SampledLevel, TubeConstants, jacobian_partials, largest_period, regressor_partials, sampled_level
from .structure import structure_mass_bounds
from .ultimate import continuous_level

__all__ = [
    "MAX_WINDOWS",
    "WIDEN",
    "WINDOW_GRID",
    "PATH_FRACTION",
    "PathWindow",
    "ReferenceHold",
    "TrackingPath",
    "certify_tracking",
    "coriolis_norm",
    "path_windows",
    "reference_hold",
    "residual_norm",
    "tracking_start_upper",
    "tracking_xi_chi",
]

#: Most windows of time the path is cut into.
MAX_WINDOWS = 64
#: Leaves per axis of the grid each window's region is cut into for its residual and ``||dM/dq_k||`` (the set point's
#: chain cuts R in 2 per axis). A window's region is its box of q_d widened by the tube: thin, so one leaf loses
#: little. On `simulator` (TCAC, 64 windows) 1 per axis gave a tube of 4.9 mm and |tau_i| <= 6910 N in 29 s of CPU;
#: 2 per axis, 4.1 mm and 6208 N in 379 s.
WINDOW_GRID = 1
#: How much wider than the tube (plus the noise) the regions are made when the tube did not fit them. Each round
#: proves every window's constants again; a region a quarter wider than the tube that overflowed it often holds the
#: next one. On `simulator`, against 5 %: AC two rounds instead of three (17 s of CPU instead of 31 s, its tube 4.8 mm
#: either way); TCAC three either way (29 s; its tube 5.3 mm instead of 4.9 mm, over the wider regions).
WIDEN = 0.25
#: A window is halved while its box of q_d is wider than this fraction of the tube's first half-width on some axis.
PATH_FRACTION = 0.25


@dataclass(frozen=True)
class PathWindow:
    """One window of time of the path and what is proven over it.

    Attributes
    ----------
    bounds : ReferenceBounds
        Proven bounds of q_d, q_d', q_d'' over ``[bounds.t0, bounds.t1]`` (rows 0-2) [m, rad] / s^n.
    region : (ndarray (6,), ndarray (6,))
        The window's box of q_d widened by the tube's half-width w [m, rad]: the constants' region.
    m_low, m_bar, xi_chi : float
        Proven over the region (``xi_chi`` NaN when eps = 0: not needed).
    skew : float
        ``>= ||C(q, q_d') - C(q, q_d')^T||_2`` for every q of the region and q_d' of the window [kg/s, mixed].
    mdot : float
        ``c_M >= ||M'(q_d')||_2 = ||sum_k dM/dq_k q_d'_k||_2`` [kg/s, mixed].
    residual : float
        ``>= ||delta||_2``, ``delta = ff - M(q) q_d'' - C(q, q_d') q_d'`` [N, N m mixed].
    force : Certificate or None
        The force certificate over the window's sublevel box (None when the chain stopped before it).
    """

    bounds: ReferenceBounds
    region: tuple
    m_low: float
    m_bar: float
    xi_chi: float
    skew: float
    mdot: float
    residual: float
    force: Certificate | None = None

    def to_dict(self) -> dict:
        fin = lambda x: float(x) if np.isfinite(x) else None  # noqa: E731
        return {
            "t0": self.bounds.t0,
            "t1": self.bounds.t1,
            "region": {"lower": self.region[0].tolist(), "upper": self.region[1].tolist()},
            "m_low": fin(self.m_low),
            "m_bar": fin(self.m_bar),
            "xi_chi": fin(self.xi_chi),
            "skew": fin(self.skew),
            "mdot": fin(self.mdot),
            "residual": fin(self.residual),
            "force_bound": fin(float(np.max(self.force.upper))) if self.force is not None else None,
        }


@dataclass(frozen=True)
class TrackingPath:
    """The path's windows and the reference's share of V's growth.

    Attributes
    ----------
    reference : dict
        The reference's description (``Reference.describe``).
    feedforward : str
        The controller's ``feedforward`` ("none" or "reference").
    windows : tuple of PathWindow
    speed : float
        ``s >= sup ||f|| / sqrt(m_low)``, the reference's growth rate of sqrt(V) times sqrt(2) [sqrt(J)/s].
    hold : ReferenceHold or None
        What the zero-order hold adds along the reference (the sampled-data links' reference terms).
    """

    reference: dict
    feedforward: str
    windows: tuple
    speed: float
    hold: ReferenceHold | None = None

    def to_dict(self) -> dict:
        return {
            "reference": self.reference,
            "feedforward": self.feedforward,
            "speed": self.speed,
            "windows": [w.to_dict() for w in self.windows],
            "hold": self.hold.to_dict() if self.hold is not None else None,
        }


def path_windows(
    reference: Reference, duration: float, halfwidth: np.ndarray, max_windows: int = MAX_WINDOWS
) -> list[ReferenceBounds]:
    """Windows of time covering [0, ``duration``] [s], each with its proven bounds of q_d, q_d', q_d''.

    Breadth first, a window is halved while its box of q_d is wider than :data:`PATH_FRACTION` times
    ``halfwidth`` (6,) [m, rad] on some axis, until ``max_windows`` windows exist. Sorted by time."""
    pending, done = deque([(0.0, float(duration))]), []
    while pending:
        t0, t1 = pending.popleft()
        b = reference_bounds(reference, t0, t1, order=2)
        wide = np.any(b.upper[0] - b.lower[0] > PATH_FRACTION * np.asarray(halfwidth, float))
        if wide and t1 > t0 and len(done) + len(pending) + 2 <= max_windows:
            mid = 0.5 * (t0 + t1)
            pending.extend([(t0, mid), (mid, t1)])
        else:
            done.append(b)
    return sorted(done, key=lambda b: b.t0)


def _start_rate_text(pb) -> str:
    """How the start's e'(0) was taken, for the link's text."""
    return "-q_d'(0)" if not np.any(pb.qdot0 != 0) else "q'(0) - q_d'(0)"


def _abs_max(lower, upper) -> np.ndarray:
    """Floats ``>= max(|lower|, |upper|)`` entrywise (exact: a float's magnitude is a float)."""
    return np.maximum(np.abs(np.asarray(lower, float)), np.abs(np.asarray(upper, float)))


def _norm_upper(values) -> arb:
    """A ball whose upper end bounds the 2-norm of a vector of non-negative floats."""
    return sum((arb(float(x)) ** 2 for x in values), arb(0)).sqrt()


def coriolis_norm(partial_norms: np.ndarray, velocity: np.ndarray) -> tuple[float, float]:
    """Upper bounds of ``||M'(v)||_2`` and ``||C(q, v) - C(q, v)^T||_2`` from ``n_k >= ||dM/dq_k||_2`` (6,) and
    ``|v| <= velocity`` (6,) [m/s, rad/s].

    ``M'(v) = sum_k v_k dM/dq_k``, so ``||M'(v)|| <= c_M = sum_k n_k |v_k|``. The Christoffel C,
    ``C_kj = sum_i (d_j M_ki + d_i M_kj - d_k M_ij) v_i / 2``, has ``C_kj - C_jk = ((d_j M) v)_k - ((d_k M) v)_j``:
    the matrix whose column j is ``(d_j M) v`` minus its transpose, each of Frobenius norm at most ``||n|| ||v||``,
    so ``||C - C^T|| <= 2 ||n|| ||v||``. Returns floats rounded up."""
    n, v = (np.asarray(x, float) for x in (partial_norms, velocity))
    if not (np.all(np.isfinite(n)) and np.all(np.isfinite(v))):
        return math.inf, math.inf
    c_M = sum((arb(float(a)) * arb(float(b)) for a, b in zip(n, v)), arb(0))
    return ball_upper(c_M), ball_upper(2 * _norm_upper(n) * _norm_upper(v))


def residual_norm(model, plant, region, bounds: ReferenceBounds, feedforward: bool, halfwidth=None) -> float:
    """A float ``>= ||ff - M(q) q_d'' - C(q, q_d') q_d'||_2`` for every q of ``region`` (the plant's M and C) and every
    q_d, q_d', q_d'' of ``bounds`` (ff the model's, zero without feedforward) [N, N m mixed].

    Both wrenches are boxes from :func:`~.enclose.enclose_feedforward` (the Christoffel form on the leaf enclosures
    of M), the plant's over each leaf of a grid on the region, the model's over the window's box of q_d; their
    difference is the box of differences of their ends. With the feedforward of a model that is the plant, the
    inertial parts nearly cancel and that box loses it: ``(M(q_d) - M(q)) q_d''`` is then bounded by the mean-value
    theorem along the segment from q to q_d(t) (inside the region, a box), ``|(M(q_d) - M(q)) q_d''|_i <= sum_k w_k
    sum_j max |dM_ij/dq_k| |q_d''_j|`` with ``w_k >= |q_k - q_d,k|`` for every q of the region and q_d of the
    window. The bias parts ``h(q_d, q_d') - h(q, q_d')`` (``h = C v``) are bounded the same way, ``sum_k w_k sup
    |dh_i/dq_k|`` with the partials enclosed over the region and the window's box of q_d' (:func:`_bias_slope`),
    or, where that enclosure is not finite, as a difference of boxes; the smallest of the bounds holds.

    ``halfwidth`` (6,), when given, is a bound of the error at the same time, ``|q(t) - q_d(t)| <= halfwidth``
    (the tube the chain proves, inside the region): the mean-value forms then take ``w = halfwidth``, since M, h
    and the acceleration are read at the same t. Without it, ``w`` is the distance from any q of the region to any
    q_d of the window's box, which holds for every pair."""
    vel, acc = (bounds.lower[1], bounds.upper[1]), (bounds.lower[2], bounds.upper[2])
    ff = enclose_feedforward(model, bounds.lower[0], bounds.upper[0], *vel, *acc) if feedforward else np.zeros((2, 6))
    # the region is cut into the grid the mass partials use (their leaf enclosures are shared): one leaf
    # over the whole region loses most of M's signs
    leaves = list(grid_leaves(*region, WINDOW_GRID))
    same = feedforward and pickle.dumps(model) == pickle.dumps(plant)
    if same:
        still = (np.zeros(6), np.zeros(6))
        bias_ff = enclose_feedforward(model, bounds.lower[0], bounds.upper[0], *vel, *still)
        dM = np.max([upper_abs(mass_enclosure(plant, lo, hi)[2]) for lo, hi in leaves], axis=0)  # (6, 6, 6)
        w = np.nextafter(
            np.maximum(bounds.upper[0] - region[0], region[1] - bounds.lower[0]) if halfwidth is None
            else np.asarray(halfwidth, float),
            math.inf,
        )
        a = _abs_max(*acc)
        inertia = [
            sum((arb(float(w[k])) * arb(float(dM[k, i, j])) * arb(float(a[j])) for k in range(6) for j in range(6)), arb(0))
            for i in range(6)
        ]
        # the segment from q to q_d lies in the region (a box holding the window's box of q_d)
        slope = _bias_slope(plant, *region, *vel, w)
    worst = 0.0
    for lo, hi in leaves:
        inertial = enclose_feedforward(plant, lo, hi, *vel, *acc)
        if not (np.all(np.isfinite(inertial)) and np.all(np.isfinite(ff))):
            return math.inf
        leaf = ball_upper(_norm_upper(_difference_ends(ff, inertial)))
        if same:
            bias = enclose_feedforward(plant, lo, hi, *vel, *still)
            coriolis = _difference_ends(bias_ff, bias)
            if slope is not None:
                coriolis = np.minimum(coriolis, slope)
            ends = [ball_upper(m + arb(float(b))) for m, b in zip(inertia, coriolis)]
            leaf = min(leaf, ball_upper(_norm_upper(ends)))
        worst = max(worst, leaf)
    return worst


def _difference_ends(a: np.ndarray, b: np.ndarray) -> list[float]:
    """Per entry, a float ``>= |x - y|`` for x in the box ``a`` and y in ``b`` (each (2, n) [lower; upper])."""
    return [
        max(abs(ball_lower(arb(float(a0)) - arb(float(b1)))), abs(ball_upper(arb(float(a1)) - arb(float(b0)))))
        for a0, a1, b0, b1 in zip(a[0], a[1], b[0], b[1])
    ]


@dataclass(frozen=True)
class ReferenceHold:
    """What the zero-order hold adds along a reference: the law reads q_d, q_d' and ff at t_k and holds them.

    Attributes
    ----------
    rate : ndarray, shape (6,)
        ``>= |q_d'_m|`` over [0, duration] [m/s, rad/s]: the pose's speed is at most the error's plus this.
    acceleration : float
        ``>= ||q_d''||_2`` over [0, duration] [m/s^2, rad/s^2 mixed]: ``||e''|| <= ||q''|| + acceleration``.
    feedforward : ndarray, shape (6,) or None
        ``>= |ff_j|`` over the path [N, N m] (None without feedforward).
    hold : ndarray, shape (2, 6) or None
        ``|ff_j(t) - ff_j(t_k)| <= hold[0, j] + hold[1, j] (t - t_k)`` for ``t_k <= t <= t_k + T_c`` [N, N/s]
        (None without feedforward).
    """

    rate: np.ndarray
    acceleration: float
    feedforward: np.ndarray | None
    hold: np.ndarray | None

    def to_dict(self) -> dict:
        rows = lambda x: None if x is None else np.asarray(x, float).tolist()  # noqa: E731
        return {
            "rate": rows(self.rate),
            "acceleration": self.acceleration,
            "feedforward": rows(self.feedforward),
            "hold_offset": rows(None if self.hold is None else self.hold[0]),
            "hold_rate": rows(None if self.hold is None else self.hold[1]),
        }


def reference_hold(model, bounds: list[ReferenceBounds], control_period: float, feedforward: bool) -> ReferenceHold:
    """The proven bounds of what the hold adds along a reference (:class:`ReferenceHold`), from the windows'
    ``bounds`` of order 3 (q_d and its first three derivatives over each window; together they cover [0, duration]).

    Between samples the law holds ``ff(t_k)``, ``ff = M(q_d) q_d'' + h(q_d, q_d')`` of the ``model``
    (``h(q, v) = C(q, v) v``, Christoffel C), where the continuous-time law would apply ``ff(t)``. With
    ``s = t - t_k``, ``v = q_d'(t)``, ``u = q_d'(t_k)``, and q_d's path in the windows' boxes of q_d:

    * ``M(q_d(t)) q_d''(t) - M(q_d(t_k)) q_d''(t_k) = M(q_d(t)) (q_d''(t) - q_d''(t_k)) + (M(q_d(t)) - M(q_d(t_k)))
      q_d''(t_k)``: at most ``(m_bar ||q_d'''|| + sum_k n_k |q_d'_k| ||q_d''||) s`` (``M(q_d(t)) - M(q_d(t_k))`` is the
      integral of ``M'(q_d')`` along q_d's path, ``||M'(v)|| <= sum_k n_k |v_k|``, ``n_k >= ||dM/dq_k||``);
    * ``h(q, v) - h(q, u) = C(q, v + u) (v - u)`` (C's symmetry ``C(q, a) b = C(q, b) a``), and
      ``C(q, w) x = (M'(w) x + M'(x) w - [w^T (dM/dq_k) x]_k) / 2`` gives ``||C(q, w)|| <= 3 ||n|| ||w|| / 2``: at most
      ``3 ||n|| ||q_d'|| ||q_d''|| s``;
    * ``h(q_d(t), u) - h(q_d(t_k), u)``, by the mean-value theorem along q_d's path: at most
      ``s sum_k sup |dh_j/dq_k| |q_d'_k|``, the partials enclosed over the box of q_d and q_d' of this window and of
      the windows a period before it (Kane's bias force of the model on dual numbers of balls, :mod:`.dual`, the
      velocity a ball). Where that enclosure is not finite, both values lie in the box of h over those boxes
      (:func:`~.enclose.enclose_feedforward` with zero acceleration), and the difference is at most its width per
      axis, which does not shrink with the period.

    A component of a vector is at most its 2-norm, so ``hold[1, j]`` is the sum of the first two slopes on every
    axis plus the third's, and ``hold[0]`` the widths (zero where the third slope is finite). Every number is rounded
    outward (balls, or proven floats)."""
    rate = np.max([_abs_max(b.lower[1], b.upper[1]) for b in bounds], axis=0)
    acc = np.max([_abs_max(b.lower[2], b.upper[2]) for b in bounds], axis=0)
    acceleration = ball_upper(_norm_upper(acc))
    if not feedforward:
        return ReferenceHold(rate, acceleration, None, None)
    jerk = np.max([_abs_max(b.lower[3], b.upper[3]) for b in bounds], axis=0)
    boxes = [
        enclose_feedforward(model, b.lower[0], b.upper[0], b.lower[1], b.upper[1], b.lower[2], b.upper[2]) for b in bounds
    ]
    wrench = np.max([_abs_max(*box) for box in boxes], axis=0)
    n = np.max([mass_partial_norms(model, b.lower[0], b.upper[0], 1) for b in bounds], axis=0)
    m_bar = max(structure_mass_bounds(model, b.lower[0], b.upper[0]).m_bar for b in bounds)
    c_M = sum((arb(float(a)) * arb(float(v)) for a, v in zip(n, rate)), arb(0))
    qd1, qd2, qd3, nn = (_norm_upper(x) for x in (rate, acc, jerk, n))
    slope = ball_upper(arb(float(m_bar)) * qd3 + c_M * qd2 + 3 * nn * qd1 * qd2)
    widths, slopes = np.zeros(6), np.zeros(6)
    for b in bounds:
        # t_k may lie in a window up to a period before t's
        near = [c for c in bounds if c.t1 >= b.t0 - control_period and c.t0 <= b.t1]
        lo_q, hi_q = np.min([c.lower[0] for c in near], axis=0), np.max([c.upper[0] for c in near], axis=0)
        lo_v, hi_v = np.min([c.lower[1] for c in near], axis=0), np.max([c.upper[1] for c in near], axis=0)
        moving = _bias_slope(model, lo_q, hi_q, lo_v, hi_v, _abs_max(lo_v, hi_v))
        if moving is not None:
            slopes = np.maximum(slopes, moving)
            continue
        bias = enclose_feedforward(model, lo_q, hi_q, lo_v, hi_v, np.zeros(6), np.zeros(6))
        widths = np.maximum(widths, [ball_upper(arb(float(hi)) - arb(float(lo))) for lo, hi in zip(*bias)])
    rows = [ball_upper(arb(slope) + arb(float(x))) for x in slopes]
    return ReferenceHold(rate, acceleration, wrench, np.array([widths, rows]))


def _bias_slope(model, lo_q, hi_q, lo_v, hi_v, rate) -> np.ndarray | None:
    """Floats (6,) ``>= sum_k |dh_j/dq_k| rate_k`` for every q in [lo_q, hi_q] and velocity u in [lo_v, hi_v]
    (``h(q, u)`` Kane's bias force of ``model``, :func:`~stewart.dynamics.model.bias_forces`) [N/s, N m/s], or None
    when an enclosure is not finite: the partials on dual numbers of balls in q, u a ball constant."""
    u = box_balls(lo_v, hi_v)
    h = _bias_forces(model, dual_box(box_balls(lo_q, hi_q)), u)
    out = np.empty(6)
    for j in range(6):
        x = sum((abs(g) * arb(float(r)) for g, r in zip(h[j].der, rate)), arb(0))
        if not x.is_finite():
            return None
        out[j] = ball_upper(x)
    return out


def _path_partials(pb, windows) -> tuple:
    """J's and Y's bounds and the norms of dM/dq over the windows' regions (the larger of the model's and the
    plant's, the worst window). Between two samples the pose moves inside the windows' regions, so the mean-value
    theorem along that motion (not along a segment) holds with these bounds."""
    parts = []
    same = pickle.dumps(pb.model) == pickle.dumps(pb.plant)  # a model that is the plant: its bounds once
    for win in windows:
        lo, hi = win.region
        Jm, DJm = jacobian_partials(pb.model, lo, hi)
        Jp, DJp = (Jm, DJm) if same else jacobian_partials(pb.plant, lo, hi)
        Ym, DYm = regressor_partials(pb.model, lo, hi)
        Yp, DYp = (Ym, DYm) if same else regressor_partials(pb.plant, lo, hi)
        n = mass_partial_norms(pb.plant, lo, hi, 1)
        parts.append((np.maximum(Jm, Jp), np.maximum(DJm, DJp), np.maximum(Ym, Yp), np.maximum(DYm, DYp), n))
    return tuple(np.max([p[k] for p in parts], axis=0) for k in range(5))


def _tracking_tube(pb, nums: dict, m_low: float, speeds, hold: ReferenceHold, partials) -> TubeConstants:
    """The sampled-data links' tube along the reference (:mod:`.sampled`'s constants over the path's windows).

    The pose's speed is the error's bound plus ``|q_d'|`` (it bounds the error's rate too); the reference's share of
    V's growth, ``sqrt(V)`` growing by at most ``s / sqrt(2)`` a second (``z^T f <= sqrt(2 V) s``), joins the
    disturbances' ``D`` over [0, duration], in the same form as theirs."""
    V_bar = float(nums["V_bar"])
    zeta = ball_upper((2 * arb(V_bar) / arb(float(m_low))).sqrt())
    speed = np.array([ball_upper(arb(float(v)) + arb(float(q))) for v, q in zip(nums["speed"], hold.rate)])
    d = np.max([np.abs(f) for _, _, f in pb.windows], axis=0) if pb.windows else np.zeros(6)
    D = sum(((arb(float(b)) - arb(float(a))) * arb(float(s)) for (a, b, _), s in zip(pb.windows, speeds)), arb(0))
    nums["window_growth"] = ball_upper(D)
    D += arb(float(nums["ref_speed"])) * arb(float(pb.duration))
    Jbar, DJ, Ybar, DY, n = partials
    return TubeConstants(
        V_bar,
        np.asarray(nums["radius"], float),
        speed,
        zeta,
        np.asarray(nums["force"].upper, float),
        float(m_low),
        n,
        Jbar,
        DJ,
        Ybar,
        DY,
        d,
        ball_upper(D),
        feedforward=hold.feedforward,
        reference_acceleration=hold.acceleration,
        reference_hold=hold.hold,
        reference_rate=np.asarray(hold.rate, float),
        reference_residual=float(nums["ref_residual"]),
        error_speed=np.asarray(nums["speed"], float),
    )


def _tracking_decay(pb, tube: TubeConstants, nums: dict, m_bar: float, xi: float, c_M: float, start, law_error=None,
                    update_error=None):
    """The decay link's level as a function of the control period on the tracking tube (:func:`.decay.decay_level`).

    Its rate is proven with the error's speed bound, and with the reference's ``-e'^T C_d e' <= c_M ||e'||^2 / 2``
    taken from the velocity dissipation as the link "V' <= 0" takes it: ``eps xi_chi`` becomes ``eps xi_chi +
    c_M / 2``. The reference's force ``||f|| <= F`` acts at every time and joins the perturbation (``persistent``), so
    the dissipation absorbs it and the level does not grow with the duration; ``D`` keeps the disturbance windows'
    growth only. The level still holds over [0, duration], not after (the reference's bounds are proven there)."""
    g = pb.gains
    xi_eff = ball_upper(arb(float(xi)) + arb(float(c_M)) / (2 * arb(float(g.epsilon)))) if g.epsilon > 0 else 0.0
    rates = decay_rate(g, m_bar, xi_eff, tube.radius, nums["speed"])  # eps = 0: no rate, the link cannot close
    V0x = ball_upper(tracking_start_upper(g, m_bar, pb.q0, start, np.zeros(3), pb.qdot0))
    phi_true = None if pb.m_top_range is not None else np.asarray(pb.plant.phi, float)
    # the reference's force acts at every time: the dissipation absorbs it (decay_level's `persistent`), so the
    # tube's D keeps the disturbance windows' growth only
    windows = replace(tube, disturbance=nums["window_growth"])
    return lambda period: decay_level(g, windows, m_bar, xi, V0x, period, phi_true=phi_true, phi_tilde0=pb.phi_tilde0,
                                      rates=rates, persistent=nums["ref_force"], state_hold=True, law_error=law_error,
                                      update_error=update_error)


def _tracking_noise(pb, tube: TubeConstants, nums: dict, windows) -> tuple:
    """``(law_error (6,) [N, N m], update_error (3,))`` from the sensor's uniform noise over the tube around the path
    (:func:`.noise.law_noise_bound`, :func:`.noise.update_noise_bound` over the hull of the windows' boxes of poses,
    with the error's radius and speed: the laws' terms read e = q - q_d(t) and e' = q' - q_d'(t), which the noise
    moves as it moves q and q'), or ``(None, None)`` for exact measurements. The feedforward reads the reference
    only, not the sensor."""
    if not (np.any(pb.noise_q > 0) or np.any(pb.noise_qdot > 0)):
        return None, None
    r = np.asarray(nums["radius"], float)
    boxes = [(np.maximum(win.bounds.lower[0] - r, win.region[0]), np.minimum(win.bounds.upper[0] + r, win.region[1]))
             for win in windows]
    lo, hi = np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)
    law = law_noise_bound(pb.model, pb.gains, lo, hi, pb.noise_q, pb.noise_qdot, radius=r, speed=tube.error_rate,
                          force=tube.force)
    update = update_noise_bound(pb.model, pb.gains, lo, hi, pb.noise_q, pb.noise_qdot, float(tube.zeta), radius=r)
    return law, update


def _tracking_sampled_link(s: SampledLevel, d: DecayLevel) -> Link:
    """The sampled-data link along a reference, over [0, duration]: it holds when the growth bound (:mod:`.sampled`)
    or the dissipation bound (:mod:`.decay`, here over [0, duration] only) keeps V below the tube's level."""
    link = _sampled_link(s)
    if link.holds:
        return link
    text = f"by the loop's dissipation over [0, {s.duration:g}] s: {_decay_text(d)}"
    if d.holds:
        return _link(SAMPLED_LINK, _strict(d.level / d.candidate - 1.0), f"at T_c = {s.period * 1e3:g} ms, {text}")
    ratio = d.level / d.candidate - 1.0 if np.isfinite(d.level) else UNBOUNDED_VIOLATION
    return _link(SAMPLED_LINK, min(link.violation, _strict(ratio)), f"{link.text}; {text}")


def _xi_leaf(plant, gains: BoundedGains, lo, hi, error_balls) -> tuple[float, np.ndarray]:
    """A float ``>= rho(sym S(q, e))`` over q in [lo, hi] and e in ``error_balls`` (6,), and the split scores.

    ``S(q, e) = diag(KP1 sech^2(KP1 e)) M(q) + sum_k tanh(KP1_k e_k) dM/dq_k / 2`` (the set point's S with e in
    place of ``q - q_d``, :func:`stewart.analysis.theorem.chi_matrix`); along a reference e is not a function of q,
    so it enters as its own box, whereas :func:`~.inertia.xi_chi_bound` ties it to the leaf."""
    M_box, _, D, _ = mass_enclosure(plant, lo, hi)
    scores = _split_scores(D, lo, hi)
    if not (_finite(M_box) and _finite(D)):
        return math.inf, scores
    x = [arb(float(k)) * e for k, e in zip(gains.KP1, error_balls)]
    row = [arb(float(k)) * xi.sech() ** 2 for k, xi in zip(gains.KP1, x)]
    half_tanh = [xi.tanh() / 2 for xi in x]
    S = np.array(
        [[row[i] * M_box[i, j] + sum((half_tanh[k] * D[k, i, j] for k in range(6)), arb(0)) for j in range(6)] for i in range(6)],
        dtype=object,
    )
    lo_s, hi_s = symmetric_ball_spectrum(np.array([[(S[i, j] + S[j, i]) / 2 for j in range(6)] for i in range(6)], dtype=object))
    return ball_upper(abs(arb(lo_s)).max(abs(arb(hi_s)))), scores


def tracking_xi_chi(plant, gains: BoundedGains, lower, upper, error_radius, max_leaves: int = 60, rel_gap: float = 0.5) -> float:
    """A float ``>= rho(sym S(q, e))`` for every pose q of the box and every error ``|e_i| <= error_radius_i``:
    ``|chi(e')| <= xi_chi ||e'||^2`` along a reference (:func:`_xi_leaf`).

    Branch and bound on q (the worst leaf bisected across its largest mean-value share) until the worst leaf is
    within ``1 + rel_gap`` of the largest value at a leaf's centre with e = 0 (a value S takes), or ``max_leaves``."""
    r = np.asarray(error_radius, float)
    e = box_balls(-r, r)
    lo, hi = np.asarray(lower, float), np.asarray(upper, float)

    def visit(a, b):
        c = 0.5 * (a + b)
        witness = float(np.abs(np.linalg.eigvalsh(chi_matrix(plant, gains, c, c))).max())
        return [*_xi_leaf(plant, gains, a, b, e), a, b, witness]

    leaves = [visit(lo, hi)]
    while True:
        k = max(range(len(leaves)), key=lambda i: leaves[i][0])
        bound, scores, a, b, _ = leaves[k]
        best = max(leaf[4] for leaf in leaves)
        if bound <= (1 + rel_gap) * best or len(leaves) >= max_leaves or not np.any(b > a):
            return float(bound)
        left, right = _bisect(a, b, scores)
        leaves[k] = visit(*left)
        leaves.append(visit(*right))


def tracking_start_upper(gains: BoundedGains, m_bar: float, q0, start: ReferenceBounds, phi_tilde0,
                         qdot0=None) -> arb:
    """A ball whose upper end bounds V (24) at t = 0 along the reference [J].

    ``e(0) = q0 - q_d(0)`` and ``e'(0) = q'(0) - q_d'(0)`` (``start`` bounds q_d(0) and q_d'(0), over the window
    [0, 0]; ``qdot0`` (6,) is q'(0), zeros by default: a start at rest, ``e'(0) = -q_d'(0)``). The potential
    and estimate terms are the set point's (:func:`~.decrease.lyapunov_start_upper`, even and increasing in each
    ``|e_i|``, at the largest ``|e_i(0)|``); the kinetic and cross terms are at most
    ``m_bar ||e'||^2 / 2 + eps m_bar ||e'|| ||Tanh(KP1 e)||`` (``||M(q0)|| <= m_bar``)."""
    q0 = np.asarray(q0, float)
    err = np.array(
        [
            max(ball_upper(abs(arb(float(q)) - arb(float(lo)))), ball_upper(abs(arb(float(q)) - arb(float(hi)))))
            for q, lo, hi in zip(q0, start.lower[0], start.upper[0])
        ]
    )
    qdot0 = np.zeros(6) if qdot0 is None else np.asarray(qdot0, float)
    rate = np.array(
        [
            max(ball_upper(abs(arb(float(v)) - arb(float(lo)))), ball_upper(abs(arb(float(v)) - arb(float(hi)))))
            for v, lo, hi in zip(qdot0, start.lower[1], start.upper[1])
        ]
    )
    base = lyapunov_start_upper(gains, err, phi_tilde0)
    tanh = _norm_upper([ball_upper((arb(float(k)) * arb(float(x))).tanh()) for k, x in zip(gains.KP1, err)])
    speed = _norm_upper(rate)
    mb = arb(float(m_bar))
    return arb(ball_upper(base + mb * speed**2 / 2 + arb(float(gains.epsilon)) * mb * speed * tanh))  # V >= 0


def _window_constants(
    pb, gains, bounds: ReferenceBounds, w: np.ndarray, feedforward: bool, mass_leaves: int, xi_leaves: int
) -> PathWindow:
    """Every constant of one window over its region (the window's box of q_d widened by w)."""
    region = (bounds.lower[0] - w, bounds.upper[0] + w)
    # over a payload range (pb.m_top_range) M is affine in the top's mass: m_low, m_bar from the two ends
    mass = _proven_mass(pb.plant, region, int(mass_leaves), pb.m_top_range)
    ok = mass.m_low > 0 and np.isfinite(mass.m_bar)
    # S(q, e) is affine in M, hence in the top's mass: rho(sym S) is convex in it, largest at an end
    xi = (
        max(tracking_xi_chi(p, gains, *region, w, max_leaves=int(xi_leaves)) for p in pb.end_plants())
        if gains.epsilon > 0 and ok
        else math.nan
    )  # nan: not computed
    n = mass_partial_norms(pb.plant, *region, WINDOW_GRID)  # dM/dq does not depend on the top's mass
    mdot, skew = coriolis_norm(n, _abs_max(bounds.lower[1], bounds.upper[1]))
    # the chain proves |q(t) - q_d(t)| <= w at every t of the window (its link "sublevel box inside R")
    residual = _payload_residual(pb, region, bounds, feedforward, w)
    return PathWindow(bounds, region, float(mass.m_low), float(mass.m_bar), float(xi), skew, mdot, residual)


def _payload_residual(pb, region, bounds: ReferenceBounds, feedforward: bool, halfwidth=None) -> float:
    """:func:`residual_norm` for every top mass of ``pb.m_top_range`` (the plant's own masses without one).

    For a top whose centre of mass is the frame's origin and no payload, ``M(q; m) = M(q; m_ref) + (m - m_ref)
    blockdiag(I_3, 0)`` and C (from dM/dq) does not depend on m, so ``delta(m) = delta(m_ref) - (m - m_ref)
    [q_d''_xyz; 0]`` and ``||delta(m)|| <= ||delta(m_ref)|| + |m - m_ref| ||q_d''_xyz||``. m_ref is the model's top
    mass (the plant at it is the model when they differ in that mass only, where the residual's mean-value form
    applies), or the range's nearer end.

    Otherwise (a centre of mass off the origin, whose point mass m_top J_c^T J_c moves with m, or a payload, whose
    inertia scales with its mass) M is still affine in m (``Platform.with_masses``: :mod:`.structure`), and so are C and
    delta at each q: ``||delta(m)||`` is convex in m, at most its larger value at the range's two ends, which are
    bounded each."""
    if pb.m_top_range is None:
        return residual_norm(pb.model, pb.plant, region, bounds, feedforward, halfwidth)
    low, high = pb.m_top_range
    if pb.plant.payload is not None or np.any(pb.plant.body.com != 0):
        return max(residual_norm(pb.model, pb.plant.with_masses(m_top=m), region, bounds, feedforward, halfwidth)
                   for m in sorted({float(low), float(high)}))
    m_ref = min(max(float(pb.model.body.mass), low), high)
    base = residual_norm(pb.model, pb.plant.with_masses(m_top=m_ref), region, bounds, feedforward, halfwidth)
    spread = max(ball_upper(arb(float(m_ref)) - arb(float(low))), ball_upper(arb(float(high)) - arb(float(m_ref))))
    acc = _norm_upper(_abs_max(bounds.lower[2][:3], bounds.upper[2][:3]))
    return ball_upper(arb(float(base)) + arb(float(spread)) * acc)


def _hull(windows, key) -> tuple[np.ndarray, np.ndarray]:
    boxes = [key(win) for win in windows]
    return np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)


def _combined(certs: list[Certificate]) -> Certificate:
    """One certificate for the whole path: per leg the largest bound of the windows, the witness of the largest."""
    top = max(range(len(certs)), key=lambda k: float(np.max(certs[k].lower)))
    singular = next((c.singular_leaf for c in certs if c.singular_leaf is not None), None)
    return _certificate(
        np.max([c.upper for c in certs], axis=0),
        np.max([c.upper_rowwise for c in certs], axis=0),
        max(c.upper39 for c in certs),
        certs[top].lower,
        certs[top].witness,
        sum(c.leaves for c in certs),
        sum(c.seconds for c in certs),
        singular,
    )


def _tracking_chain(pb, gains, windows: list[PathWindow], w, start, speeds, force_fn, legs_fn, level=None):
    """One pass of the tracking chain over the windows' regions (module docstring). Returns the links, the numbers
    and the windows with their force certificates. ``level`` (optional) raises the tube's level V_bar to it (the
    sampled-data loop's tube is a larger sublevel set)."""
    links = []
    nums = {
        "radius": np.full(6, np.inf),
        "speed": np.full(6, np.inf),
        "V0": math.inf,
        "V_bar": math.inf,
        "force": None,
        "ref_speed": math.inf,
    }
    m_low, m_bar = min(win.m_low for win in windows), max(win.m_bar for win in windows)
    if not (np.isfinite(m_bar) and m_low > 0):
        links.append(
            _link(
                "mass",
                UNBOUNDED_VIOLATION,
                f"M is not proven positive definite and bounded over the "
                f"tube's regions (m_low = {m_low:.6g}, m_bar = {m_bar:.6g}): the tube may be too wide",
            )
        )
        return links, nums, windows
    links.append(
        _link("mass", -1.0, f"m_low = {m_low:.6g} > 0 and m_bar = {m_bar:.6g} proven over the {len(windows)} windows' regions")
    )
    c1 = condition1_margin(gains, m_bar)
    links.append(
        _link("condition 1 (per axis)", float(c1.max() - 1.0), f"max_i eps^2 m_bar KP1_i / LP1_i = {c1.max():.6g} (must be <= 1)")
    )
    if not links[-1].holds:
        return links, nums, windows
    eps = arb(float(gains.epsilon))
    tanh2 = sum(((arb(float(k)) * arb(float(x))).tanh() ** 2 for k, x in zip(gains.KP1, w)), arb(0))  # ||T||^2, |e| <= w
    c_M = max(win.mdot for win in windows)
    # ||f|| <= ||delta|| + eps ||C_d - C_d^T|| ||T|| (module docstring)
    f = max(ball_upper(arb(win.residual) + eps * arb(win.skew) * tanh2.sqrt()) for win in windows)
    nums["ref_residual"] = max(win.residual for win in windows)
    ref_speed = arb(float(f)) / arb(float(m_low)).sqrt()
    V0 = tracking_start_upper(gains, m_bar, pb.q0, start, pb.phi_tilde0, pb.qdot0)
    T = arb(float(pb.duration))
    growth = disturbance_growth([(a, b, s) for (a, b, _), s in zip(pb.windows, speeds)])
    V_bar = (V0.sqrt() + ref_speed * T / arb(2).sqrt() + growth) ** 2 * (1 + arb(LEVEL_MARGIN))
    xi = max(win.xi_chi for win in windows) if gains.epsilon > 0 else 0.0
    # the dissipation's level (:mod:`.ultimate`): it does not grow with the duration; the smaller one is kept
    phi_true = None if pb.m_top_range is not None else np.asarray(pb.plant.phi, float)
    xi_eff = ball_upper(arb(float(xi)) + arb(float(c_M)) / (2 * eps)) if gains.epsilon > 0 else 0.0
    dec = continuous_level(gains, m_bar, m_low, xi_eff, V0, f, growth, w, phi_true, margin=LEVEL_MARGIN)
    how = (f"along the reference sqrt(V) grows at most by s / sqrt(2) a second, s = {ball_upper(ref_speed):.3g} "
           f"sqrt(J)/s (||ff - M q_d'' - C q_d' + eps (C - C^T) T|| <= {f:.3g})")
    if dec is not None and dec.level * (1 + LEVEL_MARGIN) < ball_upper(V_bar):
        V_bar = arb(dec.level) * (1 + arb(LEVEL_MARGIN))
        how = (f"the loop's dissipation (rate {dec.rate.rate:.4g} /s on the tube V <= {dec.tube:.6g} J, limited by "
               f"{dec.rate.limited_by}) absorbs the reference's force ||ff - M q_d'' - C q_d' + eps (C - C^T) T|| <= "
               f"{f:.3g} ({dec.form} form, ultimate level {dec.ultimate:.6g} J, the estimate's share {dec.estimate:.4g} J)")
    nums["continuous_decay"] = dec
    if level is not None and level > ball_upper(V_bar):
        V_bar = arb(float(level))
    r = sublevel_radius(gains, m_bar, V_bar)
    v = speed_bound(gains, V_bar, m_low, r)
    nums.update(radius=r, speed=v, V0=ball_upper(V0), V_bar=ball_upper(V_bar), ref_speed=ball_upper(ref_speed),
                ref_force=float(f))
    # with sensor noise the law reads poses up to a_q outside the tube: that measured box must lie in the regions too
    inside = float(np.max((r + pb.noise_q) / w) - 1.0) if np.all(w > 0) else math.inf
    noisy = bool(np.any(pb.noise_q > 0) or np.any(pb.noise_qdot > 0))
    measured = f" widened by the sensor noise a_q = {pb.noise_q.tolist()}" if noisy else ""
    links.append(
        _link(
            "sublevel box inside R",
            _strict(inside),
            f"V(0) <= {ball_upper(V0):.6g} J (e'(0) = {_start_rate_text(pb)}); {how}, so V stays below "
            f"{ball_upper(V_bar):.6g} J over [0, {pb.duration:g}] s; the tube |e_i| <= "
            f"{np.round(r, 6).tolist()}{measured} must lie strictly inside |e_i| < {np.round(w, 6).tolist()}",
        )
    )
    dm = dissipation_margin(gains, xi, v)
    need = float(np.nextafter(0.5 * c_M, math.inf))  # c_M / 2 rounded up: the reference's share of the damping
    margin = np.nextafter(dm - need, -math.inf)
    scale = max(float(gains.epsilon) * xi + need, 1.0)
    links.append(
        _link(
            "V' <= 0 on the sublevel set",
            # an unbounded constant (xi_chi, c_M or a speed) leaves no margin to scale: the link fails as unbounded
            float(np.max(-margin / scale)) if np.isfinite(scale) and np.all(np.isfinite(margin)) else UNBOUNDED_VIOLATION,
            f"min_i [min(h_i(KD_i), h_i(g_i)) - eps xi_chi - c_M / 2] = {margin.min():.6g} (must be >= 0; "
            f"xi_chi = {xi:.6g}, c_M = {c_M:.6g} >= ||M'(q_d')||, error rates <= {np.round(v, 6).tolist()})",
        )
    )
    if not all(link.holds for link in links):
        return links, nums, windows
    # the law reads e + n_q and e' + n_v: its terms at r + a_q and v + a_v, over the measured box
    gains_eff = effective_gains(gains, r + pb.noise_q, v + pb.noise_qdot)
    legs_ok, legs_text, certs, out = True, "", [], []
    span = [np.inf, -np.inf]  # the leg lengths over every window's box
    for win in windows:
        lo, hi = win.region
        box = (np.maximum(win.bounds.lower[0] - r, lo), np.minimum(win.bounds.upper[0] + r, hi))
        ok, text, bounds = legs_fn(*box)
        if bounds is not None:
            span = [min(span[0], bounds[0]), max(span[1], bounds[1])]
        if not ok and legs_ok:
            legs_ok, legs_text = False, f"window [{win.bounds.t0:g}, {win.bounds.t1:g}] s: {text}"
        cert = force_fn(*noisy_box(*box, pb.noise_q), gains_eff, win.bounds)
        certs.append(cert)
        out.append(replace(win, force=cert))
    links.append(
        _link(
            "legs inside their stroke",
            -1.0 if legs_ok else 1.0,
            f"over the tube around the path ({len(windows)} windows): "
            + (legs_text or (stroke_text(*span, pb.stroke)[1] if np.isfinite(span[0]) else text)),
        )
    )
    cert = _combined(certs)
    nums["force"] = cert
    top = float(np.max(cert.upper))
    if not np.isfinite(top):
        links.append(
            _link("force under the limit", UNBOUNDED_VIOLATION, "the tube may hold a singular pose: the force bound is unbounded")
        )
    else:
        worst = max(range(len(certs)), key=lambda k: float(np.max(certs[k].upper)))
        links.append(
            _link(
                "force under the limit",
                _strict(top / pb.limit - 1.0),
                f"proven |tau_i| <= {top:.6g} N over the tube around the path (worst window "
                f"[{windows[worst].bounds.t0:g}, {windows[worst].bounds.t1:g}] s; a pose there reaches "
                f"{float(np.max(cert.lower)):.6g} N); limit {pb.limit:.6g} N",
            )
        )
    return links, nums, out


def certify_tracking(
    scenario: Scenario,
    controller: str,
    max_iterations: int = 6,
    rel_gap: float = 0.05,
    max_leaves: int = 512,
    mass_leaves: int = 60,
    xi_leaves: int = 60,
    max_windows: int = MAX_WINDOWS,
    workers: int = 1,
) -> Envelope:
    """The certified tube of ``controller`` along ``scenario``'s reference (module docstring).

    Parameters
    ----------
    scenario : Scenario
        A tracking scenario (``[task.reference]`` that moves), starting at rest at q0.
    controller : str
        A controller of the bounded family (tcac, ac, tpd), with ``feedforward`` "none" or "reference".
    max_iterations, rel_gap, max_leaves, mass_leaves, xi_leaves : as :func:`~.envelope.certify_scenario`
    max_windows : int
        Most windows of time the path is cut into (:func:`path_windows`).
    workers : int
        Processes that prove the windows' constants (each window's are independent of the others'); 1: this
        process. The envelope is the same whatever the number (each window is the same pure computation).

    Returns
    -------
    Envelope
        ``certified``: the sampled-data loop at the scenario's control period keeps the tracking error in
        ``|q_i(t) - q_d,i(t)| <= radius_i`` and the force under ``force_bound`` for t in [0, duration];
        ``continuous_certified``: the continuous-time loop (23) does; ``path`` holds the windows and ``path.hold``
        what the hold adds along the reference (:class:`ReferenceHold`).
    """
    t_start = time.perf_counter()
    pb, broken = scenario_assumptions(scenario, controller, tracking=True)
    feedforward = build_controller(scenario.controller(controller)).feedforward
    reference = scenario.reference
    broken = list(broken)
    spec = scenario.controller(controller)
    if not lookup(spec.type).tracking:
        broken.append(f"controller {controller!r} of type {spec.type!r} follows set points only (its type's `tracking` is False)")
    empty = {"radius": np.full(6, np.inf), "speed": np.full(6, np.inf), "V0": math.inf, "V_bar": math.inf, "force": None}
    if broken:
        nan = (np.full(6, np.nan), np.full(6, np.nan))
        return _envelope(
            pb,
            nan,
            [_link("assumptions", UNBOUNDED_VIOLATION, "; ".join(broken))],
            empty,
            (np.nan, np.nan, np.nan),
            0,
            time.perf_counter() - t_start,
        )
    start = reference_bounds(reference, 0.0, 0.0, order=1)
    pb = replace(pb, qd=0.5 * (start.lower[0] + start.upper[0]))  # q_d(0): the first guess and the report's q_d
    gains = pb.gains
    w = _initial_halfwidth(pb) * (1 + FIRST_GROWTH)
    if not np.all(np.isfinite(w)):  # V(0) alone fills a sublevel set the bounded terms do not bound
        V0 = float(ball_upper(lyapunov_start_upper(gains, pb.q0 - pb.qd, pb.phi_tilde0)))
        nan = (np.full(6, np.nan), np.full(6, np.nan))
        text = (f"V(0) is about {V0:.6g} J at rest (the start's error, and the estimate's phi~^T Gamma^-1 phi~ / 2 with "
                f"|phi~| up to {np.round(np.abs(pb.phi_tilde0), 6).tolist()} and Gamma = "
                f"{np.asarray(gains.Gamma, float).tolist()}): its sublevel set is not bounded (the bounded terms "
                "saturate below it), so no tube holds it")
        return _envelope(pb, nan, [_link("sublevel box inside R", UNBOUNDED_VIOLATION, text)], {**empty, "V0": V0},
                         (np.nan, np.nan, np.nan), 0, time.perf_counter() - t_start)
    path = path_windows(reference, pb.duration, w, int(max_windows))
    # the hold's terms read q_d''' too: the same windows, bounded to order 3
    hold = reference_hold(
        pb.model, [reference_bounds(reference, b.t0, b.t1, order=3) for b in path], pb.control_period,
        feedforward == "reference",
    )
    def legs(lo, hi):  # (proven, text, (lo, hi) of the leg lengths or None without a stroke)
        if pb.stroke is None:
            return (*legs_within_stroke(pb.plant, lo, hi, stroke=pb.stroke), None)
        # one leaf first (a mean-value form over the whole box): enough wherever the stroke has room, and a 64th of
        # the grid's cost; the grid where it is not
        bounds = leg_length_bounds(pb.plant, lo, hi, 1)
        if not stroke_text(*bounds, pb.stroke)[0]:
            bounds = leg_length_bounds(pb.plant, lo, hi)
        return (*stroke_text(*bounds, pb.stroke), bounds)

    def bound(lo, hi, g, b: ReferenceBounds):
        ff = (
            enclose_feedforward(pb.model, b.lower[0], b.upper[0], b.lower[1], b.upper[1], b.lower[2], b.upper[2])
            if feedforward == "reference"
            else None
        )
        return force_bound(pb.model, lo, hi, g, rel_gap=rel_gap, max_leaves=max_leaves, feedforward=ff)

    with _window_pool(workers, len(path)) as pool:
        return _certify_path(scenario, pb, gains, feedforward, path, start, w, hold, bound, legs, pool,
                             max_iterations, mass_leaves, xi_leaves, t_start)


@contextlib.contextmanager
def _window_pool(workers: int, windows: int):
    """A pool of worker processes for the windows' constants (forked: they start with this process's compiled
    kernels), or None for this process alone (one worker, one window, or no fork on this system)."""
    import multiprocessing

    from .._internal.executor import ProcessPool

    n = min(int(workers), windows)
    if n < 2 or "fork" not in multiprocessing.get_all_start_methods():
        yield None
        return
    with ProcessPool(n, start="fork") as pool:
        yield pool


def _path_constants(pool, jobs: list[tuple]) -> list[PathWindow]:
    """:func:`_window_constants` of each job, in order, in ``pool``'s processes or in this one."""
    if pool is None:
        return [_window_constants(*job) for job in jobs]
    from .._internal.executor import raise_if_died

    out: list = [None] * len(jobs)
    for i, value in pool.run(_window_constants, jobs, window=len(jobs)):
        out[i] = raise_if_died(value, f"the constants of window {i}")
    return out


def _certify_path(scenario, pb, gains, feedforward, path, start, w, hold, bound, legs, pool,
                  max_iterations, mass_leaves, xi_leaves, t_start) -> Envelope:
    """The fixed point of :func:`certify_tracking` over the windows ``path``, their constants proven in ``pool``."""
    level, sampled, decay, closed = None, None, None, None  # the tube's level; the sampled-data links; the last tube
    kept = None  # the last iteration whose continuous-time chain held: its links, numbers and windows
    history: list[tuple[float, float]] = []  # (the tube's level, the sampled-data link's) where the chain held
    for it in range(1, int(max_iterations) + 1):
        jobs = [(pb, gains, b, w, feedforward == "reference", mass_leaves, xi_leaves) for b in path]
        windows = _path_constants(pool, jobs)
        m_low = min(win.m_low for win in windows)
        speeds = [
            max(
                (disturbance_speed(pb.model, pb.plant, *win.region, f, m_low) if m_low > 0 else math.inf)
                for win in windows
                if win.bounds.t0 <= b_ and win.bounds.t1 >= a_
            )
            if a_ <= pb.duration
            else 0.0
            for a_, b_, f in pb.windows
        ]
        links, nums, windows = _tracking_chain(pb, gains, windows, w, start, speeds, bound, legs, level=level)
        if _continuous_holds(links):
            # the sampled-data loop on this tube: the hold's error, the estimate's jumps, the reference's terms
            m_bar = max(win.m_bar for win in windows)
            xi = max(win.xi_chi for win in windows) if gains.epsilon > 0 else 0.0
            tube = _tracking_tube(pb, nums, m_low, speeds, hold, _path_partials(pb, windows))
            noise = _tracking_noise(pb, tube, nums, windows)
            sampled = sampled_level(gains, tube, nums["V0"], pb.control_period, pb.duration, *noise)
            decay_of = _tracking_decay(pb, tube, nums, m_bar, xi, max(win.mdot for win in windows), start, *noise)
            decay = decay_of(pb.control_period)
            closed = (tube, nums["V0"], decay_of, noise)
            links.append(_tracking_sampled_link(sampled, decay))
            kept = (links, nums, windows, sampled, decay)
            history.append((sampled.candidate, min(sampled.level, decay.level)))  # the better link's level
            raised = (None if links[-1].holds or it == max_iterations
                      else raised_level(history, decay.overshoot, sampled.level))
            if raised is None:
                break
            # a larger tube: its own constants, and regions that hold its box
            level = raised
            r = sublevel_radius(gains, m_bar, arb(level))
            w = np.maximum(w, (r + pb.noise_q) * (1 + REGION_GROWTH)) if np.all(np.isfinite(r)) else r
            if not np.all(np.isfinite(w)):
                break
            continue
        inside = next((link for link in links if link.name == "sublevel box inside R"), None)
        # a tube raised for the sampled-data links (level) that fails a continuous-time link ends the search: the
        # last tube whose chain held is the certificate's, and a wider region only loosens every constant
        if inside is None or inside.holds or level is not None or it == max_iterations:
            break
        w = np.maximum(w, nums["radius"] + pb.noise_q) * (1 + WIDEN)  # the measured box too
        if not np.all(np.isfinite(w)):
            break
    if kept is not None and not _continuous_holds(links):
        # a larger tube (raised for the sampled-data links) failed a continuous-time link: the certificate is the
        # last tube whose continuous-time chain held, with its failing sampled-data link
        links, nums, windows, sampled, decay = kept
    period = (math.nan, math.nan)
    if closed is not None:
        period = largest_period(gains, closed[0], closed[1], pb.duration, pb.control_period,
                                also=lambda p: closed[2](p).holds, law_error=closed[3][0], update_error=closed[3][1])
    region = _hull(windows, lambda win: win.region)
    consts = (
        max(win.m_bar for win in windows),
        min(win.m_low for win in windows),
        # nan (not computed) wherever one window's is: a maximum over some windows would not bound the path
        math.nan if any(math.isnan(win.xi_chi) for win in windows) else max(win.xi_chi for win in windows),
    )
    env = _envelope(pb, region, links, nums, consts, it, time.perf_counter() - t_start, sampled=sampled,
                    period=period, tube=closed[0] if closed is not None else None, decay=decay)
    tube = TrackingPath(
        scenario.reference_description,
        feedforward,
        tuple(windows),
        float(nums.get("ref_speed", math.inf)),
        hold,
    )
    return replace(env, path=tube)
