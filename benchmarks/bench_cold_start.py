"""The first `stewart run paper` after install: numba compiles the closed loop on a cold cache.

Runs ``stewart run paper --controller TCAC`` in a fresh process with an empty ``NUMBA_CACHE_DIR``
(numba then finds nothing cached and compiles), three times, and prints the median wall time and
CPU time (user + system of the command and the helper processes it waited for), then the same
command with that cache warm. Target: the cold run at most 20 s on a quiet 2-core machine.

With ``--kernels`` it also builds the run's warm-up pieces one after the other in one process on
an empty cache and prints the CPU time of each piece, grouped by the helper that builds it in a
real run (the two should be about even: the run waits for the longer), and of each compiled
function, exclusive of the functions it compiled on the way (numba's compile events).

    .venv/bin/python benchmarks/bench_cold_start.py [--repeats N] [--kernels]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from timing import timed_process

COMMAND = ["-m", "stewart", "run", "paper", "--controller", "TCAC"]

#: Run with an empty cache: the pieces of `stewart run`'s warm-up, the helper that is done first in
#: a real run first (so that the other's pieces find its kernels cached, as they do there).
_PER_KERNEL = """\
import time
import numba.core.event as event
from stewart._jit import warmup

stack, own = [], {}

class Timer(event.Listener):
    def on_start(self, ev):
        stack.append([ev.data["dispatcher"].py_func, time.process_time(), 0.0])

    def on_end(self, ev):
        func, t0, inner = stack.pop()
        spent = time.process_time() - t0
        name = func.__module__.rsplit(".", 1)[-1] + "." + func.__qualname__
        own[name] = own.get(name, 0.0) + spent - inner
        if stack:
            stack[-1][2] += spent

event.register("numba:compile", Timer())
model = warmup._model()
for helper, share in reversed(list(enumerate(warmup.LOOP_SPLIT))):  # the second helper is done first
    total = 0.0
    for piece in share:
        t0 = time.process_time()
        warmup.warm((piece,))
        total += time.process_time() - t0
        print(f"helper {helper + 1}, piece {piece:<10} {time.process_time() - t0:6.2f} s CPU")
    print(f"helper {helper + 1}: {total:6.2f} s CPU in all")
for name, spent in sorted(own.items(), key=lambda kv: -kv[1]):
    if spent >= 0.1:
        print(f"  {spent:6.2f} s  {name}")
"""


def _timed_run(cache: Path, out: Path) -> tuple[float, float, str]:
    """One `stewart run` with numba's cache in ``cache``: (wall [s], CPU [s], stderr)."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    wall, cpu, done = timed_process([sys.executable, *COMMAND, "--out", out], env=env)
    return wall, cpu, done.stderr


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=3, help="cold runs (each on its own empty cache); default 3")
    ap.add_argument("--kernels", action="store_true", help="also the CPU time of each piece and each compiled function")
    args = ap.parse_args()
    if args.kernels:
        with tempfile.TemporaryDirectory(prefix="stewart-cold-") as tmp:
            env = {**os.environ, "NUMBA_CACHE_DIR": tmp}
            subprocess.run([sys.executable, "-c", _PER_KERNEL], env=env, check=True, stdin=subprocess.DEVNULL)
    cold, warm = [], []
    with tempfile.TemporaryDirectory(prefix="stewart-cold-") as tmp:
        for i in range(args.repeats):
            cache = Path(tmp, f"cache{i}")  # empty: numba compiles everything the run needs
            wall, cpu, err = _timed_run(cache, Path(tmp, f"cold{i}"))
            cold.append((wall, cpu))
            print(f"cold run {i + 1}: wall {wall:6.1f} s, CPU {cpu:6.1f} s; stderr: {err.strip().splitlines()[:1]}")
            wall, cpu, _ = _timed_run(cache, Path(tmp, f"warm{i}"))
            warm.append((wall, cpu))
    med = lambda xs: statistics.median(xs)  # noqa: E731
    print(
        f"cold `stewart run paper --controller TCAC`: median wall {med([w for w, _ in cold]):.1f} s, "
        f"CPU {med([c for _, c in cold]):.1f} s (target: wall <= 20 s on a quiet 2-core machine)"
    )
    print(f"warm (cache filled): median wall {med([w for w, _ in warm]):.1f} s, CPU {med([c for _, c in warm]):.1f} s")


if __name__ == "__main__":
    main()
