"""The reproduction's runs, on every core: each job simulates one controller of one scenario and
writes its table as ``runs/<folder>/<controller>.csv``; each folder gets a ``status.json``.

The variants of :mod:`stewart.reproduce.runs`, the gain grid of
:mod:`stewart.reproduce.sensitivity` and the certificates of :mod:`stewart.reproduce.certified`
go through the same pool, so that both cores stay busy to the last run.
"""

from __future__ import annotations

import contextlib
import json
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from .._internal.executor import raise_if_died
from ..simulation import Scenario

__all__ = ["RunJob", "expected_cost", "run_in_pool", "run_jobs"]


@dataclass(frozen=True, eq=False)
class RunJob:
    """One run: ``controller`` of ``scenario``, its table written to ``runs/<folder>/<controller>.csv``."""

    folder: str  #: relative to ``runs/``, e.g. "paper" or "sensitivity/Gamma5_eps500_LP1"
    scenario: Scenario
    controller: str
    #: the table's columns to keep (in this order); None: every column
    columns: tuple[str, ...] | None = None

    def execute(self, runs_dir: Path) -> dict:
        """Simulate and write the table; the status entry."""
        from ..io import write_table
        from ..simulation import simulate
        res = simulate(self.scenario, self.controller)
        table = res.table if self.columns is None else {c: res.table[c] for c in self.columns}
        write_table(table, runs_dir / self.folder / f"{self.controller}.csv")
        return {"status": res.status, "message": res.message, **res.meta}


def expected_cost(job: RunJob) -> tuple[bool, bool, float]:
    """A sort key of a run's cost, to queue the longest runs first: an adaptive-step integrator
    before the fixed-step RK4 (its cost is set by the tolerance, not by the steps, and is the
    largest: the reproduction's DOP853 run costs some ten times its RK4 twin), then another
    engine than the analytic plant (MuJoCo's steps are dearer), then the number of control
    periods ``duration / control_period``."""
    sc = job.scenario
    return sc.integrator != "rk4", sc.engine != "analytic", sc.duration / sc.control_period


def _execute(job, directory: Path) -> dict:
    """Module level, so that the pool can pickle it: any job with ``execute(directory) -> dict``."""
    return job.execute(directory)


def run_in_pool(work: Callable, jobs: list[tuple], workers: int | None = None) -> Iterator[tuple[int, object]]:
    """Yield ``(i, work(*jobs[i]))`` as the jobs finish, on ``workers`` processes (default: every
    core; 1: in this process). The workers are forked (:class:`stewart._internal.executor.ProcessPool`), so
    they start with the numba kernels already compiled in this process's memory.

    ``work`` must be a module-level function (the jobs are pickled to the workers). The workers
    die with this process, even by SIGKILL. If this generator is closed before the last result
    (an interrupt, SIGTERM, an error: close it with ``contextlib.closing``), the pool is stopped
    at once, running jobs included, so that no worker is left writing into a folder that is
    being removed. A job whose worker died every time it ran it is a :class:`stewart._internal.executor.WorkerDied`
    result.
    """
    import multiprocessing
    import os

    from .._internal.executor import ProcessPool
    workers = min(workers or os.cpu_count() or 1, len(jobs))
    if workers < 2 or "fork" not in multiprocessing.get_all_start_methods():
        for i, args in enumerate(jobs):
            yield i, work(*args)
        return
    # every job queued at once, in the order given: the long certificates first keep both cores busy
    with ProcessPool(workers, start="fork") as pool:
        yield from pool.run(work, jobs, window=len(jobs))


def run_jobs(jobs: list[RunJob], runs_dir: Path,
             on_result: Callable[[object, dict], None] | None = None,
             certificates: Sequence = (), certificate_dir: Path | None = None,
             workers: int | None = None) -> dict[str, dict[str, dict]]:
    """Run every job on every core; write the tables and each folder's ``status.json``.

    Parameters
    ----------
    jobs : list of RunJob
        Controller names unique within a folder; the folders must not exist yet.
    runs_dir : Path
        The ``runs/`` folder.
    on_result : callable, optional
        ``on_result(job, entry)``, called in this process as each run (or certificate) finishes.
    certificates : sequence of CertifyJob
        Certificates to compute in the same pool (:class:`stewart.reproduce.certified.CertifyJob`),
        each written into ``certificate_dir`` (created here). They are queued first: each takes
        far longer than a run, and the short runs fill the other core meanwhile.
    workers : int, optional
        Worker processes (default: every core; 1: in this process).

    Returns
    -------
    dict
        folder -> controller -> status entry (``status``, ``message`` and the run's metadata),
        controllers in the order of ``jobs``, whatever order the runs finished in.
    """
    order: dict[str, list[str]] = {}
    for job in jobs:
        order.setdefault(job.folder, []).append(job.controller)
    for folder in order:
        (runs_dir / folder).mkdir(parents=True)
    if certificates:
        Path(certificate_dir).mkdir(parents=True)
    done: dict[str, dict[str, dict]] = {folder: {} for folder in order}
    # The longest jobs first (certificates, then the runs by expected cost), so that no long run
    # starts last and leaves the other cores idle while it finishes; the outputs do not depend on
    # the order the jobs run in.
    work = [(c, Path(certificate_dir)) for c in certificates] + \
        [(job, runs_dir) for job in sorted(jobs, key=expected_cost, reverse=True)]
    # closing(): an exception raised here, between two results, stops the pool before the
    # caller's temporary folder is removed.
    with contextlib.closing(run_in_pool(_execute, work, workers)) as finished:
        for i, entry in finished:
            job = work[i][0]
            where = f"{job.folder}/{job.controller}" if isinstance(job, RunJob) else f"the certificate of {job.controller}"
            entry = raise_if_died(entry, where)
            if isinstance(job, RunJob):
                done[job.folder][job.controller] = entry
            if on_result:
                on_result(job, entry)
    status = {folder: {name: done[folder][name] for name in names} for folder, names in order.items()}
    for folder, entries in status.items():
        (runs_dir / folder / "status.json").write_text(json.dumps(entries, indent=2) + "\n", encoding="utf-8")
    return status
