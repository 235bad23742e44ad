"""The consoles the command line prints through, and its one way of reporting bad input.

Messages quote user input (keys, names, paths), so they are printed with rich markup escaped and
emoji codes off: a key ``[/]`` or ``:smile:`` is shown as typed, never interpreted.
"""

from __future__ import annotations

import os
import shutil

import typer
from rich.console import Console
from rich.markup import escape

__all__ = ["error_console", "out_console", "wide_console", "fail"]

def _width() -> int | None:
    """The width to give rich, or None to let it choose: rich takes COLUMNS=0 for a console zero
    columns wide and then prints nothing at all, not even an error; such a value falls back to 80."""
    columns = os.environ.get("COLUMNS", "").strip()
    return 80 if columns.isdigit() and int(columns) == 0 else None


#: Where errors go (stderr).
error_console = Console(stderr=True, soft_wrap=True, emoji=False, width=_width())


def out_console() -> Console:
    """A console for results on stdout."""
    return Console(soft_wrap=True, emoji=False, width=_width())


def wide_console() -> Console:
    """Tables need about 100 columns; without a terminal rich would assume 80."""
    return Console(soft_wrap=True, emoji=False, width=max(110, shutil.get_terminal_size((110, 24)).columns))


def fail(err: Exception) -> None:
    """Print ``err`` as one line ``error: ...`` on stderr and exit with code 2."""
    text = " ".join(str(err).split())
    error_console.print(f"[bold red]error:[/] {escape(text)}", highlight=False)
    raise typer.Exit(code=2)
