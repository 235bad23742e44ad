"""``--set key.path=value`` on the command line: override a scenario's fields before it is
validated, with the dotted paths campaigns use (``controller.TCAC.LP1=2e5``,
``task.duration=0.5``, ``plant.actual.m_top=1300``; see :mod:`stewart.campaign.spec`)."""

from __future__ import annotations

import os
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .._internal.shipped import resolve_scenario
from ..campaign.expand import apply_overrides
from ..campaign.spec import split_path
from ..errors import ValidationError
from ..platform.toml_file import MAX_DEPTH, check_depth, read_toml
from ..simulation import Scenario
from ..simulation.scenario import scenario_from_dict

__all__ = ["load_with_overrides", "parse_set"]

SET_FORMAT = "KEY.PATH=VALUE, e.g. controller.TCAC.LP1=2e5 or task.q0=[0.1, 0, 0.5, 0, 0, 0]"
#: The most digits a list index in a path may have (2**63 has 19).
MAX_INDEX_DIGITS = 19


def parse_value(text: str, key: str = "--set") -> Any:
    """A TOML value (number, boolean, string in quotes, array, inline table), else the text itself
    as a string.

    Raises
    ------
    ValidationError
        (field ``key``) text that parses as more than one TOML value (``0.02\n[plant]...``: the
        rest would be dropped silently), a value nested deeper than
        :data:`~stewart.platform.toml_file.MAX_DEPTH`, or an integer past CPython's 4300-digit limit.
    """
    try:
        document = tomllib.loads(f"v = {text}")
    except tomllib.TOMLDecodeError:
        return text.strip()
    except RecursionError:  # tomllib recurses once per nested array or inline table
        raise ValidationError(key, text, f"a value whose arrays and tables nest at most {MAX_DEPTH} levels deep") from None
    except ValueError as err:  # an integer of more than 4300 digits (CPython's int limit)
        raise ValidationError(key, text, f"a number of sensible size ({err})") from None
    if list(document) != ["v"]:
        raise ValidationError(key, text, "one TOML value (a number, true or false, a quoted string, an array or an "
                                         "inline table); more TOML follows it here (quote a string that holds a new line)")
    try:
        check_depth(document["v"])
    except ValidationError as err:
        raise ValidationError(key, "<nested>", err.allowed) from None
    return document["v"]


def _check_segments(path: str, parts: list[str]) -> None:
    """Refuse path segments no scenario can hold: non-ASCII digits (Python reads ``"\u0663"`` as the
    index 3), indices of absurd length, paths deeper than any scenario."""
    where = f"--set {path}"
    if len(parts) > MAX_DEPTH:
        raise ValidationError(where, len(parts), f"a path of at most {MAX_DEPTH} segments (no scenario nests deeper)")
    for seg in parts:
        if any(c.isdigit() and not c.isascii() for c in seg):
            raise ValidationError(where, seg, "keys and indices of ASCII characters: a list's index is written "
                                              "with the digits 0-9")
        if seg.isdigit() and len(seg) > MAX_INDEX_DIGITS:
            raise ValidationError(where, seg, f"an index of at most {MAX_INDEX_DIGITS} digits (a list's position)")


def parse_set(item: str) -> tuple[str, Any]:
    """``"a.b.c=value"`` -> ``("a.b.c", parsed value)``.

    Raises
    ------
    ValidationError
        ``--set`` without ``=``, or with an empty path or an empty segment.
    """
    path, sep, value = item.partition("=")
    path = path.strip()
    if not sep or not path:
        raise ValidationError("--set", item, SET_FORMAT)
    try:
        parts = split_path(path)
    except ValueError:
        raise ValidationError("--set", item, f"a dotted path without empty segments: {SET_FORMAT}") from None
    _check_segments(path, parts)
    return path, parse_value(value, f"--set {path}")


def load_with_overrides(path: str | Path, sets: Sequence[str] = ()) -> Scenario:
    """Read a scenario file, apply each ``--set`` in order, then validate the whole scenario.

    Parameters
    ----------
    path : str or Path
        The scenario TOML file, or a shipped scenario's name (``stewart list``).
    sets : sequence of str
        ``KEY.PATH=VALUE`` items; VALUE is parsed as TOML (falling back to a plain string).

    Raises
    ------
    ValidationError
        A malformed ``--set`` or a path the scenario lacks (field ``--set KEY.PATH``), or the
        scenario after the overrides failing validation (naming the key, as for the file itself).
    """
    path = resolve_scenario(path)
    data = read_toml(path, "scenario")
    # all at once: --set disturbance.0.stop=3 --set disturbance.0.start=1 is the window [1, 3]
    apply_overrides(data, [(k, v, f"--set {k}") for k, v in map(parse_set, sets)], str(path))
    _check_not_the_scenario(data, path, sets)
    return scenario_from_dict(data, source=str(path) + (" with --set" if sets else ""), base_dir=path.parent, path=path)


def _check_not_the_scenario(data: dict, path: Path, sets: Sequence[str]) -> None:
    """Refuse a ``plant.file`` that is the scenario file itself (read as a platform, it would be
    refused for some key of the scenario, far from the cause)."""
    plant = data.get("plant")
    file = plant.get("file") if isinstance(plant, dict) else None
    if not isinstance(file, str) or not file:
        return
    target = Path(file) if Path(file).is_absolute() else path.parent / file
    try:
        same = os.path.samefile(target, path)
    except (OSError, ValueError):  # missing, unreadable or a NUL byte: the platform reader says which
        return
    if same:
        source = str(path) + (" with --set" if sets else "")
        raise ValidationError("plant.file", file, "this is the scenario file itself; a platform file is needed", source)
