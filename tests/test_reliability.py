"""Bad input, interrupted runs, reproducibility and forward-kinematics robustness."""

import os
import signal
import subprocess
import sys
import tempfile
import time
import tomllib
from copy import deepcopy
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from conftest import CachedCliRunner, random_poses
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st_

import stewart as st
from stewart.cli import app

ROOT = Path(__file__).parents[1]
BASE = tomllib.loads((ROOT / "scenarios" / "paper.toml").read_text())
BASE["task"]["duration"] = 0.05  # keep the valid runs short
BASE["disturbance"][0].update(start=0.02, stop=0.03)
runner = CachedCliRunner()

# -- malformed scenario files: each mutation returns (data, the key its error must name) ----------

NUMERIC_TASK = ["duration", "control_period", "force_limit"]
GAINS = ["LP1", "LP2", "LD", "KP1", "KP2", "KD"]


def _typo(data, draw):
    section = draw(st_.sampled_from(["task", "plant", "controller", "top"]))
    if section == "top":
        key = draw(st_.sampled_from(["name", "plant", "task"]))
        new = key + draw(st_.sampled_from(["x", "_", "s"]))
        data[new] = data.pop(key)
        return data, new
    target = data[section][0] if section == "controller" else data[section]
    key = draw(st_.sampled_from(sorted(k for k in target if k not in ("name", "type"))))
    new = key[:-1] if len(key) > 2 else key + "z"
    if new in target:
        new = key + "q"
    target[new] = target.pop(key)
    return data, new


def _missing(data, draw):
    where, key = draw(st_.sampled_from([("task", "q0"), ("task", "qd"), ("task", "duration"),
                                        ("task", "control_period"), ("controller", "LP1"), ("controller", "alpha"),
                                        ("controller", "phi_min"), ("plant", "preset")]))
    target = data[where][0] if where == "controller" else data[where]
    del target[key]
    return data, key


def _bad_number(data, draw):
    kind = draw(st_.sampled_from(["nan", "inf", "negative", "zero", "string"]))
    value = {"nan": float("nan"), "inf": float("inf"), "negative": -draw(st_.floats(1e-3, 1e6)), "zero": 0.0,
             "string": "fast"}[kind]
    if draw(st_.booleans()):
        key = draw(st_.sampled_from(NUMERIC_TASK))
        data["task"][key] = value
    else:
        key = draw(st_.sampled_from(GAINS + ["Gamma"]))
        if kind in ("negative", "zero") and key in ("LP2", "Gamma") and value == 0.0:
            value = -1.0  # LP2 = 0 and Gamma = 0 are allowed (AC, no adaptation)
        data["controller"][0][key] = value
    return data, key


def _wrong_length(data, draw):
    key = draw(st_.sampled_from(["q0", "qd"]))
    n = draw(st_.sampled_from([0, 1, 5, 7, 12]))
    data["task"][key] = [0.1] * n
    return data, key


def _nan_in_vector(data, draw):
    key = draw(st_.sampled_from(["q0", "qd"]))
    i = draw(st_.integers(0, 5))
    data["task"][key][i] = draw(st_.sampled_from([float("nan"), float("inf"), float("-inf")]))
    return data, key


def _alpha(data, draw):
    data["controller"][0]["alpha"] = draw(st_.sampled_from([0.0, -0.5, 1.0001, 1.5, 3.0]))
    return data, "alpha"


def _phi(data, draw):
    c = data["controller"][draw(st_.integers(0, 1))]
    kind = draw(st_.sampled_from(["swap", "phi0_low", "phi0_high"]))
    if kind == "swap":
        c["phi_min"], c["phi_max"] = c["phi_max"], c["phi_min"]
        return data, "phi_min"
    c["phi0"] = [x - 1 for x in c["phi_min"]] if kind == "phi0_low" else [x + 1 for x in c["phi_max"]]
    return data, "phi0"


def _period(data, draw):
    data["task"]["control_period"] = data["task"]["duration"] * draw(st_.floats(1.01, 100.0))
    return data, "control_period"


def _window(data, draw):
    d = data["disturbance"][0]
    if draw(st_.booleans()):
        d["start"] = data["task"]["duration"] + draw(st_.floats(0.0, 10.0))
        d["stop"] = d["start"] + 0.01
        return data, "start"
    d["stop"] = d["start"] - draw(st_.floats(0.0, 1.0))
    return data, "disturbance"


def _singular_pose(data, draw):
    scan = st.scan_path(st.presets.mathworks(), [0.6, 0.4, 1.2, 0.4, 1.0, 2.0], [0.3, 0.2, 0.6, 0.2, 0.5, 1.0])
    key = draw(st_.sampled_from(["q0", "qd"]))
    data["task"][key] = scan.worst_q.tolist()
    return data, key


def _unknown_type(data, draw):
    data["controller"][0]["type"] = draw(st_.sampled_from(["tcac2", "mpc", "TCAC", ""]))
    return data, "type"


MUTATIONS = [_typo, _missing, _bad_number, _wrong_length, _nan_in_vector, _alpha, _phi, _period, _window,
             _singular_pose, _unknown_type]


@st_.composite
def malformed(draw):
    mutate = draw(st_.sampled_from(MUTATIONS))
    return mutate(deepcopy(BASE), draw)


@settings(max_examples=330, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=malformed())
@pytest.mark.slow
def test_malformed_scenarios_exit_2_with_one_message_and_nothing_written(case):
    data, key = case
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bad.toml"
        path.write_text(tomli_w.dumps(data))
        out = Path(tmp) / "out"
        res = runner.invoke(app, ["run", str(path), "--out", str(out)])
        text = res.output
        assert res.exit_code == 2, text
        lines = [ln for ln in text.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("error:"), text
        assert key in text and str(path) in text, (key, text)
        assert "Traceback" not in text
        assert not out.exists() and sorted(p.name for p in Path(tmp).iterdir()) == ["bad.toml"]


def test_the_valid_base_file_still_runs(tmp_path):
    path = tmp_path / "ok.toml"
    path.write_text(tomli_w.dumps(BASE))
    res = runner.invoke(app, ["run", str(path), "--out", str(tmp_path / "out")])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "out" / "TCAC.csv").exists()


@pytest.mark.slow
def test_same_scenario_twice_gives_byte_identical_csvs(tmp_path):
    data = deepcopy(BASE)
    data["sensor"] = {"noise_q": 1e-4, "noise_qdot": 1e-3, "seed": 11}
    path = tmp_path / "noisy.toml"
    path.write_text(tomli_w.dumps(data))
    for out in ("a", "b"):
        assert runner.invoke(app, ["run", str(path), "--out", str(tmp_path / out)]).exit_code == 0
    for name in ("TCAC.csv", "AC.csv"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()


@pytest.mark.subprocess
def test_sigkill_mid_run_leaves_no_folder_and_a_rerun_succeeds(tmp_path):
    data = deepcopy(BASE)
    data["task"]["duration"] = 30.0
    data["disturbance"][0].update(start=2.0, stop=2.01)
    data["simulation"] = {"integrator": "dop853"}  # slow on purpose: seconds per simulated second
    path = tmp_path / "long.toml"
    path.write_text(tomli_w.dumps(data))
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "stewart.cli", "run", str(path), "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 60
    while time.time() < deadline and not list(tmp_path.glob(".out.*.partial")):
        time.sleep(0.1)
    assert list(tmp_path.glob(".out.*.partial")), "the run never started writing"
    time.sleep(1.0)
    assert proc.poll() is None, "the run ended before it could be killed"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    assert not out.exists()
    data["task"]["duration"] = 0.05
    data["disturbance"][0].update(start=0.02, stop=0.03)
    data["simulation"] = {"integrator": "rk4"}
    path.write_text(tomli_w.dumps(data))
    res = runner.invoke(app, ["run", str(path), "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert (out / "summary.json").exists()
    assert not list(tmp_path.glob(".out.*.partial"))  # the killed run's leftovers were cleaned


@pytest.mark.slow
@pytest.mark.parametrize("name", ["mathworks", "liu-6-3"])
def test_forward_kinematics_over_10000_poses(name):
    """From the home guess, inside the documented box (+-0.3 m, +-0.3 rad): converged within 1e-10,
    with a leg-length residual within 1e-11 m after at least one step, or an explicit failure. The
    target, and what we get, is 100 % convergence.

    Slow on purpose: each solve is MINPACK calling back into Python (about 0.3 ms), and the claim is
    about forward_kinematics itself on 10 000 poses, so no stand-in would prove it; the quick subset
    solves 200 poses from displaced guesses (tests/test_kinematics.py)."""
    platform = st.presets.by_name(name)
    converged, failed, worst = 0, 0, 0.0
    for q in random_poses(10_000, seed=100):
        try:
            res = st.forward_kinematics(platform, st.leg_lengths(platform, q))
        except st.ForwardKinematicsError:
            failed += 1
            continue
        assert res.residual <= 1e-11 and res.iterations > 0, (q, res)
        err = float(np.max(np.abs(res.q - q)))
        worst = max(worst, err)
        converged += err <= 1e-10
        failed += err > 1e-10
    print(f"{name}: converged {converged}, failed {failed}, worst error {worst:.2e}")
    assert converged == 10_000 and failed == 0


@pytest.mark.parametrize("guess", [[1e155, 0, 0, 0, 0, 0], [0, 0, -1e200, 0, 0, 0], [1.7e308] * 6])
def test_forward_kinematics_refuses_a_guess_whose_leg_lengths_overflow(guess):
    """A finite guess past the position limit used to reach the solver as an infinite residual and
    come back as scipy's bare ValueError; it is refused up front, naming q_guess and the limit."""
    platform = st.presets.mathworks()
    with pytest.raises(st.ValidationError, match=r"q_guess .*at most 1e\+150 m") as info:
        st.forward_kinematics(platform, platform.home_leg_lengths, q_guess=guess)
    assert info.value.field == "q_guess"
