"""Closed-loop simulation speed: the `paper` scenario, 4 s at 0.5 ms with RK4, per controller.

Prints the median wall time of a whole run (after compilation, which is reported separately), the
cost per control period, and the same for the DOP853 reference mode on a 0.5 s run.

    .venv/bin/python benchmarks/bench_sim.py [--repeats N]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

from timing import median_time  # noqa: E402 (benchmarks/timing.py)

from stewart.simulation import load_scenario, simulate

SCENARIO = Path(__file__).parents[1] / "scenarios" / "paper.toml"




def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=15)
    args = ap.parse_args()
    sc = load_scenario(SCENARIO)
    t0 = time.perf_counter()
    simulate(replace(sc, duration=sc.control_period), "TCAC")
    print(f"first call (numba cache load or compile): {time.perf_counter() - t0:.2f} s")
    print(f"scenario {sc.name}: {sc.duration:g} s at {sc.control_period * 1e3:g} ms = {sc.n_steps} periods, "
          f"RK4 with {sc.substeps} substep(s) per period")
    print(f"{'controller':<10} {'median [s]':>11} {'min [s]':>9} {'max [s]':>9} {'us/period':>10}  target <= 0.1 s")
    for name in [c.name for c in sc.controllers]:
        med, lo, hi = median_time(lambda: simulate(sc, name), args.repeats)
        ok = "meets" if med <= 0.1 else "MISSES"
        print(f"{name:<10} {med:>11.4f} {lo:>9.4f} {hi:>9.4f} {med / sc.n_steps * 1e6:>10.2f}  {ok}")
    ref = replace(sc, duration=0.5, integrator="dop853")
    med, lo, hi = median_time(lambda: simulate(ref, "TCAC"), 3)
    print(f"DOP853 reference, TCAC, 0.5 s: median {med:.3f} s ({med / ref.n_steps * 1e6:.1f} us/period)")


if __name__ == "__main__":
    main()
