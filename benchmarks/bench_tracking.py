"""Reference-tracking speed: a 4 s sine on the mathworks plant at T_c = 0.5 ms (8000 periods).

Prints the median wall time of a compiled tracking run per controller type (target <= 0.1 s), the
Python plug-in path in us per period (target <= 200 us: a small PD plug-in written here that tracks
the reference it is given, on the compiled model; a plug-in that returns a fixed force shows the
loop's own share; the same PD on the NumPy model and the built-in TCAC's NumPy step are reported,
not judged: each NumPy model call costs 50-100 us), and, for comparison, the
set-point run of scenarios/paper.toml with the same timing (its target: within 10 % of the last
commit's figure, which is measured against a worktree of it; printed here, not judged).

    .venv/bin/python benchmarks/bench_tracking.py [--repeats N]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from timing import median_time

import stewart as st
from stewart.simulation import load_scenario, scenario_from_dict, simulate

PAPER = Path(__file__).parents[1] / "scenarios" / "paper.toml"
COMPILED_TARGET, PYTHON_TARGET = 0.1, 200e-6  # [s a run], [s a period]

PHI = {"Gamma": [1e5, 1e4, 1e4], "epsilon": 0.5, "phi_min": [1000, 60, 30], "phi_max": [1400, 120, 80]}
TERMINAL = {"LP1": 5e4, "LP2": 5e4, "LD": 1e5, "KP1": 10, "KP2": 10, "KD": 10, "alpha": 0.6}
CONTROLLERS = [
    {"name": "TCAC", "type": "tcac", **TERMINAL, **PHI},
    {"name": "TCAC-ff", "type": "tcac", "feedforward": "reference", **TERMINAL, **PHI},
    {"name": "AC", "type": "ac", "LP": 1e5, "LD": 1e5, "KP": 10, "KD": 10, **PHI},
    {"name": "TPD", "type": "tpd", **TERMINAL},
    {"name": "PD", "type": "pd", "KP": 2e5, "KD": 4e4},
    {"name": "PID", "type": "pid"},
    {"name": "PIDf", "type": "pid", "rate": "filtered"},
]


def sine_scenario():
    return scenario_from_dict({
        "name": "sine", "plant": {"preset": "mathworks"},
        "task": {"duration": 4.0, "control_period": 5e-4, "force_limit": 5e5, "transient": 1.0,
                 "reference": {"type": "sine", "offset": [0.0] * 6, "amplitude": [0.2, 0.1, 0.1, 0.05, 0.05, 0.1],
                               "omega": [3.0] * 6}},
        "controller": CONTROLLERS})


class TrackingPD:
    """A plug-in PD with the model's gravity along the reference: J^-T [G - KP e - KD e']."""

    name, type = "plugin-PD", "plugin-pd"

    def reset(self, platform, q0, qd, control_period, reference=None):
        self.platform, self.reference = platform, reference

    def step(self, t, q, qdot):
        qd, qd_dot, _ = (a[0] for a in self.reference.evaluate(np.array([t])))
        w = st.gravity(self.platform, q) - 2e5 * (q - qd) - 4e4 * (qdot - qd_dot)
        return np.linalg.solve(st.jacobian(self.platform, q).T, w)


class TrackingPDCompiled(TrackingPD):
    """The same PD on the compiled model (:mod:`stewart.fast`, one state a call): the way to write a
    plug-in whose own model calls should not dominate its period (each NumPy model call costs
    50-100 us, the compiled one a few)."""

    name, type = "plugin-PD-fast", "plugin-pd-fast"

    def step(self, t, q, qdot):
        from stewart import fast
        qd, qd_dot, _ = (a[0] for a in self.reference.evaluate(np.array([t])))
        w = fast.gravity(self.platform, q) - 2e5 * (q - qd) - 4e4 * (qdot - qd_dot)
        return np.linalg.solve(fast.jacobian(self.platform, q).T, w)


class HoldForce:
    """A plug-in that returns the legs' gravity share at q(0) every period: what is left is the
    Python loop's own cost per period (sensing, the RK4 plant, the records), for the reading of
    the two rows above it."""

    name, type = "plugin-hold", "plugin-hold"

    def reset(self, platform, q0, qd, control_period, reference=None):
        self.tau = np.linalg.solve(st.jacobian(platform, q0).T, st.gravity(platform, q0))

    def step(self, t, q, qdot):
        return self.tau


def verdict(value: float, target: float) -> str:
    return "meets" if value <= target else "MISSES"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--python-repeats", type=int, default=3)
    args = ap.parse_args()
    sc = sine_scenario()
    t0 = time.perf_counter()
    for c in CONTROLLERS:
        simulate(replace(sc, duration=sc.control_period), c["name"])
    print(f"first calls (numba cache load or compile): {time.perf_counter() - t0:.2f} s")
    print(f"scenario {sc.name}: {sc.duration:g} s at {sc.control_period * 1e3:g} ms = {sc.n_steps} periods, "
          f"RK4 with {sc.substeps} substep(s) per period")
    rows = []
    for c in CONTROLLERS:
        med, lo, hi = median_time(lambda c=c: simulate(sc, c["name"]), args.repeats)
        rows.append((f"compiled {c['name']} ({c['type']})", med, lo, hi, med / sc.n_steps * 1e6,
                     f"<= {COMPILED_TARGET:g} s", verdict(med, COMPILED_TARGET)))
    # The target is the plug-in path: the loop plus a plug-in on the compiled model. The two rows on
    # the NumPy model (the built-in TCAC's readable step, which is the compiled law's oracle, and the
    # same PD written on st.gravity / st.jacobian) are printed for what they cost, not judged.
    for label, ctrl, driver, judged in (("python plug-in PD, compiled model", TrackingPDCompiled(), "auto", True),
                                        ("python loop alone (fixed force)", HoldForce(), "auto", True),
                                        ("python plug-in PD, NumPy model", TrackingPD(), "auto", False),
                                        ("python TCAC (driver=python)", "TCAC", "python", False)):
        med, lo, hi = median_time(lambda ctrl=ctrl, driver=driver: simulate(sc, ctrl, driver=driver),
                                     args.python_repeats)
        per = med / sc.n_steps
        rows.append((label, med, lo, hi, per * 1e6, f"<= {PYTHON_TARGET * 1e6:g} us/period" if judged else "(NumPy model)",
                     verdict(per, PYTHON_TARGET) if judged else "(reported)"))
    paper = load_scenario(PAPER)
    for name in [c.name for c in paper.controllers]:
        med, lo, hi = median_time(lambda name=name: simulate(paper, name), args.repeats)
        rows.append((f"set point paper {name}", med, lo, hi, med / paper.n_steps * 1e6,
                     "<= 1.1 x last commit", "(compare)"))
    print(f"{'run':<34} {'median [s]':>11} {'min [s]':>9} {'max [s]':>9} {'us/period':>10}  {'target':<22} verdict")
    for label, med, lo, hi, per, target, ok in rows:
        print(f"{label:<34} {med:>11.4f} {lo:>9.4f} {hi:>9.4f} {per:>10.2f}  {target:<22} {ok}")


if __name__ == "__main__":
    main()
