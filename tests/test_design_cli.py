"""`stewart design` on the command line: bad input (exit 2, the option named, nothing written) and
resuming a study after SIGKILL of the whole command."""

from __future__ import annotations

import contextlib
import os
import re
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
from test_design import short_scenario_file
from typer.testing import CliRunner

from stewart.cli import app

runner = CliRunner()


def _listing(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else b"<dir>") for p in folder.rglob("*")}


@pytest.mark.parametrize("args, option", [
    (["--storage", "not a url"], "--storage"),
    (["--storage", "sqlite://"], "--storage"),
    (["--trials", "0"], "--trials"),
    (["--controller", "nope"], "--controller"),
    (["--controller", "PD"], "--controller"),
    (["--workers", "0"], "--workers"),
    (["--draws", "-1"], "--draws"),
    (["--dask", "somewhere"], "--dask"),
    (["--dask", "local:1", "--workers", "2"], "--workers"),
    (["--study-name", "../up"], "--study-name"),
    (["--storage", "FOREIGN"], "--storage"),
    (["--box", "0,0,0,0,0,0", "1,1,1,1,1,1"], "--box"),  # q0 (1.2 m high) is not inside
    (["--box", "0,0,0", "1,1,1"], "--box LOWER"),
    (["--set", "controller.XX.LP=1"], "--set controller.XX.LP"),
    (["--set", "task.duration"], "--set"),
    (["--set", "task.nope=1"], "task.nope"),
    (["--set", "task.duration=-1"], "task.duration"),
])
def test_bad_input_exits_2_names_the_option_and_writes_nothing(tmp_path, args, option):
    path = short_scenario_file(tmp_path, duration=0.5,
                               extra_controllers=[{"name": "PD", "type": "pd", "KP": 1e5, "KD": 1e4}])
    (tmp_path / "notes.db").write_text("not a database\n")
    args = [str(tmp_path / "notes.db") if a == "FOREIGN" else a for a in args]
    args = ["sqlite:///" + a if a.endswith("notes.db") else a for a in args]
    base = {"--controller": "TCAC", "--out": str(tmp_path / "out"), "--trials": "2"}
    extra = args[:3] if args[0] == "--box" else []
    if not extra:
        base.update(zip(args[::2], args[1::2]))
    before = _listing(tmp_path)
    res = runner.invoke(app, ["design", str(path), *[x for kv in base.items() for x in kv], *extra, "--no-progress"])
    assert res.exit_code == 2, res.output
    line = " ".join(res.output.split())
    assert line.startswith("error:") and option in line and "Traceback" not in res.output
    assert _listing(tmp_path) == before  # no database, no output folder, the foreign file untouched


def test_missing_controller_option_is_a_usage_error(tmp_path):
    path = short_scenario_file(tmp_path, duration=0.5)
    res = runner.invoke(app, ["design", str(path), "--out", str(tmp_path / "out")])
    assert res.exit_code == 2 and "--controller" in res.output
    assert not (tmp_path / "out").exists() and not (tmp_path / "out.optuna.db").exists()


def _complete(db: Path) -> int:
    try:
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=30) as con:
            return con.execute("SELECT COUNT(*) FROM trials WHERE state = 'COMPLETE'").fetchone()[0]
    except sqlite3.Error:  # not created yet
        return 0


def _group_alive(pgid: int) -> list[int]:
    pids = []
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                stat = (p / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(stat[2]) == pgid and stat[0] != "Z":
                pids.append(int(p.name))
    return pids


@pytest.mark.slow
@pytest.mark.subprocess
@pytest.mark.e2e
def test_sigkill_of_the_whole_command_and_a_rerun_resume_the_study(tmp_path):
    """SIGKILL of the command alone: its workers die with it. SIGKILL of the whole group (the command run
    with one worker, in its own process): the same study resumes, counting the finished trials, and ends with
    exactly --trials of them."""
    path = short_scenario_file(tmp_path, duration=0.5, move=0.02)  # a small region: three processes prove it
    total = 5
    cmd = [sys.executable, "-m", "stewart", "design", str(path), "--controller", "AC", "--out", str(tmp_path / "out"),
           "--trials", str(total), "--draws", "0", "--workers", "2", "--no-progress"]
    db = tmp_path / "out.optuna.db"

    def start_and_kill(k: int, group: bool) -> int:
        # the whole group's kill needs no pool to prove the resume: one process (no workers to spawn)
        command = [*cmd[:-2], "1", cmd[-1]] if group else cmd
        proc = subprocess.Popen(command, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        deadline = time.monotonic() + 240
        try:
            while _complete(db) < k:
                assert proc.poll() is None, proc.communicate()
                assert time.monotonic() < deadline, "no trials finished in time"
                time.sleep(0.05)
            if group:
                os.killpg(proc.pid, signal.SIGKILL)
            else:
                proc.kill()  # the command only: its workers must follow it
            proc.wait()
            end = time.monotonic() + 10
            while _group_alive(proc.pid) and time.monotonic() < end:
                time.sleep(0.05)
            assert not _group_alive(proc.pid), "processes outlived the killed command"
        finally:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
        return _complete(db)

    first = start_and_kill(1, group=False)
    second = start_and_kill(first + 1, group=True)  # resumed from `first`, killed again
    assert 1 <= first < second < total  # each stopped part-way
    assert not (tmp_path / "out").exists()  # the output folder is written at the end only

    # The same storage and study, finished serially in this process: the resume reads the database,
    # no process behaviour is left to test, and a third command would cost its start-up again.
    serial = [*cmd[3:-2], "1", "--no-progress"]
    res = runner.invoke(app, serial)
    assert res.exit_code in (0, 3), res.output
    m = re.search(r"(\d+) trials \((\d+) new\)", " ".join(res.output.split()))
    assert m, res.output
    assert (int(m.group(1)), int(m.group(2))) == (total, total - second)
    assert _complete(db) == total
    rows = (tmp_path / "out" / "trials.csv").read_text().splitlines()[1:]
    assert sum(",COMPLETE," in r for r in rows) == total  # the killed runs' RUNNING trials are listed, not counted


@pytest.mark.slow
def test_dask_local_cluster_runs_the_trials_on_the_shared_storage(tmp_path):
    path = short_scenario_file(tmp_path, duration=0.5, move=0.02)
    res = runner.invoke(app, ["design", str(path), "--controller", "AC", "--out", str(tmp_path / "out"),
                              "--trials", "3", "--draws", "0", "--dask", "local:1", "--no-progress"])
    assert res.exit_code in (0, 3), res.output
    assert "3 trials (3 new)" in " ".join(res.output.split())
    assert _complete(tmp_path / "out.optuna.db") == 3
