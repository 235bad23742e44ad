"""``stewart run``: simulate a scenario into an output folder (:func:`stewart.report.runner.run_scenario`)."""

from __future__ import annotations

from pathlib import Path

import typer

from .._internal.console import fail, wide_console
from ..errors import StewartError
from .common import FORCE_FOLDER_HELP, OUT_FOLDER_HELP, scenario_arg, sets_option

__all__ = ["run"]


def run(
    scenario: Path = scenario_arg(),
    out: Path = typer.Option(..., "--out", help=OUT_FOLDER_HELP),
    fmt: str = typer.Option(
        "csv",
        "--format",
        metavar="csv|parquet|mat",
        help="Table format of DIR/<controller>.csv|parquet|mat: csv, parquet or mat.",
    ),
    controller: list[str] | None = typer.Option(None, "--controller", metavar="NAME", help="Run only these (repeatable)."),
    no_disturbance: bool = typer.Option(False, "--no-disturbance", help="Drop the scenario's disturbances."),
    integrator: str | None = typer.Option(None, help="Override: rk4 or dop853."),
    plant: str | None = typer.Option(None, "--plant", help="Override the plant: analytic or mujoco."),
    force: bool = typer.Option(False, "--force", help=FORCE_FOLDER_HELP),
    sets: list[str] | None = sets_option(),
    figure: bool = typer.Option(False, "--figure/--no-figure", help="Also draw DIR/runs.png (matplotlib: about 1.3 s more)."),
) -> None:
    """Simulate a scenario: DIR/<controller>.csv and DIR/summary.json (and DIR/runs.png with --figure)."""
    from ..report.runner import RunOptions, run_scenario

    try:
        opts = RunOptions(
            fmt=fmt,
            controllers=tuple(controller or ()),
            no_disturbance=no_disturbance,
            integrator=integrator,
            plant=plant,
            force=force,
            sets=tuple(sets or ()),
            figure=figure,
        )
        summary = run_scenario(scenario, out, opts, console=wide_console())
    except StewartError as err:
        fail(err)
    if any(r["status"] != "completed" for r in summary["runs"].values()):
        raise typer.Exit(code=1)
