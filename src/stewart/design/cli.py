"""The progress bar of ``stewart design`` (the command itself is in :mod:`stewart.cli`)."""

from __future__ import annotations

from contextlib import contextmanager

__all__ = ["progress_bar"]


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
    bar = Progress(TextColumn("trials"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(), console=console,
                   disable=not show)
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
