"""Certified force bounds over boxes: gap and time of `force_bound` on boxes of half-width 0.05, and
the time to re-certify a new gain set on an enclosed box. Prints medians.

Run: .venv/bin/python benchmarks/bench_certify.py [n_boxes]
"""

from __future__ import annotations

import sys
import time

import numpy as np

import stewart as st
from stewart.certify import certify_gains, enclose_box, force_bound
from stewart.control.gains import BoundedGains

PAPER_TCAC = BoundedGains(LP1=5e4, LP2=5e4, LD=1e5, KP1=1.0, KP2=1.0, KD=0.2, alpha=0.6, Gamma=5.0,
                          epsilon=500.0, phi_min=[1000.0, 62.0, 31.0], phi_max=[1300.0, 108.0, 72.0],
                          phi0=[1000.0, 62.0, 31.0])


def main(n_boxes: int = 3) -> None:
    platform = st.presets.mathworks()
    rng = np.random.default_rng(0)
    gaps, secs, leaves, cpu = [], [], [], []
    for _ in range(n_boxes):
        centre = rng.uniform(-0.3, 0.3, 6)
        cpu0 = time.process_time()
        cert = force_bound(platform, centre - 0.05, centre + 0.05, PAPER_TCAC, rel_gap=0.05, max_leaves=4096)
        cpu.append(time.process_time() - cpu0)  # CPU time: wall time on a shared machine measures the others
        gaps.append(cert.gap)
        secs.append(cert.seconds)
        leaves.append(cert.leaves)
        print(f"box at {np.round(centre, 3).tolist()}: gap {cert.gap:.4f}, {cert.leaves} leaves, {cert.seconds:.1f} s "
              f"({cpu[-1]:.1f} s CPU)")
    print(f"force_bound, half-width 0.05, {n_boxes} boxes: median gap {np.median(gaps):.4f}, "
          f"median {np.median(secs):.1f} s ({np.median(cpu):.1f} s CPU), median {int(np.median(leaves))} leaves")

    centre = np.array([0.1, 0.0, 0.05, 0.02, -0.03, 0.1])
    enc = enclose_box(platform, centre - 0.05, centre + 0.05, gains=PAPER_TCAC, max_leaves=4096)
    times = []
    for k in range(50):
        g = BoundedGains(LP1=5e4 * (1 + 0.01 * k), LP2=5e4, LD=1e5, KP1=1.0, KP2=1.0, KD=0.2, alpha=0.6,
                         Gamma=5.0, epsilon=500.0, phi_min=[1000.0, 62.0, 31.0],
                         phi_max=[1300.0, 108.0, 72.0], phi0=[1000.0, 62.0, 31.0])
        t0 = time.perf_counter()
        certify_gains(enc, g)
        times.append(time.perf_counter() - t0)
    print(f"certify_gains on {enc.n_leaves} leaves: median {1e3 * np.median(times):.2f} ms")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
