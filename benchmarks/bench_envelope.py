"""The certified envelope: the cost of one leaf enclosure of the force bound and of one enclosure of M
(with the model's NumPy route beside it), of `certify_scenario` on `scenarios/certified.toml`, of
building a `DesignRegion`, and of re-evaluating the chain for a new gain set on it. Prints medians.

Run: .venv/bin/python benchmarks/bench_envelope.py [repeats]
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from flint import arb

import stewart as st
from stewart.certify import enclose, inertia
from stewart.certify.arb import box_balls
from stewart.certify.design_region import DesignRegion
from stewart.certify.dual import dual_box, gradients, values
from stewart.certify.enclose import _leaf_bounds
from stewart.certify.envelope import certify_scenario
from stewart.certify.inertia import _mass_enclosure
from stewart.dynamics.model import _mass_matrix
from stewart.simulation import build_controller

SCENARIO = Path(__file__).parents[1] / "scenarios" / "certified.toml"


def leaf_times(sc, name: str = "TCAC", limit: int = 512, repeats: int = 1) -> np.ndarray:
    """CPU seconds of the leaf enclosures (uncached) of the force certificate of controller ``name``:
    up to ``limit`` of the leaves that certificate encloses, in its order, each ``repeats`` times."""
    boxes = []
    cached = enclose._leaf_bounds

    def recording(key, lower_bytes, upper_bytes):
        boxes.append((key, lower_bytes, upper_bytes))
        return cached(key, lower_bytes, upper_bytes)

    enclose._leaf_bounds = recording  # leaf_bounds looks it up by name at each call
    try:
        certify_scenario(sc, name, theorem=False)
    finally:
        enclose._leaf_bounds = cached
    times = []
    for _ in range(repeats):
        for key, lower_bytes, upper_bytes in boxes[:limit]:
            cpu0 = time.process_time()
            cached.__wrapped__(key, lower_bytes, upper_bytes)  # the enclosure itself, past the cache
            times.append(time.process_time() - cpu0)
    return np.array(times)


def _numpy_mass_enclosure(key, lower_bytes, upper_bytes):
    """The enclosure of M as ``mass_enclosure`` formed it before its twin on sparse dual numbers: the
    model's ``_mass_matrix`` on dense dual numbers over the box and on the centre's balls (the same balls
    as the twin's), then the same mean-value form and intersections, for comparison."""
    platform = key.platform
    lo, hi = np.frombuffer(lower_bytes), np.frombuffer(upper_bytes)
    balls = box_balls(lo, hi)
    centre = 0.5 * (lo + hi)
    dq = np.array([b - arb(c) for b, c in zip(balls, centre)], dtype=object)
    M_dual = _mass_matrix(platform, dual_box(balls))
    M_direct, D = values(M_dual), gradients(M_dual, 6)
    M_centre = _mass_matrix(platform, box_balls(centre, centre))
    M_mv = M_centre + sum(D[j] * dq[j] for j in range(6))
    M_box = np.array([[inertia._meet(x, y) for x, y in zip(rx, ry)] for rx, ry in zip(M_direct, M_mv)], dtype=object)
    return inertia._symmetric_enclosure(M_box), M_centre, D, dq


def mass_times(sc, name: str = "TCAC", limit: int = 256, repeats: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """CPU seconds per enclosure of M (uncached) over the leaves the certificate of controller ``name``
    encloses M on (up to ``limit``, each ``repeats`` times): ``mass_enclosure`` itself, and the model's
    NumPy route to the same enclosure (:func:`_numpy_mass_enclosure`), interleaved."""
    boxes = []
    cached = inertia._mass_enclosure

    def recording(key, lower_bytes, upper_bytes):
        boxes.append((key, lower_bytes, upper_bytes))
        return cached(key, lower_bytes, upper_bytes)

    inertia._mass_enclosure = recording  # mass_enclosure looks it up by name at each call
    try:
        _leaf_bounds.cache_clear()
        cached.cache_clear()
        certify_scenario(sc, name, theorem=False)
    finally:
        inertia._mass_enclosure = cached
    boxes = list(dict.fromkeys(boxes))[:limit]  # each leaf once, in the certificate's order
    now, numpy_route = [], []
    for _ in range(repeats):
        for box in boxes:
            cpu0 = time.process_time()
            cached.__wrapped__(*box)  # the enclosure itself, past the cache
            cpu1 = time.process_time()
            _numpy_mass_enclosure(*box)
            numpy_route.append(time.process_time() - cpu1)
            now.append(cpu1 - cpu0)
    return np.array(now), np.array(numpy_route)


def main(repeats: int = 3) -> None:
    sc = st.load_scenario(SCENARIO)
    times = leaf_times(sc, repeats=repeats)
    print(f"leaf enclosure (the force bound's, TCAC): median {1e3 * np.median(times):.2f} ms CPU over {times.size} leaves "
          f"(quartiles {1e3 * np.percentile(times, 25):.2f}, {1e3 * np.percentile(times, 75):.2f} ms)")
    now, numpy_route = mass_times(sc, repeats=repeats)
    print(f"enclosure of M (mass_enclosure, TCAC's region): median {1e3 * np.median(now):.2f} ms CPU over {now.size} "
          f"(quartiles {1e3 * np.percentile(now, 25):.2f}, {1e3 * np.percentile(now, 75):.2f} ms); the model's "
          f"NumPy route on dense duals to the same enclosure: median {1e3 * np.median(numpy_route):.2f} ms "
          f"({np.median(numpy_route) / np.median(now):.2f}x)")
    for name in ("TCAC", "AC"):
        secs, cpu = [], []
        for _ in range(repeats):
            # each repeat from cold: the leaves enclosed by the previous one are kept per process
            _leaf_bounds.cache_clear()
            _mass_enclosure.cache_clear()
            cpu0 = time.process_time()
            env = certify_scenario(sc, name, theorem=False)
            cpu.append(time.process_time() - cpu0)
            secs.append(env.seconds)
        print(f"certify_scenario {name}: median {np.median(secs):.1f} s ({np.median(cpu):.1f} s CPU) over {repeats}; "
              f"{env.iterations} iteration(s); "
              f"|tau| <= {env.force_bound:.4g} N (a pose reaches {np.max(env.force.lower):.4g} N, gap "
              f"{env.force.gap:.3f}); R = q_d +- {env.radius.max():.4f}")
    env = certify_scenario(sc, "AC", theorem=False)
    _leaf_bounds.cache_clear()
    _mass_enclosure.cache_clear()
    t0, cpu0 = time.perf_counter(), time.process_time()
    region = DesignRegion.build(sc, "AC", *env.region, max_leaves=1024)
    print(f"DesignRegion.build over the AC region: {time.perf_counter() - t0:.1f} s "
          f"({time.process_time() - cpu0:.1f} s CPU, from cold), {region.enclosure.n_leaves} leaves")
    gains = build_controller(sc.controller("AC")).bound_gains(sc.model)
    rng = np.random.default_rng(0)
    times, certified = [], 0
    for _ in range(200):
        s = np.exp(rng.uniform(-0.5, 0.5, 3))
        g = replace(gains, LP1=gains.LP1 * s[0], LD=gains.LD * s[1], KD=gains.KD * s[2])
        t0 = time.perf_counter()
        e = region.envelope(g)
        times.append(time.perf_counter() - t0)
        certified += e.certified
    print(f"DesignRegion.envelope on 200 random gain sets: median {1e3 * np.median(times):.2f} ms, "
          f"{certified} certified")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
