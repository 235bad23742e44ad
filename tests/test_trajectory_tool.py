"""A tool point: the top's reference from the point's, against finite differences and the point's kinematics, and
a run whose point follows the motion the scenario gives for it."""

import tomllib
from pathlib import Path

import numpy as np
import pytest

from stewart.errors import ValidationError
from stewart.kinematics.rotation import rotation
from stewart.simulation import scenario_from_dict, simulate
from stewart.trajectory import Demo, Sine
from stewart.trajectory.tool import ToolPoint, frame_pose, point_error

ROOT = Path(__file__).resolve().parents[1]
EYE = np.array([0.2, -0.1, 0.5])  # [m]: half a metre above the top, a little forward
MOTION = Sine(offset=[0.01, 0.0, 0.02, 0.01, -0.02, 0.03], amplitude=[0.02, 0.01, 0.05, 0.05, 0.08, 0.03],
              omega=[1.0, 2.0, 3.1, 1.3, 2.5, 0.7], phase=[0.1, 0.2, 0.3, 0.4, 0.5, 0.6])


def test_the_point_of_the_top_s_reference_is_where_the_point_s_reference_puts_it():
    ref = ToolPoint(MOTION, EYE)
    t = np.linspace(0.0, 3.0, 31)
    q, _, _ = ref.evaluate(t)
    pt, _, _ = MOTION.evaluate(t)
    for k in range(t.size):
        np.testing.assert_allclose(q[k, :3] + rotation(q[k, 3:]) @ EYE, pt[k, :3], atol=1e-14)
        np.testing.assert_array_equal(q[k, 3:], pt[k, 3:])


def test_its_rates_are_the_derivatives_of_its_poses():
    ref = ToolPoint(MOTION, EYE)
    t = np.linspace(0.1, 2.9, 15)
    h = 1e-5
    q, q1, q2 = ref.evaluate(t)
    (qp, q1p, _), (qm, q1m, _) = ref.evaluate(t + h), ref.evaluate(t - h)
    np.testing.assert_allclose(q1, (qp - qm) / (2 * h), rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(q2, (q1p - q1m) / (2 * h), rtol=1e-6, atol=1e-8)


def test_a_pose_and_an_error_of_the_point():
    pose = np.array([0.1, 0.2, 0.3, 0.2, -0.1, 0.4])
    top = frame_pose(pose, EYE)
    np.testing.assert_allclose(top[:3] + rotation(top[3:]) @ EYE, pose[:3], atol=1e-15)
    q = np.array([top, top + [0.0, 0.0, 0.0, 0.01, 0.0, 0.0]])
    err = point_error(q, np.array([top, top]), EYE)
    assert np.all(err[0] == 0) and np.allclose(err[1], rotation(q[1, 3:]) @ EYE - rotation(top[3:]) @ EYE)
    with pytest.raises(ValidationError) as e:
        ToolPoint(MOTION, [0.0, 1.0])
    assert e.value.field == "point"


def test_a_run_whose_eye_point_follows_the_heave_and_pitch():
    """The shipped simulator's motion given for an eye point 0.5 m above the top: the top moves so that the eye
    follows it; the run's summary reports the eye's errors, which the table's q and q_d give again."""
    from rich.console import Console

    from stewart.report.runner import RunOptions, run_scenario
    data = tomllib.loads((ROOT / "scenarios" / "simulator.toml").read_text())
    data["plant"]["file"] = str(ROOT / "scenarios" / "platforms" / "simulator.toml")
    data["task"].pop("q0")
    data["task"].update(duration=1.0, transient=0.2, tool_point=[0.0, 0.0, 0.5])
    data["task"]["reference"]["offset"][2] = 0.5  # the eye is 0.5 m above the top at home
    sc = scenario_from_dict(data)
    assert sc.tool_point.tolist() == [0.0, 0.0, 0.5] and sc.reference_description["type"] == "tool_point"
    res = simulate(sc, "AC")
    assert res.status == "completed"
    eye = res.qd[:, :3] + np.array([rotation(th) @ [0.0, 0.0, 0.5] for th in res.qd[:, 3:]])
    given = sc.reference.inner.evaluate(res.t)[0][:, :3]
    np.testing.assert_allclose(eye, given, atol=1e-14)  # the desired top puts the eye on the scenario's motion
    assert np.abs(res.qd[:, 0]).max() > 1e-3  # pitching moves the top along X to hold the eye's X
    import tempfile

    import tomli_w
    with tempfile.TemporaryDirectory() as tmp:
        scenario = Path(tmp) / "s.toml"
        scenario.write_text(tomli_w.dumps(data))
        summary = run_scenario(scenario, Path(tmp) / "out", RunOptions(controllers=("AC",)), console=Console(quiet=True))
    tool = summary["runs"]["AC"]["metrics"]["tool_point"]
    err = point_error(res.q, res.qd, [0.0, 0.0, 0.5])
    after = res.t >= 0.2
    assert tool["point"] == [0.0, 0.0, 0.5]
    assert tool["axes"]["Z"]["max_abs"] == pytest.approx(np.abs(err[after, 2]).max(), rel=1e-12)
    assert tool["axes"]["gamma"]["max_abs"] == pytest.approx(np.abs(res.q[after, 4] - res.qd[after, 4]).max(), rel=1e-12)


def test_a_campaign_row_carries_the_tool_points_errors(tmp_path):
    """A campaign's run with a tool point has its position's RMS and max |e| in ``tool_*`` columns, the numbers
    the table's q and q_d give through point_error."""
    import tomli_w
    from typer.testing import CliRunner

    from stewart.analysis.metrics import tracking_errors
    from stewart.campaign import read_runs
    from stewart.campaign.execute import tool_columns
    from stewart.cli import app
    data = tomllib.loads((ROOT / "scenarios" / "simulator.toml").read_text())
    data["plant"]["file"] = str(ROOT / "scenarios" / "platforms" / "simulator.toml")
    data["task"].pop("q0")
    data["task"].update(duration=0.5, transient=0.1, tool_point=[0.0, 0.0, 0.5])
    data["task"]["reference"]["offset"][2] = 0.5
    (tmp_path / "eye.toml").write_text(tomli_w.dumps(data))
    (tmp_path / "c.toml").write_text('base = "eye.toml"\ncontrollers = ["AC"]\nkeep = "all"\n'
                                     '[[axis]]\npath = "plant.actual.m_top"\nvalues = [800.0, 840.0]\n')
    res = CliRunner().invoke(app, ["sweep", str(tmp_path / "c.toml"), "--out", str(tmp_path / "out")])
    assert res.exit_code == 0, res.output
    rows = read_runs(tmp_path / "out").to_pylist()
    for row in rows:
        import pyarrow.parquet as pq
        table = pq.read_table(tmp_path / "out" / row["trajectory"]).to_pydict()
        q = np.column_stack([table[f"q_{a}"] for a in ("X", "Y", "Z", "beta", "gamma", "delta")])
        qd = np.column_stack([table[f"qd_{a}"] for a in ("X", "Y", "Z", "beta", "gamma", "delta")])
        E = np.column_stack([point_error(q, qd, [0.0, 0.0, 0.5]), q[:, 3:] - qd[:, 3:]])
        truth = tracking_errors(np.asarray(table["t"]), E, 0.1)["axes"]
        for col in tool_columns():
            kind, axis = col[len("tool_"):].rsplit("_", 2)[0], col.split("_")[-2]
            assert row[col] == pytest.approx(truth[axis][kind], rel=1e-12), col
        assert row["tool_max_abs_Z_m"] != row["max_abs_Z_m"]  # the eye's error is not the top's


@pytest.mark.parametrize("inner", [MOTION, Demo(ramp=0.4)], ids=["sine", "demo"])
def test_the_tool_point_in_c_is_its_numpy_form_to_rounding(inner):
    """The C core turns the point's motion into the top's (as an exported controller does on board); the NumPy
    form through point_terms is the oracle."""
    ref = ToolPoint(inner, EYE)
    t = np.linspace(0.0, 4.0, 801)
    got, want = ref.evaluate(t), ref.numpy_motion(t)
    for g, w in zip(got, want):
        np.testing.assert_allclose(g, w, rtol=0, atol=8 * np.finfo(float).eps * np.max(np.abs(w)))
    assert np.max(np.abs(got[2][:, :3] - inner.evaluate(t)[2][:, :3])) > 1e-3  # the point's terms are there
