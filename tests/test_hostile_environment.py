"""The `stewart` command under a hostile environment: odd variables, a deleted current folder,
closed or full standard streams, a pipe that closes at once.

Each case runs ``python -m stewart`` on a cheap command (``list``, ``--version``, a bad-input exit,
or a run that the environment check refuses before any work). Wanted: the command works, or it
exits with one clear ``error:`` line (exit 2 for bad input from the environment); never a
traceback, a hang or a silently lost message.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.subprocess

ROOT = Path(__file__).resolve().parents[1]
TIMEOUT = 120  # [s] a hang fails the test instead of the suite


def _stewart(args, cwd, env=None, unset=(), **streams) -> subprocess.CompletedProcess:
    environ = {**os.environ, **(env or {})}
    for name in unset:
        environ.pop(name, None)
    streams.setdefault("stdout", subprocess.PIPE)
    streams.setdefault("stderr", subprocess.PIPE)
    return subprocess.run([sys.executable, "-m", "stewart", *args], cwd=cwd, env=environ, timeout=TIMEOUT, **streams)


def _text(data) -> str:
    return data.decode("utf-8", "replace") if isinstance(data, bytes) else (data or "")


def _one_error_line(proc, *needles: str) -> str:
    err = _text(proc.stderr)
    assert "Traceback" not in err and "Traceback" not in _text(proc.stdout), err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:"), err
    assert all(n in lines[0] for n in needles), lines[0]
    return lines[0]


def _missing_scenario(tmp_path, **kw):
    """A bad-input exit: a scenario that is not there."""
    return _stewart(["run", "nothere.toml", "--out", "o"], tmp_path, **kw)


#: (id, variables set, variables unset, whether `stewart list` is tried too: where its own output could suffer).
ENVIRONMENTS = [
    ("no-HOME", {}, ("HOME",), True),
    ("LANG=C", {"LANG": "C", "LC_ALL": "C"}, (), True),
    ("COLUMNS=0", {"COLUMNS": "0"}, (), True),
    ("COLUMNS=-5", {"COLUMNS": "-5"}, (), False),
    ("COLUMNS=100000", {"COLUMNS": "100000"}, (), False),
    ("TERM=dumb", {"TERM": "dumb"}, (), False),
    ("no-TMPDIR", {}, ("TMPDIR",), False),
    ("TMPDIR-missing", {"TMPDIR": "/nonexistent/tmp"}, (), False),
    ("OMP_NUM_THREADS=abc", {"OMP_NUM_THREADS": "abc"}, (), False),
]


@pytest.mark.parametrize("env, unset, also_list", [e[1:] for e in ENVIRONMENTS], ids=[e[0] for e in ENVIRONMENTS])
def test_a_bad_input_exit_still_prints_its_one_line_and_list_still_lists(tmp_path, env, unset, also_list):
    proc = _missing_scenario(tmp_path, env=env, unset=unset)
    assert proc.returncode == 2
    line = _one_error_line(proc, "nothere.toml")
    assert "\x1b[" not in line  # no colour codes: stderr is not a terminal here
    if also_list:
        listed = _stewart(["list"], tmp_path, env=env, unset=unset)
        assert listed.returncode == 0 and b"paper" in listed.stdout and not listed.stderr.strip(), listed.stderr
    assert list(tmp_path.iterdir()) == []  # nothing written


@pytest.mark.parametrize("value", ["0", "-1", "abc"])
def test_a_bad_numba_thread_count_is_refused_before_any_work(tmp_path, value):
    scenario = ROOT / "scenarios" / "paper.toml"
    proc = _stewart(["run", str(scenario), "--out", "o"], tmp_path, env={"NUMBA_NUM_THREADS": value})
    assert proc.returncode == 2
    _one_error_line(proc, "NUMBA_NUM_THREADS", repr(value))
    assert list(tmp_path.iterdir()) == []


def test_a_deleted_current_folder_is_refused_in_one_line(tmp_path):
    gone = tmp_path / "gone"
    gone.mkdir()
    code = (
        "import os, subprocess, sys; os.chdir(sys.argv[1]); os.rmdir(sys.argv[1]); "
        "sys.exit(subprocess.run([sys.executable, '-m', 'stewart', 'run', sys.argv[2], '--out', 'o']).returncode)"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code, str(gone), str(ROOT / "scenarios" / "paper.toml")], capture_output=True, timeout=TIMEOUT
    )
    assert proc.returncode == 2
    _one_error_line(proc, "current folder")


def test_stdout_on_a_full_device_is_one_error_line_not_a_traceback(tmp_path):
    with open("/dev/full", "wb") as full:
        for args in (["list"], ["--version"]):
            proc = _stewart(args, tmp_path, stdout=full)
            assert proc.returncode == 2, args
            _one_error_line(proc, "No space left on device")


def test_closed_stdout_or_stderr_neither_hangs_nor_loses_the_exit_code(tmp_path):
    proc = _missing_scenario(tmp_path, stdout=subprocess.DEVNULL, stdin=subprocess.DEVNULL, preexec_fn=lambda: os.close(1))
    assert proc.returncode == 2
    _one_error_line(proc, "nothere.toml")
    proc = _missing_scenario(tmp_path, preexec_fn=lambda: os.close(2))
    assert proc.returncode == 2 and "Traceback" not in _text(proc.stdout)
    listed = _stewart(["list"], tmp_path, preexec_fn=lambda: os.close(1))
    assert listed.returncode == 0 and "Traceback" not in _text(listed.stderr)


def test_a_pipe_that_closes_at_once_ends_quietly(tmp_path):
    """`stewart list | head -0`: the reader is gone; stewart stops without a traceback."""
    for args in (["list"], ["--help"], ["--version"]):
        read_end, write_end = os.pipe()
        os.close(read_end)  # the reader is gone before the first write, as with `| head -0`: EPIPE
        proc = _stewart(args, tmp_path, stdout=write_end)
        os.close(write_end)
        assert proc.returncode in (0, 1), (args, proc.returncode)
        assert "Traceback" not in _text(proc.stderr), proc.stderr


@pytest.mark.slow
def test_a_bad_matplotlib_backend_does_not_stop_a_figure(tmp_path):
    """The command line writes figures to files only: MPLBACKEND, even misspelt, does not matter.

    A process of its own, as heavy as its imports: matplotlib reads MPLBACKEND when it is first imported."""
    scenario = tmp_path / "short.toml"
    text = (ROOT / "scenarios" / "paper.toml").read_text()
    scenario.write_text(
        text.replace("duration = 4.0", "duration = 0.02")
        .replace("start = 2.0", "start = 0.01")
        .replace("stop = 2.01", "stop = 0.015")
    )
    proc = _stewart(
        ["run", str(scenario), "--out", str(tmp_path / "o"), "--figure"], tmp_path, env={"MPLBACKEND": "no-such-backend"}
    )
    assert proc.returncode == 0, _text(proc.stderr)
    assert (tmp_path / "o" / "runs.png").stat().st_size > 10_000
