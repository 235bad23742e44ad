"""``stewart cue``'s folder: the reference table, the cue's signals, a summary and the figure."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .check import DEFAULT_MAX_COND, MotionCheck, check_motion
from .params import WashoutParams
from .vehicle_log import VehicleLog
from .washout import Cue, classical_washout

__all__ = ["CueRun", "cue_log", "write_cue", "cue_metrics", "perceived_scores", "METHODS", "REFERENCE_FILE",
           "SIGNALS_FILE", "SUMMARY_FILE", "FIGURE_FILE"]

REFERENCE_FILE, SIGNALS_FILE, SUMMARY_FILE, FIGURE_FILE = "reference", "cue", "summary.json", "cue.png"
_POSE = ("X", "Y", "Z", "beta", "gamma", "delta")


@dataclass(frozen=True, eq=False)
class CueRun:
    """A cued log: the classical motion, the motion the controller is given (governed where the classical one
    leaves a limit), its table and check, the governor's scale and the summary."""

    cue: Cue
    platform: object  # stewart.platform.Platform
    q: np.ndarray  # (n, 6): the pose written, from home
    kappa: np.ndarray  # (n,): the governor's scale (ones when it did not act)
    table: object  # stewart.trajectory.table.Table
    check: MotionCheck
    summary: dict

    @property
    def f_tilt(self) -> np.ndarray:
        """The tilt coordination's share of the delivered specific force (n, 3) [m/s^2], as governed."""
        from .washout import tilt_share

        return tilt_share(self.kappa[:, None] * self.cue.tilt, self.platform.gravity)


def cue_metrics(cue: Cue, check: MotionCheck) -> dict:
    """Per axis, the RMSE and the correlation of the delivered specific force [m/s^2] and angular rate [rad/s]
    against the demanded (scaled, limited) ones, at the log's rows."""
    rows = np.searchsorted(check.t, cue.t)  # the log's rows are among the check's times
    out = {}
    for name, demanded, got in (("f", cue.f_demanded, check.f_delivered[rows]),
                                ("omega", cue.omega_demanded, check.omega_delivered[rows])):
        for j, axis in enumerate("xyz"):
            d, g = demanded[:, j], got[:, j]
            spread = np.std(d) * np.std(g)
            corr = float(np.mean((d - d.mean()) * (g - g.mean())) / spread) if spread > 0 else None
            out[f"{name}_{axis}"] = {"rmse": float(np.sqrt(np.mean((g - d) ** 2))), "correlation": corr}
    return out


def _check_summary(check: MotionCheck, platform, max_cond: float) -> dict:
    return {"feasible": check.feasible, "max_cond": max_cond, "violations": check.violations,
            "stroke": None if platform.stroke is None else list(platform.stroke),
            "leg_length_range_m": [float(np.nanmin(check.L)), float(np.nanmax(check.L))],
            "peak_leg_speed_m_s": float(np.nanmax(np.abs(check.L_dot))),
            "leg_speed_limit_m_s": platform.leg_speed_limit,
            "peak_cond": float(np.nanmax(check.cond)),
            "peak_force_N": float(np.nanmax(np.abs(check.tau))), "force_limit_N": platform.force_limit,
            "sampled_at": "the log's rows and midway between them (estimates of exact tracking)"}


def perceived_scores(log: VehicleLog, check: MotionCheck, cue: Cue, params: WashoutParams, gravity: float) -> dict:
    """The perceived cue of the checked motion against the vehicle's own (the log's specific force and angular
    rate, unscaled), both through the vestibular model (:mod:`stewart.cueing.vestibular`), at the log's rows: per
    axis, the RMSE and the correlation."""
    from .vehicle_log import STANDARD_GRAVITY
    from .vestibular import perceive, perception_scores

    t = log.t - log.t[0]
    rows = np.searchsorted(check.t, cue.t)
    vehicle = perceive(t, log.f - np.array([0.0, 0.0, STANDARD_GRAVITY]), log.omega, params.vestibular)
    platform = perceive(t, check.f_delivered[rows] - np.array([0.0, 0.0, gravity]), check.omega_delivered[rows],
                        params.vestibular)
    return {"specific_force": perception_scores(platform[0], vehicle[0]),
            "angular_rate": perception_scores(platform[1], vehicle[1]),
            "against": "the vehicle's perceived cue (its log, unscaled), both through the vestibular model",
            "units": "m/s^2 for the specific force, rad/s for the angular rate"}


METHODS = ("classical", "mpc")


def cue_log(log: VehicleLog, params: WashoutParams, platform, max_cond: float = DEFAULT_MAX_COND,
            governor: bool = True, method: str = "classical") -> CueRun:
    """Cue ``log`` on ``platform`` with the classical washout or the MPC (``method``), build its reference table and
    check it; where it leaves a limit and ``governor`` is on, govern it (:mod:`stewart.cueing.governor`) and check
    again. The summary holds the check, the cue's delivered-against-demanded metrics and the perceived scores, for
    the motion as cued (under ``method``'s name) and as governed."""
    from ..errors import ValidationError
    from ..trajectory.table import Table
    from .governor import govern

    if method not in METHODS:
        raise ValidationError("--method", method, "classical or mpc")
    stats = None
    if method == "classical":
        cue = classical_washout(log, params, platform.gravity)
    else:
        from .mpc import mpc_cueing

        cue, stats = mpc_cueing(log, params, platform)
    table = Table(f"{log.source} (cued)", cue.t, cue.q)
    check = check_motion(platform, table, cue.eye_point, max_cond, params.governor.stroke_margin)
    summary = {
        "algorithm": "classical washout" if method == "classical" else "model-predictive cueing (OSQP)",
        "method": method,
        "log": {"file": log.source, "rows": int(log.t.shape[0]), "duration_s": log.duration, "step_s": log.step,
                "t0_s": float(log.t[0])},
        "platform": platform.name,
        "parameters": params.model_dump(),
        "limited_share": {"specific_force": dict(zip("xyz", cue.limited.mean(axis=0).tolist())),
                          "tilt_rate_or_acceleration": dict(zip(("roll", "pitch"),
                                                                cue.rate_limited.mean(axis=0).tolist()))},
        method: {"check": _check_summary(check, platform, max_cond), "metrics": cue_metrics(cue, check),
                 "perceived": perceived_scores(log, check, cue, params, platform.gravity)},
    }
    if stats is not None:
        summary["mpc"]["optimisation"] = stats.to_dict()
    q, kappa = cue.q, np.ones(len(cue.t))
    if check.feasible or not governor:
        summary["governor"] = {"acted": False, "why": "the cued motion is inside every limit" if check.feasible
                               else "turned off"}
    else:
        gov = govern(platform, cue.t, cue.q, cue.eye_point, params.governor, max_cond)
        q, kappa, table, check = gov.q, gov.kappa, gov.table, gov.check
        removed = (1.0 - kappa)[:, None] * np.abs(cue.q)
        summary["governor"] = {
            "acted": True, "rounds": gov.rounds, "feasible": gov.feasible, "min_scale": float(kappa.min()),
            "share_of_time_scaled": float(np.mean(kappa < 1.0)),
            "cut": {name: {"max": float(removed[:, j].max()), "rms": float(np.sqrt(np.mean(removed[:, j] ** 2)))}
                    for j, name in enumerate(_POSE)},
            "units": "m for X, Y, Z; rad for beta, gamma, delta",
            "check": _check_summary(check, platform, max_cond), "metrics": cue_metrics(cue, check),
            "perceived": perceived_scores(log, check, cue, params, platform.gravity)}
    summary["feasible"] = check.feasible
    return CueRun(cue, platform, q, kappa, table, check, summary)


def write_cue(run: CueRun, folder: Path, fmt: str, log_file: Path | None = None, params_file: Path | None = None,
              title: str = "", extra_files: dict | None = None) -> list[str]:
    """Write the run into the (new, empty) ``folder``: ``reference.<fmt>`` (t and the pose, which ``stewart run`` reads
    as ``[task.reference] type = "table"``), ``cue.<fmt>`` (every signal), ``summary.json`` and ``cue.png``.
    ``extra_files``: more files of the folder (role -> name) for the summary to list."""
    from ..io import write_summary, write_table
    from .figure import cue_figure

    cue, check = run.cue, run.check
    ext = {"csv": ".csv", "parquet": ".parquet"}[fmt]
    reference = {"t": cue.t, **{name: run.q[:, j] for j, name in enumerate(_POSE)}}
    write_table(reference, folder / f"{REFERENCE_FILE}{ext}", fmt)
    rows = np.searchsorted(check.t, cue.t)
    signals = {"t": cue.t, "governor_scale": run.kappa}
    f_tilt = run.f_tilt
    for j, axis in enumerate("xyz"):
        signals[f"f_demanded_{axis}"] = cue.f_demanded[:, j]
        signals[f"f_delivered_{axis}"] = check.f_delivered[rows, j]
        signals[f"f_tilt_{axis}"] = f_tilt[:, j]
    for j, axis in enumerate("xyz"):
        signals[f"omega_demanded_{axis}"] = cue.omega_demanded[:, j]
        signals[f"omega_delivered_{axis}"] = check.omega_delivered[rows, j]
    for i in range(6):
        signals[f"L_{i + 1}"] = check.L[rows, i]
    for i in range(6):
        signals[f"tau_{i + 1}"] = check.tau[rows, i]
    write_table(signals, folder / f"{SIGNALS_FILE}{ext}", fmt)
    summary = dict(run.summary)
    for key, path in (("log", log_file), ("parameters_file", params_file)):
        if path is not None:
            digest = hashlib.sha256(Path(path).read_bytes()).hexdigest()
            if key == "log":
                summary["log"] = {**summary["log"], "sha256": digest}
            else:
                summary[key] = {"file": str(path), "sha256": digest}
    summary["files"] = {"reference": f"{REFERENCE_FILE}{ext}", "signals": f"{SIGNALS_FILE}{ext}",
                        "figure": FIGURE_FILE, **(extra_files or {})}
    write_summary(summary, folder / SUMMARY_FILE)
    cue_figure(cue, check, run.platform, folder / FIGURE_FILE, title, run.kappa, f_tilt)
    return [f"{REFERENCE_FILE}{ext}", f"{SIGNALS_FILE}{ext}", SUMMARY_FILE, FIGURE_FILE]
