"""The files of a design output folder: ``trials.csv``, ``pareto.png``, ``design.json`` and the
designed scenario ``<scenario>-<controller>-designed.toml``."""

from __future__ import annotations

import copy
import csv
import io
import math
from pathlib import Path

import numpy as np
import tomli_w

from ..io import write_summary

__all__ = [
    "TRIAL_COLUMNS",
    "designed_toml",
    "pareto_front",
    "tracking_rows",
    "trial_rows",
    "write_design_json",
    "write_pareto",
    "write_trials",
]

#: Columns of trials.csv after the searched parameters.
TRIAL_COLUMNS = ("settling_time_s", "itae", "force_bound_N", "violation", "feasible", "certified", "failed_link",
                 "run_statuses", "verdict")


def trial_rows(trials, param_names: list[str]) -> list[dict]:
    """One dict per trial (every state), ordered by trial number."""
    rows = []
    for t in sorted(trials, key=lambda t: t.number):
        a = t.user_attrs
        values = t.values if t.values is not None else [None] * 3
        fb = a.get("force_bound", math.inf if "violation" in a else None)
        viol = a.get("violation")
        row = {"number": t.number, "state": t.state.name}
        row.update({k: t.params.get(k) for k in param_names})
        row.update({"settling_time_s": values[0], "itae": values[1], "force_bound_N": fb, "violation": viol,
                    "feasible": None if viol is None else bool(viol <= 0), "certified": a.get("certified"),
                    "failed_link": a.get("failed_link"), "run_statuses": ";".join(a.get("statuses", [])),
                    "verdict": a.get("verdict")})
        rows.append(row)
    return rows


def tracking_rows(trials, param_names: list[str]) -> list[dict]:
    """One dict per trial of a tracking design (every state), ordered by trial number: the searched values,
    the per-axis errors (``rms_<axis>_<unit>``, ``max_<axis>_<unit>``: worst over the plants, after the
    transient), the peak commanded force and the certificate's numbers (:data:`.tracking.TRACKING_COLUMNS`);
    ``axes`` keeps the per-axis record (:meth:`.tracking.TrackingOutcome.attrs`) for ``design.json``."""
    rows = []
    for t in sorted(trials, key=lambda t: t.number):
        a = t.user_attrs
        viol = a.get("violation")
        row = {"number": t.number, "state": t.state.name}
        row.update({k: t.params.get(k) for k in param_names})
        for axis, rec in a.get("axes", {}).items():
            row[f"rms_{axis}_{rec['unit']}"] = rec["rms"]
            row[f"max_{axis}_{rec['unit']}"] = rec["max_abs"]
        row.update({key: a.get(key) for key in ("peak_force_N", "error_in_tolerances", "settled", "settling_time_s",
                                                "continuous_certified", "certified", "failed_link", "verdict")})
        row.update({"force_bound_N": a.get("force_bound"), "violation": viol,
                    "feasible": None if viol is None else bool(viol <= 0),
                    "run_statuses": ";".join(a.get("statuses", [])), "axes": a.get("axes")})
        rows.append(row)
    return rows


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("inf" if v > 0 else "-inf" if v < 0 else "nan")
    return str(v)


def write_trials(rows: list[dict], param_names: list[str], path: Path, columns=TRIAL_COLUMNS) -> None:
    """``trials.csv``: number, state, the parameters, then ``columns`` (:data:`TRIAL_COLUMNS` for a set point,
    :data:`.tracking.TRACKING_COLUMNS` along a reference)."""
    cols = ["number", "state", *param_names, *columns]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow([_cell(r.get(c)) for c in cols])
    Path(path).write_text(buf.getvalue(), encoding="utf-8")


def pareto_front(points: np.ndarray) -> np.ndarray:
    """Indices of the non-dominated points of ``points`` (shape (n, 2), both minimised), by x."""
    order = np.lexsort((points[:, 1], points[:, 0]))
    front, best = [], math.inf
    for i in order:
        if points[i, 1] < best:
            front.append(i)
            best = points[i, 1]
    return np.array(front, dtype=int)


def write_pareto(rows: list[dict], force_limit: float, chosen: int | None, path: Path, title: str,
                 x_key: str = "settling_time_s", x_label: str = "settling time, worst plant [s]") -> None:
    """``pareto.png``: the continuous-time envelope's certified force bound against ``x_key`` (settling time;
    along a reference the error in tolerances), feasible and infeasible trials marked, the feasible Pareto
    front drawn, the chosen trial starred."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    done = [r for r in rows if r["state"] == "COMPLETE" and r.get(x_key) is not None]
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=120)
    cap = 100 * force_limit
    styles = ((False, {"marker": "x", "color": "tab:red", "label": "infeasible (continuous-time loop not certified)"}),
              (True, {"marker": "o", "color": "tab:green", "label": "feasible (continuous-time loop (23) certified)"}))
    for feasible, style in styles:
        pts = [(r[x_key], min(r["force_bound_N"] if r["force_bound_N"] is not None else cap, cap))
               for r in done if bool(r["feasible"]) == feasible]
        if pts:
            p = np.array(pts)
            ax.scatter(p[:, 0], p[:, 1], s=18, alpha=0.7, linestyle="none", **style)
            if feasible:
                f = pareto_front(p)
                ax.step(p[f, 0], p[f, 1], where="post", color="tab:green", lw=1, label="Pareto front (feasible)")
    if chosen is not None:
        r = next(r for r in rows if r["number"] == chosen)
        ax.scatter([r[x_key]], [r["force_bound_N"]], marker="*", s=220, color="gold", edgecolor="k",
                   zorder=5, label=f"chosen (trial {chosen})")
    ax.axhline(force_limit, color="k", ls="--", lw=1, label=f"force limit {force_limit:.3g} N")
    ax.set_yscale("log")
    ax.set_xlabel(x_label)
    ax.set_ylabel("force bound certified for the continuous-time loop [N]\n(unbounded: drawn at 100 x limit)")
    ax.set_title(title)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def write_design_json(summary: dict, path: Path) -> None:
    write_summary(summary, path)


def designed_toml(scenario: dict, source: Path, controller: str, gain_params: dict, name: str | None = None) -> dict:
    """A copy of the scenario mapping ``scenario`` (read from the file ``source``, overrides
    applied), with ``controller``'s gains replaced by ``gain_params`` (keys set to None are
    removed), and a relative ``plant.file`` or reference table ``task.reference.file`` made
    absolute, so the new file can live anywhere."""
    data = copy.deepcopy(scenario)
    for table in data.get("controller", []):
        if table.get("name") == controller:
            table.update(gain_params)
            for key in [k for k, v in table.items() if v is None]:
                del table[key]
    reference = data.get("task", {}).get("reference", {})
    for holder in (data.get("plant", {}), reference if isinstance(reference, dict) else {}):
        if isinstance(holder.get("file"), str) and not Path(holder["file"]).is_absolute():
            holder["file"] = str((Path(source).resolve().parent / holder["file"]).resolve())
    if name is not None:
        data["name"] = name
    return data


def toml_text(data: dict) -> str:
    """The designed scenario as TOML text."""
    return tomli_w.dumps(data)
