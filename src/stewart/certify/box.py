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
from .inertia import MassConstants, mass_constants

__all__ = ["BoxVerdict", "box_gains", "certify_box", "scenario_box"]


@dataclass(frozen=True)
class BoxVerdict:
    """One controller's force certificate over a box, and its verdict against the limit."""

    controller: str
    certificate: Certificate
    force_limit: float  #: [N]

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
            return f"certified over the box: |tau_i| <= {top:.6g} N < limit {lim:.6g} N"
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


def box_gains(scenario: Scenario, name: str, field: str = "--controller"):
    """The bound gains (:meth:`~stewart.control.BoundedController.bound_gains`) of controller ``name``,
    refused (``ValidationError`` on ``field``) when the box certificate cannot bound its force: a
    controller outside the bounded family (17), or a feedforward along a reference."""
    spec = scenario.controller(name)
    if not lookup(spec.type).certifiable:
        raise ValidationError(field, name, f"a controller of a certifiable type of the bounded family (17) "
                              f"({', '.join(family('certifiable'))}, or a plug-in that declares it); "
                              f"{name!r} is of type {spec.type!r}", scenario.source)
    ctrl = build_controller(spec)
    if ctrl.feedforward != "none" and scenario.tracking:
        # the force bound takes a proven box of the feedforward wrench (force_bound(..., feedforward=)),
        # but this command does not build one from the reference's bounds yet
        raise ValidationError(f"controller {name!r}.feedforward", ctrl.feedforward,
                              "'none' for a force certificate over a box: the box certificate does not enclose "
                              "the feedforward wrench along a reference", scenario.source)
    return ctrl.bound_gains(scenario.model)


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
    gains = {name: box_gains(scenario, name) for name in controllers}  # every refusal before any proof
    out = []
    for name, g in gains.items():
        cert = force_bound(scenario.model, lower, upper, g, rel_gap=rel_gap, max_leaves=max_leaves)
        out.append(BoxVerdict(name, cert, scenario.force_limit))
    mass = mass_constants(scenario.model, lower, upper, max_leaves=mass_leaves)
    return out, mass
