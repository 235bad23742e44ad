"""Shared timing helpers of the benchmark scripts: wall-clock statistics over repeats, and one whole
process timed from outside (wall, and the CPU of it and of everything it waited for)."""

from __future__ import annotations

import resource
import statistics
import subprocess
import time


def median_time(fn, repeats: int) -> tuple[float, float, float]:
    """Run ``fn`` ``repeats`` times; return the median, min and max wall time [s]."""
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return statistics.median(out), min(out), max(out)


def timed_process(command: list, cwd=None, env=None) -> tuple[float, float, subprocess.CompletedProcess]:
    """Run ``command`` to its end: (wall [s], CPU [s] of it and the processes it waited for, the
    completed process). Raises SystemExit, with the end of its output, when it fails."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run([str(c) for c in command], cwd=cwd, env=env, capture_output=True, text=True,
                          stdin=subprocess.DEVNULL, check=False)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise SystemExit(f"`{' '.join(map(str, command))}` exited {done.returncode}:\n{done.stdout[-3000:]}{done.stderr[-3000:]}")
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), done
