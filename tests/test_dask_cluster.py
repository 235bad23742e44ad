"""`stewart sweep --scheduler tcp://` and `stewart design --scheduler tcp://` on a real Dask cluster: a
`dask scheduler` and a `dask worker` (under its nanny) started by this file on 127.0.0.1, with a
free port, and stopped at the end. A worker killed in the middle of a campaign, then the sweep
killed and resumed: the dataset ends with the rows of a run that was never interrupted."""

from __future__ import annotations

import contextlib
import json
import os
import re
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from test_campaign import _campaign
from test_design import short_scenario_file
from test_design_cli import _complete
from typer.testing import CliRunner

from stewart.campaign import read_runs, run_campaign
from stewart.cli import app

pytestmark = [pytest.mark.slow, pytest.mark.subprocess]

#: Seconds the scheduler and the worker get to start (imports on a loaded two-core machine).
START_WITHIN = 120.0


def _grid(runs: int) -> str:
    """A campaign body of ``runs`` TCAC runs, one per batch (so that a part file is one run)."""
    return (
        'controllers = ["TCAC"]\nbatch_size = 1\nseed = 2\n[[axis]]\npath = "controller.TCAC.LP2"\n'
        f"values = {[2.5e4 + 1e3 * i for i in range(runs)]}\n"
    )


@dataclass
class Cluster:
    address: str
    scheduler: subprocess.Popen
    nanny: subprocess.Popen

    def client(self):
        from distributed import Client

        return Client(self.address, timeout=30, set_as_default=False)

    def worker_pids(self) -> list[int]:
        """The worker processes (the nanny's children) that answer, once one is connected. A worker
        just killed may still be listed by the scheduler for a moment: it does not answer, and is left out."""
        with self.client() as client:
            client.wait_for_workers(1, timeout=START_WITHIN)
            return sorted(client.run(os.getpid, on_error="ignore").values())


def _stop(proc: subprocess.Popen) -> None:
    """End a service this file started, with what it started (its own process group)."""
    if proc.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            pass
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGKILL)  # whatever of the group is left (the nanny's worker)
    proc.wait()


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    folder = tmp_path_factory.mktemp("dask")
    info = folder / "scheduler.json"
    logs = {name: open(folder / f"{name}.log", "wb") for name in ("scheduler", "worker")}
    common = dict(stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, start_new_session=True, cwd=folder)
    scheduler = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "distributed.cli.dask_scheduler",
            "--host",
            "127.0.0.1",
            "--port",
            "0",
            "--no-dashboard",
            "--scheduler-file",
            str(info),
        ],
        stderr=logs["scheduler"],
        **common,
    )
    nanny = None
    try:
        deadline = time.monotonic() + START_WITHIN
        while not (info.exists() and info.stat().st_size):
            assert scheduler.poll() is None and time.monotonic() < deadline, (folder / "scheduler.log").read_text()
            time.sleep(0.1)
        address = json.loads(info.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        # one worker process, one thread, under a nanny (which starts it again when it dies); it
        # ends by itself 60 s after losing the scheduler
        nanny = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "distributed.cli.dask_worker",
                address,
                "--nthreads",
                "1",
                "--nworkers",
                "1",
                "--no-dashboard",
                "--death-timeout",
                "60",
                "--local-directory",
                str(folder / "worker"),
            ],
            stderr=logs["worker"],
            **common,
        )
        found = Cluster(address, scheduler, nanny)
        assert len(found.worker_pids()) == 1
        yield found
    finally:
        for proc in (nanny, scheduler):
            if proc is not None:
                _stop(proc)
        for fh in logs.values():
            fh.close()


def _rows_equal_serial(tmp_path: Path, camp: Path, out: Path) -> None:
    ref = run_campaign(camp, tmp_path / "ref", scheduler="serial", progress=False)
    got = read_runs(out)
    assert got.num_rows == ref["total"] and got.equals(read_runs(tmp_path / "ref"))
    parts = [pq.read_table(p, columns=["run_id"]) for p in (out / "runs").glob("part-*.parquet")]
    assert sum(t.num_rows for t in parts) == ref["total"]  # no run stored twice


def test_sweep_through_a_real_scheduler_gives_the_rows_of_a_serial_run(cluster, tmp_path):
    """Before the fix: `ValueError: No clients found` (the client was not used explicitly)."""
    camp = _campaign(tmp_path, _grid(4), T=0.02)
    out = tmp_path / "out"
    res = CliRunner().invoke(app, ["sweep", str(camp), "--out", str(out), "--scheduler", cluster.address, "--no-progress"])
    assert res.exit_code == 0, res.output
    assert "4 computed" in " ".join(res.output.split())
    _rows_equal_serial(tmp_path, camp, out)


def test_design_through_a_real_scheduler_runs_its_trials_on_the_shared_storage(cluster, tmp_path):
    # --scheduler, as on sweep; its older name --dask reaches the same code (test_design_cli runs it on local:1)
    option, trials = "--scheduler", 2
    path = short_scenario_file(tmp_path, duration=0.1, move=0.02)
    res = CliRunner().invoke(
        app,
        [
            "design",
            str(path),
            "--controller",
            "AC",
            "--out",
            str(tmp_path / "out"),
            "--trials",
            str(trials),
            "--draws",
            "0",
            option,
            cluster.address,
            "--no-progress",
        ],
    )
    assert res.exit_code in (0, 3), res.output  # 3: no trial certified (the verdict, not a failure)
    assert f"{trials} trials ({trials} new)" in " ".join(res.output.split())
    assert _complete(tmp_path / "out.optuna.db") == trials
    assert (tmp_path / "out" / "trials.csv").is_file()


def test_the_cluster_refuses_workers_and_reproduce_says_it_runs_on_this_machine(cluster, tmp_path):
    """A live address is still refused where it cannot be used, before anything is written."""
    for args, option in (
        (["sweep", str(_campaign(tmp_path, _grid(1), T=0.02)), "--out", str(tmp_path / "o"), "--workers", "2"], "--workers"),
        (["reproduce", "--out", str(tmp_path / "r")], "--scheduler"),
    ):
        res = CliRunner().invoke(app, [*args, "--scheduler", cluster.address])
        lines = [line for line in res.output.splitlines() if line.strip()]
        assert res.exit_code == 2 and len(lines) == 1 and lines[0].startswith("error:") and option in lines[0], res.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.toml"]


def test_a_worker_killed_mid_campaign_then_the_sweep_killed_and_resumed_gives_the_uninterrupted_rows(cluster, tmp_path):
    total = 60
    camp = _campaign(tmp_path, _grid(total), T=0.02)
    out = tmp_path / "out"
    cmd = [
        sys.executable,
        "-m",
        "stewart.cli",
        "sweep",
        str(camp),
        "--out",
        str(out),
        "--scheduler",
        cluster.address,
        "--no-progress",
    ]
    parts = out / "runs"

    def written() -> int:
        return len(list(parts.glob("part-*.parquet"))) if parts.is_dir() else 0

    (old_worker,) = cluster.worker_pids()
    with open(tmp_path / "sweep.log", "wb") as log:
        sweep = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=log, start_new_session=True)
    try:

        def wait_for(what: str, condition) -> None:
            deadline = time.monotonic() + START_WITHIN
            while not condition():
                assert sweep.poll() is None, f"the sweep ended before {what}: " + (tmp_path / "sweep.log").read_text()
                assert time.monotonic() < deadline, f"not {what} in time"
                time.sleep(0.01)

        wait_for("writing a part file", lambda: written() > 0)
        os.kill(old_worker, signal.SIGKILL)  # the nanny starts another worker; the scheduler reruns its batch
        before = written()
        wait_for("writing a part file with the new worker", lambda: written() > before)
        wait_for("the nanny's new worker answering", lambda: cluster.worker_pids() not in ([], [old_worker]))
        os.kill(sweep.pid, signal.SIGKILL)
        sweep.wait(timeout=10)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(sweep.pid, signal.SIGKILL)
        sweep.wait()
    at_kill = set(read_runs(out).column("run_id").to_pylist())
    assert 0 < len(at_kill) < total, "the sweep was killed too late to test a resume"

    res = CliRunner().invoke(app, ["sweep", str(camp), "--out", str(out), "--scheduler", cluster.address, "--no-progress"])
    assert res.exit_code == 0, res.output
    m = re.search(r"(\d+) already done, (\d+) computed", " ".join(res.output.split()))
    assert m and (int(m.group(1)), int(m.group(2))) == (len(at_kill), total - len(at_kill)), res.output
    _rows_equal_serial(tmp_path, camp, out)
