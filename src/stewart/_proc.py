"""Process hygiene shared by every command that starts worker processes or writes outputs.

* :func:`die_with_parent` makes a worker end when the process that started it dies, even by
  SIGKILL (Linux ``prctl(PR_SET_PDEATHSIG)``, checked at once, plus a polling thread elsewhere),
  so that no worker is left asleep under PID 1 holding a pipe open.
* :func:`terminate_as_interrupt` turns SIGTERM into an exception in the main thread, so that a
  terminated command unwinds (and removes its temporary output) the way Ctrl-C does.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time

__all__ = ["Terminated", "die_with_parent", "terminate_as_interrupt", "EXIT_SIGTERM", "EXIT_SIGINT"]

#: Exit codes of a command ended by SIGTERM and by SIGINT (128 + the signal number, as a shell reports).
EXIT_SIGTERM = 128 + signal.SIGTERM
EXIT_SIGINT = 128 + signal.SIGINT

_PR_SET_PDEATHSIG = 1


class Terminated(BaseException):
    """Raised in the main thread when SIGTERM arrives (a BaseException, like KeyboardInterrupt,
    so that ``except Exception`` blocks do not swallow it)."""


def _raise_terminated(signum, frame):  # noqa: ARG001 (signal handler signature)
    raise Terminated(f"terminated by signal {signum}")


def terminate_as_interrupt() -> None:
    """Install a SIGTERM handler that raises :class:`Terminated` in the main thread."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _raise_terminated)


def die_with_parent(parent_pid: int | None = None, sig: int = signal.SIGKILL) -> None:
    """Make this process end when its parent dies.

    Parameters
    ----------
    parent_pid : int, optional
        The pid the parent had when it started this process (pass ``os.getpid()`` of the parent
        through the initializer arguments). If the parent is already gone, this process exits at
        once; without it, ``os.getppid()`` at call time is taken as the parent.
    sig : int
        The signal the kernel sends (Linux) when the parent dies.

    Notes
    -----
    On Linux the kernel delivers ``sig`` when the parent's thread that created this process
    exits. Elsewhere, and as a second line on Linux, a daemon thread polls ``getppid()`` every
    0.2 s and calls ``os._exit`` when it changes.
    """
    parent = os.getppid() if parent_pid is None else parent_pid
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(sig), 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:  # the parent died before the request above took effect
        os._exit(1)

    def watch():
        while os.getppid() == parent:
            time.sleep(0.2)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="stewart-parent-watch").start()
