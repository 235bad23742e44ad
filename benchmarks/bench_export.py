"""The exported C controller's step: median, 99.99th percentile and worst time over 1e6 calls, and how many
took over 10 us (goal: median under 2 us, worst under 10 us on this machine), against the same law called
from the compiled loop and the NumPy law.

For each case the controller is exported (`stewart export`), built with the system compiler, and a C
harness calls ``stewart_controller_step`` 1e6 times on the measurements of a recorded run (cycled, with a
reset at each start), timing every call with clock_gettime(CLOCK_MONOTONIC) (its own cost, about 20 ns,
included). The compiled-loop figure is the C law as the simulator calls it (numba, per call over a batch);
the NumPy figure is the reference law's Python ``step`` (:mod:`stewart.control`), per call. Below each case,
the same timing around a busy wait as long as the step's median: its tail (the 99.99th percentile, the worst,
the count over 10 us) is the machine's alone (the scheduler, a virtual CPU's preemption), and a step's tail
that matches it is the machine's too. `demo/TCAC-ff` evaluates the demo's motion and its feedforward (the mass
matrix and the bias forces) on board at every step; `demo/TCAC-ff rows` is the same controller exported with
``--sampled-reference``, which reads them from precomputed rows.

    .venv/bin/python benchmarks/bench_export.py [--calls N] [--fifo]
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from stewart.deploy import export_controller, measurements
from stewart.simulation import load_scenario, simulate

#: median, 99.99th percentile, worst [us] and the count over 10 us
Tail = tuple[float, float, float, int]
SCENARIOS = Path(__file__).parents[1] / "src" / "stewart" / "scenarios"
#: (scenario, controller, the reference as sampled rows): the demo's motion and its feedforward are evaluated on
#: board at every step, unless exported with --sampled-reference
CASES = (("paper", "TCAC", False), ("paper", "AC", False), ("demo", "TCAC-ff", False), ("demo", "TCAC-ff", True),
         ("demo", "PID", False))

HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "stewart_controller.h"

static int cmp(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    const long calls = atol(argv[1]);
    FILE *f = fopen(argv[2], "rb");
    fseek(f, 0, SEEK_END);
    const long rows = ftell(f) / (12 * sizeof(double));
    fseek(f, 0, SEEK_SET);
    double *in = malloc(rows * 12 * sizeof(double)), *dt = malloc(calls * sizeof(double));
    if (fread(in, sizeof(double), rows * 12, f) != (size_t)(rows * 12))
        return 1;
    stewart_controller c;
    stewart_controller_init(&c, NULL);
    double force[6], sink = 0.0;
    struct timespec t0, t1;
    for (long i = 0; i < calls; i++) /* touch every page of the timings first */
        dt[i] = 0.0;
    for (long row = 0; row < rows; row++) /* and warm the caches with one untimed pass */
        stewart_controller_step(&c, in + 12 * row, in + 12 * row + 6, force);
    for (long i = 0; i < calls; i++) {
        const long row = i % rows;
        if (row == 0)
            stewart_controller_reset(&c);
        clock_gettime(CLOCK_MONOTONIC, &t0);
        stewart_controller_step(&c, in + 12 * row, in + 12 * row + 6, force);
        clock_gettime(CLOCK_MONOTONIC, &t1);
        dt[i] = (t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec);
        sink += force[0];
    }
    long over = 0;
    for (long i = 0; i < calls; i++)
        over += dt[i] > 10e3;
    qsort(dt, calls, sizeof(double), cmp);
    printf("%.1f %.1f %.1f %ld %d %g\n", dt[calls / 2], dt[(long)(0.9999 * calls)], dt[calls - 1], over, c.status, sink);
    /* the control: the same timing around a busy wait as long as the step's median, whose tail is the machine's */
    const double window = dt[calls / 2];
    for (long i = 0; i < calls; i++) {
        clock_gettime(CLOCK_MONOTONIC, &t0);
        do
            clock_gettime(CLOCK_MONOTONIC, &t1);
        while ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec) < window);
        dt[i] = (t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec);
    }
    over = 0;
    for (long i = 0; i < calls; i++)
        over += dt[i] > 10e3;
    qsort(dt, calls, sizeof(double), cmp);
    printf("%.1f %.1f %.1f %ld\n", dt[calls / 2], dt[(long)(0.9999 * calls)], dt[calls - 1], over);
    return 0;
}
"""


def _c_step(folder: Path, inputs: np.ndarray, calls: int, fifo: bool) -> tuple[Tail, Tail]:
    (folder / "bench_main.c").write_text(HARNESS)
    (folder / "inputs.bin").write_bytes(np.ascontiguousarray(inputs, dtype="<f8").tobytes())
    subprocess.run(["make", "-s", "-C", str(folder), "libstewart_controller.a"], check=True)
    subprocess.run(["cc", "-O2", "-std=c99", "-I", str(folder), "-o", str(folder / "bench"), str(folder / "bench_main.c"),
                    str(folder / "libstewart_controller.a"), "-lm"], check=True)
    command = [str(folder / "bench"), str(calls), str(folder / "inputs.bin")]
    if fifo:
        command = ["chrt", "-f", "50", *command]
    out = subprocess.run(command, check=True, capture_output=True, text=True).stdout.split()
    step = (float(out[0]) / 1e3, float(out[1]) / 1e3, float(out[2]) / 1e3, int(out[3]))
    empty = (float(out[6]) / 1e3, float(out[7]) / 1e3, float(out[8]) / 1e3, int(out[9]))
    return step, empty


def _loop_law(sc, name: str, inputs: np.ndarray, repeats: int = 5) -> float:
    """us per call of the C law as the compiled loop calls it (numba), median of ``repeats`` batches."""
    from numba import njit

    from stewart._jit.control_law import control_step
    from stewart._jit.packed_model import pack
    from stewart.simulation.simulator import prepare_controller

    @njit(cache=False)
    def batch(kind, params, state0, model, Q, REF, control_period):
        tau = np.empty(6)
        state = state0.copy()
        acc = 0.0
        for k in range(Q.shape[0]):
            acc += control_step(kind, params, state, model, Q[k, :6].copy(), Q[k, 6:].copy(), REF, k, control_period, tau)
        return acc

    p = prepare_controller(sc, name, len(inputs))
    kind, params, state0 = p.kernel
    model, Q = pack(sc.model), np.ascontiguousarray(inputs)
    batch(kind, params, state0, model, Q[:10], p.REF, sc.control_period)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        batch(kind, params, state0, model, Q, p.REF, sc.control_period)
        times.append((time.perf_counter() - t0) / len(Q))
    return float(np.median(times)) * 1e6


def _numpy_law(sc, name: str, inputs: np.ndarray, calls: int = 2000) -> float:
    """us per call of the NumPy reference law's step."""
    from stewart.simulation.simulator import prepare_controller

    ctrl = prepare_controller(sc, name, 2, compiled=False).controller
    n = min(calls, len(inputs))
    t0 = time.perf_counter()
    for k in range(n):
        ctrl.step(k * sc.control_period, inputs[k, :6], inputs[k, 6:])
    return (time.perf_counter() - t0) / n * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--calls", type=int, default=1_000_000)
    ap.add_argument("--fifo", action="store_true", help="run the C harness as a real-time task (chrt -f 50; needs the right)")
    args = ap.parse_args()
    print(f"{'case':<19} {'C median':>9} {'p99.99':>7} {'worst':>7} {'>10us':>6} {'loop law':>9} {'NumPy law':>10}  "
          "[us per step]  goal: median < 2, worst < 10")
    for scenario, name, sampled in CASES:
        sc = load_scenario(SCENARIOS / f"{scenario}.toml")
        result = simulate(sc, name)
        inputs = measurements(sc, result)
        folder = Path(tempfile.mkdtemp(prefix="stewart-bench-export-"))
        try:
            export_controller(sc, name, folder, sampled_reference=sampled)
            (median, p9999, worst, over), empty = _c_step(folder, inputs, args.calls, args.fifo)
        finally:
            shutil.rmtree(folder, ignore_errors=True)
        loop, numpy_law = _loop_law(sc, name, inputs), _numpy_law(sc, name, inputs)
        verdict = "meets" if median < 2 and worst < 10 else "misses"
        case = f"{scenario}/{name}" + (" rows" if sampled else "")
        print(f"{case:<19} {median:9.3f} {p9999:7.3f} {worst:7.2f} {over:6d} {loop:9.3f} {numpy_law:10.1f}  "
              f"{verdict}")
        print(f"{'  (busy wait)':<19} {empty[0]:9.3f} {empty[1]:7.3f} {empty[2]:7.2f} {empty[3]:6d}   the same timing around "
              "a wait of the median: the machine's own tail")


if __name__ == "__main__":
    main()
