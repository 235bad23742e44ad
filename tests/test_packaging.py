"""The wheel, installed outside the checkout, carries the shipped scenarios and campaigns and finds them:
`stewart run paper` and `stewart reproduce` work from a folder that has none of the checkout's files.

The wheel is built from a copy of the package's sources (the checkout is left untouched: setuptools
writes build/ and *.egg-info beside what it builds), installed with ``--target`` into a temporary
site folder, and run with that folder first on PYTHONPATH and a fresh temporary folder as the
current one, so that neither the checkout's editable install nor its root ``scenarios/`` link can
serve the files. Each test checks that the stewart it ran is the installed one.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.slow, pytest.mark.e2e, pytest.mark.subprocess]

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "stewart"
#: What setuptools needs besides the sources (pyproject names the readme and the licence).
PROJECT_FILES = ("pyproject.toml", "README.md", "LICENSE")
#: The reproduction's scenarios, shortened to this horizon [s] for the reproduce test.
SHORT = 0.1


def _uv() -> str | None:
    venv_uv = Path(sys.executable).parent / "uv"
    return str(venv_uv) if venv_uv.is_file() else shutil.which("uv")


def _run(cmd: list, cwd: Path, env: dict | None = None, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, check=False, capture_output=True, text=True,
                          timeout=timeout)


def _build_wheel(work: Path) -> Path:
    """Build the wheel of a copy of the sources: uv (offline first: its cache has the build backend
    once `make install` ran; then online), else pip. Neither is given the checkout itself."""
    tree = work / "tree"
    tree.mkdir()
    for name in PROJECT_FILES:
        shutil.copy2(ROOT / name, tree / name)
    shutil.copytree(PACKAGE, tree / "src" / "stewart", symlinks=False,
                    ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc", "*.pyc"))
    dist = work / "dist"
    uv = _uv()
    attempts = ([[uv, "build", "--wheel", "--offline", "-o", dist, tree], [uv, "build", "--wheel", "-o", dist, tree]]
                if uv else [])
    attempts.append([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", dist, tree])
    errors = []
    for cmd in attempts:
        res = _run(cmd, work)
        wheels = sorted(dist.glob("stewart-*.whl"))
        if res.returncode == 0 and len(wheels) == 1:
            return wheels[0]
        errors.append(f"{' '.join(map(str, cmd))}: exit {res.returncode}\n{res.stderr[-2000:]}")
    pytest.fail("no wheel could be built:\n" + "\n".join(errors))


def _install(wheel: Path, site: Path, work: Path) -> None:
    uv = _uv()
    cmd = ([uv, "pip", "install", "--python", sys.executable, "--no-deps", "--offline", "--target", site, wheel]
           if uv else [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", site, wheel])
    res = _run(cmd, work)
    assert res.returncode == 0, res.stderr


def _share_compiled_kernels(site: Path) -> None:
    """Give the installed copy the checkout's numba cache (the same sources byte for byte), to spare
    the half a minute to minutes of a cold compile. numba takes a cached kernel only if its source
    file's mtime and size match those recorded, so each identical source gets the checkout's mtime;
    a stale or missing cache entry is compiled afresh, as it would be anyway."""
    installed = site / "stewart"
    for cached in PACKAGE.rglob("*.nb[ic]"):
        target = installed / cached.relative_to(PACKAGE)
        if target.parent.parent.is_dir():
            target.parent.mkdir(exist_ok=True)
            shutil.copy2(cached, target)
    for py in installed.rglob("*.py"):
        mine = PACKAGE / py.relative_to(installed)
        if mine.is_file() and mine.read_bytes() == py.read_bytes():
            info = mine.stat()
            os.utime(py, ns=(info.st_atime_ns, info.st_mtime_ns))


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> dict:
    """The installed site folder, a fresh working folder, and the environment that runs them."""
    work = tmp_path_factory.mktemp("packaging")
    wheel = _build_wheel(work)
    site = work / "site"
    _install(wheel, site, work)
    _share_compiled_kernels(site)
    cwd = work / "elsewhere"
    cwd.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "PYTHONSAFEPATH")}
    env["PYTHONPATH"] = str(site)
    exe = site / "bin" / "stewart"
    return {"site": site, "cwd": cwd, "env": env, "wheel": wheel,
            "stewart": [exe] if exe.is_file() else [sys.executable, "-m", "stewart"]}


def _python(inst: dict, code: str) -> str:
    res = _run([sys.executable, "-c", code], inst["cwd"], inst["env"])
    assert res.returncode == 0, res.stderr
    return res.stdout


def _stewart(inst: dict, *args, timeout: float = 600) -> subprocess.CompletedProcess:
    return _run([*inst["stewart"], *args], inst["cwd"], inst["env"], timeout)


def test_the_installed_package_is_the_one_imported_and_holds_every_shipped_file(installed):
    site = installed["site"].resolve()
    lines = _python(installed, "import stewart, stewart._internal.shipped as s\n"
                               "print(stewart.__file__)\n"
                               "print(s.shipped_dir('scenario'))\n"
                               "print(s.shipped_dir('campaign'))\n").splitlines()
    assert all(Path(line).resolve().is_relative_to(site) for line in lines), (lines, site)  # not the checkout's
    for folder in ("scenarios", "campaigns"):
        # every file, those of subfolders too (the platform files beside the scenarios), by its relative path
        mine = sorted(str(p.relative_to(PACKAGE / folder)) for p in (PACKAGE / folder).rglob("*") if p.is_file())
        theirs = sorted(str(p.relative_to(site / "stewart" / folder)) for p in (site / "stewart" / folder).rglob("*")
                        if p.is_file())
        assert theirs == mine and mine, folder
        for name in mine:
            assert (site / "stewart" / folder / name).read_bytes() == (PACKAGE / folder / name).read_bytes()
    assert "certified.design.json" in {p.name for p in (site / "stewart" / "scenarios").iterdir()}
    # the C core the loop builds at first use, and the export's sources
    for name in ("_c/stewart_law.c", "_c/stewart_reference.c", "_c/stewart_law.h",
                 "deploy/c/stewart_controller.c", "deploy/c/stewart_controller.h",
                 "deploy/c/stewart_replay.c", "deploy/c/Makefile", "cueing/logs/car-lap.csv",
                 "cueing/logs/aircraft-takeoff.csv"):
        assert (site / "stewart" / name).read_bytes() == (PACKAGE / name).read_bytes(), name


def test_stewart_list_and_the_loaders_find_the_installed_files(installed):
    site = str(installed["site"].resolve())
    res = _stewart(installed, "list", "--paths")
    assert res.returncode == 0, res.stderr
    for name in ("paper", "paper-literal", "certified", "demo", "demo-literal", "gains", "payload"):
        assert re.search(rf"^\s+{re.escape(name)}\s+\S", res.stdout, re.MULTILINE), (name, res.stdout)
    assert site in res.stdout and str(ROOT) not in res.stdout
    # the default folder of the reproduction, with the optional scenarios and the design record
    out = _python(installed, "from stewart.reproduce.runs import SCENARIO_DIR, variants, read_provenance\n"
                             "from stewart.campaign import load_campaign\n"
                             "print(SCENARIO_DIR)\n"
                             "print(' '.join(v.key for v in variants()))\n"
                             "print(read_provenance() is not None)\n"
                             "print(load_campaign('payload').base_path)\n").splitlines()
    assert out[0].startswith(site) and out[3].startswith(site), out
    assert {"paper", "paper-literal", "certified", "demo", "demo-literal", "paper-mujoco"} <= set(out[1].split())
    assert out[2] == "True"


def test_stewart_run_paper_from_an_unrelated_folder(installed):
    res = _stewart(installed, "run", "paper", "--controller", "TCAC", "--out", "X", "--figure")
    assert res.returncode == 0, res.stdout + res.stderr
    out = installed["cwd"] / "X"
    assert (out / "TCAC.csv").is_file() and (out / "summary.json").is_file() and (out / "runs.png").is_file()
    import json
    source = json.loads((out / "summary.json").read_text())["source"]
    assert Path(source).resolve() == (installed["site"] / "stewart" / "scenarios" / "paper.toml").resolve()


def test_stewart_reproduce_from_an_unrelated_folder_reads_the_shipped_folder(installed):
    """`stewart reproduce` with its default folder, the installed package's. The full reproduction
    takes minutes (2.5 min on two cores here; tests/test_reproduce.py runs it in-process): the
    installed copy's `paper` and `paper-literal` are shortened to SHORT s, and its optional scenarios
    removed, so that the command's whole path, the default folder included, runs in under a minute."""
    folder = installed["site"] / "stewart" / "scenarios"
    try:
        for name in ("certified.toml", "certified.design.json", "demo.toml", "demo-literal.toml"):
            (folder / name).unlink()
        for name in ("paper", "paper-literal"):
            text = (folder / f"{name}.toml").read_text()
            text = re.sub(r"duration = [0-9.]+", f"duration = {SHORT}", text)
            text = re.sub(r"start = [0-9.]+\nstop = [0-9.]+", f"start = {SHORT / 2}\nstop = {SHORT / 2 + 0.01}", text)
            (folder / f"{name}.toml").write_text(text)
        res = _stewart(installed, "reproduce", "--no-mujoco", "--out", "R")
    finally:  # the installed copy as built, for any test after this one
        shutil.rmtree(folder)
        shutil.copytree(PACKAGE / "scenarios", folder)
    assert res.returncode == 0, res.stdout + res.stderr
    out = installed["cwd"] / "R"
    for name in ("report.md", "report.html", "report.json", "fig2_errors.png"):
        assert (out / name).is_file(), name
    assert (out / "runs" / "paper" / "TCAC.csv").is_file() and (out / "runs" / "paper-literal" / "AC.csv").is_file()
    assert not (out / "runs" / "certified").exists()  # the shortened installed folder was the one read
