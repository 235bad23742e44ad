"""The tracking section of `stewart reproduce`: its numbers come from the runs' CSVs, its figures
exist, and the report shows it.

The runs are the shipped demo.toml and demo-literal.toml, shortened (the durations and transients
only), so that the module stays within its time budget; the full runs are in `stewart reproduce`
(tests/test_reproduce.py)."""

import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from conftest import read_csv_columns

from stewart.errors import ValidationError
from stewart.reproduce import tracking as T
from stewart.reproduce.document import to_html, to_markdown
from stewart.reproduce.pool import RunJob, run_jobs
from stewart.reproduce.report import load_runs
from stewart.reproduce.runs import SCENARIO_DIR, reproduction_inputs, tracking_variants
from stewart.simulation import load_scenario

AXES = ("X", "Y", "Z", "beta", "gamma", "delta")
#: (duration, transient) [s] of the shortened copies.
SHORT = {"demo": (3.0, 1.5), "demo-literal": (1.5, 1.0)}
#: The limit the literal demo's kick is compared with (`paper`'s, as the report passes it).
PAPER_LIMIT = load_scenario(SCENARIO_DIR / "paper.toml").force_limit


def _shortened(folder: Path) -> Path:
    folder.mkdir(parents=True)
    for key, (duration, transient) in SHORT.items():
        text = (SCENARIO_DIR / f"{key}.toml").read_text()
        text, n = re.subn(r"^duration = [0-9.]+", f"duration = {duration}", text, flags=re.M)
        text, m = re.subn(r"^transient = [0-9.]+", f"transient = {transient}", text, flags=re.M)
        assert n == m == 1, key
        (folder / f"{key}.toml").write_text(text)
    return folder


@pytest.fixture(scope="module")
def section(tmp_path_factory):
    """The section built as the report builds it, from the runs written to CSV and read back."""
    base = tmp_path_factory.mktemp("tracking")
    plan = tracking_variants(_shortened(base / "scenarios"))
    out = base / "out"
    run_jobs([RunJob(v.key, v.scenario, c.name) for v in plan for c in v.scenario.controllers], out / "runs")
    tables, statuses = load_runs(out, plan)
    numbers = T.tracking_numbers(plan, tables, statuses, PAPER_LIMIT)
    figures = {key: job[0](*job[1:]) for key, job in T.tracking_figure_jobs(plan, tables, out, PAPER_LIMIT).items()}
    blocks = T.tracking_section(numbers, figures)
    md = to_markdown(blocks)
    html = to_html(blocks, out, "tracking")
    return out, plan, numbers, figures, md, html


def _read(path: Path) -> dict:
    """An independent reader, not the package's loader (conftest.read_csv_columns)."""
    return read_csv_columns(path)


def _rms(t, e, transient):
    """sqrt(int e^2 dt / T) over t >= transient, trapezoids written out."""
    w = t >= transient
    t, e = t[w], e[w]
    return np.sqrt(np.sum(0.5 * (e[1:] ** 2 + e[:-1] ** 2) * np.diff(t)) / (t[-1] - t[0]))


@pytest.mark.e2e
def test_the_error_numbers_and_the_table_come_from_the_csvs(section):
    out, plan, numbers, _, md, _ = section
    transient = SHORT["demo"][1]
    demo = numbers["scenarios"]["demo"]
    assert demo["transient"] == transient
    for name in ("TCAC", "AC-ff", "PID-filtered"):
        tab = _read(out / "runs" / "demo" / f"{name}.csv")
        r = demo["runs"][name]
        for a in AXES:
            assert r["rms"][a] == pytest.approx(_rms(tab["t"], tab[f"e_{a}"], transient), rel=1e-9)
            assert r["max_abs"][a] == pytest.approx(np.abs(tab[f"e_{a}"][tab["t"] >= transient]).max(), rel=1e-12)
        assert r["rms_translation_m"] == max(r["rms"][a] for a in AXES[:3])
        assert r["rms_rotation_rad"] == max(r["rms"][a] for a in AXES[3:])
        tau = np.abs(np.column_stack([tab[f"tau_{i}"] for i in range(1, 7)]))
        assert r["peak_applied"] == pytest.approx(tau.max(), rel=1e-12)
        # each row holds its force up to the next row; the last row for the last spacing
        hold = np.append(np.diff(tab["t"]), tab["t"][-1] - tab["t"][-2])
        at_limit = tau.max(axis=1) >= demo["force_limit"] * (1 - 1e-9)
        assert r["time_at_limit"] == pytest.approx(hold[at_limit].sum(), abs=1e-12)
        # the row of the table shows these numbers, m and rad columns labelled
        (row,) = [line for line in md.splitlines() if line.startswith(f"| `demo` | {name} |")]
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert cells[3] == f"{r['rms']['X']:.3g} / {r['max_abs']['X']:.3g}"
        assert cells[6] == f"{r['rms']['beta']:.3g} / {r['max_abs']['beta']:.3g}"
        assert cells[9] == f"{r['peak_applied']:.4g}"
    assert "| X [m] RMS / max |" in md and "| beta [rad] RMS / max |" in md
    assert [tuple(p) for p in demo["feedforward_pairs"]] == [("TCAC", "TCAC-ff"), ("AC", "AC-ff")]


@pytest.mark.e2e
def test_the_literal_demo_kick_is_measured_from_its_csv(section):
    """The reference starts 1 m above the platform: e(0), the force at t = 0 and the words on them
    are the CSV's."""
    out, _, numbers, _, md, _ = section
    tab = _read(out / "runs" / "demo-literal" / "PID.csv")
    k = numbers["kick"]["PID"]
    assert [tab[f"qd_{a}"][0] for a in AXES] == pytest.approx(k["qd0"], abs=1e-12)
    assert k["qd0"] == pytest.approx([0.0, 0.25, 1.0, 0.0, 0.0, 0.0], abs=1e-12)  # docs/trajectories.md
    assert k["initial_error_translation_m"] == pytest.approx(1.0, abs=1e-12) and k["initial_error_translation_axis"] == "Z"
    cmd0 = np.abs([tab[f"tau_cmd_{i}"][0] for i in range(1, 7)])
    assert k["commanded_at_t0"] == pytest.approx(cmd0.max(), rel=1e-12) and k["leg"] == int(np.argmax(cmd0)) + 1
    assert k["commanded_at_t0"] > PAPER_LIMIT  # the kick: more than the limit the other scenarios have
    assert k["times_compare_limit"] == pytest.approx(cmd0.max() / PAPER_LIMIT, rel=1e-12)
    top = np.abs(np.column_stack([tab[f"tau_{i}"] for i in range(1, 7)])).max(axis=1)
    above = np.flatnonzero(top >= PAPER_LIMIT)
    assert k["below_compare_from"] == pytest.approx(tab["t"][above[-1] + 1], abs=1e-12)
    o = k["overshoot"]  # e_Z(0) = -1 m: the overshoot is the largest positive e_Z
    assert o["axis"] == "Z" and o["value"] == tab["e_Z"].max() > 0 and o["t"] == tab["t"][np.argmax(tab["e_Z"])]
    early = np.sign(tab["e_Z"][tab["t"] < SHORT["demo-literal"][1]])
    assert o["sign_changes"] == np.count_nonzero(np.diff(early[early != 0]))
    assert f"At t = 0 it commands {k['commanded_at_t0']:.4g} N on leg {k['leg']}" in md
    assert f"from t = {k['below_compare_from']:.3f} s on" in md
    r = numbers["scenarios"]["demo-literal"]["runs"]["PID"]
    assert r["status"] in md and f"worst-axis RMS error {r['rms_translation_m']:.3g} m" in md


@pytest.mark.e2e
def test_the_figures_exist_and_the_section_embeds_them(section):
    out, _, _, figures, md, html = section
    assert set(figures) == {"tracking_errors", "tracking_forces", "tracking_kick"}
    for names in figures.values():
        assert [Path(n).suffix for n in names] == [".png", ".svg"]
        for n in names:
            assert (out / n).stat().st_size > 10_000
        assert f"]({names[0]})" in md
    assert md.startswith("## Tracking: the MathWorks demo's motion")
    assert "<h2>Tracking: the MathWorks demo&#x27;s motion</h2>" in html
    assert html.count("data:image/png;base64,") == 3


def test_without_the_demo_files_the_section_says_it_is_absent():
    numbers = T.tracking_numbers([], {}, {}, PAPER_LIMIT)
    assert numbers["present"] is False and numbers["absent"] == ["demo.toml", "demo-literal.toml"]
    md = to_markdown(T.tracking_section(numbers, {}))
    assert "Absent: the scenario folder has no demo.toml and no demo-literal.toml" in md


def test_a_tracking_scenario_without_a_reference_is_refused_before_any_run(tmp_path):
    folder = tmp_path / "sc"
    folder.mkdir()
    shutil.copy(SCENARIO_DIR / "paper.toml", folder / "demo.toml")  # a set point, no reference
    with pytest.raises(ValidationError, match="moving reference") as err:
        tracking_variants(folder)
    assert err.value.source == str(folder / "demo.toml")


def test_the_shipped_scenarios_are_what_they_say():
    """demo-literal: the demo's plant, PID gains and filtered rate, home start, no limit, tighter
    than ode45; demo: starts on its reference, under `paper`'s limit. Both are reproduction inputs."""
    lit = load_scenario(SCENARIO_DIR / "demo-literal.toml")
    assert lit.reference_description == {"type": "demo", "centred": False, "home_height": 2.0}
    assert np.all(lit.q0 == 0) and not np.array_equal(lit.q0, lit.qd)
    (pid,) = lit.controllers
    assert pid.type == "pid" and pid.params == {"Kp": 4e6, "Ki": 1e6, "Kd": 1e4, "rate": "filtered"}
    assert lit.integrator == "dop853" and lit.rtol < 1e-3 and lit.force_limit >= 1e12 and lit.duration == 10.0
    demo = load_scenario(SCENARIO_DIR / "demo.toml")
    assert demo.reference_description["centred"] is True and np.array_equal(demo.q0, demo.qd)
    assert demo.force_limit == PAPER_LIMIT and demo.integrator == "rk4" and demo.transient > 0
    assert {"demo.toml", "demo-literal.toml"} <= {p.name for p in reproduction_inputs()}
