"""The Python loop for plug-in controllers: the compiled loop's numbers for the built-in laws, and a
user's law (tests/sliding_mode_plugin.py) that needs nothing outside its own file."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import stewart as st
from stewart.errors import ValidationError
from stewart.simulation.scenario import ActuatorFault
from sliding_mode_plugin import SlidingMode

ROOT = Path(__file__).parents[1]


@pytest.fixture(scope="module")
def paper():
    return replace(st.load_scenario(ROOT / "scenarios" / "paper.toml"), duration=0.6)


def _same(a, b, rtol=1e-9):
    assert a.status == b.status and a.rows == b.rows
    for key in a.table:
        x, y = a.table[key], b.table[key]
        scale = 1.0 + np.nanmax(np.abs(x)) if np.any(np.isfinite(x)) else 1.0
        assert np.array_equal(np.isnan(x), np.isnan(y)), key
        assert np.nanmax(np.abs(x - y), initial=0.0) <= rtol * scale, key


@pytest.mark.parametrize("name", ["TCAC", "AC"])
def test_builtin_laws_give_the_compiled_numbers(paper, name):
    sc = replace(paper, duration=2.2)  # through the impulse at 2 s
    compiled, python = st.simulate(sc, name), st.simulate(sc, name, driver="python")
    assert (compiled.meta["driver"], python.meta["driver"]) == ("compiled", "python")
    _same(compiled, python)


def test_same_numbers_with_noise_stale_samples_faults_and_leg_sensing(paper):
    sc = replace(paper, noise_q=np.full(6, 1e-5), noise_qdot=np.full(6, 1e-4), seed=3, stale_start=0.1,
                 stale_periods=20, actuator_faults=(ActuatorFault(leg=2, mode="capped", value=1e5, start=0.2,
                                                                  stop=0.4),))
    _same(st.simulate(sc, "TCAC"), st.simulate(sc, "TCAC", driver="python"))
    legs = replace(sc, measure="legs")
    _same(st.simulate(legs, "AC"), st.simulate(legs, "AC", driver="python"))


def test_pd_and_pid_too():
    sc = replace(st.load_scenario(ROOT / "scenarios" / "paper.toml"), duration=0.3)
    for ctrl in (st.control.LinearPD("PD", KP=2e5, KD=4e4), st.control.LegPID("PID", Kp=4e6, Ki=1e6, Kd=1e4)):
        _same(st.simulate(sc, ctrl), st.simulate(sc, ctrl, driver="python"))


def test_a_sliding_mode_plug_in_regulates(paper):
    sc = replace(paper, duration=3.0).without_disturbances()
    res = st.simulate(sc, SlidingMode())
    assert res.status == "completed" and res.meta["driver"] == "python" and res.controller == "SMC"
    e = np.column_stack([res.table[f"e_{a}"] for a in st.simulation.AXES])
    assert np.max(np.abs(e[-1])) < 0.02 * np.max(np.abs(e[0]))  # converged by 98 %
    assert np.all(np.isnan(res.table["phi_hat_1"]))  # no estimate: the column says so, not zeros
    # the sampled-data semantics hold for it too: the applied force is the clipped command
    clipped = np.clip(res.table["tau_cmd_1"], -sc.force_limit, sc.force_limit)
    np.testing.assert_array_equal(res.table["tau_1"], clipped)


def test_a_law_that_returns_nan_ends_as_diverged_with_the_rows_so_far(paper):
    class Broken(SlidingMode):
        def step(self, t, q, qdot):
            return np.full(6, np.nan) if t >= 0.1 else super().step(t, q, qdot)

    res = st.simulate(paper, Broken())
    assert res.status == "diverged" and res.rows == 201 and np.isnan(res.table["tau_1"][-1])


def test_refusals_name_the_problem(paper):
    with pytest.raises(ValidationError, match="analytic plant with rk4"):
        st.simulate(replace(paper, engine="mujoco"), SlidingMode())
    with pytest.raises(ValidationError, match="driver"):
        st.simulate(paper, SlidingMode(), driver="compiled")
    with pytest.raises(ValidationError, match="driver"):
        st.simulate(paper, "TCAC", driver="fast")
    with pytest.raises(ValidationError, match="reset"):
        st.simulate(paper, object())
