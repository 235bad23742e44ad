"""What `stewart run` does, as a function: simulate every controller of a scenario, write the
tables, the summary and the figure into an output folder atomically, and print a short table."""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path

from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from . import __version__
from .errors import ValidationError
from .io import FORMATS, atomic_output_dir, write_summary, write_table
from .names import check_name
from .simulation import load_scenario, simulate
from .simulation.scenario import check_engine

__all__ = ["RunOptions", "run_scenario"]


@dataclass(frozen=True)
class RunOptions:
    fmt: str = "csv"
    controllers: tuple[str, ...] = ()
    no_disturbance: bool = False
    integrator: str | None = None
    plant: str | None = None
    force: bool = False  #: replace a non-empty --out folder that is not a stewart output

    def __post_init__(self):
        if self.fmt not in FORMATS:
            raise ValidationError("--format", self.fmt, f"one of {', '.join(FORMATS)}")
        if self.integrator not in (None, "rk4", "dop853"):
            raise ValidationError("--integrator", self.integrator, "rk4 or dop853")
        if self.plant not in (None, "analytic", "mujoco"):
            raise ValidationError("--plant", self.plant, "analytic or mujoco")


def run_scenario(path: Path, out: Path, opts: RunOptions = RunOptions(), console: Console | None = None) -> dict:
    """Run a scenario file; return the summary that was written to ``out/summary.json``."""
    from .analysis import run_metrics
    from .plots import run_figure
    console = console or Console(soft_wrap=True)
    sc = load_scenario(path)
    if opts.no_disturbance:
        sc = sc.without_disturbances()
    if opts.integrator:
        sc = replace(sc, integrator=opts.integrator)
    if opts.plant:
        sc = replace(sc, engine=opts.plant)
        check_engine(sc.plant, sc.engine, sc.force_limit, sc.source)
    names = list(opts.controllers) or [c.name for c in sc.controllers]
    for n in names:
        sc.controller(n)  # a clear error for an unknown name, before anything runs
        check_name(n, "controller", sc.source)  # it becomes a file name
    results, summary = [], {"scenario": sc.name, "source": str(path), "version": __version__,
                            "integrator": sc.integrator, "engine": sc.engine, "control_period": sc.control_period,
                            "duration": sc.duration, "force_limit": sc.force_limit, "runs": {}}
    label = escape(sc.name)  # shown by rich: markup in a name must print, not parse
    with atomic_output_dir(out, force=opts.force, inputs=_inputs(path)) as tmp, Progress(TextColumn("{task.description}"), BarColumn(),
                                                  TimeElapsedColumn(), console=console, transient=True) as bar:
        task = bar.add_task(f"{label}: compiling and running", total=len(names))
        for name in names:
            bar.update(task, description=f"{label}: {escape(name)}")
            t0 = time.perf_counter()
            res = simulate(sc, name)
            wall = time.perf_counter() - t0
            results.append(res)
            write_table(res.table, tmp / f"{name}.{opts.fmt}", opts.fmt)
            summary["runs"][name] = {"status": res.status, "message": res.message, "type": res.meta["type"],
                                     "rows": res.rows, "wall_time_s": wall,
                                     "metrics": run_metrics(res.table, sc.force_limit)}
            summary["runs"][name]["warnings"] = res.meta.get("warnings", [])
            for w in res.meta.get("warnings", []):
                console.print(f"[yellow]warning[/] {escape(name)}: {escape(str(w))}")
            if "worst_constraint_violation" in res.meta:
                summary["runs"][name]["worst_constraint_violation"] = res.meta["worst_constraint_violation"]
            bar.advance(task)
        spec = next((c.params for c in sc.controllers if "phi_min" in c.params), None)
        bounds = (spec["phi_min"], spec["phi_max"]) if spec else None
        run_figure(results, sc.force_limit, tmp / "runs.png", phi_true=sc.plant.phi, phi_bounds=bounds,
                   title=f"{sc.name}")
        write_summary(summary, tmp / "summary.json")
    _print_summary(console, summary)
    console.print(f"wrote {escape(str(out))}")
    return summary


def _inputs(path: Path) -> tuple[Path, ...]:
    """The files a run reads: the scenario and its platform file, if any (never replaced by --out)."""
    from .platform_io import read_toml
    plant = read_toml(path, "scenario").get("plant", {})
    extra = plant.get("file") if isinstance(plant, dict) else None
    return (Path(path),) + ((Path(path).parent / extra,) if isinstance(extra, str) else ())


def _print_summary(console: Console, summary: dict) -> None:
    t = Table(title=f"{escape(summary['scenario'])}: {summary['duration']:g} s at {summary['control_period'] * 1e3:g} ms "
                    "(settling times to 1e-2, 1e-3, 1e-4)")
    for col in ("run", "status", "t(1e-2)", "t(1e-3)", "t(1e-4)", "peak|tau|", "at lim", "final|e|"):
        t.add_column(col, justify="right", no_wrap=True)
    fmt = lambda x: "never" if x is None or x != x else f"{x:.3f}s"  # noqa: E731
    for name, r in summary["runs"].items():
        m = r["metrics"]
        st = m["settling_time"]
        t.add_row(escape(name), r["status"], *(fmt(st[k]["overall"]) for k in st),
                  f"{m['peak_abs_tau']['overall']:.4g}N", f"{m['time_at_limit']['any']:.3f}s",
                  f"{m['final_error_max_abs']:.3g}")
    console.print(t)
