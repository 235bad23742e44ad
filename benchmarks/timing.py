"""Shared timing helper of the benchmark scripts: wall-clock statistics over repeats."""

from __future__ import annotations

import statistics
import time


def median_time(fn, repeats: int) -> tuple[float, float, float]:
    """Run ``fn`` ``repeats`` times; return the median, min and max wall time [s]."""
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return statistics.median(out), min(out), max(out)
