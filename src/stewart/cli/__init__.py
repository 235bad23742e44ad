"""The ``stewart`` command line: a thin layer over the Python API, one module per command.

This module holds the app, registers each command from its module (``run`` in :mod:`.run`, ``list``
in :mod:`.list_shipped`, the ``platform`` group in :mod:`.platform`, ...), and :func:`main`, the
entry point, which refuses a broken environment and turns SIGTERM and a full disk into exits.
The shared option help and helpers are in :mod:`.common`.

Only typer, rich and light modules load here: each command imports what it uses in its body, so
that ``stewart --help`` and a bad argument answer at once (numpy, numba, scipy load for work).
"""

from __future__ import annotations

import typer

from .._internal.console import error_console, fail

# the modules, not their functions, are the package's attributes: `stewart.cli.design` stays the
# module, so that patching or importing from it reaches what the command uses
from . import (
    animate,
    certify,
    check,
    cue,
    design,
    export,
    list_shipped,
    model,
    platform,
    reproduce,
    run,
    sil,
    sweep,
    tune,
    workspace,
)

__all__ = ["app", "main"]

app = typer.Typer(
    help="Bounded-input control of Stewart platforms.",
    no_args_is_help=True,
    rich_markup_mode=None,
    add_completion=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)


def _version(value: bool) -> None:
    if value:
        from .. import __version__

        typer.echo(f"stewart {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(False, "--version", callback=_version, is_eager=True, help="Print the version and exit."),
) -> None:
    """Bounded-input control of Stewart platforms: model, control, simulate, reproduce."""


# in the order `stewart --help` lists them (a group, `platform`, comes after the commands)
app.command()(model.model)
app.command("list")(list_shipped.list_shipped)
app.command()(run.run)
app.command()(check.check)
app.command()(certify.certify)
app.command()(design.design)
app.command()(tune.tune)
app.command()(export.export)
app.command()(cue.cue)
app.command()(sil.sil)
app.command()(reproduce.reproduce)
app.command()(workspace.workspace)
app.command()(sweep.sweep)
app.command()(animate.animate)
app.add_typer(platform.platform_app, name="platform")


def _check_environment() -> None:
    """Refuse, before any work and in one line, what the environment holds that a library would turn
    into a traceback later; and draw figures with Agg, whatever MPLBACKEND says.

    - the current folder deleted (numba's import and every relative path need it);
    - NUMBA_NUM_THREADS that is not a whole number >= 1 (numba raises at import for 0 or less and
      ignores text with a warning; stewart refuses both alike).

    The command line writes its figures to files only, so a display backend in MPLBACKEND (or a
    misspelt one, which matplotlib refuses at import) has nothing to do with it.
    """
    import os

    from ..errors import ValidationError

    try:
        os.getcwd()
    except OSError as err:
        fail(
            ValidationError(
                "current folder",
                "<deleted>",
                f"it cannot be read ({err.strerror}); run stewart from a folder that exists",
                "environment",
            )
        )
    threads = os.environ.get("NUMBA_NUM_THREADS")
    if threads is not None:
        try:
            ok = int(threads) >= 1
        except ValueError:
            ok = False
        if not ok:
            fail(
                ValidationError(
                    "NUMBA_NUM_THREADS",
                    threads,
                    "numba's thread count: a whole number >= 1 is needed, or leave it unset",
                    "environment",
                )
            )
    os.environ["MPLBACKEND"] = "Agg"


def _write_failed(err: OSError) -> bool:
    """Whether ``err`` is a write that failed on a full disk or a dead device (ENOSPC, EIO) and that no
    writer of stewart's turned into an error naming its file: stdout on /dev/full, above all. If
    so, stdout is pointed at /dev/null, so that Python's own flush at exit fails no second time."""
    import errno
    import os
    import sys

    if err.errno not in (errno.ENOSPC, errno.EIO) or err.filename is not None:
        return False
    if sys.stdout is not None:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return True


def main() -> None:
    """Entry point. SIGTERM unwinds like Ctrl-C (temporary outputs are removed) and exits 143."""
    import sys

    from .._internal.processes import EXIT_SIGTERM, TERMINATION_GRACE_S, Terminated, terminate_as_interrupt, termination_seen

    terminate_as_interrupt(grace=TERMINATION_GRACE_S)  # a hung unwinding still ends the command
    try:
        _check_environment()
    except typer.Exit as stop:  # refused: the one error line is printed
        sys.exit(stop.exit_code)
    try:
        app()
    except Terminated:
        sys.exit(EXIT_SIGTERM)
    except OSError as err:
        if not _write_failed(err):
            raise
        error_console.print(
            f"error: stdout or an output file: a write failed ({err.strerror or err}); what it held is lost",
            markup=False,
            highlight=False,
        )
        sys.exit(2)
    except Exception as err:
        core = sys.modules.get("stewart._jit.c_core")  # loaded by then if it is what failed
        if core is not None and isinstance(err, core.CCoreBuildError):  # no C compiler: one line, not a traceback
            error_console.print(f"error: {err}", markup=False, highlight=False)
            sys.exit(2)
        if termination_seen():
            sys.exit(EXIT_SIGTERM)
        raise
    except BaseException:
        # SIGTERM landed inside a library that turned it into an error of its own (numba's cache
        # writer raises RuntimeError when interrupted mid-compile): still a terminated command
        if termination_seen():
            sys.exit(EXIT_SIGTERM)
        raise
