"""Run a campaign: expand it, skip the runs already in its dataset, run the rest in batches on
local worker processes or a Dask cluster, write each finished batch as one part file.

The scheduler (``scheduler``, with ``workers``) is one of :data:`stewart._internal.executor.GRAMMAR`:
``processes[:N]`` (a spawned :class:`stewart._internal.executor.ProcessPool`, default: the CPUs this process
may use), ``serial`` (in this process), ``local:N`` (a Dask LocalCluster on 127.0.0.1) or
``tcp://HOST:PORT`` / ``tls://HOST:PORT`` (an existing ``dask.distributed`` scheduler; its workers
need stewart installed, their results come back to this process, which alone writes DIR). The
connection must succeed within ``connect_timeout`` (default :data:`CONNECT_TIMEOUT_S` = 5 s),
before anything is written. ``tcp://`` sends pickles in the clear: use it only on a trusted
network; ``tls://`` takes a :class:`distributed.security.Security` (:func:`tls_security`).

Before anything is created in the output folder, everything is validated: the scheduler (and its
connection), the output path (a folder, new or of this campaign), the campaign, its base and every
run's scenario. A refused campaign leaves the file system as it was.

At most ``2 x workers`` batches are in flight; a batch is in flight from its submission until its
part file is renamed into place. Killed at any moment (even by SIGKILL), a sweep loses at most those
batches: rerun the same command and it computes only the runs missing from the dataset. Pool workers
end when the sweep that started them dies, even by SIGKILL and while they are still starting
(:class:`stewart._internal.executor.ProcessPool`). A batch whose worker died every time it ran it
(:data:`MAX_POOL_BREAKS` breaks, the last one alone) is stored as rows of status ``"error"`` saying
that the worker died, so the sweep always ends. An output folder holds one campaign: a
changed campaign file (anything but ``name`` and ``batch_size``) or a changed base is refused
there.
"""

from __future__ import annotations

import errno
import json
import math
import os
import shutil
import time
import uuid
from contextlib import ExitStack
from pathlib import Path

import pyarrow as pa
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from .. import __version__
from .._internal.executor import (
    CONNECT_TIMEOUT_S,
    MAX_POOL_BREAKS,
    ProcessPool,
    WorkerDied,
    dask_client,
    parse_scheduler,
    tls_security,
)
from .._internal.executor import Reaper as _Reaper  # noqa: F401 (its old name here, which tests use)
from ..errors import StewartError, ValidationError
from ..io.safe import path_kind
from .execute import error_batch, metric_names, run_batch, warm_up
from .expand import Campaign, RunSpec, expand, load_campaign, run_count
from .store import (
    MANIFEST,
    MARKER,
    RunStore,
    check_campaign_entries,
    check_columns,
    marker,
    read_manifest,
    row_schema,
)

__all__ = ["run_campaign", "parse_scheduler", "tls_security", "CONNECT_TIMEOUT_S", "MAX_POOL_BREAKS"]

#: Campaigns of at least this many runs show a bar while their runs are listed.
_LIST_BAR_FROM = 20_000
#: Entries a sweep itself leaves in a folder it created before its manifest was in place.
_OURS = {MARKER, f".{MANIFEST}.tmp"}
#: File-system errors that mean "this folder cannot take the output" (reported, not raised as such).
_DISK_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM, errno.EFBIG}


def _param_types(campaign: Campaign, runs: list[RunSpec]) -> dict[str, pa.DataType]:
    out = {}
    for a in campaign.axes:
        try:
            out[a.path] = pa.array([r.params[a.path] for r in runs]).type
        except (pa.ArrowInvalid, pa.ArrowTypeError):
            raise ValidationError(
                f"axis[{a.index}]", a.path, "values of one type (numbers, strings, booleans or lists of numbers)", campaign.source
            ) from None
    return out


def _manifest(campaign: Campaign, total: int) -> dict:
    return {
        "name": campaign.name,
        "source": campaign.source,
        "digest": campaign.digest,
        "base": str(campaign.base_path),
        "base_hash": campaign.base_hash,
        "controllers": list(campaign.controllers),
        "controller_types": campaign.controller_types,
        "axes": [
            {"path": a.path, "kind": "grid" if a.spec.is_grid else a.spec.distribution, "controller": a.controller}
            for a in campaign.axes
        ],
        "runs": total,
        "draws": campaign.spec.draws,
        "seed": campaign.spec.seed,
        "keep": campaign.spec.keep,
        "tolerances": campaign.spec.tolerances,
        "version": __version__,
    }


def _check_out(out: Path) -> dict | None:
    """Refuse an ``--out`` that cannot be a campaign folder, without touching it; return the
    manifest of the campaign it holds, or None for a new (or empty) folder."""
    try:
        if out.exists() or out.is_symlink():
            if not out.is_dir():
                raise ValidationError("--out", str(out), f"a folder (it is {path_kind(out)}; left untouched)")
            check_campaign_entries(out)  # no link out of the folder is written through, on a resume either
            if (out / MANIFEST).exists():
                return read_manifest(out)
            if any(p.name not in _OURS for p in out.iterdir()):
                raise ValidationError(
                    "--out", str(out), "a new or empty folder, or one of this campaign (no campaign.json in it)"
                )
            return None
        anc = out.parent
        while not anc.exists() and not anc.is_symlink() and anc != anc.parent:
            anc = anc.parent
        if not anc.is_dir():  # a file, or a dangling symlink on the way
            raise ValidationError("--out", str(out), f"a path in a folder ({anc} is {path_kind(anc)})")
    except OSError as err:
        raise ValidationError("--out", str(out), f"a folder stewart can read ({err.strerror or err})") from None
    return None


def _check_same_campaign(out: Path, old: dict | None, campaign: Campaign) -> None:
    if old is not None and old.get("digest") != campaign.digest:
        raise ValidationError(
            "--out",
            str(out),
            f"a folder of this campaign; it holds campaign {old.get('name')!r} "
            "with another file, base or settings (use a new --out, or remove it)",
        )


def _disk_error(out: Path, err: OSError) -> ValidationError | None:
    """A clean message for a folder that cannot take the output (full, read-only, not ours)."""
    code = err.errno
    if code is None:  # pyarrow reports some write errors with the errno only in the text
        code = next((c for c in _DISK_ERRNOS if os.strerror(c) in str(err)), None)
    if code not in _DISK_ERRNOS:
        return None
    where = f" at {err.filename}" if err.filename else ""
    return ValidationError("--out", str(out), f"a folder with room that stewart may write to ({os.strerror(code)}{where})")


def _write_file(path: Path, text: str) -> None:
    """Write ``text`` to a temporary name, then rename it into place."""
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _prepare_out(out: Path, campaign: Campaign, total: int, old: dict | None) -> None:
    """Create the folder, its marker and its manifest (for a new campaign folder); on a write error,
    remove what this call created."""
    if old is not None:
        if not (out / MARKER).exists():  # a folder of an older version: give it the marker
            _write_file(out / MARKER, marker())
        return
    first_new = None
    for p in (out, *out.parents):
        if p.exists():
            break
        first_new = p
    try:
        out.mkdir(parents=True, exist_ok=True)
        _write_file(out / MARKER, marker())
        _write_file(out / MANIFEST, json.dumps(_manifest(campaign, total), indent=2) + "\n")
    except BaseException:
        if first_new is not None:
            shutil.rmtree(first_new, ignore_errors=True)  # only what this sweep just made
        raise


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
        self.store.log(
            event="written",
            session=self.session,
            batch=i,
            part=part.name,
            runs=len(results),
            elapsed_s=round(time.perf_counter() - self.t0, 4),
        )
        if self.bar is not None:
            c = self.counts
            self.bar.update(
                self.task,
                advance=len(results),
                ok=c["completed"],
                failed=c["failed"],
                remaining=c["total"] - c["completed"] - c["failed"],
            )


def _batches(runs: list[RunSpec], size: int) -> list[list[RunSpec]]:
    return [runs[i : i + size] for i in range(0, len(runs), size)]


def _drive_serial(batches, keep, tols, sink) -> None:
    for i, b in enumerate(batches):
        sink.submitted(i, b)
        sink.finished(i, run_batch(b, keep, tols))


def _drive_pool(batches, n, sample, names, keep, tols, sink) -> None:
    """Run the batches on a spawned :class:`stewart._internal.executor.ProcessPool` of ``n`` workers, at most
    ``2 n`` in flight; a batch whose worker died every time becomes rows of status ``"error"``."""

    def broken(lost: list[int]) -> None:
        sink.store.log(event="pool_broken", session=sink.session, batches=lost)

    with ProcessPool(n, initializer=warm_up, initargs=(sample, names)) as pool:
        # run_batch is looked up here, at call time: a test puts a worker-killing one in its place
        jobs = ((batch, keep, tols) for batch in batches)
        for i, rows in pool.run(run_batch, jobs, on_submit=lambda i, args: sink.submitted(i, args[0]), on_break=broken):
            if isinstance(rows, WorkerDied):
                rows = error_batch(batches[i], tols, rows.message.replace("this job", "this batch"))
            sink.finished(i, rows)


def _drive_dask(client, batches, sample, names, keep, tols, sink) -> int:
    """Run the batches on a Dask client; return the number of worker threads it had.

    The client is used explicitly throughout (a ``tcp://`` client is not made the process's
    default one). A worker that dies while running a batch (killed, out of memory) has it run
    again on another worker by the scheduler; a batch that takes its worker down more often than
    the scheduler allows (``distributed.scheduler.allowed-failures``) becomes rows of status
    ``"error"``, as on the process pool. A batch the scheduler cancels (it lost the work, it was
    restarted) ends the sweep with a :class:`StewartError`: the batches already written stay, and a
    rerun computes the rest.
    """
    from distributed import as_completed
    from distributed.client import FutureCancelledError
    from distributed.scheduler import KilledWorker

    client.run(warm_up, sample, names)
    window = 2 * max(1, sum(client.nthreads().values()))
    todo, index = iter(enumerate(batches)), {}

    def submit():
        item = next(todo, None)
        if item is None:
            return None
        sink.submitted(*item)
        fut = client.submit(run_batch, item[1], keep, tols, pure=False)
        index[fut.key] = item
        return fut

    first = [f for f in (submit() for _ in range(window)) if f is not None]
    queue = as_completed(first, loop=client.loop)  # without loop=, it looks for a default client
    for fut in queue:
        i, batch = index.pop(fut.key)
        try:
            rows = fut.result()
        except KilledWorker as err:
            rows = error_batch(batch, tols, f"the worker process died while running this batch ({err})")
        except (FutureCancelledError, OSError) as err:  # the scheduler lost or cancelled the work
            raise StewartError(
                f"the Dask scheduler {client.scheduler.address} did not return a batch ({type(err).__name__}); "
                f"the {sink.counts['computed']} runs computed so far are stored: rerun the same command "
                "to compute the rest"
            ) from None
        sink.finished(i, rows)
        fut.release()
        nxt = submit()
        if nxt is not None:
            queue.add(nxt)
    return window // 2


def run_campaign(
    campaign_path: Path,
    out: Path,
    scheduler: str = "processes",
    workers: int | None = None,
    console: Console | None = None,
    progress: bool = True,
    repair: bool = False,
    security=None,
    connect_timeout: float = CONNECT_TIMEOUT_S,
) -> dict:
    """Run (or resume) a campaign into ``out``.

    Parameters
    ----------
    campaign_path : Path
        The campaign TOML file.
    out : Path
        The output folder (see :mod:`.store`); rerunning into it resumes. It must be a new folder,
        an empty one, or one of this campaign.
    scheduler : str
        ``"processes"``, ``"serial"``, ``"local:N"``, ``"tcp://HOST:PORT"`` or ``"tls://HOST:PORT"``
        (module docstring).
    workers : int, optional
        Size of the process pool (``"processes"`` only).
    console : rich.console.Console, optional
        Where the progress bar goes (default: stderr).
    progress : bool
        Show the progress bar.
    repair : bool
        Move unreadable part files into ``out/corrupt/`` (their runs are computed again) instead
        of refusing the folder.
    security : distributed.security.Security, optional
        For a ``tls://`` scheduler (:func:`tls_security`).
    connect_timeout : float [s]
        How long a ``tcp://`` or ``tls://`` scheduler has to answer.

    Returns
    -------
    dict
        ``total``, ``skipped`` (already in the dataset), ``computed``, ``completed`` and ``failed``
        (over the whole dataset), ``wall_s`` [s], ``workers``, ``batch_size``, ``out``, ``repaired``
        (the part files set aside).

    Raises
    ------
    ValidationError
        For anything refused before the run (nothing is written then), and for an output folder
        that cannot take the results (disk full, read-only), naming the folder.
    """
    t_start = time.perf_counter()
    spec = parse_scheduler(scheduler, workers)
    if security is not None and spec.kind != "address":
        raise ValidationError("--scheduler", scheduler, "tls://HOST:PORT with the TLS options")
    out = Path(out)
    old = _check_out(out)
    campaign = load_campaign(campaign_path)
    runs = _list_runs(campaign, console, progress)
    schema = row_schema(_param_types(campaign, runs), metric_names(campaign.spec.settling))
    _check_same_campaign(out, old, campaign)
    if old is not None:
        check_columns(out, schema)
    with ExitStack() as stack:
        # a remote scheduler must answer before anything is written; a local cluster starts only if there is work
        client = stack.enter_context(dask_client(spec, security, connect_timeout)) if spec.kind == "address" else None
        try:
            _prepare_out(out, campaign, len(runs), old)
            store = RunStore(out, schema)
            stack.callback(store.close)
            return _run(campaign, runs, store, out, spec, client, repair, console, progress, t_start)
        except OSError as err:
            clean = _disk_error(out, err)
            if clean is None:
                raise
            raise clean from None


def _list_runs(campaign: Campaign, console: Console | None, progress: bool) -> list[RunSpec]:
    """:func:`.expand.expand`, with a bar of its own for a campaign long to list (a run's values,
    seed and id take a fraction of a millisecond: minutes for a million runs, before the first
    one is sent)."""
    total = run_count(campaign)
    if not progress or total < _LIST_BAR_FROM:
        return expand(campaign)
    bar = Progress(TextColumn("[bold]listing runs"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                   console=console or Console(stderr=True), transient=True)
    with bar:
        task = bar.add_task("listing", total=total)
        return expand(campaign, progress=lambda n: bar.update(task, completed=n))


def _run(campaign, runs, store, out, spec, client, repair, console, progress, t_start) -> dict:
    done = store.finished(repair=repair)
    wanted = {r.run_id for r in runs}
    pending = [r for r in runs if r.run_id not in done]
    ok = sum(s == "completed" for rid, s in done.items() if rid in wanted)
    counts = {"total": len(runs), "completed": ok, "failed": len(runs) - len(pending) - ok, "computed": 0}
    n_workers = spec.workers if spec.kind != "address" else max(1, sum(client.nthreads().values()))
    size = campaign.spec.batch_size or max(1, min(16, math.ceil(len(pending) / (4 * n_workers))))
    batches = _batches(pending, size)
    session = uuid.uuid4().hex[:12]
    store.log(
        event="start",
        session=session,
        pid=os.getpid(),
        scheduler=spec.text,
        total=len(runs),
        pending=len(pending),
        batch_size=size,
        time=time.time(),
    )
    console = console or Console(stderr=True)
    bar = Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("done {task.fields[ok]}  failed {task.fields[failed]}  remaining {task.fields[remaining]}"),
        TimeElapsedColumn(),
        TextColumn("ETA"),
        TimeRemainingColumn(),
        console=console,
        disable=not progress,
    )
    with bar:
        task = bar.add_task(
            campaign.name,
            total=len(runs),
            completed=len(runs) - len(pending),
            ok=counts["completed"],
            failed=counts["failed"],
            remaining=len(pending),
        )
        sink = _Sink(store, session, bar, task, counts)
        sample, names = (pending[0].scenario, campaign.controllers) if pending else (None, ())
        keep, tols = campaign.spec.keep, campaign.spec.settling
        if not batches:
            pass
        elif spec.kind == "serial":
            _drive_serial(batches, keep, tols, sink)
        elif spec.kind == "processes":
            _drive_pool(batches, n_workers, sample, names, keep, tols, sink)
        elif spec.kind == "local":
            with dask_client(spec) as local:
                _drive_dask(local, batches, sample, names, keep, tols, sink)
        else:
            n_workers = _drive_dask(client, batches, sample, names, keep, tols, sink)
    wall = time.perf_counter() - t_start
    store.log(event="end", session=session, computed=counts["computed"], wall_s=round(wall, 4))
    return {
        "name": campaign.name,
        "out": str(out),
        "total": len(runs),
        "skipped": len(runs) - len(pending),
        "computed": counts["computed"],
        "completed": counts["completed"],
        "failed": counts["failed"],
        "wall_s": wall,
        "workers": n_workers,
        "batch_size": size,
        "scheduler": spec.text,
        "repaired": [str(new) for _, new in store.repaired],
    }
