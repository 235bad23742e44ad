"""Compile (or load from numba's on-disk cache) the kernels a job needs, on both cores.

Cold, the compiled closed loop takes about half a minute to build. Most of it is two independent
pieces: the RK4 step (the whole model inlined) and the per-sample work (control law, sensor,
forward kinematics). :func:`warm_in_parallel` builds the second, and the analysis kernels, in a
spawned process while this process builds the first and then the loop around both; the pieces
meet in numba's cache. Warm, each
call only loads the cache (a fraction of a second).
"""

from __future__ import annotations

import multiprocessing

import numpy as np

__all__ = ["warm", "warm_in_parallel"]


def _model():
    from .. import presets
    from .kernels import pack
    return pack(presets.mathworks())


def _segment(model):
    from .closed_loop import warm_segment
    warm_segment(model)


def _sampling(model):
    from .sampling import sample_step
    rows = 1
    state = np.array([1000.0, 62.0, 31.0])
    params = np.concatenate([np.ones(36), [0.6, 1.0], np.ones(3), [1000.0, 62, 31], [1300.0, 108, 72], [1.0]])
    outs = (np.zeros(rows), np.zeros((rows, 6)), np.zeros((rows, 6)), np.zeros((rows, 6)), np.zeros((rows, 6)),
            np.zeros((rows, 3)), np.zeros(rows))
    sample_step(0, 1e-3, np.zeros(12), 0, params, state, model, np.zeros(6), np.zeros((rows, 12)),
                np.zeros(rows, dtype=np.int64), False, np.zeros(6), np.empty((3, 6)),
                np.full((rows, 6), -1.0), np.full((rows, 6), 1.0), 1e6, np.inf, *outs)


def _loop(_model_unused):
    """The whole analytic closed loop (run_rk4), through the public entry point, one period."""
    from ..simulation import scenario_from_dict, simulate
    sc = scenario_from_dict({
        "plant": {"preset": "mathworks"},
        "task": {"q0": [0.0] * 6, "qd": [0.0] * 6, "duration": 1e-3, "control_period": 1e-3},
        "controller": [{"name": "w", "type": "tpd", "LP1": 1.0, "LP2": 1.0, "LD": 1.0, "alpha": 0.5}],
    })
    simulate(sc, "w")


def _analysis(_model_unused):
    from .. import fast, presets
    p, Q = presets.mathworks(), np.zeros((2, 6))
    for name in ("jacobian", "gravity_regressor", "mass_matrix"):
        getattr(fast, name)(p, Q)


_PIECES = {"segment": _segment, "sampling": _sampling, "loop": _loop, "analysis": _analysis}


def warm(pieces=("segment", "sampling", "loop", "analysis")) -> None:
    """Build the named pieces in this process."""
    model = _model()
    for name in pieces:
        _PIECES[name](model)


def _cached(module: str, function: str) -> bool:
    """Whether numba's cache already holds ``module.function`` (then loading it is quick)."""
    from pathlib import Path
    folder = Path(__file__).parent / "__pycache__"
    return any(folder.glob(f"{module}.{function}-*.nbi"))


def warm_in_parallel() -> None:
    """Build the closed loop and the analysis kernels using two processes (see the module doc);
    with a warm cache, just load it here."""
    if _cached("sampling", "sample_step") and _cached("closed_loop", "warm_segment"):
        warm()
        return
    ctx = multiprocessing.get_context("spawn")
    helper = ctx.Process(target=warm, args=(("sampling", "analysis"),), daemon=True)
    helper.start()
    try:
        # The helper builds the per-sample work first: it is cached by the time this process,
        # done with the RK4 step, builds the loop around both.
        warm(("segment", "loop"))
    finally:
        helper.join()
