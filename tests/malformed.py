"""Hostile scenario and platform inputs for the hardening tests: hypothesis strategies of cases.

A :class:`Case` describes the files to create in an empty folder (the input itself, and for some
scenario cases the platform file its ``plant.file`` names) and the substrings the one error line
must contain: the key, or the file for inputs that cannot be read. ``make`` creates the files.

Families: ``unreadable`` (binary, not UTF-8, a directory, a symlink loop, missing, a FIFO, a
device, a file whose read fails, a file past the size cap), ``nesting`` (deep arrays, inline
tables and dotted keys), ``markup`` (rich markup, control characters and random text in keys and
names), ``huge`` (numbers past what the run or the arithmetic can take), ``names`` (unsafe names,
over-long strings) and ``lax`` (booleans, strings and tables where numbers belong).
"""

from __future__ import annotations

import os
import tomllib
from copy import deepcopy
from dataclasses import dataclass
from pathlib import Path

import tomli_w
from hypothesis import strategies as st_

from stewart.errors import printable
from stewart.platform.presets import mathworks
from stewart.platform.toml_file import platform_to_dict

ROOT = Path(__file__).parents[1]
SCENARIO = tomllib.loads((ROOT / "scenarios" / "paper.toml").read_text())
SCENARIO["task"]["duration"] = 0.05  # 100 periods: a valid file runs in a moment
SCENARIO["disturbance"][0].update(start=0.02, stop=0.03)
PLATFORM = platform_to_dict(mathworks())

# Kinds of file a case can ask for; "missing" creates nothing.
TEXT, BYTES, DIRECTORY, LOOP, FIFO, DEVICE, EIO, HUGE, MISSING = (
    "text", "bytes", "directory", "loop", "fifo", "device", "eio", "huge", "missing")
UNREADABLE = (BYTES, DIRECTORY, LOOP, FIFO, DEVICE, EIO, HUGE, MISSING)


@dataclass(frozen=True)
class Case:
    family: str
    files: tuple[tuple[str, str, object], ...]  #: (name, kind, payload), the input first
    expect: tuple[str, ...]  #: substrings of the error line; "{dir}" stands for the folder


def make(case: Case, folder: Path) -> list[str]:
    """Create the case's files in ``folder``; return the names that now exist there."""
    for name, kind, payload in case.files:
        path = folder / name
        if kind == TEXT:
            path.write_text(payload, encoding="utf-8")
        elif kind == BYTES:
            path.write_bytes(payload)
        elif kind == DIRECTORY:
            path.mkdir()
        elif kind == LOOP:
            os.symlink(path, path)
        elif kind == FIFO:
            os.mkfifo(path)
        elif kind == DEVICE:
            os.symlink(payload, path)  # /dev/null: a read would not block, but it is no file
        elif kind == EIO:
            os.symlink("/proc/self/mem", path)  # a regular file whose first read fails (EIO)
        elif kind == HUGE:
            with open(path, "wb") as fh:  # sparse: costs no disk
                fh.truncate(payload)
    return sorted(name for name, kind, _ in case.files if kind != MISSING)


def _unreadable(draw, name: str) -> tuple[str, str, object]:
    kind = draw(st_.sampled_from(UNREADABLE))
    payload = None
    if kind == BYTES:
        # not UTF-8: random bytes with one byte that can never start a UTF-8 sequence, or latin-1 text
        if draw(st_.booleans()):
            head = draw(st_.binary(max_size=64))
            never = bytes([draw(st_.sampled_from([0xC0, 0xC1, 0xF5, 0xFE, 0xFF]))])
            payload = head + never + draw(st_.binary(max_size=64))
        else:
            payload = ('name = "' + draw(st_.text("éèàüß", min_size=1, max_size=8)) + '"\n').encode("latin-1")
    elif kind == DEVICE:
        payload = "/dev/null"
    elif kind == HUGE:
        payload = 16 * 2**20 + draw(st_.integers(1, 2**24))
    return (name, kind, payload)


# -- scenario cases -------------------------------------------------------------------------------

def _scenario_text(data) -> str:
    return tomli_w.dumps(data)


def _with_task_line(line: str, data=None) -> str:
    """The base scenario with ``line`` added to its [task] table."""
    text = _scenario_text(SCENARIO if data is None else data)
    return text.replace("[task]\n", "[task]\n" + line + "\n", 1)


def _case(family: str, text: str, *expect: str, extra=()) -> Case:
    return Case(family, (("bad.toml", TEXT, text), *extra), tuple(expect))


@st_.composite
def scenario_unreadable(draw) -> Case:
    if draw(st_.booleans()):  # the scenario file itself
        return Case("unreadable", (_unreadable(draw, "bad.toml"),), ("{dir}/bad.toml",))
    data = deepcopy(SCENARIO)
    del data["plant"]["preset"]
    data["plant"]["file"] = "plat.toml"  # relative to the scenario's folder
    return Case("unreadable", (("bad.toml", TEXT, _scenario_text(data)), _unreadable(draw, "plat.toml")),
                ("plant.file", "{dir}/plat.toml"))


#: Nesting depths: just past the limit (32), and past Python's recursion limit (1000).
_DEPTHS = st_.one_of(st_.integers(34, 200), st_.sampled_from([1000, 3000, 10_000]))
#: Dotted keys stop at 3000 parts, past the recursion limit too: tomllib's time grows with the
#: square of a dotted key's length (about 1.3 s of CPU for 10 000 parts, 25 s for 40 000).
MAX_DOTTED = 3000


def _deep_value(draw, depth: int) -> str:
    kind = draw(st_.sampled_from(["array", "table", "mixed"]))
    if kind == "array":
        return "[" * depth + "1" + "]" * depth
    if kind == "table":
        return "{a = " * depth + "1" + "}" * depth
    return "[{a = " * (depth // 2) + "1" + "}]" * (depth // 2)


@st_.composite
def scenario_nesting(draw) -> Case:
    depth = draw(_DEPTHS)
    where = draw(st_.sampled_from(["top", "task", "q0", "dotted", "dotted_task"]))
    if where in ("dotted", "dotted_task"):
        depth = min(depth, MAX_DOTTED)
    if where == "dotted":
        parts = [f"k{i}" for i in range(depth)]
        return _case("nesting", ".".join(parts) + " = 1\n" + _scenario_text(SCENARIO), "k0.k1.k2")
    if where == "dotted_task":
        parts = [f"k{i}" for i in range(depth)]
        return _case("nesting", _with_task_line(".".join(parts) + " = 1"), "task.k0.k1")
    value = _deep_value(draw, depth)
    if where == "top":
        return _case("nesting", "deep = " + value + "\n" + _scenario_text(SCENARIO), "deep")
    if where == "task":
        return _case("nesting", _with_task_line("deep = " + value), "deep")
    data = deepcopy(SCENARIO)
    del data["task"]["q0"]
    return _case("nesting", _with_task_line("q0 = " + value, data), "q0")


MARKUP = ["[bold]x[/]", "[/]", "[red]", "[link=file:///etc/passwd]x[/link]", "x[/]y", "[[x]]", "\\[bold]",
          "a\nb", "tab\there", "cr\rlf", "nul\x00", "esc\x1b[31m", "line\u2028sep", "bell\x07"]
_KEY_TEXT = st_.text(st_.characters(blacklist_categories=("Cs",), blacklist_characters=":"), min_size=1, max_size=20)


@st_.composite
def scenario_markup(draw) -> Case:
    """Markup and control characters in unknown keys and in names: printed literally, on one line."""
    text = draw(st_.one_of(st_.sampled_from(MARKUP), _KEY_TEXT))
    data = deepcopy(SCENARIO)
    where = draw(st_.sampled_from(["top", "task", "sensor", "controller", "name", "controller.name"]))
    if where == "name":
        if text in ("", "scenario") or _safe(text):
            text = "[" + text
        data["name"] = text
        return _case("markup", _scenario_text(data), "name")
    if where == "controller.name":
        if _safe(text):
            text = "[" + text
        data["controller"][1]["name"] = text
        return _case("markup", _scenario_text(data), "controller[1].name")
    if where == "controller":
        table, prefix = data["controller"][0], "controller[0]."
    elif where == "top":
        table, prefix = data, ""
    else:
        table, prefix = data.setdefault(where, {}), where + "."
    if text in table or text in ("name", "type"):
        text = text + "[/]"
    table[text] = 1.0
    return _case("markup", _scenario_text(data), printable(prefix + text, 200))


def _safe(text: str) -> bool:
    from stewart._internal.names import SAFE_NAME
    return SAFE_NAME.fullmatch(text) is not None


@st_.composite
def scenario_huge(draw) -> Case:
    data = deepcopy(SCENARIO)
    kind = draw(st_.sampled_from(["duration", "period", "both", "max_rows", "seed", "seed_digits", "stale", "substeps",
                                  "rtol", "mass", "pose", "digits"]))
    budget = ("task.duration", "task.control_period")
    if kind == "duration":
        data["task"]["duration"] = draw(st_.floats(1e4, 1.7e308))
        return _case("huge", _scenario_text(data), *budget)
    if kind == "period":
        data["task"]["control_period"] = draw(st_.floats(1e-300, 1e-11))
        return _case("huge", _scenario_text(data), *budget)
    if kind == "both":
        data["task"].update(duration=draw(st_.sampled_from([1e300, 1e308, 1.7976931348623157e308])), control_period=1.0)
        return _case("huge", _scenario_text(data), *budget)
    if kind == "max_rows":
        data["simulation"] = {"max_rows": draw(st_.integers(1, 101))}  # the base run has 102 rows
        return _case("huge", _scenario_text(data), *budget, "simulation.max_rows")
    if kind in ("seed", "seed_digits"):
        seed = (draw(st_.sampled_from([-1, 1])) * 10 ** draw(st_.integers(19, 4000)) if kind == "seed_digits"
                else draw(st_.sampled_from([-1, -2**63, 2**63, 2**64])))
        data["sensor"] = {"seed": seed}
        return _case("huge", _scenario_text(data), "sensor.seed")
    if kind == "stale":
        data["sensor"] = {"stale_start": 0.01, "stale_periods": draw(st_.integers(2**31, 10**30))}
        return _case("huge", _scenario_text(data), "sensor.stale_periods")
    if kind == "substeps":
        data["simulation"] = {"substeps": draw(st_.integers(1001, 10**18))}
        return _case("huge", _scenario_text(data), "simulation.substeps")
    if kind == "rtol":
        data["simulation"] = {"integrator": "dop853", "rtol": draw(st_.floats(1e-300, 9.9e-14))}
        return _case("huge", _scenario_text(data), "simulation.rtol")
    if kind == "mass":
        key = draw(st_.sampled_from(["m_top", "m_lower", "m_upper"]))
        data["plant"][key] = draw(st_.floats(1.01e12, 1.7e308))
        return _case("huge", _scenario_text(data), f"plant.{key}")
    if kind == "pose":
        key = draw(st_.sampled_from(["q0", "qd"]))
        data["task"][key][draw(st_.integers(0, 2))] = draw(st_.floats(1e155, 1.7e308)) * draw(st_.sampled_from([-1, 1]))
        return _case("huge", _scenario_text(data), f"task.{key}")
    # an integer past CPython's 4300-digit limit for int(str)
    key = draw(st_.sampled_from(["seed", "stale_periods"]))
    text = _scenario_text(data) + f"[sensor]\n{key} = {'9' * draw(st_.integers(4301, 20_000))}\n"
    return _case("huge", text, key)


_UNSAFE_TEXT = st_.text(min_size=1, max_size=80).filter(lambda s: not _safe(s))
UNSAFE_NAMES = ["../../escaped", "/tmp/x", "sub/dir", "[/]", "..", ".hidden", "-rf", "a b", "", "con:", "x\\y",
                "naïve", "a" * 65, "tab\tname", "a" * 10**6]


@st_.composite
def scenario_names(draw) -> Case:
    data = deepcopy(SCENARIO)
    value = draw(st_.one_of(st_.sampled_from(UNSAFE_NAMES), _UNSAFE_TEXT))
    where = draw(st_.sampled_from(["name", "controller", "preset", "file"]))
    if where == "name":
        data["name"] = value
        return _case("names", _scenario_text(data), "name")
    if where == "controller":
        i = draw(st_.integers(0, 1))
        data["controller"][i]["name"] = value
        return _case("names", _scenario_text(data), f"controller[{i}].name")
    if where == "preset":
        data["plant"]["preset"] = "m" * draw(st_.integers(65, 10**6))
        return _case("names", _scenario_text(data), "plant.preset")
    del data["plant"]["preset"]
    data["plant"]["file"] = "p" * draw(st_.integers(4097, 10**6))
    return _case("names", _scenario_text(data), "plant.file")


LAX = [True, False, "0.2", "5", "", [1.0], {"a": 1.0}]


@st_.composite
def scenario_lax(draw) -> Case:
    """A value of the wrong TOML type where pydantic's lax mode would have converted it."""
    data = deepcopy(SCENARIO)
    value = draw(st_.sampled_from(LAX))
    where = draw(st_.sampled_from(["task", "q0", "gain", "gain_item", "alpha", "sensor", "simulation", "leg", "pid",
                                   "mass", "tables"]))
    if where == "task":
        key = draw(st_.sampled_from(["duration", "control_period", "force_limit"]))
        data["task"][key] = value
        return _case("lax", _scenario_text(data), f"task.{key}")
    if where == "q0":
        key = draw(st_.sampled_from(["q0", "qd"]))
        if draw(st_.booleans()):
            data["task"][key] = [str(x) for x in data["task"][key]]
            return _case("lax", _scenario_text(data), f"task.{key}[0]")
        data["task"][key][3] = value if not isinstance(value, list) else True
        return _case("lax", _scenario_text(data), f"task.{key}[3]")
    if where in ("gain", "gain_item"):
        key = draw(st_.sampled_from(["LP1", "LP2", "LD", "KD"]))
        c = data["controller"][0]
        if where == "gain_item":
            c[key] = [1.0, 1.0, value, 1.0, 1.0, 1.0]
        else:
            c[key] = value if value != [1.0] else [1.0] * 5 + ["1.0"]
        return _case("lax", _scenario_text(data), f"controller[0].{key}")
    if where == "alpha":
        data["controller"][0]["alpha"] = value
        return _case("lax", _scenario_text(data), "controller[0].alpha")
    if where == "sensor":
        key, bad = draw(st_.sampled_from([("seed", 1.5), ("seed", True), ("seed", "3"), ("stale_periods", 2.0),
                                          ("stale_periods", True), ("noise_q", "0"), ("measure", 1),
                                          ("stale_start", True)]))
        data["sensor"] = {key: bad}
        return _case("lax", _scenario_text(data), f"sensor.{key}")
    if where == "simulation":
        key, bad = draw(st_.sampled_from([("substeps", 2.0), ("substeps", True), ("substeps", "2"), ("rtol", "1e-8"),
                                          ("integrator", True), ("singular_cond", True), ("max_rows", 1e6),
                                          ("max_rows", True), ("stop_error", "1")]))
        data["simulation"] = {key: bad}
        return _case("lax", _scenario_text(data), f"simulation.{key}")
    if where == "leg":
        leg = draw(st_.sampled_from([True, 1.0, "1", 0, 7]))
        data["actuator_fault"] = [{"leg": leg, "mode": "stuck", "value": 0.0}]
        return _case("lax", _scenario_text(data), "actuator_fault[0].leg")
    if where == "pid":
        key = draw(st_.sampled_from(["Kp", "Ki", "Kd"]))
        # Ki divides the integrator preload: 0 is refused too; Kp and Kd may be 0
        bad = draw(st_.sampled_from([True, "5", 0.0, -1.0, -1e6] if key == "Ki" else [True, "5", -1.0, -1e-3]))
        data["controller"].append({"name": "PID", "type": "pid", key: bad})
        return _case("lax", _scenario_text(data), f"controller[2].{key}")
    if where == "mass":
        key = draw(st_.sampled_from(["m_top", "m_lower", "m_upper"]))
        data["plant"][key] = value
        return _case("lax", _scenario_text(data), f"plant.{key}")
    # tables where a table or array of tables belongs
    key, bad = draw(st_.sampled_from([("controller", [1, 2]), ("controller", "TCAC"), ("task", 5), ("sensor", [1]),
                                      ("disturbance", {"start": 0.0, "stop": 1.0}), ("plant", "mathworks"),
                                      ("actuator_fault", 1)]))
    data[key] = bad
    return _case("lax", _scenario_text(data), key)


SCENARIO_FAMILIES = {"unreadable": scenario_unreadable(), "nesting": scenario_nesting(), "markup": scenario_markup(),
                     "huge": scenario_huge(), "names": scenario_names(), "lax": scenario_lax()}


# -- platform cases -------------------------------------------------------------------------------

NUMBERS = ["home_height", "force_limit", "gravity", "top.mass", "lower_leg.mass", "lower_leg.inertia_transverse",
           "lower_leg.com_distance", "upper_leg.mass", "upper_leg.inertia_axial", "upper_leg.com_distance"]


def _set(data, dotted: str, value) -> None:
    *head, last = dotted.split(".")
    for part in head:
        data = data[part]
    data[last] = value


def _platform_case(family: str, data_or_text, *expect: str) -> Case:
    text = data_or_text if isinstance(data_or_text, str) else tomli_w.dumps(data_or_text)
    return Case(family, (("bad.toml", TEXT, text),), tuple(expect))


@st_.composite
def platform_unreadable(draw) -> Case:
    return Case("unreadable", (_unreadable(draw, "bad.toml"),), ("{dir}/bad.toml",))


@st_.composite
def platform_nesting(draw) -> Case:
    depth = draw(_DEPTHS)
    where = draw(st_.sampled_from(["top", "base_points", "dotted", "in_table"]))
    data = deepcopy(PLATFORM)
    if where == "dotted":
        depth = min(depth, MAX_DOTTED)
        return _platform_case("nesting", ".".join(f"k{i}" for i in range(depth)) + " = 1\n" + tomli_w.dumps(data),
                              "k0.k1.k2")
    value = _deep_value(draw, depth)
    if where == "top":
        return _platform_case("nesting", "deep = " + value + "\n" + tomli_w.dumps(data), "deep")
    if where == "base_points":
        del data["base_points"]
        return _platform_case("nesting", "base_points = " + value + "\n" + tomli_w.dumps(data), "base_points")
    text = tomli_w.dumps(data).replace("[top]\n", "[top]\ndeep = " + value + "\n", 1)
    return _platform_case("nesting", text, "deep")


@st_.composite
def platform_markup(draw) -> Case:
    text = draw(st_.one_of(st_.sampled_from(MARKUP), _KEY_TEXT))
    data = deepcopy(PLATFORM)
    where = draw(st_.sampled_from(["top_level", "top", "lower_leg", "name"]))
    if where == "name":
        data["name"] = text if not _safe(text) else "[" + text
        return _platform_case("markup", data, "name")
    table, prefix = (data, "") if where == "top_level" else (data[where], where + ".")
    if text in table:
        text = text + "[/]"
    table[text] = 1.0
    return _platform_case("markup", data, printable(prefix + text, 200))


@st_.composite
def platform_huge(draw) -> Case:
    data = deepcopy(PLATFORM)
    kind = draw(st_.sampled_from(["scalar", "point", "inertia", "stroke", "digits"]))
    big = draw(st_.floats(1.01e12, 1.7e308)) * draw(st_.sampled_from([-1, 1]))
    if kind == "scalar":
        key = draw(st_.sampled_from(NUMBERS))
        _set(data, key, big)
        return _platform_case("huge", data, key)
    if kind == "point":
        key = draw(st_.sampled_from(["base_points", "top_points"]))
        data[key][draw(st_.integers(0, 5))][draw(st_.integers(0, 2))] = big
        return _platform_case("huge", data, key)
    if kind == "inertia":
        i = draw(st_.integers(0, 2))
        data["top"]["inertia"][i][i] = abs(big)
        return _platform_case("huge", data, "top.inertia")
    if kind == "stroke":
        data["stroke"] = [2.5, abs(big)]
        return _platform_case("huge", data, "stroke")
    key = draw(st_.sampled_from(["home_height", "force_limit"]))
    del data[key]
    return _platform_case("huge", f"{key} = {'7' * draw(st_.integers(4301, 20_000))}\n" + tomli_w.dumps(data), key)


@st_.composite
def platform_names(draw) -> Case:
    data = deepcopy(PLATFORM)
    data["name"] = draw(st_.one_of(st_.sampled_from(UNSAFE_NAMES), _UNSAFE_TEXT))
    return _platform_case("names", data, "name")


@st_.composite
def platform_lax(draw) -> Case:
    data = deepcopy(PLATFORM)
    value = draw(st_.sampled_from(LAX))
    kind = draw(st_.sampled_from(["scalar", "point", "points", "inertia", "stroke", "tables"]))
    if kind == "scalar":
        key = draw(st_.sampled_from(NUMBERS))
        _set(data, key, value)
        return _platform_case("lax", data, key)
    if kind == "point":
        key = draw(st_.sampled_from(["base_points", "top_points"]))
        data[key][draw(st_.integers(0, 5))][1] = value if not isinstance(value, (list, dict)) else True
        return _platform_case("lax", data, key)
    if kind == "points":
        key = draw(st_.sampled_from(["base_points", "top_points"]))
        data[key] = [[str(x) for x in row] for row in data[key]]
        return _platform_case("lax", data, f"{key}[0][0]")
    if kind == "inertia":
        data["top"]["inertia"][0][0] = value if not isinstance(value, (list, dict)) else "304.48"
        return _platform_case("lax", data, "top.inertia[0][0]")
    if kind == "stroke":
        data["stroke"] = [value if not isinstance(value, (list, dict)) else True, 4.0]
        return _platform_case("lax", data, "stroke[0]")
    key, bad = draw(st_.sampled_from([("top", 5), ("lower_leg", [1.0]), ("upper_leg", "rod"), ("base_points", 3.0),
                                      ("top_points", {"a": 1.0}), ("name", 7)]))
    data[key] = bad
    return _platform_case("lax", data, key)


PLATFORM_FAMILIES = {"unreadable": platform_unreadable(), "nesting": platform_nesting(), "markup": platform_markup(),
                     "huge": platform_huge(), "names": platform_names(), "lax": platform_lax()}
