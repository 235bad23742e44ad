"""The feedback loop: `make test-quick` in this checkout (warm), and `make test` from a fresh clone.

``make test-quick`` runs ``--repeats`` times here, after one run that fills the caches (numba's
kernels, pytest's rewritten test modules); the median wall time is the figure, the CPU time (user +
system of make and everything it waited for) beside it. With ``--fresh`` the committed HEAD is
cloned into a temporary folder and ``.ci/run`` (the lint, then ``make test``: a new virtualenv, the
install, every kernel compiled, the whole suite) runs there once, as CI runs it. Targets on a quiet
2-core machine: the quick subset at most 45 s warm, the fresh clone's ``make test`` at most 6 min.

    .venv/bin/python benchmarks/bench_suite.py [--repeats N] [--fresh]
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import tempfile
from pathlib import Path

from timing import timed_process

ROOT = Path(__file__).resolve().parents[1]
QUICK_TARGET = 45.0  #: `make test-quick`, warm, wall [s]
FRESH_TARGET = 360.0  #: `make test` from a fresh clone, wall [s]


def timed(command: list[str], cwd: Path, env: dict[str, str] | None = None) -> tuple[float, float, str]:
    """(wall [s], CPU [s], output) of ``command`` run to its end."""
    wall, cpu, done = timed_process(command, cwd, env)
    return wall, cpu, done.stdout + done.stderr


def pytest_line(output: str) -> str:
    """pytest's last summary line (``2269 passed, 1 skipped in 417.34s``), or a dash."""
    found = re.findall(r"^=*\s*(\d+ passed.*? in [0-9.]+s.*?)\s*=*$", output, flags=re.M)
    return found[-1] if found else "-"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="warm runs of make test-quick; default 3")
    ap.add_argument("--fresh", action="store_true", help="also .ci/run in a fresh clone of HEAD (about 8 minutes)")
    args = ap.parse_args()

    timed(["make", "test-quick"], ROOT)  # fills the caches
    runs = [timed(["make", "test-quick"], ROOT) for _ in range(args.repeats)]
    for i, (wall, cpu, out) in enumerate(runs, 1):
        print(f"make test-quick, warm, repeat {i}: {wall:.1f} s wall, {cpu:.1f} s CPU ({pytest_line(out)})")
    wall = statistics.median(r[0] for r in runs)
    cpu = statistics.median(r[1] for r in runs)
    verdict = "meets" if wall <= QUICK_TARGET else "misses"
    print(f"make test-quick, warm: median {wall:.1f} s wall, {cpu:.1f} s CPU; target <= {QUICK_TARGET:g} s: {verdict}")

    if args.fresh:
        with tempfile.TemporaryDirectory(prefix="stewart-bench-suite-") as tmp:
            clone = Path(tmp) / "stewart"
            subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True)
            env = {**os.environ, "CI": "true"}
            wall, cpu, out = timed(["bash", ".ci/run"], clone, env)
        verdict = "meets" if wall <= FRESH_TARGET else "misses"
        print(f"fresh clone, .ci/run (lint, install, make test): {wall:.1f} s wall, {cpu:.1f} s CPU "
              f"({pytest_line(out)}); target <= {FRESH_TARGET:g} s: {verdict}")


if __name__ == "__main__":
    main()
