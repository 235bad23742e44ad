"""Campaign expansion: the time to list the runs of a campaign of 1e4 seeded uniform draws of the
platform's true mass (one controller), per run, and the time to build one run's scenario.

Listing computes each run's parameters, seed and id; the scenario of a run is built (and
validated) when it is first asked for, by the worker that runs it, except for the runs
:func:`stewart.campaign.expand.expand` checks up front (the first, and each axis's extremes).

    .venv/bin/python benchmarks/bench_campaign_expand.py [--samples N] [--repeats N]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from stewart.campaign.expand import expand, iter_runs, load_campaign

BASE = Path(__file__).parents[1] / "scenarios" / "paper.toml"
CAMPAIGN = """
name = "bench-expand"
base = "{base}"
controllers = ["TCAC"]
seed = 0
[[axis]]
path = "plant.actual.m_top"
distribution = "uniform"
low = 900.0
high = 1500.0
samples = {samples}
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--samples", type=int, default=10_000)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.toml"
        path.write_text(CAMPAIGN.format(base=BASE.as_posix(), samples=args.samples))
        campaign = load_campaign(path)
        walls, n = [], 0
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            n = len(expand(campaign))
            walls.append(time.perf_counter() - t0)
        builds = []
        for run in list(iter_runs(campaign))[:20]:
            t0 = time.perf_counter()
            run.scenario  # noqa: B018 (built on first use)
            builds.append(time.perf_counter() - t0)
    med = statistics.median(walls)
    print(
        f"campaign: {n} runs; expansion median {med:.3f} s over {args.repeats} repeats "
        f"(min {min(walls):.3f}, max {max(walls):.3f})"
    )
    print(f"median expansion time per run: {med / n * 1e6:.1f} us")
    print(f"one run's scenario built and validated: median {statistics.median(builds) * 1e3:.2f} ms")


if __name__ == "__main__":
    main()
