"""Both shipped vehicle logs cued end to end on the shipped `cueing` scenario (the simulator platform, its payload
known, a 4 kHz controller): the take-off with the shipped `gentle` parameters, the car lap with them and a stroke
margin of 0.15 m, which the gentle lap leaves, so that the governor cuts it. Each cued motion is run by the
simulator, and the sampled-data loop that runs is certified over the whole log. The run, an estimate, stays inside
the certified tube and under the certified force."""

from __future__ import annotations

import json
from importlib.resources import files

import numpy as np
import pytest
from conftest import CachedCliRunner

from stewart.cli import app

runner = CachedCliRunner()
GENTLE = (files("stewart") / "cueing" / "params" / "gentle.toml").read_text()


@pytest.mark.slow  # a cue, a 60-80 s run at 4 kHz and a certificate of the whole path on 2 workers: 20-30 s each
@pytest.mark.parametrize("vehicle, windows, margin", [("aircraft-takeoff", 32, None), ("car-lap", 112, 0.15)])
def test_a_shipped_log_is_cued_run_and_certified_for_the_loop_that_runs(tmp_path, vehicle, windows, margin):
    from stewart.certify.envelope import certify_scenario
    from stewart.report.overrides import load_with_overrides
    from stewart.simulation import simulate

    params = "gentle"
    if margin is not None:
        params = str(tmp_path / "governed.toml")
        (tmp_path / "governed.toml").write_text(f"{GENTLE}\n[governor]\nstroke_margin = {margin}\n")
    out = tmp_path / vehicle
    res = runner.invoke(app, ["cue", vehicle, "--scenario", "cueing", "--params", params, "--out", str(out)])
    assert res.exit_code == 0, res.output
    summary = json.loads((out / "summary.json").read_text())
    governor = summary["governor"]
    assert summary["feasible"] and governor["acted"] == (margin is not None), summary
    if margin is not None:
        assert governor["check"]["feasible"] and 0.5 < governor["min_scale"] < 0.95
    sc = load_with_overrides(out / "scenario.toml", ())
    assert sc.control_period == 2.5e-4 and sc.duration >= 60.0 and sc.plant.stroke is not None
    env = certify_scenario(sc, "AC", max_windows=windows, workers=2)
    assert env.certified, env.verdict
    assert env.verdict.startswith(f"certified for the sampled-data loop at T_c = 0.25 ms over t in [0, {sc.duration:g}] s")
    assert all(link.holds for link in env.links) and "legs inside their stroke" in [link.name for link in env.links]
    radius, force = np.asarray(env.radius), float(np.max(env.force.upper))
    assert np.all(radius < 0.01) and force < sc.force_limit
    run = simulate(sc, "AC")
    assert run.status == "completed"
    err = np.abs(run.q - run.qd).max(axis=0)
    assert np.all(err <= radius) and np.abs(run.tau).max() <= force, (err, radius, np.abs(run.tau).max(), force)
