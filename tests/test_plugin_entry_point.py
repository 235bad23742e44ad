"""The docs' one-file plug-in (docs/control.md, "Adding a controller in one file"), installed as a
package with an entry point of the group ``stewart.controllers`` into a temporary environment, is
the scenario type ``"smc"`` for ``stewart run`` and ``stewart sweep`` there (and only there).

The environment is a ``venv --system-site-packages`` made by this interpreter, given this
interpreter's site folder (so it imports the checkout's stewart and its dependencies) by a ``.pth``
file; the package is installed into it with pip, without build isolation, or else with uv (from its
cache, then online), as tests/test_packaging.py builds the wheel."""

from __future__ import annotations

import os
import site
import subprocess
import sys
from pathlib import Path

import pytest
import tomli_w
from malformed import SCENARIO
from test_packaging import _run, _uv

pytestmark = [pytest.mark.slow, pytest.mark.subprocess]

ROOT = Path(__file__).resolve().parents[1]

PYPROJECT = """\
[build-system]
requires = ["setuptools>=61"]
build-backend = "setuptools.build_meta"

[project]
name = "smc-law"
version = "0.1"

[project.entry-points."stewart.controllers"]
smc = "smc_law:SMC"

[tool.setuptools]
py-modules = ["smc_law"]
"""


def _docs_block() -> str:
    doc = (ROOT / "docs" / "control.md").read_text(encoding="utf-8")
    section = doc[doc.index("## Adding a controller in one file") :]
    start = section.index("```python\n") + len("```python\n")
    block = section[start : section.index("\n```", start)]
    assert block.startswith("# smc_law.py\n")
    return block


def _install(package: Path, python: Path, work: Path) -> None:
    attempts = [
        [
            sys.executable,
            "-m",
            "pip",
            "--python",
            python,
            "install",
            "--no-deps",
            "--no-build-isolation",
            "--no-index",
            "-q",
            package,
        ]
    ]
    uv = _uv()
    if uv:  # setuptools before 70.1 builds a wheel only with the `wheel` package, which may be missing
        # uv's build environment: from its cache (it has the build backend once `make install` ran), then online
        attempts += [
            [uv, "pip", "install", "--python", python, "--no-deps", *offline, package] for offline in (["--offline"], [])
        ]
    errors = []
    for cmd in attempts:
        res = _run(cmd, work, timeout=300)
        if res.returncode == 0:
            return
        errors.append(f"{' '.join(map(str, cmd))}: exit {res.returncode}\n{res.stderr[-1500:]}")
    pytest.fail("the plug-in package could not be installed:\n" + "\n".join(errors))


@pytest.fixture(scope="module")
def environment(tmp_path_factory) -> dict:
    work = tmp_path_factory.mktemp("entry_point")
    package = work / "smc-law"
    package.mkdir()
    (package / "pyproject.toml").write_text(PYPROJECT, encoding="utf-8")
    (package / "smc_law.py").write_text(_docs_block(), encoding="utf-8")
    venv = work / "venv"
    res = _run([sys.executable, "-m", "venv", "--system-site-packages", "--without-pip", venv], work)
    assert res.returncode == 0, res.stderr
    python = venv / "bin" / "python"
    purelib = Path(_run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], work).stdout.strip())
    # this interpreter's site folders, processed as site folders (their .pth files: the editable stewart)
    lines = [f"import site; site.addsitedir({p!r})" for p in site.getsitepackages()]
    (purelib / "_stewart_checkout.pth").write_text("\n".join(lines) + "\n", encoding="utf-8")
    _install(package, python, work)
    cwd = work / "elsewhere"  # not the package's folder: the type must come from the installed metadata
    cwd.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "PYTHONSAFEPATH")}
    data = {
        **SCENARIO,
        "name": "smc",
        "task": {**SCENARIO["task"], "duration": 0.02},
        "disturbance": [],
        "controller": [{"name": "SMC", "type": "smc", "K": 3e4}],
    }
    (cwd / "s.toml").write_text(tomli_w.dumps(data), encoding="utf-8")
    (cwd / "c.toml").write_text(
        'base = "s.toml"\nkeep = "none"\n[[axis]]\npath = "controller.SMC.lam"\nvalues = [3.0, 5.0]\n', encoding="utf-8"
    )
    return {"python": python, "cwd": cwd, "env": env}


def _stewart(env: dict, *args) -> subprocess.CompletedProcess:
    return _run([env["python"], "-m", "stewart", *args], env["cwd"], env["env"], timeout=600)


def test_the_installed_entry_point_is_a_type_for_stewart_run(environment):
    res = _stewart(environment, "run", "s.toml", "--out", "out", "--format", "csv")
    assert res.returncode == 0, res.stdout + res.stderr
    assert (environment["cwd"] / "out" / "SMC.csv").is_file()
    summary = (environment["cwd"] / "out" / "summary.json").read_text(encoding="utf-8")
    assert '"type": "smc"' in summary
    # this interpreter, without the package, refuses the same file in one line naming the entry-point group
    res = _run([sys.executable, "-m", "stewart", "run", "s.toml", "--out", "refused"], environment["cwd"], environment["env"])
    assert res.returncode == 2 and "controller[0].type = 'smc'" in res.stderr + res.stdout
    assert "stewart.controllers" in res.stderr + res.stdout and not (environment["cwd"] / "refused").exists()


def test_the_installed_entry_point_is_a_type_for_stewart_sweep_and_its_workers(environment):
    res = _stewart(environment, "sweep", "c.toml", "--out", "swept", "--workers", "2", "--no-progress")
    assert res.returncode == 0, res.stdout + res.stderr
    assert "2 runs" in res.stdout and "2 completed" in res.stdout, res.stdout
