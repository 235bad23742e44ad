"""``stewart design`` as a function: validate, open or resume the study, run it, choose, write."""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import __version__
from .._internal.executor import (
    CONNECT_TIMEOUT_S,
    MAX_WORKERS,
    Scheduler,
    check_connect_timeout,
    dask_client,
    parse_scheduler,
    tls_security,
)
from .._internal.names import check_name
from ..analysis.metrics import AXES, AXIS_UNITS
from ..errors import ValidationError
from ..io import atomic_output_dir, check_output_target
from ..platform.toml_file import read_toml
from ..simulation import Scenario
from ..simulation.scenario import MAX_SEED, scenario_from_dict
from .objective import (
    FORCE_CAP,
    OBJECTIVE_NAMES,
    TOL_FRACTION,
    payload_draws,
    tolerance,
    tolerance_record,
)
from .output import (
    designed_toml,
    toml_text,
    tracking_rows,
    trial_rows,
    write_design_json,
    write_pareto,
    write_trials,
)
from .space import SPAN, search_space
from .storage import (
    check_storage,
    complete_count,
    create_or_check_study,
    default_storage,
    open_storage,
)
from .study import DesignJob, build_region, run_study
from .tracking import (
    TRACKING_COLUMNS,
    TRACKING_OBJECTIVES,
    certificate_record,
    check_objective,
    check_transient,
    tracking_tolerance,
)

__all__ = ["MAX_DRAWS", "MAX_TRIALS", "MAX_WORKERS", "RECHECK_MAX", "DesignOptions", "DesignResult", "design"]

MAX_TRIALS = 1_000_000
MAX_DRAWS = 1000
#: Feasible trials (certified for the continuous-time loop (23) by DesignRegion), best settling time
#: first, re-checked by certify_scenario (the sampled-data loop the simulator runs) before giving up.
RECHECK_MAX = 3


@dataclass(frozen=True)
class DesignOptions:
    """Settings of one design run (the command's options).

    Attributes
    ----------
    controller : str
        The scenario's controller to tune (type tcac or ac).
    trials : int
        COMPLETE trials the study should hold (those already in it count).
    draws : int
        Payload draws besides the nominal plant.
    seed : int
        Seeds the payload draws and every sampler.
    storage : str, optional
        Optuna RDB URL; default ``sqlite:///<out>.optuna.db``.
    study_name : str, optional
        Default ``<scenario>-<controller>``.
    workers : int, optional
        Processes; default the CPUs this process may use (1: in this process).
    scheduler : str, optional
        Where the trials run, one of :data:`stewart._internal.executor.GRAMMAR` (``processes[:N]``,
        ``serial``, ``local:N``, ``tcp://HOST:PORT``, ``tls://HOST:PORT``); default ``processes``.
    dask : str, optional
        The older name of ``scheduler`` (``--dask``), kept as an alias; not both.
    tls : (ca_file, cert, key) of Path or None
        PEM files for a ``tls://`` scheduler (:func:`stewart._internal.executor.tls_security`).
    connect_timeout : float [s]
        How long a ``tcp://`` or ``tls://`` scheduler has to answer.
    span : float
        Factor each way of the gain ranges.
    box : (lower, upper), optional
        Six numbers each [m, rad]: the region R over which the envelope's constants are proven
        (it must hold q0 and q_d strictly inside); default: DesignRegion's own choice.
    force : bool
        Replace a non-empty ``--out`` folder that is not a stewart output.
    sets : tuple of str
        ``KEY.PATH=VALUE`` overrides of the scenario (:mod:`stewart.report.overrides`), applied before it
        is validated; the study, ``design.json`` and the designed TOML are those of the overridden
        scenario.
    transient : float, optional [s]
        Along a ``[task.reference]``: the tracking errors are measured over ``t >= transient`` (from 0 up to
        below the duration); default the scenario's ``task.transient``. Refused for a set point.
    objective : str, optional
        Along a ``[task.reference]``: ``"rms"`` (the default) or ``"max"``, the error Optuna minimises per unit
        group (:data:`stewart.design.tracking.TRACKING_OBJECTIVES`). Refused for a set point.
    """

    controller: str
    trials: int = 200
    draws: int = 2
    seed: int = 0
    storage: str | None = None
    study_name: str | None = None
    workers: int | None = None
    dask: str | None = None
    span: float = SPAN
    box: tuple | None = None
    force: bool = False
    sets: tuple[str, ...] = ()
    scheduler: str | None = None
    tls: tuple = (None, None, None)
    connect_timeout: float = CONNECT_TIMEOUT_S
    transient: float | None = None
    objective: str | None = None


@dataclass(frozen=True)
class DesignResult:
    """What a design run found.

    Attributes
    ----------
    status : str
        ``"designed"`` (gains certified for the sampled-data loop written), ``"designed_continuous"`` (along a
        reference: gains written that are certified for the continuous-time loop (23) alone, exit 3),
        ``"infeasible"`` (no
        feasible trial: none certified for the continuous-time loop (23), the search's constraint) or
        ``"not_recertified"`` (feasible trials, none confirmed by certify_scenario, whose verdict is
        about the sampled-data loop the simulator runs; the verdict names its failing link).
    trials, new_trials : int
        COMPLETE trials in the study, and how many this run added.
    chosen : dict or None
        The chosen trial's row (trials.csv) when designed.
    closest : dict or None
        The trial with the smallest violation when nothing is designed.
    verdict : str
        One line.
    """

    status: str
    storage: str
    study_name: str
    trials: int
    new_trials: int
    seconds: float
    out: Path
    chosen: dict | None = None
    closest: dict | None = None
    verdict: str = ""
    files: list[str] = field(default_factory=list)

    @property
    def exit_code(self) -> int:
        return 0 if self.status == "designed" else 3


def _int(option: str, value, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not low <= value <= high:
        raise ValidationError(option, value, f"a whole number from {low} to {high}")
    return int(value)


def _validate(opts: DesignOptions) -> tuple[int, int, int, Scheduler, object]:
    trials = _int("--trials", opts.trials, 1, MAX_TRIALS)
    draws = _int("--draws", opts.draws, 0, MAX_DRAWS)
    seed = _int("--seed", opts.seed, 0, MAX_SEED)
    workers = None if opts.workers is None else _int("--workers", opts.workers, 1, MAX_WORKERS)
    if not (isinstance(opts.span, (int, float)) and np.isfinite(opts.span) and 1 < opts.span <= 1e6):
        raise ValidationError("span", opts.span, "a number above 1 and at most 1e6")
    if not isinstance(opts.sets, (tuple, list)) or not all(isinstance(item, str) for item in opts.sets):
        raise ValidationError("sets", opts.sets, "a sequence of KEY.PATH=VALUE strings (one per --set)")
    if opts.dask is not None and opts.scheduler is not None:
        raise ValidationError("--dask", opts.dask, f"no --dask with --scheduler {opts.scheduler} (--dask is its older name)")
    if opts.dask is not None:
        where = parse_scheduler(opts.dask, workers, option="--dask")
    else:
        where = parse_scheduler(opts.scheduler, workers)
    check_connect_timeout(opts.connect_timeout)
    if not (isinstance(opts.tls, (tuple, list)) and len(opts.tls) == 3):
        raise ValidationError("tls", opts.tls, "(ca_file, cert, key), each a path or None")
    security = tls_security(where.text, *opts.tls)
    return trials, draws, seed, where, security


def _box(box, sc) -> tuple[np.ndarray, np.ndarray] | None:
    """``--box``: six finite numbers each, lower < upper, q0 and q_d strictly inside."""
    if box is None:
        return None
    try:
        lower, upper = (np.asarray(b, dtype=float) for b in box)
    except (TypeError, ValueError):
        raise ValidationError("--box", box, "LOWER and UPPER, six numbers each [m, rad]") from None
    if lower.shape != (6,) or upper.shape != (6,) or not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper))):
        raise ValidationError("--box", box, "LOWER and UPPER, six finite numbers each [m, rad]")
    def inside(q):
        return bool(np.all(lower < q) and np.all(q < upper))
    if not (np.all(lower < upper) and inside(sc.q0) and inside(sc.qd)):
        raise ValidationError("--box", [lower.tolist(), upper.tolist()], f"a box holding q0 = {sc.q0.tolist()} and "
                              f"q_d = {sc.qd.tolist()} strictly inside")
    return lower, upper


def _config(sc, space, draws: np.ndarray, seed: int, tol: np.ndarray, box, sets: tuple[str, ...],
            tracking: dict | None = None) -> dict:
    """What the study was made for: a rerun must match it to resume. ``tolerance`` is the six
    per-axis numbers [m, m, m, rad, rad, rad] (a study begun when it was one number is refused)."""
    config = {"tool": "stewart design", "scenario": sc.name, "controller": space.controller, "type": space.type,
              "space": space.describe(), "draws": draws.tolist(), "seed": seed, "tolerance": tol.tolist(),
              "duration": sc.duration, "control_period": sc.control_period, "force_limit": sc.force_limit,
              "q0": sc.q0.tolist(), "qd": sc.qd.tolist(),
              "box": None if box is None else [box[0].tolist(), box[1].tolist()]}
    if sets:  # only then: a study made before --set existed (or without it) still resumes
        config["overrides"] = list(sets)
    if tracking is not None:  # only along a reference: a set point's study made before it still resumes
        config.update(tracking)
    return config


def load_overridden(scenario_path: Path, sets: tuple[str, ...] = ()) -> tuple[dict, Scenario]:
    """The scenario file as a mapping with each ``--set`` applied in order, and that mapping validated.

    The mapping is what the designed TOML is written from, so that it is the scenario that was
    designed for, overrides included.

    Raises
    ------
    ValidationError
        A malformed ``--set`` or a path the scenario lacks (field ``--set KEY.PATH``), or the
        overridden scenario failing validation.
    """
    from ..campaign.expand import apply_overrides
    from ..report.overrides import parse_set
    data = read_toml(scenario_path, "scenario")
    items = [(key, value, f"--set {key}") for key, value in map(parse_set, sets)]
    apply_overrides(data, items, str(scenario_path))
    source = str(scenario_path) + (" with --set" if sets else "")
    return data, scenario_from_dict(copy.deepcopy(data), source=source, base_dir=scenario_path.parent, path=scenario_path)


def _tracking_options(opts: DesignOptions, sc) -> tuple[float, str | None]:
    """``--transient`` [s] and ``--objective`` along a reference, checked (the scenario's ``task.transient`` and
    ``"rms"`` by default), where ``--box`` is refused; for a set point (0, None), where either option is refused."""
    if sc.tracking:
        if opts.box is not None:
            raise ValidationError("--box", opts.box, "no --box with a [task.reference]: the tracking certificate proves "
                                  "its constants over regions it chooses around the path")
        return check_transient(opts.transient, sc), check_objective(opts.objective)
    for option, value in (("--transient", opts.transient), ("--objective", opts.objective)):
        if value is not None:
            raise ValidationError(option, value, "only with a [task.reference]: this scenario holds the set point q_d, "
                                  "whose objectives are the settling time and ITAE", sc.source)
    return 0.0, None


def _require_covered_loop(sc) -> None:
    """Refuse, before any trial, a scenario whose loop the certified envelope does not cover: every
    trial's constraint would fail at its first link, "assumptions" (docs/certify.md). Along a reference, the
    tracking chain's: a reference whose derivatives have proven bounds is covered."""
    from ..certify.envelope import loop_assumptions
    uncovered = loop_assumptions(sc, tracking=sc.tracking)
    if uncovered:
        u = uncovered[0]
        raise ValidationError(u.field, u.value, f"a loop the certified envelope covers, which this is not: {u.reason}",
                              sc.source)


def design(scenario_path: Path, out: Path, opts: DesignOptions, progress=None) -> DesignResult:
    """Tune ``opts.controller``'s gains under the certified envelope; write ``out``.

    Parameters
    ----------
    scenario_path : Path
        The scenario TOML file, or a shipped scenario's name (``opts.sets`` overrides its fields).
    out : Path
        Output folder, written atomically (new, empty, or an earlier stewart output).
    opts : DesignOptions
    progress : callable, optional
        ``progress(complete, total)`` as trials finish.

    Returns
    -------
    DesignResult
        ``exit_code`` 0 when certified gains were written, 3 when not.

    Raises
    ------
    ValidationError
        Bad input, naming the option; nothing is written then.
    """
    t0 = time.perf_counter()
    trials, n_draws, seed, where, security = _validate(opts)
    from .._internal.shipped import resolve_scenario  # a path, or the name of a shipped scenario ("paper")
    scenario_path, out = resolve_scenario(scenario_path), Path(out)
    sets = tuple(opts.sets)
    data, sc = load_overridden(scenario_path, sets)
    transient, kind = _tracking_options(opts, sc)
    _require_covered_loop(sc)
    space = search_space(sc, opts.controller, opts.span)
    box = _box(opts.box, sc)
    check_output_target(out, opts.force, sc.input_files)
    url = check_storage(opts.storage if opts.storage is not None else default_storage(out), out,
                        missing_folder_ok=opts.storage is None)
    study_name = check_name(opts.study_name or f"{sc.name}-{opts.controller}", "--study-name")
    spec = sc.controller(opts.controller)
    draws = payload_draws(spec, n_draws, seed)
    tol = tracking_tolerance(sc) if sc.tracking else tolerance(sc)  # (6,) [m, m, m, rad, rad, rad]
    job = DesignJob(sc, opts.controller, url, study_name, trials, draws, float(opts.span), box, transient, kind or "rms")
    tracking = None if not sc.tracking else {"reference": sc.reference_description, "transient": transient,
                                             "objective": kind}
    with dask_client(where, security, opts.connect_timeout) as client:
        if opts.storage is None:  # the default database goes beside --out, whose folder may be new
            out.absolute().parent.mkdir(parents=True, exist_ok=True)
        storage = open_storage(url)
        study = create_or_check_study(storage, study_name, _config(sc, space, draws, seed, tol, box, sets, tracking))
        if not study.trials:  # a new study starts from the scenario's own gains (the centre of the space)
            study.enqueue_trial(space.centre())
        done = complete_count(study)
        workers = where.workers or 1  # a Dask client's size is its own
        serial = client is None and workers == 1
        region = build_region(sc, opts.controller, box) if serial and done < trials and not sc.tracking else None
        report = (lambda n: progress(n, trials)) if progress is not None else None
        if report is not None:
            report(done)
        run_study(job, done, workers, seed, client=client, progress=report, region=region)
    total = complete_count(study)
    if sc.tracking:
        rows = tracking_rows(study.get_trials(deepcopy=False), space.names)
        return _finish_tracking(scenario_path, data, out, opts, sc, space, rows, url, study_name, total, total - done,
                                draws, seed, t0, tol, transient, kind)
    rows = trial_rows(study.get_trials(deepcopy=False), space.names)
    return _finish(scenario_path, data, out, opts, sc, space, rows, url, study_name, total, total - done, draws,
                   seed, t0)


def _finish(scenario_path, data, out, opts, sc, space, rows, url, study_name, total, new, draws, seed, t0):
    from ..certify.envelope import certify_scenario
    feasible = sorted((r for r in rows if r["state"] == "COMPLETE" and r["feasible"]),
                      key=lambda r: (r["settling_time_s"], r["itae"], r["number"]))
    name = f"{sc.name}-{opts.controller}-designed"
    toml_name = f"{name}.toml"
    chosen = written = certificate = None
    checks = []
    for r in feasible[:RECHECK_MAX]:
        values = {k: r[k] for k in space.names}
        candidate = designed_toml(data, scenario_path, opts.controller, space.gain_params(values),
                                  name if len(name) <= 64 else None)
        designed = scenario_from_dict(candidate, source=str(out / toml_name), base_dir=scenario_path.parent)
        cert = certify_scenario(designed, opts.controller)
        link = cert.failed_link
        checks.append({"trial": r["number"], "certified": bool(cert.certified), "force_bound": float(cert.force_bound),
                       "failed_link": None if link is None else str(getattr(link, "name", link)),
                       "continuous_certified": bool(getattr(cert, "continuous_certified", cert.certified)),
                       "verdict": str(cert.verdict)})
        certificate = certificate_record(cert)
        if cert.certified:
            chosen, written = r, candidate
            break
    done = [r for r in rows if r["state"] == "COMPLETE" and r["violation"] is not None]
    closest = None if chosen is not None or not done else min(done, key=lambda r: (r["violation"], r["number"]))
    if chosen is not None:
        status = "designed"
        verdict = (f"trial {chosen['number']}: settling {chosen['settling_time_s']:.4g} s, ITAE {chosen['itae']:.4g}; "
                   f"{checks[-1]['verdict']}")
    elif feasible:
        status = "not_recertified"
        verdict = (f"{len(feasible)} trials are certified for the continuous-time loop (23), the search's constraint "
                   f"(DesignRegion), but certify_scenario, the certificate of the sampled-data loop the simulator runs "
                   f"(zero-order hold at T_c = {sc.control_period * 1e3:g} ms, t in [0, {sc.duration:g}] s), did not "
                   f"confirm the best {len(checks)}: trial {checks[0]['trial']}: {checks[0]['verdict']}")
    else:
        status = "infeasible"
        verdict = ("no trial is certified for the continuous-time loop (23), the search's constraint"
                   + _closest_text(closest))
    summary = {
        **_record_head(scenario_path, opts, sc, space, status, verdict, url, study_name, total, new, feasible, rows),
        "objectives": list(OBJECTIVE_NAMES), "tolerance": tolerance_record(sc),
        "force_cap_N": FORCE_CAP * sc.force_limit, "force_limit": sc.force_limit,
        "seed": seed, "draws_kg": draws, "space": space.describe(), "box": _box(opts.box, sc),
        "chosen": chosen, "closest": closest, "rechecks": checks, "certificate": certificate,
        "designed_scenario": toml_name if written else None,
    }
    files = ["trials.csv", "pareto.png", "design.json"] + ([toml_name] if written else [])
    with atomic_output_dir(out, opts.force, sc.input_files, kind="design") as tmp:
        write_trials(rows, space.names, tmp / "trials.csv")
        write_pareto(rows, sc.force_limit, chosen["number"] if chosen else None, tmp / "pareto.png",
                     f"{sc.name} / {opts.controller}: {total} trials")
        write_design_json(summary, tmp / "design.json")
        if written is not None:
            (tmp / toml_name).write_text(toml_text(written), encoding="utf-8")
    return DesignResult(status, url, study_name, total, new, time.perf_counter() - t0, out, chosen, closest, verdict,
                        files)


def _finish_tracking(scenario_path, data, out, opts, sc, space, rows, url, study_name, total, new, draws, seed, t0,
                     tol, transient, kind):
    """Choose, re-certify and write a tracking design (:mod:`.tracking`).

    The feasible trials (continuous-time loop (23) certified along the reference at the search's budgets) are
    ranked by their worst axis's error counted in its own tolerance (unit-free), then the peak commanded force;
    the best are certified again by certify_scenario at its default budgets. Gains certified for the
    sampled-data loop are ``designed`` (exit 0); gains certified for the continuous-time loop alone are written
    too, as ``designed_continuous`` (exit 3), and ``design.json``'s ``certificate.loop`` says so."""
    from ..certify.envelope import certify_scenario
    feasible = sorted((r for r in rows if r["state"] == "COMPLETE" and r["feasible"]),
                      key=lambda r: (_or_inf(r["error_in_tolerances"]), _or_inf(r["peak_force_N"]), r["number"]))
    name = f"{sc.name}-{opts.controller}-designed"
    toml_name = f"{name}.toml"
    chosen = written = certificate = None
    continuous = None  # (row, scenario mapping, certificate record) of the first certified for (23) alone
    checks = []
    for r in feasible[:RECHECK_MAX]:
        values = {k: r[k] for k in space.names}
        candidate = designed_toml(data, scenario_path, opts.controller, space.gain_params(values),
                                  name if len(name) <= 64 else None)
        designed = scenario_from_dict(candidate, source=str(out / toml_name), base_dir=scenario_path.parent)
        cert = certify_scenario(designed, opts.controller)
        record = certificate_record(cert)
        checks.append({"trial": r["number"], **{k: record[k] for k in ("loop", "certified", "continuous_certified",
                                                                       "force_bound_N", "failed_link", "verdict")}})
        if cert.certified:
            chosen, written, certificate = r, candidate, record
            break
        if cert.continuous_certified and continuous is None:
            continuous = (r, candidate, record)
    status = "designed" if chosen is not None else None
    if chosen is None and continuous is not None:
        chosen, written, certificate = continuous
        status = "designed_continuous"
    done = [r for r in rows if r["state"] == "COMPLETE" and r["violation"] is not None]
    closest = None if chosen is not None or not done else min(done, key=lambda r: (r["violation"], r["number"]))
    if chosen is not None:
        verdict = (f"trial {chosen['number']}: {_tracking_summary(chosen, kind, transient)}; "
                   f"{certificate['verdict']}")
    elif feasible:
        status = "not_recertified"
        verdict = (f"{len(feasible)} trials are certified for the continuous-time loop (23) along the reference at the "
                   f"search's leaf budgets, but certify_scenario at its default budgets did not confirm the best "
                   f"{len(checks)}: trial {checks[0]['trial']}: {checks[0]['verdict']}")
    else:
        status = "infeasible"
        verdict = ("no trial is certified for the continuous-time loop (23) along the reference, the search's constraint"
                   + _closest_text(closest))
    summary = {
        **_record_head(scenario_path, opts, sc, space, status, verdict, url, study_name, total, new, feasible, rows),
        "reference": sc.reference_description, "transient_s": transient, "objective": kind,
        "objectives": list(TRACKING_OBJECTIVES[kind]),
        "tolerance": {"values": tol.tolist(), "axes": list(AXES), "units": list(AXIS_UNITS),
                      "source": "scenario" if sc.tolerance is not None else f"{TOL_FRACTION:.0%} of the path's reach"},
        "force_limit": sc.force_limit, "seed": seed, "draws_kg": draws, "space": space.describe(),
        "chosen": chosen, "closest": closest, "rechecks": checks, "certificate": certificate,
        "designed_scenario": toml_name if written else None,
    }
    files = ["trials.csv", "pareto.png", "design.json"] + ([toml_name] if written else [])
    with atomic_output_dir(out, opts.force, sc.input_files, kind="design") as tmp:
        write_trials(rows, space.names, tmp / "trials.csv", TRACKING_COLUMNS)
        write_pareto(rows, sc.force_limit, chosen["number"] if chosen else None, tmp / "pareto.png",
                     f"{sc.name} / {opts.controller}: {total} trials", x_key="error_in_tolerances",
                     x_label=f"worst axis's {kind} error after {transient:g} s, in its tolerance (worst plant)")
        write_design_json(summary, tmp / "design.json")
        if written is not None:
            (tmp / toml_name).write_text(toml_text(written), encoding="utf-8")
    return DesignResult(status, url, study_name, total, new, time.perf_counter() - t0, out, chosen, closest, verdict,
                        files)


def _record_head(scenario_path, opts, sc, space, status, verdict, url, study_name, total, new, feasible, rows) -> dict:
    """The keys that open design.json for a set point and a reference alike (in this order)."""
    return {
        "tool": "stewart design", "version": __version__, "scenario": sc.name, "source": str(scenario_path),
        "overrides": list(opts.sets),
        "controller": opts.controller, "type": space.type, "status": status, "verdict": verdict,
        "storage": url, "study_name": study_name, "trials_complete": total, "trials_added": new,
        "trials_feasible": len(feasible), "trials_total_rows": len(rows),
    }


def _closest_text(closest: dict | None) -> str:
    """The infeasible verdict's tail: the trial nearest to feasible and its failing link ("" without one)."""
    if closest is None:
        return ""
    return (f"; the closest, trial {closest['number']} (violation {closest['violation']:.4g}), fails at "
            f"{closest['failed_link']}: {closest['verdict']}")


def _or_inf(value) -> float:
    """A recorded number, or inf where the record holds None (an unbounded or NaN value): ranked last."""
    return float("inf") if value is None else float(value)


def _tracking_summary(row: dict, kind: str, transient: float) -> str:
    """The chosen trial's objectives in words: the worst axis of each unit group, the peak force, settling."""
    axes = row["axes"] or {}
    key = "rms" if kind == "rms" else "max_abs"
    parts = []
    for unit in ("m", "rad"):
        group = {a: rec[key] for a, rec in axes.items() if rec["unit"] == unit and rec[key] is not None}
        if group:
            worst = max(group, key=group.get)
            parts.append(f"{kind} error {group[worst]:.4g} {unit} ({worst})")
    settled = (f"settles by {row['settling_time_s']:.4g} s" if row["settled"]
               else "never settles into its tolerance on some axis")
    return (f"after {transient:g} s, worst {' and '.join(parts)}; peak commanded force {_or_inf(row['peak_force_N']):.4g} N; "
            f"{settled}")
