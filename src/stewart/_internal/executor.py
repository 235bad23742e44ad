"""Where the work of a command that fans out runs: one address grammar, one process pool, one Dask client.

One idea, in one file (over 500 lines for that reason): everything that decides where a job runs
and what happens to the processes that run it.

``stewart sweep``, ``stewart design`` and ``stewart reproduce`` take the same two options:

``--scheduler`` (:func:`parse_scheduler`, :data:`GRAMMAR`)
    * ``processes`` or ``processes:N``: a pool of N worker processes on this machine (default N:
      ``--workers``, else the CPUs this process may use);
    * ``serial``: in this process (debugging, and reproducible step by step);
    * ``local:N``: a ``dask.distributed.LocalCluster`` of N single-threaded worker processes bound
      to 127.0.0.1;
    * ``tcp://HOST:PORT`` or ``tls://HOST:PORT``: an existing ``dask.distributed`` scheduler, whose
      workers need stewart installed. ``tcp://`` sends pickles in the clear: use it only on a
      trusted network; ``tls://`` takes a :class:`distributed.security.Security` (:func:`tls_security`).
``--workers N``
    the size of the process pool: the same as ``processes:N``. With a scheduler that gives its
    own size (``processes:N``, ``local:N``, ``serial``) it must agree with it; a remote scheduler's
    size is that of its workers, so ``--workers`` is refused there.

:class:`ProcessPool` is the one way stewart starts worker processes. Its guarantees:

* start-up hygiene: every worker first runs :func:`stewart._internal.processes.init_worker` with this process's
  pid (passed, not read in the worker: a worker still importing when its parent is killed would
  read the pid of its new parent), so it dies with this process, leaves Ctrl-C to it and ends at
  once on SIGTERM; then the caller's initializer;
* a watchdog (:class:`Reaper`, forked, needing no imports) that SIGKILLs the workers the moment
  this process dies, even by SIGKILL and while the workers are still importing;
* no worker outlives the ``with`` block: leaving it normally waits for the work in flight, leaving
  it by an exception (an interrupt, SIGTERM, a failed job) ends the workers at once
  (:func:`stewart._internal.processes.terminate_pool`);
* a worker that dies (killed, out of memory, a crash in native code) breaks the pool: the jobs in
  flight run again, one at a time, on a fresh pool, and a job that breaks a pool again while alone
  (:data:`MAX_POOL_BREAKS` breaks in all) comes back as a :class:`WorkerDied` result instead of
  its value, for the caller to record; the work always ends;
* with the ``fork`` start method (workers that start with this process's compiled kernels in
  memory), SIGINT and SIGTERM are held back while the workers are forked
  (:func:`stewart._internal.processes.signals_deferred`), so that an interrupt is never lost in there.
"""

from __future__ import annotations

import contextlib
import os
import signal
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import urlsplit

from ..errors import StewartError, ValidationError
from .processes import init_worker, signals_deferred, terminate_pool

__all__ = [
    "CONNECT_TIMEOUT_S",
    "GRAMMAR",
    "LOCAL_KINDS",
    "MAX_POOL_BREAKS",
    "MAX_WORKERS",
    "ProcessPool",
    "Reaper",
    "SCHEDULER_HELP",
    "Scheduler",
    "WorkerDied",
    "check_connect_timeout",
    "dask_client",
    "parse_scheduler",
    "raise_if_died",
    "tls_security",
]

#: The ``--scheduler`` values, in words (what an error message offers).
GRAMMAR = "processes, processes:N, serial, local:N, tcp://HOST:PORT or tls://HOST:PORT (N from 1 to 256)"
#: The ``--scheduler`` option's help, the same on every command that fans out.
SCHEDULER_HELP = (
    "Where the work runs: processes[:N] (a local pool; default), serial (this process), local:N "
    "(a Dask LocalCluster), tcp://HOST:PORT (trusted network only: workers receive pickles) "
    "or tls://HOST:PORT (a Dask scheduler)."
)
#: The most worker processes a pool or a local cluster may have.
MAX_WORKERS = 256
#: The kinds that run on this machine's processes only (no Dask).
LOCAL_KINDS = ("processes", "serial")
#: Seconds a ``tcp://`` or ``tls://`` scheduler has to answer before the command gives up.
CONNECT_TIMEOUT_S = 5.0
#: Pool breaks a job may be in flight for; at this count (the last one alone) it is a :class:`WorkerDied`.
MAX_POOL_BREAKS = 2


@dataclass(frozen=True)
class Scheduler:
    """A parsed ``--scheduler`` (with ``--workers``).

    Attributes
    ----------
    kind : str
        ``"processes"``, ``"serial"``, ``"local"`` (a Dask LocalCluster) or ``"address"`` (a running
        Dask scheduler).
    workers : int or None
        Worker processes (1 for ``serial``); None for an address (its workers decide).
    address : str or None
        ``tcp://HOST:PORT`` or ``tls://HOST:PORT`` for ``"address"``.
    text : str
        The value as given, for messages and the journal.
    option : str
        The option it came from (``--scheduler``, or an alias such as ``--dask``).
    """

    kind: str
    workers: int | None
    address: str | None = None
    text: str = ""
    option: str = "--scheduler"

    @property
    def is_dask(self) -> bool:
        return self.kind in ("local", "address")


def _count(text: str) -> int | None:
    """N of ``processes:N`` or ``local:N`` (ASCII digits only, 1 to :data:`MAX_WORKERS`), else None."""
    # isdigit alone takes "²" (which int() refuses) and other scripts' digits
    return int(text) if text.isascii() and text.isdigit() and 1 <= int(text) <= MAX_WORKERS else None


def _address(text: str) -> str | None:
    """``text`` if it is ``tcp://HOST:PORT`` or ``tls://HOST:PORT`` (nothing after the port), else None."""
    if not text.isprintable() or any(c.isspace() for c in text):  # urlsplit would quietly drop them
        return None
    try:
        parts = urlsplit(text)
        port = parts.port
    except ValueError:  # a port that is not a number from 0 to 65535
        return None
    plain = not (parts.path or parts.query or parts.fragment or parts.username or parts.password)
    return text if parts.scheme in ("tcp", "tls") and parts.hostname and port and plain else None


def parse_scheduler(
    text: str | None,
    workers: int | None = None,
    option: str = "--scheduler",
    allowed: tuple[str, ...] | None = None,
) -> Scheduler:
    """Read a ``--scheduler`` value (None: ``processes``) and ``--workers``.

    Parameters
    ----------
    text : str or None
        One of :data:`GRAMMAR`.
    workers : int, optional
        ``--workers``: the pool size; it must agree with a size the scheduler gives.
    option : str
        The option's name in messages (``--dask`` for that alias of ``stewart design``).
    allowed : tuple of str, optional
        The kinds the command can run on (for example :data:`LOCAL_KINDS`); default all.

    Returns
    -------
    Scheduler

    Raises
    ------
    ValidationError
        Naming the option, the value and the grammar.
    """
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= MAX_WORKERS):
        raise ValidationError("--workers", workers, f"a whole number from 1 to {MAX_WORKERS}")
    value = "processes" if text is None else text
    head, _, tail = value.partition(":") if isinstance(value, str) else ("", "", "")
    if value in ("processes", "serial"):
        size = workers or (1 if value == "serial" else len(os.sched_getaffinity(0)))
        spec = Scheduler(value, size, text=value, option=option)
        given = 1 if value == "serial" else None
    elif head in ("processes", "local") and _count(tail) is not None:
        spec = Scheduler(head, _count(tail), text=value, option=option)
        given = spec.workers
    elif isinstance(value, str) and _address(value) is not None:
        spec = Scheduler("address", None, address=value, text=value, option=option)
        given = None
    else:
        raise ValidationError(option, value, GRAMMAR)
    if allowed is not None and spec.kind not in allowed:
        words = {
            "processes": "processes, processes:N",
            "serial": "serial",
            "local": "local:N",
            "address": "tcp://HOST:PORT, tls://HOST:PORT",
        }
        raise ValidationError(
            option,
            value,
            ", ".join(words[k] for k in allowed) + " (this command runs on this machine)"
            if set(allowed) <= set(LOCAL_KINDS)
            else ", ".join(words[k] for k in allowed),
        )
    if workers is not None and spec.kind == "address":
        raise ValidationError("--workers", workers, f"left out with {option} {value} (the cluster's own workers run the work)")
    if workers is not None and given is not None and workers != given:
        raise ValidationError("--workers", workers, f"{given} to match {option} {value}, or left out")
    return spec


# --- Dask ---------------------------------------------------------------------------------------------------------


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
    if not str(scheduler).startswith("tls://"):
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


def check_connect_timeout(seconds: float) -> float:
    """``--connect-timeout``: seconds, above 0 and at most 600 [s]."""
    import math

    if isinstance(seconds, bool) or not isinstance(seconds, (int, float)) or not (math.isfinite(seconds) and 0 < seconds <= 600):
        raise ValidationError("--connect-timeout", seconds, "seconds, above 0 and at most 600")
    return float(seconds)


def _connect(spec: Scheduler, security, timeout: float):
    """A Dask client of ``spec.address``, or a ValidationError within about ``timeout`` seconds."""
    from distributed import Client

    try:
        return Client(spec.address, timeout=timeout, security=security, set_as_default=False)
    except Exception as err:  # noqa: BLE001 (refused, timed out, TLS refused: the scheduler is not usable)
        text = str(err).splitlines()[0] if str(err) else ""
        raise ValidationError(
            spec.option, spec.address, f"a Dask scheduler that answers within {timeout:g} s ({type(err).__name__}: {text})"
        ) from None


@contextlib.contextmanager
def dask_client(spec: Scheduler, security=None, connect_timeout: float = CONNECT_TIMEOUT_S):
    """A ``distributed.Client`` for a ``local:N`` or address scheduler, closed at the end (None for
    the kinds that are not Dask).

    A ``local:N`` cluster's workers are single-threaded processes on 127.0.0.1 with no dashboard.
    The client is never made the process's default one: callers use it explicitly. An address
    that does not answer within ``connect_timeout`` seconds is a ValidationError naming the option.
    """
    if not spec.is_dask:
        yield None
        return
    if security is not None and spec.kind != "address":
        raise ValidationError(spec.option, spec.text, "tls://HOST:PORT with the TLS options")
    if spec.kind == "address":
        client = _connect(spec, security, connect_timeout)
        try:
            yield client
        finally:
            client.close()
        return
    import logging

    from distributed import Client, LocalCluster

    with (
        LocalCluster(
            n_workers=spec.workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            silence_logs=logging.ERROR,
        ) as cluster,
        Client(cluster, set_as_default=False) as client,
    ):
        yield client


# --- the process pool ---------------------------------------------------------------------------------------------


class Reaper:
    """A forked watchdog that kills a pool's workers the moment the process that started them dies.

    Workers are told their parent's pid (:func:`stewart._internal.processes.init_worker`), but a worker can only
    act on it once its start-up imports are done, which on a busy machine takes many seconds. The
    watchdog needs no imports: it blocks reading a pipe that only the parent writes, and at end of
    file (the parent is gone, even by SIGKILL) it sends SIGKILL to every worker pid it was given. A
    parent that ends normally says ``done`` first (:meth:`close`).
    """

    def __init__(self):
        read_end, self._write = os.pipe()
        self.pid = os.fork()
        if self.pid == 0:  # the watchdog: only os calls from here on, then _exit
            try:
                # Ctrl-C and SIGTERM to the process group are the parent's to handle: a forked copy
                # that raised them would unwind the parent's own stack a second time.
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


@dataclass(frozen=True)
class WorkerDied:
    """The result of a job whose worker process died every time it ran it (:data:`MAX_POOL_BREAKS`
    times, the last time alone): killed, out of memory, or a crash in native code."""

    times: int

    @property
    def message(self) -> str:
        return f"the worker process died while running this job ({self.times} times: killed, out of memory or crashed)"


def _start_worker(parent_pid: int, initializer: Callable | None, initargs: tuple) -> None:
    """Every pool worker's initializer: the hygiene of :func:`stewart._internal.processes.init_worker` first, then
    the caller's own (module level, so that a spawned worker can unpickle it)."""
    init_worker(parent_pid)
    if initializer is not None:
        initializer(*initargs)


class ProcessPool:
    """A context-managed pool of ``workers`` processes with the guarantees of the module docstring.

    Parameters
    ----------
    workers : int
        Worker processes, at least 1.
    start : str
        The multiprocessing start method: ``"spawn"`` (a fresh interpreter: the default) or
        ``"fork"`` (the workers start with this process's memory, compiled kernels included).
    initializer : callable, optional
        Run in each worker after the start-up hygiene, with ``initargs`` (module level: picklable).
    max_breaks : int
        Pool breaks after which a job, run alone, is reported as :class:`WorkerDied`.

    Examples
    --------
    >>> with ProcessPool(2) as pool:                       # doctest: +SKIP
    ...     for i, result in pool.run(work, [(1,), (2,)]):
    ...         ...
    """

    def __init__(
        self,
        workers: int,
        start: str = "spawn",
        initializer: Callable | None = None,
        initargs: tuple = (),
        max_breaks: int = MAX_POOL_BREAKS,
    ):
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ValidationError("--workers", workers, f"a whole number from 1 to {MAX_WORKERS}")
        self.workers, self.start, self.max_breaks = workers, start, max_breaks
        self._initargs = (os.getpid(), initializer, tuple(initargs))
        self._pool = None
        self._reaper: Reaper | None = None

    def _new_pool(self):
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        return ProcessPoolExecutor(
            self.workers, mp_context=mp.get_context(self.start), initializer=_start_worker, initargs=self._initargs
        )

    def __enter__(self) -> ProcessPool:
        self._reaper = Reaper()
        try:
            self._pool = self._new_pool()
        except BaseException:
            self._reaper.close()
            raise
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        try:
            if exc_type is None:
                self._pool.shutdown(wait=True, cancel_futures=True)
            else:  # interrupted (Ctrl-C, SIGTERM) or failed: no job is worth waiting for
                terminate_pool(self._pool)
        finally:
            self._reaper.forget()
            self._reaper.close()

    def pids(self) -> list[int]:
        """The pids of the workers started so far (of the current pool)."""
        return sorted(getattr(self._pool, "_processes", None) or {})

    def _submit(self, fn: Callable, args: tuple):
        if self.start == "fork":
            with signals_deferred():  # a submit may fork the workers: no signal may be lost in there
                future = self._pool.submit(fn, *args)
        else:
            future = self._pool.submit(fn, *args)
        return future

    def submit(self, fn: Callable, *args):
        """One job, as :meth:`concurrent.futures.Executor.submit`: the start-up hygiene, the
        watchdog and the ending at the ``with`` block's exit hold, but a dead worker is not retried
        (the future raises ``BrokenProcessPool``). For callers that add jobs as they go (a report's
        figures); :meth:`run` is the way for a known list of jobs."""
        future = self._submit(fn, args)
        self._reaper.watch(self._pool)
        return future

    def _renew(self) -> None:
        """The pool broke: let it go (its workers are gone) and start a fresh one."""
        self._pool.shutdown(wait=True, cancel_futures=True)
        self._reaper.forget()
        self._pool = self._new_pool()

    def run(
        self,
        fn: Callable,
        jobs: Iterable[tuple],
        window: int | None = None,
        on_submit: Callable[[int, tuple], None] | None = None,
        on_break: Callable[[list[int]], None] | None = None,
        tick: Callable[[], None] | None = None,
        tick_every: float = 0.5,
    ) -> Iterator[tuple[int, object]]:
        """Run ``fn(*jobs[i])`` for every job; yield ``(i, result)`` as they finish.

        Parameters
        ----------
        fn : callable
            Module level (it is pickled to the workers by name).
        jobs : iterable of tuple
            The arguments of each call; read lazily, at most ``window`` ahead.
        window : int, optional
            Jobs in flight at most; default ``2 * workers``.
        on_submit : callable, optional
            ``on_submit(i, args)``, once per job, when it is first sent.
        on_break : callable, optional
            ``on_break(indices)``, when a dead worker broke the pool with those jobs in flight.
        tick : callable, optional
            Called every ``tick_every`` seconds [s] while no job finishes (progress reports).

        Yields
        ------
        (int, object)
            The job's index and ``fn``'s value, or a :class:`WorkerDied` when its worker died
            :attr:`max_breaks` times. A job that raises re-raises here (and the pool, left by that
            exception, ends its workers).
        """
        from concurrent.futures import FIRST_COMPLETED, wait
        from concurrent.futures.process import BrokenProcessPool

        window = window or 2 * self.workers
        todo, inflight = iter(enumerate(jobs)), {}
        suspects, unsent, breaks, announced = deque(), deque(), {}, set()
        while True:
            broken = False
            try:  # a pool breaks between two calls, so submit itself may find it broken
                if suspects:  # after a break, one at a time, so that a death names its job
                    if not inflight:
                        inflight[self._submit(fn, suspects[0][1])] = suspects[0]
                        suspects.popleft()
                else:
                    while len(inflight) < window:
                        if not unsent and (nxt := next(todo, None)) is not None:
                            unsent.append(nxt)  # held here until a pool takes it
                        if not unsent:
                            break
                        item = unsent[0]
                        if on_submit is not None and item[0] not in announced:
                            on_submit(*item)
                            announced.add(item[0])
                        inflight[self._submit(fn, item[1])] = item
                        unsent.popleft()
            except BrokenProcessPool:
                broken = True  # the job that was not taken stays first in its queue, without a strike
            self._reaper.watch(self._pool)  # the executor starts its workers on submit
            if not broken:
                if not inflight:
                    return
                done, _ = wait(inflight, timeout=tick_every if tick is not None else None, return_when=FIRST_COMPLETED)
                if not done:
                    tick()
                    continue
                if not any(isinstance(f.exception(), BrokenProcessPool) for f in done):
                    for f in done:
                        yield inflight.pop(f)[0], f.result()
                    continue
            wait(inflight)  # a broken pool fails every future it holds, at once
            alone, lost = len(inflight) == 1, []
            finished = list(inflight.items())
            inflight.clear()
            for f, item in finished:
                if isinstance(f.exception(), BrokenProcessPool):
                    lost.append(item)
                else:
                    yield item[0], f.result()
            self._renew()
            if on_break is not None:
                on_break([i for i, _ in lost])
            for i, args in lost:
                breaks[i] = breaks.get(i, 0) + 1
                if alone and breaks[i] >= self.max_breaks:
                    yield i, WorkerDied(breaks[i])
                else:
                    suspects.append((i, args))


def raise_if_died(result: object, what: str) -> object:
    """``result``, or a StewartError naming ``what`` (the job) if it is a :class:`WorkerDied`: for
    callers that have no row to record a dead job in."""
    if isinstance(result, WorkerDied):
        raise StewartError(f"{what}: {result.message}")
    return result
