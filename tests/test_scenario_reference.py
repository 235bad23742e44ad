"""Scenario files with a reference: what [task] takes, what is refused (naming the key), and what
the set-point tools say of a tracking scenario."""

import copy
import subprocess
import sys

import numpy as np
import pytest

import stewart as st
from stewart.errors import ValidationError
from stewart.simulation import scenario_from_dict

SINE = {"type": "sine", "offset": [0.0] * 6, "amplitude": [0.1, 0.05, 0.05, 0.02, 0.02, 0.05], "omega": [3.0] * 6}
BASE = {"plant": {"preset": "mathworks"},
        "task": {"reference": SINE, "duration": 1.0, "control_period": 1e-3},
        "controller": [{"name": "PD", "type": "pd", "KP": 2e5, "KD": 4e4}]}


def _with(**task):
    d = copy.deepcopy(BASE)
    d["task"].update(task)
    return {k: v for k, v in d.items()}


def _refused(data, field):
    with pytest.raises(ValidationError) as err:
        scenario_from_dict(data)
    assert err.value.field == field, err.value
    return err.value


def test_a_reference_without_q0_starts_on_it():
    sc = scenario_from_dict(BASE)
    assert sc.tracking
    np.testing.assert_array_equal(sc.q0, np.zeros(6))  # sin(0) = 0
    np.testing.assert_allclose(sc.qdot0, 3.0 * np.array(SINE["amplitude"]), rtol=1e-15)
    np.testing.assert_array_equal(sc.qd, sc.q0)  # qd is q_d(0)
    assert sc.reference_description["type"] == "sine"


def test_target_keys_one_of_qd_or_reference():
    d = _with(qd=[0.0] * 6)
    err = _refused(d, "task")
    assert "exactly one" in str(err)
    d = copy.deepcopy(BASE)
    del d["task"]["reference"]
    _refused(d, "task")
    d["task"]["qd"] = [0.0] * 6  # a set point needs q0
    assert "q0" in str(_refused(d, "task"))


def test_a_reference_outside_the_stroke_or_past_a_singularity_is_refused():
    far = dict(SINE, amplitude=[0.0, 0.0, 1.5, 0.0, 0.0, 0.0])  # Z swings 1.5 m: legs past 4.0 m
    err = _refused({**_with(reference=far), "actuator": {"stroke": [2.5, 4.0]}}, "task.reference")
    assert "stroke" in str(err) and "q_d(" in str(err)
    sc = scenario_from_dict(BASE)
    L = st.leg_lengths(sc.plant, np.zeros(6))
    tight = {**copy.deepcopy(BASE), "actuator": {"stroke": [float(L.min()) - 0.01, float(L.max()) + 0.01]}}
    assert "stroke" in str(_refused(tight, "task.reference"))  # the [actuator] end-stops count too
    tilt = dict(SINE, amplitude=[0.0, 0.0, 0.0, 0.0, 0.0, 0.0], offset=[0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                phase=[0.0] * 6)
    tilt["amplitude"][3] = 1.6  # beta swings across +-pi/2 (the Euler-angle singularity) between samples
    assert "beta" in str(_refused(_with(reference=tilt), "task.reference"))


def test_tolerance_and_transient():
    sc = scenario_from_dict(_with(tolerance=[1e-3, 1e-3, 1e-3, 2e-3, 2e-3, 2e-3], transient=0.5))
    np.testing.assert_array_equal(sc.tolerance, [1e-3] * 3 + [2e-3] * 3)
    assert sc.transient == 0.5
    _refused(_with(tolerance=[1e-3] * 5), "task.tolerance")
    _refused(_with(tolerance=[1e-3] * 5 + [-1.0]), "task.tolerance")
    _refused(_with(transient=1.0), "task.transient")


def test_controller_keys_follow_the_registry():
    d = copy.deepcopy(BASE)
    d["controller"] = [{"name": "P", "type": "pid", "feedforward": "reference"}]
    assert "not a gain of type 'pid'" in str(_refused(d, "controller[0].feedforward"))
    d["controller"] = [{"name": "P", "type": "pd", "KP": 1e5, "KD": 1e4, "rate": "filtered"}]
    _refused(d, "controller[0].rate")
    d["controller"] = [{"name": "P", "type": "pd", "KP": 1e5, "KD": 1e4, "feedforward": "yes"}]
    with pytest.raises(ValidationError, match="feedforward"):
        scenario_from_dict(d)
    d["controller"] = [{"name": "P", "type": "lqr"}]
    assert "tcac" in str(_refused(d, "controller[0].type"))
    assert set(st.control.CONTROLLER_TYPES) >= {"tcac", "ac", "tpd", "pd", "pid"}
    ac = st.control.CONTROLLER_TYPES["ac"]
    assert "LP2" not in ac.keys  # AC is (17) with LP2 = 0, which it sets itself
    built = st.simulation.build_controller(st.simulation.ControllerSpec(
        "A", "ac", {"LP": 1e5, "LD": 1e5, "Gamma": 5.0, "epsilon": 1.0, "phi_min": [1.0] * 3, "phi_max": [2.0] * 3}))
    assert np.all(built.gains.LP2 == 0) and built.feedforward == "none"


@pytest.mark.subprocess
def test_check_takes_a_tracking_scenario_and_certify_names_what_it_cannot_take(tmp_path):
    """`check` runs along a reference (Theorem 1, about a set point, is not evaluated and it says so); `certify`
    takes a reference too, and refuses the terminal PD by its type, not by the reference."""
    sc = scenario_from_dict(BASE)
    from stewart.certify.envelope import certify_scenario
    from stewart.report.checks import check_scenario
    rep = check_scenario(sc, samples=50)
    assert rep["theorem1_scope"]["evaluated"] is False and "set point" in rep["theorem1_scope"]["not_covered"][0]
    with pytest.raises(ValidationError) as err:
        certify_scenario(sc, "PD")
    assert err.value.field == "controller" and "certifiable" in str(err.value)
    path = tmp_path / "sine.toml"
    path.write_text('[plant]\npreset = "mathworks"\n[task]\nduration = 1.0\ncontrol_period = 1e-3\n'
                    '[task.reference]\ntype = "sine"\noffset = [0, 0, 0, 0, 0, 0]\n'
                    'amplitude = [0.1, 0, 0, 0, 0, 0]\nomega = [3, 3, 3, 3, 3, 3]\n'
                    '[[controller]]\nname = "PD"\ntype = "pd"\nKP = 2e5\nKD = 4e4\n')
    res = subprocess.run([sys.executable, "-m", "stewart", "check", str(path)], capture_output=True, text=True)
    assert res.returncode == 0 and "not evaluated along a reference" in res.stdout and "Traceback" not in res.stderr


def test_a_table_reference_next_to_the_scenario_runs(tmp_path):
    from stewart.trajectory import Sine
    t = np.linspace(0.0, 1.0, 201)
    q, _, _ = Sine(offset=[0.0] * 6, amplitude=[0.05, 0, 0, 0, 0, 0], omega=[2.0] * 6).evaluate(t)
    rows = ["t,X,Y,Z,beta,gamma,delta"] + [",".join(repr(float(v)) for v in (ti, *qi)) for ti, qi in zip(t, q)]
    (tmp_path / "motion.csv").write_text("\n".join(rows) + "\n")
    d = copy.deepcopy(BASE)
    d["task"]["reference"] = {"type": "table", "file": "motion.csv"}
    sc = scenario_from_dict(d, source=str(tmp_path / "s.toml"), base_dir=tmp_path)
    res = st.simulate(sc, "PD")
    assert res.status == "completed"
    np.testing.assert_allclose(res.qd[:, 0], 0.05 * np.sin(2.0 * res.t), atol=1e-6)  # the spline of the table
    assert np.max(np.abs(res.e[:, 0])) < 0.05  # it tracks (the PD lags, but far less than the motion)
