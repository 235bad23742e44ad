"""Time of the whole reproduction: `stewart reproduce`, warm (numba's kernels cached) and cold (a
fresh, empty ``NUMBA_CACHE_DIR``, so that every kernel compiles first).

Each command is a whole process timed from outside, into a new temporary output folder; the
figures are the medians over the repeats of the wall time and of the CPU time (user + system of
the command and of every worker process it started and waited for). On a busy machine the wall
time grows with the load while the CPU time hardly does: compare CPU times across machines, wall
times on a quiet one. The targets (wall, quiet 2-core machine): warm at most 40 s, cold at most
100 s. One warm-up run comes first, so that the warm runs find the kernels cached.

    .venv/bin/python benchmarks/bench_reproduce.py [--repeats N] [--cold N] [-- extra reproduce options]

For example ``-- --no-mujoco`` times the report without the MuJoCo runs.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
from pathlib import Path

from timing import timed_process

ROOT = Path(__file__).resolve().parents[1]
WARM_TARGET = 40.0  #: warm `stewart reproduce`, wall [s]
COLD_TARGET = 100.0  #: cold `stewart reproduce` (nothing compiled yet), wall [s]


def stewart_command() -> list[str]:
    """The installed `stewart` script beside this Python, else ``python -m stewart``."""
    script = Path(sys.executable).with_name("stewart")
    return [str(script)] if script.is_file() else [sys.executable, "-m", "stewart"]


def timed_reproduce(extra: list[str], env: dict[str, str]) -> tuple[float, float]:
    """One `stewart reproduce` into a new temporary folder: (wall, CPU) [s]. Raises on failure."""
    with tempfile.TemporaryDirectory(prefix="stewart-bench-reproduce-") as tmp:
        wall, cpu, _ = timed_process([*stewart_command(), "reproduce", "--out", Path(tmp) / "results", *extra], ROOT, env)
    return wall, cpu


def report(label: str, times: list[tuple[float, float]], target: float) -> None:
    walls, cpus = [w for w, _ in times], [c for _, c in times]
    print(
        f"{label}: median wall {statistics.median(walls):.1f} s, median CPU {statistics.median(cpus):.1f} s "
        f"over {len(times)} run(s) (wall {min(walls):.1f}-{max(walls):.1f} s; target wall <= {target:g} s)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=3, help="warm runs (default 3)")
    parser.add_argument("--cold", type=int, default=1, help="cold runs, each with a fresh NUMBA_CACHE_DIR (default 1; 0: none)")
    parser.add_argument("extra", nargs="*", help="options passed on to `stewart reproduce` (after --)")
    args = parser.parse_args()
    if args.repeats < 1:
        parser.error(f"--repeats {args.repeats}: at least 1 is needed")
    if args.cold < 0:
        parser.error(f"--cold {args.cold}: 0 or more is needed")
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}, {os.cpu_count()} CPUs")
    timed_reproduce(args.extra, env)  # warm-up: the kernels compiled and cached where the package keeps them
    report(
        "warm `stewart reproduce` (kernels cached)", [timed_reproduce(args.extra, env) for _ in range(args.repeats)], WARM_TARGET
    )
    if args.cold:
        cold = []
        for _ in range(args.cold):
            with tempfile.TemporaryDirectory(prefix="stewart-bench-numba-") as cache:
                cold.append(timed_reproduce(args.extra, {**env, "NUMBA_CACHE_DIR": cache}))
        report("cold `stewart reproduce` (fresh NUMBA_CACHE_DIR)", cold, COLD_TARGET)
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
