"""``stewart sweep``: run or resume a campaign (:func:`stewart.campaign.batches.run_campaign`), or summarise one
(:func:`stewart.campaign.summary.summarize`)."""

from __future__ import annotations

from pathlib import Path

import typer

from .._internal.console import fail, wide_console
from .._internal.executor import SCHEDULER_HELP, check_connect_timeout
from .._internal.shipped import campaign_argument
from ..errors import StewartError, ValidationError
from .common import CONNECT_TIMEOUT_HELP, TLS_CA_HELP, TLS_CERT_HELP, TLS_KEY_HELP

__all__ = ["sweep"]


def sweep(
    campaign: Path | None = typer.Argument(
        None, help="Campaign TOML file (see stewart.campaign.spec) or shipped name (stewart list).", parser=campaign_argument
    ),
    out: Path | None = typer.Option(None, "--out", help="Output folder; rerunning into it resumes."),
    scheduler: str = typer.Option("processes", "--scheduler", help=SCHEDULER_HELP),
    workers: int | None = typer.Option(
        None, "--workers", help="Worker processes (default: CPUs); the same as --scheduler processes:N."
    ),
    summary: Path | None = typer.Option(None, "--summary", help="Summarise this campaign folder: tables and figures."),
    tol: str | None = typer.Option(
        None,
        "--tol",
        help="Settling tolerance that defines success in the summary, "
        "by its label (the column after settling_): 2% or 2pct, 1e-3m_1e-3rad, "
        "scenario; default: the campaign's first.",
    ),
    repair: bool = typer.Option(
        False, "--repair", help="Move unreadable part files into DIR/corrupt/ (kept); the sweep computes their runs again."
    ),
    tls_ca_file: Path | None = typer.Option(None, "--tls-ca-file", help=TLS_CA_HELP),
    tls_cert: Path | None = typer.Option(None, "--tls-cert", help=TLS_CERT_HELP),
    tls_key: Path | None = typer.Option(None, "--tls-key", help=TLS_KEY_HELP),
    connect_timeout: float = typer.Option(5.0, "--connect-timeout", help=CONNECT_TIMEOUT_HELP),
    progress: bool = typer.Option(True, "--progress/--no-progress", help="Show the progress bar."),
) -> None:
    """Monte Carlo and gain sweeps: `sweep CAMPAIGN.toml --out DIR`, or `sweep --summary DIR`."""
    console = wide_console()
    try:
        if summary is not None:
            if campaign is not None or out is not None:
                raise ValidationError("--summary", str(summary), "alone: `stewart sweep --summary DIR`")
            from ..campaign.store import repair_parts
            from ..campaign.summary import summarize

            if repair:
                for old, new in repair_parts(summary):
                    console.print(f"set aside {old} as {new}; `stewart sweep` computes its runs again")
            summarize(summary, console, tol=tol)
            return
        if campaign is None or out is None:
            raise ValidationError("CAMPAIGN", campaign, "a campaign file and --out DIR (or --summary DIR)")
        check_connect_timeout(connect_timeout)
        from ..campaign.batches import run_campaign, tls_security

        security = tls_security(scheduler, tls_ca_file, tls_cert, tls_key)
        res = run_campaign(
            campaign,
            out,
            scheduler=scheduler,
            workers=workers,
            progress=progress,
            repair=repair,
            security=security,
            connect_timeout=connect_timeout,
        )
    except StewartError as err:
        fail(err)
    for new in res["repaired"]:
        console.print(f"set aside an unreadable part file as {new}; its runs were computed again")
    console.print(
        f"{res['name']}: {res['total']} runs, {res['skipped']} already done, {res['computed']} computed "
        f"in {res['wall_s']:.2f} s; {res['completed']} completed, {res['failed']} not. "
        f"Dataset {res['out']}/runs; `stewart sweep --summary {res['out']}` for tables and figures.",
        markup=False,
    )
