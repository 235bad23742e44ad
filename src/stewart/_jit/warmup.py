"""Compile (or load from numba's on-disk cache) the kernels a job needs, on both cores.

Cold, the compiled closed loop takes about half a minute of CPU to build. Most of it is two
independent pieces: the RK4 step (the whole model inlined) and the per-sample work (control law,
sensor, forward kinematics). :func:`warm_in_parallel` builds the first and then the loop around
both in one helper process, the second (and, for ``stewart reproduce``, the analysis kernels) in
another; the pieces meet in numba's cache, from which the calling process then loads them. Warm,
each call only loads the cache (a fraction of a second). The same two pieces are the stepwise
loop's (``advance_period``, ``sample_step``), so a warm-up serves every driver.
"""

from __future__ import annotations

import numpy as np

__all__ = ["warm", "warm_in_parallel"]


def _model():
    from .. import presets
    from .kernels import pack
    return pack(presets.mathworks())


def _one_period(model):
    """A law, problem, record and loop state of one period, typed as :func:`stewart.simulate` types them."""
    from .control_law import BOUNDED_LAYOUT, KIND_BOUNDED, REF_ROWS, pack_params
    from .loop_types import Actuators, Disturbances, Law, LoopState, Problem, Record, Sensor, Stops
    rows = 1
    state = np.array([1000.0, 62.0, 31.0])
    one6, one3 = np.ones(6), np.ones(3)
    params = pack_params(BOUNDED_LAYOUT, LP1=one6, LP2=one6, LD=one6, KP1=one6, KP2=one6, KD=one6, alpha=0.6,
                         epsilon=1.0, Gamma=one3, phi_min=[1000.0, 62, 31], phi_max=[1300.0, 108, 72], adaptive=1.0)
    rec = Record(np.zeros(rows), np.zeros((rows, 6)), np.zeros((rows, 6)), np.zeros((rows, 6)), np.zeros((rows, 6)),
                 np.zeros((rows, 3)), np.zeros(rows))
    problem = Problem(1e-3, 0, 1, np.zeros((rows, len(REF_ROWS), 6)),
                      Sensor(np.zeros((rows, 12)), np.zeros(rows, dtype=np.int64), False),
                      Actuators(np.full((rows, 6), -1.0), np.full((rows, 6), 1.0), 0.0, np.inf),
                      Disturbances(np.zeros(0), np.zeros(0), np.zeros((0, 6)), np.zeros(0)),
                      Stops(1e6, -np.inf, np.inf, np.inf))
    st = LoopState(np.zeros(12), np.zeros(6), np.zeros(6), np.zeros(6))
    return Law(KIND_BOUNDED, params, state, model), problem, rec, st


def _segment(model):
    """The RK4 step (the whole model inlined), through the stepwise loop's RK4 plant."""
    from .closed_loop import advance_period
    _law, problem, _rec, st = _one_period(model)
    advance_period(model, 0, problem.control_period, problem.substeps, problem.disturbances, problem.actuators, st)


def _sampling(model):
    """The per-sample work: sensor, control law, forward kinematics, actuator limit and status."""
    from .sampling import sample_step
    law, problem, rec, st = _one_period(model)
    sample_step(0, law, problem, rec, st, np.empty((3, 6)))


def _loop(_model_unused):
    """The whole analytic closed loop (run_rk4_periods), through the public entry point, one period."""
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


def _cached(dispatcher) -> bool:
    """Whether numba's cache already holds ``dispatcher``'s index (then loading it is quick).

    Asked of the dispatcher's own cache, so that the answer holds wherever the cache lives (the
    source tree's ``__pycache__``, or ``NUMBA_CACHE_DIR`` when that is set).
    """
    from pathlib import Path
    cache = getattr(dispatcher, "_cache", None)
    try:
        return Path(cache._cache_path, cache._cache_file._index_name).is_file()
    except AttributeError:  # no cache (cache=False, or another numba layout): treat as cold
        return False


#: What a helper runs (``python -c``). Its first lines, before any heavy import (numpy, numba:
#: seconds), make it die with this process and leave Ctrl-C to it: a multiprocessing "spawn" child
#: would first import this command's whole main module, and could only then be told.
_HELPER_CODE = """\
import ctypes, os, signal, sys
signal.signal(signal.SIGINT, signal.SIG_IGN)
try:
    ctypes.CDLL(None).prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG (Linux)
except (OSError, AttributeError):
    pass
if os.getppid() != {parent}:
    os._exit(1)
sys.path.insert(0, {root!r})
from stewart._proc import init_worker
init_worker({parent})
from stewart._jit.warmup import warm
warm({pieces!r})
"""


def _start_helper(pieces):
    import os
    import subprocess
    import sys
    from pathlib import Path
    root = str(Path(__file__).resolve().parents[2])  # the folder that holds this stewart package
    code = _HELPER_CODE.format(parent=os.getpid(), root=root, pieces=tuple(pieces))
    return subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.DEVNULL)


#: The pieces each helper builds, in order: the RK4 step and then the loop around both pieces in
#: one, the per-sample work (and the analysis kernels) in the other. The second is cached by the
#: time the first, done with the RK4 step, builds the loop around both.
SPLIT = (("segment", "loop"), ("sampling", "analysis"))
#: What `stewart run` needs: the closed loop only.
LOOP_SPLIT = (("segment", "loop"), ("sampling",))


def loop_cached() -> bool:
    """Whether numba's cache holds the closed loop's pieces (loading them then takes a fraction of a second)."""
    from .closed_loop import _rk4_segment, run_rk4_periods
    from .sampling import sample_step
    return all(_cached(kernel) for kernel in (_rk4_segment, sample_step, run_rk4_periods))


def warm_in_parallel(split=SPLIT) -> None:
    """Build the pieces of ``split`` (one tuple of piece names per helper process, see the module
    doc), then load them here from the cache; with a warm cache, just load it.

    This process only waits while the helpers compile, so that Ctrl-C or SIGTERM is handled at
    once (a compiling process runs LLVM for seconds on end, deaf to signals): it ends the helpers
    and returns the interrupt. Killed, it takes the helpers with it.
    """
    pieces = tuple(name for share in split for name in share)
    if loop_cached():
        warm(pieces)
        return
    helpers = []
    try:
        # The second helper builds the per-sample work first: it is cached by the time the first,
        # done with the RK4 step, builds the loop around both.
        for share in split:
            helpers.append(_start_helper(share))
        for helper in helpers:
            helper.wait()
    except BaseException:
        for helper in helpers:
            helper.kill()
        for helper in helpers:
            helper.wait()
        raise
    warm(pieces)  # from the cache now (or built here, if a helper failed)
