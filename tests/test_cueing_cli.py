"""`stewart cue`: the folder it writes, the table `stewart run` reads, the exit codes, and what it refuses."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import CachedCliRunner

from stewart.cli import app
from stewart.trajectory.table import Table

runner = CachedCliRunner()


def test_cue_writes_the_reference_the_signals_a_summary_and_a_figure(tmp_path):
    out = tmp_path / "car"
    res = runner.invoke(app, ["cue", "car-lap", "--platform", "simulator", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == [
        "cue.csv", "cue.png", "reference.csv", "summary.json"]
    summary = json.loads((out / "summary.json").read_text())
    # inside the stroke, but within its 5 mm margin near 20 s: governed by about a percent there
    assert summary["feasible"] and summary["governor"]["acted"] and summary["platform"] == "simulator"
    assert summary["governor"]["min_scale"] > 0.98
    assert len(summary["log"]["sha256"]) == 64 and summary["log"]["rows"] == 6001
    table = Table.from_file(out / "reference.csv")
    assert table.span == (0.0, 60.0) and np.array_equal(table.pose[0], np.zeros(6))
    assert "legs 1.37" in res.output and "sampled estimates" in res.output


def test_outside_a_limit_without_the_governor_exits_3_with_the_files_written(tmp_path):
    params = tmp_path / "hot.toml"
    params.write_text("[specific_force]\nscale = [1.0, 1.0, 1.0]\nlimit = [6.0, 6.0, 4.0]\n")
    out = tmp_path / "hot"
    res = runner.invoke(app, ["cue", "car-lap", "--platform", "simulator", "--out", str(out), "--params", str(params),
                              "--no-governor", "--format", "parquet"])
    assert res.exit_code == 3, res.output
    assert "leaves the stroke limit from t = 14.0" in res.output
    summary = json.loads((out / "summary.json").read_text())
    assert not summary["feasible"] and summary["governor"] == {"acted": False, "why": "turned off"}
    assert summary["parameters_file"]["file"] == str(params) and (out / "reference.parquet").is_file()


def test_the_mpc_method_writes_its_optimisations_and_both_perceived_scores(tmp_path):
    """`--method mpc` on a short log of a braking manoeuvre: every update solved, the motion inside the limits, and
    the summary's perceived scores against the vehicle's cue for the MPC; the classical run's the same keys."""
    t = np.arange(0.0, 8.0, 0.01)
    fx = np.where((t > 2) & (t < 5), -4.0, 0.0)
    log = tmp_path / "brake.csv"
    np.savetxt(log, np.column_stack([t, fx, np.zeros_like(t), np.full_like(t, 9.80665), np.zeros((len(t), 2)),
                                     0.05 * np.sin(t)]), delimiter=",", header="time,f_x,f_y,f_z,omega_x,omega_y,omega_z",
               comments="")
    scores, printed = {}, {}
    for method in ("mpc", "classical"):
        out = tmp_path / method
        res = runner.invoke(app, ["cue", str(log), "--platform", "simulator", "--out", str(out), "--method", method])
        assert res.exit_code == 0, res.output
        printed[method] = res.output
        summary = json.loads((out / "summary.json").read_text())
        assert summary["method"] == method and summary["feasible"]
        perceived = summary[method]["perceived"]
        assert set(perceived["specific_force"]) == set("xyz") and "perceived specific force" in res.output
        scores[method] = perceived["specific_force"]["x"]
    opt = json.loads((tmp_path / "mpc" / "summary.json").read_text())["mpc"]["optimisation"]
    assert opt["updates"] == 80 and opt["unsolved"] == 0 and opt["horizon_steps"] == 15
    assert "MPC: 80 updates at 10 Hz" in printed["mpc"] and "MPC:" not in printed["classical"]
    for s in scores.values():
        assert s["rmse"] > 0 and -1 <= s["correlation"] <= 1


def test_bad_input_exits_2_naming_it_and_writes_nothing(tmp_path):
    params = tmp_path / "p.toml"
    params.write_text("[tilt]\nrate_limt = 0.1\n")
    cases = [
        (["--params", str(params)], "tilt.rate_limt"),
        (["--params", "gentel"], "--params = 'gentel': an existing TOML file, or a shipped set: gentle"),
        (["--format", "mat"], "--format"),
        (["--max-cond", "0.5"], "--max-cond"),
        (["--method", "lqr"], "--method"),
    ]
    for extra, words in cases:
        out = tmp_path / "never"
        res = runner.invoke(app, ["cue", "car-lap", "--platform", "simulator", "--out", str(out), *extra])
        assert res.exit_code == 2 and words in res.output and not out.exists(), (extra, res.output)
    res = runner.invoke(app, ["cue", str(tmp_path / "none.csv"), "--platform", "simulator", "--out", str(tmp_path / "n")])
    assert res.exit_code == 2 and "none.csv" in res.output
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep")
    res = runner.invoke(app, ["cue", "car-lap", "--platform", "simulator", "--out", str(mine)])
    assert res.exit_code == 2 and (mine / "notes.txt").read_text() == "keep" and len(list(mine.iterdir())) == 1


@pytest.mark.slow  # a 10 s run and a certificate: about 8 s
def test_with_a_scenario_the_cue_is_a_scenario_that_runs_and_that_certify_reads(tmp_path):
    """`--scenario simulator`: DIR/scenario.toml has the simulator's plant and controllers with the cue as its task,
    from home at rest. It runs: the AC tracks the cued lap within a millimetre. And certify reads it: over its first
    2 s (8 windows of a quarter second) the continuous-time loop's tube is proven (the sampled-data loop at 1 ms is
    not, as for the shipped `simulator`)."""
    import tomllib

    from stewart.certify.tracking import certify_tracking
    from stewart.report.overrides import load_with_overrides
    from stewart.simulation import simulate

    out = tmp_path / "car"
    res = runner.invoke(app, ["cue", "car-lap", "--scenario", "simulator", "--out", str(out)])
    assert res.exit_code == 0, res.output
    data = tomllib.loads((out / "scenario.toml").read_text())
    assert data["name"] == "simulator-car-lap" and data["task"]["reference"] == {"type": "table", "file": "reference.csv"}
    assert data["task"]["q0"] == [0.0] * 6 and data["task"]["duration"] == 60.0 and "disturbance" not in data
    assert json.loads((out / "summary.json").read_text())["files"]["scenario"] == "scenario.toml"
    sc = load_with_overrides(out / "scenario.toml", ("task.duration=10.0",))
    run = simulate(sc, "AC")
    assert run.status == "completed" and np.abs(run.q - run.qd).max() < 1e-3
    # the check's leg forces of exact tracking (inverse dynamics) are what the simulated loop commands, to 0.3 %
    from stewart.cueing import check_motion
    from stewart.cueing.scenario import scenario_platform

    check = check_motion(scenario_platform(sc), sc.reference, [0.0, 0.0, 0.8])
    rows = check.t <= 10.0
    k = np.rint(check.t[rows] / sc.control_period).astype(int)
    scale = np.abs(run.tau).max()
    assert np.abs(run.tau[k] - check.tau[rows]).max() < 0.003 * scale
    env = certify_tracking(load_with_overrides(out / "scenario.toml", ("task.duration=2.0",)), "AC", max_windows=8)
    assert env.continuous_certified and not env.certified
    res = runner.invoke(app, ["cue", "car-lap", "--scenario", "simulator", "--platform", "simulator", "--out",
                              str(tmp_path / "both")])
    assert res.exit_code == 2 and "exactly one of --platform and --scenario" in res.output
