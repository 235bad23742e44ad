"""Cost of ``dataclasses.replace`` on a loaded Scenario, which validates the new scenario again.

Campaigns, design studies and the tests derive scenarios from a loaded one by replacing a few
fields (a shorter duration, no disturbances); every replace re-runs the scenario's checks, so its
cost is paid once per derived scenario. The scenario is ``scenarios/paper.toml``; each timing run
does ``--calls`` replaces, and the median over ``--repeats`` runs is quoted per call.

    .venv/bin/python benchmarks/bench_scenario_replace.py [--calls 1000] [--repeats 15]

Target: at most 1 ms per replace, median, on a quiet machine.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from timing import median_time  # benchmarks/timing.py, beside this script

from stewart.simulation import load_scenario

PAPER = Path(__file__).resolve().parents[1] / "scenarios" / "paper.toml"
TARGET_MS = 1.0  #: per replace [ms]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--calls", type=int, default=1000, help="replaces per timing run")
    ap.add_argument("--repeats", type=int, default=15, help="timing runs (median quoted)")
    args = ap.parse_args()

    scenario = load_scenario(PAPER)

    def replaces() -> None:
        for _ in range(args.calls):
            dataclasses.replace(scenario, duration=scenario.control_period, disturbances=())

    replaces()  # first call outside the medians: imports and caches on the validation path
    median, low, high = median_time(replaces, args.repeats)
    per_call_ms = 1e3 * median / args.calls
    verdict = "within" if per_call_ms <= TARGET_MS else "OVER"
    print(
        f"dataclasses.replace of a Scenario: median {per_call_ms:.3f} ms per call "
        f"(min {1e3 * low / args.calls:.3f}, max {1e3 * high / args.calls:.3f}; "
        f"{args.repeats} runs of {args.calls} calls); {verdict} the {TARGET_MS:g} ms target"
    )


if __name__ == "__main__":
    main()
