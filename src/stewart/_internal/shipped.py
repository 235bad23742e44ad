"""The scenarios and campaigns shipped inside the package, and the rule that turns an argument into a file.

The package carries ``stewart/scenarios/*.toml`` (with ``certified.design.json``, the record of how
`certified`'s gains were found) and ``stewart/campaigns/*.toml`` as package data, so that an
installed wheel has them wherever it runs (in a checkout, the folders ``scenarios`` and
``campaigns`` at the root are links to them). Wherever a scenario or campaign file is asked for, its
bare name will do: ``paper``, ``paper-literal``, ``payload``... An existing path always wins over a
name, so a user's own ``paper`` file in the current folder is the one read.

This module imports only the standard library and :mod:`stewart.errors`: ``stewart list`` and the
argument parsers run before anything heavy is loaded.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path

from ..errors import ValidationError

__all__ = ["KINDS", "Shipped", "campaign_argument", "describe", "resolve", "resolve_campaign", "resolve_scenario",
           "scenario_argument", "shipped", "shipped_dir"]

#: The kinds of shipped file -> the package folder that holds them.
KINDS = {"scenario": "scenarios", "campaign": "campaigns"}
#: Longer values get no did-you-mean (difflib is quadratic in the length).
_HINT_MAX = 200


@dataclass(frozen=True)
class Shipped:
    """One shipped file."""

    kind: str  #: "scenario" or "campaign"
    name: str  #: the file's stem, the name that stands for it on the command line
    description: str  #: the first clause of the file's opening comment
    path: Path  #: where it is (a real file: the package is installed as files)


def shipped_dir(kind: str) -> Path:
    """The package folder of the shipped files of ``kind`` ("scenario" or "campaign").

    Raises
    ------
    ValidationError
        If the package is not installed as plain files (a zip import), so the folder has no path.
    """
    folder = files("stewart") / KINDS[kind]
    if not isinstance(folder, Path):  # a zip or other non-file loader: the loaders need real paths
        raise ValidationError(f"stewart/{KINDS[kind]}", str(folder), "a folder on disk: install stewart as files "
                              "(a wheel or a checkout), not as a zip")
    return folder


def shipped(kind: str | None = None) -> list[Shipped]:
    """The shipped files of ``kind`` (both kinds when None), scenarios first, each kind by name."""
    out = []
    for k in (KINDS if kind is None else (kind,)):
        for path in sorted(shipped_dir(k).glob("*.toml"), key=lambda p: p.stem):
            out.append(Shipped(k, path.stem, describe(path.read_text(encoding="utf-8")), path))
    return out


def describe(text: str) -> str:
    """The one-line description of a TOML file: the first clause (up to ``: ``, ``; `` or ``. ``) of
    its opening comment, the lines of that comment joined; "" without one."""
    lines = []
    for line in text.splitlines():
        stripped = line.strip()
        if not stripped.startswith("#"):
            if lines or stripped:
                break
            continue
        lines.append(stripped.lstrip("#").strip())
    joined = " ".join(line for line in lines if line)
    cuts = [i for i in (joined.find(": "), joined.find("; "), joined.find(". ")) if i > 0]
    return (joined[:min(cuts)] if cuts else joined).rstrip(".")


def resolve(value: str | os.PathLike, kind: str, field: str = "path") -> Path:
    """The file an argument names: an existing path as it is, else the shipped file of that name.

    Parameters
    ----------
    value : str or path-like
        A path, or a shipped name (``paper``; see :func:`shipped`).
    kind : {"scenario", "campaign"}
    field : str
        The argument's name in an error (``SCENARIO``, ``CAMPAIGN``; ``path`` for the Python API).

    Raises
    ------
    ValidationError
        Neither an existing path nor a shipped name: naming ``field``, the value, the shipped
        names and the nearest of them.
    """
    text = os.fspath(value)
    if not isinstance(text, str):
        raise ValidationError(field, text, f"a {kind} file path or a shipped {kind} name")
    if text and os.path.lexists(text):  # a local file (or whatever is there: the loader says why not) wins
        return Path(text)
    names = sorted(p.stem for p in shipped_dir(kind).glob("*.toml"))
    if text in names:
        return shipped_dir(kind) / f"{text}.toml"
    raise ValidationError(field, text, f"an existing {kind} file, or a shipped {kind} name: {', '.join(names)} "
                          f"(`stewart list`){_hint(text, names)}")


def _hint(text: str, names: list[str]) -> str:
    """`` (did you mean 'paper'?)`` for a near miss or for a path to a shipped file's name
    (``scenarios/paper.toml`` run outside a checkout); "" otherwise."""
    if len(text) > _HINT_MAX:
        return ""
    from difflib import get_close_matches
    stem = Path(text).stem if text.endswith(".toml") else None
    near = [stem] if stem in names else get_close_matches(text, names, n=1)
    return f" (did you mean {near[0]!r}?)" if near else ""


def resolve_scenario(value: str | os.PathLike, field: str = "path") -> Path:
    """:func:`resolve` for a scenario."""
    return resolve(value, "scenario", field)


def resolve_campaign(value: str | os.PathLike, field: str = "path") -> Path:
    """:func:`resolve` for a campaign."""
    return resolve(value, "campaign", field)


def _argument(value: str, kind: str, field: str) -> Path:
    from .console import fail
    try:
        return resolve(value, kind, field)
    except ValidationError as err:
        fail(err)  # exit 2, the one way the command line reports bad input


def scenario_argument(value: str) -> Path:
    """Typer parser of a SCENARIO argument: the resolved file, so that the command, and the checks
    that no output replaces an input, see the real path; bad input exits 2 with the reason."""
    return _argument(value, "scenario", "SCENARIO")


def campaign_argument(value: str) -> Path:
    """Typer parser of a CAMPAIGN argument (see :func:`scenario_argument`)."""
    return _argument(value, "campaign", "CAMPAIGN")
