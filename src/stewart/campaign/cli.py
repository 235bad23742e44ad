"""``stewart sweep``: run or resume a campaign, or summarise one."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console

from ..errors import StewartError, ValidationError

__all__ = ["sweep"]

_err = Console(stderr=True, soft_wrap=True)


def _fail(err: Exception) -> None:
    _err.print(f"[bold red]error:[/] {err}")
    raise typer.Exit(code=2)


def sweep(campaign: Path | None = typer.Argument(None, help="Campaign TOML file (see stewart.campaign.spec)."),
          out: Path | None = typer.Option(None, "--out", help="Output folder; rerunning into it resumes."),
          scheduler: str = typer.Option("processes", "--scheduler",
                                        help="processes (local pool), local:N (Dask LocalCluster), tcp://HOST:PORT, or serial."),
          workers: int | None = typer.Option(None, "--workers", help="Pool size for --scheduler processes (default: CPUs)."),
          summary: Path | None = typer.Option(None, "--summary", help="Summarise this campaign folder: tables and figures."),
          tol: float | None = typer.Option(None, "--tol", help="Settling tolerance that defines success in the summary."),
          progress: bool = typer.Option(True, "--progress/--no-progress", help="Show the progress bar.")) -> None:
    """Monte Carlo and gain sweeps: `sweep CAMPAIGN.toml --out DIR`, or `sweep --summary DIR`."""
    import shutil
    console = Console(soft_wrap=True, width=max(110, shutil.get_terminal_size((110, 24)).columns))
    try:
        if summary is not None:
            if campaign is not None or out is not None:
                raise ValidationError("--summary", str(summary), "alone: `stewart sweep --summary DIR`")
            from .summary import summarize
            summarize(summary, console, tol=tol)
            return
        if campaign is None or out is None:
            raise ValidationError("CAMPAIGN", campaign, "a campaign file and --out DIR (or --summary DIR)")
        from .runner import run_campaign
        res = run_campaign(campaign, out, scheduler=scheduler, workers=workers, progress=progress)
    except StewartError as err:
        _fail(err)
    console.print(f"{res['name']}: {res['total']} runs, {res['skipped']} already done, {res['computed']} computed "
                  f"in {res['wall_s']:.2f} s; {res['completed']} completed, {res['failed']} not. "
                  f"Dataset {res['out']}/runs; `stewart sweep --summary {res['out']}` for tables and figures.")
