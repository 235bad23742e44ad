"""Campaign throughput: 1000 runs of `paper` (2 s horizon at 0.5 ms, TCAC and AC) with the default
local process pool, end to end (expansion and validation, pool start-up and warm-up, simulation,
metrics, Parquet writes). Target: within 60 s on a 2-core machine.

The 500 parameter points are seeded uniform draws of the platform's true mass in [900, 1500] kg.
The paper's impulse (10 ms, 5e4 N) is moved from 2.0 s to 1.0 s so that it falls inside the
horizon. Each repeat writes a fresh output folder, so nothing is resumed.

    .venv/bin/python benchmarks/bench_campaign.py [--repeats N] [--workers N]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from pathlib import Path

from stewart.campaign import load_campaign, read_runs, run_campaign
from stewart.campaign.expand import expand

BASE = Path(__file__).parents[1] / "scenarios" / "paper.toml"
CAMPAIGN = f"""
name = "bench"
base = "{BASE.as_posix()}"
controllers = ["TCAC", "AC"]
seed = 0
keep = "none"
[set]
"task.duration" = 2.0
"disturbance.0.start" = 1.0
"disturbance.0.stop" = 1.01
[[axis]]
path = "plant.actual.m_top"
distribution = "uniform"
low = 900.0
high = 1500.0
samples = 500
"""


def _serial_cost(path: Path, n: int = 10) -> float:
    """Median wall time of one run in this process (simulate + metrics), after warm-up [s]."""
    from stewart.campaign.execute import run_one
    campaign = load_campaign(path)
    runs, tols = expand(campaign)[:n], campaign.spec.settling
    run_one(runs[0], "none", tols)
    times = []
    for r in runs:
        t0 = time.perf_counter()
        run_one(r, "none", tols)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.toml"
        path.write_text(CAMPAIGN)
        t0 = time.perf_counter()
        n = len(expand(load_campaign(path)))
        print(f"campaign: {n} runs; expansion and validation {time.perf_counter() - t0:.2f} s")
        one = _serial_cost(path)
        workers = args.workers or len(os.sched_getaffinity(0))
        print(f"one run in-process (simulate + metrics): {one * 1e3:.1f} ms; "
              f"ideal for {n} runs on {workers} workers: {n * one / workers:.1f} s")
        walls = []
        for i in range(args.repeats):
            out = Path(tmp) / f"out-{i}"
            res = run_campaign(path, out, workers=args.workers, progress=False)
            assert res["computed"] == n and read_runs(out).num_rows == n
            walls.append(res["wall_s"])
            written = [e for e in map(json.loads, (out / "journal.jsonl").read_text().splitlines())
                       if e["event"] == "written"]
            first, last = written[0]["elapsed_s"], written[-1]["elapsed_s"]
            steady = (last - first) / (n - written[0]["runs"])
            print(f"repeat {i + 1}: {res['wall_s']:.2f} s ({res['completed']} completed, {res['failed']} not, "
                  f"batch size {res['batch_size']}, {res['workers']} workers); first batch written after "
                  f"{first:.2f} s (pool start-up, warm-up, one batch), then {steady * 1e3:.1f} ms per run")
        med = statistics.median(walls)
        print(f"median {med:.2f} s for {n} runs (min {min(walls):.2f}, max {max(walls):.2f}): "
              f"{med / n * 1e3:.1f} ms per run wall, {med / n * workers * 1e3:.1f} ms per run per worker; "
              f"target <= 60 s: {'meets' if med <= 60 else 'MISSES'}")


if __name__ == "__main__":
    main()
