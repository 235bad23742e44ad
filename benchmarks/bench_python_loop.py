"""The Python loop for plug-in controllers: microseconds per control period on `paper` (4 s, 8000
periods), for a controller that costs nothing (the loop's own overhead: sensing, cond_F(J), clip,
the compiled RK4 step), for the sliding-mode plug-in of docs/control.md ("Adding a controller in one
file", its code block run as printed there) and for the built-in TCAC law run through it (its NumPy
step), against the compiled loop. Prints medians.

Run: .venv/bin/python benchmarks/bench_python_loop.py [repeats]
"""

from __future__ import annotations

import re
import sys
import time
import types
from pathlib import Path

import numpy as np

import stewart as st

SCENARIO = Path(__file__).parents[1] / "scenarios" / "paper.toml"
CONTROL_DOC = Path(__file__).parents[1] / "docs" / "control.md"


def docs_sliding_mode():
    """The SlidingMode class of docs/control.md's code block `# smc_law.py`, executed as printed."""
    block = re.search(r"```python\n(# smc_law\.py\n.*?)```", CONTROL_DOC.read_text(encoding="utf-8"), re.S)
    module = types.ModuleType("smc_law")
    exec(compile(block.group(1), str(CONTROL_DOC), "exec"), module.__dict__)
    return module.SlidingMode


class Hold:
    """Holds the legs at zero force: a plug-in whose own cost is nil."""

    name = "hold"

    def reset(self, platform, q0, qd, control_period):
        pass

    def step(self, t, q, qdot):
        return np.zeros(6)


def _per_period(sc, ctrl, driver, repeats):
    st.simulate(sc, ctrl, driver=driver)  # compile / warm
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = st.simulate(sc, ctrl, driver=driver)
        times.append((time.perf_counter() - t0) / res.rows)
    return 1e6 * float(np.median(times))


def main(repeats: int = 5) -> None:
    sc = st.load_scenario(SCENARIO)
    print(f"python loop, zero-cost plug-in: median {_per_period(sc, Hold(), 'python', repeats):.1f} us/period")
    smc = docs_sliding_mode()()
    print(f"python loop, docs' sliding mode: median {_per_period(sc, smc, 'python', repeats):.1f} us/period")
    print(f"python loop, TCAC's NumPy step: median {_per_period(sc, 'TCAC', 'python', repeats):.1f} us/period")
    print(f"compiled loop, TCAC:            median {_per_period(sc, 'TCAC', 'auto', repeats):.2f} us/period")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 5)
