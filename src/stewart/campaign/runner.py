"""Run a campaign: expand it, skip the runs already in its dataset, run the rest in batches on
local worker processes or a Dask cluster, write each finished batch as one part file.

Schedulers (``scheduler``):

* ``"processes"`` (default): a :class:`concurrent.futures.ProcessPoolExecutor` of ``workers``
  spawned processes (default: the CPUs this process may use);
* ``"local:N"``: a ``dask.distributed.LocalCluster`` of N single-threaded worker processes bound
  to 127.0.0.1;
* ``"tcp://HOST:PORT"`` (or ``tls://``): an existing ``dask.distributed`` scheduler; its workers
  need stewart installed. Their results come back to this process, which alone writes DIR. The
  connection must succeed within ``connect_timeout`` (default :data:`CONNECT_TIMEOUT_S` = 5 s),
  before anything is written. ``tcp://`` sends pickles in the clear: use it only on a trusted
  network; ``tls://`` takes a :class:`distributed.security.Security` (:func:`tls_security`);
* ``"serial"``: in this process (debugging).

Before anything is created in the output folder, everything is validated: the scheduler (and its
connection), the output path (a folder, new or of this campaign), the campaign, its base and every
run's scenario. A refused campaign leaves the file system as it was.

At most ``2 x workers`` batches are in flight; a batch is in flight from its submission until its
part file is renamed into place. Killed at any moment (even by SIGKILL), a sweep loses at most those
batches: rerun the same command and it computes only the runs missing from the dataset. Pool workers
end when the sweep that started them dies, even by SIGKILL and while they are still starting: they
are given its pid, and a forked watchdog (:class:`_Reaper`) kills them at once. A pool worker that
dies (killed, out of memory, a crash in native code) breaks the pool: the batches in flight are run
again, one at a time, on a fresh pool, and a batch that breaks a pool again while alone
(:data:`MAX_POOL_BREAKS` breaks in all) is stored as rows of status ``"error"`` saying that the
worker died, so the sweep always ends. An output folder holds one campaign: a
changed campaign file (anything but ``name`` and ``batch_size``) or a changed base is refused
there.
"""

from __future__ import annotations

import contextlib
import errno
import json
import math
import os
import shutil
import signal
import time
import uuid
from collections import deque
from contextlib import ExitStack
from pathlib import Path

import pyarrow as pa
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from .. import __version__
from .._proc import terminate_pool
from ..errors import StewartError, ValidationError
from ..io.safe import path_kind
from .execute import error_batch, metric_names, run_batch, warm_up
from .expand import Campaign, RunSpec, expand, load_campaign, run_count
from .store import MANIFEST, MARKER, RunStore, check_campaign_entries, marker, read_manifest, row_schema

__all__ = ["run_campaign", "parse_scheduler", "tls_security", "CONNECT_TIMEOUT_S", "MAX_POOL_BREAKS"]

#: Seconds to wait for a Dask scheduler (``tcp://``, ``tls://``) to answer before giving up.
CONNECT_TIMEOUT_S = 5.0
#: Pool breaks a batch may be in flight for; at this count (the last one alone) its runs are errors.
MAX_POOL_BREAKS = 2
#: Campaigns of at least this many runs show a bar while their runs are listed.
_LIST_BAR_FROM = 20_000
#: Entries a sweep itself leaves in a folder it created before its manifest was in place.
_OURS = {MARKER, f".{MANIFEST}.tmp"}
#: File-system errors that mean "this folder cannot take the output" (reported, not raised as such).
_DISK_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM, errno.EFBIG}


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
    if scheduler.startswith(("tcp://", "tls://")) and len(scheduler) > len("tcp://"):
        return "address", scheduler
    raise ValidationError("--scheduler", scheduler, "processes, serial, local:N, tcp://HOST:PORT or tls://HOST:PORT")


def tls_security(scheduler: str, ca_file: Path | None = None, cert: Path | None = None, key: Path | None = None):
    """The :class:`distributed.security.Security` of a ``tls://`` scheduler, or None without options.

    Parameters
    ----------
    scheduler : str
        The ``--scheduler`` value; the options are refused unless it is ``tls://...``.
    ca_file, cert, key : Path, optional
        PEM files: the certificate authority that signed the scheduler's certificate, this
        client's certificate and its private key (``key`` needs ``cert``; ``cert`` may hold both).
    """
    given = {"--tls-ca-file": ca_file, "--tls-cert": cert, "--tls-key": key}
    given = {k: Path(v) for k, v in given.items() if v is not None}
    if not given:
        return None
    if not scheduler.startswith("tls://"):
        opt = next(iter(given))
        raise ValidationError(opt, str(given[opt]), "only with --scheduler tls://HOST:PORT")
    for opt, path in given.items():
        if not path.is_file() or not os.access(path, os.R_OK):
            raise ValidationError(opt, str(path), "a readable PEM file")
    if key is not None and cert is None:
        raise ValidationError("--tls-key", str(key), "together with --tls-cert (the certificate of this key)")
    from distributed.security import Security

    try:
        return Security(
            tls_ca_file=given.get("--tls-ca-file") and str(given["--tls-ca-file"]),
            tls_client_cert=cert and str(cert),
            tls_client_key=key and str(key),
            require_encryption=True,
        )
    except Exception as err:  # noqa: BLE001 (a bad PEM file is reported, whatever ssl raises)
        raise ValidationError("--tls-cert", str(cert), f"a certificate and key TLS accepts ({err})") from None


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


def _connect(address: str, security, timeout: float):
    """A Dask client of ``address``, or a ValidationError within about ``timeout`` seconds."""
    from distributed import Client

    try:
        return Client(address, timeout=timeout, security=security, set_as_default=False)
    except Exception as err:  # noqa: BLE001 (refused, timed out, TLS refused: the scheduler is not usable)
        text = str(err).splitlines()[0] if str(err) else ""
        raise ValidationError(
            "--scheduler", address, f"a Dask scheduler that answers within {timeout:g} s ({type(err).__name__}: {text})"
        ) from None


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


class _Reaper:
    """A forked watchdog that kills this sweep's pool workers the moment the sweep dies.

    Workers are told the sweep's pid (:func:`stewart._proc.die_with_parent` in
    :func:`.execute.warm_up`), but a worker can only act on it once its start-up imports are done,
    which on a busy machine takes many seconds. The watchdog needs no imports: it blocks reading a
    pipe that only the sweep writes, and at end of file (the sweep is gone, even by SIGKILL) it
    sends SIGKILL to every worker pid it was given. A sweep that ends normally says ``done`` first.
    """

    def __init__(self):
        read_end, self._write = os.pipe()
        self.pid = os.fork()
        if self.pid == 0:  # the watchdog: only os calls from here on, then _exit
            try:
                # Ctrl-C and SIGTERM to the process group are the sweep's to handle: a forked copy
                # that raised them would unwind the sweep's own stack a second time.
                signal.signal(signal.SIGINT, signal.SIG_IGN)
                signal.signal(signal.SIGTERM, signal.SIG_IGN)
                os.close(self._write)
                pids, buf, done = set(), b"", False
                while chunk := os.read(read_end, 4096):
                    buf += chunk
                    *lines, buf = buf.split(b"\n")
                    done = done or b"done" in lines
                    for x in lines:  # "+pid": a worker started; "-pid": it is gone, forget it
                        if x[:1] in (b"+", b"-") and x[1:].isdigit():
                            (pids.add if x[:1] == b"+" else pids.discard)(int(x[1:]))
                if not done:
                    for pid in pids:
                        try:
                            os.kill(pid, 9)
                        except OSError:
                            pass
            finally:
                os._exit(0)
        os.close(read_end)
        self._sent = set()

    def watch(self, pool) -> None:
        """Tell the watchdog about the pool's workers started since the last call."""
        new = set(getattr(pool, "_processes", None) or {}) - self._sent  # pid -> Process (CPython's executor)
        if new:
            self._send("".join(f"+{pid}\n" for pid in new))
            self._sent |= new

    def forget(self) -> None:
        """The pool told about so far is shut down: its pids may be reused, never kill them."""
        if self._sent:
            self._send("".join(f"-{pid}\n" for pid in self._sent))
            self._sent = set()

    def _send(self, text: str) -> None:
        try:
            os.write(self._write, text.encode())
        except BrokenPipeError:  # the watchdog is gone: nothing left to tell it
            pass

    def close(self) -> None:
        try:
            self._send("done\n")
        finally:
            os.close(self._write)
            with contextlib.suppress(ChildProcessError):  # already reaped
                os.waitpid(self.pid, 0)


def _drive_pool(batches, n, sample, names, keep, tols, sink) -> None:
    """Run the batches on a spawned process pool, at most ``2 n`` in flight; survive dead workers.

    When a worker dies the pool is broken and every batch in flight is lost with it. They are run
    again on a fresh pool one at a time (so that a death names its batch); a batch lost
    :data:`MAX_POOL_BREAKS` times, the last time alone, becomes rows of status ``"error"``.
    """
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    ctx = mp.get_context("spawn")

    def new_pool():
        # the pid is passed, not read in the worker: a worker still importing when the sweep is
        # killed would otherwise read the pid of its new parent and never end
        return ProcessPoolExecutor(n, mp_context=ctx, initializer=warm_up, initargs=(sample, names, os.getpid()))

    todo, inflight = iter(enumerate(batches)), {}
    suspects, unsent, breaks, logged = deque(), deque(), {}, set()
    reaper = _Reaper()
    pool = new_pool()
    try:
        while True:
            broken = False
            try:  # a pool breaks between two calls, so submit itself may find it broken
                if suspects:
                    if not inflight:
                        inflight[pool.submit(run_batch, suspects[0][1], keep, tols)] = suspects[0]
                        suspects.popleft()
                else:
                    while len(inflight) < 2 * n:
                        if not unsent and (nxt := next(todo, None)) is not None:
                            unsent.append(nxt)  # held here until a pool takes it
                        if not unsent:
                            break
                        item = unsent[0]
                        if item[0] not in logged:
                            sink.submitted(*item)
                            logged.add(item[0])
                        inflight[pool.submit(run_batch, item[1], keep, tols)] = item
                        unsent.popleft()
            except BrokenProcessPool:
                broken = True  # the batch that was not taken stays first in its queue, without a strike
            reaper.watch(pool)  # the executor starts its workers on submit
            if not broken:
                if not inflight:
                    break
                done, _ = wait(inflight, return_when=FIRST_COMPLETED)
                if not any(isinstance(f.exception(), BrokenProcessPool) for f in done):
                    for f in done:
                        sink.finished(inflight.pop(f)[0], f.result())
                    continue
            wait(inflight)  # a broken pool fails every future it holds, at once
            alone, lost = len(inflight) == 1, []
            for f, item in inflight.items():
                if isinstance(f.exception(), BrokenProcessPool):
                    lost.append(item)
                else:
                    sink.finished(item[0], f.result())
            inflight.clear()
            pool.shutdown(wait=True, cancel_futures=True)
            reaper.forget()
            sink.store.log(event="pool_broken", session=sink.session, batches=[i for i, _ in lost])
            for i, batch in lost:
                breaks[i] = breaks.get(i, 0) + 1
                if alone and breaks[i] >= MAX_POOL_BREAKS:
                    sink.finished(
                        i,
                        error_batch(
                            batch,
                            tols,
                            f"the worker process died while running this batch "
                            f"({breaks[i]} times: killed, out of memory or crashed)",
                        ),
                    )
                else:
                    suspects.append((i, batch))
            pool = new_pool()
    except BaseException:  # interrupted (Ctrl-C, SIGTERM) or failed: do not wait for the running batches
        terminate_pool(pool)
        raise
    else:
        pool.shutdown(wait=True)
    finally:
        reaper.close()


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
    kind, arg = parse_scheduler(scheduler, workers)
    if security is not None and kind != "address":
        raise ValidationError("--scheduler", scheduler, "tls://HOST:PORT with the TLS options")
    out = Path(out)
    old = _check_out(out)
    campaign = load_campaign(campaign_path)
    runs = _list_runs(campaign, console, progress)
    schema = row_schema(_param_types(campaign, runs), metric_names(campaign.spec.settling))
    _check_same_campaign(out, old, campaign)
    with ExitStack() as stack:
        client = _connect(arg, security, connect_timeout) if kind == "address" else None
        if client is not None:
            stack.callback(client.close)
        try:
            _prepare_out(out, campaign, len(runs), old)
            store = RunStore(out, schema)
            stack.callback(store.close)
            return _run(campaign, runs, store, out, kind, arg, client, scheduler, repair, console, progress, t_start)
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


def _run(campaign, runs, store, out, kind, arg, client, scheduler, repair, console, progress, t_start) -> dict:
    done = store.finished(repair=repair)
    wanted = {r.run_id for r in runs}
    pending = [r for r in runs if r.run_id not in done]
    ok = sum(s == "completed" for rid, s in done.items() if rid in wanted)
    counts = {"total": len(runs), "completed": ok, "failed": len(runs) - len(pending) - ok, "computed": 0}
    n_workers = arg if kind in ("processes", "local", "serial") else max(1, sum(client.nthreads().values()))
    size = campaign.spec.batch_size or max(1, min(16, math.ceil(len(pending) / (4 * n_workers))))
    batches = _batches(pending, size)
    session = uuid.uuid4().hex[:12]
    store.log(
        event="start",
        session=session,
        pid=os.getpid(),
        scheduler=scheduler,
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
        elif kind == "serial":
            _drive_serial(batches, keep, tols, sink)
        elif kind == "processes":
            _drive_pool(batches, n_workers, sample, names, keep, tols, sink)
        elif kind == "local":
            _with_local_cluster(arg, batches, sample, names, keep, tols, sink)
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
        "scheduler": scheduler,
        "repaired": [str(new) for _, new in store.repaired],
    }


def _with_local_cluster(n, batches, sample, names, keep, tols, sink) -> int:
    import logging

    from distributed import Client, LocalCluster

    with (
        LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            silence_logs=logging.ERROR,
        ) as cluster,
        Client(cluster) as client,
    ):
        return _drive_dask(client, batches, sample, names, keep, tols, sink)
