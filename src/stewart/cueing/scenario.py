"""A scenario that runs a cued motion: a base scenario's plant, controllers, sensor and actuators, with the cue's
reference table as its task.

What changes from the base: the name (the base's and the log's), ``[task]``'s ``q0`` (home, where every cue
starts, at rest), ``duration`` (the log's), ``transient`` (kept, if shorter than the log), the reference
(``type = "table"``, the ``reference`` file beside the scenario), a relative ``[plant] file`` (rewritten relative to
the output folder), and the base's disturbances and tool point, which belong to its own task, are dropped.
"""

from __future__ import annotations

import copy
import os
import re
from dataclasses import replace
from pathlib import Path

from .._internal.names import SAFE_NAME

__all__ = ["cued_scenario_dict", "scenario_platform", "load_base"]


def load_base(spec: str | Path):
    """The base scenario's file (a path or a shipped name), its parsed mapping and the validated scenario."""
    from .._internal.shipped import resolve_scenario
    from ..platform.toml_file import read_toml
    from ..report.overrides import load_with_overrides

    path = resolve_scenario(spec)
    return path, read_toml(path, "scenario"), load_with_overrides(path, ())


def scenario_platform(scenario):
    """The plant the cue is checked on: the scenario's, with the scenario's force limit, stroke and leg speed limit."""
    return replace(scenario.plant, force_limit=scenario.force_limit, stroke=scenario.stroke,
                   leg_speed_limit=scenario.leg_speed_limit)


def cued_scenario_dict(base: dict, base_path: Path, out: Path, log_name: str, duration: float, reference_file: str) -> dict:
    """The scenario mapping of the module docstring, to be written into ``out`` beside ``reference_file``."""
    data = copy.deepcopy(base)
    stem = re.sub(r"[^A-Za-z0-9_.+-]", "-", Path(log_name).stem)
    name = f"{data.get('name', base_path.stem)}-{stem}"[:64]
    data["name"] = name if SAFE_NAME.fullmatch(name) else "cued"
    plant = data.get("plant", {})
    if isinstance(plant.get("file"), str) and not Path(plant["file"]).is_absolute():
        target = (base_path.parent / plant["file"]).resolve()
        plant["file"] = Path(os.path.relpath(target, Path(out).resolve())).as_posix()
    task = data.setdefault("task", {})
    task["q0"] = [0.0] * 6
    task.pop("qdot0", None)
    task.pop("tool_point", None)
    task["duration"] = float(duration)
    if task.get("transient", 0.0) >= duration:
        task["transient"] = 0.0
    task["reference"] = {"type": "table", "file": reference_file}
    data.pop("disturbance", None)
    return data
