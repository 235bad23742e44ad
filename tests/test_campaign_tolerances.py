"""Campaign settling tolerances that never mix m and rad: per-axis tables, percentages of the
maneuver and "scenario"; bare numbers refused; --tol by label; folders of the older numeric form.

Every settling column is checked against a settling time recomputed here from the run's kept table
with numpy, with the tolerance vector worked out by hand from the poses of the files."""

from __future__ import annotations

import json
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from stewart.campaign import load_campaign, read_runs, run_campaign
from stewart.campaign.spec import campaign_spec_from_dict, parse_tolerances
from stewart.cli import app
from stewart.errors import ValidationError

ROOT = Path(__file__).parents[1]
PAPER = ROOT / "scenarios" / "paper.toml"
AXES = ("X", "Y", "Z", "beta", "gamma", "delta")
# paper in 1.5 s without its impulse, so that runs settle from the maneuver itself
SHORT = '[set]\n"task.duration" = 1.5\n"disturbance.0.force" = 0.0\n"disturbance.0.start" = 1.0\n"disturbance.0.stop" = 1.01\n'


def _write(folder: Path, text: str, name: str = "c.toml") -> Path:
    path = folder / name
    path.write_text(text)
    return path


def _sweep(*args: str):
    return CliRunner().invoke(app, ["sweep", *args], env={"COLUMNS": "200"})


def _hand_settling(t: np.ndarray, E: np.ndarray, tol: np.ndarray):
    """Overall settling time [s]: per axis the first sample from which |e| < tol holds to the end
    (found from the end backwards), the latest axis's; None if some axis is outside at the end."""
    times = []
    for j in range(6):
        inside_to_end = np.logical_and.accumulate((np.abs(E[:, j]) < tol[j])[::-1])[::-1]
        if not inside_to_end[-1]:
            return None
        times.append(t[int(np.argmax(inside_to_end))] - t[0])
    return max(times)


def _by_group(move: np.ndarray, fraction: float) -> np.ndarray:
    """fraction times the largest move of X, Y, Z [m] and of beta, gamma, delta [rad], >= 1e-6."""
    return np.array([max(fraction * np.max(move[:3]), 1e-6)] * 3 + [max(fraction * np.max(move[3:]), 1e-6)] * 3)


def _kept(out: Path) -> list[tuple]:
    """(row, t [s], E [m, rad], table) of every run of a campaign that kept all trajectories."""
    got = []
    for row in read_runs(out).to_pylist():
        table = pq.read_table(out / row["trajectory"]).to_pydict()
        got.append((row, np.array(table["t"]), np.column_stack([table[f"e_{a}"] for a in AXES]), table))
    return got


def _same(a, b):
    return (a is None and b is None) or (a is not None and b is not None and abs(a - b) <= 1e-12)


@pytest.fixture(scope="module")
def set_point(tmp_path_factory):
    """paper shortened to 1.5 s, two starting heights, TCAC and AC, every trajectory kept."""
    folder = tmp_path_factory.mktemp("setpoint")
    camp = _write(folder, f'base = "{PAPER.as_posix()}"\ncontrollers = ["TCAC", "AC"]\nkeep = "all"\n'
                  'tolerances = ["2%", {translation = 2e-3, rotation = 5e-3}, "scenario", "0.5%"]\n'
                  '[[axis]]\npath = "task.q0.2"\nvalues = [1.2, 0.9]\n' + SHORT)
    run_campaign(camp, folder / "out", scheduler="serial", progress=False)
    return folder / "out"


def test_each_form_is_the_settling_time_recomputed_from_the_table(set_point):
    task = tomllib.loads(PAPER.read_text())["task"]
    qd = np.array(task["qd"])
    rows = _kept(set_point)
    assert len(rows) == 4
    settled = dict.fromkeys(("2pct", "2e-3m_5e-3rad", "0.5pct"), 0)
    for row, t, E, _ in rows:
        q0 = np.array(task["q0"])
        q0[2] = row["task.q0.2"]  # a Z move of 0.6 m or 0.3 m: two translation tolerances
        move = np.abs(q0 - qd)
        want = {"2pct": _by_group(move, 0.02), "0.5pct": _by_group(move, 0.005),
                "2e-3m_5e-3rad": np.array([2e-3] * 3 + [5e-3] * 3),
                "scenario": _by_group(move, 0.02)}  # paper sets no [task] tolerance: 2 % of the maneuver
        for label, tol in want.items():
            assert _same(row[f"settling_{label}"], _hand_settling(t, E, tol)), (label, row)
            settled[label] = settled.get(label, 0) + (row[f"settling_{label}"] is not None)
    assert all(n > 0 for n in settled.values()), settled  # the check saw settled runs of every form


def test_scenario_takes_the_task_tolerance_when_the_base_sets_one(tmp_path):
    tol = [3e-3, 3e-3, 3e-3, 8e-3, 8e-3, 8e-3]
    camp = _write(tmp_path, f'base = "{PAPER.as_posix()}"\ncontrollers = ["TCAC"]\nkeep = "all"\n'
                  'tolerances = ["scenario", "2%"]\n' + SHORT + f'"task.tolerance" = {tol}\n')
    run_campaign(camp, tmp_path / "out", scheduler="serial", progress=False)
    [(row, t, E, _)] = _kept(tmp_path / "out")
    assert row["settling_scenario"] is not None
    assert _same(row["settling_scenario"], _hand_settling(t, E, np.array(tol)))
    assert row["settling_scenario"] != row["settling_2pct"]  # not the 2 % fallback


def test_a_pure_rotation_gives_translation_the_floor_in_metres(tmp_path):
    task = tomllib.loads(PAPER.read_text())["task"]
    q0 = list(task["qd"][:5]) + [0.5]  # qd's position and tilt, 0.5 rad of twist away
    camp = _write(tmp_path, f'base = "{PAPER.as_posix()}"\ncontrollers = ["TCAC"]\nkeep = "all"\n'
                  'tolerances = ["2%"]\n' + SHORT + f'"task.q0" = {q0}\n')
    run_campaign(camp, tmp_path / "out", scheduler="serial", progress=False)
    [(row, t, E, table)] = _kept(tmp_path / "out")
    floor = np.array([1e-6] * 3 + [0.02 * 0.5] * 3)  # X, Y, Z do not move: 1 um, not 2 % of 0.5 rad
    truth = _hand_settling(t, E, floor)
    assert _same(row["settling_2pct"], truth)
    mixed = _hand_settling(t, E, np.full(6, 0.02 * 0.5))  # 10 mrad read as 10 mm on X, Y, Z
    assert not _same(truth, mixed)  # the test tells the two apart

    from stewart.campaign.execute import axis_tolerance
    from stewart.simulation import scenario_from_dict
    base = tomllib.loads(PAPER.read_text())
    base["task"]["q0"] = q0
    sc = scenario_from_dict(base)
    got = axis_tolerance(parse_tolerances(["2%"])[0], sc, {k: np.asarray(v) for k, v in table.items()})
    np.testing.assert_array_equal(got, floor)


def _hand_rms(t: np.ndarray, E: np.ndarray) -> np.ndarray:
    """The time-average RMS per axis by the trapezoid rule, written out: sum of (e_k^2 + e_k+1^2) / 2 dt."""
    dt = np.diff(t)[:, None]
    return np.sqrt(((E[:-1] ** 2 + E[1:] ** 2) / 2 * dt).sum(axis=0) / (t[-1] - t[0]))


def test_a_tracking_run_is_judged_by_its_error_after_the_transient_along_the_qd_rows(tmp_path):
    amp = [0.02, 0.01, 0.01, 0.004, 0.002, 0.01]
    # it starts 5 mm and 3 mrad off the reference: the error's transient lies before the 0.3 s window
    base = _write(tmp_path, '[plant]\npreset = "mathworks"\n[task]\nduration = 1.0\ncontrol_period = 1e-3\n'
                  'transient = 0.3\nq0 = [0.005, 0.0, 0.0, 0.0, 0.003, 0.0]\n'
                  f'[task.reference]\ntype = "sine"\noffset = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\namplitude = {amp}\n'
                  'omega = [3.0, 3.0, 3.0, 3.0, 3.0, 3.0]\n'
                  '[[controller]]\nname = "PD"\ntype = "pd"\nKP = 2e5\nKD = 4e4\n', "sine.toml")
    camp = _write(tmp_path, f'base = "{base.name}"\nkeep = "all"\ntolerances = ["12%", "scenario"]\n'
                  '[[axis]]\npath = "controller.PD.KP"\nvalues = [2e5, 4e5]\n')
    run_campaign(camp, tmp_path / "out", scheduler="serial", progress=False)
    got = _kept(tmp_path / "out")
    assert len(got) == 2
    for row, t, E, table in got:
        assert row["on_reference"] is True
        # a moving reference has no end pose to settle to: no settling column is filled
        assert row["settling_12pct"] is None and row["settling_scenario"] is None
        q = np.column_stack([table[f"q_{a}"] for a in AXES])
        qd = np.column_stack([table[f"qd_{a}"] for a in AXES])
        move = np.abs(qd - q[0]).max(axis=0)  # from q(0) to every sampled q_d(t_k)
        assert move[0] > 0.01  # to q_d(t) = 0.02 m: the reference's excursion, not the 5 mm to q_d(0)
        after = t - t[0] >= 0.3
        peak = np.abs(E[after]).max(axis=0)
        assert row["tracking_transient"] == 0.3
        for tol, label in ((_by_group(move, 0.12), "12pct"), (_by_group(move, 0.02), "scenario")):
            assert row[f"tracking_{label}"] == pytest.approx(np.max(peak / tol), rel=1e-12)
        units = ["m"] * 3 + ["rad"] * 3
        for j, a in enumerate(AXES):
            assert row[f"max_abs_{a}_{units[j]}"] == peak[j]
            assert row[f"rms_{a}_{units[j]}"] == pytest.approx(_hand_rms(t[after], E[after])[j], rel=1e-12)
        whole = np.abs(E).max(axis=0)
        assert np.max(whole / _by_group(move, 0.12)) > row["tracking_12pct"]  # the window left the transient out
        iae = [np.sum((np.abs(E[:-1, j]) + np.abs(E[1:, j])) / 2 * np.diff(t)) for j in range(6)]
        assert row["iae_translation_m_s"] == pytest.approx(sum(iae[:3]), rel=1e-12)
        assert row["iae_rotation_rad_s"] == pytest.approx(sum(iae[3:]), rel=1e-12)
        assert row["final_error_max_abs_m"] == np.abs(E[-1, :3]).max()
        assert row["final_error_max_abs_rad"] == np.abs(E[-1, 3:]).max()
        assert not any(k in row for k in ("iae_sum", "itae_sum", "final_error_max_abs"))  # nothing adds m and rad

    from stewart.campaign.summary import summarize
    for label in ("12pct", "scenario"):
        s = summarize(tmp_path / "out", tol=label, figures=False)["per_controller"]["PD"]
        ratios = [row[f"tracking_{label}"] for row, *_ in got]
        assert s["succeeded"] == sum(r < 1 for r in ratios) and s["settling_median"] is None
        assert s["tracking_ratio_median"] == pytest.approx(np.median(ratios), rel=1e-12)
        assert s["tracking_ratio_max"] == max(ratios)
        assert s["rms_median_m"] == pytest.approx(np.median([max(row[f"rms_{a}_m"] for a in AXES[:3]) for row, *_ in got]))
    assert 0 < summarize(tmp_path / "out", tol="12pct", figures=False)["per_controller"]["PD"]["succeeded"] \
        != summarize(tmp_path / "out", tol="scenario", figures=False)["per_controller"]["PD"]["succeeded"]
    res = _sweep("--summary", str(tmp_path / "out"), "--tol", "12pct")
    line = " ".join(res.output.split())
    assert res.exit_code == 0 and "success = completed and within 12pct after the transient" in line
    assert "e/tol med" in line and "t_s med" not in line  # no settling column for runs that have none


def test_resuming_a_folder_whose_parts_have_other_columns_is_refused_untouched(tmp_path):
    """A folder of this campaign written by a stewart whose rows had other columns (the mixed iae_sum
    of before) would leave one dataset with two schemas: the resume is refused before anything is written."""
    import pyarrow as pa

    camp = _write(tmp_path, f'base = "{PAPER.as_posix()}"\ncontrollers = ["AC"]\n' + SHORT +
                  '[[axis]]\npath = "task.q0.2"\nvalues = [1.2, 0.9]\n')
    out = tmp_path / "out"
    run_campaign(camp, out, scheduler="serial", progress=False)
    part = sorted((out / "runs").glob("part-*.parquet"))[0]
    table = pq.read_table(part)
    older = table.drop_columns(["on_reference"]).append_column("iae_sum", pa.array([1.0] * table.num_rows))
    pq.write_table(older, part)
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    with pytest.raises(ValidationError) as err:
        run_campaign(camp, out, scheduler="serial", progress=False)
    text = str(err.value)
    assert "--out" in text and "no longer written: iae_sum" in text and "new: on_reference" in text
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before


# -- refusals ------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("tols", "field", "shown"), [("[1e-3]", "tolerances[0]", "1e-3"),
                                                      ('["2%", 0.01]', "tolerances[1]", "1e-2"),
                                                      ("[2]", "tolerances[0]", "2e0"),
                                                      ("1e-3", "tolerances", "1e-3")])
def test_a_bare_number_is_refused_and_nothing_is_written(tmp_path, tols, field, shown):
    camp = _write(tmp_path, f'base = "{PAPER.as_posix()}"\ntolerances = {tols}\n' + SHORT)
    res = _sweep(str(camp), "--out", str(tmp_path / "out"), "--scheduler", "serial")
    assert res.exit_code == 2
    line = " ".join(res.output.split())
    assert f"{field} = " in line and "metres" in line and "radians" in line
    assert '"2%"' in line and '"scenario"' in line and "{translation = M, rotation = R}" in line
    assert f"write {{translation = {shown}, rotation = {shown}}}" in line  # the old meaning, spelt out
    assert not (tmp_path / "out").exists()
    with pytest.raises(ValidationError) as err:
        campaign_spec_from_dict(tomllib.loads(f"base = 'x'\ntolerances = {tols}\n"))
    assert err.value.field == field


@pytest.mark.parametrize(("tols", "field"), [('["2"]', "tolerances[0]"), ('["0%"]', "tolerances[0]"),
                                             ('["101%"]', "tolerances[0]"), ('["2 %"]', "tolerances[0]"),
                                             ("[{translation = 1e-3}]", "tolerances[0].rotation"),
                                             ("[{translation = 1e-3, rotation = 0.0}]", "tolerances[0].rotation"),
                                             ("[{translation = 1e-3, rotation = 1e-3, X = 1.0}]", "tolerances[0].X"),
                                             ('["1%", "1.0%"]', "tolerances"), ("[]", "tolerances")])
def test_other_bad_tolerances_are_refused_by_field(tols, field):
    with pytest.raises(ValidationError) as err:
        campaign_spec_from_dict(tomllib.loads(f"base = 'x'\ntolerances = {tols}\n"))
    assert err.value.field == field


def test_the_default_and_the_canonical_spelling():
    spec = campaign_spec_from_dict({"base": "x"})
    assert [t.column for t in spec.settling] == ["settling_2pct", "settling_1e-3m_1e-3rad"]
    spec = campaign_spec_from_dict({"base": "x", "tolerances": ["2.0%", {"translation": 0.001, "rotation": 1}]})
    assert spec.tolerances == ["2%", {"translation": 1e-3, "rotation": 1.0}]  # what the digest and campaign.json see


# -- the summary ---------------------------------------------------------------------------------------


def _succeeded(out: Path, column: str) -> int:
    return sum(r["status"] == "completed" and r[column] is not None for r in read_runs(out).to_pylist())


@pytest.mark.slow
def test_tol_selects_by_label(set_point):
    from stewart.campaign.summary import summarize

    for tol, column in (("2%", "settling_2pct"), ("2pct", "settling_2pct"), ("0.5%", "settling_0.5pct"),
                        ("2e-3m_5e-3rad", "settling_2e-3m_5e-3rad"), ("scenario", "settling_scenario"),
                        (None, "settling_2pct")):  # default: the first listed
        s = summarize(set_point, tol=tol, figures=False)
        assert sum(p["succeeded"] for p in s["per_controller"].values()) == _succeeded(set_point, column)
        assert s["tol"] == column.removeprefix("settling_")
    assert _succeeded(set_point, "settling_0.5pct") != _succeeded(set_point, "settling_2pct")  # labels matter
    res = _sweep("--summary", str(set_point), "--tol", "2e-3m_5e-3rad")
    assert res.exit_code == 0 and "settled to 2e-3m_5e-3rad" in res.output and "[task] tolerance" in res.output
    res = _sweep("--summary", str(set_point), "--tol", "1e-3")
    assert res.exit_code == 2
    line = " ".join(res.output.split())
    assert "--tol" in line and "2pct (or 2%), 2e-3m_5e-3rad, scenario, 0.5pct (or 0.5%)" in line


def _old_folder(folder: Path) -> Path:
    """A campaign folder as the older stewart wrote it: numeric tolerances in campaign.json and
    columns settling_1e-2 and settling_1e-3."""
    import pyarrow as pa

    from stewart.campaign.store import MARKER, RunStore, marker, row_schema

    out = folder / "old"
    out.mkdir()
    (out / MARKER).write_text(marker())
    man = {"name": "old", "source": "old.toml", "digest": "0" * 64, "base": str(PAPER), "base_hash": "0" * 64,
           "controllers": ["TCAC", "AC"], "controller_types": {"TCAC": "tcac", "AC": "ac"},
           "axes": [{"path": "plant.actual.m_top", "kind": "grid", "controller": None}], "runs": 4, "draws": 1,
           "seed": 0, "keep": "none", "tolerances": [0.01, 0.001], "version": "0.1.0"}
    (out / "campaign.json").write_text(json.dumps(man))
    metrics = ["settling_1e-2", "settling_1e-3", "peak_abs_tau", "force_limit", "time_at_limit", "bound39_q0"]
    store = RunStore(out, row_schema({"plant.actual.m_top": pa.float64()}, metrics))
    # settled to 1e-2: three runs; to 1e-3: one
    rows = [("a", "TCAC", 1000.0, 0.5, 0.9), ("b", "TCAC", 1200.0, 0.6, None), ("c", "AC", 1000.0, 0.7, None),
            ("d", "AC", 1200.0, None, None)]
    try:
        store.write_batch([{"run_id": i, "controller": c, "plant.actual.m_top": m, "status": "completed",
                            "settling_1e-2": s2, "settling_1e-3": s3, "peak_abs_tau": 1e5, "force_limit": 5e5,
                            "time_at_limit": 0.0, "bound39_q0": None} for i, c, m, s2, s3 in rows])
    finally:
        store.close()
    return out


@pytest.mark.slow
def test_a_folder_of_the_older_numeric_tolerances_still_summarises(tmp_path):
    from stewart.campaign.summary import summarize

    old = _old_folder(tmp_path)
    for tol, n in ((None, 3), ("1e-2", 3), ("1e-3", 1), ("0.001", 1)):
        s = summarize(old, tol=tol, figures=False)
        assert sum(p["succeeded"] for p in s["per_controller"].values()) == n, tol
    res = _sweep("--summary", str(old), "--tol", "1e-3")
    assert res.exit_code == 0, res.output
    assert "settled to 1e-3" in res.output and (old / "figures" / "axis-0.png").is_file()
    res = _sweep("--summary", str(old), "--tol", "2%")
    assert res.exit_code == 2 and "1e-2, 1e-3" in " ".join(res.output.split())


def test_resuming_a_folder_of_the_older_numeric_tolerances_is_refused(tmp_path):
    """The older stewart hashed its numeric default [0.01, 0.001, 0.0001] into the digest of a file
    without ``tolerances``; that file now means other tolerances, so the older folder is refused,
    never resumed with columns of two meanings."""
    camp_path = _write(tmp_path, f'base = "{PAPER.as_posix()}"\ncontrollers = ["TCAC"]\n' + SHORT)
    out = tmp_path / "out"
    run_campaign(camp_path, out, scheduler="serial", progress=False)
    camp = load_campaign(camp_path)
    old_spec = camp.spec.model_copy(update={"tolerances": [0.01, 0.001, 0.0001]})
    old_digest = replace(camp, spec=old_spec).digest  # what the older code computed for this file
    assert old_digest != camp.digest
    man = json.loads((out / "campaign.json").read_text())
    man.update(digest=old_digest, tolerances=[0.01, 0.001, 0.0001])  # the folder as the older code left it
    (out / "campaign.json").write_text(json.dumps(man))
    before = sorted((p.relative_to(out), p.stat().st_mtime_ns) for p in out.rglob("*"))
    res = _sweep(str(camp_path), "--out", str(out), "--scheduler", "serial")
    assert res.exit_code == 2 and "--out" in res.output and "another file, base or settings" in res.output
    assert sorted((p.relative_to(out), p.stat().st_mtime_ns) for p in out.rglob("*")) == before


def test_axis_labels_give_one_element_of_a_pose_vector_its_own_unit():
    from stewart.campaign.summary import _axis_label

    assert _axis_label("task.tolerance.1") == "task.tolerance.1 [m]"
    assert _axis_label("task.tolerance.4") == "task.tolerance.4 [rad]"
    assert _axis_label("task.q0.5") == "task.q0.5 [rad]"
    assert _axis_label("controller.TCAC.LP1.3") == "controller.TCAC.LP1.3 [N m]"
    assert _axis_label("task.tolerance") == "task.tolerance [m, rad]"
    assert _axis_label("disturbance.0.force.2") == "disturbance.0.force.2"  # one leg's force: no pair
