"""What ``stewart certify --box`` decides for a scenario: over a given box of poses, is the force
each controller can command proven to stay under the actuator limit?

This certifies the box, not the motion: it proves ``|tau_i| <= upper_i`` for every pose of the box
(the force bound of the family (17), whatever the velocities and estimates: the peak and row-wise
forms of :mod:`.bound`), and proves Theorem
1's ``m_bar`` and ``m_low`` over it. That the motion stays in a region is the certified envelope
(:mod:`.envelope`), which ``stewart certify`` proves without ``--box``.

Being a property of the law at each pose, the bound holds for the force the law commands in any
loop, the sampled one included (at every sample whose pose lies in the box); it says nothing of
the force an actuator then delivers, nor of where the motion goes.

A controller with ``feedforward = "reference"`` on a tracking scenario adds the wrench
``M(q_d) q_d'' + C(q_d, q_d') q_d'`` of the reference at the sample's time: the bound then takes a
proven box of that wrench over every time of ``[0, duration]`` (:func:`feedforward_hull`), so it holds
at every pose of the box and every sample of the run.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..analysis.theorem import default_region
from ..control import family, lookup
from ..errors import ValidationError
from ..simulation import Scenario, build_controller
from .arb import check_box
from .bound import Certificate, force_bound
from .enclose import enclose_feedforward
from .inertia import MassConstants, mass_constants
from .reference import reference_bounds

__all__ = ["BoxVerdict", "box_gains", "certify_box", "feedforward_hull", "scenario_box", "FEEDFORWARD_WINDOWS"]

#: Equal windows of time whose feedforward boxes :func:`feedforward_hull` joins (more: a tighter box).
FEEDFORWARD_WINDOWS = 64


@dataclass(frozen=True)
class BoxVerdict:
    """One controller's force certificate over a box, and its verdict against the limit."""

    controller: str
    certificate: Certificate
    force_limit: float  #: [N]
    #: The feedforward wrench's proven box (2, 6) [N, N m] the bound includes, or None (no feedforward).
    feedforward: np.ndarray | None = None
    #: The times [s] that box covers, ``(0, duration)``, or None.
    feedforward_times: tuple[float, float] | None = None

    def feedforward_note(self) -> str:
        """What the bound includes of the reference's feedforward, for the verdict ('' without one)."""
        if self.feedforward is None:
            return ""
        t0, t1 = self.feedforward_times
        return (f" (with the reference's feedforward wrench at every time of [{t0:g}, {t1:g}] s, "
                f"|ff_k| <= {float(np.max(np.abs(self.feedforward))):.6g} N or N m)")

    @property
    def certified(self) -> bool:
        """The proven bound is finite and below the actuator limit on every leg."""
        return bool(np.all(np.isfinite(self.certificate.upper)) and np.max(self.certificate.upper) < self.force_limit)

    def verdict(self) -> str:
        c, lim = self.certificate, self.force_limit
        if not np.all(np.isfinite(c.upper)):
            lo, hi = c.singular_leaf if c.singular_leaf is not None else (None, None)
            where = f" (leaf {np.round(lo, 6).tolist()} .. {np.round(hi, 6).tolist()})" if lo is not None else ""
            return f"not certified: the box may hold a singular pose{where}; the bound is unbounded"
        top = float(np.max(c.upper))
        if top < lim:
            return f"certified over the box: |tau_i| <= {top:.6g} N < limit {lim:.6g} N{self.feedforward_note()}"
        return (f"not certified: the proven bound {top:.6g} N is above the limit {lim:.6g} N, and a pose "
                f"of the box reaches {float(np.max(c.lower)):.6g} N (this bound cannot certify it: lower the gains "
                f"or shrink the box)"
                if np.max(c.lower) >= lim else
                f"not certified: the proven bound {top:.6g} N is above the limit {lim:.6g} N (the best pose "
                f"found reaches {float(np.max(c.lower)):.6g} N: a finer search, --max-leaves, may close the gap)")


def scenario_box(scenario: Scenario, lower=None, upper=None) -> tuple[np.ndarray, np.ndarray]:
    """The box to certify: the one given, else the region the checks use (q0 to q_d, padded 10 %;
    along a reference, the box its samples and q0 span, padded 10 %)."""
    if (lower is None) != (upper is None):
        raise ValidationError("--box", (lower, upper), "both LOWER and UPPER, or neither")
    if lower is None and scenario.tracking:
        from ..simulation.simulator import reference_samples
        path = np.vstack([scenario.q0, reference_samples(scenario, scenario.n_steps + 1)[0]])
        return default_region(path.min(axis=0), path.max(axis=0))
    if lower is None:
        return default_region(scenario.q0, scenario.qd)
    return np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)


def box_gains(scenario: Scenario, name: str, field: str = "--controller", feedforward: bool = False):
    """The bound gains (:meth:`~stewart.control.BoundedController.bound_gains`) of controller ``name``,
    refused (``ValidationError`` on ``field``) when the box certificate cannot bound its force: a
    controller outside the bounded family (17), or, unless ``feedforward`` (the caller adds
    :func:`feedforward_hull` to the bound), a feedforward along a reference."""
    spec = scenario.controller(name)
    if not lookup(spec.type).certifiable:
        raise ValidationError(field, name, f"a controller of a certifiable type of the bounded family (17) "
                              f"({', '.join(family('certifiable'))}, or a plug-in that declares it); "
                              f"{name!r} is of type {spec.type!r}", scenario.source)
    ctrl = build_controller(spec)
    if ctrl.feedforward != "none" and scenario.tracking and not feedforward:
        raise ValidationError(f"controller {name!r}.feedforward", ctrl.feedforward,
                              "'none' here: this map does not enclose the feedforward wrench along a reference "
                              "(stewart certify --box does)", scenario.source)
    return ctrl.bound_gains(scenario.model)


def uses_feedforward(scenario: Scenario, name: str) -> bool:
    """Whether controller ``name`` adds the reference's feedforward wrench in this scenario."""
    return scenario.tracking and build_controller(scenario.controller(name)).feedforward == "reference"


def feedforward_hull(model, reference, duration: float, windows: int = FEEDFORWARD_WINDOWS) -> np.ndarray:
    """A proven box of the feedforward wrench ``ff(t) = M(q_d) q_d'' + C(q_d, q_d') q_d'`` for every t in
    ``[0, duration]`` [s]: the hull of :func:`~.enclose.enclose_feedforward` over ``windows`` equal windows
    of time, each with the reference's proven bounds of q_d, q_d', q_d''
    (:func:`~.reference.reference_bounds`). The windows' ends are the same floats, so every time is in one.

    Returns
    -------
    ndarray, shape (2, 6) [N, N m]
        ``[lower; upper]``, outward rounded (``-inf``, ``inf`` where nothing is bounded).
    """
    edges = np.linspace(0.0, float(duration), int(windows) + 1)
    boxes = []
    for t0, t1 in zip(edges[:-1], edges[1:]):
        b = reference_bounds(reference, float(t0), float(t1), order=2)
        boxes.append(enclose_feedforward(model, b.lower[0], b.upper[0], b.lower[1], b.upper[1], b.lower[2], b.upper[2]))
    boxes = np.asarray(boxes)
    return np.vstack([boxes[:, 0].min(axis=0), boxes[:, 1].max(axis=0)])


def certify_box(scenario: Scenario, controllers, lower, upper, rel_gap: float = 0.05, max_leaves: int = 512,
                mass_leaves: int = 50) -> tuple[list[BoxVerdict], MassConstants]:
    """Force certificates over ``[lower, upper]`` for each named controller of the bounded family
    (tcac, ac, tpd), and the proven mass constants of the controllers' model over the box.

    Raises
    ------
    ValidationError
        For an unknown controller name, one outside the bounded family, or a bad box.
    """
    lower, upper = check_box(lower, upper, "--box")
    gains = {name: box_gains(scenario, name, feedforward=True) for name in controllers}  # every refusal first
    hull = None  # the reference's feedforward box, computed once for every controller that adds it
    out = []
    for name, g in gains.items():
        ff, times = None, None
        if uses_feedforward(scenario, name):
            hull = feedforward_hull(scenario.model, scenario.reference, scenario.duration) if hull is None else hull
            ff, times = hull, (0.0, float(scenario.duration))
        cert = force_bound(scenario.model, lower, upper, g, rel_gap=rel_gap, max_leaves=max_leaves, feedforward=ff)
        out.append(BoxVerdict(name, cert, scenario.force_limit, ff, times))
    mass = mass_constants(scenario.model, lower, upper, max_leaves=mass_leaves)
    return out, mass
