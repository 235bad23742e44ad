"""Motion cueing's speed against real time, on the shipped logs (goal: the classical washout at least 100 times
faster than real time).

Per log: the classical washout alone (:func:`stewart.cueing.classical_washout`), then the whole of what `stewart cue`
computes before it writes (the washout, the reference table's spline, the check of every row and midpoint: the leg
lengths and rates, cond_2(J), the inverse dynamics, the delivered specific force), and the same with the governor
acting (the specific force's scale and limit doubled, so that the classical motion leaves the stroke). Each is
the median of ``--repeat`` runs after one warm-up (numba's kernels are compiled and cached then); the ratio is the
log's duration over that median.

    .venv/bin/python benchmarks/bench_cue.py [--repeat N]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from stewart.cueing import WashoutParams, classical_washout, cue_log, read_vehicle_log, washout_params_from_dict
from stewart.platform.toml_file import load_platform

PACKAGE = Path(__file__).parents[1] / "src" / "stewart"
LOGS = ("car-lap", "aircraft-takeoff")
HOT = {"specific_force": {"scale": [1.0, 1.0, 1.0], "limit": [6.0, 6.0, 4.0]}}


def _median(fn, repeat: int) -> float:
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    platform = load_platform(PACKAGE / "scenarios" / "platforms" / "simulator.toml")
    params, hot = WashoutParams(), washout_params_from_dict(HOT)
    print(f"{'log':18s} {'rows':>6s} {'duration':>9s} {'what':34s} {'median [s]':>11s} {'x real time':>12s}")
    for name in LOGS:
        log = read_vehicle_log(PACKAGE / "cueing" / "logs" / f"{name}.csv")
        cases = (("classical washout", lambda: classical_washout(log, params, platform.gravity)),
                 ("washout, table and check", lambda: cue_log(log, params, platform)),
                 ("with the governor acting", lambda: cue_log(log, hot, platform)))
        for what, fn in cases:
            median = _median(fn, args.repeat)
            print(f"{name:18s} {len(log.t):6d} {log.duration:8.1f}s {what:34s} {median:11.4f} {log.duration / median:12.0f}")


if __name__ == "__main__":
    main()
