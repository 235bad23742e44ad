"""The report's tightness section: a seeded Monte Carlo of a tracking scenario's certificates.

For each scenario of :data:`stewart.reproduce.runs.TIGHTNESS` in the scenario folder (`simulator`: its own
platform tracking a heave and a pitch at 1 kHz, over a payload range), TCAC's and AC's envelopes are proven
(:func:`stewart.certify.envelope.certify_scenario`, the reproduction's proof budget), then ``runs`` seeded draws of
the certificate's own assumptions (payloads across the range, noise within its bound, impulse timings) are run
on the analytic plant and on MuJoCo (:func:`stewart.campaign.tightness.measure_tightness`). Each result goes to
``tightness/<scenario>/<controller>.json`` and the scenario's figure to ``fig_tightness_<scenario>.png``; the
report reads them back from there.

It is the costliest part of a reproduction (about four minutes on two cores for 200 runs a plant), so it runs
only when asked: ``stewart reproduce --tightness-runs 200`` (``make reproduce`` does). Without it the section
says how to get it.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..analysis.metrics import AXIS_UNITS
from ..io import write_summary
from ..simulation import AXES, Scenario

__all__ = ["FOLDER", "CONTROLLERS", "run_tightness", "steps", "tightness_numbers", "tightness_section"]

#: Where the results go, in the output folder.
FOLDER = "tightness"
#: The controllers whose certificates are measured, where the scenario has them.
CONTROLLERS = ("TCAC", "AC")
_UNIT = dict(zip(AXES, AXIS_UNITS))


def run_tightness(scenarios: dict[str, Scenario], out: Path, runs: int, budget, workers: int | None = None,
                  progress=None, seed: int = 0, engines: tuple[str, ...] | None = None) -> None:
    """Prove each scenario's TCAC and AC envelopes and run their Monte Carlos (module docstring) into ``out``.

    Parameters
    ----------
    scenarios : dict
        Name -> Scenario, the ones of :data:`~stewart.reproduce.runs.TIGHTNESS` that the folder has.
    out : Path
        The reproduction's (temporary) output folder.
    runs : int
        Draws per controller, each run on both plants.
    budget : CertifyBudget
        The proof budget (:class:`stewart.reproduce.certified.CertifyBudget`).
    progress : callable, optional
        ``progress(description, advance)``: before each proof and each Monte Carlo, and an advance of 1 after
        each (:func:`steps` of them in all).
    seed : int
        The draws' seed.
    engines : tuple of str, optional
        The plants (default: :data:`stewart.campaign.tightness.ENGINES`, the analytic one and MuJoCo).
    """
    from ..campaign.tightness import ENGINES, measure_tightness, tightness_figure
    from ..certify.envelope import certify_scenario

    plants = engines or ENGINES
    for name, sc in scenarios.items():
        measured = [c.name for c in sc.controllers if c.name in CONTROLLERS]
        if not measured:  # nothing to measure: no folder, and the section says so
            continue
        folder = out / FOLDER / name
        folder.mkdir(parents=True)
        results = []
        for ctrl in measured:
            if progress:  # each step is long (tens of seconds to minutes): say what runs now, then count it done
                progress(f"tightness of {name}: proving {ctrl}'s certificate", 0)
            env = certify_scenario(sc, ctrl, **budget.kwargs())
            if progress:
                progress(f"tightness of {name}: {ctrl}, {runs} draws on {len(plants)} plant(s)", 1)
            res = measure_tightness(sc, ctrl, env, runs=runs, seed=seed, engines=plants, workers=workers)
            write_summary(res.to_dict(), folder / f"{ctrl}.json")
            results.append(res)
            if progress:
                progress(f"tightness of {name}: {ctrl} done", 1)
        if results:
            tightness_figure(results, out / f"fig_tightness_{name}")


def steps(scenarios: dict[str, Scenario]) -> int:
    """The progress steps :func:`run_tightness` counts: a proof and a Monte Carlo per measured controller."""
    return sum(2 for sc in scenarios.values() for c in sc.controllers if c.name in CONTROLLERS)


def tightness_numbers(out: Path, runs: int) -> dict:
    """The section's numbers, read back from ``out/tightness``: per scenario, per controller, what the report
    shows (the loop the envelope covers, the bounds, and per plant the runs, those outside, the ratios)."""
    numbers: dict = {"runs": int(runs), "scenarios": {}}
    root = out / FOLDER
    if not root.is_dir():
        return numbers
    for folder in sorted(p for p in root.iterdir() if p.is_dir()):
        entry = {}
        for ctrl in CONTROLLERS:
            path = folder / f"{ctrl}.json"
            if not path.is_file():
                continue
            d = json.loads(path.read_text(encoding="utf-8"))
            entry[ctrl] = {k: d[k] for k in ("loop", "note", "force_bound", "radius", "duration", "seed", "runs_per_plant")}
            entry[ctrl]["outside"] = d["outside"]
            entry[ctrl]["plants"] = d["plants"]
        numbers["scenarios"][folder.name] = {"controllers": entry, "figure": f"fig_tightness_{folder.name}.png"}
    return numbers


def _tightest(plant: dict) -> tuple[str, float | None]:
    """The axis whose tube is nearest the largest error seen on it (the smallest ratio), and that ratio."""
    ratios = [np.inf if x is None else x for x in plant["tube_ratio"]]
    j = int(np.argmin(ratios))
    return AXES[j], (None if not np.isfinite(ratios[j]) else float(ratios[j]))


def _x(x, fmt: str = ".3g") -> str:
    return "n/a" if x is None else format(x, fmt)


def tightness_section(n: dict) -> list[tuple]:
    """The report's blocks: what was run, a row per controller and plant, the figure; or how to run it."""
    head = [("h2", "Tightness of the tracking certificates (Monte Carlo)")]
    if not n["scenarios"] and n["runs"] > 0:
        return head + [("p", f"{n['runs']} draws a controller were asked for, but the scenario folder has no "
                        "simulator.toml with a TCAC or AC controller to measure.")]
    if not n["scenarios"]:
        return head + [(
            "p",
            "Not run in this reproduction: it costs some minutes. `stewart reproduce --tightness-runs 200` (as "
            "`make reproduce` does) proves the TCAC and AC certificates of `simulator` and runs 200 seeded draws of "
            "their assumptions a plant, on the analytic plant and on MuJoCo, and this section then gives how far the "
            "certified force and tube lie above what the runs reach.",
        )]
    blocks = list(head)
    for name, s in n["scenarios"].items():
        rows, notes, outside = [], {}, 0
        for ctrl, c in s["controllers"].items():
            X = max((x for x in c["force_bound"] if x is not None), default=None)
            notes.setdefault(c["note"], []).append(ctrl)
            outside += len(c["outside"])
            for p in c["plants"]:
                axis, ratio = _tightest(p)
                j = AXES.index(axis)
                rows.append([
                    ctrl, p["engine"], f"{p['completed']}/{p['runs']}", str(len(p["outside"])), _x(X, ".6g"),
                    _x(p["force_seen"], ".6g"), _x(p["force_ratio"]),
                    f"{axis}: {_x(c['radius'][j])} / {_x(p['error_seen'][j])} {_UNIT[axis]} = {_x(ratio)}",
                    "yes" if p["meets_goals"] else "no",
                ])
        c0 = next(iter(s["controllers"].values()))
        blocks += [
            ("h3", f"`{name}`"),
            (
                "p",
                f"{c0['runs_per_plant']} seeded {'draw' if c0['runs_per_plant'] == 1 else 'draws'} (seed {c0['seed']})"
                " per controller of the certificate's own "
                "assumptions: the payload across its range, the noise within its bound and the impulse timings "
                f"across the {c0['duration']:g} s run, each run on every plant below. The ratios are estimates (the runs are "
                "samples); the goals are at most 2 for the force and at most 3 for the tube on every axis, and an axis "
                "the reference does not move has a tiny error and a huge ratio, so the table gives the tightest axis. "
                + " ".join(f"{' and '.join(who)}: {note}." for note, who in notes.items())
                + (f" **{outside} run(s) left their certificate.**" if outside else " No run left its certificate."),
            ),
            (
                "table",
                ["controller", "plant", "completed", "outside", "force bound [N]", "largest commanded [N]", "force ratio",
                 "tightest axis: tube / largest error", "meets the goals"],
                rows,
            ),
            ("img", s["figure"], f"`{name}`: the certified tube and force bound (lines) and the runs inside them, per "
             "axis and over time, on both plants."),
        ]
    return blocks
