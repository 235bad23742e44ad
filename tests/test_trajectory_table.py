"""Reference tables: CSV and Parquet files read back and interpolated by a not-a-knot cubic
spline, against the smooth motion they were sampled from; and every way a file can be refused."""

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from stewart.errors import ValidationError
from stewart.io.output import write_table
from stewart.trajectory import AXES, Sine, Table, reference_from_dict

SINE = Sine(offset=[0.1, -0.2, 0.05, 0.02, -0.03, 0.4], amplitude=[0.3, 0.2, 0.1, 0.15, 0.1, 0.2],
            omega=[2.0, 1.5, 3.0, 2.5, 1.0, 2.0], phase=[0.0, 0.3, -1.0, 2.0, 0.5, -0.2])


def write_csv(path, columns: dict, cells: dict | None = None):
    """A CSV file of ``columns`` (name -> values), floats in their exact repr; ``cells`` overrides
    single cells as text: {(row, name): "nan"}."""
    names = list(columns)
    rows = [[repr(float(columns[n][i])) for n in names] for i in range(len(columns[names[0]]))]
    for (i, n), text in (cells or {}).items():
        rows[i][names.index(n)] = text
    path.write_text("\n".join([",".join(names)] + [",".join(r) for r in rows]) + "\n")
    return path


def sampled(t, prefix=""):
    """Columns t and the six pose columns of SINE sampled at ``t``."""
    q = SINE.evaluate(t)[0]
    return {"t": np.asarray(t, float)} | {f"{prefix}{a}": q[:, j] for j, a in enumerate(AXES)}


def write(tmp_path, fmt, columns, name="ref"):
    path = tmp_path / f"{name}.{fmt}"
    if fmt == "csv":
        return write_csv(path, columns)
    pq.write_table(pa.table(columns), path)
    return path


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
@pytest.mark.parametrize("prefix", ["", "qd_"], ids=["plain-names", "qd-names"])
def test_table_reproduces_the_motion_it_was_sampled_from(tmp_path, fmt, prefix):
    knots = np.linspace(0.0, 4.0, 201)  # h = 0.02 s
    columns = sampled(knots, prefix)
    if prefix:  # as a run's result table: other columns beside the qd_ ones
        columns = {"t": columns["t"], "e_X": np.zeros(201)} | {k: v for k, v in columns.items() if k != "t"}
    table = Table.from_file(write(tmp_path, fmt, columns))
    assert table.describe() == {"type": "table", "file": str(tmp_path / f"ref.{fmt}"), "rows": 201}
    assert np.array_equal(table.t, knots) and np.array_equal(table.pose, SINE.evaluate(knots)[0])  # exact round trip
    # Error bounds of a cubic spline with spacing h (Hall & Meyer, for the clamped spline):
    # (5/384) h^4 M4, h^3 M4 / 24 and (3/8) h^2 M4 in q, q', q'', with M4 = max |q''''| = max A w^4.
    # Inside, the not-a-knot spline is within them; its two end intervals carry a few times the
    # clamped constants (the end condition is a cubic's, not the true slope), so there the test
    # allows 10 times.
    h, M4 = 0.02, np.max(np.abs(SINE.amplitude) * SINE.omega**4)
    bounds = [5 / 384 * h**4 * M4, h**3 / 24 * M4, 3 / 8 * h**2 * M4]
    t = np.linspace(0.0, 4.0, 4001)  # 20 points per interval: midpoints included
    inner = (t > 0.2) & (t < 3.8)
    for got, want, bound in zip(table.evaluate(t), SINE.evaluate(t), bounds):
        err = np.max(np.abs(got - want), axis=1)
        assert np.max(err[inner]) <= bound and np.max(err) <= 10 * bound
    assert np.max(np.abs(table.evaluate(knots)[0] - table.pose)) < 1e-15  # it interpolates


def test_not_a_knot_reproduces_a_cubic_exactly():
    # not-a-knot assumes nothing at the ends, so any cubic is its own spline (clamped with zero
    # slopes or natural with zero curvature would bend it near the ends)
    knots = np.linspace(-0.5, 2.0, 7)
    c = np.array([[0.1, -0.2, 0.3, 0.05, 0.0, 1.0], [1.0, 0.5, -0.2, 0.3, 0.1, -1.0],
                  [-0.7, 0.2, 0.0, 0.4, 0.3, 0.2], [0.25, -0.1, 0.05, 0.2, -0.3, 0.1]])
    def cubic(t):
        return c[0] + t[:, None] * (c[1] + t[:, None] * (c[2] + t[:, None] * c[3]))
    def cubic_dot(t):
        return c[1] + t[:, None] * (2 * c[2] + 3 * t[:, None] * c[3])
    def cubic_ddot(t):
        return 2 * c[2] + 6 * t[:, None] * c[3]
    table = Table("cubic", knots, cubic(knots))
    t = np.linspace(-0.5, 2.0, 101)
    for got, want in zip(table.evaluate(t), (cubic(t), cubic_dot(t), cubic_ddot(t))):
        assert np.max(np.abs(got - want)) < 1e-12


def test_table_refuses_times_outside_its_span():
    table = Table("x", np.linspace(0.0, 2.0, 5), np.zeros((5, 6)))
    table.evaluate([0.0, 2.0 * (1 + 1e-12)])  # t_k = k T_c may overshoot the end by rounding
    for t in (2.01, -0.01):
        with pytest.raises(ValidationError) as info:
            table.evaluate([1.0, t])
        assert info.value.field == "t" and "span [0, 2]" in str(info.value)


# ---------------------------------------------------------------- files refused, by column

GOOD = {"t": np.linspace(0.0, 1.0, 6)} | {a: np.linspace(0.0, 0.1, 6) for a in AXES}


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
@pytest.mark.parametrize("change, field, words", [
    (lambda c: c | {"t": np.array([0.0, 0.2, 0.4, 0.3, 0.8, 1.0])}, "t", "strictly increasing"),
    (lambda c: c | {"t": np.array([0.0, 0.2, 0.2, 0.6, 0.8, 1.0])}, "t", "strictly increasing"),
    (lambda c: c | {"t": np.array([0.0, 0.2, np.inf, 0.6, 0.8, 1.0])}, "t", "finite times"),
    (lambda c: c | {"gamma": np.array([0.0, 0.1, np.nan, 0.1, 0.1, 0.1])}, "gamma", "data row 3"),
    (lambda c: c | {"Z": np.array([0.0, 0.1, 0.1, 0.1, 0.1, -np.inf])}, "Z", "finite values"),
    (lambda c: {k: v[:3] for k, v in c.items()}, "t", "at least 4 rows"),
    (lambda c: {k: v for k, v in c.items() if k != "delta"}, "delta", "column named delta or qd_delta"),
    (lambda c: c | {"qd_X": c["X"]}, "X", "not both X and qd_X"),
], ids=["not-increasing", "repeated-time", "inf-time", "nan-pose", "inf-pose", "three-rows", "missing-column",
        "two-X-columns"])
def test_table_file_refused_naming_the_column(tmp_path, fmt, change, field, words):
    path = write(tmp_path, fmt, change(dict(GOOD)))
    with pytest.raises(ValidationError) as info:
        Table.from_file(path)
    assert info.value.field == field and info.value.source == str(path) and words in str(info.value)
    # the same file named by a scenario: the error names the scenario's key and still says why
    with pytest.raises(ValidationError) as info:
        reference_from_dict({"type": "table", "file": path.name}, source="s.toml", base_dir=tmp_path, duration=1.0)
    assert info.value.field == "task.reference.file" and info.value.value == path.name
    assert str(info.value).startswith("s.toml: task.reference.file = ") and words in str(info.value)


@pytest.mark.parametrize("cell, words", [("", "data row 2"), ("nan", "data row 2"), ("abc", "CSV table of numbers")])
def test_csv_cells_that_are_not_numbers(tmp_path, cell, words):
    path = write_csv(tmp_path / "ref.csv", GOOD, {(1, "beta"): cell})
    with pytest.raises(ValidationError) as info:
        Table.from_file(path)
    assert words in str(info.value)
    assert info.value.field == ("beta" if cell in ("", "nan") else "path")


def test_parquet_text_column_and_null_refused(tmp_path):
    path = tmp_path / "text.parquet"
    pq.write_table(pa.table(GOOD | {"Y": pa.array(["a"] * 6)}), path)
    with pytest.raises(ValidationError) as info:
        Table.from_file(path)
    assert info.value.field == "Y" and "a column of numbers" in str(info.value)
    pq.write_table(pa.table(GOOD | {"Y": pa.array([0.0, None, 0.1, 0.1, 0.1, 0.1])}), path)
    with pytest.raises(ValidationError) as info:
        Table.from_file(path)
    assert info.value.field == "Y" and "data row 2" in str(info.value)


def test_unreadable_files_refused(tmp_path):
    (tmp_path / "ref.txt").write_text("t,X\n")
    (tmp_path / "broken.parquet").write_bytes(b"not parquet at all")
    (tmp_path / "folder.csv").mkdir()
    (tmp_path / "empty.csv").write_text("")
    for name, words in (("ref.txt", "ending in .csv or .parquet"), ("missing.csv", "an existing table file"),
                        ("broken.parquet", "a Parquet table"), ("folder.csv", "a regular table file"),
                        ("empty.csv", "CSV table")):
        with pytest.raises(ValidationError) as info:
            Table.from_file(tmp_path / name)
        assert info.value.field == "path" and words in str(info.value), name


def test_scenario_table_path_is_relative_to_the_scenario_folder(tmp_path, monkeypatch):
    folder = tmp_path / "scenarios"
    folder.mkdir()
    write_table(sampled(np.linspace(0.0, 4.0, 41), "qd_"), folder / "run.csv")  # stewart's own CSV writer
    monkeypatch.chdir(tmp_path)  # not the scenario's folder
    ref = reference_from_dict({"type": "table", "file": "run.csv"}, source="s.toml", base_dir=folder, duration=4.0)
    assert isinstance(ref, Table) and ref.describe()["rows"] == 41 and ref.span == (0.0, 4.0)
    absolute = reference_from_dict({"type": "table", "file": str(folder / "run.csv")}, source=None, base_dir=None,
                                   duration=4.0)
    assert np.array_equal(absolute.evaluate([1.23])[0], ref.evaluate([1.23])[0])
    with pytest.raises(ValidationError) as info:  # resolved against base_dir, not the working directory
        reference_from_dict({"type": "table", "file": "scenarios/run.csv"}, source="s.toml", base_dir=folder,
                            duration=4.0)
    assert info.value.field == "task.reference.file" and "an existing table file" in str(info.value)


@pytest.mark.parametrize("t0, t1, duration", [(0.0, 3.0, 4.0), (0.1, 4.0, 4.0), (0.0, 4.0 - 1e-6, 4.0)])
def test_scenario_table_must_span_the_run(tmp_path, t0, t1, duration):
    path = write_csv(tmp_path / "short.csv", sampled(np.linspace(t0, t1, 11)))
    with pytest.raises(ValidationError) as info:
        reference_from_dict({"type": "table", "file": str(path)}, source="s.toml", base_dir=None, duration=duration)
    assert info.value.field == "task.reference.file" and f"spanning the run [0, {duration:g}] s" in str(info.value)
    if t0 == 0.0:  # the same table serves a run it covers: one of its own length, or shorter
        for shorter in (t1, t1 / 2):
            reference_from_dict({"type": "table", "file": str(path)}, source="s.toml", base_dir=None,
                                duration=shorter)


def test_table_constructor_checks_its_arrays():
    with pytest.raises(ValidationError) as info:
        Table("x", np.arange(5.0), np.zeros((4, 6)))
    assert info.value.field == "pose"
    with pytest.raises(ValidationError) as info:
        Table("x", np.arange(5.0), np.full((5, 6), np.nan))
    assert info.value.field == "pose[:, 0]"
    table = Table("x", np.arange(5.0), np.zeros((5, 6)))
    with pytest.raises(ValueError):
        table.t[0] = 1.0  # read-only: the spline was built from these


@pytest.mark.parametrize("rows", [4, 5, 300])
def test_the_c_cores_spline_is_scipys_bit_for_bit(rows):
    """Table.compute evaluates the spline by the C core's stewart_spline_rows (what an exported controller runs
    on board); scipy's PPoly, an independent implementation, gives the same bits at random times, at every row
    (the interval boundaries) and at both ends, where the times are clipped."""
    rng = np.random.default_rng(rows)
    t = np.concatenate([[0.0], np.sort(rng.uniform(0.0, 10.0, rows - 2)), [10.0]])
    table = Table("rows", t, rng.normal(size=(rows, 6)))
    at = np.concatenate([rng.uniform(0.0, 10.0, 2000), t, np.nextafter(t[1:-1], -np.inf)])
    got = table.compute(at)
    spline = table._spline
    for nu in range(3):
        np.testing.assert_array_equal(got[nu], spline(at, nu))
    slack = 1e-9 * 10.0 / 2  # within the span's rounding slack: clipped to the end row, not extrapolated
    ends = table.compute(np.array([-slack, 10.0 + slack]))
    for nu in range(3):
        np.testing.assert_array_equal(ends[nu], spline(np.array([0.0, 10.0]), nu))
    breaks, coeffs = table.c_params
    assert breaks.flags.c_contiguous and coeffs.shape == (4, rows - 1, 6) and coeffs.flags.c_contiguous
