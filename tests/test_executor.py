"""The one executor (:mod:`stewart._internal.executor`): the ``--scheduler``/``--workers`` grammar that
``sweep``, ``design`` and ``reproduce`` share, its refusals on each command, and the guarantees of
the process pool (a dead worker retried then recorded, no worker left after the ``with`` block,
none left when the parent is SIGKILLed, the start-up hygiene)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from test_campaign_reliability import _campaign, _error_line
from typer.testing import CliRunner

from stewart._internal.executor import GRAMMAR, LOCAL_KINDS, ProcessPool, WorkerDied, parse_scheduler, raise_if_died
from stewart._internal.processes import pid_alive
from stewart.cli import app
from stewart.errors import ValidationError

ROOT = Path(__file__).parents[1]
PAPER = ROOT / "scenarios" / "paper.toml"
CPUS = len(os.sched_getaffinity(0))

# --- the grammar ---------------------------------------------------------------------------------------------------

GOOD = [
    # (text, --workers) -> (kind, workers, address)
    (None, None, ("processes", CPUS, None)),
    ("processes", None, ("processes", CPUS, None)),
    ("processes", 3, ("processes", 3, None)),
    ("processes:3", None, ("processes", 3, None)),
    ("processes:3", 3, ("processes", 3, None)),
    ("processes:256", None, ("processes", 256, None)),
    ("serial", None, ("serial", 1, None)),
    ("serial", 1, ("serial", 1, None)),
    ("local:1", None, ("local", 1, None)),
    ("local:2", 2, ("local", 2, None)),
    ("tcp://127.0.0.1:8786", None, ("address", None, "tcp://127.0.0.1:8786")),
    ("tcp://scheduler.example.org:1", None, ("address", None, "tcp://scheduler.example.org:1")),
    ("tls://10.0.0.5:65535", None, ("address", None, "tls://10.0.0.5:65535")),
    ("tls://[::1]:8786", None, ("address", None, "tls://[::1]:8786")),
]


@pytest.mark.parametrize("text, workers, want", GOOD)
def test_the_grammar_reads_every_form(text, workers, want):
    spec = parse_scheduler(text, workers)
    assert (spec.kind, spec.workers, spec.address) == want
    assert spec.text == (text or "processes") and spec.is_dask == (want[0] in ("local", "address"))


#: Values of --scheduler that are not in the grammar: typos, missing or bad sizes and ports, paths,
#: other schemes, control characters, a huge number.
BAD_SCHEDULERS = [
    "",
    " ",
    "dask",
    "process",
    "Processes",
    "PROCESSES",
    "processes:",
    "processes:0",
    "processes:-1",
    "processes:1.5",
    "processes:x",
    "processes:257",
    "processes: 2",
    "serial:2",
    "local",
    "local:",
    "local:0",
    "local:-2",
    "local:two",
    "local:1e3",
    "local:257",
    "local:99999999999999999999",
    "LOCAL:2",
    "tcp://",
    "tcp://:8786",
    "tcp://host",
    "tcp://host:",
    "tcp://host:0",
    "tcp://host:65536",
    "tcp://host:port",
    "tcp://host:8786/path",
    "tcp://host:8786?x=1",
    "tcp://user@host:8786",
    "tcp:/host:8786",
    "tcp:host:8786",
    "http://host:8786",
    "inproc://host:1",
    "ucx://host:1",
    "tls://",
    "tls://host",
    "tls://host:-1",
    "127.0.0.1:8786",
    "tcp://host:8786\n",
    "local:2\x1b[31m",
    "processes\x00",
    "tcp://[::1:8786",
    "local:\u00b2",
    "processes:\u0663",
    "tcp://host:\u0668786",
]


@pytest.mark.parametrize("text", BAD_SCHEDULERS)
def test_a_value_outside_the_grammar_is_refused_naming_the_option_the_value_and_the_grammar(text):
    with pytest.raises(ValidationError) as err:
        parse_scheduler(text)
    assert err.value.field == "--scheduler" and err.value.value == text and err.value.allowed == GRAMMAR
    with pytest.raises(ValidationError) as err:
        parse_scheduler(text, option="--dask")  # the alias is named as the user typed it
    assert err.value.field == "--dask"


BAD_WORKERS = [
    # (text, --workers, what the message offers)
    (None, 0, "a whole number from 1 to 256"),
    (None, -3, "a whole number from 1 to 256"),
    (None, 257, "a whole number from 1 to 256"),
    (None, True, "a whole number from 1 to 256"),
    (None, 2.0, "a whole number from 1 to 256"),
    ("processes:2", 3, "2 to match --scheduler processes:2, or left out"),
    ("serial", 2, "1 to match --scheduler serial, or left out"),
    ("local:2", 3, "2 to match --scheduler local:2, or left out"),
    ("tcp://127.0.0.1:8786", 2, "left out with --scheduler tcp://127.0.0.1:8786"),
    ("tls://127.0.0.1:8786", 1, "left out with --scheduler tls://127.0.0.1:8786"),
]


@pytest.mark.parametrize("text, workers, allowed", BAD_WORKERS)
def test_workers_that_disagree_with_the_scheduler_are_refused(text, workers, allowed):
    with pytest.raises(ValidationError) as err:
        parse_scheduler(text, workers)
    assert err.value.field == "--workers" and err.value.value is workers and allowed in err.value.allowed


@pytest.mark.parametrize("text", ["local:2", "tcp://127.0.0.1:8786", "tls://127.0.0.1:8786"])
def test_a_command_that_runs_on_this_machine_refuses_dask(text):
    with pytest.raises(ValidationError) as err:
        parse_scheduler(text, allowed=LOCAL_KINDS)
    assert err.value.field == "--scheduler" and "processes, processes:N, serial" in err.value.allowed


# --- the same refusal on every command that fans out ---------------------------------------------------------------

CLI_BAD = ["dask", "local:0", "tcp://host", "tcp://host:65536", "tls://", "processes:x"]


def _command(name: str, tmp: Path, *options: str) -> list[str]:
    if name == "sweep":
        return ["sweep", str(_campaign(tmp, "")), "--out", str(tmp / "out"), "--no-progress", *options]
    if name == "design":
        return ["design", str(PAPER), "--controller", "AC", "--out", str(tmp / "out"), "--no-progress", *options]
    return ["reproduce", "--out", str(tmp / "out"), *options]


def _refused(args: list[str], tmp: Path, option: str, value: str) -> str:
    before = sorted(os.listdir(tmp))
    line = _error_line(CliRunner().invoke(app, args))
    assert option in line and repr(value) in line, line
    assert sorted(os.listdir(tmp)) == before  # nothing written
    return line


@pytest.mark.parametrize("command", ["sweep", "design", "reproduce"])
@pytest.mark.parametrize("value", CLI_BAD)
def test_a_bad_scheduler_is_one_error_line_and_exit_2_on_every_command(command, value, tmp_path):
    line = _refused(_command(command, tmp_path, "--scheduler", value), tmp_path, "--scheduler", value)
    assert "processes:N" in line and "serial" in line


@pytest.mark.parametrize(
    "command, options, option, value",
    [
        ("sweep", ["--scheduler", "serial", "--workers", "2"], "--workers", 2),
        ("sweep", ["--scheduler", "tcp://127.0.0.1:8786", "--workers", "2"], "--workers", 2),
        ("design", ["--scheduler", "processes:2", "--workers", "3"], "--workers", 3),
        ("design", ["--dask", "local:1", "--scheduler", "local:1"], "--dask", "local:1"),
        ("design", ["--dask", "tcp://nowhere"], "--dask", "tcp://nowhere"),
        ("design", ["--scheduler", "tcp://127.0.0.1:8786", "--tls-ca-file", "ca.pem"], "--tls-ca-file", "ca.pem"),
        ("sweep", ["--scheduler", "tcp://127.0.0.1:8786", "--tls-cert", "me.pem"], "--tls-cert", "me.pem"),
        ("design", ["--scheduler", "tls://127.0.0.1:8786", "--tls-key", "me.key"], "--tls-key", "me.key"),
        ("design", ["--scheduler", "local:1", "--connect-timeout", "0"], "--connect-timeout", 0.0),
        ("sweep", ["--connect-timeout", "601"], "--connect-timeout", 601.0),
        ("reproduce", ["--workers", "0"], "--workers", 0),
        ("reproduce", ["--scheduler", "serial", "--workers", "2"], "--workers", 2),
        ("reproduce", ["--scheduler", "local:2"], "--scheduler", "local:2"),
        ("reproduce", ["--scheduler", "tcp://127.0.0.1:8786"], "--scheduler", "tcp://127.0.0.1:8786"),
    ],
)
def test_workers_and_aliases_are_checked_the_same_way_on_every_command(command, options, option, value, tmp_path):
    _refused(_command(command, tmp_path, *options), tmp_path, option, value)


# --- the pool's guarantees ------------------------------------------------------------------------------------------


def _square_or_die(x: int, doomed: int) -> int:
    """A job (module level: the pool pickles it by name); the one numbered ``doomed`` kills its worker."""
    if x == doomed:
        os._exit(7)
    return x * x


def _sigint_ignored_and_warm() -> tuple[bool, bool, str]:
    return signal.getsignal(signal.SIGINT) is signal.SIG_IGN, signal.getsignal(signal.SIGTERM) is signal.SIG_DFL, _WARM


_WARM = "cold"


def _warm(word: str) -> None:
    global _WARM
    _WARM = word


@pytest.mark.subprocess
def test_a_dead_worker_is_retried_then_recorded_and_no_worker_outlives_the_pool():
    # forked: a spawned worker would import this test module and its imports for every fresh pool
    # (the spawned path is the campaign's, tested with a dying worker in test_campaign_reliability)
    seen, breaks = set(), []
    with ProcessPool(2, start="fork") as pool:
        results = {}
        for i, value in pool.run(
            _square_or_die,
            [(x, 2) for x in range(5)],
            on_break=breaks.append,
            tick=lambda: seen.update(pool.pids()),
            tick_every=0.01,
        ):
            results[i] = value
            seen.update(pool.pids())
    assert results == {0: 0, 1: 1, 2: WorkerDied(2), 3: 9, 4: 16}
    assert len(breaks) == 2 and breaks[-1] == [2]  # once perhaps with others, then alone: recorded
    assert "died" in results[2].message and "2 times" in results[2].message
    assert seen and not any(pid_alive(pid) for pid in seen)  # every worker it started has ended


def test_raise_if_died_names_the_job():
    assert raise_if_died(9, "paper/TCAC") == 9
    with pytest.raises(Exception, match="paper/TCAC: the worker process died"):
        raise_if_died(WorkerDied(2), "paper/TCAC")


@pytest.mark.subprocess
def test_leaving_the_pool_by_an_exception_ends_running_workers_at_once():
    class Stop(Exception):
        pass

    started = []

    def stop_once_running():
        started.extend(pool.pids())
        if started:
            raise Stop

    with pytest.raises(Stop), ProcessPool(2, start="fork") as pool:
        for _ in pool.run(time.sleep, [(600.0,), (600.0,)], tick=stop_once_running, tick_every=0.01):
            pass
    assert started and not any(pid_alive(pid) for pid in started)  # no 600 s job was waited for


@pytest.mark.subprocess
def test_workers_start_with_the_hygiene_then_the_callers_initializer():
    with ProcessPool(1, start="fork", initializer=_warm, initargs=("warm",)) as pool:
        ((_, got),) = list(pool.run(_sigint_ignored_and_warm, [()]))
    assert got == (True, True, "warm")  # Ctrl-C left to the parent, SIGTERM ends it, initializer ran


def test_a_pool_of_no_workers_is_refused():
    with pytest.raises(ValidationError) as err:
        ProcessPool(0)
    assert err.value.field == "--workers"


PARENT = textwrap.dedent("""
    import sys, time
    from stewart._internal.executor import ProcessPool
    with ProcessPool(1) as pool:  # spawned: the worker is still importing when its parent dies
        def tell():
            if pool.pids():
                print(*pool.pids(), flush=True)
                time.sleep(600)
        for _ in pool.run(time.sleep, [(600.0,)], tick=tell, tick_every=0.01):
            pass
""")


@pytest.mark.subprocess
def test_a_parent_killed_by_sigkill_leaves_no_worker():
    # stderr: the killed parent's resource tracker reports the semaphores it could not clean up
    parent = subprocess.Popen(
        [sys.executable, "-c", PARENT], stdout=subprocess.PIPE, stdin=subprocess.DEVNULL, stderr=subprocess.DEVNULL, text=True
    )
    try:
        workers = [int(p) for p in parent.stdout.readline().split()]
        assert workers, "the pool started no worker"
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait(timeout=30)
        deadline = time.monotonic() + 30  # a bound on a hang, not a timing requirement
        while any(pid_alive(pid) for pid in workers) and time.monotonic() < deadline:
            time.sleep(0.02)
        assert not any(pid_alive(pid) for pid in workers)
    finally:
        parent.kill()
        parent.wait()


# --- the reproduction's pool -----------------------------------------------------------------------------------------


class _Job:
    """A stand-in for a certificate job of :func:`stewart.reproduce.pool.run_jobs`: ``execute`` returns
    the worker's pid, or kills the worker when ``dies``."""

    def __init__(self, controller: str, dies: bool = False):
        self.controller, self.dies = controller, dies

    def execute(self, directory: Path) -> dict:
        if self.dies:
            os._exit(9)
        return {"status": "completed", "pid": os.getpid()}


@pytest.mark.subprocess
def test_a_reproduction_job_whose_worker_keeps_dying_is_an_error_naming_it(tmp_path):
    """Before: BrokenProcessPool escaped as a traceback."""
    from stewart.errors import StewartError
    from stewart.reproduce.pool import run_jobs

    with pytest.raises(StewartError, match="the certificate of TPD: the worker process died while running this job"):
        run_jobs(
            [],
            tmp_path / "runs",
            certificates=[_Job("TCAC"), _Job("TPD", dies=True)],
            certificate_dir=tmp_path / "certificates",
            workers=2,
        )


def test_reproduce_workers_1_runs_in_this_process(tmp_path):
    from stewart.reproduce.pool import run_jobs

    seen = []
    run_jobs(
        [],
        tmp_path / "runs",
        lambda job, entry: seen.append(entry["pid"]),
        certificates=[_Job("TCAC"), _Job("AC")],
        certificate_dir=tmp_path / "certificates",
        workers=1,
    )
    assert seen == [os.getpid()] * 2


@pytest.mark.subprocess
def test_submit_gives_a_future_and_its_worker_ends_with_the_pool():
    with ProcessPool(1, start="fork") as pool:
        assert pool.submit(_square_or_die, 3, -1).result() == 9
        started = pool.pids()
    assert started and not any(pid_alive(pid) for pid in started)


def test_a_refused_design_with_its_progress_bar_on_prints_the_error_line_alone(tmp_path):
    """Before: the empty bar ("trials ... 0/?") was drawn above the error line."""
    args = ["design", str(PAPER), "--controller", "AC", "--out", str(tmp_path / "out"), "--dask", "local:0"]
    _refused(args, tmp_path, "--dask", "local:0")


def test_the_design_bar_appears_at_its_first_update():
    import io

    from rich.console import Console

    from stewart.cli.design import progress_bar

    quiet, shown = io.StringIO(), io.StringIO()
    with progress_bar(Console(file=quiet, width=80), True):
        pass  # refused before the study opened: no bar
    with progress_bar(Console(file=shown, width=80), True) as update:
        update(1, 2)
    assert quiet.getvalue() == "" and "1/2" in shown.getvalue()
