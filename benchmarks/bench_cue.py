"""Motion cueing's speed against real time, on the shipped logs (goals: the classical washout at least 100 times
faster than real time; the MPC faster than real time at its update rate), and the two methods' perceived cues.

Per log: the classical washout alone (:func:`stewart.cueing.classical_washout`), then the whole of what `stewart cue`
computes before it writes (the washout, the reference table's spline, the check of every row and midpoint: the leg
lengths and rates, cond_2(J), the inverse dynamics, the delivered specific force), and the same with the governor
acting (the specific force's scale and limit doubled, so that the classical motion leaves the stroke). Each is
the median of ``--repeat`` runs after one warm-up (numba's kernels are compiled and cached then); the ratio is the
log's duration over that median.

The MPC (:mod:`stewart.cueing.mpc`, 10 Hz, a 1.5 s horizon): every optimisation's wall time, its median and worst
against the update period (0.1 s), and the whole MPC run (all updates, and the motion between them) against the
log's duration. Then, per log and method, the perceived specific force and angular rate of the checked motion
against the vehicle's own, both through the vestibular model: the RMSE and the correlation per axis.

    .venv/bin/python benchmarks/bench_cue.py [--repeat N]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from stewart.cueing import WashoutParams, classical_washout, cue_log, read_vehicle_log, washout_params_from_dict
from stewart.cueing.mpc import mpc_cueing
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
        median = _median(lambda: mpc_cueing(log, params, platform), max(1, args.repeat // 3))
        print(f"{name:18s} {len(log.t):6d} {log.duration:8.1f}s {'MPC (every update and the motion)':34s} {median:11.4f} "
              f"{log.duration / median:12.0f}")
        _, stats = mpc_cueing(log, params, platform)
        print(f"{'':18s} MPC optimisations: {len(stats.status)} at {1 / stats.update_period:g} Hz, median "
              f"{np.median(stats.solve_time) * 1e3:.2f} ms, worst {stats.solve_time.max() * 1e3:.2f} ms against the "
              f"{stats.update_period * 1e3:g} ms period ({stats.update_period / np.median(stats.solve_time):.0f}x real time "
              f"at the median), {stats.unsolved} unsolved")
    print()
    print("perceived cue against the vehicle's, through the vestibular model: RMSE / correlation per axis")
    print(f"{'log':18s} {'method':10s} {'f_x':>15s} {'f_y':>15s} {'f_z':>15s} {'omega_x':>16s} {'omega_y':>16s} "
          f"{'omega_z':>16s} {'feasible':>8s}")
    for name in LOGS:
        log = read_vehicle_log(PACKAGE / "cueing" / "logs" / f"{name}.csv")
        for method in ("classical", "mpc"):
            run = cue_log(log, params, platform, method=method)
            scores = (run.summary["governor"] if run.summary["governor"]["acted"] else run.summary[method])["perceived"]
            cells = [f"{v['rmse']:.3f} / {v['correlation']:.2f}" for v in scores["specific_force"].values()]
            cells += [f"{v['rmse']:.4f} / {v['correlation']:.2f}" for v in scores["angular_rate"].values()]
            print(f"{name:18s} {method:10s} " + " ".join(f"{c:>15s}" for c in cells[:3]) + " "
                  + " ".join(f"{c:>16s}" for c in cells[3:]) + f" {str(run.summary['feasible']):>8s}")


if __name__ == "__main__":
    main()
