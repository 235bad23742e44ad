"""A controller type is one declaration (stewart.control.types): its keys, families, design space,
colour and compiled kind, read by every command; a new member of the bounded family is one file,
named in a scenario as "module:NAME", and every command takes it."""

from __future__ import annotations

import copy
import csv
import json
import re
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from malformed import SCENARIO
from test_design import stand_in  # noqa: F401  (a fixture: the stand-in certificate of the design tests)
from typer.testing import CliRunner

from stewart._internal.styles import controller_style
from stewart.certify.envelope import certify_scenario as real_certify_scenario
from stewart.cli import app
from stewart.control import CONTROLLER_TYPES, BoundedController, family, lookup, registry
from stewart.control.types import BUILT_IN
from stewart.errors import ValidationError
from stewart.simulation import build_controller, scenario_from_dict

ROOT = Path(__file__).parents[1]
TYPES = ROOT / "src" / "stewart" / "control" / "types"
runner = CliRunner()


# -- the declarations --------------------------------------------------------------------------------
def test_each_built_in_type_is_one_module_and_declares_its_keys_colour_and_compiled_kind():
    from stewart._jit import control_law
    from stewart.platform.presets import mathworks

    assert [k.name for k in BUILT_IN] == list(CONTROLLER_TYPES)[:5] == ["tcac", "ac", "tpd", "pd", "pid"]
    gains = {c["type"]: {k: v for k, v in c.items() if k not in ("name", "type")} for c in SCENARIO["controller"]}
    gains |= {"tpd": {"LP1": 5e4, "LP2": 5e4, "LD": 1e5, "alpha": 0.6}, "pd": {"KP": 2e5, "KD": 5e4}, "pid": {}}
    q0 = np.array(SCENARIO["task"]["q0"])
    for kind in BUILT_IN:
        assert Path(sys.modules[kind.make.__module__].__file__).parent == TYPES or kind.bounded  # bounded: shared maker
        assert (TYPES / f"{kind.name}.py").is_file()
        assert list(kind.params.model_fields) == list(kind.keys)
        assert kind.defaults == {k: kind.params.model_fields[k].default for k in kind.optional}
        # the colour of every figure comes from the declaration (a name with no style of its own)
        assert controller_style("mine", kind.name)["color"] == kind.style
        ctrl = build_controller_of(kind.name, gains[kind.name])
        ctrl.reset(mathworks(), q0, SCENARIO["task"]["qd"], 5e-4)
        code, params, _ = ctrl.kernel_spec()
        assert code == getattr(control_law, kind.compiled)
        layout = {
            "KIND_BOUNDED": control_law.BOUNDED_LAYOUT,
            "KIND_PID": control_law.PID_LAYOUT,
            "KIND_LINEAR_PD": control_law.PD_LAYOUT,
        }[kind.compiled]
        assert params.shape == (sum(n for _, n in layout),)
        assert isinstance(ctrl, BoundedController) == kind.bounded


def build_controller_of(type_: str, keys: dict):
    from stewart.simulation import ControllerSpec

    return build_controller(ControllerSpec("X", type_, keys))


def test_the_families_are_the_declared_flags():
    assert list(family("bounded")) == list(family("certifiable")) == ["tcac", "ac", "tpd"]
    assert list(family("adaptive")) == list(family("designable")) == ["tcac", "ac"]
    assert "pd" not in family("bounded") and "nope" not in family("bounded") and 5 not in family("bounded")
    from stewart.analysis.advice import scenario_keys
    from stewart.reproduce.sensitivity import SCALED_GAINS

    assert scenario_keys("ac") == {"LP1": "LP", "LD": "LD", "KP1": "KP", "KD": "KD", "epsilon": "epsilon"}
    assert "epsilon" not in scenario_keys("tpd") and scenario_keys("tcac")["LP2"] == "LP2"
    assert SCALED_GAINS["ac"] == ("LP",) and SCALED_GAINS["tcac"] == ("LP1", "LP2") and "pd" not in SCALED_GAINS


def test_each_type_documents_its_own_keys():
    """pd's KP is a gain in N/m, ac's a slope in 1/m: one description each, from its own model."""
    from stewart.report import schema_docs

    text = schema_docs.render()
    pd = text.split('#### `type = "pd"`')[1].split("\n#")[0]
    ac = text.split('#### `type = "ac"`')[1].split("\n#")[0]
    assert "| `KP` | number or 6 numbers | required |  | The proportional gain [N/m, N m/rad]. |" in pd
    assert "| `KP` | number or 6 numbers | `1.0` |  | Slope of Tanh(KP e) [1/m, 1/rad] (KP1 of (17)). |" in ac


def test_a_type_that_follows_no_reference_is_refused_for_a_tracking_scenario(monkeypatch):
    from dataclasses import replace

    setpoint_only = replace(CONTROLLER_TYPES["pd"], name="pd-setpoint", tracking=False)
    monkeypatch.setitem(CONTROLLER_TYPES, "pd-setpoint", setpoint_only)
    data = copy.deepcopy(SCENARIO)
    data["controller"] = [{"name": "P", "type": "pd-setpoint", "KP": 2e5, "KD": 5e4}]
    scenario_from_dict(copy.deepcopy(data))  # a set point: fine
    del data["task"]["qd"]
    data["task"]["reference"] = {"type": "sine", "offset": SCENARIO["task"]["q0"], "amplitude": [0.01] * 6, "omega": [1.0] * 6}
    with pytest.raises(ValidationError) as err:
        scenario_from_dict(data, source="s.toml")
    assert err.value.field == "controller[0].type" and "tracks a reference" in err.value.allowed


# -- a new member of the bounded family in one file ----------------------------------------------------
def _one_file_copy(folder: Path, module: str = "tcac2_law") -> str:
    """control/types/tcac.py renamed (type "tcac2", TCAC2), its relative imports made absolute: the
    whole of the new type. Returns its "module:NAME"."""
    text = (TYPES / "tcac.py").read_text(encoding="utf-8")
    text = text.replace("from ..declaration import", "from stewart.control.declaration import")
    text = re.sub(r"from \.(\w+) import", r"from stewart.control.types.\1 import", text)
    text = text.replace('"tcac"', '"tcac2"').replace("TCAC", "TCAC2")
    (folder / f"{module}.py").write_text(text, encoding="utf-8")
    return f"{module}:TCAC2"


@pytest.fixture
def plugin(tmp_path, monkeypatch):
    """The one-file type importable from tmp_path (sys.path, inherited by spawned workers), and a
    scenario of 0.02 s with the built-in TCAC and the copy ("T2", the same gains)."""
    type_ = _one_file_copy(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("PYTHONPATH", str(tmp_path))
    data = copy.deepcopy(SCENARIO)
    data["task"]["duration"] = 0.02
    data["disturbance"] = []
    tcac = next(c for c in data["controller"] if c["type"] == "tcac")
    data["controller"] = [tcac, {**tcac, "name": "T2", "type": type_}]
    path = tmp_path / "plug.toml"
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    yield path, type_
    registry._FOUND.pop(type_, None)
    sys.modules.pop(type_.split(":")[0], None)


def _rows(path: Path) -> list[dict]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def test_a_one_file_type_runs_like_the_law_it_copies(plugin, tmp_path):
    path, type_ = plugin
    assert lookup(type_).bounded and lookup(type_).designable and type_ in family("certifiable")
    assert lookup(type_) is not CONTROLLER_TYPES["tcac"] and lookup(type_).name == "tcac2"
    res = runner.invoke(app, ["run", str(path), "--out", str(tmp_path / "out"), "--format", "csv"])
    assert res.exit_code == 0, res.output
    tcac, copy_ = _rows(tmp_path / "out" / "TCAC.csv"), _rows(tmp_path / "out" / "T2.csv")
    assert len(copy_) == len(tcac) == 41
    # an independent truth: the built-in law with the same gains gives the same forces
    for key in ("tau_cmd_1", "tau_cmd_6", "phi_hat_1", "e_Z"):
        np.testing.assert_allclose([float(r[key]) for r in copy_], [float(r[key]) for r in tcac], rtol=1e-12, atol=0)


@pytest.mark.slow  # Theorem 1's proofs for two controllers: 10-20 s on a loaded machine
def test_a_one_file_type_is_checked_like_the_law_it_copies(plugin):
    path, type_ = plugin
    res = runner.invoke(app, ["check", str(path), "--samples", "20", "--json"])
    assert res.exit_code == 0, res.output
    report = json.loads(res.output)["controllers"]
    assert report["T2"]["type"] == type_ and report["T2"]["bounds"] == report["TCAC"]["bounds"]


@pytest.mark.slow  # a study: optuna, two trials, the figure (5-20 s on a loaded machine)
def test_a_one_file_type_is_certified_and_designed(plugin, tmp_path, stand_in):  # noqa: F811 (the fixture)
    """certify proves (here: refutes) the copy's envelope; design searches its declared space, with
    test_design's stand-in certificate (a cheap gain-dependent answer) for the trials."""
    path, type_ = plugin
    from stewart.design.space import search_space
    from stewart.simulation import load_scenario

    both = load_scenario(path)
    assert search_space(both, "T2").axes == search_space(both, "TCAC").axes  # its declared design space
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    data["controller"] = data["controller"][1:]  # the copy alone: certify's default is every certifiable law
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    from stewart.certify import envelope

    stand_in_certificate = envelope.certify_scenario
    envelope.certify_scenario = real_certify_scenario  # the real one for `stewart certify`
    try:
        res = runner.invoke(app, ["certify", str(path), "--max-leaves", "4", "--mass-leaves", "2", "--json"])
    finally:
        envelope.certify_scenario = stand_in_certificate
    # paper's wide region: M's structure proves it positive definite, and eps = 500 then fails condition 1
    assert res.exit_code == 3, res.output
    (envelope,) = json.loads(res.output)["envelopes"]
    assert envelope["controller"] == "T2" and envelope["verdict"].startswith("not certified: condition 1")
    stand_in["fraction"] = 6.0  # (39) of these gains is about 1.3e6 N: certified by the stand-in
    res = runner.invoke(
        app,
        [
            "design",
            str(path),
            "--controller",
            "T2",
            "--out",
            str(tmp_path / "designed"),
            "--trials",
            "2",
            "--draws",
            "0",
            "--workers",
            "1",
            "--no-progress",
        ],
    )
    assert res.exit_code == 0 and "2 trials (2 new)" in " ".join(res.output.split()), res.output
    designed = load_scenario(tmp_path / "designed" / "paper-T2-designed.toml")
    assert designed.controller("T2").type == type_
    assert json.loads((tmp_path / "designed" / "design.json").read_text())["type"] == type_


def _two_run_campaign(tmp_path, path):
    """A campaign of two runs of the one-file type T2 (two values of LP1) over the scenario at ``path``."""
    camp = tmp_path / "c.toml"
    camp.write_text(
        f'base = "{path.as_posix()}"\ncontrollers = ["T2"]\nkeep = "none"\n'
        '[[axis]]\npath = "controller.T2.LP1"\nvalues = [4e4, 5e4]\n',
        encoding="utf-8",
    )
    return camp


def test_a_one_file_type_is_swept(plugin, tmp_path):
    path, _ = plugin
    camp = _two_run_campaign(tmp_path, path)
    res = runner.invoke(app, ["sweep", str(camp), "--out", str(tmp_path / "swept"), "--scheduler", "serial", "--no-progress"])
    assert res.exit_code == 0 and "2 runs" in res.output and "2 completed" in res.output, res.output


@pytest.mark.subprocess
@pytest.mark.slow
def test_a_one_file_type_is_swept_by_worker_processes(plugin, tmp_path):
    """Spawned workers find the type again from its "module:NAME" (the parent's sys.path)."""
    path, _ = plugin
    camp = _two_run_campaign(tmp_path, path)
    res = runner.invoke(app, ["sweep", str(camp), "--out", str(tmp_path / "swept"), "--workers", "2", "--no-progress"])
    assert res.exit_code == 0 and "2 completed" in res.output, res.output


@pytest.mark.slow
def test_the_report_judges_a_one_file_type_as_a_member_of_the_bounded_family(plugin, tmp_path):
    """The reproduction's evidence of a scenario folder: the copy is bounded (its (39) margin is
    computed), not adaptive-judged, and listed among the other controllers with its type."""
    from stewart.reproduce.evidence import scenario_evidence
    from stewart.reproduce.runs import variants
    from stewart.simulation import simulate

    path, type_ = plugin
    folder = tmp_path / "sc"
    folder.mkdir()
    for name in ("paper", "paper-literal"):
        text = (ROOT / "scenarios" / f"{name}.toml").read_text()
        text = re.sub(r"duration = [0-9.]+", "duration = 0.02", text)
        text = re.sub(r"start = [0-9.]+\nstop = [0-9.]+", "start = 0.01\nstop = 0.011", text)
        (folder / f"{name}.toml").write_text(
            text + (path.read_text().split("[[controller]]")[-1].join(["[[controller]]", ""])), encoding="utf-8"
        )
    plan = {v.key: v for v in variants(folder, engines=())}
    calm, kicked = plan["paper"].scenario, plan["paper-impulse"].scenario
    runs = {key: {c.name: simulate(sc, c.name) for c in sc.controllers} for key, sc in (("calm", calm), ("kicked", kicked))}
    d = kicked.disturbances[0]
    ev = scenario_evidence(
        calm,
        (d.start, d.stop),
        *({k: r.table for k, r in runs[x].items()} for x in ("calm", "kicked")),
        *({k: r.status for k, r in runs[x].items()} for x in ("calm", "kicked")),
        theorem_samples=20,
    )
    assert ev["other_controllers"] == {"T2": type_}
    assert ev["bounds"]["T2"]["applicable"] is True
    assert ev["bounds"]["T2"] == ev["bounds"]["TCAC"]  # the same law, the same (39) margin
    assert isinstance(ev["runs"]["T2"]["final_phi_hat"], list)  # adaptive: its estimates are reported


# -- hostile type strings ------------------------------------------------------------------------------
def _write(folder: Path, name: str, text: str) -> None:
    (folder / f"{name}.py").write_text(text, encoding="utf-8")


HOSTILE = [
    ("nope", ["one of tcac, ac, tpd, pd, pid", "package.module:NAME", "stewart.controllers"]),
    ("TCAC", ["one of tcac", "package.module:NAME"]),
    ("no_such_module_h1:X", ["'no_such_module_h1' is not found on the Python path"]),
    ("json:nothing", ["a name defined in module 'json': it has no 'nothing'"]),
    ("json:dumps", ["a stewart.control.ControllerType", "found function"]),
    ("os.path:sep", ["found str"]),
    ("raises_h1:T", ["loading module 'raises_h1' raised RuntimeError: broken at import"]),
    ("needs_dep_h1:T", ["raised ModuleNotFoundError: No module named 'missing_dep_h1'"]),
    ("exits_h1:T", ["raised SystemExit: 3"]),
    (":X", ["'package.module:NAME'"]),
    ("mod:", ["'package.module:NAME'"]),
    ("a:b:c", ["'package.module:NAME'"]),
    ("../up:X", ["'package.module:NAME'"]),
    ("a b:X", ["'package.module:NAME'"]),
    ("x" * 300 + ":X", ["at most 200 characters"]),
    ("stewart.control.types.tcac:TCACParams", ["found ModelMetaclass"]),
    ("", ["one of tcac", "stewart.controllers"]),
    ("makes_h1:T", ["a type whose make builds the controller", "raised ZeroDivisionError: division by zero"]),
    # declared bounded and certifiable, but the law it runs is not (17): never certified for it
    ("lies_h1:T", ["a type declared bounded builds a stewart.control.BoundedController", "its make built LinearPD"]),
    ("sub_h1:T", ["a type declared bounded builds a stewart.control.BoundedController", "its make built Renamed"]),
]


@pytest.mark.parametrize("type_, needles", HOSTILE, ids=[f"{i}" for i in range(len(HOSTILE))])
def test_a_hostile_type_exits_2_with_one_line_and_writes_nothing(tmp_path, monkeypatch, type_, needles):
    _write(tmp_path, "raises_h1", "raise RuntimeError('broken at import')\n")
    _write(tmp_path, "needs_dep_h1", "import missing_dep_h1\n")
    _write(tmp_path, "exits_h1", "raise SystemExit(3)\n")
    _write(
        tmp_path,
        "makes_h1",
        "from stewart.control import ControllerType\n"
        "T = ControllerType('t', (), (), {}, lambda name, p: 1 / 0, 'a make that raises')\n",
    )
    _write(
        tmp_path,
        "lies_h1",
        "from stewart.control import ControllerType, registry\n"
        "make = lambda name, p: registry.build(name, 'pd', {'KP': 2e5, 'KD': 5e4})\n"
        "T = ControllerType('t', (), (), {}, make, 'a PD declared bounded', bounded=True, certifiable=True)\n",
    )
    _write(
        tmp_path,
        "sub_h1",
        "from malformed import SCENARIO\n"
        "from stewart.control import BoundedController, ControllerType, registry\n"
        "class Renamed(BoundedController):\n"
        "    pass\n"
        "def make(name, p):\n"
        "    gains = {k: v for k, v in SCENARIO['controller'][0].items() if k not in ('name', 'type')}\n"
        "    c = registry.build(name, 'tcac', gains)\n"
        "    c.__class__ = Renamed\n"
        "    return c\n"
        "T = ControllerType('t', (), (), {}, make, 'a subclass of the law', bounded=True, certifiable=True)\n",
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    data = copy.deepcopy(SCENARIO)
    data["controller"] = [{"name": "C", "type": type_}]
    path = tmp_path / "s.toml"
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    before = sorted(p.name for p in tmp_path.iterdir())
    res = runner.invoke(app, ["run", str(path), "--out", str(tmp_path / "out")])
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert res.exit_code == 2 and len(lines) == 1 and lines[0].startswith("error:"), res.output
    assert "controller[0].type" in lines[0] and "Traceback" not in res.output
    for needle in needles:
        assert needle in " ".join(res.output.split()), res.output
    assert sorted(p.name for p in tmp_path.iterdir() if p.name != "__pycache__") == before
    registry._FOUND.pop(type_, None)
    for name in ("raises_h1", "needs_dep_h1", "exits_h1", "makes_h1", "lies_h1", "sub_h1"):
        sys.modules.pop(name, None)
