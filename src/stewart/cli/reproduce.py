"""``stewart reproduce``: every run of the paper, the figures' analogues and report.md / report.html
with the verdicts (:func:`stewart.reproduce.reproduce`), and the verdicts as a table."""

from __future__ import annotations

from pathlib import Path

import typer

from .._internal.console import fail, wide_console
from ..errors import StewartError, ValidationError
from .common import OUT_FOLDER_HELP, WORKERS_HELP

__all__ = ["reproduce"]

#: ``stewart.campaign.tightness.MAX_RUNS``, not imported here: that module costs a second to import.
MAX_TIGHTNESS_RUNS = 100_000


def reproduce(
    out: Path = typer.Option(Path("results"), "--out", help=OUT_FOLDER_HELP),
    force: bool = typer.Option(
        False,
        "--force",
        help="Replace a non-empty --out folder that is not a stewart output (never a file, nor one holding an input).",
    ),
    scenarios: Path | None = typer.Option(
        None,
        help="Folder with paper.toml, paper-literal.toml and "
        "(optional) certified.toml, demo.toml and "
        "demo-literal.toml (default: the shipped ones, "
        "stewart list).",
    ),
    mujoco: bool = typer.Option(True, "--mujoco/--no-mujoco", help="Also run `paper` and `certified` on the MuJoCo plant."),
    workers: int | None = typer.Option(None, "--workers", help=WORKERS_HELP),
    scheduler: str | None = typer.Option(
        None, "--scheduler", help="processes[:N] (default) or serial: the runs write their tables on this machine."
    ),
    tightness_runs: int = typer.Option(
        0,
        "--tightness-runs",
        metavar="N",
        help="Also prove simulator.toml's TCAC and AC certificates and run N seeded draws of their assumptions a "
        "controller on both plants (the report's tightness section; 200 takes some minutes). 0: not run.",
    ),
) -> None:
    """Reproduce the paper: all runs, Figs. 2-6 analogues, report.md and report.html with verdicts."""
    from .._internal.executor import LOCAL_KINDS, parse_scheduler

    try:  # before the heavy imports below, so that a mistyped option answers at once
        pool = parse_scheduler(scheduler, workers, allowed=LOCAL_KINDS)
        if not 0 <= tightness_runs <= MAX_TIGHTNESS_RUNS:
            raise ValidationError("--tightness-runs", tightness_runs, f"an integer in [0, {MAX_TIGHTNESS_RUNS}] (0: none)")
    except StewartError as err:
        fail(err)
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from ..reproduce import reproduce as run_reproduction
    from ..reproduce.runs import SCENARIO_DIR, reproduction_inputs

    console = wide_console()
    try:
        from ..io import check_output_target

        folder = scenarios or SCENARIO_DIR
        check_output_target(out, force, reproduction_inputs(folder))  # at once, not after compiling
        with Progress(
            TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(), console=console
        ) as bar:
            task = bar.add_task("compiling kernels (first run only) and running", total=None)

            def progress(desc, advance, total=None):
                if total is not None:
                    bar.update(task, total=total)
                bar.update(task, advance=advance, description=desc)

            numbers = run_reproduction(out, folder, ("mujoco",) if mujoco else (), progress, force=force, workers=pool.workers,
                                       tightness_runs=tightness_runs)
    except StewartError as err:
        fail(err)
    from rich.table import Table

    t = Table(title="Verdicts (details in report.md)")
    columns = ("paper-literal", "paper", "certified")
    for col in ("claim", *columns):
        t.add_column(col)
    for c, text in numbers["claims"].items():
        t.add_row(
            f"{c} {text}",
            *(numbers["evidence"].get(b, {}).get("verdicts", {}).get(c, {}).get("verdict", "absent") for b in columns),
        )
    console.print(t)
    console.print(f"wrote {out}/report.md, {out}/report.html, figures and runs/")
