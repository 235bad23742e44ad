"""The Python loop for plug-in controllers: the compiled loop's numbers for the built-in laws, and a
user's law (tests/sliding_mode_plugin.py) that needs nothing outside its own file: it regulates,
tracks a reference, and registers itself as the scenario type "smc"."""

import importlib.util
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from sliding_mode_plugin import SlidingMode

import stewart as st
from stewart.control import CONTROLLER_TYPES
from stewart.errors import ValidationError
from stewart.simulation import build_controller, scenario_from_dict
from stewart.simulation.scenario import ActuatorFault
from stewart.trajectory import Sine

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
@pytest.mark.slow
def test_builtin_laws_give_the_compiled_numbers(paper, name):
    sc = replace(paper, duration=2.2)  # through the impulse at 2 s
    compiled, python = st.simulate(sc, name), st.simulate(sc, name, driver="python")
    assert (compiled.meta["driver"], python.meta["driver"]) == ("compiled", "python")
    _same(compiled, python)


@pytest.mark.slow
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


@pytest.mark.slow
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


def test_the_python_step_runs_on_every_plant(paper):
    """One loop, the plant plugged in: a Python controller on DOP853 gives the compiled law's numbers
    there, and runs on MuJoCo."""
    sc = replace(paper, duration=0.05, integrator="dop853")
    _same(st.simulate(sc, "TCAC"), st.simulate(sc, "TCAC", driver="python"))
    mj = st.simulate(replace(paper, duration=0.05, engine="mujoco"), SlidingMode())
    assert mj.status == "completed" and mj.meta["engine"] == "mujoco" and mj.rows == 101


def test_refusals_name_the_problem(paper):
    with pytest.raises(ValidationError, match="driver"):
        st.simulate(paper, SlidingMode(), driver="compiled")
    with pytest.raises(ValidationError, match="driver"):
        st.simulate(paper, "TCAC", driver="fast")
    with pytest.raises(ValidationError, match="reset"):
        st.simulate(paper, object())


def _smc_scenario(duration=3.0, **keys):
    """``paper`` without the impulse, its controllers replaced by one of type "smc", as a dict."""
    data = tomllib.loads((ROOT / "scenarios" / "paper.toml").read_text())
    data.pop("disturbance")
    data["task"]["duration"] = duration
    data["controller"] = [{"name": "SMC", "type": "smc", **keys}]
    return data


@pytest.mark.slow
def test_a_scenario_names_the_plug_in_by_its_registered_type():
    sc = scenario_from_dict(_smc_scenario(K=3e4, lam=5.0, phi=0.04))
    law = build_controller(sc.controller("SMC"))
    assert isinstance(law, SlidingMode) and (law.K, law.lam, law.phi) == (3e4, 5.0, 0.04)  # the keys reach it
    defaults = build_controller(scenario_from_dict(_smc_scenario()).controller("SMC"))
    assert (defaults.K, defaults.lam, defaults.phi) == (2e4, 4.0, 0.05)
    res = st.simulate(sc, "SMC")
    assert res.status == "completed" and res.meta["driver"] == "python" and res.meta["type"] == "smc"
    assert res.controller == "SMC" and res.rows == sc.n_steps + 1
    assert np.max(np.abs(res.e[-1])) < 0.02 * np.max(np.abs(res.e[0]))  # converged by 98 %, as above


@pytest.mark.parametrize("keys, field", [({"lamda": 4.0}, "controller[0].lamda"),  # a typo: not its key
                                          ({"Kp": 4e6}, "controller[0].Kp"),  # another type's key
                                          ({"K": "2e4"}, "controller[0].K"),  # its key, not a number
                                          ({"phi": -0.05}, "controller[0].phi")])
def test_a_wrong_key_for_the_plug_in_type_is_refused_by_name(keys, field):
    with pytest.raises(ValidationError) as err:
        scenario_from_dict(_smc_scenario(**keys), source="smc.toml")
    assert err.value.field == field and str(err.value).startswith(f"smc.toml: {field} = ")
    if field.endswith(("lamda", "Kp")):
        assert "allowed: K, lam, phi" in str(err.value)


def test_the_plug_in_registers_once_however_often_it_is_imported():
    registered = CONTROLLER_TYPES["smc"]
    _import_file(Path(__file__).parent / "sliding_mode_plugin.py", "sliding_mode_plugin_again")  # no error
    assert CONTROLLER_TYPES["smc"] is registered


@pytest.mark.slow
def test_the_plug_in_tracks_a_sine_reference():
    """Started 0.1 m off the reference, the law closes the gap and then follows q_d(t) to a small
    fraction of its swing; a law that ignored the reference would stay off it by the amplitude."""
    A = 0.1
    data = {"plant": {"preset": "mathworks"},
            "task": {"q0": [0.0] * 6, "duration": 2.0, "control_period": 5e-4, "force_limit": 5e5,
                     "reference": {"type": "sine", "offset": [0.0] * 6, "amplitude": [A, 0, 0.05, 0, 0, 0.1],
                                   "omega": [3.0] * 6, "phase": [np.pi / 2, 0, 0, 0, 0, 0]}},
            "controller": [{"name": "SMC", "type": "smc"}]}
    sc = scenario_from_dict(data)
    res = st.simulate(sc, "SMC")
    assert res.status == "completed" and res.meta["driver"] == "python"
    assert np.max(np.abs(res.e[0])) == pytest.approx(A)  # it starts off the reference ...
    assert np.ptp(res.qd[:, 0]) > 1.9 * A  # ... which sweeps its whole swing during the run
    after = res.t >= 1.5
    assert np.max(np.abs(res.e[after])) < 0.01 * A


def _import_file(path, name):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_worked_example_in_the_docs_is_the_plug_in(tmp_path):
    """docs/control.md, "Adding a controller in one file": its code block, saved as smc_law.py and
    imported, gives the plug-in's forces, regulating and tracking, and registers nothing (it is a
    declaration, found by "smc_law:SMC" or an entry point)."""
    doc = (ROOT / "docs" / "control.md").read_text()
    section = doc[doc.index("## Adding a controller in one file"):]
    start = section.index("```python\n") + len("```python\n")
    block = section[start:section.index("\n```", start)]
    (tmp_path / "smc_law.py").write_text(block)
    registered = CONTROLLER_TYPES["smc"]
    doc_module = _import_file(tmp_path / "smc_law.py", "smc_law")
    assert CONTROLLER_TYPES["smc"] is registered
    platform = st.presets.mathworks()
    sine = Sine(offset=[0.0] * 6, amplitude=[0.1, 0, 0.05, 0, 0, 0.1], omega=[3.0] * 6)
    rng = np.random.default_rng(7)
    for reference in (None, sine):
        doc_law, plug_in = doc_module.SlidingMode(K=3e4, lam=5.0, phi=0.04), SlidingMode(K=3e4, lam=5.0, phi=0.04)
        for law in (doc_law, plug_in):
            law.reset(platform, np.zeros(6), np.full(6, 0.05), 5e-4, reference=reference)
        for t in (0.0, 0.3, 1.1):
            q, qdot = rng.uniform(-0.1, 0.1, 6), rng.uniform(-0.5, 0.5, 6)
            np.testing.assert_array_equal(doc_law.step(t, q, qdot), plug_in.step(t, q, qdot))
