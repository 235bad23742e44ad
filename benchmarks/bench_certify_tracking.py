"""How tight the certificates of a scenario are (scenarios/certified.toml unless `--scenario`): a seeded Monte Carlo
over their own assumptions.

For TCAC and AC, the envelope (`certify_scenario`, the budget of `stewart certify`), then `--runs` draws (payload
across `plant.m_top_range` where set, a fresh uniform-noise seed, the impulse shifted across the run; seed
`--seed`), each run on the analytic plant and on MuJoCo (`stewart.campaign.tightness.measure_tightness`, on
`--workers` processes). Prints, per controller and plant, the ratios certified force bound / largest commanded
force and tube radius / largest error per axis (the goal: at most 2 and 3), every run that left its
certificate (loudly), which loop the envelope covers, and the wall and CPU time of the proof and of the runs
(the median over `--repeats` when repeated). With `--out FOLDER` (a new folder, or one this script wrote before)
it writes the figure of the scenario (`tightness.png`, `.svg`) and each controller's result as JSON.

At full size (200 runs a plant) it takes some minutes on 2 cores (a MuJoCo run of 8 s costs about 1.6 s of CPU);
`--runs 8` shows it working in about half a minute.

    .venv/bin/python benchmarks/bench_certify_tracking.py [--scenario NAME] [--runs 200] [--seed 0] [--workers N]
        [--repeats 1] [--out FOLDER] [--force]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from stewart.campaign.tightness import ENGINES, draw_runs, measure_tightness, tightness_figure
from stewart.certify.envelope import certify_scenario
from stewart.errors import ValidationError
from stewart.io import write_summary
from stewart.io.safe import atomic_output_dir, check_output_target
from stewart.simulation import load_scenario

SCENARIO = Path(__file__).parents[1] / "scenarios" / "certified.toml"
CONTROLLERS = ("TCAC", "AC")


def _cpu() -> float:
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default=str(SCENARIO), help="a scenario file or shipped name (default: certified.toml)")
    ap.add_argument("--runs", type=int, default=200, help="draws per controller, each on both plants (default 200)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=None, help="worker processes (default: every core)")
    ap.add_argument("--repeats", type=int, default=1, help="repeat the runs and print the median wall time")
    ap.add_argument("--out", type=Path, default=None, help="write the figure and the results into this new folder")
    ap.add_argument("--force", action="store_true", help="replace --out if it holds something else")
    args = ap.parse_args(argv)
    if args.repeats < 1:
        ap.error(f"--repeats = {args.repeats}: an integer >= 1 is needed")
    try:  # refused before any proof or run: bad input costs nothing
        try:
            scenario = load_scenario(args.scenario)
        except ValidationError as err:  # a missing file is the option's fault; a bad field inside it keeps its name
            if err.field != "path":
                raise
            raise ValidationError("--scenario", args.scenario, err.allowed) from None
        draw_runs(scenario, args.runs, args.seed)
        if args.workers is not None and args.workers < 1:
            raise ValidationError("--workers", args.workers, "an integer >= 1 (default: every core)")
        if args.out is not None:
            check_output_target(args.out, args.force, scenario.input_files)
    except ValidationError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    results = []
    for name in CONTROLLERS:
        c0, t0 = _cpu(), time.perf_counter()
        env = certify_scenario(scenario, name)
        print(
            f"{name}: envelope in {time.perf_counter() - t0:.1f} s ({_cpu() - c0:.1f} s CPU): "
            f"{'certified' if env.certified else 'not certified'}; continuous-time loop "
            f"{'certified' if env.continuous_certified else 'not certified'}; force bound {env.force_bound:.6g} N, "
            f"tube {np.round(env.radius, 5).tolist()} [m, rad]"
        )
        walls, cpus = [], []
        for _ in range(args.repeats):
            res = measure_tightness(scenario, name, env, runs=args.runs, seed=args.seed, engines=ENGINES, workers=args.workers)
            walls.append(res.seconds)
            cpus.append(res.cpu_seconds)
        for line in res.report():
            print(line)
        what = "median " if args.repeats > 1 else ""
        print(
            f"{name}: {args.runs} runs x {len(ENGINES)} plants: {what}wall {statistics.median(walls):.1f} s, "
            f"CPU {statistics.median(cpus):.1f} s"
        )
        results.append(res)
    outside = sum(len(r.outside) for r in results)
    print(f"runs outside their certificate: {outside}" + ("  <-- A CERTIFICATE IS CONTRADICTED" if outside else ""))
    if args.out is not None:
        with atomic_output_dir(args.out, args.force, scenario.input_files, kind="bench") as tmp:
            names = tightness_figure(results, tmp / "tightness")
            for res in results:
                write_summary(res.to_dict(), tmp / f"{res.controller}.json")
        print(f"wrote {', '.join(names)} and {', '.join(f'{r.controller}.json' for r in results)} into {args.out}")
    return 1 if outside else 0


if __name__ == "__main__":
    sys.exit(main())
