"""The structure that keeps the command line's start-up cheap (issue 14), checked without timing:
what a fresh interpreter has imported after ``import stewart``, ``import stewart.cli`` and each
command's ``--help``, that the lazy public names are the objects of their home modules, and that
a plain ``stewart run`` (no ``--figure``) neither loads matplotlib nor writes a figure.

The times themselves are benchmarks/bench_startup.py's business.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: Libraries that cost a large part of a second (or more) to import, none needed to start.
HEAVY = ("numba", "scipy", "matplotlib", "mujoco", "dask", "distributed", "plotly", "optuna", "flint",
         "pydantic", "control", "pyarrow", "sqlalchemy")
#: What parsing a command's parameters may load: typer (0.2x) coerces each value through pydantic.
PARSING = ["pydantic"]


def loaded_after_each(steps: list[str]) -> list[list[str]]:
    """The HEAVY top-level packages in ``sys.modules`` after each of ``steps``, run one after the
    other in one fresh interpreter."""
    report = f"print('heavy:', json.dumps(sorted({{m.partition('.')[0] for m in sys.modules}} & set({HEAVY!r}))))"
    probe = "import sys\nimport json\n" + "".join(f"{code}\n{report}\n" for code in steps)
    proc = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    loaded = [json.loads(line.removeprefix("heavy:")) for line in proc.stdout.splitlines() if line.startswith("heavy:")]
    assert len(loaded) == len(steps), proc.stdout
    return loaded


def loaded_after(code: str) -> list[str]:
    """The HEAVY top-level packages in ``sys.modules`` after a fresh interpreter runs ``code``."""
    return loaded_after_each([code])[0]


#: Steps that must load nothing heavy, each cumulative on the ones before it.
LIGHT_STEPS = ["import stewart", "import stewart.cli", "from stewart import __version__, errors",
               "from stewart.cli import main\nimport sys\nsys.argv = ['stewart', '--help']\n"
               "try:\n    main()\nexcept SystemExit as stop:\n    assert not stop.code"]


@pytest.mark.subprocess
def test_importing_the_package_and_the_cli_loads_nothing_heavy():
    """The steps in one interpreter, the heavy packages listed after each. An interpreter per step
    would find no more: what is loaded only grows, and a module that an earlier step imported ran
    there the code it would run in a fresh interpreter, so a step that loads a heavy package shows
    it at that step (or an earlier one), and three interpreter start-ups are saved."""
    loaded = loaded_after_each(LIGHT_STEPS)
    assert dict(zip(LIGHT_STEPS, loaded, strict=True)) == dict.fromkeys(LIGHT_STEPS, [])


@pytest.mark.subprocess
def test_every_commands_help_loads_nothing_heavy():
    code = """
import click
import typer
from stewart.cli import app
group = typer.main.get_command(app)
def helps(cmd, path):
    yield path
    for name, sub in getattr(cmd, "commands", {}).items():
        yield from helps(sub, path + [name])
for path in helps(group, []):
    try:
        group.main(path + ["--help"], prog_name="stewart", standalone_mode=False)
    except SystemExit as stop:
        assert not stop.code, (path, stop.code)
"""
    assert loaded_after(code) in ([], PARSING)


@pytest.mark.subprocess
def test_a_bad_argument_is_refused_before_anything_heavy_loads(tmp_path):
    code = f"""
from stewart.cli import app
try:
    app(["run", {str(tmp_path / "missing.toml")!r}, "--out", {str(tmp_path / "out")!r}])
except SystemExit as stop:
    assert stop.code == 2, stop.code
"""
    assert loaded_after(code) in ([], PARSING)
    assert not (tmp_path / "out").exists()


def test_every_public_name_resolves_to_its_home_modules_object():
    import stewart
    from stewart import analysis, dynamics, kinematics, simulation
    from stewart.analysis import linearize as linearize_module
    from stewart.platform import bodies as platform
    from stewart.platform import presets
    home = {**dict.fromkeys(("Platform", "RigidBody", "LegBody"), platform),
            **dict.fromkeys(("load_scenario", "simulate", "SimResult"), simulation),
            **dict.fromkeys(("linearize", "Linearization"), linearize_module)}
    for name in stewart.__all__:
        value = getattr(stewart, name)
        module = home.get(name) or next((m for m in (kinematics, dynamics) if hasattr(m, name)), None)
        if name == "presets":
            assert value is presets
        elif name.endswith("Error"):
            from stewart import errors
            assert value is getattr(errors, name)
        else:
            assert module is not None and value is getattr(module, name), name
    assert set(stewart.__all__) <= set(dir(stewart))
    assert analysis.run_metrics.__module__ == "stewart.analysis.metrics"
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        stewart.no_such_name  # noqa: B018


def test_star_import_gives_every_public_name():
    """In this process: a star import resolves each lazy name whether or not it was loaded before."""
    import stewart
    namespace: dict = {}
    exec("from stewart import *", namespace)
    assert [n for n in stewart.__all__ if n not in namespace] == []
    assert all(namespace[n] is getattr(stewart, n) for n in stewart.__all__)


@pytest.mark.subprocess
def test_run_without_figure_writes_no_png_and_never_loads_matplotlib(tmp_path):
    out = tmp_path / "run"
    code = f"""
from stewart.cli import app
try:
    app(["run", "scenarios/paper.toml", "--controller", "TCAC", "--set", "task.duration=2.05",
         "--out", {str(out)!r}])  # the default: no figure (--figure draws one)
except SystemExit as stop:
    assert not stop.code, stop.code
"""
    loaded = loaded_after(code)
    assert "matplotlib" not in loaded, loaded
    assert "numba" in loaded  # it did simulate
    files = sorted(p.name for p in out.iterdir())
    assert files == [".stewart-output", "TCAC.csv", "summary.json"], files
    assert not list(out.rglob("*.png"))


@pytest.mark.subprocess
def test_reading_and_checking_a_scenario_loads_no_numba(tmp_path):
    # the kind codes and layouts live beside the kernels (numba's cache sees only the kernel's
    # file), so the control modules must import them where a law is packed or run, not at load
    bad = tmp_path / "bad.toml"
    bad.write_text((ROOT / "scenarios" / "paper.toml").read_text().replace("LP1 = ", "LPX1 = "))
    code = f"""
from stewart.errors import ValidationError
from stewart.report.overrides import load_with_overrides
from stewart.simulation import build_controller, load_scenario
sc = load_scenario("scenarios/paper.toml")
assert [build_controller(c) for c in sc.controllers]
try:
    load_with_overrides({str(bad)!r}, ())
except ValidationError as err:
    assert "LPX1" in str(err), err
else:
    raise AssertionError("the misspelt gain was accepted")
"""
    assert "numba" not in loaded_after(code)


@pytest.mark.subprocess
def test_a_scenario_without_a_table_reference_loads_no_spline():
    # scipy.interpolate costs about 0.7 s to import: every `stewart run` paid it for the table
    # reference's spline, which a scenario without a table never builds
    code = ("import sys\nfrom stewart.simulation import load_scenario\nload_scenario('scenarios/paper.toml')\n"
            "print('heavy:[' + ('\"interpolate\"' if 'scipy.interpolate' in sys.modules else '') + ']')")
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert proc.stdout.strip().endswith("heavy:[]"), proc.stdout
