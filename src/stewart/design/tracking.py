"""What one trial of ``stewart design`` measures on a scenario that tracks a moving ``[task.reference]``.

* **Plants.** As for a set point (:func:`.objective.plant_scenarios`): the scenario's own plant, then the
  seeded payload draws; each run is :func:`stewart.simulate` (the compiled loop, analytic plant).
* **Objectives**, per axis, each the worst over the plants, m and rad never mixed:

  - the RMS error ``sqrt(int e_j^2 dt / window)`` and the largest error ``max |e_j|`` over the window
    ``t >= transient`` [m for X, Y, Z; rad for beta, gamma, delta] (:func:`stewart.analysis.metrics.tracking_errors`);
  - the peak commanded force ``max_i max_t |tau_cmd_i(t)|`` over the whole run [N] (before the clip).

  Optuna minimises three of them (:data:`TRACKING_OBJECTIVES`): the worst translation axis [m], the worst
  rotation axis [rad] (of the RMS error by default, of the largest error with ``objective = "max"``) and the
  peak commanded force [N]. A run that ends early (diverged, singular, stopped) scores ``ERROR_PENALTY``
  times the error of a platform left at q0 (:func:`reference_scale`) on every axis and ``FORCE_CAP`` times
  the limit as its force: its rows are kept in its status, not counted as tracking.
* **Settling.** An axis has settled when ``|e_j| < tol_j`` holds from some sample to the end of the run
  (:func:`stewart.analysis.metrics.settling_times`); a run whose error never enters its tolerance for good is
  reported as not settled (``settled`` false, no time), never as a settling time. Settling is reported, not
  optimised: along a reference the error the objectives measure is what matters.
* **Constraint.** The certificate of the trial's scenario, :func:`stewart.certify.envelope.certify_scenario`
  (the tracking chain along the reference, :mod:`stewart.certify.tracking`) at :data:`TRIAL_BUDGET` (a smaller
  leaf search of the force bound): ``violation`` is the largest violation of its continuous-time links (``<= 0``
  iff the continuous-time loop (23) is certified along the reference: every force under the limit and the error
  in its tube), or the whole chain's where the sampled-data link holds too. A smaller budget only loosens the
  proven bound, so a trial it certifies is certified; the chosen trial is certified again at the default budgets.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..analysis.metrics import AXES, AXIS_UNITS, maneuver_tolerance, settling_times, tracking_errors
from ..errors import StewartError, ValidationError
from ..simulation import ControllerSpec, Scenario, build_controller, simulate
from .objective import FORCE_CAP, TOL_FRACTION, VIOLATION_CAP
from .space import SearchSpace, designed_spec

__all__ = [
    "DEFAULT_OBJECTIVE",
    "ERROR_PENALTY",
    "OBJECTIVE_KINDS",
    "TRACKING_COLUMNS",
    "TRACKING_OBJECTIVES",
    "TRIAL_BUDGET",
    "TrackingOutcome",
    "certificate_record",
    "check_objective",
    "check_transient",
    "continuous_violation",
    "evaluate_tracking",
    "reference_scale",
    "run_tracking",
    "tracking_tolerance",
]

#: The objective kinds: the RMS error over the window (the default: it weighs the whole window, so one
#: sample's spike does not decide a trial) or the largest error over it.
OBJECTIVE_KINDS = ("rms", "max")
DEFAULT_OBJECTIVE = "rms"
#: Optuna's three objectives per kind, in its order, each named with its unit.
TRACKING_OBJECTIVES = {
    "rms": ("rms_error_translation_m", "rms_error_rotation_rad", "peak_force_N"),
    "max": ("max_error_translation_m", "max_error_rotation_rad", "peak_force_N"),
}
#: A run that ends early scores this many times the error of a platform left at q0 on every axis.
ERROR_PENALTY = 10.0
#: Budget of each trial's certificate (the search's constraint): the force bound's leaf search stops at 64 leaves
#: instead of certify_scenario's 512 (the constants m_bar, m_low and xi_chi keep their default budgets: a looser
#: xi_chi fails the damping link itself). The chosen trial is certified again at the defaults.
TRIAL_BUDGET = {"max_leaves": 64}
#: Columns of trials.csv after the searched parameters, for a tracking design.
TRACKING_COLUMNS = (
    *(f"rms_{a}_{u}" for a, u in zip(AXES, AXIS_UNITS)),
    *(f"max_{a}_{u}" for a, u in zip(AXES, AXIS_UNITS)),
    "peak_force_N",
    "error_in_tolerances",
    "settled",
    "settling_time_s",
    "force_bound_N",
    "violation",
    "feasible",
    "continuous_certified",
    "certified",
    "failed_link",
    "run_statuses",
    "verdict",
)


def check_transient(value, scenario: Scenario) -> float:
    """The window's start [s]: ``value``, or the scenario's ``task.transient`` when None.

    Raises
    ------
    ValidationError
        ``--transient`` not a finite number of seconds in ``[0, duration)``.
    """
    if value is None:
        return float(scenario.transient)
    T = float(scenario.duration)
    real = not isinstance(value, bool) and isinstance(value, (int, float, np.integer, np.floating))
    if not (real and math.isfinite(value) and 0 <= value < T):
        raise ValidationError(
            "--transient", value, f"a number of seconds from 0 up to below the duration {T:g} s (the error is measured after it)"
        )
    return float(value)


def check_objective(value) -> str:
    """``value`` if it is one of :data:`OBJECTIVE_KINDS`, None giving :data:`DEFAULT_OBJECTIVE`.

    Raises
    ------
    ValidationError
        Any other value (``--objective``).
    """
    if value is None:
        return DEFAULT_OBJECTIVE
    if value not in OBJECTIVE_KINDS:
        raise ValidationError("--objective", value, f"one of {', '.join(OBJECTIVE_KINDS)}")
    return str(value)


def reference_scale(scenario: Scenario) -> np.ndarray:
    """``max_k |q0_j - q_d,j(t_k)|`` over the control instants ``t_k = k T_c`` of the run, shape (6,) [m, rad]:
    the error of a platform that never left q0."""
    t = np.arange(scenario.n_steps + 1) * float(scenario.control_period)
    qd, _, _ = scenario.reference.evaluate(t)
    return np.max(np.abs(qd - np.asarray(scenario.q0, dtype=float)), axis=0)


def tracking_tolerance(scenario: Scenario) -> np.ndarray:
    """The settling tolerance per axis along a reference, shape (6,) [m, m, m, rad, rad, rad].

    The scenario's ``[task] tolerance`` when it sets one; else ``TOL_FRACTION`` of each unit group's largest
    :func:`reference_scale` (at least 1e-6 m and 1e-6 rad), the set point's rule with the whole path in place
    of the maneuver.
    """
    if scenario.tolerance is not None:
        return np.array(scenario.tolerance, dtype=float)
    return maneuver_tolerance(np.zeros(6), reference_scale(scenario), TOL_FRACTION)


def run_tracking(scenarios, spec: ControllerSpec, tol: np.ndarray, transient: float, penalty: np.ndarray) -> dict:
    """Run ``spec`` on each plant of ``scenarios`` and take the worst of each objective over them.

    Parameters
    ----------
    scenarios : sequence of Scenario
        The nominal scenario first (:func:`.objective.plant_scenarios`).
    spec : ControllerSpec
    tol : ndarray, shape (6,) [m, m, m, rad, rad, rad]
        Settling tolerance per axis.
    transient : float [s]
        Start of the window the errors are measured over.
    penalty : ndarray, shape (6,) [m, rad]
        The error a run that ends early scores on each axis.

    Returns
    -------
    dict
        ``rms``, ``max_abs``: ndarray (6,) [m, rad]; ``peak_force`` [N]; ``settling``: ndarray (6,) [s] with NaN
        where some plant's run never settles on that axis; ``settled``: bool (every plant, every axis);
        ``statuses``: each run's status, nominal first.
    """
    limit = float(scenarios[0].force_limit)
    rms, peak_err, force, settle, statuses = [], [], [], [], []
    for sc in scenarios:
        res = simulate(sc, build_controller(spec))
        statuses.append(res.status)
        table = res.table
        if res.status != "completed":
            rms.append(penalty)
            peak_err.append(penalty)
            force.append(FORCE_CAP * limit)
            settle.append(np.full(6, np.nan))
            continue
        t = np.asarray(table["t"], dtype=float)
        E = np.column_stack([table[f"e_{a}"] for a in AXES])
        errs = tracking_errors(t, E, transient)["axes"]
        rms.append(np.array([errs[a]["rms"] for a in AXES], dtype=float))
        peak_err.append(np.array([errs[a]["max_abs"] for a in AXES], dtype=float))
        tau_cmd = np.column_stack([table[f"tau_cmd_{i}"] for i in range(1, 7)])
        force.append(float(np.max(np.abs(tau_cmd))))
        times = settling_times(t, E, tol)
        settle.append(np.array([np.nan if times[a] is None else times[a] for a in AXES], dtype=float))
    # NaN errors (a NaN is not a small error) propagate through the maximum
    settling = np.max(np.vstack(settle), axis=0)  # NaN wherever one plant never settles
    return {
        "rms": np.max(np.vstack(rms), axis=0),
        "max_abs": np.max(np.vstack(peak_err), axis=0),
        "peak_force": float(max(force)),
        "settling": settling,
        "settled": bool(np.all(np.isfinite(settling))),
        "statuses": tuple(statuses),
    }


def continuous_violation(env) -> float:
    """The constraint of a trial from its certificate ``env``: the whole chain's violation where it is certified
    (the sampled-data loop), else the largest violation of its continuous-time links (``<= 0`` iff the
    continuous-time loop (23) is certified); finite, at most ``VIOLATION_CAP``."""
    from ..certify.envelope import DECAY_LINK, SAMPLED_LINK

    if env.certified:
        v = env.violation
    else:
        v = max((link.violation for link in env.links if link.name not in (SAMPLED_LINK, DECAY_LINK)), default=math.inf)
        v = float(v) if env.continuous_certified or v > 0 else VIOLATION_CAP  # a chain cut short is not feasible
    return VIOLATION_CAP if not math.isfinite(v) else float(min(v, VIOLATION_CAP))


def certificate_record(env) -> dict:
    """Which loop the certificate ``env`` covers, and its numbers, as ``design.json`` records them.

    ``loop`` is ``"sampled-data, every t >= 0"`` (the decay link held: ``Envelope.always``), ``"sampled-data,
    t in [0, duration]"`` (certified), ``"continuous-time (23) alone"`` (``continuous_certified`` only: the law
    applied at every instant; the loop the simulator runs is not certified) or None (nothing certified).
    """
    # read with defaults: the design's tests pass stand-ins that carry only the verdict's fields
    always, certified = bool(getattr(env, "always", False)), bool(env.certified)
    continuous = bool(getattr(env, "continuous_certified", certified))
    if always:
        loop = "sampled-data, every t >= 0"
    elif certified and getattr(env, "sampled", None) is not None:
        loop = "sampled-data, t in [0, duration]"
    elif certified or continuous:
        loop = "continuous-time (23) alone"
    else:
        loop = None
    fin = lambda x: float(x) if x is not None and math.isfinite(x) else None  # noqa: E731
    radius = getattr(env, "radius", None)
    link = env.failed_link
    return {
        "loop": loop,
        "certified": certified,
        "continuous_certified": continuous,
        "always": always,
        "control_period_s": fin(getattr(env, "control_period", None)),
        "duration_s": fin(getattr(env, "duration", None)),
        "force_bound_N": fin(env.force_bound) if loop is not None else None,
        "radius": (
            {a: {"value": fin(r), "unit": u} for a, r, u in zip(AXES, radius, AXIS_UNITS)}
            if loop is not None and radius is not None
            else None
        ),
        "radius_is": "|q_i(t) - q_d,i(t)|" if getattr(env, "path", None) is not None else "|q_i(t) - q_d,i|",
        "not_covered": getattr(env, "sampled_loop", None),
        "failed_link": None if link is None else str(getattr(link, "name", link)),
        "verdict": str(env.verdict),
    }


@dataclass(frozen=True)
class TrackingOutcome:
    """One tracking trial's measurements (the module docstring).

    Attributes
    ----------
    rms, max_abs : ndarray, shape (6,) [m, m, m, rad, rad, rad]
        Worst over the plants, per axis, over ``t >= transient``.
    peak_force : float [N]
        The largest commanded leg force over the plants and the run.
    settling : ndarray, shape (6,) [s]
        Worst settling time per axis over the plants; NaN where a run never settles.
    settled : bool
    score : float
        ``max_j err_j / tol_j`` of the objective's error: unit-free, how the chosen trial is picked.
    statuses : tuple of str
    violation : float
        The constraint (:func:`continuous_violation`).
    certified, continuous_certified : bool
        The sampled-data loop; the continuous-time loop (23) along the reference.
    force_bound : float [N]
        The certificate's proven bound (inf where none).
    failed_link, verdict : str or None, str
    """

    rms: np.ndarray
    max_abs: np.ndarray
    peak_force: float
    settling: np.ndarray
    settled: bool
    score: float
    statuses: tuple[str, ...]
    violation: float
    certified: bool
    continuous_certified: bool
    force_bound: float
    failed_link: str | None
    verdict: str

    def values(self, kind: str) -> tuple[float, float, float]:
        """Optuna's objectives of ``kind`` (:data:`TRACKING_OBJECTIVES`): worst translation axis [m], worst
        rotation axis [rad], peak commanded force [N]."""
        err = self.rms if kind == "rms" else self.max_abs
        return (float(np.max(err[:3])), float(np.max(err[3:])), float(self.peak_force))

    def attrs(self) -> dict:
        """JSON-ready user attributes of the trial (inf and NaN as None)."""
        fin = lambda x: float(x) if math.isfinite(x) else None  # noqa: E731
        return {
            "axes": {
                a: {"rms": fin(r), "max_abs": fin(m), "unit": u, "settling_time_s": fin(s)}
                for a, r, m, u, s in zip(AXES, self.rms, self.max_abs, AXIS_UNITS, self.settling)
            },
            "peak_force_N": fin(self.peak_force),
            "error_in_tolerances": fin(self.score),
            "settled": self.settled,
            "settling_time_s": fin(float(np.max(self.settling))) if self.settled else None,
            "violation": self.violation,
            "certified": self.certified,
            "continuous_certified": self.continuous_certified,
            "force_bound": fin(self.force_bound),
            "failed_link": self.failed_link,
            "verdict": self.verdict,
            "statuses": list(self.statuses),
        }


def trial_certificate(scenario: Scenario, spec: ControllerSpec):
    """The certificate of ``scenario`` with ``spec`` in place of its controller of that name, at :data:`TRIAL_BUDGET`."""
    from ..certify.envelope import certify_scenario

    designed = replace(scenario, controllers=tuple(spec if c.name == spec.name else c for c in scenario.controllers))
    return certify_scenario(designed, spec.name, **TRIAL_BUDGET)


def evaluate_tracking(
    scenarios,
    spec: ControllerSpec,
    space: SearchSpace,
    values: dict,
    tol: np.ndarray,
    transient: float,
    penalty: np.ndarray,
    kind: str,
) -> TrackingOutcome:
    """Measure one gain set ``values`` along the reference (the module docstring)."""
    new = designed_spec(spec, space, values)
    try:
        env = trial_certificate(scenarios[0], new)
        link = env.failed_link
        cert = (
            continuous_violation(env),
            bool(env.certified),
            bool(env.continuous_certified),
            float(env.force_bound),
            None if link is None else link.name,
            str(env.verdict),
        )
    except StewartError as err:  # recorded as this trial's failure, never as feasible
        cert = (VIOLATION_CAP, False, False, math.inf, "certificate", f"the certificate could not be computed: {err}")
    runs = run_tracking(scenarios, new, tol, transient, penalty)
    err = runs["rms"] if kind == "rms" else runs["max_abs"]
    score = float(np.max(err / tol))  # NaN stays NaN
    return TrackingOutcome(
        runs["rms"],
        runs["max_abs"],
        runs["peak_force"],
        runs["settling"],
        runs["settled"],
        score if math.isfinite(score) else math.inf,
        runs["statuses"],
        *cert,
    )
