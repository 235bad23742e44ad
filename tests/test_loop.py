"""One loop, two forms: the sampled-data loop in Python with the compiled law and the compiled RK4
plant plugged in gives the compiled loop's numbers bit for bit (the same sample, interval and
check routines), across disturbances, sensor effects, faults, stops, end-stops and actuator
dynamics; and each plant honours the interface."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import stewart as st
from stewart.simulation.engines import interval_pieces
from stewart.simulation.scenario import ActuatorFault

ROOT = Path(__file__).parents[1]


@pytest.fixture(scope="module")
def paper():
    return replace(st.load_scenario(ROOT / "scenarios" / "paper.toml"), duration=0.3)


def _bitwise(a, b):
    assert (a.status, a.rows, a.message) == (b.status, b.rows, b.message)
    for key in a.table:
        np.testing.assert_array_equal(a.table[key], b.table[key], err_msg=key)


CASES = {
    "impulse": {"disturbances": "keep"},
    "sensor-faults": {"noise_q": np.full(6, 1e-5), "noise_qdot": np.full(6, 1e-4), "seed": 4, "stale_start": 0.05,
                      "stale_periods": 7, "actuator_faults": (ActuatorFault(3, "capped", 1e4, 0.1, 0.2),)},
    "legs": {"measure": "legs", "noise_q": np.full(6, 1e-7), "seed": 1},
    "actuators": {"actuator_bandwidth": 20.0, "rate_limit": 2e6},
    "stop": {"stop_error": 0.9},
    "end-stop": {"stroke_limits": (3.12, 6.0)},
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_the_python_loop_with_the_compiled_law_is_the_compiled_loop(paper, case):
    changes = dict(CASES[case])
    if changes.pop("disturbances", None) is None:
        changes["duration"] = 0.3
    sc = replace(paper, **changes)
    for name in ("TCAC", "AC"):
        compiled, stepwise = st.simulate(sc, name), st.simulate(sc, name, driver="stepwise")
        assert stepwise.meta["driver"] == "compiled"
        _bitwise(compiled, stepwise)
    if case == "stop":
        assert compiled.status == "stopped"
    if case == "end-stop":
        assert compiled.status == "stroke_limit"


def test_interval_pieces_cut_at_the_edges_inside_only():
    assert interval_pieces(0.0, 1.0, [0.5], 1.0) == [(0.0, 0.5), (0.5, 1.0)]
    assert interval_pieces(0.0, 1.0, [0.0, 1.0, 2.0], 1.0) == [(0.0, 1.0)]
    assert interval_pieces(0.0, 1.0, [], 1.0) == [(0.0, 1.0)]


class _Constant:
    """A plug-in that commands a fixed force, or NaN from t_nan on."""

    name = "constant"

    def __init__(self, force, t_nan=np.inf):
        self.force, self.t_nan = force, t_nan

    def reset(self, platform, q0, qd, control_period):
        pass

    def step(self, t, q, qdot):
        return np.full(6, np.nan) if t >= self.t_nan else np.full(6, self.force)


def test_a_diverged_status_says_why(paper):
    nan = st.simulate(paper, _Constant(0.0, t_nan=0.01))
    assert nan.status == "diverged" and "the controller's force is not finite" in nan.message
    assert nan.table["t"][-1] == pytest.approx(0.01)
    wild = st.simulate(replace(paper, force_limit=1e15), _Constant(1e14))  # no actuator holds this: it runs away
    assert wild.status == "diverged" and "the state ran away" in wild.message
    assert np.all(np.isfinite(wild.table["q_Z"]))  # the runaway state itself is not recorded


def _compiled_routines():
    """Every compiled function of the loop's modules, by module and name."""
    from stewart._jit import closed_loop, sampling
    for module in (sampling, closed_loop):
        for name, obj in vars(module).items():
            if hasattr(obj, "py_func") and getattr(obj.py_func, "__module__", None) == module.__name__:
                yield f"{module.__name__}.{name}", obj.py_func


def test_no_routine_of_the_loop_takes_more_than_ten_arguments():
    """The loop's inputs travel in named groups (stewart._jit.loop_types), unpacked where they are
    used, not as positional lists (the per-sample routine once took 27 arguments)."""
    import inspect
    counts = {name: len(inspect.signature(fn).parameters) for name, fn in _compiled_routines()}
    assert {"stewart._jit.sampling.sample_step", "stewart._jit.closed_loop.run_rk4_periods"} <= set(counts)
    assert {name: n for name, n in counts.items() if n > 10} == {}


def test_the_problem_is_grouped_by_role(paper):
    """Each group holds its role's fields, so a routine gets the sensor or the actuators whole."""
    from stewart._jit.loop_types import Actuators, Disturbances, Problem, Sensor, Stops
    assert Problem._fields == ("control_period", "n_steps", "substeps", "REF", "sensor", "actuators", "disturbances",
                               "stops")
    assert Sensor._fields == ("noise", "SRC", "legs_mode")
    assert Actuators._fields == ("TAU_LO", "TAU_HI", "lag", "rate_limit")
    assert Disturbances._fields == ("d_start", "d_stop", "d_force", "edges")
    assert Stops._fields == ("singular_cond", "L_min", "L_max", "stop_error", "Ldot_max")


def test_a_bound_kernel_calls_the_overload_the_dispatcher_picks_for_the_same_types():
    # the Python-stepped loop calls its kernels through Bound (no type resolution per call): the same
    # compiled code, so the same numbers, and no new specialisation
    from stewart import presets
    from stewart._jit.bound import Bound
    from stewart._jit.kernels import jacobian_into, pack
    model, q = pack(presets.mathworks()), np.array([0.01, -0.02, 0.03, 0.04, -0.05, 0.06])
    expected, got = np.empty((6, 6)), np.empty((6, 6))
    jacobian_into(model, q, expected)
    before = len(jacobian_into.signatures)
    bound = Bound(jacobian_into)
    for _ in range(2):
        bound(model, q, got)
    np.testing.assert_array_equal(got, expected)
    assert bound.call is jacobian_into.overloads[jacobian_into.signatures[0]].entry_point
    assert len(jacobian_into.signatures) == before
