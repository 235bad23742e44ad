"""What several commands share: the help of their common options, the option factories, and the
parser of a pose typed on the command line.

Light at import (typer only), like every module of the command line: a command imports the layers
below inside its function, so that ``stewart --help`` and a bad argument answer at once.
"""

from __future__ import annotations

import typer

from .._internal.shipped import scenario_argument

__all__ = [
    "SET_HELP",
    "SCENARIO_HELP",
    "OUT_FOLDER_HELP",
    "FORCE_FOLDER_HELP",
    "FORCE_FILE_HELP",
    "WORKERS_HELP",
    "TLS_CA_HELP",
    "TLS_CERT_HELP",
    "TLS_KEY_HELP",
    "CONNECT_TIMEOUT_HELP",
    "scenario_arg",
    "sets_option",
    "pose_list",
]

SET_HELP = (
    "KEY.PATH=VALUE: override a scenario field before it is validated, by the dotted paths campaigns use "
    "(e.g. controller.TCAC.LP1=2e5, task.duration=0.5); VALUE is TOML. Repeatable."
)
SCENARIO_HELP = "Scenario TOML file or shipped name (stewart list)."
OUT_FOLDER_HELP = "Output folder: new, empty, or an earlier stewart output (written atomically)."
FORCE_FOLDER_HELP = "Replace a non-empty --out folder that is not a stewart output (never a file, nor a folder holding an input)."
FORCE_FILE_HELP = "Let --out replace an existing regular file."
WORKERS_HELP = "Worker processes (default: CPUs; 1: in this process)."
TLS_CA_HELP = "tls://: PEM file of the CA that signed the scheduler's certificate."
TLS_CERT_HELP = "tls://: PEM file of this client's certificate."
TLS_KEY_HELP = "tls://: PEM file of this client's private key."
CONNECT_TIMEOUT_HELP = "Seconds a tcp:// or tls:// scheduler has to answer."


def scenario_arg():
    """The SCENARIO argument of ``run``, ``check``, ``certify`` and ``design``: a file or a shipped
    name, resolved to a path when the command line is parsed (:func:`stewart._internal.shipped.scenario_argument`)."""
    return typer.Argument(..., help=SCENARIO_HELP, parser=scenario_argument)


def sets_option():
    """The repeatable ``--set KEY.PATH=VALUE`` of every command that reads a scenario."""
    return typer.Option(None, "--set", metavar="KEY.PATH=VALUE", help=SET_HELP)


def pose_list(text: str, what: str, count: int = 6) -> list[float]:
    """The ``count`` finite numbers of ``text``, separated by commas or spaces.

    Parameters
    ----------
    text : str
        As typed, e.g. ``'0.2,0.1,0.5,0.1,0.4,0.9'`` (a pose [m, rad]) or ``'0,0,0.5'`` (a tilt [rad]). An angle
        (a pose's entries 4-6, or any of a tilt's) may be given in degrees: ``'0,0,0.1,0,5deg,0'``.
    what : str
        The option it was given to, for the error (``--box LOWER``, ``--tilt``).
    count : int
        How many numbers are wanted: 6 for a pose, 3 for a tilt.

    Returns
    -------
    list of float, length ``count``

    Raises
    ------
    ValidationError
        Another count of numbers, a word that is not a number, or a number that is not finite.
    """
    import numpy as np

    from ..errors import ValidationError

    first_angle = 3 if count == 6 else 0
    try:
        values = [float(np.radians(float(x[:-3]))) if x.lower().endswith("deg") and i >= first_angle else float(x)
                  for i, x in enumerate(text.replace(",", " ").split())]
    except ValueError:
        values = []
    if len(values) != count or not all(np.isfinite(values)):
        example = "'0.2,0.1,0.5,0.1,0.4,0.9' [m, rad]" if count == 6 else "'0,0,0.5' [rad]"
        angles = "entries 4-6" if count == 6 else "each"
        raise ValidationError(what, text, f"{count} finite numbers, e.g. {example} ({angles} may be in degrees: 5deg)")
    return values
