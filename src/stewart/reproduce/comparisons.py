"""The report's long-horizon numbers, the faults section and the comparison with the other plant
(MuJoCo): what the runs beyond the three verdict columns show."""

from __future__ import annotations

import numpy as np

from ..simulation import AXES, Scenario
from .document import number_text, settle_text
from .verdicts import NOT_APPLICABLE

__all__ = ["fault_section", "long_horizon_numbers", "plant_comparison", "plant_section"]


def long_horizon_numbers(table, sc: Scenario, adaptive: bool = True) -> dict:
    """Where the long run's error and estimates go: the error at 4 s, at the end and its range over
    the last second; for an adaptive controller (``adaptive``) also the final estimates, their range
    over the last second and how often they touch a projection bound in the second half."""
    e = np.max(np.abs(np.column_stack([table[f"e_{a}"] for a in AXES])), axis=1)
    t = table["t"]
    last = t >= t[-1] - 1.0
    k4 = int(np.argmin(np.abs(t - 4.0)))
    errors = {
        "t_end": float(t[-1]),
        "final_error_max": float(e[-1]),
        "error_at_4s": float(e[k4]),
        "last_second_error_min": float(e[last].min()),
        "last_second_error_max": float(e[last].max()),
    }
    if not adaptive:  # no estimates to follow
        return {
            **errors,
            **{k: NOT_APPLICABLE for k in ("bound_touches_second_half", "final_phi_hat", "last_second_phi_range")},
            "phi_true": sc.plant.phi.tolist(),
        }
    phi = np.column_stack([table[f"phi_hat_{k}"] for k in range(1, 4)])
    spec = sc.controller("TCAC").params
    half = t >= t[-1] / 2
    at_bound = np.isclose(phi[half], spec["phi_min"], rtol=0, atol=1e-9) | np.isclose(
        phi[half], spec["phi_max"], rtol=0, atol=1e-9
    )
    touches = int(np.sum(np.diff(at_bound.astype(int), axis=0) == 1))
    return {
        **errors,
        "bound_touches_second_half": touches,
        "final_phi_hat": phi[-1].tolist(),
        "last_second_phi_range": (phi[last].max(0) - phi[last].min(0)).tolist(),
        "phi_true": sc.plant.phi.tolist(),
    }


def plant_comparison(ref: dict, other: dict) -> dict:
    """How far an other plant's error histories are from the analytic plant's, per controller."""
    out = {}
    for k in ref:
        if k not in other:
            continue
        n = min(len(ref[k]["t"]), len(other[k]["t"]))
        ea = np.column_stack([ref[k][f"e_{a}"][:n] for a in AXES])
        eb = np.column_stack([other[k][f"e_{a}"][:n] for a in AXES])
        e0 = np.abs(ea[0]).max()
        diff = np.abs(ea - eb).max(axis=1)
        t = ref[k]["t"][:n]
        upto1 = t <= 1.0 + 1e-12
        out[k] = {
            "max_diff_over_initial_up_to_1s": float(diff[upto1].max() / e0),
            "max_diff_over_initial": float(diff.max() / e0),
            "final_diff": float(diff[-1]),
        }
    return out


def fault_section(n: dict, ev: dict) -> list[tuple]:
    """How TCAC and AC cope with sensor and actuator faults (`paper`, no impulse)."""
    rows = []
    clean = ev["paper"]["runs"]
    for name, r in clean.items():
        rows.append(
            [
                "none",
                name,
                r["status"],
                settle_text(r["settling"]["0.001"]),
                number_text(r["final_error_max"]),
                number_text(r["peak_applied"], ".4g", " N"),
                number_text(r["time_at_limit"], ".3f", " s"),
            ]
        )
    for key, runs in n["faults"].items():
        for name, r in runs.items():
            rows.append(
                [
                    n["fault_titles"][key].removeprefix("paper with "),
                    name,
                    r["status"] + ("" if r["status"] == "completed" else f" at {r['t_end']:.3f} s"),
                    settle_text(r["settling"]["0.001"]),
                    number_text(r["final_error_max"]),
                    number_text(r["peak_applied"], ".4g", " N"),
                    number_text(r["time_at_limit"], ".3f", " s"),
                ]
            )
    better = []
    for key, runs in n["faults"].items():
        if {"TCAC", "AC"} <= set(runs):
            t_, a_ = runs["TCAC"]["final_error_max"], runs["AC"]["final_error_max"]
            better.append(
                f"{n['fault_titles'][key].removeprefix('paper with ')}: final max |e| TCAC {t_:.2g}, AC {a_:.2g} "
                f"({'TCAC' if t_ < a_ else 'AC'} lower)"
            )
    return [
        ("h2", "Faults: how TCAC and AC cope"),
        (
            "p",
            "`paper` without the impulse, one fault at a time (scenario keys `[sensor]` and `[[actuator_fault]]`). "
            "The error is the true one, whatever the sensor reports; applied forces never exceed the limit or the cap.",
        ),
        ("table", ["fault", "controller", "status", "settle 0.001", "final max abs(e)", "peak applied", "time at limit"], rows),
        ("ul", better),
    ]


def plant_section(n: dict) -> list[tuple]:
    """The other plant's section: how far its error histories are from the analytic plant's ([] if
    the reproduction ran on the analytic plant only)."""
    if not n["plant_comparison"]:
        return []
    items = []
    for key, cmp_ in n["plant_comparison"].items():
        for k, v in cmp_.items():
            items.append(
                f"`{key}`, {k}: the error histories differ by at most {v['max_diff_over_initial_up_to_1s']:.2g} "
                f"of the initial error up to 1 s ({v['max_diff_over_initial']:.2g} over the whole run) and by "
                f"{v['final_diff']:.2g} at the end."
            )
    return [
        ("h2", "The same controllers on an independent multibody plant (MuJoCo)"),
        (
            "p",
            "The controllers are designed on the analytic model and run on a closed-chain MuJoCo model generated from "
            "the same platform: legs on universal joints and slides, top joints as connect constraints (docs/mujoco.md).",
        ),
        ("ul", items),
    ]
