"""What one trial of ``stewart design`` measures: its certified force bound (the envelope of the
continuous-time loop (23), :class:`~stewart.certify.design_region.DesignRegion`, which has no
sampled-data link), and its settling time and ITAE on the nominal plant and on seeded payload draws.

* **Plants.** The scenario's own plant (``[plant.actual]`` included), then ``draws`` plants whose
  masses ``phi = (m_top, m_lower, m_upper)`` are drawn uniformly within the controller's
  ``[phi_min, phi_max]`` by ``numpy.random.default_rng(seed)``. The same draws serve every trial
  of a study. Runs use the compiled loop on the analytic plant (:func:`stewart.simulate`).
* **Tolerance.** One per axis, shape (6,) [m, m, m, rad, rad, rad] (:func:`tolerance`): the
  scenario's ``[task] tolerance`` when it sets one, else :func:`stewart.analysis.maneuver_tolerance`
  with ``TOL_FRACTION`` (2 %): 2 % of the largest move of the axis's unit group, never below
  1e-6 m or 1e-6 rad. Each plant's run is judged under its scenario's own tolerance.
* **Objectives** (all minimised), each the worst over the plants:

  1. settling time [s]: the overall settling time of ``run_metrics(..., axis_tolerance=)`` (the
     latest axis's). A run that completes without settling scores ``T (1 + min(1, miss /
     MISS_SCALE))``, T the duration and ``miss = max_j |e_end_j| / tol_j`` its final error in
     tolerances (unit-free, >= 1 on an axis that has not settled), so that nearer misses score
     better; a run that ends early (diverged, singular, stopped) scores ``2 T``;
  2. ITAE summed over the six axes [m s^2, rad s^2]; a run that ends early scores
     ``ITAE_PENALTY`` times the ITAE of the initial error held for the whole run;
  3. the certified force bound [N] of the continuous-time envelope, capped at ``FORCE_CAP`` times
     the limit (an unbounded or failed envelope scores the cap).

* **Constraint.** ``violation`` of the continuous-time envelope (``<= 0`` iff the continuous-time
  loop (23) is certified), which Optuna's ``constraints_func`` reads back from the trial's user
  attributes. The sampled-data loop the simulator runs is judged only by the recheck of the best
  trials (:func:`stewart.design.api.design`, ``certify_scenario``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..analysis import run_metrics
from ..analysis.metrics import AXES, AXIS_UNITS, maneuver_tolerance
from ..errors import StewartError
from ..simulation import ControllerSpec, Scenario, build_controller, simulate
from .space import SearchSpace, designed_spec

__all__ = [
    "FORCE_CAP",
    "ITAE_PENALTY",
    "MISS_SCALE",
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
    "tolerance_record",
]

#: Settling tolerance, when the scenario sets none, as a fraction of each unit group's largest move.
TOL_FRACTION = 0.02
#: A run that ends unsettled this many tolerances away (or more) scores twice the duration.
MISS_SCALE = 1 / TOL_FRACTION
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
        The continuous-time loop (23) is certified (DesignRegion's envelope; no sampled-data link).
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


def tolerance(scenario: Scenario) -> np.ndarray:
    """The settling tolerance per axis, shape (6,) [m, m, m, rad, rad, rad].

    The scenario's ``[task] tolerance`` when it sets one; else ``TOL_FRACTION`` of the largest
    move of each unit group, ``maneuver_tolerance(q0, qd, TOL_FRACTION)`` (at least 1e-6 m and 1e-6 rad).
    """
    if scenario.tolerance is not None:
        return np.array(scenario.tolerance, dtype=float)
    return maneuver_tolerance(scenario.q0, scenario.qd, TOL_FRACTION)


def tolerance_record(scenario: Scenario) -> dict:
    """The tolerance as ``design.json`` records it: per axis with units, and where it came from."""
    tol = tolerance(scenario)
    source = "scenario" if scenario.tolerance is not None else f"{TOL_FRACTION:.0%} of the maneuver"
    return {"values": tol.tolist(), "axes": list(AXES), "units": list(AXIS_UNITS), "source": source}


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


def run_objectives(scenarios, spec: ControllerSpec, axis_tolerance=None) -> tuple[float, float, tuple[str, ...]]:
    """Settling time [s] and ITAE (the worst over ``scenarios``) of ``spec`` and each run's status.

    ``axis_tolerance``, shape (6,) [m, m, m, rad, rad, rad]: the settling tolerance of every run;
    None: each scenario's own (:func:`tolerance`).
    """
    base = scenarios[0]
    T = base.duration
    itae_cap = ITAE_PENALTY * float(np.sum(np.abs(base.q0 - base.qd))) * T ** 2 / 2
    settle, itae, statuses = [], [], []
    for sc in scenarios:
        res = simulate(sc, build_controller(spec))
        statuses.append(res.status)
        if res.status != "completed":
            settle.append(2 * T)
            itae.append(itae_cap)
            continue
        tol = tolerance(sc) if axis_tolerance is None else np.asarray(axis_tolerance, dtype=float)
        m = run_metrics(res.table, sc.force_limit, tolerances=(), axis_tolerance=tol)
        s = m["settling"]["time"]["overall"]
        if s is None:
            miss = float(np.max(np.abs([m["final_error"][a] for a in AXES]) / tol))  # NaN stays NaN
            s = T * (1 + (miss / MISS_SCALE if miss < MISS_SCALE else 1.0))  # NaN: 2 T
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


def evaluate(scenarios, spec: ControllerSpec, space: SearchSpace, values: dict, region,
             axis_tolerance=None) -> Outcome:
    """Measure one gain set ``values`` (see the module docstring); ``axis_tolerance`` as for
    :func:`run_objectives`."""
    new = designed_spec(spec, space, values)
    limit = scenarios[0].force_limit
    fb, viol, certified, link, verdict = _envelope(region, build_controller(new).gains, limit)
    viol = VIOLATION_CAP if not math.isfinite(viol) else min(viol, VIOLATION_CAP)
    cap = FORCE_CAP * limit
    force_obj = cap if not (math.isfinite(fb) and fb < cap) else fb
    settle, itae, statuses = run_objectives(scenarios, new, axis_tolerance)
    return Outcome(settle, itae, force_obj, fb, viol, certified, link, verdict, statuses)


def constraints(trial) -> tuple[float]:
    """Optuna's ``constraints_func``: the recorded violation (``<= 0`` is feasible)."""
    v = trial.user_attrs.get("violation")
    return (float(v) if isinstance(v, (int, float)) and math.isfinite(v) else VIOLATION_CAP,)
