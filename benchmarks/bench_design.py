"""`stewart design` cost: the pieces of one trial (simulations, envelope, Optuna's storage), and
whole studies of N trials (default 200) on `paper` with W worker processes. Prints medians.

Run: .venv/bin/python benchmarks/bench_design.py [trials] [workers] [controller]

The acceptance target: 200 trials in <= 10 minutes on a 2-core machine.
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

from timing import median_time

from stewart.design import (
    DesignOptions,
    design,
    evaluate,
    payload_draws,
    plant_scenarios,
    search_space,
    tolerance,
)
from stewart.design.study import build_region
from stewart.simulation import build_controller, load_scenario

PAPER = Path(__file__).resolve().parents[1] / "scenarios" / "paper.toml"


def main(trials: int = 200, workers: int = 2, controller: str = "TCAC") -> None:
    sc = load_scenario(PAPER)
    space, spec = search_space(sc, controller), sc.controller(controller)
    scs = plant_scenarios(sc, payload_draws(spec, 2, 0))
    tol = tolerance(sc)
    t0 = time.perf_counter()
    region = build_region(sc, controller)
    print(f"DesignRegion.build ({controller}, paper): {time.perf_counter() - t0:.2f} s (once per worker process)")
    gains = build_controller(spec).gains
    med, lo, hi = median_time(lambda: region.envelope(gains), 50)
    print(f"envelope(gains): median {med * 1e3:.3f} ms (min {lo * 1e3:.3f}, max {hi * 1e3:.3f})")
    values = space.centre()
    evaluate(scs, spec, space, values, region, tol)  # compile / warm
    med, lo, hi = median_time(lambda: evaluate(scs, spec, space, values, region, tol), 5)
    print(f"one trial's measurements (3 plants x {sc.duration:g} s, {sc.n_steps} periods each, + envelope): "
          f"median {med:.3f} s (min {lo:.3f}, max {hi:.3f})")
    walls = []
    for rep in range(int(sys.argv[4]) if len(sys.argv) > 4 else 1):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            res = design(PAPER, Path(tmp) / "out", DesignOptions(controller=controller, trials=trials, draws=2,
                                                                  workers=workers, seed=rep))
            walls.append(time.perf_counter() - t0)
            print(f"study {rep}: {res.trials} trials, {workers} workers: {walls[-1]:.1f} s "
                  f"({walls[-1] / trials:.3f} s a trial); {res.status}: {res.verdict[:160]}")
    print(f"{trials} trials with {workers} workers: median {statistics.median(walls):.1f} s "
          f"(target <= 600 s)")


if __name__ == "__main__":
    args = sys.argv[1:]
    main(int(args[0]) if args else 200, int(args[1]) if len(args) > 1 else 2, args[2] if len(args) > 2 else "TCAC")
