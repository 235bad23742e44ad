"""The kill matrix: `stewart run`, `stewart reproduce` and `stewart sweep`, each a real subprocess
in its own process group, interrupted by SIGINT (to the group, as Ctrl-C does), SIGTERM and SIGKILL
(to the command alone, as `kill`, `timeout` and CI runners do) at several moments.

Afterwards, whatever the signal and the moment:

* no process of the command is alive 5 s later: found by process group and by an environment
  marker (a re-parented orphan has ppid 1 and may have left the group, but keeps the marker);
* no temporary output (``*.partial``, ``*.tmp``) is left, except after SIGKILL, where the next run
  of the same command removes it (the next `run` and `sweep` go in-process, the sweep serial, through
  CliRunner: what they are tested on is the folder the killed one left, and each saves a command);
* the user's file next to the output is byte for byte what it was;
* the exit status is 130 after SIGINT, 143 after SIGTERM, -9 after SIGKILL. Before the command
  has installed its handlers (while Python imports it) the signal's default action ends it, which
  a shell reports as 130 and 143 just the same (Popen: -2 and -15).
"""

from __future__ import annotations

import contextlib
import os
import re
import signal
import subprocess
import sys
import time
import tomllib
import uuid
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from typer.testing import CliRunner

import stewart
from stewart.cli import app

pytestmark = [pytest.mark.slow, pytest.mark.subprocess, pytest.mark.e2e]

ROOT = Path(__file__).parents[1]
TAG = "STEWART_TEST_TAG"
#: After SIGINT or SIGTERM, the command must be gone within this [s] (it removes its output first).
EXIT_WITHIN = 10.0
#: ... and every process it started within this much more [s].
ORPHANS_WITHIN = 5.0
EXPECTED = {signal.SIGINT: 130, signal.SIGTERM: 143, signal.SIGKILL: -signal.SIGKILL}
#: While Python imports the command, the signal's default action: the shell shows 130 / 143 too.
EXPECTED_DURING_IMPORT = {signal.SIGINT: (130, -signal.SIGINT), signal.SIGTERM: (143, -signal.SIGTERM)}
INTERRUPTS = pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])


# -- inputs -------------------------------------------------------------------------------------

def _paper(duration: float, substeps: int = 1, name: str = "paper") -> dict:
    """A shipped scenario with its duration (and the impulse, to stay inside it) cut or stretched."""
    data = tomllib.loads((ROOT / "scenarios" / f"{name}.toml").read_text())
    data["task"]["duration"] = duration
    start = min(data["disturbance"][0]["start"], duration / 2)
    data["disturbance"][0].update(start=start, stop=start + 0.01)
    data.setdefault("simulation", {})["substeps"] = substeps
    return data


def _write(path: Path, data: dict) -> Path:
    path.write_text(tomli_w.dumps(data))
    return path


def _scenario_dir(folder: Path, duration: float, substeps: int) -> Path:
    """paper.toml and paper-literal.toml for `stewart reproduce --scenarios`."""
    folder.mkdir(exist_ok=True)
    _write(folder / "paper.toml", _paper(duration, substeps))
    _write(folder / "paper-literal.toml", _paper(min(duration, 2.0), 1, "paper-literal"))
    return folder


def _campaign(folder: Path, duration: float, substeps: int, runs: int) -> Path:
    base = _write(folder / "base.toml", _paper(duration, substeps))
    text = (f'name = "kill"\nbase = "{base.name}"\ncontrollers = ["TCAC"]\nseed = 0\nkeep = "none"\n'
            f"batch_size = 1\ntolerances = [{{translation = 1e-2, rotation = 1e-2}}]\n\n"
            f"[[axis]]\npath = \"controller.TCAC.LP2\"\n"
            f"values = {[2.5e4 + 5e3 * i for i in range(runs)]}\n")
    path = folder / "campaign.toml"
    path.write_text(text)
    return path


# -- the processes of one command ---------------------------------------------------------------

def _stat(pid: int) -> tuple[str, int, int] | None:
    """(state, ppid, process group) of a live process, None if it is gone or a zombie."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return None if fields[0] in "ZX" else (fields[0], int(fields[1]), int(fields[2]))


def _processes(tag: str, pgid: int) -> dict[int, str]:
    """Live processes in the group ``pgid`` or carrying the marker, pid -> command line."""
    marker = f"{TAG}={tag}".encode()
    out = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        pid = int(entry.name)
        st = _stat(pid)
        if st is None:
            continue
        try:
            tagged = marker in (entry / "environ").read_bytes().split(b"\0")
            cmd = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if tagged or st[2] == pgid:
            out[pid] = cmd
    return out


@dataclass
class Command:
    proc: subprocess.Popen
    tag: str
    folder: Path
    user_file: Path
    user_bytes: bytes
    stderr: Path

    def processes(self) -> dict[int, str]:
        return _processes(self.tag, self.proc.pid)

    def children(self) -> list[int]:
        return [pid for pid in self.processes() if (st := _stat(pid)) and st[1] == self.proc.pid]

    def kill_all(self) -> None:
        """Test teardown: end whatever this command left (only its own processes, by pid)."""
        for pid in self.processes():
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        if self.proc.poll() is None:
            self.proc.wait()

    def log(self) -> str:
        return self.stderr.read_text(errors="replace")[-3000:]


@contextlib.contextmanager
def _sigint_reaches_the_command():
    """Let the command be started with SIGINT's default disposition even when this process ignores it.

    A test run started with SIGINT ignored (under ``nohup``, or in the background of a script
    without job control) hands that on through exec, and the command rightly keeps it ignored:
    every SIGINT case would then wait out its exit bound for nothing. A Python handler, unlike
    ``SIG_IGN``, is reset to the default by exec, so one is installed for the time of the start.
    """
    if signal.getsignal(signal.SIGINT) is not signal.SIG_IGN:
        yield
        return
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def _start(folder: Path, args: list[str], env: dict | None = None, user_seed: int = 0) -> Command:
    """Start ``python -m stewart.cli ARGS`` in ``folder`` (created, with a user file in it), in a
    new session, with a unique marker in its environment."""
    folder.mkdir(parents=True, exist_ok=True)
    user = folder / "thesis.tex"
    if not user.exists():
        user.write_bytes(np.random.default_rng(user_seed).bytes(4096))
    tag = uuid.uuid4().hex
    stderr = folder.parent / f"stderr-{tag[:8]}.txt"
    # The command runs the stewart this test imported (a checkout's src/, or the installed one).
    path = os.pathsep.join(x for x in (str(Path(stewart.__file__).parents[1]), os.environ.get("PYTHONPATH")) if x)
    full_env = {**os.environ, TAG: tag, "PYTHONPATH": path, **(env or {})}
    with open(stderr, "wb") as err, _sigint_reaches_the_command():
        proc = subprocess.Popen([sys.executable, "-m", "stewart.cli", *args], cwd=folder, env=full_env,
                                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=err,
                                start_new_session=True)
    return Command(proc, tag, folder, user, user.read_bytes(), stderr)


def _wait_until(cmd: Command, what: str, condition, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if cmd.proc.poll() is not None:
            cmd.kill_all()
            pytest.fail(f"the command ended (status {cmd.proc.returncode}) before {what}:\n{cmd.log()}")
        if time.monotonic() > deadline:
            cmd.kill_all()
            pytest.fail(f"not {what} within {timeout:g} s:\n{cmd.log()}")
        time.sleep(0.05)


def _send(cmd: Command, sig: int) -> None:
    if sig == signal.SIGINT:
        os.killpg(cmd.proc.pid, sig)  # Ctrl-C in a terminal reaches the whole foreground group
    else:
        os.kill(cmd.proc.pid, sig)  # kill, timeout, CI: the command alone; its workers must follow


def _leftovers(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*")
                  if p.name.endswith((".partial", ".tmp")) or ".partial" in p.name)


def _check_after(cmd: Command, sig: int, expected, traceback_ok: bool = False,
                 exit_within: float = EXIT_WITHIN) -> float:
    """Wait for the command, then check the exit status, the processes, the user file, the
    leftovers (none, unless SIGKILL) and that no traceback was printed (Python prints one for a
    KeyboardInterrupt during its imports: ``traceback_ok``). Returns the seconds it took to exit."""
    t0 = time.monotonic()
    try:
        cmd.proc.wait(timeout=exit_within)
    except subprocess.TimeoutExpired:
        cmd.kill_all()
        pytest.fail(f"still running {exit_within:g} s after {signal.Signals(sig).name}:\n{cmd.log()}")
    took = time.monotonic() - t0
    deadline = time.monotonic() + ORPHANS_WITHIN
    while (alive := cmd.processes()) and time.monotonic() < deadline:
        time.sleep(0.1)
    if alive:
        cmd.kill_all()
        pytest.fail(f"{len(alive)} process(es) alive {ORPHANS_WITHIN:g} s after the command ended: {alive}")
    expected = expected if isinstance(expected, tuple) else (expected,)
    assert cmd.proc.returncode in expected, (cmd.proc.returncode, cmd.log())
    assert cmd.user_file.read_bytes() == cmd.user_bytes
    if sig != signal.SIGKILL:
        assert _leftovers(cmd.folder) == [], cmd.log()
    if not traceback_ok:
        assert "Traceback" not in cmd.log(), cmd.log()
    return took


@pytest.fixture
def started():
    """Every command a test starts; whatever is left of them is ended at teardown."""
    cmds: list[Command] = []
    yield cmds
    for c in cmds:
        c.kill_all()


def _partials(folder: Path) -> list[Path]:
    return [p for p in folder.iterdir() if ".partial" in p.name]


# -- stewart run --------------------------------------------------------------------------------

#: A run whose compiled loop takes many seconds in one call: 120 s simulated, 16 RK4 steps a period.
LONG_RUN = dict(duration=120.0, substeps=16)


@INTERRUPTS
def test_run_interrupted_while_python_imports_it(tmp_path, started, sig):
    (tmp_path / "work").mkdir()
    path = _write(tmp_path / "work" / "s.toml", _paper(0.05))
    cmd = _start(tmp_path / "work", ["run", str(path), "--out", "out"])
    started.append(cmd)
    time.sleep(0.3)  # importing stewart.cli (numpy, numba, rich, typer) takes seconds
    assert cmd.proc.poll() is None
    _send(cmd, sig)
    _check_after(cmd, sig, EXPECTED_DURING_IMPORT[sig], traceback_ok=sig == signal.SIGINT)
    assert not (cmd.folder / "out").exists()


def test_run_sigterm_while_numba_compiles(tmp_path, started):
    """A cold numba cache (its own folder): SIGTERM in the middle of compiling the loop."""
    (tmp_path / "work").mkdir()
    path = _write(tmp_path / "work" / "s.toml", _paper(0.05))
    cmd = _start(tmp_path / "work", ["run", str(path), "--out", "out"],
                 env={"NUMBA_CACHE_DIR": str(tmp_path / "numba-cache")})
    started.append(cmd)
    _wait_until(cmd, "writing its output", lambda: _partials(cmd.folder))
    time.sleep(1.5)  # compiling: cold, the loop takes far longer than this
    assert cmd.proc.poll() is None
    _send(cmd, signal.SIGTERM)
    # LLVM optimises one function for seconds on end, deaf to signals: the handler runs when it
    # returns (on a loaded machine, that can take longer than EXIT_WITHIN).
    _check_after(cmd, signal.SIGTERM, 143, exit_within=60.0)
    assert not (cmd.folder / "out").exists()


@INTERRUPTS
def test_run_interrupted_during_a_long_compiled_loop_exits_at_once(tmp_path, started, sig):
    """The signal arrives while the compiled loop runs: it must not wait for the loop's end (in
    one compiled call, this run takes well over EXIT_WITHIN)."""
    (tmp_path / "work").mkdir()
    path = _write(tmp_path / "work" / "s.toml", _paper(**LONG_RUN))
    cmd = _start(tmp_path / "work", ["run", str(path), "--out", "out", "--controller", "TCAC"])
    started.append(cmd)
    _wait_until(cmd, "writing its output", lambda: _partials(cmd.folder))
    time.sleep(2.0)  # the cache is loaded and the loop is running
    _send(cmd, sig)
    took = _check_after(cmd, sig, EXPECTED[sig])
    assert took < 5.0, f"{took:.1f} s to exit"
    assert not (cmd.folder / "out").exists()


def test_run_interrupted_after_its_first_table(tmp_path, started):
    """SIGTERM once the first table is in the temporary folder (writing, or on to the next run)."""
    (tmp_path / "work").mkdir()
    path = _write(tmp_path / "work" / "s.toml", _paper(20.0))
    cmd = _start(tmp_path / "work", ["run", str(path), "--out", "out"])
    started.append(cmd)
    _wait_until(cmd, "writing a table", lambda: any(p.glob("*.csv") for p in _partials(cmd.folder)))
    _send(cmd, signal.SIGTERM)
    _check_after(cmd, signal.SIGTERM, 143)
    assert not (cmd.folder / "out").exists()


def test_run_sigkill_then_the_next_run_cleans_up(tmp_path, started):
    (tmp_path / "work").mkdir()
    path = _write(tmp_path / "work" / "s.toml", _paper(**LONG_RUN))
    cmd = _start(tmp_path / "work", ["run", str(path), "--out", "out"])
    started.append(cmd)
    _wait_until(cmd, "writing its output", lambda: _partials(cmd.folder))
    time.sleep(1.0)
    _send(cmd, signal.SIGKILL)
    _check_after(cmd, signal.SIGKILL, -9)
    assert not (cmd.folder / "out").exists()
    # The next run, in this process: what it is tested on is the folder the killed one left (the
    # signals of a run's own process are the tests above), and it saves a command's start-up.
    _write(path, _paper(0.05))
    res = CliRunner().invoke(app, ["run", str(path), "--out", str(cmd.folder / "out")])
    assert res.exit_code == 0, res.output
    assert (cmd.folder / "out" / "summary.json").is_file()
    assert _leftovers(cmd.folder) == []
    assert cmd.user_file.read_bytes() == cmd.user_bytes


# -- stewart reproduce --------------------------------------------------------------------------

def _is_warm_up_helper(cmdline: str) -> bool:
    """A `python -c` helper of stewart.simulation.warmup (or a multiprocessing child, as it once was)."""
    return "stewart.simulation.warmup" in cmdline or "spawn_main" in cmdline


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
def test_reproduce_killed_while_the_warm_up_helper_compiles(tmp_path, started, sig):
    """Cold numba cache: a spawned helper compiles half of the kernels. SIGTERM must not wait for
    it; after SIGKILL it must end by itself."""
    scenarios = _scenario_dir(tmp_path / "scenarios", 0.5, 1)
    cmd = _start(tmp_path / "work", ["reproduce", "--out", "out", "--scenarios", str(scenarios), "--no-mujoco"],
                 env={"NUMBA_CACHE_DIR": str(tmp_path / "numba-cache")})
    started.append(cmd)
    _wait_until(cmd, "starting the warm-up helper",
                lambda: any(_is_warm_up_helper(c) for pid, c in cmd.processes().items() if pid != cmd.proc.pid))
    time.sleep(1.0)
    _send(cmd, sig)
    _check_after(cmd, sig, EXPECTED[sig])
    assert not (cmd.folder / "out").exists()


def _reproduce_mid_run(tmp_path, started, sig) -> Command:
    """Start a reproduction with long runs and signal it while its pool of workers is busy."""
    scenarios = _scenario_dir(tmp_path / "scenarios", 30.0, 8)
    cmd = _start(tmp_path / "work", ["reproduce", "--out", "out", "--scenarios", str(scenarios), "--no-mujoco"])
    started.append(cmd)
    _wait_until(cmd, "running its pool", lambda: len(cmd.children()) >= min(2, os.cpu_count() or 1)
                and _partials(cmd.folder))
    time.sleep(1.0)
    _send(cmd, sig)
    _check_after(cmd, sig, EXPECTED[sig])
    assert not (cmd.folder / "out").exists()
    return cmd


@INTERRUPTS
def test_reproduce_interrupted_while_its_workers_run(tmp_path, started, sig):
    _reproduce_mid_run(tmp_path, started, sig)


def test_reproduce_sigkill_while_its_workers_run_then_the_next_run_cleans_up(tmp_path, started):
    cmd = _reproduce_mid_run(tmp_path, started, signal.SIGKILL)
    old = _partials(cmd.folder)
    assert old, "SIGKILL leaves the temporary folder (nothing can remove it)"
    # The same command again, on short scenarios: it removes the abandoned folder when it starts
    # writing; stopped there by SIGTERM, it removes its own as well.
    scenarios = _scenario_dir(tmp_path / "scenarios", 0.5, 1)
    again = _start(cmd.folder, ["reproduce", "--out", "out", "--scenarios", str(scenarios), "--no-mujoco"])
    started.append(again)
    _wait_until(again, "removing the abandoned folder and making its own",
                lambda: not any(p.exists() for p in old) and _partials(cmd.folder))
    _send(again, signal.SIGTERM)
    _check_after(again, signal.SIGTERM, 143)
    assert _leftovers(cmd.folder) == []


# -- stewart sweep ------------------------------------------------------------------------------

#: Runs of the campaign (one per batch), 10 s simulated at 4 RK4 steps a period each: enough that
#: the sweep is still busy when its first part file appears.
SWEEP_RUNS = 8
#: Pool workers of the sweeps here. One is enough: each worker is started with the same hygiene and
#: watched by the same watchdog, so the check that none outlives the command holds it to what it holds
#: a second one to (two, the second told to the watchdog after the first: test_campaign_reliability.py),
#: and every worker more is a spawned interpreter importing the simulation stack (seconds of CPU). The
#: default, one worker per CPU, would also grow with the machine.
SWEEP_WORKERS = 1


def _sweep_mid_run(tmp_path, started, sig, runs: int = SWEEP_RUNS) -> tuple[Command, Path]:
    (tmp_path / "work").mkdir()
    campaign = _campaign(tmp_path / "work", 10.0, 4, runs)
    cmd = _start(tmp_path / "work", ["sweep", str(campaign), "--out", "out", "--no-progress", "--workers", str(SWEEP_WORKERS)])
    started.append(cmd)
    parts = cmd.folder / "out" / "runs"
    _wait_until(cmd, "writing a part file", lambda: parts.is_dir() and any(parts.glob("part-*.parquet")))
    _send(cmd, sig)
    _check_after(cmd, sig, EXPECTED[sig])
    return cmd, campaign


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_sweep_interrupted_while_its_workers_run(tmp_path, started, sig):
    _sweep_mid_run(tmp_path, started, sig)


def test_sweep_sigkill_then_the_next_run_resumes_and_cleans_up(tmp_path, started):
    """Killed as its first part file lands (the second run still computing, the third queued); the
    next run resumes in this process (serial: what it reads is the folder, not the processes)."""
    runs = 3
    cmd, campaign = _sweep_mid_run(tmp_path, started, signal.SIGKILL, runs=runs)
    res = CliRunner().invoke(app, ["sweep", str(campaign), "--out", str(cmd.folder / "out"), "--no-progress",
                                   "--scheduler", "serial"])
    assert res.exit_code == 0, res.output
    done = re.search(r"(\d+) runs, (\d+) already done, (\d+) computed", " ".join(res.output.split()))
    assert done, res.output
    total, kept, computed = map(int, done.groups())
    assert total == runs and 1 <= kept < runs and kept + computed == runs  # the killed run's parts kept, not redone
    assert _leftovers(cmd.folder) == []
    assert cmd.user_file.read_bytes() == cmd.user_bytes
    import pyarrow.parquet as pq
    rows = pq.ParquetDataset(sorted((cmd.folder / "out" / "runs").glob("part-*.parquet"))).read()
    assert sorted(rows.column("run_id").to_pylist()) == sorted(set(rows.column("run_id").to_pylist()))  # none twice
    assert rows.num_rows == runs
