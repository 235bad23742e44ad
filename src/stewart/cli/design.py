"""``stewart design``: tune a controller's gains under the certified envelope with Optuna
(:func:`stewart.design.design`), with a progress bar of the trials."""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path

import typer

from .._internal.console import fail, wide_console
from .._internal.executor import SCHEDULER_HELP
from ..errors import StewartError
from .common import (
    CONNECT_TIMEOUT_HELP,
    FORCE_FOLDER_HELP,
    OUT_FOLDER_HELP,
    TLS_CA_HELP,
    TLS_CERT_HELP,
    TLS_KEY_HELP,
    WORKERS_HELP,
    pose_list,
    scenario_arg,
    sets_option,
)

__all__ = ["design", "progress_bar"]


def design(
    scenario: Path = scenario_arg(),
    controller: str = typer.Option(..., "--controller", help="The controller to tune (type tcac or ac)."),
    out: Path = typer.Option(..., "--out", help=OUT_FOLDER_HELP),
    trials: int = typer.Option(200, "--trials", help="Finished trials wanted in all (a resumed study's count)."),
    draws: int = typer.Option(2, "--draws", help="Seeded payload draws besides the nominal plant."),
    seed: int = typer.Option(0, "--seed", help="Seed of the payload draws and the samplers."),
    storage: str | None = typer.Option(
        None, "--storage", help="Optuna RDB URL (default: sqlite:///OUT.optuna.db, beside --out); rerun with it to resume."
    ),
    study_name: str | None = typer.Option(None, "--study-name", help="Default: SCENARIO-CONTROLLER."),
    workers: int | None = typer.Option(None, "--workers", help=WORKERS_HELP),
    scheduler: str | None = typer.Option(None, "--scheduler", help=SCHEDULER_HELP),
    dask: str | None = typer.Option(None, "--dask", help="Older name of --scheduler, kept as an alias."),
    tls_ca_file: Path | None = typer.Option(None, "--tls-ca-file", help=TLS_CA_HELP),
    tls_cert: Path | None = typer.Option(None, "--tls-cert", help=TLS_CERT_HELP),
    tls_key: Path | None = typer.Option(None, "--tls-key", help=TLS_KEY_HELP),
    connect_timeout: float = typer.Option(5.0, "--connect-timeout", help=CONNECT_TIMEOUT_HELP),
    box: tuple[str, str] | None = typer.Option(
        None,
        "--box",
        help="LOWER UPPER, six numbers each [m, rad]: the region the envelope is proven over (default: its own choice).",
    ),
    transient: float | None = typer.Option(
        None,
        "--transient",
        help="With a [task.reference]: measure the tracking errors over t >= SECONDS (default: task.transient).",
    ),
    objective: str | None = typer.Option(
        None,
        "--objective",
        help="With a [task.reference]: the error minimised per unit group, rms (default) or max, after --transient.",
    ),
    force: bool = typer.Option(False, "--force", help=FORCE_FOLDER_HELP),
    progress: bool = typer.Option(True, "--progress/--no-progress", help="Show the progress bar."),
    sets: list[str] | None = sets_option(),
) -> None:
    """Tune a controller's gains under the certified envelope (Optuna): designed TOML, trials.csv, pareto.png."""
    from ..design import DesignOptions
    from ..design import design as run_design

    console = wide_console()
    try:
        region = None if box is None else (pose_list(box[0], "--box LOWER"), pose_list(box[1], "--box UPPER"))
        opts = DesignOptions(
            controller=controller,
            trials=trials,
            draws=draws,
            seed=seed,
            storage=storage,
            study_name=study_name,
            workers=workers,
            scheduler=scheduler,
            dask=dask,
            tls=(tls_ca_file, tls_cert, tls_key),
            connect_timeout=connect_timeout,
            box=region,
            force=force,
            sets=tuple(sets or ()),
            transient=transient,
            objective=objective,
        )
        with progress_bar(console, progress) as bar:
            res = run_design(scenario, out, opts, progress=bar)
    except StewartError as err:
        fail(err)
    console.print(
        f"{res.study_name}: {res.trials} trials ({res.new_trials} new) in {res.seconds:.1f} s; study in {res.storage}",
        markup=False,
    )
    console.print(res.verdict, markup=False)
    console.print(f"wrote {out}/" + ", ".join(res.files), markup=False)
    if res.exit_code:
        raise typer.Exit(code=res.exit_code)


@contextmanager
def progress_bar(console, show: bool = True):
    """Yield ``update(complete, total)`` drawing a rich progress bar (a no-op bar when not shown).

    The bar appears at the first update, once the study is open: a refusal before it (bad input)
    prints its one ``error:`` line alone."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
    )

    bar = Progress(
        TextColumn("trials"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(), console=console, disable=not show
    )
    task = bar.add_task("trials", total=None)

    def update(complete: int, total: int) -> None:
        if not bar.live.is_started:
            bar.start()
        bar.update(task, completed=complete, total=total)

    try:
        yield update
    finally:
        if bar.live.is_started:
            bar.stop()
