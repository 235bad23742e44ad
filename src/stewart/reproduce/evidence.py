"""Every number the report prints, computed from the run tables (as read back from the CSVs)."""

from __future__ import annotations

import numpy as np

from ..analysis import force_bound, force_bound_along, run_metrics, settling_time
from ..certify.conditions import theorem1_certified
from ..control.registry import family
from ..kinematics import scan_path
from ..simulation import AXES, Scenario, build_controller
from . import verdicts as V

__all__ = [
    "run_numbers",
    "impulse_response",
    "bound_margin",
    "scenario_evidence",
    "TOLERANCES",
    "PAPER_CONTROLLERS",
    "ADAPTIVE_TYPES",
    "BOUNDED_TYPES",
    "controller_types",
    "without_wall_clock",
]

TOLERANCES = (1e-2, 1e-3, 1e-4)
#: The two controllers the paper's claims are about: the verdicts use their runs only. A scenario
#: may hold others (pd, pid, tpd, ...); they are run and reported, and judged on nothing.
PAPER_CONTROLLERS = ("TCAC", "AC")
#: Controller types with gravity-parameter estimates (the projection (21), Fig. 4, claim C3): each
#: type's ``adaptive`` flag (``type_ in ADAPTIVE_TYPES``; iterating lists the registered ones).
ADAPTIVE_TYPES = family("adaptive")
#: Leaf budget of each proven constant of Theorem 1 (m_bar and m_low; xi_chi).
THEOREM_LEAVES = 60
#: Controller types of the bounded family (17), for which the force bound (39) exists (claim C5):
#: each type's ``bounded`` flag.
BOUNDED_TYPES = family("bounded")


def without_wall_clock(x):
    """``x`` (nested dicts and lists) without the keys ``seconds`` and ``*_seconds``: how long a
    proof took is not a result, and the report must give the same bytes from the same inputs."""
    if isinstance(x, dict):
        return {k: without_wall_clock(v) for k, v in x.items() if not (k == "seconds" or k.endswith("_seconds"))}
    if isinstance(x, (list, tuple)):
        return [without_wall_clock(v) for v in x]
    return x


def controller_types(scenario: Scenario) -> dict[str, str]:
    """Each controller's name and type, in the scenario's order."""
    return {c.name: c.type for c in scenario.controllers}


def _err(table) -> np.ndarray:
    return np.column_stack([table[f"e_{a}"] for a in AXES])


def _cmd(table) -> np.ndarray:
    return np.column_stack([table[f"tau_cmd_{i}"] for i in range(1, 7)])


def _phi(table) -> np.ndarray:
    return np.column_stack([table[f"phi_hat_{k}"] for k in range(1, 4)])


def run_numbers(table, force_limit: float, status: str, adaptive: bool = True) -> dict:
    """The metrics row of one run, plus the commanded peak and the estimate range.

    ``adaptive`` False (a controller without estimates): the estimate fields say
    :data:`~stewart.reproduce.verdicts.NOT_APPLICABLE`.
    """
    m = run_metrics(table, force_limit, TOLERANCES)
    cmd = np.abs(_cmd(table))
    phi = _phi(table)
    itae = float(sum(m["itae"].values()))
    estimates = (
        {"final_phi_hat": m["final_phi_hat"], "phi_min_seen": phi.min(axis=0).tolist(), "phi_max_seen": phi.max(axis=0).tolist()}
        if adaptive
        else {k: V.NOT_APPLICABLE for k in ("final_phi_hat", "phi_min_seen", "phi_max_seen")}
    )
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
        **estimates,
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
    """(39) along a run against the commanded force, and (39) at q0.

    For a controller outside the bounded family (pd, pid) there is no (39): the entry says
    ``applicable: False`` and why.
    """
    kind = scenario.controller(name).type
    if kind not in BOUNDED_TYPES:
        return {
            "applicable": False,
            "why": f"(39) bounds the family (17) ({', '.join(BOUNDED_TYPES)}); "
            f"a {kind} controller is outside it: {V.NOT_APPLICABLE}",
        }
    gains = build_controller(scenario.controller(name)).gains
    Q = np.column_stack([table[f"q_{a}"] for a in AXES])
    cmd = np.abs(_cmd(table)).max(axis=1)
    ok = np.isfinite(cmd) & np.all(np.isfinite(Q), axis=1)
    b = force_bound_along(scenario.model, Q[ok], gains)
    ratio = b.bound39 / np.maximum(cmd[ok], 1e-300)
    return {
        "applicable": True,
        "min_ratio": float(ratio.min()),
        "bound39_at_q0": float(force_bound(scenario.model, scenario.q0, gains).bound39),
        "bound39_max_along_run": float(b.bound39.max()),
        "peak_commanded": float(cmd[ok].max()),
    }


def scenario_evidence(
    calm_sc: Scenario,
    window: tuple[float, float],
    tables: dict,
    kicked_tables: dict,
    statuses: dict,
    kicked_statuses: dict,
    theorem_samples: int = 2000,
    theorem1: list | None = None,
) -> dict:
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
    theorem1 : list of dict, optional
        Theorem 1's conditions for TCAC's gains, already decided (a certified envelope's, over its
        region); None: decided here, over the default region.

    The verdicts judge :data:`PAPER_CONTROLLERS` only; any other controller of the scenario gets
    its metrics, its impulse response and, in the bounded family, its bound (39).
    """
    limit = calm_sc.force_limit
    types = controller_types(calm_sc)
    calm = {k: run_numbers(tables[k], limit, statuses[k], types[k] in ADAPTIVE_TYPES) for k in tables}
    kicked = {k: run_numbers(kicked_tables[k], limit, kicked_statuses[k], types[k] in ADAPTIVE_TYPES) for k in kicked_tables}
    spec = calm_sc.controller("TCAC").params
    scan = scan_path(calm_sc.model, calm_sc.q0, calm_sc.qd)
    paper = PAPER_CONTROLLERS
    both_done = all(calm[k]["status"] == "completed" for k in paper)
    kicked_done = both_done and all(kicked[k]["status"] == "completed" for k in paper)
    imp = {k: impulse_response(tables[k], kicked_tables[k], *window) for k in tables}
    bounds = {k: bound_margin(calm_sc, k, tables[k]) for k in tables}
    gains = build_controller(calm_sc.controller("TCAC")).gains
    # decided rigorously: 'satisfied' only when proven, 'violated' only with a sampled witness; the
    # proof (branch and bound, ~30 ms a leaf) runs only for a condition no witness has violated
    theorem = (
        theorem1
        if theorem1 is not None
        else without_wall_clock(
            theorem1_certified(
                calm_sc.model,
                gains,
                calm_sc.q0,
                calm_sc.qd,
                phi_true=calm_sc.plant.phi,
                samples=theorem_samples,
                chi_samples=max(50, theorem_samples // 5),
                mass_leaves=THEOREM_LEAVES,
                chi_leaves=THEOREM_LEAVES,
                seed=0,
            )
        )
    )
    judged = {**{k: calm[k] for k in paper}, **{f"{k} (impulse)": kicked[k] for k in paper}}
    verdicts = {
        "C1": V.verdict_c1(calm["TCAC"]["settling"], calm["AC"]["settling"], both_done),
        "C2": V.verdict_c2({k: v["peak_commanded"] for k, v in judged.items()}, limit),
        "C3": V.verdict_c3(
            {k: v["phi_min_seen"] for k, v in judged.items()},
            {k: v["phi_max_seen"] for k, v in judged.items()},
            spec["phi_min"],
            spec["phi_max"],
        ),
        "C4": V.verdict_c4(
            {k: imp[k]["peak_deviation"] for k in paper}, {k: imp[k]["recovery_time"] for k in paper}, kicked_done
        ),
        "C5": V.verdict_c5(
            min(bounds[k]["min_ratio"] for k in paper),
            bounds["TCAC"]["bound39_at_q0"],
            max(bounds[k]["peak_commanded"] for k in paper),
            limit,
        ),
        "C6": V.verdict_c6(theorem),
    }
    others = {k: t for k, t in types.items() if k not in paper}
    return {
        "runs": calm,
        "runs_impulse": kicked,
        "impulse": imp,
        "bounds": bounds,
        "theorem1": theorem,
        "other_controllers": others,
        "path": {
            "crosses_singularity": scan.crosses_singularity,
            "crossings_s": list(scan.crossings),
            "crossing_q": (calm_sc.q0 + scan.crossings[0] * (calm_sc.qd - calm_sc.q0)).tolist() if scan.crossings else None,
            "worst_cond": scan.worst_cond,
        },
        "verdicts": verdicts,
    }
