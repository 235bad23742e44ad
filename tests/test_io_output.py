"""Result tables carry their units and the run's metadata (Parquet, MATLAB), stay plain (CSV) and
byte-stable; `stewart run` writes them and prints a summary whose columns name their units."""

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from scipy.io import loadmat

from stewart.errors import ValidationError
from stewart.io.output import METADATA_KEY, column_unit, write_table
from stewart.simulation.simulator import table_columns

ROOT = Path(__file__).resolve().parents[1]

#: The unit of every column of a result table, written out by hand.
EXPECTED_UNITS = {"t": "s", "cond_J": "1"}
for _a, _pose, _rate in zip(("X", "Y", "Z", "beta", "gamma", "delta"), ["m"] * 3 + ["rad"] * 3,
                            ["m/s"] * 3 + ["rad/s"] * 3):
    EXPECTED_UNITS |= {f"e_{_a}": _pose, f"q_{_a}": _pose, f"qd_{_a}": _pose, f"qdot_{_a}": _rate,
                       f"qd_dot_{_a}": _rate}
for _i in range(1, 7):
    EXPECTED_UNITS |= {f"tau_{_i}": "N", f"tau_cmd_{_i}": "N", f"L_{_i}": "m", f"Ldot_{_i}": "m/s"}
for _k in range(1, 4):
    EXPECTED_UNITS[f"phi_hat_{_k}"] = "kg"

META = {"scenario": "paper", "controller": "AC", "status": "completed", "control_period_s": 5e-4,
        "force_limit_N": 5e5, "reference": {"type": "setpoint", "qd": [0.3, 0.2, 0.6, 0.2, 0.5, 1.0]},
        "stewart_version": "0.1.0"}


def _table(rows: int = 50) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(7)
    return {c: rng.normal(size=rows) for c in table_columns()}


def test_column_unit_of_every_table_column():
    assert set(table_columns()) <= set(EXPECTED_UNITS)
    for name, unit in EXPECTED_UNITS.items():
        assert column_unit(name) == unit, name


@pytest.mark.parametrize("name", ["tau_7", "tau_0", "phi_hat_4", "L_10", "e_x", "q_Beta", "qdot_", "e_X_extra",
                                  "T", "cond_j", "", "my_column"])
def test_column_unit_of_an_unknown_column_is_empty(name):
    assert column_unit(name) == ""


def test_parquet_carries_units_and_metadata_and_is_byte_stable(tmp_path):
    table = _table()
    table["plugin_state"] = np.arange(50.0)  # a column of unknown unit is written, with unit ""
    a = write_table(table, tmp_path / "a.parquet", "parquet", metadata=META)
    reordered = dict(reversed(list(META.items())))  # the same facts in another order: the same bytes
    b = write_table(table, tmp_path / "b.parquet", "parquet", metadata=reordered)
    assert a.read_bytes() == b.read_bytes()
    back = pq.read_table(a)
    assert back.column_names == list(table)
    for name in table:
        np.testing.assert_array_equal(back.column(name).to_numpy(), table[name])
        assert back.schema.field(name).metadata == {b"unit": column_unit(name).encode()}
    assert back.schema.field("e_beta").metadata[b"unit"] == b"rad"
    text = back.schema.metadata[METADATA_KEY.encode()].decode()
    assert json.loads(text) == META
    assert text == json.dumps(META, sort_keys=True, separators=(",", ":"))
    bare = pq.read_table(write_table(table, tmp_path / "c.parquet", "parquet"))
    assert bare.schema.metadata is None or METADATA_KEY.encode() not in bare.schema.metadata
    assert bare.schema.field("tau_1").metadata == {b"unit": b"N"}


def test_mat_carries_units_and_metadata_and_is_byte_stable(tmp_path):
    table = _table()
    a = write_table(table, tmp_path / "a.mat", "mat", metadata=META)
    b = write_table(table, tmp_path / "b.mat", "mat", metadata=dict(reversed(list(META.items()))))
    assert a.read_bytes() == b.read_bytes()
    m = loadmat(a, simplify_cells=True)
    assert list(m["columns"]) == list(table)
    assert list(m["units"]) == [EXPECTED_UNITS[c] for c in table]
    assert json.loads(m["metadata"]) == META
    raw = loadmat(a)  # without simplify_cells: a column cell array, and a char row
    assert raw["units"].shape == (len(table), 1) and raw["units"][4, 0][0] == "rad"  # e_beta
    assert json.loads(raw["metadata"][0]) == META
    np.testing.assert_array_equal(raw["cond_J"][:, 0], table["cond_J"])
    assert "metadata" not in loadmat(write_table(table, tmp_path / "c.mat", "mat"))


def test_csv_stays_plain_header_and_numbers(tmp_path):
    table = _table(5)
    with_meta = write_table(table, tmp_path / "a.csv", "csv", metadata=META).read_bytes()
    assert with_meta == write_table(table, tmp_path / "b.csv", "csv").read_bytes()  # metadata: not in a CSV
    lines = with_meta.decode().splitlines()
    assert lines[0] == ",".join(table) and len(lines) == 6
    np.testing.assert_array_equal(np.loadtxt(tmp_path / "a.csv", delimiter=",", skiprows=1)[:, 0], table["t"])


@pytest.mark.parametrize("fmt", ["csv", "parquet", "mat"])
@pytest.mark.parametrize("bad", [["not", "a", "dict"], {"when": object()}, {"x": {1, 2}}])
def test_metadata_that_is_not_json_is_refused_before_writing(tmp_path, fmt, bad):
    with pytest.raises(ValidationError) as err:
        write_table(_table(3), tmp_path / f"t.{fmt}", fmt, metadata=bad)
    assert err.value.field == "metadata"
    assert not (tmp_path / f"t.{fmt}").exists()


def test_metadata_nan_becomes_null(tmp_path):
    path = write_table(_table(3), tmp_path / "t.parquet", "parquet", metadata={"bound": float("nan")})
    assert pq.read_schema(path).metadata[b"stewart"] == b'{"bound":null}'


def test_run_writes_units_and_metadata_and_prints_units(tmp_path):
    import tomllib

    import tomli_w
    from rich.console import Console

    from stewart.report.runner import RunOptions, run_scenario
    data = tomllib.loads((ROOT / "scenarios" / "paper.toml").read_text())
    data["task"]["duration"] = 0.05
    data["disturbance"] = []
    scenario = tmp_path / "s.toml"
    scenario.write_text(tomli_w.dumps(data))
    console = Console(record=True, width=200)
    summary = run_scenario(scenario, tmp_path / "out", RunOptions(fmt="parquet", controllers=("AC",)), console=console)
    printed = console.export_text()
    for header in ("settled [s]", "rms e [m]", "rms e [deg]", "max|e| [m]", "max|e| [deg]", "peak|tau| [N]",
                   "at limit [s]"):
        name, unit = header.split(" [")
        assert name in printed and f"[{unit}" in printed, printed  # a heading over its unit, two lines
    # the paper's maneuver: 0.6 m on Z, 1 rad on delta; 2 % of each
    words = " ".join(printed.split())  # the caption wraps at the console's width
    assert "X, Y, Z: 0.012 m" in words and "beta, gamma, delta: 1.15 deg" in words  # 0.02 rad, printed in degrees
    delta_row = next(line for line in printed.splitlines() if line.strip().startswith("│") and "AC" in line)
    assert f"{np.degrees(1.0):.3g}" in delta_row  # max|e| on delta at t = 0, 1 rad, shown as 57.3 deg
    np.testing.assert_allclose(summary["tolerance"], [0.012] * 3 + [0.02] * 3, rtol=1e-12)
    m = summary["runs"]["AC"]["metrics"]
    assert m["settling"]["tolerance"]["Z"] == pytest.approx(0.012) and m["tracking"]["transient"] == 0.0
    assert m["tracking"]["max_abs_translation_m"] == pytest.approx(0.6)  # |e_Z| at t = 0
    assert summary["units"]["qdot_gamma"] == "rad/s" and summary["units"]["tau_cmd_2"] == "N"
    tab = pq.read_table(tmp_path / "out" / "AC.parquet")
    assert tab.schema.field("e_Z").metadata == {b"unit": b"m"}
    meta = json.loads(tab.schema.metadata[b"stewart"])
    assert meta["scenario"] == "paper" and meta["controller"] == "AC" and meta["status"] == "completed"
    assert meta["control_period_s"] == 5e-4 and meta["force_limit_N"] == 5e5
    assert meta["reference"]["qd"] == [0.3, 0.2, 0.6, 0.2, 0.5, 1.0] and meta["stewart_version"]
    assert meta["tracking"] == {"transient_s": 0.0, "axes": m["tracking"]["axes"]}
    assert meta["tracking"]["axes"]["Z"]["max_abs"] == pytest.approx(0.6) and meta["tracking"]["axes"]["Z"]["unit"] == "m"


def test_a_run_on_a_reference_is_judged_by_its_error_after_the_transient_not_by_settling(tmp_path):
    """A moving reference has no end pose to settle to: ``stewart run`` leaves settling out and reports the
    worst axis's max |e| after the transient over its tolerance, recomputed here from the written table."""
    import tomllib

    import tomli_w
    from rich.console import Console

    from stewart.report.runner import RunOptions, run_scenario
    data = tomllib.loads((ROOT / "scenarios" / "simulator.toml").read_text())
    data["plant"]["file"] = str(ROOT / "scenarios" / "platforms" / "simulator.toml")
    data["task"].update(duration=0.4, transient=0.1)
    data["task"]["tolerance"] = [1e-7, 2e-7, 3e-7, 1e-6, 2e-6, 3e-6]
    scenario = tmp_path / "s.toml"
    scenario.write_text(tomli_w.dumps(data))
    console = Console(record=True, width=200)
    summary = run_scenario(scenario, tmp_path / "out", RunOptions(fmt="parquet", controllers=("AC",)), console=console)
    words = " ".join(console.export_text().split())
    assert "e/tol" in words and "settled" not in words and "no end pose to settle to" in words
    m = summary["runs"]["AC"]["metrics"]
    assert summary["tracking"] is True and "settling" not in m
    tab = pq.read_table(tmp_path / "out" / "AC.parquet").to_pydict()
    t = np.asarray(tab["t"])
    after = t - t[0] >= 0.1
    peak = np.array([np.abs(np.asarray(tab[f"e_{a}"]))[after].max() for a in ("X", "Y", "Z", "beta", "gamma", "delta")])
    ratio = np.max(peak / np.array(data["task"]["tolerance"]))
    assert m["tracking"]["over_tolerance"] == pytest.approx(ratio, rel=1e-12)
    assert m["tracking"]["within_tolerance"] is bool(ratio < 1)


def test_a_moving_reference_measures_the_maneuver_along_its_samples():
    from types import SimpleNamespace

    from stewart.analysis.metrics import maneuver_tolerance
    from stewart.report.runner import _desired_path

    class Circle:  # q_d(t): a 0.1 m circle in X, Y and a 0.3 rad swing in gamma, starting at q0
        constant = False

        def evaluate(self, t):
            w = 2 * np.pi * np.asarray(t)
            qd = np.zeros((t.size, 6))
            qd[:, 0], qd[:, 1], qd[:, 2], qd[:, 4] = 0.1 * (np.cos(w) - 1), 0.1 * np.sin(w), 1.0, 0.3 * np.sin(w)
            return qd, np.zeros_like(qd), np.zeros_like(qd)

    q0 = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    sc = SimpleNamespace(q0=q0, qd=q0.copy(), reference=Circle(), tracking=True, n_steps=1000, control_period=1e-3)
    path = _desired_path(sc)
    assert path.shape == (1001, 6)
    # the farthest sample: X = -0.2 m at t = 0.5 s, gamma = +-0.3 rad at t = 0.25, 0.75 s
    np.testing.assert_allclose(maneuver_tolerance(q0, path), [0.004] * 3 + [0.006] * 3, rtol=1e-9)
    # a set point: q0 to qd, as before
    sp = SimpleNamespace(q0=q0, qd=q0 + [0.5, 0, 0, 0, 0, 0.25], reference=None, tracking=False)
    np.testing.assert_allclose(maneuver_tolerance(q0, _desired_path(sp)), [0.01] * 3 + [0.005] * 3, rtol=1e-12)
