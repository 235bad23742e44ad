"""Gain-free proofs over a fixed region, for the gain search of ``stewart design``: the certified
envelope's chain (:mod:`.envelope`) re-evaluated for a new gain set in milliseconds."""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
from flint import arb

from ..control.gains import BoundedGains
from ..errors import ValidationError
from ..simulation import Scenario
from .arb import ball_upper, check_box
from .bound import certify_gains, enclose_box
from .enclose import BoxEnclosure
from .envelope import (
    UNBOUNDED_VIOLATION,
    Envelope,
    _chain,
    _disturbance_speeds,
    _envelope,
    _initial_halfwidth,
    _link,
    _Problem,
    _proven_mass,
    scenario_assumptions,
)
from .region import legs_within_stroke, mass_partial_norms

__all__ = ["DesignRegion", "DESIGN_GROWTH"]

_SOURCE = "DesignRegion"
#: The default region: the sampled guess of the sublevel box of the scenario's own gains, widened by
#: this factor (room for other gains; much wider and M's enclosure needs many more leaves).
DESIGN_GROWTH = 1.3


def _meeting(enc: BoxEnclosure, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The mask (n,) of the leaves of ``enc`` that meet the box [lo, hi]: their bounds hold on them,
    and they cover it."""
    return np.all((enc.leaves[:, 0] <= hi) & (enc.leaves[:, 1] >= lo), axis=1)


@dataclass(frozen=True, eq=False)
class DesignRegion:
    """Gain-free proofs over a fixed region R, for re-evaluating the chain on many gain sets.

    ``envelope(gains)`` takes milliseconds: the force uses the kept per-leaf enclosures of
    ``J^-T``, ``Y`` and ``J^-T Y`` (:func:`.certify_gains` on the leaves that meet the sublevel box), and
    xi_chi the gain-dependent bound ``max_i KP1_i m_bar + 1/2 sum_j tanh(KP1_j w_j) ||dM/dq_j||``
    (``rho(sym S) <= ||KP1 Sech^2 M|| + 1/2 ||sum_j T_j dM/dq_j||``, the triangle inequality),
    looser than :func:`.xi_chi_bound` but valid for every KP1. A gain set certified here is
    certified by :func:`certify_scenario` too, up to its own choice of region.
    """

    problem: _Problem
    region: tuple
    m_bar: float
    m_low: float
    speeds: tuple
    partial_norms: np.ndarray
    enclosure: BoxEnclosure
    legs: tuple
    broken: tuple
    seconds: float

    @classmethod
    def build(cls, scenario: Scenario, controller: str, lower=None, upper=None, rel_gap: float = 0.1,
              max_leaves: int = 1024, mass_leaves: int = 60) -> "DesignRegion":
        """Prove the gain-free facts over R = [lower, upper] (default: the sublevel box of the
        scenario's own gains from sampled constants, widened by ``DESIGN_GROWTH``, and at least 1.2
        times the maneuver on every axis, centred on q_d)."""
        t0 = time.perf_counter()
        pb, broken = scenario_assumptions(scenario, controller)
        if (lower is None) != (upper is None):
            raise ValidationError("box", (lower, upper), "both lower and upper, or neither", _SOURCE)
        if lower is None:
            w = np.maximum(DESIGN_GROWTH * _initial_halfwidth(pb), 1.2 * np.abs(pb.q0 - pb.qd))
            w = np.maximum(w, 1e-3)
            lower, upper = pb.qd - w, pb.qd + w
        lo, hi = check_box(lower, upper, "box", _SOURCE)
        if not (np.all(lo <= pb.q0) and np.all(pb.q0 <= hi) and np.all(lo < pb.qd) and np.all(pb.qd < hi)):
            raise ValidationError("box", (lo.tolist(), hi.tolist()), "a box holding q0 and q_d strictly inside",
                                  _SOURCE)
        mass = _proven_mass(pb.plant, (lo, hi), int(mass_leaves), pb.m_top_range)  # over plant.m_top_range, if any
        enc = enclose_box(pb.model, lo, hi, rel_gap=rel_gap, max_leaves=max_leaves, gains=pb.gains)
        speeds = tuple(_disturbance_speeds(pb, (lo, hi), mass.m_low))
        return cls(pb, (lo, hi), float(mass.m_bar), float(mass.m_low), speeds,
                   mass_partial_norms(pb.plant, lo, hi), enc, legs_within_stroke(pb.plant, lo, hi, stroke=pb.stroke),
                   tuple(broken),
                   time.perf_counter() - t0)

    def xi_bound(self, gains: BoundedGains) -> float:
        """The gain-dependent upper bound of xi_chi over R (class docstring), rounded up."""
        lo, hi = self.region
        w = np.maximum(self.problem.qd - lo, hi - self.problem.qd)
        x = arb(float(np.max(gains.KP1))) * arb(self.m_bar)
        for k, wj, a in zip(gains.KP1, w, self.partial_norms):
            x += (arb(float(k)) * arb(float(wj))).tanh() * arb(float(a)) / 2
        return ball_upper(x)

    def envelope(self, gains: BoundedGains) -> Envelope:
        """The chain for ``gains`` over R (the problem's q0, q_d, disturbances, limit and plant)."""
        t0 = time.perf_counter()
        if not isinstance(gains, BoundedGains):
            raise ValidationError("gains", type(gains).__name__, "a BoundedGains", "DesignRegion.envelope")
        pb = replace(self.problem, gains=gains)
        if self.broken:
            link = _link("assumptions", UNBOUNDED_VIOLATION, "; ".join(self.broken))
            return _envelope(pb, self.region, [link], {"radius": np.full(6, np.inf), "speed": np.full(6, np.inf),
                                                       "V0": np.inf, "V_bar": np.inf, "force": None},
                             (self.m_bar, self.m_low, np.nan), 1, time.perf_counter() - t0)
        xi = self.xi_bound(gains) if gains.epsilon > 0 else np.nan  # nan: not needed, not computed
        bound = lambda lo, hi, g: certify_gains(self.enclosure, g, mask=_meeting(self.enclosure, lo, hi))  # noqa: E731
        # proven over all of R (which holds the box), or else tried on the box itself
        legs = lambda lo, hi: self.legs if self.legs[0] else legs_within_stroke(pb.plant, lo, hi, stroke=pb.stroke)  # noqa: E731
        links, nums = _chain(pb, self.region, self.m_bar, self.m_low, xi, self.speeds, bound, legs, complete=True)
        return _envelope(pb, self.region, links, nums, (self.m_bar, self.m_low, xi), 1, time.perf_counter() - t0)
