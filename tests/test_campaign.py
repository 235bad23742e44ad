"""Campaigns (`stewart sweep`): expansion semantics, the process pool against a Dask LocalCluster,
SIGKILL and resume, seeds, keep modes, validation errors, the summary."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from stewart.analysis import force_bound
from stewart.campaign import load_campaign, read_runs, run_campaign
from stewart.campaign.expand import draw_value, expand
from stewart.cli import app
from stewart.errors import ValidationError
from stewart.simulation import build_controller

ROOT = Path(__file__).parents[1]
PAPER = (ROOT / "scenarios" / "paper.toml").as_posix()
SHORT = """
[set]
"task.duration" = {T}
"disturbance.0.start" = {D}
"disturbance.0.stop" = {D2}
"""


def _campaign(tmp_path: Path, body: str, T: float = 0.2, name: str = "c.toml") -> Path:
    """A campaign on `paper`, shortened to T seconds with the impulse at T / 2."""
    path = tmp_path / name
    path.write_text(f'base = "{PAPER}"\n' + body + SHORT.format(T=T, D=T / 2, D2=T / 2 + 0.01))
    return path


FORTY = """
seed = 3
batch_size = 4
[[axis]]
path = "plant.actual.m_top"
values = [900.0, 1200.0, 1500.0, 1800.0]
[[axis]]
path = "task.q0.5"
distribution = "uniform"
low = -0.2
high = 0.2
samples = 5
"""


# --- expansion ---------------------------------------------------------------------------------


def test_grid_product_draws_and_controllers(tmp_path):
    runs = expand(load_campaign(_campaign(tmp_path, FORTY)))
    assert len(runs) == 4 * 5 * 2 and len({r.run_id for r in runs}) == 40
    masses = sorted({r.params["plant.actual.m_top"] for r in runs})
    assert masses == [900.0, 1200.0, 1500.0, 1800.0]
    for r in runs:  # each parameter reached the validated scenario
        assert r.scenario.plant.top.mass == r.params["plant.actual.m_top"]
        assert r.scenario.q0[5] == r.params["task.q0.5"] and -0.2 <= r.params["task.q0.5"] <= 0.2
        assert r.scenario.model.top.mass == pytest.approx(1216.9)  # the controllers' model is unchanged
        assert r.scenario.duration == 0.2 and r.scenario.seed == r.seed  # the draw's seed is the sensor's
    # common random numbers: draw k has the same value at every grid point and for both controllers
    by_draw = {}
    for r in runs:
        by_draw.setdefault(r.draw, set()).add(r.params["task.q0.5"])
    assert all(len(v) == 1 for v in by_draw.values()) and len(by_draw) == 5


def test_draws_depend_only_on_seed_draw_and_path(tmp_path):
    c = load_campaign(_campaign(tmp_path, FORTY))
    axis = c.axes[1].spec
    first = [draw_value(axis, 3, k) for k in range(5)]
    more = _campaign(
        tmp_path,
        FORTY.replace("samples = 5", "samples = 8").replace(
            "[[axis]]\npath = \"plant.actual.m_top\"",
            "[[axis]]\npath = \"task.qd.0\"\nvalues = [0.3]\n[[axis]]\npath = \"plant.actual.m_top\"",
        ),
        name="more.toml",
    )
    runs = expand(load_campaign(more))
    drawn = {r.draw: r.params["task.q0.5"] for r in runs}
    assert [drawn[k] for k in range(5)] == first  # an added axis and more samples keep earlier draws
    assert len(set(drawn.values())) == 8


def test_controller_axes_matter_only_to_their_controller(tmp_path):
    body = """
[[axis]]
path = "controller.TCAC.LP2"
values = [2.5e4, 5e4]
[[axis]]
path = "controller.TCAC.alpha"
values = [0.5, 0.7]
[[axis]]
path = "controller.1.LP"
values = [5e4, 1e5, 2e5]
"""
    runs = expand(load_campaign(_campaign(tmp_path, body)))
    tcac = [r for r in runs if r.controller == "TCAC"]
    ac = [r for r in runs if r.controller == "AC"]
    assert len(tcac) == 4 and len(ac) == 3  # not 12 + 12: equal runs are computed once
    assert all(r.params["controller.1.LP"] is None for r in tcac)
    assert all(r.params["controller.TCAC.LP2"] is None for r in ac)
    assert sorted(r.scenario.controller("AC").params["LP"] for r in ac) == [5e4, 1e5, 2e5]
    assert {(r.scenario.controller("TCAC").params["LP2"], r.scenario.controller("TCAC").params["alpha"]) for r in tcac} == {
        (2.5e4, 0.5),
        (2.5e4, 0.7),
        (5e4, 0.5),
        (5e4, 0.7),
    }


def test_scalar_over_a_list_sets_every_element_and_ids_ignore_int_vs_float(tmp_path):
    body = '[[axis]]\npath = "disturbance.0.force"\nvalues = [{v}]\n'
    a = expand(load_campaign(_campaign(tmp_path, body.format(v="30000"), name="a.toml")))
    b = expand(load_campaign(_campaign(tmp_path, body.format(v="3e4"), name="b.toml")))
    np.testing.assert_array_equal(a[0].scenario.disturbances[0].force, np.full(6, 3e4))
    assert [r.run_id for r in a] == [r.run_id for r in b]


def test_choice_axis_and_control_period_reach_the_scenario(tmp_path):
    body = """
samples = 6
[[axis]]
path = "plant.engine"
distribution = "choice"
choices = ["analytic", "mujoco"]
[[axis]]
path = "task.control_period"
values = [5e-4, 1e-3]
"""
    runs = expand(load_campaign(_campaign(tmp_path, body)))
    assert len(runs) == 6 * 2 * 2
    assert {r.params["plant.engine"] for r in runs} == {"analytic", "mujoco"}  # 6 draws, seed 0: both appear
    for r in runs:
        assert r.scenario.engine == r.params["plant.engine"]
        assert r.scenario.n_steps == round(0.2 / r.params["task.control_period"])


@pytest.mark.parametrize(
    "path, key",
    [
        ("plant.actual.m_topp", "m_topp"),
        ("controller.TCAC.LP3", "LP3"),
        ("controller.AC.LP1", "LP1"),
        ("controller.PID.KP", "PID"),
        ("task.q0.6", "index 6"),
    ],
)
def test_unknown_axis_path_is_a_validation_error(tmp_path, path, key):
    camp = _campaign(tmp_path, f'[[axis]]\npath = "{path}"\nvalues = [1.0]\n')
    with pytest.raises(ValidationError) as err:
        load_campaign(camp)
    assert err.value.field == "axis[0].path" and key in str(err.value) and str(camp) in str(err.value)
    out = tmp_path / "out"
    res = CliRunner().invoke(app, ["sweep", str(camp), "--out", str(out)])
    assert res.exit_code == 2, res.output
    assert "axis[0].path" in res.output and key in res.output
    assert not out.exists()  # nothing written


def test_bad_values_and_spec_errors_exit_2(tmp_path):
    bad_value = _campaign(tmp_path, '[[axis]]\npath = "plant.actual.m_top"\nvalues = [1000.0, -5.0]\n', name="v.toml")
    res = CliRunner().invoke(app, ["sweep", str(bad_value), "--out", str(tmp_path / "o1")])
    assert res.exit_code == 2 and "m_top" in res.output and "-5.0" in res.output
    no_samples = _campaign(
        tmp_path, '[[axis]]\npath = "task.q0.0"\ndistribution = "normal"\nmean = 0.6\nstd = 0.01\n', name="s.toml"
    )
    res = CliRunner().invoke(app, ["sweep", str(no_samples), "--out", str(tmp_path / "o2")])
    assert res.exit_code == 2 and "samples" in res.output
    res = CliRunner().invoke(app, ["sweep", str(no_samples), "--out", str(tmp_path / "o3"), "--scheduler", "dask"])
    assert res.exit_code == 2 and "--scheduler" in res.output


def test_shipped_campaigns_expand():
    payload = expand(load_campaign(ROOT / "campaigns" / "payload.toml"))
    masses = sorted({r.params["plant.actual.m_top"] for r in payload})
    assert masses[0] == 900.0 and masses[-1] > 1300.0 and max(m for m in masses if m <= 1500) == 1500.0
    assert {r.controller for r in payload} == {"TCAC", "AC"} and len(payload) == 2 * len(masses)
    gains = expand(load_campaign(ROOT / "campaigns" / "gains.toml"))
    assert sum(r.controller == "TCAC" for r in gains) == 27 and sum(r.controller == "AC" for r in gains) == 4


# --- execution -----------------------------------------------------------------------------------


@pytest.mark.subprocess
@pytest.mark.slow
def test_dask_local_cluster_gives_the_same_rows_as_a_serial_run(tmp_path):
    """The reference runs in this process: the process pool is held to the same rows by
    test_sigkill_then_resume_equals_an_uninterrupted_run."""
    camp = _campaign(tmp_path, FORTY)
    serial = run_campaign(camp, tmp_path / "serial", scheduler="serial", progress=False)
    dask = run_campaign(camp, tmp_path / "dask", scheduler="local:2", progress=False)
    assert serial["computed"] == dask["computed"] == 40
    a, b = read_runs(tmp_path / "serial"), read_runs(tmp_path / "dask")
    assert a.num_rows == 40 and a.equals(b)
    rows = a.to_pydict()
    assert rows["run_id"] == sorted(rows["run_id"])
    assert set(rows["status"]) <= {"completed", "singular", "diverged", "stopped"}
    assert all(s == 401 for s, st in zip(rows["samples"], rows["status"]) if st == "completed")  # 0.2 s / 0.5 ms + 1
    assert len(list((tmp_path / "serial" / "runs").glob("part-*.parquet"))) == 10  # batches of 4


@pytest.mark.slow
def test_same_seed_gives_identical_rows_and_another_seed_other_draws(tmp_path):
    body = """
seed = {seed}
controllers = ["TCAC"]
[[axis]]
path = "sensor.noise_q"
distribution = "uniform"
low = 1e-4
high = 1e-3
samples = 3
"""
    first = _campaign(tmp_path, body.format(seed=11), T=0.1, name="a.toml")
    again = _campaign(tmp_path, body.format(seed=11), T=0.1, name="b.toml")
    other = _campaign(tmp_path, body.format(seed=12), T=0.1, name="c.toml")
    for path, out in ((first, "a"), (again, "b"), (other, "c")):
        run_campaign(path, tmp_path / out, scheduler="serial", progress=False)
    a, b, c = (read_runs(tmp_path / x) for x in "abc")
    assert a.num_rows == 3 and a.equals(b)
    assert set(a.column("sensor.noise_q").to_pylist()).isdisjoint(c.column("sensor.noise_q").to_pylist())
    assert len(set(a.column("seed").to_pylist())) == 3  # one sensor seed per draw


def test_keep_modes_and_bound39(tmp_path):
    body = """
keep = "{keep}"
[[axis]]
path = "simulation.stop_error"
values = [0.01, 10.0]
[[axis]]
path = "controller.AC.LP"
values = [1e5, 1.5e5]
"""
    kept = {}
    for keep in ("all", "failed", "none"):
        out = tmp_path / keep
        run_campaign(
            _campaign(tmp_path, body.format(keep=keep), T=0.05, name=f"{keep}.toml"), out, scheduler="serial", progress=False
        )
        rows = read_runs(out).to_pylist()
        assert len(rows) == 2 * 1 + 2 * 2  # TCAC: 2 stop_error values; AC: 2 x 2
        kept[keep] = {r["run_id"] for r in rows if r["trajectory"]}
        files = {p.stem for p in (out / "trajectories").glob("*.parquet")} if (out / "trajectories").exists() else set()
        assert files == kept[keep]
        for r in rows:
            assert r["status"] == ("stopped" if r["simulation.stop_error"] == 0.01 else "completed")
            if r["trajectory"]:
                assert pq.read_table(out / r["trajectory"]).num_rows == r["samples"]
    stopped = {r["run_id"] for r in read_runs(tmp_path / "all").to_pylist() if r["status"] == "stopped"}
    assert len(kept["all"]) == 6 and kept["failed"] == stopped and len(stopped) == 3 and kept["none"] == set()
    # bound (39) at q0 with each run's own gains, recomputed here
    runs = {r.run_id: r for r in expand(load_campaign(tmp_path / "all.toml"))}
    for r in read_runs(tmp_path / "all").to_pylist():
        sc = runs[r["run_id"]].scenario
        expect = force_bound(sc.model, sc.q0, build_controller(sc.controller(r["controller"])).gains).bound39
        assert r["bound39_q0"] == pytest.approx(expect, rel=1e-12)
    ac = sorted(
        (r["controller.AC.LP"], r["bound39_q0"]) for r in read_runs(tmp_path / "all").to_pylist() if r["controller"] == "AC"
    )
    assert ac[0][1] < ac[-1][1]  # a larger LP raises the bound


def test_resume_skips_finished_runs_and_refuses_another_campaign(tmp_path):
    camp = _campaign(tmp_path, FORTY.replace("samples = 5", "samples = 1"), T=0.05)
    first = run_campaign(camp, tmp_path / "out", scheduler="serial", progress=False)
    again = run_campaign(camp, tmp_path / "out", scheduler="serial", progress=False)
    assert first["computed"] == 8 and again["computed"] == 0 and again["skipped"] == 8
    camp.write_text(camp.read_text().replace("seed = 3", "seed = 4"))
    res = CliRunner().invoke(app, ["sweep", str(camp), "--out", str(tmp_path / "out")])
    assert res.exit_code == 2 and "another file" in res.output
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    res = CliRunner().invoke(app, ["sweep", str(camp), "--out", str(tmp_path / "other")])
    assert res.exit_code == 2 and "campaign.json" in res.output


def _journal(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / "journal.jsonl").read_text().splitlines()]


@pytest.mark.subprocess
def test_sigkill_then_resume_equals_an_uninterrupted_run(tmp_path):
    psutil = pytest.importorskip("psutil")
    body = """
seed = 5
batch_size = 2
[[axis]]
path = "task.q0.0"
distribution = "uniform"
low = 0.5
high = 0.7
samples = 40
"""
    # 1 s runs: the 80 last about a second of the pool's time, so the kill lands with most to do
    camp = _campaign(tmp_path, body, T=1.0)
    total, window = 80, 2 * 2 * 2  # runs; at most 2 x workers batches of 2 in flight
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "stewart.cli", "sweep", str(camp), "--out", str(out), "--workers", "2", "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    workers = []
    try:
        deadline = time.monotonic() + 60
        while not list(out.glob("runs/part-*.parquet")):
            assert proc.poll() is None and time.monotonic() < deadline, "the sweep ended before writing a part"
            workers = workers or [p.pid for p in psutil.Process(proc.pid).children(recursive=True)]
            time.sleep(0.005)
        workers = [p.pid for p in psutil.Process(proc.pid).children(recursive=True)] or workers
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
    at_kill = read_runs(out).column("run_id").to_pylist()
    assert 0 < len(at_kill) < total, "kill came too late to test a resume"
    # pool workers end themselves once their sweep is gone
    gone = psutil.wait_procs([p for p in map(_proc_or_none(psutil), workers) if p], timeout=10)[1]
    for p in gone:
        p.kill()
    assert not gone, "pool workers outlived the killed sweep"

    # The same command resumes, in this process and serial: what it must get right is the folder the
    # killed one left (a resume reads the dataset and the journal, whatever runs the batches), and
    # a pool of its own would spawn two more interpreters (the pool's guarantees: test_executor.py).
    res = CliRunner().invoke(app, [*cmd[3:-3], "--scheduler", "serial", "--no-progress"])
    assert res.exit_code == 0, res.output
    ref = run_campaign(camp, tmp_path / "ref", scheduler="serial", progress=False)  # uninterrupted, in this process
    assert ref["computed"] == total
    final = read_runs(out)
    assert final.num_rows == total and final.equals(read_runs(tmp_path / "ref"))
    parts = [pq.read_table(p, columns=["run_id"]) for p in (out / "runs").glob("part-*.parquet")]
    assert sum(t.num_rows for t in parts) == total  # no run stored twice

    log = _journal(out)
    s1, s2 = [e["session"] for e in log if e["event"] == "start"]
    submitted = {s: [i for e in log if e["event"] == "submit" and e["session"] == s for i in e["runs"]] for s in (s1, s2)}
    in_flight = set(submitted[s1]) - set(at_kill)
    assert len(in_flight) <= window
    assert set(submitted[s2]) == set(final.column("run_id").to_pylist()) - set(at_kill)  # only the missing runs
    twice = set(submitted[s1]) & set(submitted[s2])
    assert twice <= in_flight  # computed twice: at most those in flight at the kill


def _proc_or_none(psutil):
    def get(pid):
        try:
            return psutil.Process(pid)
        except psutil.NoSuchProcess:
            return None

    return get


@pytest.mark.slow
def test_summary_prints_tables_and_writes_figures(tmp_path):
    camp = _campaign(tmp_path, FORTY.replace("samples = 5", "samples = 2"), T=0.1)
    run_campaign(camp, tmp_path / "out", scheduler="serial", progress=False)
    res = CliRunner().invoke(app, ["sweep", "--summary", str(tmp_path / "out"), "--tol", "1e-3m_1e-3rad"], env={"COLUMNS": "160"})
    assert res.exit_code == 0, res.output
    assert "plant.actual.m_top" in res.output and "task.q0.5" in res.output and "TCAC" in res.output
    figs = sorted(p.name for p in (tmp_path / "out" / "figures").glob("*.png"))
    assert figs == ["axis-0.png", "axis-1.png", "peak_force.png"]
    from stewart.campaign.summary import summarize

    s = summarize(tmp_path / "out", figures=False)
    rows = read_runs(tmp_path / "out").to_pylist()
    for c in ("TCAC", "AC"):
        mine = [r for r in rows if r["controller"] == c]
        assert s["per_controller"][c]["runs"] == len(mine) == 8
        assert s["per_controller"][c]["succeeded"] == sum(
            r["status"] == "completed" and r["settling_2pct"] is not None for r in mine
        )
    res = CliRunner().invoke(app, ["sweep", "--summary", str(tmp_path / "out"), "--tol", "0.5%"])
    assert res.exit_code == 2 and "--tol" in res.output


def test_read_runs_sorts_by_run_id_while_the_raw_dataset_is_in_completion_order(tmp_path):
    """What docs/outputs.md says: ``pd.read_parquet(DIR / "runs")`` (pyarrow's dataset) gives the
    part files' order, the order batches finished; ``stewart.campaign.read_runs`` sorts by run id."""
    from stewart.campaign.store import RunStore, row_schema

    store = RunStore(tmp_path, row_schema({}, ["itae"]))
    try:
        for batch in (["c", "a"], ["d"], ["b"]):
            store.write_batch([{"run_id": i, "status": "completed", "itae": float(ord(i))} for i in batch])
    finally:
        store.close()
    raw = pq.read_table(tmp_path / "runs").column("run_id").to_pylist()
    assert raw == ["c", "a", "d", "b"]
    table = read_runs(tmp_path)
    assert table.column("run_id").to_pylist() == ["a", "b", "c", "d"]
    assert table.column("itae").to_pylist() == [97.0, 98.0, 99.0, 100.0]  # whole rows move, not one column
