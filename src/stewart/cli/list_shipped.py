"""``stewart list``: the scenarios and campaigns shipped with the package, by the names that stand
for their files on the command line (``stewart run paper``, ``stewart sweep payload``)."""

from __future__ import annotations

import typer

__all__ = ["list_shipped"]


def list_shipped(paths: bool = typer.Option(False, "--paths", help="Also print where each file is.")) -> None:
    """The shipped scenarios and campaigns: name and description; any command that takes a scenario or
    campaign file takes its name."""
    from rich.markup import escape

    from .._internal.console import fail, out_console
    from .._internal.shipped import KINDS, shipped
    from ..errors import StewartError

    try:
        items = shipped()
    except StewartError as err:
        fail(err)
    con = out_console()
    for kind in KINDS:
        rows = [s for s in items if s.kind == kind]
        con.print(f"[bold]{kind}s[/] ({len(rows)})")
        width = max((len(s.name) for s in rows), default=0)
        for s in rows:
            con.print(f"  {escape(s.name.ljust(width))}  {escape(s.description)}", highlight=False)
            if paths:
                con.print(f"  {' ' * width}  {escape(str(s.path))}", highlight=False)
    con.print(
        "Give a name in place of a file: stewart run paper --out DIR; stewart sweep payload --out DIR "
        "(a file of that name in the current folder wins).",
        highlight=False,
    )
