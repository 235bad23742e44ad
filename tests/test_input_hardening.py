"""Hostile scenario and platform files: every one is one clean ``error:`` line and exit 2.

The generated suites (families in :mod:`malformed`) run the CLI on each input; the unit tests
below pin each defect on its own.
"""

import copy
import dataclasses
import os
import threading
import time
import tomllib
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from conftest import CachedCliRunner
from hypothesis import HealthCheck, given, settings
from malformed import PLATFORM, PLATFORM_FAMILIES, SCENARIO, SCENARIO_FAMILIES, make

from stewart.cli import app
from stewart.control import BoundedGains, LegPID, diagonal
from stewart.errors import ValidationError
from stewart.platform import Platform
from stewart.platform.presets import by_name, mathworks
from stewart.platform.toml_file import MAX_DEPTH, load_platform, platform_from_dict, read_toml
from stewart.simulation import load_scenario, scenario_from_dict
from stewart.simulation.scenario import FLAT_NAMES, ROW_BYTES, ControllerSpec, default_max_rows

runner = CachedCliRunner()

# -- the generated suites -------------------------------------------------------------------------

GENERATED: Counter = Counter()
CLEAN: Counter = Counter()
EXAMPLES = {"scenario": 80, "platform": 45}  # per family: 6 x 80 + 6 x 45 = 750 inputs


@pytest.fixture(scope="module", autouse=True)
def _report_counts():
    yield
    for (what, family), n in sorted(GENERATED.items()):
        print(f"\n{what:8s} {family:10s} generated {n:4d}, clean exit 2: {CLEAN[what, family]:4d}", end="")
    print(f"\ntotal generated {sum(GENERATED.values())}, clean exit 2: {sum(CLEAN.values())}")


def _check(what: str, case, tmp: Path) -> None:
    """Run the CLI on the case: exit 2, one ``error:`` line naming the key (or file), nothing written."""
    GENERATED[what, case.family] += 1
    inputs = make(case, tmp)
    bad = tmp / "bad.toml"
    args = (["run", str(bad), "--out", str(tmp / "out")] if what == "scenario"
            else ["model", str(bad), "--save", str(tmp / "out.toml")])
    res = runner.invoke(app, args)
    text = res.output  # the runner mixes stderr in
    lines = [ln for ln in text.splitlines() if ln.strip()]
    assert res.exit_code == 2, (case, text[:2000], res.exception)
    assert len(lines) == 1 and lines[0].startswith("error:"), (case, text[:2000])
    for want in case.expect:
        assert want.replace("{dir}", str(tmp)) in text, (want, text[:2000])
    assert "Traceback" not in text
    assert sorted(os.listdir(tmp)) == inputs, (case, os.listdir(tmp))
    CLEAN[what, case.family] += 1


def _suite(what: str, family: str, strategy):
    @settings(max_examples=EXAMPLES[what], deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                     HealthCheck.data_too_large, HealthCheck.large_base_example])
    @given(case=strategy)
    def test(case, tmp_path_factory):
        _check(what, case, tmp_path_factory.mktemp(family))
    return test


@pytest.mark.parametrize("family", sorted(SCENARIO_FAMILIES))
@pytest.mark.slow
def test_generated_hostile_scenarios_exit_2_with_one_line_naming_the_key(family, tmp_path_factory):
    _suite("scenario", family, SCENARIO_FAMILIES[family])(tmp_path_factory=tmp_path_factory)


@pytest.mark.parametrize("family", sorted(PLATFORM_FAMILIES))
@pytest.mark.slow
def test_generated_hostile_platform_files_exit_2_with_one_line_naming_the_key(family, tmp_path_factory):
    _suite("platform", family, PLATFORM_FAMILIES[family])(tmp_path_factory=tmp_path_factory)


def test_the_base_inputs_of_the_families_are_valid(tmp_path):
    """The mutations start from files that work: a failure is the mutation's doing."""
    (tmp_path / "s.toml").write_text(tomli_w.dumps(SCENARIO))
    assert load_scenario(tmp_path / "s.toml").n_steps == 100
    (tmp_path / "p.toml").write_text(tomli_w.dumps(PLATFORM))
    assert load_platform(tmp_path / "p.toml").name == "mathworks"


# -- 1. unreadable files ----------------------------------------------------------------------------

def _refused(path: Path, *needles: str) -> str:
    with pytest.raises(ValidationError) as err:
        read_toml(path, "scenario")
    message = str(err.value)
    for needle in (str(path), *needles):
        assert needle in message, message
    return message


def test_a_directory_a_symlink_loop_and_a_missing_file_are_refused(tmp_path):
    (tmp_path / "d.toml").mkdir()
    _refused(tmp_path / "d.toml", "this is a folder; a regular scenario file is needed")
    os.symlink(tmp_path / "loop.toml", tmp_path / "loop.toml")
    _refused(tmp_path / "loop.toml", "symbolic links")
    _refused(tmp_path / "none.toml", "no such file (an existing scenario file is needed)")


def test_a_fifo_is_refused_at_once_without_blocking(tmp_path):
    fifo = tmp_path / "f.toml"
    os.mkfifo(fifo)

    def writer():  # unblocks a reader that opened the FIFO, so that a regression fails, not hangs
        time.sleep(3.0)
        with open(fifo, "wb"):
            pass
    threading.Thread(target=writer, daemon=True).start()
    t0 = time.perf_counter()
    _refused(fifo, "this is a FIFO")
    assert time.perf_counter() - t0 < 1.0


def test_a_device_is_refused(tmp_path):
    os.symlink("/dev/null", tmp_path / "dev.toml")
    _refused(tmp_path / "dev.toml", "this is a character device")


def test_a_file_whose_read_fails_is_refused(tmp_path):
    os.symlink("/proc/self/mem", tmp_path / "mem.toml")  # regular, but reading offset 0 is EIO
    _refused(tmp_path / "mem.toml", "readable")


@pytest.mark.skipif(os.geteuid() == 0, reason="root reads a file whatever its mode")
def test_a_file_without_read_permission_is_refused(tmp_path):
    path = tmp_path / "secret.toml"
    path.write_text('name = "x"\n')
    path.chmod(0)
    _refused(path, "Permission denied")


def test_a_file_past_16_mib_is_refused_from_its_size(tmp_path):
    path = tmp_path / "huge.toml"
    with open(path, "wb") as fh:
        fh.truncate(16 * 2**20 + 1)
    _refused(path, "16 MiB", str(16 * 2**20 + 1))


def test_binary_and_latin_1_files_are_refused_as_not_utf_8(tmp_path, monkeypatch):
    (tmp_path / "bin.toml").write_bytes(bytes(range(256)))
    _refused(tmp_path / "bin.toml", "UTF-8", "offset 128")
    (tmp_path / "latin.toml").write_bytes('name = "café"\n'.encode("latin-1"))
    _refused(tmp_path / "latin.toml", "UTF-8")
    # UTF-8 whatever the locale: a file that is valid UTF-8 reads the same under a latin-1 locale
    monkeypatch.setenv("LC_ALL", "C")
    (tmp_path / "utf8.toml").write_text('name = "naïve"\n', encoding="utf-8")
    assert read_toml(tmp_path / "utf8.toml", "scenario") == {"name": "naïve"}


def test_an_unreadable_plant_file_names_the_key_and_the_file(tmp_path):
    data = copy.deepcopy(SCENARIO)
    del data["plant"]["preset"]
    data["plant"]["file"] = "plat.toml"
    (tmp_path / "s.toml").write_text(tomli_w.dumps(data))
    (tmp_path / "plat.toml").write_bytes(b"\xff\xfe")
    with pytest.raises(ValidationError) as err:
        load_scenario(tmp_path / "s.toml")
    assert err.value.field == "plant.file" and str(tmp_path / "plat.toml") in str(err.value)


def test_the_cli_model_and_check_commands_refuse_unreadable_files(tmp_path):
    (tmp_path / "bin.toml").write_bytes(b"\x80\x81")
    for args in (["model", str(tmp_path / "bin.toml")], ["check", str(tmp_path / "bin.toml")]):
        res = runner.invoke(app, args)
        assert res.exit_code == 2 and res.output.startswith("error:") and "UTF-8" in res.output, res.output


# -- 2. nesting -------------------------------------------------------------------------------------

@pytest.mark.parametrize("text,key", [
    ("x = " + "[" * 5000 + "]" * 5000, "x"),
    ("x = " + "{a = " * 5000 + "1" + "}" * 5000, "x"),
    (".".join(f"k{i}" for i in range(3000)) + " = 1", "k0.k1.k2"),
    ("x = " + "[" * (MAX_DEPTH + 2) + "]" * (MAX_DEPTH + 2), "x[0][0]"),
])
def test_deep_nesting_is_a_validation_error_naming_the_key(tmp_path, text, key):
    path = tmp_path / "deep.toml"
    path.write_text(text + "\n")
    with pytest.raises(ValidationError) as err:
        read_toml(path, "scenario")
    assert key in str(err.value) and f"at most {MAX_DEPTH} levels" in str(err.value)


def test_nesting_up_to_the_limit_is_read(tmp_path):
    path = tmp_path / "ok.toml"
    path.write_text("x = " + "[" * MAX_DEPTH + "]" * MAX_DEPTH + "\n")
    data = read_toml(path, "scenario")
    depth = 0
    node = data["x"]
    while node:
        node, depth = node[0], depth + 1
    assert depth == MAX_DEPTH - 1


# -- 3. names and string lengths --------------------------------------------------------------------

@pytest.mark.parametrize("name", ["../../escaped", "/tmp/x", "sub/dir", "[/]", "a" * 10**6, ""])
def test_unsafe_controller_and_scenario_names_are_refused(name):
    for where in ("controller", "scenario"):
        data = copy.deepcopy(SCENARIO)
        if where == "controller":
            data["controller"][0]["name"] = name
        else:
            data["name"] = name
        with pytest.raises(ValidationError) as err:
            scenario_from_dict(data, "s.toml")
        assert err.value.field == ("controller[0].name" if where == "controller" else "name")
        assert len(str(err.value)) < 1000


def test_unsafe_platform_names_are_refused_in_files_and_in_the_api():
    with pytest.raises(ValidationError, match="name"):
        platform_from_dict({**PLATFORM, "name": "../x"}, "p.toml")
    with pytest.raises(ValidationError, match="name"):
        dataclasses.replace(mathworks(), name="a/b")
    with pytest.raises(ValidationError, match="controller.name"):
        ControllerSpec("../x", "pd", {"KP": 1.0, "KD": 1.0})
    with pytest.raises(ValidationError, match="name"):
        LegPID("/etc/passwd")


def test_a_megabyte_preset_name_is_refused_at_once():
    data = copy.deepcopy(SCENARIO)
    data["plant"]["preset"] = "m" * 10**6
    t0 = time.perf_counter()
    with pytest.raises(ValidationError, match="plant.preset"):
        scenario_from_dict(data, "s.toml")
    with pytest.raises(ValidationError, match="preset"):
        by_name("x" * 10**6)
    assert time.perf_counter() - t0 < 2.0


def test_a_megabyte_unknown_key_is_refused_at_once():
    data = copy.deepcopy(SCENARIO)
    data["task"]["q" * 10**6] = 1.0
    t0 = time.perf_counter()
    with pytest.raises(ValidationError, match="not a known key"):
        scenario_from_dict(data, "s.toml")
    assert time.perf_counter() - t0 < 2.0


# -- 4. arithmetic and the row budget ----------------------------------------------------------------

@pytest.mark.parametrize("task", [{"duration": 1e308}, {"duration": 1e300, "control_period": 1.0},
                                  {"duration": 1e6}, {"control_period": 1e-9},
                                  {"duration": 1e308, "control_period": 1e-300}])
def test_runs_past_the_row_budget_are_refused_before_anything_is_allocated(task):
    data = copy.deepcopy(SCENARIO)
    data["task"].update(task)
    with pytest.raises(ValidationError) as err:
        scenario_from_dict(data, "s.toml")
    message = str(err.value)
    assert "task.duration" in message and "task.control_period" in message and str(default_max_rows()) in message


def test_the_default_budget_is_a_quarter_of_physical_memory():
    memory = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    assert default_max_rows() == memory // 4 // ROW_BYTES


def test_simulation_max_rows_overrides_the_budget_and_is_validated():
    data = copy.deepcopy(SCENARIO)  # 100 periods: 102 rows
    data["simulation"] = {"max_rows": 102}
    assert scenario_from_dict(data).max_rows == 102
    data["simulation"] = {"max_rows": 101}
    with pytest.raises(ValidationError, match="simulation.max_rows"):
        scenario_from_dict(data)
    # past the default (a quarter of memory), allowed on request up to all of it: 1e7 periods, or
    # what this machine's memory holds
    from stewart.simulation.scenario import _physical_memory
    periods = min(10_000_000, (_physical_memory() // ROW_BYTES - 2) // 1000 * 1000)
    data["task"].update(duration=periods * 5e-4)
    data["simulation"] = {"max_rows": periods + 2}
    assert scenario_from_dict(data).n_steps == periods
    for bad in (0, -1, True, 1.5, "10", 10**30):
        data["simulation"] = {"max_rows": bad}
        with pytest.raises(ValidationError, match="simulation.max_rows"):
            scenario_from_dict(data)


# -- 5. seeds and counts -----------------------------------------------------------------------------

@pytest.mark.parametrize("section,key,value", [
    ("sensor", "seed", -1), ("sensor", "seed", 10**400), ("sensor", "seed", 2**63),
    ("sensor", "stale_periods", 10**30), ("simulation", "substeps", 10**6), ("simulation", "substeps", 0),
])
def test_seeds_and_counts_out_of_range_are_refused(section, key, value):
    data = copy.deepcopy(SCENARIO)
    data[section] = {key: value}
    with pytest.raises(ValidationError) as err:
        scenario_from_dict(data, "s.toml")
    assert err.value.field == f"{section}.{key}"


def test_the_largest_int64_seed_is_accepted():
    data = copy.deepcopy(SCENARIO)
    data["sensor"] = {"seed": 2**63 - 1}
    assert scenario_from_dict(data).seed == 2**63 - 1


# -- 6. lax coercion --------------------------------------------------------------------------------

@pytest.mark.parametrize("path,value", [
    ("task.duration", True), ("task.duration", "0.2"), ("controller.0.LP1", True), ("controller.0.LP1", "5"),
    ("task.q0", ["0.6", "0.4", "1.2", "0.4", "1.0", "0.0"]), ("controller.0.alpha", "0.6"),
])
def test_booleans_and_strings_are_not_numbers_in_scenarios(path, value):
    data = copy.deepcopy(SCENARIO)
    *head, last = path.split(".")
    node = data
    for part in head:
        node = node[int(part)] if part.isdigit() else node[part]
    node[last] = value
    with pytest.raises(ValidationError) as err:
        scenario_from_dict(data, "s.toml")
    assert err.value.field.startswith(path.replace(".0.", "[0]."))


def test_an_actuator_fault_leg_must_be_an_integer():
    data = copy.deepcopy(SCENARIO)
    data["actuator_fault"] = [{"leg": True, "mode": "stuck", "value": 0.0}]
    with pytest.raises(ValidationError, match=r"actuator_fault\[0\].leg"):
        scenario_from_dict(data, "s.toml")


def test_an_integer_for_a_float_is_still_fine():
    data = copy.deepcopy(SCENARIO)
    data["task"].update(duration=1, control_period=1)
    data["disturbance"] = []
    sc = scenario_from_dict(data)
    assert sc.duration == 1.0 and isinstance(sc.duration, float)


@pytest.mark.parametrize("key,value", [("home_height", "2.0"), ("force_limit", True),
                                       ("base_points", [[str(x) for x in row] for row in PLATFORM["base_points"]])])
def test_booleans_and_strings_are_not_numbers_in_platform_files(key, value):
    with pytest.raises(ValidationError) as err:
        platform_from_dict({**PLATFORM, key: value}, "p.toml")
    assert err.value.field.startswith(key)


def test_the_api_refuses_booleans_and_strings_too():
    with pytest.raises(ValidationError, match="KP"):
        diagonal("KP", "5", 6)
    with pytest.raises(ValidationError, match="KP"):
        diagonal("KP", [True] * 6, 6)
    with pytest.raises(ValidationError, match="home_height"):
        dataclasses.replace(mathworks(), home_height="2.0")
    with pytest.raises(ValidationError, match="alpha"):
        BoundedGains(LP1=1.0, LP2=1.0, LD=1.0, KP1=1.0, KP2=1.0, KD=1.0, alpha="0.5", Gamma=0.0, epsilon=0.0,
                     phi_min=[1.0] * 3, phi_max=[1.0] * 3, phi0=[1.0] * 3)


# -- 7. gains and the Scenario dataclass ------------------------------------------------------------

@pytest.mark.parametrize("gains,key", [({"Ki": 0.0}, "Ki"), ({"Kp": -1.0}, "Kp"), ({"Kd": -5.0}, "Kd"),
                                       ({"Ki": -1e6}, "Ki")])
def test_pid_gains_are_checked(gains, key):
    data = copy.deepcopy(SCENARIO)
    data["controller"].append({"name": "PID", "type": "pid", **gains})
    with pytest.raises(ValidationError) as err:
        scenario_from_dict(data, "s.toml")
    assert err.value.field == f"controller[2].{key}"
    with pytest.raises(ValidationError, match=key):
        LegPID("pid", **gains)


def test_an_rtol_dop853_cannot_honour_is_refused():
    data = copy.deepcopy(SCENARIO)
    data["simulation"] = {"integrator": "dop853", "rtol": 1e-300}
    with pytest.raises(ValidationError, match="simulation.rtol"):
        scenario_from_dict(data, "s.toml")
    data["simulation"]["rtol"] = 1e-13
    assert scenario_from_dict(data).rtol == 1e-13


@pytest.mark.parametrize("change,key", [
    ({"force_limit": float("nan")}, "task.force_limit"), ({"force_limit": -1.0}, "task.force_limit"),
    ({"duration": float("inf")}, "task.duration"), ({"duration": 1e308}, "task.duration"),
    ({"control_period": 0.0}, "task.control_period"), ({"control_period": 0.003}, "task.control_period"),
    ({"name": "../x"}, "name"), ({"rtol": 1e-300}, "simulation.rtol"), ({"seed": -1}, "sensor.seed"),
    ({"substeps": 2.0}, "simulation.substeps"), ({"integrator": "euler"}, "simulation.integrator"),
    ({"q0": np.full(6, np.nan)}, "task.q0"), ({"noise_q": -np.ones(6)}, "sensor.noise_q"),
    ({"controllers": ()}, "controller"), ({"max_rows": 10}, "task.duration"),
    ({"stale_periods": -1}, "sensor.stale_periods"),
])
def test_replace_cannot_build_an_invalid_scenario(change, key):
    sc = scenario_from_dict(copy.deepcopy(SCENARIO), "s.toml")
    with pytest.raises(ValidationError) as err:
        dataclasses.replace(sc, **change)
    assert err.value.field == key and err.value.source == "s.toml"


PARTS = ("task", "actuators", "sensor", "integration", "stops")


def test_replace_with_valid_values_gives_a_new_scenario_and_leaves_the_old_one():
    """Its cost (a replace validates again) is benchmarks/bench_scenario_replace.py's to measure."""
    sc = scenario_from_dict(copy.deepcopy(SCENARIO), "s.toml")
    short = dataclasses.replace(sc, duration=sc.control_period, disturbances=())
    assert (short.duration, short.n_steps, short.disturbances) == (sc.control_period, 1, ())
    assert sc.n_steps == 100 and len(sc.disturbances) == 1  # the original is untouched
    # every field and every flat name of the parts (sc.q0 is sc.task.q0), but the two replaced
    flat = [f.name for f in dataclasses.fields(sc) if f.name not in PARTS] + list(FLAT_NAMES)
    unchanged = [n for n in flat if n not in ("duration", "disturbances")]
    assert all(getattr(short, p) is getattr(sc, p) for p in PARTS if p != "task")  # only the task is new
    assert all(np.array_equal(getattr(short, n), getattr(sc, n)) if isinstance(getattr(sc, n), np.ndarray)
               else getattr(short, n) == getattr(sc, n) for n in unchanged)


# -- 8. other hostile inputs ------------------------------------------------------------------------

def test_a_plant_file_that_is_the_scenario_itself_is_refused(tmp_path):
    data = copy.deepcopy(SCENARIO)
    del data["plant"]["preset"]
    data["plant"]["file"] = "self.toml"
    (tmp_path / "self.toml").write_text(tomli_w.dumps(data))
    with pytest.raises(ValidationError, match="not this scenario file itself"):
        load_scenario(tmp_path / "self.toml")


def test_a_controller_that_is_not_a_table_is_refused():
    data = copy.deepcopy(SCENARIO)
    data["controller"] = [1, 2]
    with pytest.raises(ValidationError) as err:
        scenario_from_dict(data, "s.toml")
    assert err.value.field == "controller[0]"


def test_a_wild_pose_is_a_validation_error_not_an_overflow():
    data = copy.deepcopy(SCENARIO)
    data["task"]["q0"][0] = 1e300
    with pytest.raises(ValidationError, match="task.q0"):
        scenario_from_dict(data, "s.toml")


def test_platform_numbers_past_1e12_are_refused_before_they_overflow():
    for key in ("home_height", "force_limit", "gravity"):
        with pytest.raises(ValidationError, match=key):
            platform_from_dict({**PLATFORM, key: 1e300}, "p.toml")
    points = [list(p) for p in PLATFORM["base_points"]]
    points[0][0] = 1e300
    with pytest.raises(ValidationError, match="base_points"):
        platform_from_dict({**PLATFORM, "base_points": points}, "p.toml")


def test_an_integer_past_cpythons_digit_limit_names_its_key(tmp_path):
    path = tmp_path / "digits.toml"
    path.write_text('name = "x"\n[sensor]\nseed = ' + "9" * 5000 + "\n")
    with pytest.raises(ValidationError) as err:
        read_toml(path, "scenario")
    assert err.value.field == "seed"


def test_error_messages_stay_one_short_line():
    data = copy.deepcopy(SCENARIO)
    data["task"]["a\nb\u2028c"] = 1.0
    with pytest.raises(ValidationError) as err:
        scenario_from_dict(data, "s.toml")
    assert "\n" not in str(err.value) and "\u2028" not in str(err.value) and "a\\nb" in str(err.value)
    huge = ValidationError("x", "v" * 10**6, "allowed")
    assert len(str(huge)) < 200
    deep: list = []
    for _ in range(100_000):
        deep = [deep]
    assert "x = <list>" in str(ValidationError("x", deep, "allowed"))


def test_the_paper_scenarios_still_load():
    root = Path(__file__).parents[1] / "scenarios"
    for name in ("paper.toml", "paper-literal.toml"):
        sc = load_scenario(root / name)
        assert sc.name == tomllib.loads((root / name).read_text())["name"]


def test_platform_files_still_round_trip(tmp_path):
    from stewart.platform.toml_file import platform_to_dict
    for name in ("mathworks", "liu-6-3"):
        plat = by_name(name)
        (tmp_path / f"{name}.toml").write_text(tomli_w.dumps(platform_to_dict(plat)))
        back = load_platform(tmp_path / f"{name}.toml")
        assert isinstance(back, Platform) and platform_to_dict(back) == platform_to_dict(plat)


@pytest.mark.parametrize(
    "key",
    [
        ".".join(f"k{i}" for i in range(40_000)) + " = 1",  # bare parts
        ".".join(['"q"'] * 5_000) + " = 1",  # quoted parts
        "[" + " . ".join(f"t{i}" for i in range(5_000)) + "]",  # a table header, spaced dots
    ],
)
def test_a_dotted_key_of_thousands_of_parts_is_refused_before_the_parser_sees_it(key, tmp_path, monkeypatch):
    """tomllib's time grows with the square of a dotted key's length (25 s of CPU for 40 000 parts,
    a file under the size cap could take hours): such a key is refused by a linear pre-scan, so the
    parser is never called."""
    path = tmp_path / "deep.toml"
    path.write_text(key + "\n", encoding="utf-8")

    def no_parse(text):
        raise AssertionError("tomllib was called")

    monkeypatch.setattr(tomllib, "loads", no_parse)
    with pytest.raises(ValidationError) as err:
        read_toml(path, "scenario")
    message = str(err.value)
    assert "more than 1000 parts, line 1" in message and f"at most {MAX_DEPTH} levels" in message, message


def test_a_string_value_with_thousands_of_dots_is_not_a_key(tmp_path):
    """The pre-scan reads keys only: a value with thousands of dots, at the top or in a table,
    parses as before."""
    path = tmp_path / "dots.toml"
    value = ".".join(["x"] * 5000)
    path.write_text(f'note = "{value}"\n[a.b]\nc = "{value}"\n', encoding="utf-8")
    assert read_toml(path, "scenario") == {"note": value, "a": {"b": {"c": value}}}
