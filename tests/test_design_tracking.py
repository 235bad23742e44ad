"""`stewart design` on a scenario that tracks a [task.reference]: per-axis objectives after a stated transient, the
tracking certificate as constraint, a record that says which loop it covers.

The cheap tests hold the option checks (one `error:` line, exit 2, nothing written) and the objectives of one short
run against the run's own table; the whole design (two seeded studies, the certificate of the chosen gains at its
default budgets) costs some 20 s of CPU and is slow.
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from test_design import short_scenario_file
from test_design_cli import _listing
from typer.testing import CliRunner

from stewart.analysis.metrics import AXES, AXIS_UNITS
from stewart.cli import app
from stewart.design import tracking as design_tracking
from stewart.design.objective import TOL_FRACTION, plant_scenarios
from stewart.design.tracking import (
    ERROR_PENALTY,
    TRACKING_OBJECTIVES,
    TrackingOutcome,
    reference_scale,
    run_tracking,
    tracking_tolerance,
)
from stewart.simulation import build_controller, scenario_from_dict, simulate

runner = CliRunner()
CERTIFIED = Path(__file__).parents[1] / "scenarios" / "certified.toml"
#: The runs are short: 0.05 s of `certified`'s plant and gains along a slow 5 mm / 5 mrad sine (100 periods).
DURATION = 0.05


def _sine_data(duration: float = DURATION) -> dict:
    """`certified`'s plant, start and gains tracking a 0.2 Hz sine of 5 mm (5 mrad) around its q_d, without the
    impulse: the sine of tests/test_certify_tracking.py, whose chain is certified for the continuous-time loop."""
    data = tomllib.loads(CERTIFIED.read_text())
    qd = data["task"].pop("qd")
    data["name"] = "sine"
    data["task"]["duration"] = duration
    data["task"]["reference"] = {"type": "sine", "offset": qd, "amplitude": [0.005] * 6, "omega": [2 * math.pi * 0.2] * 6}
    data.pop("disturbance")
    return data


def _sine_file(folder: Path, **task) -> Path:
    data = _sine_data(duration=DURATION)
    data["task"].update(task)
    path = folder / "sine.toml"
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    return path


def _refused(args: list[str], folder: Path) -> str:
    """Run ``stewart design ARGS`` in-process; assert exit 2, one `error:` line, nothing written; return the line."""
    before = _listing(folder)
    res = runner.invoke(app, ["design", *args, "--out", str(folder / "out"), "--trials", "1", "--no-progress"])
    assert res.exit_code == 2, res.output
    line = " ".join(res.output.split())
    assert line.startswith("error:") and "Traceback" not in res.output, res.output
    assert _listing(folder) == before  # no database, no output folder
    return line


@pytest.mark.parametrize("value", ["-1", "-1e-300", "nan", "inf", "-inf", str(DURATION), "0.5", "1e308"])
def test_a_transient_outside_the_run_is_refused_naming_the_value_and_the_range(tmp_path, value):
    path = _sine_file(tmp_path)
    line = _refused([str(path), "--controller", "AC", "--transient", value], tmp_path)
    assert "--transient" in line and f"below the duration {DURATION:g} s" in line
    assert repr(float(value)).lower() in line.lower() or value in line  # the value found


@pytest.mark.parametrize(
    "args, option, needle",
    [
        (["--objective", "mean"], "--objective", "one of rms, max"),
        (["--objective", ""], "--objective", "one of rms, max"),
        (["--box", "0,0,0,0,0,0", "1,1,1,1,1,1"], "--box", "regions it chooses around the path"),
    ],
)
def test_tracking_options_out_of_their_domain_are_refused(tmp_path, args, option, needle):
    line = _refused([str(_sine_file(tmp_path)), "--controller", "AC", *args], tmp_path)
    assert option in line and needle in line


@pytest.mark.parametrize("args, option", [(["--transient", "0.1"], "--transient"), (["--objective", "max"], "--objective")])
def test_tracking_options_on_a_set_point_are_refused(tmp_path, args, option):
    line = _refused([str(short_scenario_file(tmp_path, duration=0.5)), "--controller", "TCAC", *args], tmp_path)
    assert option in line and "only with a [task.reference]" in line


def test_a_loop_the_certificate_does_not_cover_is_refused_before_any_trial(tmp_path):
    """Along a reference the loop's assumptions are checked before the first trial, as for a set point: Gaussian
    sensor noise has no bound, so no trial's constraint could hold."""
    path = _sine_file(tmp_path)
    data = _sine_data(duration=DURATION)
    data["sensor"] = {"noise_q": [1e-6] * 6, "noise_distribution": "gaussian"}
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    line = _refused([str(path), "--controller", "AC"], tmp_path)
    assert "sensor.noise_distribution" in line and "Gaussian noise has no bound" in line


@pytest.mark.parametrize(
    "field, value",
    [
        ("transient", True),
        ("transient", "0.01"),
        ("transient", [0.01]),
        ("transient", np.float64("nan")),
        ("objective", "RMS"),
        ("objective", 1),
        ("objective", ["rms"]),
    ],
)
def test_the_api_refuses_what_the_options_refuse(tmp_path, field, value):
    """DesignOptions from Python meets the same checks as the command line: a ValidationError naming the option,
    nothing written."""
    from stewart.design import DesignOptions, design
    from stewart.errors import ValidationError

    path = _sine_file(tmp_path)
    before = _listing(tmp_path)
    with pytest.raises(ValidationError) as info:
        design(path, tmp_path / "out", DesignOptions(controller="AC", trials=1, **{field: value}))
    assert info.value.field == f"--{field}"
    assert _listing(tmp_path) == before


@pytest.fixture(scope="module")
def short_run():
    """One 0.05 s run of AC along the sine, its scenario and its table (about 0.1 s once the kernels are compiled)."""
    sc = scenario_from_dict(_sine_data(duration=DURATION), source="test_design_tracking")
    res = simulate(sc, build_controller(sc.controller("AC")))
    assert res.status == "completed"
    return sc, res.table


def test_the_objectives_of_a_run_are_its_tables_errors_per_axis_and_its_peak_commanded_force(short_run):
    """Against the table itself: the largest |e_j| after the transient per axis, the trapezoid RMS over the same
    window (NumPy's own sums, not the metrics module), the largest |tau_cmd| over the whole run."""
    sc, table = short_run
    transient = 0.02
    tol = tracking_tolerance(sc)
    out = run_tracking(plant_scenarios(sc, np.empty((0, 3))), sc.controller("AC"), tol, transient, np.ones(6))
    t = table["t"]
    window = (t - t[0]) >= transient
    for j, a in enumerate(AXES):
        e = table[f"e_{a}"][window]
        tw = t[window]
        mean_square = np.sum((e[1:] ** 2 + e[:-1] ** 2) / 2 * np.diff(tw)) / (tw[-1] - tw[0])
        assert out["max_abs"][j] == pytest.approx(np.max(np.abs(e)), rel=1e-12)
        assert out["rms"][j] == pytest.approx(math.sqrt(mean_square), rel=1e-9)
    tau_cmd = np.column_stack([table[f"tau_cmd_{i}"] for i in range(1, 7)])
    assert out["peak_force"] == pytest.approx(np.max(np.abs(tau_cmd)), rel=1e-12)
    assert out["statuses"] == ("completed",)
    # the tolerance: 2 % of the path's reach from q0, per unit group
    reach = reference_scale(sc)
    assert tol[:3] == pytest.approx(np.full(3, TOL_FRACTION * reach[:3].max()))
    assert tol[3:] == pytest.approx(np.full(3, TOL_FRACTION * reach[3:].max()))


def test_a_run_that_never_settles_is_reported_so_never_as_a_settling_time(short_run):
    """A tolerance of 1 um and 1 urad is never held to the end of a 0.05 s run that starts 1.2 cm away: not settled,
    no time; a tolerance of 1 m and 1 rad holds from the start: settled at 0 s."""
    sc, _ = short_run
    scenarios = plant_scenarios(sc, np.empty((0, 3)))
    never = run_tracking(scenarios, sc.controller("AC"), np.full(6, 1e-6), 0.0, np.ones(6))
    assert never["settled"] is False and np.all(np.isnan(never["settling"]))
    outcome = TrackingOutcome(
        never["rms"],
        never["max_abs"],
        never["peak_force"],
        never["settling"],
        never["settled"],
        1.0,
        never["statuses"],
        0.0,
        False,
        True,
        1e5,
        None,
        "",
    )
    attrs = outcome.attrs()
    assert attrs["settled"] is False and attrs["settling_time_s"] is None
    assert all(attrs["axes"][a]["settling_time_s"] is None for a in AXES)
    at_once = run_tracking(scenarios, sc.controller("AC"), np.ones(6), 0.0, np.ones(6))
    assert at_once["settled"] is True and np.all(at_once["settling"] == 0.0)


def test_a_run_that_ends_early_scores_the_penalty_not_its_few_rows(short_run):
    """A run stopped at once (stop_error below the initial error) is penalised on every axis and on force."""
    sc, _ = short_run
    stopped = replace(sc, stop_error=1e-4)
    penalty = ERROR_PENALTY * np.arange(1, 7)
    out = run_tracking(plant_scenarios(stopped, np.empty((0, 3))), sc.controller("AC"), np.ones(6), 0.0, penalty)
    assert out["statuses"][0] != "completed"
    assert np.array_equal(out["rms"], penalty) and np.array_equal(out["max_abs"], penalty)
    assert out["peak_force"] == 100 * sc.force_limit and out["settled"] is False


def _stand_in_certificate(sampled: bool):
    """An envelope whose continuous-time links hold (force bound 2e5 N, tube 1 cm / 1 crad), and whose sampled-data
    link holds when ``sampled``: the record's wording is the design's, the proofs are certify's (tested there)."""
    from types import SimpleNamespace

    from stewart.certify.envelope import SAMPLED_LINK, Link

    force = Link("force under the limit", True, -0.6, "proven |tau_i| <= 2e5 N")
    link = Link(SAMPLED_LINK, sampled, -0.1 if sampled else 1e6, "the sampled-data tube" if sampled else "hold error")
    verdict = "certified for the sampled-data loop" if sampled else "not certified: sampled-data tube: hold error"
    return SimpleNamespace(
        certified=sampled,
        continuous_certified=True,
        always=False,
        sampled=object() if sampled else None,
        force_bound=2e5,
        radius=np.array([0.01] * 3 + [0.01] * 3),
        path=object(),
        links=(force, link),
        failed_link=None if sampled else link,
        verdict=verdict,
        sampled_loop="nothing after 0.05 s",
        control_period=5e-4,
        duration=DURATION,
        violation=-0.1 if sampled else 1e6,
    )


@pytest.mark.parametrize(
    "sampled, status, code, loop",
    [
        (False, "designed_continuous", 3, "continuous-time (23) alone"),
        (True, "designed", 0, "sampled-data, t in [0, duration]"),
    ],
)
@pytest.mark.slow  # about a second or more: out of the quick subset
def test_gains_certified_for_a_loop_are_written_and_the_record_names_that_loop(
    tmp_path, monkeypatch, sampled, status, code, loop
):
    """With every trial's certificate standing in (continuous-time links held; the sampled-data one held or not):
    the chosen gains are written, the exit code is 0 only for the sampled-data loop, and design.json says which
    loop the certificate covers, with the tube per axis in m and rad."""
    from stewart.certify import envelope

    monkeypatch.setattr(envelope, "certify_scenario", lambda *args, **kw: _stand_in_certificate(sampled))
    out = tmp_path / "out"
    res = runner.invoke(
        app,
        [
            "design",
            str(_sine_file(tmp_path)),
            "--controller",
            "AC",
            "--out",
            str(out),
            "--trials",
            "2",
            "--draws",
            "0",
            "--workers",
            "1",
            "--objective",
            "max",
            "--no-progress",
        ],
    )
    assert res.exit_code == code, res.output
    rec = json.loads((out / "design.json").read_text())
    assert rec["status"] == status and rec["certificate"]["loop"] == loop
    assert rec["certificate"]["radius"]["X"] == {"value": 0.01, "unit": "m"}
    assert rec["certificate"]["radius"]["delta"] == {"value": 0.01, "unit": "rad"}
    assert rec["objectives"] == list(TRACKING_OBJECTIVES["max"]) and rec["trials_feasible"] == 2
    chosen = rec["chosen"]
    # the chosen trial has the smallest worst-axis error counted in its tolerance (unit-free: m and rad never summed)
    score = max(chosen["axes"][a]["max_abs"] / t for a, t in zip(AXES, rec["tolerance"]["values"]))
    assert chosen["error_in_tolerances"] == pytest.approx(score, rel=1e-12)
    lines = (out / "trials.csv").read_text().splitlines()
    col = lines[0].split(",").index("error_in_tolerances")
    assert score == pytest.approx(min(float(line.split(",")[col]) for line in lines[1:]), rel=1e-12)
    designed = tomllib.loads((out / rec["designed_scenario"]).read_text())
    ac = next(c for c in designed["controller"] if c["name"] == "AC")
    assert ac["LP"] == [chosen["LP_trans"]] * 3 + [chosen["LP_rot"]] * 3
    assert f"trial {chosen['number']}: after 0 s, worst max error" in rec["verdict"]


def test_the_record_names_the_loop_a_real_envelope_covers(short_run):
    """certificate_record on stewart's own Envelope: refused at its assumptions (an actuator lag), nothing is covered
    and the link is named; with the continuous-time links holding and the sampled-data link failing, the
    continuous-time loop alone; with that link holding, the sampled-data loop over [0, duration]."""
    from stewart.certify.envelope import SAMPLED_LINK, Link, certify_scenario
    from stewart.design.tracking import certificate_record, continuous_violation

    sc, _ = short_run
    refused = certify_scenario(replace(sc, actuator_bandwidth=20.0), "AC")
    rec = certificate_record(refused)
    assert rec["loop"] is None and rec["failed_link"] == "assumptions" and "actuator.bandwidth" in rec["verdict"]
    assert continuous_violation(refused) > 0
    force = Link("force under the limit", True, -0.5, "")
    for holds, loop in ((False, "continuous-time (23) alone"), (True, "sampled-data, t in [0, duration]")):
        env = replace(
            refused,
            links=(force, Link(SAMPLED_LINK, holds, -0.2 if holds else 3.0, "")),
            certified=holds,
            continuous_certified=True,
            radius=np.full(6, 0.01),
            sampled=object() if holds else None,
        )
        rec = certificate_record(env)
        assert rec["loop"] == loop and rec["radius"]["beta"] == {"value": 0.01, "unit": "rad"}
        assert continuous_violation(env) == (-0.5 if not holds else env.violation)


@pytest.mark.slow
def test_a_tiny_seeded_design_gives_the_same_record_twice_with_per_axis_objectives(tmp_path, monkeypatch):
    """One trial of AC along the sine, seeded, run twice into the same folder (the study removed between): the
    same design.json bytes. The record keeps m and rad apart per axis, says which loop the certificate covers (or
    names the failing link where none is certified) and, with a 1 um / 1 urad tolerance, that the runs never settle."""
    # the trials' proofs at a small budget (a looser certificate, the same record): what is tested is the
    # record, and every outcome is checked for its consistency below
    monkeypatch.setattr(design_tracking, "TRIAL_BUDGET", {"max_leaves": 16})
    path = _sine_file(tmp_path, tolerance=[1e-6] * 6)
    out = tmp_path / "out"
    args = [
        "design",
        str(path),
        "--controller",
        "AC",
        "--out",
        str(out),
        "--trials",
        "1",
        "--draws",
        "0",
        "--seed",
        "3",
        "--workers",
        "1",
        "--transient",
        "0.01",
        "--no-progress",
        "--force",
    ]
    records = []
    for _ in range(2):
        res = runner.invoke(app, args)
        assert res.exit_code in (0, 3), res.output
        records.append((out / "design.json").read_bytes())
        (tmp_path / "out.optuna.db").unlink()
    assert records[0] == records[1]
    rec = json.loads(records[0])
    assert rec["objective"] == "rms" and rec["objectives"] == list(TRACKING_OBJECTIVES["rms"])
    assert rec["transient_s"] == 0.01 and rec["reference"]["type"] == "sine"
    assert rec["tolerance"]["units"] == list(AXIS_UNITS) and rec["tolerance"]["values"] == [1e-6] * 6
    assert (res.exit_code == 0) == (rec["status"] == "designed")
    cert = rec["certificate"]
    if rec["status"] in ("designed", "designed_continuous"):
        loops = {
            "designed": ("sampled-data, t in [0, duration]", "sampled-data, every t >= 0"),
            "designed_continuous": ("continuous-time (23) alone",),
        }
        assert cert["loop"] in loops[rec["status"]] and cert["force_bound_N"] < rec["force_limit"]
        assert [cert["radius"][a]["unit"] for a in AXES] == list(AXIS_UNITS)
        assert (out / rec["designed_scenario"]).exists()
        row = rec["chosen"]
    else:  # nothing certified: no gains written, the closest trial's failing link named
        assert rec["status"] in ("infeasible", "not_recertified") and rec["designed_scenario"] is None
        row = rec["chosen"] or rec["closest"]
        assert row["failed_link"] in rec["verdict"] or rec["status"] == "not_recertified"
    assert [row["axes"][a]["unit"] for a in AXES] == list(AXIS_UNITS)
    for a, u in zip(AXES, AXIS_UNITS):
        assert row[f"rms_{a}_{u}"] == row["axes"][a]["rms"] <= row[f"max_{a}_{u}"]
    assert row["settled"] is False and row["settling_time_s"] is None
    assert "settles by" not in rec["verdict"]
    head = (out / "trials.csv").read_text().splitlines()
    cols = head[0].split(",")
    assert "rms_X_m" in cols and "max_delta_rad" in cols and "settling_time_s" in cols
    settled = [line.split(",")[cols.index("settled")] for line in head[1:]]
    times = [line.split(",")[cols.index("settling_time_s")] for line in head[1:]]
    assert settled == ["false"] and times == [""]  # never a settling time for a run that never settles
