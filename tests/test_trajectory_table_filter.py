"""A reference table's zero-phase low-pass (``cutoff``) against the Butterworth filter's closed-form gain,
and the warning when a table's q_d'' peak (the feedforward's) comes from its high frequencies."""

import numpy as np
import pytest

from stewart.errors import ValidationError
from stewart.io.output import write_table
from stewart.trajectory import AXES, Table, reference_from_dict
from stewart.trajectory.table import low_pass

H = 1e-3  # [s]: rows at 1 kHz
T = np.arange(0.0, 10.0 + H / 2, H)


def heave_and_pitch(t):
    """A 0.1 m heave at 0.5 Hz and a 5 deg pitch at 0.2 Hz, shape (n, 6) [m, rad]."""
    pose = np.zeros((t.size, 6))
    pose[:, 2] = 0.1 * np.sin(np.pi * t)
    pose[:, 4] = np.radians(5.0) * np.sin(0.4 * np.pi * t)
    return pose


@pytest.mark.parametrize(("f_over_fc", "order"), [(1.0, 2), (0.5, 2), (2.0, 3), (1.0, 1)])
def test_low_pass_has_the_butterworth_gain_squared_and_no_phase(f_over_fc, order):
    """Forwards and backwards, a sine's amplitude is scaled by |H(f)|^2 and its phase is untouched (away
    from the ends, where the start-up has died out). The digital Butterworth filter is the analog one
    through the bilinear transform warped at fc: |H|^2 = 1 / (1 + (tan(pi f / fs) / tan(pi fc / fs))^(2 n))."""
    fc = 20.0
    f = f_over_fc * fc
    x = np.sin(2 * np.pi * f * T + 0.3)
    pose = np.column_stack([x * (j + 1) for j in range(6)])
    out = low_pass(T, pose, fc, order, "test")
    gain = 1.0 / (1.0 + (np.tan(np.pi * f * H) / np.tan(np.pi * fc * H)) ** (2 * order))
    inner = (T > 2.0) & (T < 8.0)
    for j in range(6):
        np.testing.assert_allclose(out[inner, j], gain * pose[inner, j], atol=1e-9 * (j + 1))


def test_a_noisy_table_warns_and_its_cutoff_brings_the_feedforward_back():
    clean = heave_and_pitch(T)
    assert Table("clean", T, clean).high_frequency_warning() is None
    rng = np.random.default_rng(7)
    noisy = clean + rng.normal(0.0, 2e-4, clean.shape) * np.r_[1.0, 1.0, 1.0, 0.0, 0.0, 0.0]  # 0.2 mm of noise
    raw = Table("rec.csv", T, noisy)
    text = raw.high_frequency_warning()
    assert text is not None and "rec.csv" in text and "m/s^2" in text and "cutoff [Hz]" in text
    t = np.linspace(1.0, 9.0, 8001)
    peak_raw = np.abs(raw.evaluate(t)[2][:, 2]).max()
    assert peak_raw > 100.0  # the spline's q_d'' of the noise: what the feedforward would command
    filtered = Table("rec.csv", T, noisy, cutoff=5.0)
    assert filtered.high_frequency_warning() is None  # the user's cutoff is their statement
    assert np.array_equal(filtered.pose, noisy) and not np.array_equal(filtered.filtered, noisy)
    qdd = filtered.evaluate(t)[2]
    true = 0.1 * np.pi**2  # the heave's |q_d''| peak, closed form
    assert abs(np.abs(qdd[:, 2]).max() - true) < 0.05 * true
    assert filtered.describe() == {"type": "table", "file": "rec.csv", "rows": T.size, "cutoff_hz": 5.0,
                                   "filter_order": 2, "filter": "zero-phase Butterworth"}


@pytest.mark.parametrize(("rows_per_period", "warns"), [(16, False), (8, False), (4, True)])
def test_the_check_tells_a_coarse_table_from_a_fine_one(rows_per_period, warns):
    t = np.arange(0.0, 10.0 + 1e-9, 2.0 / rows_per_period)  # the heave's 2 s period
    pose = np.zeros((t.size, 6))
    pose[:, 2] = 0.1 * np.sin(np.pi * t)
    assert (Table("c", t, pose).high_frequency_warning() is not None) is warns


def test_uneven_rows_are_resampled_for_the_check_and_refused_by_a_filter():
    rng = np.random.default_rng(3)
    t = np.sort(np.concatenate([[0.0, 10.0], rng.uniform(0.0, 10.0, 3000)]))
    table = Table("u", t, heave_and_pitch(t))
    assert table.high_frequency_warning() is None
    with pytest.raises(ValidationError) as info:
        Table("u", t, heave_and_pitch(t), cutoff=5.0)
    assert info.value.field == "cutoff" and "evenly spaced rows" in str(info.value)


@pytest.mark.parametrize(("cutoff", "order", "field", "words"), [
    (500.0, 2, "cutoff", "below the rows' Nyquist frequency 500 Hz"),
    (-1.0, 2, "cutoff", "a positive finite frequency"),
    (float("nan"), 2, "cutoff", "a positive finite frequency"),
    (True, 2, "cutoff", "a positive finite frequency"),
    (5.0, 0, "filter_order", "an integer from 1 to 8"),
    (5.0, 9, "filter_order", "an integer from 1 to 8"),
    (5.0, 2.0, "filter_order", "an integer from 1 to 8"),
])
def test_a_filter_it_cannot_apply_is_refused_by_name(cutoff, order, field, words):
    with pytest.raises(ValidationError) as info:
        Table("x", T, heave_and_pitch(T), cutoff=cutoff, filter_order=order)
    assert info.value.field == field and words in str(info.value)
    with pytest.raises(ValidationError) as info:
        Table("x", T[:9], heave_and_pitch(T[:9]), cutoff=5.0)
    assert info.value.field == "cutoff" and "at least 10 rows" in str(info.value)


def test_a_scenario_filters_its_table_and_names_the_key(tmp_path):
    path = tmp_path / "rec.csv"
    rng = np.random.default_rng(1)
    noisy = heave_and_pitch(T) + rng.normal(0.0, 1e-4, (T.size, 6))
    write_table({"t": T} | {a: noisy[:, j] for j, a in enumerate(AXES)}, path)
    ref = reference_from_dict({"type": "table", "file": "rec.csv", "cutoff": 5.0, "filter_order": 3}, source="s.toml",
                              base_dir=tmp_path, duration=10.0)
    np.testing.assert_array_equal(ref.filtered, low_pass(ref.t, ref.pose, 5.0, 3, "x"))
    for bad, field in (({"cutoff": 0.0}, "task.reference.cutoff"), ({"cutoff": 900.0}, "task.reference.cutoff"),
                       ({"cutoff": 5.0, "filter_order": 12}, "task.reference.filter_order")):
        with pytest.raises(ValidationError) as info:
            reference_from_dict({"type": "table", "file": "rec.csv"} | bad, source="s.toml", base_dir=tmp_path,
                                duration=10.0)
        assert info.value.field == field, info.value


def test_a_run_with_the_feedforward_on_a_noisy_table_says_so(tmp_path):
    """The warning reaches the run's meta (and so ``stewart run``'s output and summary.json) only when the
    law uses q_d'' (feedforward = "reference")."""
    import tomllib
    from pathlib import Path

    from stewart.simulation import scenario_from_dict, simulate
    root = Path(__file__).resolve().parents[1]
    path = tmp_path / "rec.csv"
    t = np.arange(0.0, 0.2 + H / 2, H)
    rng = np.random.default_rng(2)
    noisy = heave_and_pitch(t) + rng.normal(0.0, 2e-4, (t.size, 6)) * np.r_[1.0, 1.0, 1.0, 0.0, 0.0, 0.0]
    noisy[:, 2] += -0.1  # the simulator's home heave offset of its q0
    write_table({"t": t} | {a: noisy[:, j] for j, a in enumerate(AXES)}, path)
    data = tomllib.loads((root / "scenarios" / "simulator.toml").read_text())
    data["plant"]["file"] = str(root / "scenarios" / "platforms" / "simulator.toml")
    data["task"].update(duration=0.1, transient=0.0)
    data["task"].pop("q0")
    data["task"]["reference"] = {"type": "table", "file": str(path)}
    ac = next(c for c in data["controller"] if c["name"] == "AC")
    for ff, warned in (("reference", True), ("none", False)):
        ac["feedforward"] = ff
        res = simulate(scenario_from_dict(data), "AC")
        hits = [w for w in res.meta["warnings"] if "reference table" in w]
        assert bool(hits) is warned, res.meta["warnings"]
