"""Every number the report prints, computed from the run tables (as read back from the CSVs)."""

from __future__ import annotations

import numpy as np

from ..analysis import force_bound, force_bound_along, run_metrics, settling_time, theorem1_conditions
from ..kinematics import scan_path
from ..simulation import AXES, Scenario, build_controller
from . import verdicts as V

__all__ = ["run_numbers", "impulse_response", "bound_margin", "scenario_evidence", "TOLERANCES"]

TOLERANCES = (1e-2, 1e-3, 1e-4)


def _err(table) -> np.ndarray:
    return np.column_stack([table[f"e_{a}"] for a in AXES])


def _cmd(table) -> np.ndarray:
    return np.column_stack([table[f"tau_cmd_{i}"] for i in range(1, 7)])


def _phi(table) -> np.ndarray:
    return np.column_stack([table[f"phi_hat_{k}"] for k in range(1, 4)])


def run_numbers(table, force_limit: float, status: str) -> dict:
    """The metrics row of one run, plus the commanded peak and the estimate range."""
    m = run_metrics(table, force_limit, TOLERANCES)
    cmd = np.abs(_cmd(table))
    phi = _phi(table)
    itae = float(sum(m["itae"].values()))
    return {
        "status": status,
        "rows": int(len(table["t"])),
        "t_end": float(table["t"][-1]),
        "settling": {k: v["overall"] for k, v in m["settling_time"].items()},
        "itae_sum": itae,
        "peak_applied": m["peak_abs_tau"]["overall"],
        "peak_commanded": float(np.nanmax(cmd)),
        "commanded_at_t0": float(np.max(cmd[0])),
        "time_at_limit": m["time_at_limit"]["any"],
        "final_error_max": m["final_error_max_abs"],
        "final_phi_hat": m["final_phi_hat"],
        "phi_min_seen": phi.min(axis=0).tolist(),
        "phi_max_seen": phi.max(axis=0).tolist(),
        "worst_cond_J": m.get("worst_cond_J"),
    }


def impulse_response(calm, kicked, start: float, stop: float, tol: float = 1e-3) -> dict:
    """How the impulse moved a run: the largest |e_kicked - e_calm| after ``start`` and the time
    after ``stop`` until that difference stays below ``tol`` (None if it never does)."""
    n = min(len(calm["t"]), len(kicked["t"]))
    t = kicked["t"][:n]
    diff = np.abs(_err(kicked)[:n] - _err(calm)[:n]).max(axis=1)
    after = t >= start - 1e-12
    peak = float(diff[after].max()) if after.any() else float("nan")
    post = t >= stop - 1e-12
    rec = settling_time(t[post], diff[post], tol) if post.any() else None
    return {"peak_deviation": peak, "recovery_time": rec}


def bound_margin(scenario: Scenario, name: str, table) -> dict:
    """(39) along a run against the commanded force, and (39) at q0."""
    gains = build_controller(scenario.controller(name)).gains
    Q = np.column_stack([table[f"q_{a}"] for a in AXES])
    cmd = np.abs(_cmd(table)).max(axis=1)
    ok = np.isfinite(cmd) & np.all(np.isfinite(Q), axis=1)
    b = force_bound_along(scenario.model, Q[ok], gains)
    ratio = b.bound39 / np.maximum(cmd[ok], 1e-300)
    return {"min_ratio": float(ratio.min()), "bound39_at_q0": float(force_bound(scenario.model, scenario.q0, gains).bound39),
            "bound39_max_along_run": float(b.bound39.max()), "peak_commanded": float(cmd[ok].max())}


def scenario_evidence(calm_sc: Scenario, window: tuple[float, float], tables: dict, kicked_tables: dict,
                      statuses: dict, kicked_statuses: dict, theorem_samples: int = 2000) -> dict:
    """All numbers and the six verdicts for one scenario.

    Parameters
    ----------
    calm_sc : Scenario
        The scenario without its disturbance.
    window : (start, stop) [s]
        The impulse of the disturbed variant.
    tables, kicked_tables : dict of controller name to table
        The runs without and with the impulse (as read back from their CSVs).
    statuses, kicked_statuses : dict of controller name to status
    """
    limit = calm_sc.force_limit
    calm = {k: run_numbers(tables[k], limit, statuses[k]) for k in tables}
    kicked = {k: run_numbers(kicked_tables[k], limit, kicked_statuses[k]) for k in kicked_tables}
    spec = calm_sc.controller("TCAC").params
    scan = scan_path(calm_sc.model, calm_sc.q0, calm_sc.qd)
    both_done = all(v["status"] == "completed" for v in calm.values())
    kicked_done = both_done and all(v["status"] == "completed" for v in kicked.values())
    imp = {k: impulse_response(tables[k], kicked_tables[k], *window) for k in tables}
    bounds = {k: bound_margin(calm_sc, k, tables[k]) for k in tables}
    gains = build_controller(calm_sc.controller("TCAC")).gains
    theorem = theorem1_conditions(calm_sc.model, gains, calm_sc.q0, calm_sc.qd, phi_true=calm_sc.plant.phi,
                                  samples=theorem_samples, chi_samples=max(50, theorem_samples // 5), seed=0)
    all_runs = {**{f"{k}": v for k, v in calm.items()}, **{f"{k} (impulse)": v for k, v in kicked.items()}}
    verdicts = {
        "C1": V.verdict_c1(calm["TCAC"]["settling"], calm["AC"]["settling"], both_done),
        "C2": V.verdict_c2({k: v["peak_commanded"] for k, v in all_runs.items()}, limit),
        "C3": V.verdict_c3({k: v["phi_min_seen"] for k, v in all_runs.items()},
                           {k: v["phi_max_seen"] for k, v in all_runs.items()}, spec["phi_min"], spec["phi_max"]),
        "C4": V.verdict_c4({k: v["peak_deviation"] for k, v in imp.items()},
                           {k: v["recovery_time"] for k, v in imp.items()}, kicked_done),
        "C5": V.verdict_c5(min(b["min_ratio"] for b in bounds.values()), bounds["TCAC"]["bound39_at_q0"],
                           max(b["peak_commanded"] for b in bounds.values()), limit),
        "C6": V.verdict_c6(theorem),
    }
    return {"runs": calm, "runs_impulse": kicked, "impulse": imp, "bounds": bounds, "theorem1": theorem,
            "path": {"crosses_singularity": scan.crosses_singularity, "crossings_s": list(scan.crossings),
                     "crossing_q": (calm_sc.q0 + scan.crossings[0] * (calm_sc.qd - calm_sc.q0)).tolist() if scan.crossings else None,
                     "worst_cond": scan.worst_cond},
            "verdicts": verdicts}

