"""The progress bar of ``stewart design`` (the command itself is in :mod:`stewart.cli`)."""

from __future__ import annotations

from contextlib import contextmanager

__all__ = ["progress_bar"]


@contextmanager
def progress_bar(console, show: bool = True):
    """Yield ``update(complete, total)`` drawing a rich progress bar (a no-op bar when not shown)."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
    )
    with Progress(TextColumn("trials"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(), console=console,
                  disable=not show) as bar:
        task = bar.add_task("trials", total=None)

        def update(complete: int, total: int) -> None:
            bar.update(task, completed=complete, total=total)
        yield update
