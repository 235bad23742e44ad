"""The legs' speed limit: a run whose plant moves a leg faster stops with status speed_limit, on both plants,
at the first sample where |J(q) q'| (the NumPy kinematics, recomputed from the table) is over the limit."""

import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import stewart as st
from stewart.cli.platform import platform_app
from stewart.errors import ValidationError
from stewart.platform.toml_file import load_platform, platform_from_dict, platform_to_dict
from stewart.simulation import scenario_from_dict, simulate

ROOT = Path(__file__).resolve().parents[1]


def _simulator(duration=1.0, **actuator):
    data = tomllib.loads((ROOT / "scenarios" / "simulator.toml").read_text())
    data["plant"]["file"] = str(ROOT / "scenarios" / "platforms" / "simulator.toml")
    data["task"].update(duration=duration, transient=0.0)
    if actuator:
        data["actuator"] = actuator
    return data


def _leg_speeds(sc, res) -> np.ndarray:
    return np.array([np.abs(st.jacobian(sc.plant, q) @ qd).max() for q, qd in zip(res.q, res.qdot)])


@pytest.mark.parametrize("engine", ["analytic", "mujoco"])
def test_a_leg_faster_than_the_limit_stops_the_run_at_that_sample(engine):
    data = _simulator(leg_speed_limit=0.2)
    data["plant"]["engine"] = engine
    sc = scenario_from_dict(data)
    res = simulate(sc, "AC")
    assert res.status == "speed_limit" and "over the legs' speed limit 0.2 m/s" in res.message
    speeds = _leg_speeds(sc, res)
    assert speeds[-1] > 0.2 and np.all(speeds[:-1] <= 0.2)  # the first state over it is the last row
    assert np.all(np.isnan(res.tau[-1])) and res.t[-1] < 1.0
    fast = np.flatnonzero(np.abs(st.jacobian(sc.plant, res.q[-1]) @ res.qdot[-1]) > 0.2) + 1
    assert all(f"leg {i} at" in res.message for i in fast)


def test_a_limit_the_motion_stays_under_lets_the_run_complete_and_the_platform_gives_it():
    sc = scenario_from_dict(_simulator(leg_speed_limit=1.0))
    res = simulate(sc, "AC")
    assert res.status == "completed" and _leg_speeds(sc, res).max() < 1.0
    # the platform's own limit applies when the scenario gives none, and the scenario's overrides it
    slow_plant = replace(sc.plant, leg_speed_limit=0.2)
    assert simulate(replace(sc, plant=slow_plant, actuators=replace(sc.actuators, speed_limit=None)), "AC").status \
        == "speed_limit"
    assert simulate(replace(sc, plant=slow_plant), "AC").status == "completed"  # [actuator] 1.0 m/s wins


@pytest.mark.parametrize("bad", [0.0, -1.0, 1e13])
def test_a_bad_limit_is_refused_naming_the_key(bad):
    with pytest.raises(ValidationError) as err:
        scenario_from_dict(_simulator(leg_speed_limit=bad))
    assert err.value.field == "actuator.leg_speed_limit"


def test_a_platform_file_carries_the_limit_and_platform_new_writes_it(tmp_path):
    data = platform_to_dict(load_platform(ROOT / "scenarios" / "platforms" / "simulator.toml"))
    with pytest.raises(ValidationError) as err:
        platform_from_dict(data | {"leg_speed_limit": 0.0}, "p.toml")
    assert err.value.field == "leg_speed_limit"
    plat = platform_from_dict(data | {"leg_speed_limit": 0.6}, "p.toml")
    assert plat.leg_speed_limit == 0.6 and platform_to_dict(plat)["leg_speed_limit"] == 0.6
    out = tmp_path / "p.toml"
    res = CliRunner().invoke(platform_app, ["new", "--out", str(out), "--leg-speed-limit", "0.5"])
    assert res.exit_code == 0, res.output
    assert load_platform(out).leg_speed_limit == 0.5
    res = CliRunner().invoke(platform_app, ["new", "--out", str(tmp_path / "q.toml"), "--leg-speed-limit", "-2"])
    assert res.exit_code == 2 and res.output.startswith("error: --leg-speed-limit") and not (tmp_path / "q.toml").exists()


def test_the_certificate_refuses_a_loop_with_a_speed_limit_by_name():
    from stewart.certify.envelope import loop_assumptions
    found = [u for u in loop_assumptions(scenario_from_dict(_simulator(leg_speed_limit=1.0)), tracking=True)]
    assert [u.field for u in found] == ["actuator.leg_speed_limit"] and "does not prove the legs' speeds" in found[0].reason
    assert loop_assumptions(scenario_from_dict(_simulator()), tracking=True) == []
