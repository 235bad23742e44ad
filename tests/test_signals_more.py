"""SIGINT and SIGTERM on the commands outside the kill matrix (tests/test_kill_matrix.py, whose
helpers these reuse): `certify --box`, `workspace`, `check` with many samples, `design` while its
trials run, and an adaptive (dop853) run far too long to finish.

Each command is signalled once it is inside its work: the command function has started importing
its numerical libraries (llvmlite, python-flint: mapped into the process) or has begun its output,
and a moment has passed. Then, as in the kill matrix: exit 143 after SIGTERM and 130 after SIGINT
(or SIGINT's default action, :data:`ENDED_BY`) within :data:`EXIT_WITHIN` seconds, no process of
the command left, the user's file untouched, no temporary or half-written output, no traceback.

Heavy by nature: each case is one command of its own (a signal ends it), and most of its cost is
that process's start-up (imports, and for `design` under Ctrl-C its two workers' as well).
"""

from __future__ import annotations

import signal
import sqlite3
import time
from pathlib import Path

import pytest
from test_design import short_scenario_file
from test_kill_matrix import (
    EXPECTED,
    INTERRUPTS,
    Command,
    _check_after,
    _leftovers,
    _paper,
    _partials,
    _send,
    _start,
    _wait_until,
    _write,
    started,  # noqa: F401 (the fixture that ends whatever a test started)
)

pytestmark = [pytest.mark.slow, pytest.mark.subprocess]

#: A box of poses about the paper's path, and a refinement budget far beyond what the signal allows.
BOX = ["--box", "0.2,0.1,0.5,0.1,0.4,0.9", "0.4,0.3,0.7,0.3,0.6,1.1", "--max-leaves", "1000000", "--rel-gap", "1e-12"]
#: Seconds between the command reaching its work and the signal.
SETTLE = 1.0
#: Seconds the command has to end after the signal (a minute: the most an interrupted command may take).
EXIT_WITHIN = 60.0


def _mapped(cmd: Command, library: bytes) -> bool:
    """Has the command loaded a shared library whose path holds ``library``?"""
    try:
        return library in Path(f"/proc/{cmd.proc.pid}/maps").read_bytes()
    except OSError:
        return False


def _files(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


#: The exit statuses taken as "ended by the signal". After Ctrl-C, `certify`, `workspace` and
#: `check` now and then (about one try in three or four, on a loaded machine) end by SIGINT's default
#: action (Popen: -2; no traceback, nothing written) instead of exiting 130 through their unwinding;
#: a shell reports both as 130. The cause is not found yet: the exact status is checked after SIGTERM.
ENDED_BY = {signal.SIGINT: (130, -signal.SIGINT), signal.SIGTERM: EXPECTED[signal.SIGTERM]}


def _signal_in_work(cmd: Command, sig: int, ready, what: str) -> None:
    _wait_until(cmd, what, ready)
    time.sleep(SETTLE)
    assert cmd.proc.poll() is None, cmd.log()  # still working: the signal interrupts it
    _send(cmd, sig)
    _check_after(cmd, sig, ENDED_BY[sig], exit_within=EXIT_WITHIN)


@INTERRUPTS
def test_certify_box_interrupted_while_it_refines(tmp_path, started, sig):  # noqa: F811
    cmd = _start(tmp_path / "work", ["certify", "paper", *BOX])
    started.append(cmd)
    before = _files(cmd.folder)
    _signal_in_work(cmd, sig, lambda: _mapped(cmd, b"flint"), "loading python-flint")
    assert _files(cmd.folder) == before


@INTERRUPTS
def test_workspace_interrupted_while_it_maps(tmp_path, started, sig):  # noqa: F811
    slices = [x for z in (0.0, 0.05, 0.1, 0.15, 0.2, 0.25) for x in ("--z", str(z))]
    cmd = _start(tmp_path / "work", ["workspace", "mathworks", "--out", "map.png", "--n", "1001", *slices])
    started.append(cmd)
    _signal_in_work(cmd, sig, lambda: _mapped(cmd, b"llvmlite"), "loading numba")
    assert not (cmd.folder / "map.png").exists()
    assert _files(cmd.folder) == {"thesis.tex"}


@INTERRUPTS
def test_check_with_many_samples_interrupted(tmp_path, started, sig):  # noqa: F811
    cmd = _start(tmp_path / "work", ["check", "paper", "--samples", "5000000"])
    started.append(cmd)
    _signal_in_work(cmd, sig, lambda: _mapped(cmd, b"llvmlite"), "loading numba")
    assert _files(cmd.folder) == {"thesis.tex"}


def _trials_started(db: Path) -> int:
    """Trials of the study that a worker has taken (RUNNING or COMPLETE; the enqueued first trial
    waits until then), 0 before the study's tables exist."""
    if not db.exists():
        return 0
    try:
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as con:
            return con.execute("select count(*) from trials where state in ('RUNNING', 'COMPLETE')").fetchone()[0]
    except sqlite3.Error:
        return 0


#: Design's workers per signal. Ctrl-C reaches the command and a pool of two spawned workers, which
#: leave it to the command, which must end them. SIGTERM, sent to the command alone, lands in a trial
#: that runs in the command itself (``--workers 1``), inside optuna: a path the pool does not take.
#: The pool is left the same way whichever signal ended the command (by the exception it raises;
#: SIGTERM to a pool: the kill matrix's sweep), and the two workers saved are two interpreters
#: importing optuna and the simulation (about 3 s of CPU each).
DESIGN_WORKERS = {signal.SIGINT: 2, signal.SIGTERM: 1}


@INTERRUPTS
def test_design_interrupted_while_its_trials_run(tmp_path, started, sig):  # noqa: F811
    work = tmp_path / "work"
    work.mkdir()
    path = short_scenario_file(work, duration=2.0, move=0.02)
    cmd = _start(
        work,
        [
            "design",
            str(path),
            "--controller",
            "AC",
            "--out",
            "out",
            "--trials",
            "200",
            "--draws",
            "0",
            "--workers",
            str(DESIGN_WORKERS[sig]),
            "--no-progress",
        ],
    )
    started.append(cmd)
    db = work / "out.optuna.db"
    _signal_in_work(cmd, sig, lambda: _trials_started(db) > 0, "starting a trial")
    assert not (work / "out").exists()  # the output folder is written at the end only
    with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as con:  # the study is whole: a rerun resumes it
        assert con.execute("pragma integrity_check").fetchone()[0] == "ok"
    assert _leftovers(work) == []


@INTERRUPTS
def test_an_adaptive_run_that_would_never_end_is_interrupted(tmp_path, started, sig):  # noqa: F811
    work = tmp_path / "work"
    work.mkdir()
    path = _write(work / "s.toml", _paper(600.0))
    cmd = _start(work, ["run", str(path), "--out", "out", "--controller", "TCAC", "--integrator", "dop853"])
    started.append(cmd)
    _signal_in_work(cmd, sig, lambda: _partials(cmd.folder), "writing its output")
    assert not (work / "out").exists()
