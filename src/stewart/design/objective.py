"""What one trial of ``stewart design`` measures: its certified force bound, and its settling time
and ITAE on the nominal plant and on seeded payload draws.

* **Plants.** The scenario's own plant (``[plant.actual]`` included), then ``draws`` plants whose
  masses ``phi = (m_top, m_lower, m_upper)`` are drawn uniformly within the controller's
  ``[phi_min, phi_max]`` by ``numpy.random.default_rng(seed)``. The same draws serve every trial
  of a study. Runs use the compiled loop on the analytic plant (:func:`stewart.simulate`).
* **Tolerance.** ``TOL_FRACTION`` (2 %) of the maneuver size ``max_j |q0_j - qd_j|``, one number
  for all six axes in their own units (as :func:`stewart.analysis.run_metrics`).
* **Objectives** (all minimised), each the worst over the plants:

  1. settling time [s] to that tolerance. A run that completes without settling scores
     ``T (1 + min(1, e_end / e0))`` (T the duration, e_end its final max error, e0 the maneuver
     size), so that nearer misses score better; a run that ends early (diverged, singular,
     stopped) scores ``2 T``;
  2. ITAE summed over the six axes [m s^2, rad s^2]; a run that ends early scores
     ``ITAE_PENALTY`` times the ITAE of the initial error held for the whole run;
  3. the certified force bound [N] of the envelope, capped at ``FORCE_CAP`` times the limit
     (an unbounded or failed envelope scores the cap).

* **Constraint.** ``violation`` of the certified envelope (``<= 0`` iff certified), which Optuna's
  ``constraints_func`` reads back from the trial's user attributes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..analysis import run_metrics
from ..errors import StewartError
from ..simulation import ControllerSpec, Scenario, build_controller, simulate
from .space import SearchSpace, designed_spec

__all__ = [
    "FORCE_CAP",
    "ITAE_PENALTY",
    "OBJECTIVE_NAMES",
    "TOL_FRACTION",
    "VIOLATION_CAP",
    "Outcome",
    "constraints",
    "evaluate",
    "payload_draws",
    "plant_scenarios",
    "run_objectives",
    "tolerance",
]

#: Settling tolerance as a fraction of the maneuver size max_j |q0_j - qd_j|.
TOL_FRACTION = 0.02
#: A run that ends early scores this many times the ITAE of its initial error held for the whole run.
ITAE_PENALTY = 10.0
#: An unbounded (or failed) force bound scores this many times the actuator limit.
FORCE_CAP = 100.0
#: Largest violation recorded (a NaN or infinite one is recorded as this), so constraints stay finite.
VIOLATION_CAP = 1e6
#: Names of the three objectives, in Optuna's order.
OBJECTIVE_NAMES = ("settling_time_s", "itae", "force_bound_N")


@dataclass(frozen=True)
class Outcome:
    """One trial's measurements.

    Attributes
    ----------
    settling_time : float [s]
    itae : float [m s^2, rad s^2]
    force_objective : float [N]
        The certified force bound, capped at ``FORCE_CAP x limit``.
    force_bound : float [N]
        The certified bound as the envelope gave it (inf if none).
    violation : float
        ``<= 0`` iff certified (capped at ``VIOLATION_CAP``).
    certified : bool
    failed_link : str or None
    verdict : str
    statuses : tuple of str
        Each plant's run status (nominal first).
    """

    settling_time: float
    itae: float
    force_objective: float
    force_bound: float
    violation: float
    certified: bool
    failed_link: str | None
    verdict: str
    statuses: tuple[str, ...]

    @property
    def values(self) -> tuple[float, float, float]:
        return (self.settling_time, self.itae, self.force_objective)

    def attrs(self) -> dict:
        """JSON-ready user attributes of the trial (inf as None)."""
        fb = self.force_bound if math.isfinite(self.force_bound) else None
        return {"violation": self.violation, "certified": self.certified, "force_bound": fb,
                "failed_link": self.failed_link, "verdict": self.verdict, "statuses": list(self.statuses)}


def tolerance(scenario: Scenario) -> float:
    """The settling tolerance [m or rad]: ``TOL_FRACTION`` of max_j |q0_j - qd_j|."""
    return TOL_FRACTION * float(np.max(np.abs(scenario.q0 - scenario.qd)))


def payload_draws(spec: ControllerSpec, count: int, seed: int) -> np.ndarray:
    """``count`` seeded mass vectors within the controller's [phi_min, phi_max], shape (count, 3) [kg]."""
    gains = build_controller(spec).gains
    rng = np.random.default_rng(seed)
    return rng.uniform(gains.phi_min, gains.phi_max, size=(count, 3))


def plant_scenarios(scenario: Scenario, draws: np.ndarray) -> tuple[Scenario, ...]:
    """The nominal scenario, then one per draw with ``plant`` the model at those masses; all on
    the analytic engine (the compiled loop)."""
    base = replace(scenario, engine="analytic")
    return (base, *(replace(base, plant=scenario.model.with_masses(*map(float, m))) for m in draws))


def run_objectives(scenarios, spec: ControllerSpec, tol: float) -> tuple[float, float, tuple[str, ...]]:
    """Settling time and ITAE (the worst over ``scenarios``) of ``spec`` and each run's status."""
    base = scenarios[0]
    T = base.duration
    e0 = float(np.max(np.abs(base.q0 - base.qd)))
    itae_cap = ITAE_PENALTY * float(np.sum(np.abs(base.q0 - base.qd))) * T ** 2 / 2
    settle, itae, statuses = [], [], []
    for sc in scenarios:
        res = simulate(sc, build_controller(spec))
        statuses.append(res.status)
        if res.status != "completed":
            settle.append(2 * T)
            itae.append(itae_cap)
            continue
        m = run_metrics(res.table, sc.force_limit, tolerances=(tol,))
        s = m["settling_time"][f"{tol:g}"]["overall"]
        if s is None:
            s = T * (1 + min(1.0, m["final_error_max_abs"] / e0))
        settle.append(float(s))
        total = float(sum(m["itae"].values()))
        itae.append(total if math.isfinite(total) else itae_cap)
    return max(settle), max(itae), tuple(statuses)


def _envelope(region, gains, limit: float):
    try:
        env = region.envelope(gains)
        fb, viol = float(env.force_bound), float(env.violation)
        link = env.failed_link
        link = None if link is None else str(getattr(link, "name", link))  # a Link, or its name
        return fb, viol, bool(env.certified), link, str(env.verdict)
    except StewartError as err:
        return math.inf, VIOLATION_CAP, False, "envelope", f"the envelope could not be computed: {err}"


def evaluate(scenarios, spec: ControllerSpec, space: SearchSpace, values: dict, region, tol: float) -> Outcome:
    """Measure one gain set ``values`` (see the module docstring)."""
    new = designed_spec(spec, space, values)
    limit = scenarios[0].force_limit
    fb, viol, certified, link, verdict = _envelope(region, build_controller(new).gains, limit)
    viol = VIOLATION_CAP if not math.isfinite(viol) else min(viol, VIOLATION_CAP)
    cap = FORCE_CAP * limit
    force_obj = cap if not (math.isfinite(fb) and fb < cap) else fb
    settle, itae, statuses = run_objectives(scenarios, new, tol)
    return Outcome(settle, itae, force_obj, fb, viol, certified, link, verdict, statuses)


def constraints(trial) -> tuple[float]:
    """Optuna's ``constraints_func``: the recorded violation (``<= 0`` is feasible)."""
    v = trial.user_attrs.get("violation")
    return (float(v) if isinstance(v, (int, float)) and math.isfinite(v) else VIOLATION_CAP,)
