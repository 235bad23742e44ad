"""Run a campaign: expand it, skip the runs already in its dataset, run the rest in batches on
local worker processes or a Dask cluster, write each finished batch as one part file.

Schedulers (``scheduler``):

* ``"processes"`` (default): a :class:`concurrent.futures.ProcessPoolExecutor` of ``workers``
  spawned processes (default: the CPUs this process may use);
* ``"local:N"``: a ``dask.distributed.LocalCluster`` of N single-threaded worker processes bound
  to 127.0.0.1;
* ``"tcp://HOST:PORT"`` (or ``tls://``): an existing ``dask.distributed`` scheduler; its workers
  need stewart installed. Their results come back to this process, which alone writes DIR;
* ``"serial"``: in this process (debugging).

At most ``2 x workers`` batches are in flight; a batch is in flight from its submission until its
part file is renamed into place. Killed at any moment (even by SIGKILL), a sweep loses at most those
batches: rerun the same command and it computes only the runs missing from the dataset. Pool workers
end themselves when the sweep that started them dies. An output folder holds one campaign: a
changed campaign file (anything but ``name`` and ``batch_size``) or a changed base is refused
there.
"""

from __future__ import annotations

import json
import math
import os
import time
import uuid
from pathlib import Path

import pyarrow as pa
from rich.console import Console
from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn,
                           TimeRemainingColumn)

from .. import __version__
from ..errors import ValidationError
from .execute import metric_names, run_batch, warm_up
from .expand import Campaign, RunSpec, expand, load_campaign
from .store import MANIFEST, RunStore, row_schema

__all__ = ["run_campaign", "parse_scheduler"]


def parse_scheduler(scheduler: str, workers: int | None) -> tuple[str, int | str | None]:
    """``("processes", n) | ("serial", 1) | ("local", n) | ("address", "tcp://...")``."""
    if workers is not None and workers < 1:
        raise ValidationError("--workers", workers, "at least 1")
    if scheduler in ("processes", "serial"):
        if scheduler == "serial":
            return scheduler, 1
        return scheduler, workers or len(os.sched_getaffinity(0))
    if scheduler.startswith("local:"):
        n = scheduler.split(":", 1)[1]
        if not n.isdigit() or int(n) < 1:
            raise ValidationError("--scheduler", scheduler, "local:N with N >= 1 workers")
        return "local", int(n)
    if scheduler.startswith(("tcp://", "tls://")):
        return "address", scheduler
    raise ValidationError("--scheduler", scheduler, "processes, serial, local:N or tcp://HOST:PORT")


def _param_types(campaign: Campaign, runs: list[RunSpec]) -> dict[str, pa.DataType]:
    out = {}
    for a in campaign.axes:
        try:
            out[a.path] = pa.array([r.params[a.path] for r in runs]).type
        except (pa.ArrowInvalid, pa.ArrowTypeError):
            raise ValidationError(f"axis[{a.index}]", a.path, "values of one type (numbers, strings, booleans or lists of numbers)",
                                  campaign.source) from None
    return out


def _manifest(campaign: Campaign, total: int) -> dict:
    return {"name": campaign.name, "source": campaign.source, "digest": campaign.digest,
            "base": str(campaign.base_path), "base_hash": campaign.base_hash,
            "controllers": list(campaign.controllers), "controller_types": campaign.controller_types,
            "axes": [{"path": a.path, "kind": "grid" if a.spec.is_grid else a.spec.distribution,
                      "controller": a.controller} for a in campaign.axes],
            "runs": total, "draws": campaign.spec.draws, "seed": campaign.spec.seed,
            "keep": campaign.spec.keep, "tolerances": campaign.spec.tolerances, "version": __version__}


def _prepare_out(out: Path, campaign: Campaign, total: int) -> None:
    path = out / MANIFEST
    if path.is_file():
        old = json.loads(path.read_text())
        if old.get("digest") != campaign.digest:
            raise ValidationError("--out", str(out), f"a folder of this campaign; it holds campaign {old.get('name')!r} "
                                  "with another file, base or settings (use a new --out, or remove it)")
        return
    if out.exists() and any(out.iterdir()):
        raise ValidationError("--out", str(out), "a new or empty folder, or one of this campaign (no campaign.json in it)")
    out.mkdir(parents=True, exist_ok=True)
    tmp = out / f".{MANIFEST}.tmp"
    tmp.write_text(json.dumps(_manifest(campaign, total), indent=2) + "\n")
    os.replace(tmp, path)


class _Sink:
    """Receives finished batches: writes trajectories then the part file, logs, advances the bar."""

    def __init__(self, store: RunStore, session: str, bar: Progress | None, task, counts: dict):
        self.store, self.session, self.bar, self.task, self.counts = store, session, bar, task, counts
        self.t0 = time.perf_counter()

    def submitted(self, i: int, batch: list[RunSpec]) -> None:
        self.store.log(event="submit", session=self.session, batch=i, runs=[r.run_id for r in batch])

    def finished(self, i: int, results) -> None:
        for row, table in results:
            if table is not None:
                self.store.write_trajectory(row["trajectory"], table)
        part = self.store.write_batch([row for row, _ in results])
        ok = sum(row["status"] == "completed" for row, _ in results)
        self.counts["completed"] += ok
        self.counts["failed"] += len(results) - ok
        self.counts["computed"] += len(results)
        self.store.log(event="written", session=self.session, batch=i, part=part.name, runs=len(results),
                       elapsed_s=round(time.perf_counter() - self.t0, 4))
        if self.bar is not None:
            c = self.counts
            self.bar.update(self.task, advance=len(results), ok=c["completed"], failed=c["failed"],
                            remaining=c["total"] - c["completed"] - c["failed"])


def _batches(runs: list[RunSpec], size: int) -> list[list[RunSpec]]:
    return [runs[i:i + size] for i in range(0, len(runs), size)]


def _drive_serial(batches, keep, tols, sink) -> None:
    for i, b in enumerate(batches):
        sink.submitted(i, b)
        sink.finished(i, run_batch(b, keep, tols))


def _drive_pool(batches, n, sample, names, keep, tols, sink) -> None:
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    pool = ProcessPoolExecutor(n, mp_context=mp.get_context("spawn"), initializer=warm_up,
                               initargs=(sample, names, True))
    todo, inflight = iter(enumerate(batches)), {}
    try:
        while True:
            while len(inflight) < 2 * n and (item := next(todo, None)) is not None:
                sink.submitted(*item)
                inflight[pool.submit(run_batch, item[1], keep, tols)] = item[0]
            if not inflight:
                break
            done, _ = wait(inflight, return_when=FIRST_COMPLETED)
            for f in done:
                sink.finished(inflight.pop(f), f.result())
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _drive_dask(client, batches, sample, names, keep, tols, sink) -> int:
    """Run the batches on a Dask client; return the number of worker threads it had."""
    from distributed import as_completed
    client.run(warm_up, sample, names)
    window = 2 * max(1, sum(client.nthreads().values()))
    todo, index = iter(enumerate(batches)), {}

    def submit():
        item = next(todo, None)
        if item is None:
            return None
        sink.submitted(*item)
        fut = client.submit(run_batch, item[1], keep, tols, pure=False)
        index[fut.key] = item[0]
        return fut
    first = [f for f in (submit() for _ in range(window)) if f is not None]
    queue = as_completed(first)
    for fut in queue:
        sink.finished(index.pop(fut.key), fut.result())
        fut.release()
        nxt = submit()
        if nxt is not None:
            queue.add(nxt)
    return window // 2


def run_campaign(campaign_path: Path, out: Path, scheduler: str = "processes", workers: int | None = None,
                 console: Console | None = None, progress: bool = True) -> dict:
    """Run (or resume) a campaign into ``out``.

    Parameters
    ----------
    campaign_path : Path
        The campaign TOML file.
    out : Path
        The output folder (see :mod:`.store`); rerunning into it resumes.
    scheduler : str
        ``"processes"``, ``"serial"``, ``"local:N"`` or ``"tcp://HOST:PORT"`` (module docstring).
    workers : int, optional
        Size of the process pool (``"processes"`` only).
    console : rich.console.Console, optional
        Where the progress bar goes (default: stderr).
    progress : bool
        Show the progress bar.

    Returns
    -------
    dict
        ``total``, ``skipped`` (already in the dataset), ``computed``, ``completed`` and ``failed``
        (over the whole dataset), ``wall_s`` [s], ``workers``, ``batch_size``, ``out``.
    """
    t_start = time.perf_counter()
    kind, arg = parse_scheduler(scheduler, workers)
    campaign = load_campaign(campaign_path)
    runs = expand(campaign)
    out = Path(out)
    _prepare_out(out, campaign, len(runs))
    store = RunStore(out, row_schema(_param_types(campaign, runs), metric_names(campaign.spec.tolerances)))
    try:
        done = store.finished()
        wanted = {r.run_id for r in runs}
        pending = [r for r in runs if r.run_id not in done]
        ok = sum(s == "completed" for rid, s in done.items() if rid in wanted)
        counts = {"total": len(runs), "completed": ok, "failed": len(runs) - len(pending) - ok, "computed": 0}
        n_workers = arg if kind in ("processes", "local", "serial") else None  # a cluster's: known once connected
        size = campaign.spec.batch_size or max(1, min(16, math.ceil(len(pending) / (4 * (n_workers or 1)))))
        batches = _batches(pending, size)
        session = uuid.uuid4().hex[:12]
        store.log(event="start", session=session, pid=os.getpid(), scheduler=scheduler, total=len(runs),
                  pending=len(pending), batch_size=size, time=time.time())
        console = console or Console(stderr=True)
        bar = Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                       TextColumn("done {task.fields[ok]}  failed {task.fields[failed]}  remaining {task.fields[remaining]}"),
                       TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(), console=console,
                       disable=not progress)
        with bar:
            task = bar.add_task(campaign.name, total=len(runs), completed=len(runs) - len(pending), ok=counts["completed"],
                                failed=counts["failed"], remaining=len(pending))
            sink = _Sink(store, session, bar, task, counts)
            sample, names = (pending[0].scenario, campaign.controllers) if pending else (None, ())
            tols = campaign.spec.tolerances
            if not batches:
                pass
            elif kind == "serial":
                _drive_serial(batches, campaign.spec.keep, tols, sink)
            elif kind == "processes":
                _drive_pool(batches, n_workers, sample, names, campaign.spec.keep, tols, sink)
            else:
                n_workers = _with_dask(kind, arg, batches, sample, names, campaign.spec.keep, tols, sink)
        wall = time.perf_counter() - t_start
        store.log(event="end", session=session, computed=counts["computed"], wall_s=round(wall, 4))
    finally:
        store.close()
    return {"name": campaign.name, "out": str(out), "total": len(runs), "skipped": len(runs) - len(pending),
            "computed": counts["computed"], "completed": counts["completed"], "failed": counts["failed"],
            "wall_s": wall, "workers": n_workers, "batch_size": size, "scheduler": scheduler}


def _with_dask(kind, arg, batches, sample, names, keep, tols, sink) -> int:
    import logging

    from distributed import Client, LocalCluster
    if kind == "local":
        with LocalCluster(n_workers=arg, threads_per_worker=1, processes=True, host="127.0.0.1",
                          dashboard_address=None, silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
            return _drive_dask(client, batches, sample, names, keep, tols, sink)
    with Client(arg) as client:
        return _drive_dask(client, batches, sample, names, keep, tols, sink)
