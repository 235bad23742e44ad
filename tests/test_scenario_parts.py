"""The Scenario in parts: each part refuses a bad value by the file's key, once, when it is built;
``dataclasses.replace`` of a part or of a flat name validates; the checks across parts, and against
the platform and the run; and each part laid out as its group of the compiled loop's inputs."""

import copy
import dataclasses

import numpy as np
import pytest
from malformed import SCENARIO

from stewart.errors import ValidationError
from stewart.platform.presets import mathworks
from stewart.simulation import ControllerSpec, scenario_from_dict
from stewart.simulation.scenario import (
    FLAT_NAMES,
    ActuatorFault,
    Actuators,
    Disturbance,
    Integration,
    Scenario,
    Sensor,
    Stops,
    Task,
)
from stewart.trajectory import Sine

Q = [0.0, 0.0, 0.1, 0.0, 0.0, 0.0]
TASK = dict(q0=Q, qd=Q, duration=1.0, control_period=1e-3)
STUCK = dict(leg=2, mode="stuck", value=10.0, start=0.0, stop=1.0)
NYQUIST = np.pi / 1e-3  # [rad/s] the sampling's limit at T_c = 1 ms

# (part, its keywords, the key the error names): one bad value each
REFUSED = [
    (Task, {**TASK, "duration": -1.0}, "task.duration"),
    (Task, {**TASK, "duration": np.inf}, "task.duration"),
    (Task, {**TASK, "control_period": np.nan}, "task.control_period"),
    (Task, {**TASK, "control_period": "1e-3"}, "task.control_period"),
    (Task, {**TASK, "q0": [0.0] * 5}, "task.q0"),
    (Task, {**TASK, "qd": [np.nan] * 6}, "task.qd"),
    (Task, {**TASK, "qdot0": [True] * 6}, "task.qdot0"),
    (Task, {**TASK, "tolerance": [0.0] * 6}, "task.tolerance"),
    (Task, {**TASK, "transient": -0.1}, "task.transient"),
    (Task, {**TASK, "reference": "sine"}, "task.reference"),
    (Task, {**TASK, "reference": Sine(offset=Q, amplitude=[0.01] + [0.0] * 5, omega=[NYQUIST] * 6)}, "task.reference.omega"),
    (Sensor, {"measure": "eyes"}, "sensor.measure"),
    (Sensor, {"noise_q": -1e-3}, "sensor.noise_q"),
    (Sensor, {"noise_qdot": [1e-3] * 5}, "sensor.noise_qdot"),
    (Sensor, {"bias_q": np.inf}, "sensor.bias_q"),
    (Sensor, {"bias_qdot": "0"}, "sensor.bias_qdot"),
    (Sensor, {"seed": -1}, "sensor.seed"),
    (Sensor, {"seed": 2**63}, "sensor.seed"),
    (Sensor, {"seed": True}, "sensor.seed"),
    (Sensor, {"stale_periods": 1.5}, "sensor.stale_periods"),
    (Sensor, {"stale_start": -1.0}, "sensor.stale_start"),
    (Actuators, {"force_limit": 0.0}, "task.force_limit"),
    (Actuators, {"force_limit": np.nan}, "task.force_limit"),
    (Actuators, {"force_limit": 1e3, "bandwidth": 0.0}, "actuator.bandwidth"),
    (Actuators, {"force_limit": 1e3, "bandwidth": 1e13}, "actuator.bandwidth"),
    (Actuators, {"force_limit": 1e3, "rate_limit": np.nan}, "actuator.rate_limit"),
    (Actuators, {"force_limit": 1e3, "stroke_limits": (4.0, 2.0)}, "actuator.stroke"),
    (Actuators, {"force_limit": 1e3, "faults": ("leg 2 stuck",)}, "actuator_fault"),
    (Actuators, {"force_limit": 5.0, "faults": (ActuatorFault(**STUCK),)}, "actuator_fault[0].value"),
    (Actuators, {"force_limit": 10.0, "faults": (ActuatorFault(**{**STUCK, "mode": "capped"}),)}, "actuator_fault[0].value"),
    (ActuatorFault, {**STUCK, "leg": 7}, "actuator_fault.leg"),
    (ActuatorFault, {**STUCK, "leg": 2.0}, "actuator_fault.leg"),
    (ActuatorFault, {**STUCK, "mode": "loose"}, "actuator_fault.mode"),
    (ActuatorFault, {**STUCK, "value": np.nan}, "actuator_fault.value"),
    (ActuatorFault, {**STUCK, "start": 2.0}, "actuator_fault.start"),
    (ActuatorFault, {**STUCK, "stop": np.nan}, "actuator_fault.start"),
    (Disturbance, {"start": -1.0, "stop": 1.0, "force": [1.0] * 6}, "disturbance.start"),
    (Disturbance, {"start": 1.0, "stop": 1.0, "force": [1.0] * 6}, "disturbance.stop"),
    (Disturbance, {"start": 0.0, "stop": np.nan, "force": [1.0] * 6}, "disturbance.stop"),
    (Disturbance, {"start": 0.0, "stop": 1.0, "force": [1.0] * 5}, "disturbance.force"),
    (Disturbance, {"start": 0.0, "stop": 1.0, "force": [np.inf] * 6}, "disturbance.force"),
    (Integration, {"integrator": "euler"}, "simulation.integrator"),
    (Integration, {"engine": "bullet"}, "plant.engine"),
    (Integration, {"substeps": 0}, "simulation.substeps"),
    (Integration, {"rtol": 1e-300}, "simulation.rtol"),
    (Integration, {"atol": 1e-30}, "simulation.atol"),
    (Integration, {"max_rows": 0}, "simulation.max_rows"),
    (Stops, {"singular_cond": 1.0}, "simulation.singular_cond"),
    (Stops, {"stop_error": 0.0}, "simulation.stop_error"),
]


@pytest.mark.parametrize("part,keys,field", REFUSED, ids=[f"{f}-{i}" for i, (_, _, f) in enumerate(REFUSED)])
def test_each_part_refuses_a_bad_value_naming_the_files_key(part, keys, field):
    with pytest.raises(ValidationError) as err:
        part(**keys)
    assert err.value.field == field, err.value
    assert "\n" not in str(err.value)


def test_parts_take_a_scalar_noise_as_the_file_does_and_convert_what_they_hold():
    s = Sensor(noise_q=1e-3, bias_qdot=[0, 0, 0, 0, 0, 1])
    np.testing.assert_array_equal(s.noise_q, np.full(6, 1e-3))
    assert s.bias_qdot.dtype == float and s.bias_qdot[5] == 1.0
    a = Actuators(force_limit=100, stroke_limits=[2, 4])
    assert a.force_limit == 100.0 and isinstance(a.force_limit, float) and a.stroke_limits == (2.0, 4.0)
    assert a.lag == 0.0 and Actuators(force_limit=1.0, bandwidth=10.0).lag == pytest.approx(20 * np.pi, rel=1e-15)


@pytest.fixture(scope="module")
def sc():
    return scenario_from_dict(copy.deepcopy(SCENARIO), "s.toml")


def test_every_flat_name_reads_its_part(sc):
    assert {part for part, _ in FLAT_NAMES.values()} == {"task", "sensor", "actuators", "integration", "stops"}
    for name, (part, field) in FLAT_NAMES.items():
        assert getattr(sc, name) is getattr(getattr(sc, part), field), name
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.duration = 2.0


def test_replace_of_a_part_validates_and_names_the_scenario_file(sc):
    with pytest.raises(ValidationError) as err:  # the part refuses as it is built, before the scenario sees it
        dataclasses.replace(sc, sensor=dataclasses.replace(sc.sensor, noise_q=-1.0))
    assert err.value.field == "sensor.noise_q"
    with pytest.raises(ValidationError) as err:  # a part of another kind
        dataclasses.replace(sc, sensor=sc.stops)
    assert err.value.field == "sensor" and err.value.source == "s.toml"
    noisy = dataclasses.replace(sc, sensor=dataclasses.replace(sc.sensor, noise_q=1e-4, seed=7))
    assert noisy.seed == 7 and np.all(noisy.noise_q == 1e-4) and sc.seed == 0
    assert noisy.task is sc.task and noisy.actuators is sc.actuators  # the other parts are shared, not rebuilt


def test_a_flat_name_replaces_that_field_of_its_part_even_of_a_part_given_with_it(sc):
    longer = dataclasses.replace(sc.task, duration=0.1)
    both = dataclasses.replace(sc, task=longer, control_period=1e-3)
    assert (both.duration, both.control_period, both.n_steps) == (0.1, 1e-3, 100)
    with pytest.raises(ValidationError) as err:  # a flat value is validated by its part, named as in a file
        dataclasses.replace(sc, task=longer, transient=-1.0)
    assert err.value.field == "task.transient" and err.value.source == "s.toml"
    with pytest.raises(TypeError, match="durration"):
        dataclasses.replace(sc, durration=1.0)


def test_each_part_is_validated_once_per_load_and_only_the_part_replaced_again(sc, monkeypatch):
    calls = {cls.__name__: 0 for cls in (Task, Sensor, Actuators, Integration, Stops)}
    for cls in (Task, Sensor, Actuators, Integration, Stops):
        check = cls.__post_init__

        def counted(self, check=check, name=cls.__name__):
            calls[name] += 1
            check(self)

        monkeypatch.setattr(cls, "__post_init__", counted)
    scenario_from_dict(copy.deepcopy(SCENARIO), "s.toml")
    assert calls == dict.fromkeys(calls, 1)  # noise, the task, the limits: each checked once
    dataclasses.replace(sc, duration=2 * sc.control_period, disturbances=())
    assert calls == {**dict.fromkeys(calls, 1), "Task": 2}


def test_the_flat_constructor_still_builds_the_parts():
    spec = ControllerSpec("P", "pd", {"KP": 1e5, "KD": 1e4})
    old = Scenario(
        "x",
        mathworks(),
        mathworks(),
        q0=np.array(Q),
        qd=np.array(Q),
        duration=0.01,
        control_period=1e-3,
        force_limit=5e5,
        disturbances=(),
        controllers=(spec,),
        noise_q=np.full(6, 1e-5),
        rate_limit=1e7,
    )
    assert isinstance(old.task, Task) and old.n_steps == 10 and old.actuators.rate_limit == 1e7
    assert old.integration.integrator == "rk4" and old.stops.singular_cond == 1e6 and old.noise_q[0] == 1e-5


# -- the checks across parts (every Scenario) and against the platform and the run (a file) ------


@pytest.mark.parametrize(
    "change,field",
    [
        ({"max_rows": 50}, "task.duration"),  # 100 periods: 102 rows
        ({"control_period": 3e-4}, "task.control_period"),  # not a divisor of 0.05 s
        ({"control_period": 0.1}, "task.control_period"),  # longer than the run
        ({"controllers": ()}, "controller"),
        ({"controllers": (ControllerSpec("A", "pd", {}), ControllerSpec("A", "pd", {}))}, "controller.name"),
        ({"disturbances": ({"start": 0.0},)}, "disturbance"),
        ({"name": "a/b"}, "name"),
        ({"plant": "mathworks"}, "plant"),
    ],
)
def test_the_scenario_checks_what_its_parts_decide_together(sc, change, field):
    with pytest.raises(ValidationError) as err:
        dataclasses.replace(sc, **change)
    assert err.value.field == field and err.value.source == "s.toml"


def _file(**tables):
    data = copy.deepcopy(SCENARIO)
    for key, value in tables.items():
        data[key] = value
    return data


@pytest.mark.parametrize(
    "data,field",
    [
        (_file(disturbance=[{"start": 0.05, "stop": 0.06, "force": [1.0] * 6}]), "disturbance[0].start"),
        (
            _file(
                disturbance=[{"start": 0.0, "stop": 0.01, "force": [1.0] * 6}, {"start": 0.02, "stop": 0.02, "force": [1.0] * 6}]
            ),
            "disturbance[1].stop",
        ),
        (_file(actuator_fault=[{"leg": 1, "mode": "capped", "value": 1e4, "start": 0.05}]), "actuator_fault[0].start"),
        (
            _file(actuator_fault=[{"leg": 1, "mode": "capped", "value": 1e4, "start": 0.03, "stop": 0.02}]),
            "actuator_fault[0].start",
        ),
        (
            _file(actuator_fault=[{"leg": 1, "mode": "capped", "value": 1e4}] * 2 + [{"leg": 3, "mode": "stuck", "value": -6e5}]),
            "actuator_fault[2].value",
        ),
        (_file(sensor={"stale_start": 0.05, "stale_periods": 3}), "sensor.stale_start"),
        (_file(sensor={"noise_q": -1e-3}), "sensor.noise_q"),
        (_file(task={**SCENARIO["task"], "transient": 0.05}), "task.transient"),
        (_file(task={**SCENARIO["task"], "qd": [0.0, 0.0, 0.0, np.pi / 2, 0.0, 0.0]}), "task.qd"),  # the Euler singularity
        (_file(actuator={"stroke": [2.0, 2.5]}), "task.q0"),
    ],
)
def test_a_file_is_checked_against_its_platform_and_its_run(data, field):
    with pytest.raises(ValidationError) as err:
        scenario_from_dict(data, "s.toml")
    assert err.value.field == field and err.value.source == "s.toml", err.value


def test_a_derived_scenario_may_end_before_its_windows_open(sc):
    """The windows against the run are a file's check: a shorter run derived in code keeps them (they never open)."""
    short = dataclasses.replace(sc, duration=0.01)
    assert short.disturbances[0].start > short.duration and short.n_steps == 20


# -- the parts as the loop's groups ---------------------------------------------------------------


def test_the_actuators_lay_out_the_limit_and_the_faults_per_row():
    capped = ActuatorFault(leg=2, mode="capped", value=30.0, start=0.1, stop=0.3)
    stuck = ActuatorFault(leg=6, mode="stuck", value=-50.0, start=0.2, stop=np.inf)
    group = Actuators(force_limit=100.0, bandwidth=5.0, rate_limit=1e4, faults=(capped, stuck)).for_loop(5, 0.1)
    lo, hi = np.full((5, 6), -100.0), np.full((5, 6), 100.0)  # rows at t = 0, 0.1, ..., 0.4 s
    lo[1:3, 1], hi[1:3, 1] = -30.0, 30.0  # leg 2 capped for 0.1 <= t < 0.3
    lo[2:, 5] = hi[2:, 5] = -50.0  # leg 6 stuck from 0.2 s to the end
    np.testing.assert_array_equal(group.TAU_LO, lo)
    np.testing.assert_array_equal(group.TAU_HI, hi)
    assert group.lag == 2 * np.pi * 5.0 and group.rate_limit == 1e4


def test_the_sensor_lays_out_its_noise_and_stale_samples_per_row():
    quiet = Sensor(bias_q=[1.0, 0, 0, 0, 0, 0], stale_start=0.15, stale_periods=2).for_loop(5, 0.1)
    np.testing.assert_array_equal(quiet.SRC, [0, 1, 2, 2, 4])  # stale from the first sample at or after 0.15 s
    np.testing.assert_array_equal(quiet.noise, np.tile(np.r_[1.0, np.zeros(11)], (5, 1)))
    noisy = Sensor(measure="legs", noise_qdot=2.0, seed=3).for_loop(4, 0.1)
    draws = np.random.default_rng(3).standard_normal((4, 12))
    np.testing.assert_array_equal(noisy.noise[:, :6], 0.0 * draws[:, :6])
    np.testing.assert_array_equal(noisy.noise[:, 6:], 2.0 * draws[:, 6:])
    assert noisy.legs_mode and not quiet.legs_mode


def test_the_stops_take_the_stroke_and_the_speed_limit_or_none():
    assert tuple(Stops(singular_cond=1e4, stop_error=0.5).for_loop((2.0, 4.0))) == (1e4, 2.0, 4.0, 0.5, np.inf)
    assert tuple(Stops().for_loop(None)) == (1e6, -np.inf, np.inf, np.inf, np.inf)
    assert tuple(Stops().for_loop(None, 0.4)) == (1e6, -np.inf, np.inf, np.inf, 0.4)


def test_parts_are_values_equal_field_by_field(sc):
    again = dataclasses.replace(sc, engine=sc.engine, noise_q=sc.noise_q.copy())
    assert again.integration is not sc.integration and again.integration == sc.integration
    assert again.sensor == sc.sensor and again.task == sc.task
    assert dataclasses.replace(sc, seed=1).sensor != sc.sensor
    assert dataclasses.replace(sc, noise_q=np.full(6, 1e-9)).sensor != sc.sensor  # arrays element by element
    assert Stops() != Integration() and Stops() == Stops(1e6, np.inf)
    with pytest.raises(TypeError):
        hash(sc.task)  # a value holding arrays: not a key
