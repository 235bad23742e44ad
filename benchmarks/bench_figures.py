"""Time of the reproduction report's figures, one figure function at a time (each call draws the
figure and saves it as the report does: PNG and SVG, the workspace PNG only).

The figures are those of :func:`stewart.reproduce.report.build_report`, with the same arguments:
on the runs of a reproduction's output folder (``--runs DIR``, as ``stewart reproduce --out DIR``
wrote it; the sensitivity figure from its report.json), or, by default, on runs made here: `paper`
and `paper-impulse` of the shipped scenarios simulated for ``--duration`` seconds, whose tables
stand in for every other variant (the figures read the same columns). Prints the median, min and
max wall time of each figure over ``--repeats`` calls (after one call that warms matplotlib's
caches), the median CPU time (on a busy machine the wall time grows with the load, the CPU time
hardly), and their sums: what the report's figure pool spreads over its workers.

    .venv/bin/python benchmarks/bench_figures.py [--runs DIR] [--repeats N] [--only fig2,workspace] [--keep DIR]
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from stewart.kinematics import scan_path
from stewart.reproduce import figures as F
from stewart.reproduce import tracking as T
from stewart.reproduce import workspace_section as W
from stewart.reproduce.runs import SCENARIO_DIR, read_csv_table, tracking_variants
from stewart.simulation import load_scenario, simulate

#: The run folders the figures read (``runs/<key>``).
KEYS = ("paper", "paper-impulse", "paper-literal", "paper-long", "demo", "demo-literal")


def _read_folder(out: Path) -> tuple[dict, dict, dict | None]:
    """Tables and statuses of :data:`KEYS` from a reproduction's folder (a missing one left out), and
    the sensitivity numbers of its report.json (None if it has none)."""
    tables, statuses = {}, {}
    for key in KEYS:
        folder = out / "runs" / key
        if not (folder / "status.json").is_file():
            continue
        st = json.loads((folder / "status.json").read_text(encoding="utf-8"))
        statuses[key] = {k: x["status"] for k, x in st.items()}
        tables[key] = {k: read_csv_table(folder / f"{k}.csv") for k in st}
    report = out / "report.json"
    sens = json.loads(report.read_text(encoding="utf-8")).get("sensitivity") if report.is_file() else None
    return tables, statuses, sens


def _simulated(duration: float) -> tuple[dict, dict]:
    """`paper` (no disturbance) and `paper-impulse`, ``duration`` [s] each; their tables stand in
    for the other variants' (`paper-literal`, `paper-long` and the demo's)."""
    paper = load_scenario(SCENARIO_DIR / "paper.toml")
    tables, statuses = {}, {}
    for key, sc in (("paper", paper.without_disturbances()), ("paper-impulse", paper)):
        sc = replace(sc, duration=duration)
        runs = {c.name: simulate(sc, c.name) for c in sc.controllers}
        tables[key] = {k: dict(r.table) for k, r in runs.items()}
        statuses[key] = {k: r.status for k, r in runs.items()}
    for key in KEYS[2:]:
        tables[key], statuses[key] = tables["paper"], statuses["paper"]
    return tables, statuses


def _sensitivity_stand_in() -> dict:
    """Numbers of the shape :func:`stewart.reproduce.sensitivity.sensitivity_numbers` returns on
    the default 3 x 3 x 3 grid, every verdict and settling time made up (the figure only draws them)."""
    axes = {"Gamma": [0.5, 5.0, 50.0], "epsilon": [0.1, 10.0, 500.0], "lp_scale": [0.5, 1.0, 2.0]}
    tolerances = ["0.01", "0.001", "0.0001"]
    verdicts = ("holds", "fails", "undecided")
    points = []
    for s in axes["lp_scale"]:
        for i, g in enumerate(axes["Gamma"]):
            for j, e in enumerate(axes["epsilon"]):
                settle = {tol: (None if k == 2 and j == 0 else 0.3 * (k + 1) + 0.1 * i) for k, tol in enumerate(tolerances)}
                points.append({"Gamma": g, "epsilon": e, "lp_scale": s, "own": (g, e, s) == (5.0, 500.0, 1.0),
                               "verdict": verdicts[(i + j) % 3], "settling": {"TCAC": settle, "AC": settle}})
    return {"axes": axes, "tolerances": tolerances, "points": points, "own_point": "Gamma5_eps500_LP1"}


def figure_jobs(tables: dict, statuses: dict, sens: dict | None, fig_dir: Path) -> dict:
    """``key -> (function, *args)``: the report's figures, as :func:`build_report` draws them (the
    same arguments and titles)."""
    paper = load_scenario(SCENARIO_DIR / "paper.toml")
    literal = load_scenario(SCENARIO_DIR / "paper-literal.toml")
    spec = paper.controller("TCAC").params
    d = paper.disturbances[0]
    scan = scan_path(literal.model, literal.q0, literal.qd)
    crossing = (literal.q0 + scan.crossings[0] * (literal.qd - literal.q0))[5] if scan.crossings else None
    adaptive = ("TCAC", "AC")
    limit = paper.force_limit
    jobs = {
        "fig2": (F.fig_errors, tables["paper"], fig_dir / "fig2_errors",
                 "Fig. 2 analogue: tracking errors, `paper`, no disturbance (AC solid, TCAC dashed)"),
        "fig3": (F.fig_forces, tables["paper"], limit, fig_dir / "fig3_forces",
                 "Fig. 3 analogue: leg forces, `paper`, no disturbance"),
        "fig4": (F.fig_estimates, {k: t for k, t in tables["paper"].items() if k in adaptive}, spec["phi_min"],
                 spec["phi_max"], paper.plant.phi, fig_dir / "fig4_estimates",
                 "Fig. 4 analogue: gravity-parameter estimates, `paper`"),
        "fig5": (F.fig_errors, tables["paper-impulse"], fig_dir / "fig5_errors_impulse",
                 f"Fig. 5 analogue: tracking errors with the {d.force[0]:.0e} N impulse at {d.start:g} s", d.start),
        "fig6": (F.fig_forces, tables["paper-impulse"], limit, fig_dir / "fig6_forces_impulse",
                 "Fig. 6 analogue: leg forces with the impulse"),
        "literal": (F.fig_literal, tables["paper-literal"], statuses["paper-literal"], crossing, fig_dir / "fig_literal",
                    "`paper-literal` (Table 1 gains, the paper's q(0)): what happens"),
        "literal_forces": (F.fig_forces, tables["paper-literal"], limit, fig_dir / "fig_literal_forces",
                           "`paper-literal`: leg forces (clipped at the limit)"),
        "long": (F.fig_long, tables["paper-long"], paper.plant.phi, fig_dir / "fig_long",
                 f"`paper` over {tables['paper-long']['TCAC']['t'][-1]:g} s", adaptive),
    }
    plan = [v for v in tracking_variants() if v.key in tables]
    jobs.update(T.tracking_figure_jobs(plan, tables, fig_dir, limit))
    jobs["workspace"] = (W.fig_workspace, W.workspace_slices(), fig_dir / "fig_workspace",
                         f"mathworks workspace, stroke {W.STROKE[0]:g}-{W.STROKE[1]:g} m")
    jobs["sensitivity"] = (F.fig_sensitivity, sens or _sensitivity_stand_in(), fig_dir / "fig_sensitivity",
                           f"C1 on `{paper.name}` across the gain grid (no disturbance, {paper.duration:g} s)")
    return jobs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=Path, help="a reproduction's output folder (default: simulate here)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--duration", type=float, default=4.0, help="of the runs simulated here [s]")
    ap.add_argument("--only", default="", help="comma-separated figure keys (default: all)")
    ap.add_argument("--keep", type=Path, help="write the figures into this new or empty folder (default: a temporary one)")
    args = ap.parse_args()
    if args.keep is not None and args.keep.exists() and (not args.keep.is_dir() or any(args.keep.iterdir())):
        # the figures' names would replace files there: only a new or empty folder is written into
        ap.error(f"--keep {args.keep}: a new or empty folder (this one exists and is not empty, or is not a folder)")
    tables, statuses, sens = _read_folder(args.runs) if args.runs else (*_simulated(args.duration), None)
    with tempfile.TemporaryDirectory(prefix="stewart-bench-figures-") as tmp:
        fig_dir = args.keep or Path(tmp)
        fig_dir.mkdir(parents=True, exist_ok=True)
        jobs = figure_jobs(tables, statuses, sens, fig_dir)
        only = [k for k in args.only.split(",") if k]
        total = cpu_total = 0.0
        print(f"{'figure':<16} {'median [s]':>10} {'min':>7} {'max':>7} {'CPU [s]':>8}")
        for key, (fn, *job) in jobs.items():
            if only and key not in only:
                continue
            fn(*job)  # warm-up: fonts, glyphs and mathtext are cached on first use
            wall, cpu = [], []
            for _ in range(args.repeats):
                t0, c0 = time.perf_counter(), time.process_time()
                fn(*job)
                wall.append(time.perf_counter() - t0)
                cpu.append(time.process_time() - c0)
            med, cpu_med = statistics.median(wall), statistics.median(cpu)
            total += med
            cpu_total += cpu_med
            print(f"{key:<16} {med:10.3f} {min(wall):7.3f} {max(wall):7.3f} {cpu_med:8.3f}", flush=True)
        print(f"{'sum':<16} {total:10.3f} {'':>15} {cpu_total:8.3f}")


if __name__ == "__main__":
    main()
