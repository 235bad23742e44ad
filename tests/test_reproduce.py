"""`stewart reproduce`: the report's numbers come from the CSVs, and each verdict follows its rule."""

import csv
import functools
import json
import pickle
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from conftest import read_csv_columns

from stewart.reproduce import figures as F
from stewart.reproduce import reproduce
from stewart.reproduce import verdicts as V
from stewart.reproduce.certified import CertifyBudget
from stewart.reproduce.evidence import without_wall_clock
from stewart.reproduce.html_check import check_html, find_chromium
from stewart.reproduce.report import build_report
from stewart.reproduce.runs import SCENARIO_DIR, variants
from stewart.reproduce.sensitivity import Grid
from stewart.simulation import load_scenario

AXES = ("X", "Y", "Z", "beta", "gamma", "delta")
#: A reduced sensitivity grid (the full one is tested in test_reproduce_sensitivity.py, as slow):
#: two points, one of them the scenario's own gains.
SMALL_GRID = Grid(gamma=(0.5, 5.0), epsilon=(500.0,), lp_scale=(1.0,))
#: A smaller proof budget for the `certified` column's certificates (about 6 s each instead of 12
#: on this machine; the shipped certified.toml is still certified with it, with a looser bound).
TEST_BUDGET = CertifyBudget(max_leaves=128, mass_leaves=30, xi_leaves=30)


@pytest.fixture(scope="module")
def repro(tmp_path_factory):
    """One reproduction; every certify_scenario call its certificate jobs make (in its forked workers)
    is recorded in ``calls/`` beside it: the scenario's pickle, the controller, the keywords and what
    came back (to_dict), so that the column can be held to certify_scenario's own envelopes without a
    second proof."""
    from stewart.certify import envelope
    base = tmp_path_factory.mktemp("repro")
    out, calls = base / "results", base / "calls"
    calls.mkdir()
    real = envelope.certify_scenario

    @functools.wraps(real)  # its signature too: the report's budget reads certify_scenario's defaults from it
    def recorded(scenario, controller, **kwargs):
        env = real(scenario, controller, **kwargs)
        record = {"controller": controller, "kwargs": kwargs, "envelope": env.to_dict()}
        (calls / f"{controller}.pickle").write_bytes(pickle.dumps((scenario, record)))
        return env

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(envelope, "certify_scenario", recorded)
        numbers = reproduce(out, theorem_samples=300, sensitivity=SMALL_GRID, certify_budget=TEST_BUDGET)
    return out, numbers


def _read(path: Path) -> dict:
    """An independent reader, not the package's loader (conftest.read_csv_columns)."""
    return read_csv_columns(path)


def _settle(t, maxabs, tol):
    above = np.flatnonzero(maxabs >= tol)
    if above.size == 0:
        return 0.0
    return None if above[-1] == len(t) - 1 else t[above[-1] + 1] - t[0]


@pytest.mark.e2e
def test_outputs_exist(repro):
    out, numbers = repro
    for name in ("report.md", "report.html", "report.json"):
        assert (out / name).stat().st_size > 1000
    for stem in ("fig2_errors", "fig3_forces", "fig4_estimates", "fig5_errors_impulse", "fig6_forces_impulse",
                 "fig_literal", "fig_long", "fig_sensitivity"):
        assert (out / f"{stem}.png").exists() and (out / f"{stem}.svg").exists()
    assert (out / "fig_workspace.png").stat().st_size > 10_000  # raster maps: no SVG
    md, html = (out / "report.md").read_text(), (out / "report.html").read_text()
    # the workspace maps are in the report (report.html inlines its images)
    assert "\n## Workspace\n" in md and "](fig_workspace.png)" in md and "<h2>Workspace</h2>" in html
    # the Monte Carlo runs only when asked (tightness_runs): the section says how, and nothing of it is written
    assert "Not run in this reproduction" in md.split("## Tightness of the tracking certificates")[1]
    assert numbers["tightness"] == {"runs": 0, "scenarios": {}} and not (out / "tightness").exists()
    for key in ("paper-literal", "paper-literal-impulse", "paper", "paper-impulse", "paper-long"):
        for name in ("TCAC", "AC"):
            assert (out / "runs" / key / f"{name}.csv").exists()
    assert not list(out.parent.glob(".results.*"))  # no temporary folder left behind


@pytest.mark.e2e
def test_report_numbers_equal_a_recomputation_from_the_csvs(repro):
    out, numbers = repro
    md = (out / "report.md").read_text()
    for base in ("paper-literal", "paper"):
        for key, runs in ((base, numbers["evidence"][base]["runs"]),
                          (f"{base}-impulse", numbers["evidence"][base]["runs_impulse"])):
            for name, r in runs.items():
                tab = _read(out / "runs" / key / f"{name}.csv")
                t = tab["t"]
                E = np.abs(np.column_stack([tab[f"e_{a}"] for a in AXES]))
                tau = np.abs(np.column_stack([tab[f"tau_{i}"] for i in range(1, 7)]))
                cmd = np.abs(np.column_stack([tab[f"tau_cmd_{i}"] for i in range(1, 7)]))
                assert r["rows"] == len(t)
                assert r["peak_applied"] == pytest.approx(np.nanmax(tau), rel=1e-12)
                assert r["peak_commanded"] == pytest.approx(np.nanmax(cmd), rel=1e-12)
                assert r["commanded_at_t0"] == pytest.approx(cmd[0].max(), rel=1e-12)
                assert r["final_error_max"] == pytest.approx(E[-1].max(), rel=1e-12)
                itae = sum(np.sum(0.5 * (t[1:] - t[:-1]) * ((t[1:] - t[0]) * E[1:, j] + (t[:-1] - t[0]) * E[:-1, j]))
                           for j in range(6))
                assert r["itae_sum"] == pytest.approx(itae, rel=1e-9)
                for tol_key, value in r["settling"].items():
                    expected = _settle(t, E.max(axis=1), float(tol_key))
                    assert (value is None) == (expected is None)
                    if value is not None:
                        assert value == pytest.approx(expected, abs=1e-12)
                # and the table in report.md shows these numbers
                assert f"{r['peak_commanded']:.4g} N" in md
                assert f"{r['commanded_at_t0']:.4g} N" in md


#: The verdicts of `paper` that the changed CSV of :func:`changed` moves: C1 and C3 on purpose, and
#: C4, whose numbers are the kicked run's error minus the (changed) calm run's.
CHANGED_BY_THE_SLOWER_TCAC = ("C1", "C3", "C4")


class _DrawnAlready:
    """Stands in for the report's figure pool: hands back the names of the figures the reproduction
    drew (the copied folder holds them) and draws nothing. Drawing is some 30 s of CPU a rebuild;
    test_the_report_gives_the_same_bytes_from_the_same_runs draws one of each kind again."""

    def __init__(self, drawn: dict, jobs: dict):
        self.drawn, self.jobs = drawn, dict(jobs)

    def __enter__(self):
        return self

    def submit(self, key: str, job: tuple) -> None:
        self.jobs[key] = job

    def result(self) -> dict:
        return {key: self.drawn[key] for key in self.jobs}

    def __exit__(self, *exc):
        return None


class _RedrawSome(_DrawnAlready):
    """The figure pool of a rebuild that draws again only the figures ``redrawn`` (here, one after
    the other) and hands back the reproduction's names for the rest."""

    def __init__(self, drawn: dict, jobs: dict, redrawn: tuple[str, ...]):
        super().__init__(drawn, jobs)
        self.redrawn = redrawn

    def result(self) -> dict:
        names = super().result()
        for key in self.redrawn:
            job = self.jobs[key]
            names[key] = job[0](*job[1:])
        return names


class _Undrawn(_DrawnAlready):
    """Stands in for the report's figure pool where a test reads none of the figures: each figure's
    PNG is an empty file (report.html inlines it as such) and nothing is drawn (drawing is most of
    a report's CPU time)."""

    def __init__(self, jobs: dict, workers: int | None = None):
        super().__init__({}, jobs)

    def result(self) -> dict:
        names = {}
        for key, job in self.jobs.items():
            png = next(a for a in job[1:] if isinstance(a, Path)).with_suffix(".png")
            png.write_bytes(b"")
            names[key] = [png.name]
        return names


@pytest.fixture(scope="module")
def changed(repro, tmp_path_factory):
    """One rebuilt report for two tests: the reproduction's runs, with `paper`'s TCAC slowed down in
    its CSV (its X error kept above 0.05 m) and an estimate pushed above its bound, read with a
    scenario folder that has no certified.toml (and no sensitivity grid). Its figures are the
    reproduction's (:class:`_DrawnAlready`): neither test reads them. Returns the plan, the rebuilt
    folder and its numbers."""
    import stewart.reproduce.report as report_module
    from stewart.reproduce.runs import SCENARIO_DIR
    out, numbers = repro
    folder = tmp_path_factory.mktemp("sc")
    for name in ("paper.toml", "paper-literal.toml"):
        shutil.copy(SCENARIO_DIR / name, folder / name)
    plan = variants(folder)
    copy = tmp_path_factory.mktemp("changed") / "copy"
    shutil.copytree(out, copy, ignore=shutil.ignore_patterns("certificates", "certified*"))
    path = copy / "runs" / "paper" / "TCAC.csv"
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    h = rows[0]
    ex, phi = h.index("e_X"), h.index("phi_hat_2")
    for r in rows[1:]:
        r[ex] = repr(max(float(r[ex]), 0.05))  # TCAC's X error never drops below 0.05 m
    rows[-1][phi] = "200.0"  # above phi_max = 108
    with open(path, "w", newline="") as fh:
        csv.writer(fh).writerows(rows)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(report_module, "_FigurePool", lambda jobs, workers=None: _DrawnAlready(numbers["figures"], jobs))
        return plan, copy, build_report(copy, plan, theorem_samples=300, sensitivity=None)


@pytest.mark.e2e
def test_verdict_flips_when_the_data_change(repro, changed):
    """Slow TCAC down in the `paper` CSV (its errors made to persist): C1 must flip from holds to fails.
    Push an estimate outside its bounds: C3 must flip to fails."""
    out, numbers = repro
    assert numbers["evidence"]["paper"]["verdicts"]["C1"]["verdict"] == V.HOLDS
    assert numbers["evidence"]["paper"]["verdicts"]["C3"]["verdict"] == V.HOLDS
    _, copy, report = changed
    assert report["evidence"]["paper"]["verdicts"]["C1"]["verdict"] == V.FAILS
    assert report["evidence"]["paper"]["verdicts"]["C3"]["verdict"] == V.FAILS
    assert "**fails**" in (copy / "report.md").read_text()


@pytest.mark.e2e
def test_the_tracking_section_is_in_the_report_with_the_numbers_of_its_csvs(repro):
    """The shipped demo files run in the reproduction: report.json holds the tracking numbers
    (an RMS recomputed here from the CSV), and report.md and report.html show the section with its
    three figures. (tests/test_reproduce_tracking.py tests the section itself on shortened runs.)"""
    out, numbers = repro
    data = json.loads((out / "report.json").read_text())
    assert data["tracking"] == json.loads(json.dumps(numbers["tracking"])) and data["tracking"]["present"] is True
    r = data["tracking"]["scenarios"]["demo"]["runs"]["TCAC"]
    tab = _read(out / "runs" / "demo" / "TCAC.csv")
    transient = load_scenario(SCENARIO_DIR / "demo.toml").transient
    w = tab["t"] >= transient  # the time-average RMS by trapezoids, written out
    t, e = tab["t"][w], tab["e_delta"][w]
    rms = np.sqrt(np.sum(0.5 * (e[1:] ** 2 + e[:-1] ** 2) * np.diff(t)) / (t[-1] - t[0]))
    assert r["rms"]["delta"] == pytest.approx(rms, rel=1e-9)
    md, html = (out / "report.md").read_text(), (out / "report.html").read_text()
    assert "\n## Tracking: the MathWorks demo's motion\n" in md
    assert f"| `demo` | TCAC | {r['status']} | {r['rms']['X']:.3g} / {r['max_abs']['X']:.3g} |" in md
    for key in ("tracking_errors", "tracking_forces", "tracking_kick"):
        png = numbers["figures"][key][0]
        assert (out / png).stat().st_size > 10_000 and f"]({png})" in md
    assert html.count("<img ") == len(numbers["figures"])
    assert "<h3><code>demo-literal</code>: the demo as its files define it</h3>" in html


@pytest.mark.e2e
def test_report_json_is_valid_and_states_every_verdict(repro):
    out, numbers = repro
    data = json.loads((out / "report.json").read_text())
    for base in ("paper-literal", "paper"):
        assert set(data["evidence"][base]["verdicts"]) == {"C1", "C2", "C3", "C4", "C5", "C6"}
        for v in data["evidence"][base]["verdicts"].values():
            assert v["verdict"] in (V.HOLDS, V.FAILS, V.UNDECIDED) and v["rule"]
    html = (out / "report.html").read_text()
    assert html.count("<img ") == len(numbers["figures"]) and "data:image/png;base64," in html


@pytest.mark.e2e
def test_sensitivity_section_states_the_counts_of_report_json(repro):
    """The section's sentence counts the verdicts of report.json; the point with the scenario's own
    gains gives the same runs, so the same C1, as `paper` itself."""
    out, numbers = repro
    data = json.loads((out / "report.json").read_text())
    sens = data["sensitivity"]
    assert sens["total"] == len(sens["points"]) == SMALL_GRID.size
    assert sens["axes"] == {"Gamma": [0.5, 5.0], "epsilon": [500.0], "lp_scale": [1.0]}
    n = {v: sum(p["verdict"] == v for p in sens["points"]) for v in (V.HOLDS, V.FAILS, V.UNDECIDED)}
    sentence = (f"C1 holds at {n[V.HOLDS]} of the {sens['total']} grid points, fails at {n[V.FAILS]} "
                f"and undecided at {n[V.UNDECIDED]}")
    md, html = (out / "report.md").read_text(), (out / "report.html").read_text()
    assert "## Sensitivity of C1 to the gains" in md and "<h2>Sensitivity of C1 to the gains</h2>" in html
    assert sentence in md and sentence in html
    assert numbers["figures"]["sensitivity"] == ["fig_sensitivity.png", "fig_sensitivity.svg"]
    assert "](fig_sensitivity.png)" in md
    (own,) = [p for p in sens["points"] if p["own"]]
    c1 = data["evidence"]["paper"]["verdicts"]["C1"]
    assert own["key"] == sens["own_point"] and own["settling"] == c1["numbers"] and own["verdict"] == c1["verdict"]
    for p in sens["points"]:
        for name in ("TCAC", "AC"):
            assert _read(out / "runs" / "sensitivity" / p["key"] / f"{name}.csv").keys() == {"t", *(f"e_{a}" for a in AXES)}


@pytest.mark.slow
def test_figures_give_the_same_bytes_every_time(tmp_path):
    """PNG and SVG alike: matplotlib stamps an SVG with the date and salts its ids at random unless
    told not to, and a reproduction must give the same bytes from the same runs."""
    t = np.linspace(0.0, 1.0, 50)
    tables = {name: {"t": t, **{f"phi_hat_{k}": 1000.0 / k + s * t for k in (1, 2, 3)}}
              for name, s in (("TCAC", 1.0), ("AC", 2.0))}
    for sub in ("a", "b"):
        (tmp_path / sub).mkdir()
        names = F.fig_estimates(tables, [900, 400, 300], [1100, 600, 400], [1000, 500, 333], tmp_path / sub / "fig",
                                "estimates")
    for name in names:
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name


@pytest.mark.skipif(find_chromium() is None, reason="Debian's chromium is not installed")
@pytest.mark.e2e
@pytest.mark.subprocess
def test_report_html_renders_in_headless_chromium(repro, tmp_path, monkeypatch):
    """Every figure decodes, the page is not blank, and the DOM and the screenshot come from one
    load of the page (loading it, its plotly animation, is most of Chromium's time)."""
    import subprocess

    from stewart.reproduce import html_check
    out, numbers = repro
    launches = []
    real_run = subprocess.run

    def counted(cmd, *args, **kwargs):
        launches.append(cmd)
        return real_run(cmd, *args, **kwargs)

    monkeypatch.setattr(html_check.subprocess, "run", counted)
    res = check_html(out / "report.html", tmp_path / "shot.png", height=2000)  # every image loads; a shorter page renders sooner
    assert len(launches) == 1, launches
    assert res["images_total"] == len(numbers["figures"]) > 0
    assert res["images_loaded"] == res["images_total"]
    assert res["screenshot_pixel_std"] > 0.01  # not a blank page


# -- the verdict rules, one by one, flipped by their numbers -----------------------------------

def test_c1_rule():
    fast, slow = {"0.01": 0.5, "0.001": 1.0}, {"0.01": 0.7, "0.001": None}
    assert V.verdict_c1(fast, slow, True)["verdict"] == V.HOLDS
    assert V.verdict_c1(slow, fast, True)["verdict"] == V.FAILS
    assert V.verdict_c1(fast, slow, False)["verdict"] == V.UNDECIDED
    assert V.verdict_c1({"0.01": None}, {"0.01": None}, True)["verdict"] == V.UNDECIDED


def test_c2_rule():
    assert V.verdict_c2({"TCAC": 4e5, "AC": 1e5}, 5e5)["verdict"] == V.HOLDS
    assert V.verdict_c2({"TCAC": 6e5, "AC": 1e5}, 5e5)["verdict"] == V.FAILS


def test_c3_rule():
    lo, hi = [1000, 62, 31], [1300, 108, 72]
    assert V.verdict_c3({"a": lo}, {"a": hi}, lo, hi)["verdict"] == V.HOLDS
    assert V.verdict_c3({"a": [999, 62, 31]}, {"a": hi}, lo, hi)["verdict"] == V.FAILS


def test_c4_rule():
    assert V.verdict_c4({"TCAC": 0.01, "AC": 0.02}, {"TCAC": 0.1, "AC": 0.2}, True)["verdict"] == V.HOLDS
    assert V.verdict_c4({"TCAC": 0.03, "AC": 0.02}, {"TCAC": 0.3, "AC": 0.2}, True)["verdict"] == V.FAILS
    assert V.verdict_c4({"TCAC": 0.03, "AC": 0.02}, {"TCAC": 0.1, "AC": 0.2}, True)["verdict"] == V.UNDECIDED
    assert V.verdict_c4({"TCAC": 0.01, "AC": 0.02}, {"TCAC": 0.1, "AC": None}, True)["verdict"] == V.HOLDS


def test_c5_rule():
    assert V.verdict_c5(2.0, 4e5, 1e5, 5e5)["verdict"] == V.HOLDS
    assert V.verdict_c5(2.0, 6e5, 1e5, 5e5)["verdict"] == V.FAILS
    assert V.verdict_c5(0.9, 4e5, 1e5, 5e5)["verdict"] == V.FAILS


def test_c6_rule():
    c = lambda s: {"name": "Condition 1: x", "status": s, "lhs": 1.0, "rhs": 2.0}  # noqa: E731
    assert V.verdict_c6([c("satisfied")] * 3)["verdict"] == V.HOLDS
    assert V.verdict_c6([c("satisfied"), c("violated"), c("satisfied")])["verdict"] == V.FAILS
    assert V.verdict_c6([c("satisfied"), c("undecided"), c("satisfied")])["verdict"] == V.UNDECIDED


def test_reproduce_with_a_missing_scenario_folder_exits_2_and_writes_nothing(tmp_path):
    from typer.testing import CliRunner

    from stewart.cli import app
    out = tmp_path / "never"
    res = CliRunner().invoke(app, ["reproduce", "--out", str(out), "--scenarios", str(tmp_path / "nowhere")])
    assert res.exit_code == 2 and "paper-literal.toml" in res.output
    assert not out.exists()


# -- scenario folders with other controllers besides TCAC and AC ------------------------------------
def _folder_with_extra_controllers(folder: Path, duration: float = 0.1) -> Path:
    """The shipped `paper` and `paper-literal`, shortened, each with a pd controller added."""
    import re
    folder.mkdir(parents=True, exist_ok=True)
    src = Path(__file__).parents[1] / "scenarios"
    for name in ("paper", "paper-literal"):
        text = (src / f"{name}.toml").read_text()
        text = re.sub(r"duration = [0-9.]+", f"duration = {duration}", text)
        text = re.sub(r"start = [0-9.]+\nstop = [0-9.]+", f"start = {duration / 2}\nstop = {duration / 2 + 0.01}", text)
        text += '\n[[controller]]\nname = "PD"\ntype = "pd"\nKP = 2e5\nKD = 5e4\n'
        (folder / f"{name}.toml").write_text(text)
    return folder


@pytest.mark.slow
def test_evidence_with_a_pd_controller_judges_tcac_and_ac_only(tmp_path):
    """A pd controller has no estimates and no bound (39): its entries say so, the verdicts are
    computed from TCAC and AC (this used to raise AttributeError, after every run was done)."""
    from stewart.reproduce.evidence import scenario_evidence
    from stewart.simulation import simulate
    plan = {v.key: v for v in variants(_folder_with_extra_controllers(tmp_path / "sc"), engines=())}
    calm, kicked = plan["paper"].scenario, plan["paper-impulse"].scenario
    runs = {key: {c.name: simulate(sc, c.name) for c in sc.controllers} for key, sc in (("calm", calm), ("kicked", kicked))}
    tables = {key: {k: r.table for k, r in v.items()} for key, v in runs.items()}
    statuses = {key: {k: r.status for k, r in v.items()} for key, v in runs.items()}
    d = kicked.disturbances[0]
    ev = scenario_evidence(calm, (d.start, d.stop), tables["calm"], tables["kicked"], statuses["calm"],
                           statuses["kicked"], theorem_samples=20)
    assert ev["other_controllers"] == {"PD": "pd"}
    assert ev["bounds"]["PD"]["applicable"] is False and V.NOT_APPLICABLE in ev["bounds"]["PD"]["why"]
    assert ev["bounds"]["TCAC"]["applicable"] is True
    assert ev["runs"]["PD"]["final_phi_hat"] == V.NOT_APPLICABLE
    assert isinstance(ev["runs"]["TCAC"]["final_phi_hat"], list)
    assert set(ev["verdicts"]) == {"C1", "C2", "C3", "C4", "C5", "C6"}
    # the verdicts see TCAC and AC only, whatever PD did
    assert set(ev["verdicts"]["C2"]["numbers"]["peak_commanded"]) == {"TCAC", "AC", "TCAC (impulse)", "AC (impulse)"}
    assert set(ev["verdicts"]["C4"]["numbers"]["peak_deviation"]) == {"TCAC", "AC"}


@pytest.mark.slow
@pytest.mark.e2e
def test_reproduce_with_a_pd_controller_writes_the_whole_report(tmp_path, monkeypatch):
    """`stewart reproduce --scenarios DIR` with a pd controller besides TCAC and AC in both files."""
    import stewart.reproduce.report as report_module
    import stewart.reproduce.runs as runs
    monkeypatch.setattr(runs, "LONG_HORIZON", 0.2)  # the long-horizon variant, shortened too
    monkeypatch.setattr(report_module, "_FigurePool", _Undrawn)  # the figures are not what it reads
    out = tmp_path / "results"
    # no sensitivity grid: its runs and figure are not what this test reads
    numbers = reproduce(out, _folder_with_extra_controllers(tmp_path / "sc"), theorem_samples=20, sensitivity=None)
    for key in ("paper-literal", "paper", "paper-long", "fault-payload", "paper-mujoco"):
        assert numbers["statuses"][key]["PD"] in ("completed", "singular", "diverged", "stopped")
        assert (out / "runs" / key / "PD.csv").exists()
    assert numbers["long_horizon"]["PD"]["final_phi_hat"] == V.NOT_APPLICABLE
    assert "PD" in numbers["plant_comparison"]["paper-mujoco"]
    md = (out / "report.md").read_text()
    assert "Other controllers in the scenario files: PD (pd)" in md
    assert "PD: not applicable (no estimates)" in md
    assert md.count("not applicable (no estimates)") >= 4  # the metrics rows of PD
    assert json.loads((out / "report.json").read_text())["evidence"]["paper"]["bounds"]["PD"]["applicable"] is False


def test_a_miniature_reproduction_in_this_process_writes_the_whole_report(tmp_path, monkeypatch):
    """The whole command in miniature, for the quick subset (the full one is e2e): 20 ms runs, no MuJoCo,
    no sensitivity grid, no certified column, the figures stood in for, one process. Every variant's
    runs are written and judged, and the three report files say the same verdicts."""
    import stewart.reproduce.report as report_module
    import stewart.reproduce.runs as runs
    monkeypatch.setattr(runs, "LONG_HORIZON", 0.04)
    monkeypatch.setattr(report_module, "_FigurePool", _Undrawn)
    folder = tmp_path / "sc"
    folder.mkdir()
    for name in ("paper", "paper-literal"):
        text = (SCENARIO_DIR / f"{name}.toml").read_text()
        text = re.sub(r"duration = [0-9.]+", "duration = 0.02", text)
        text = re.sub(r"start = [0-9.]+\nstop = [0-9.]+", "start = 0.01\nstop = 0.015", text)
        (folder / f"{name}.toml").write_text(text)
    out = tmp_path / "results"
    numbers = reproduce(out, folder, engines=(), theorem_samples=10, sensitivity=None, workers=1)
    keys = {v.key for v in variants(folder, engines=())}
    assert set(numbers["statuses"]) == keys and "certified" not in keys
    for key in keys:
        for name, status in numbers["statuses"][key].items():
            assert status in ("completed", "singular", "diverged", "stopped") and (out / "runs" / key / f"{name}.csv").exists()
    data = json.loads((out / "report.json").read_text())
    md, html = (out / "report.md").read_text(), (out / "report.html").read_text()
    for claim, verdict in data["evidence"]["paper"]["verdicts"].items():
        assert verdict["verdict"] in (V.HOLDS, V.FAILS, V.UNDECIDED)
        assert claim in md and claim in html
    assert data["certified"]["present"] is False and "3-D animation of" in html and "Plotly" in html


def test_reproduce_refuses_a_folder_without_the_compared_controllers(tmp_path):
    from stewart.errors import ValidationError
    folder = _folder_with_extra_controllers(tmp_path / "sc")
    path = folder / "paper.toml"
    path.write_text(path.read_text().replace('name = "AC"', 'name = "AC2"'))
    with pytest.raises(ValidationError, match="'AC' of type 'ac'") as err:
        variants(folder)
    assert err.value.source == str(path) and "AC2 (ac)" in str(err.value)


def test_reproduce_refuses_a_plant_mujoco_cannot_simulate_before_any_run(tmp_path):
    """0 kg lower legs are fine for the analytic plant, not for the `paper-mujoco` variant: the
    folder is refused when the plan is made, naming the file and the field."""
    from stewart.errors import ValidationError
    folder = _folder_with_extra_controllers(tmp_path / "sc")
    path = folder / "paper.toml"
    path.write_text(path.read_text().replace('preset = "mathworks"', 'preset = "mathworks"\nm_lower = 0.0'))
    assert len(variants(folder, engines=())) == 9
    with pytest.raises(ValidationError, match="lower_leg.mass") as err:
        variants(folder)
    assert err.value.source == str(path)


def test_html_check_never_overwrites_a_file_and_writes_nothing_in_the_current_folder(tmp_path, monkeypatch):
    from stewart.reproduce.html_check import main
    shot = tmp_path / "mine.png"
    shot.write_bytes(b"not a screenshot")
    monkeypatch.chdir(tmp_path)
    assert main([str(tmp_path / "report.html"), "--screenshot", str(shot)]) == 2
    assert shot.read_bytes() == b"not a screenshot"
    main([str(tmp_path / "missing.html")])  # Chromium missing or the page missing: either way no file here
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.png"]

def test_the_longest_runs_are_queued_first_and_each_status_keeps_the_plan_order(tmp_path, monkeypatch):
    """The pool takes its jobs in the order given. The reproduction's DOP853 run (some ten times the
    CPU of any RK4 run) used to come last in the plan and ran alone at the end while the other core
    idled; run_jobs now queues the adaptive-step run first, the MuJoCo runs next, and still writes
    each folder's status.json in the plan's order of controllers."""
    from stewart.reproduce.pool import RunJob, run_jobs
    jobs = [RunJob(v.key, v.scenario, spec.name) for v in variants() for spec in v.scenario.controllers]
    ran = []

    def record(self, runs_dir):  # no simulation: only the order is under test
        ran.append((self.folder, self.controller))
        return {"status": "completed", "message": ""}

    monkeypatch.setattr(RunJob, "execute", record)
    status = run_jobs(jobs, tmp_path / "runs", workers=1)  # one worker: this process, in queue order
    assert sorted(ran) == sorted((j.folder, j.controller) for j in jobs)
    assert ran[0] == ("demo-literal", "PID")
    mujoco = [r for r in ran if r[0].endswith("-mujoco")]
    assert len(mujoco) == 6 and ran[1:7] == mujoco
    for folder, entries in status.items():
        assert list(entries) == [j.controller for j in jobs if j.folder == folder]
        assert list(json.loads((tmp_path / "runs" / folder / "status.json").read_text())) == list(entries)



# -- the `certified` column ---------------------------------------------------------------------
@pytest.mark.e2e
def test_certified_column_has_six_verdicts_and_the_envelopes_of_certify_scenario(repro):
    """The column judges C1-C6; its envelopes are those certify_scenario returned for the kicked certified
    scenario with the report's budget (recorded by the fixture in the job's worker: that the same call gives
    the same envelope again is tested in test_certify_record.py), and the report shows their verdicts."""
    from stewart.reproduce.runs import SCENARIO_DIR
    from stewart.simulation import load_scenario
    out, _ = repro
    data = json.loads((out / "report.json").read_text())
    verdicts = data["evidence"]["certified"]["verdicts"]
    assert set(verdicts) == {"C1", "C2", "C3", "C4", "C5", "C6"}
    assert all(v["verdict"] in (V.HOLDS, V.FAILS, V.UNDECIDED) and v["rule"] and v["why"] for v in verdicts.values())
    cert = data["certified"]
    assert cert["present"] is True and cert["scenario_file"] == "certified.toml"
    assert cert["budget"] == {"max_iterations": 6, "rel_gap": 0.05, **TEST_BUDGET.kwargs()}
    kicked = {v.key: v for v in variants()}["certified-impulse"].scenario
    assert kicked.disturbances and kicked.name == load_scenario(SCENARIO_DIR / "certified.toml").name
    names = ("TCAC", "AC")
    fresh = {}
    for name in names:  # what certify_scenario returned in the job (the fixture records it)
        scenario, record = pickle.loads((out.parent / "calls" / f"{name}.pickle").read_bytes())
        # the kicked certified scenario itself: its task, its impulse and its gains
        task = lambda sc: (sc.name, sc.duration, sc.control_period)  # noqa: E731
        assert task(scenario) == task(kicked)
        assert np.array_equal(scenario.q0, kicked.q0) and np.array_equal(scenario.qd, kicked.qd)
        assert [(d.start, d.stop, list(d.force)) for d in scenario.disturbances] == \
            [(d.start, d.stop, list(d.force)) for d in kicked.disturbances]
        gains = lambda sc: [(c.name, c.type, c.params) for c in sc.controllers]  # noqa: E731
        assert gains(scenario) == gains(kicked)
        assert record["controller"] == name and record["kwargs"] == {"theorem": True, **TEST_BUDGET.kwargs()}
        fresh[name] = without_wall_clock(json.loads(json.dumps(record["envelope"])))
        assert cert["envelopes"][name] == fresh[name]  # every number, the verdict included
    md = (out / "report.md").read_text()
    assert "| claim | paper-literal | paper | certified |" in md
    for name in names:
        sampled, continuous = V.loop_certificates(fresh[name])
        runs = f"{name}, the loop the runs use (sampled data: zero-order hold at 0.5 ms, t in [0, 8] s): "
        assert (runs + ("**certified**" if sampled else f"**not certified**, failing link: {V.failing_link(fresh[name])}")) in md
        assert f"{name}, the continuous-time closed loop (23) alone" in md
    # C6 there is decided over TCAC's certified region, not the default one
    assert data["evidence"]["certified"]["theorem1"] == fresh["TCAC"]["theorem1"]
    assert verdicts["C6"]["numbers"] == V.verdict_c6(fresh["TCAC"]["theorem1"])["numbers"]


@pytest.mark.e2e
def test_certified_runs_stay_inside_the_continuous_time_envelope_and_the_loop_they_use_is_not_certified(repro):
    """The shipped certified.toml, as the chain judges it today: for the loop the runs use (sampled data,
    zero-order hold at 0.5 ms over 8 s) it is not certified, at the sampled-data link, whose proven level
    is above the tube's; the continuous-time loop (23) alone is. Every run of the column (calm and kicked,
    analytic and MuJoCo plants) stays inside that continuous-time envelope: its peak commanded force and
    max |e_i| (report.json's are the CSVs') are below its proven bound and radius, a check by simulation.
    C5, which asks for a certificate of the loop that runs, fails, naming the link and its numbers."""
    from stewart.reproduce.certified import certified_section
    out, _ = repro
    data = json.loads((out / "report.json").read_text())
    cert, ev = data["certified"], data["evidence"]["certified"]
    assert set(cert["variants"]) == {"certified", "certified-impulse", "certified-mujoco", "certified-impulse-mujoco"}
    for name, env in cert["envelopes"].items():
        assert V.loop_certificates(env) == (False, True), (
            f"{name}: the chain's verdict on scenarios/certified.toml changed: update this test and the report's text")
        link = next(lk for lk in env["links"] if not lk["holds"])
        assert link["name"] == "sampled-data tube over [0, duration]" and all(
            lk["holds"] for lk in env["links"] if lk is not link)
        s = env["sampled"]
        assert s["period"] == 0.0005 and s["duration"] == 8.0 and s["level"] > s["candidate"] == env["V_bar"]
        assert f"V <= {s['level']:.6g} J must stay below the tube's level {s['candidate']:.6g} J" in link["text"]
        assert env["force_bound"] < env["force_limit"]
    checks = ev["certificate_checks"]
    assert len(checks) == 8
    for key in cert["variants"]:
        for name in ("TCAC", "AC"):
            tab = _read(out / "runs" / key / f"{name}.csv")
            peak = np.abs(np.column_stack([tab[f"tau_cmd_{i}"] for i in range(1, 7)])).max()
            err = np.abs(np.column_stack([tab[f"e_{a}"] for a in AXES])).max(axis=0)
            c, env = checks[f"{key}/{name}"], cert["envelopes"][name]
            assert c["status"] == "completed"
            assert c["peak_commanded"] == pytest.approx(peak, rel=1e-12)
            assert c["max_abs_error"] == pytest.approx(err.tolist(), rel=1e-12)
            assert peak <= env["force_bound"] < env["force_limit"]
            assert np.all(err <= np.array(env["radius"]))
    c5 = ev["verdicts"]["C5"]
    assert c5["verdict"] == V.FAILS
    assert c5["why"].startswith("not certified for the sampled-data loop the runs use: TCAC: sampled-data tube over "
                                "[0, duration] fails: V proven <= ")
    assert "The continuous-time loop (23) alone is certified for TCAC and AC; every run stayed inside" in c5["why"]
    assert "a check by simulation, not a proof" in c5["why"]
    md = (out / "report.md").read_text()
    assert f"C5 on `certified`: **fails**: {c5['why']}" in md
    assert "under a certificate" not in md  # the old heading, which claimed the column was certified
    (table,) = [b for b in certified_section(data) if b[0] == "table"]
    assert len(table[2]) == 8
    assert all(r[5] == "not certified (no bound)" and r[-1] == "yes" for r in table[2])


@pytest.mark.slow  # 6-14 s: it recomputes the report or the certificates
@pytest.mark.e2e
def test_the_report_gives_the_same_bytes_from_the_same_runs(repro, tmp_path):
    """report.json, .md and .html rebuilt from the same runs and certificates are byte-identical
    (they used to carry the wall-clock seconds of the Theorem 1 proofs). The evidence is computed
    again; of the figures, one of each kind of drawing is drawn again (log-scale error panels, the
    workspace's filled slices, a tracking figure with its reference), since report.html embeds
    their PNG bytes, and the others are the reproduction's (test_figures_give_the_same_bytes_every_time
    holds the figure writer itself to the same bytes)."""
    import stewart.reproduce.report as report_module
    out, numbers = repro
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    redrawn = ("fig2", "workspace", "tracking_errors")
    for key in redrawn:  # so that a figure not drawn again would show in the bytes
        for name in numbers["figures"][key]:
            (copy / name).unlink()
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(report_module, "_FigurePool", lambda jobs, workers=None: _RedrawSome(numbers["figures"], jobs, redrawn))
        build_report(copy, variants(), theorem_samples=300, sensitivity=SMALL_GRID)
    for key in redrawn:
        for name in numbers["figures"][key]:
            assert (copy / name).read_bytes() == (out / name).read_bytes(), name
    for name in ("report.json", "report.md", "report.html"):
        assert (copy / name).read_bytes() == (out / name).read_bytes(), name
    assert "_seconds" not in (out / "report.json").read_text()


@pytest.mark.slow  # 6-14 s: it recomputes the report or the certificates
@pytest.mark.e2e
def test_a_scenario_folder_without_certified_toml_gives_a_report_that_says_the_column_is_absent(repro, changed):
    """No certified.toml: no such runs, no certificates, and a report whose `certified` column and
    section say it is absent (the other columns are unchanged)."""
    _, numbers = repro
    plan, copy, report = changed
    assert not [v for v in plan if v.key.startswith("certified")]
    assert report["certified"]["present"] is False and "certified.toml" in report["certified"]["why"]
    assert "certified" not in report["evidence"]
    assert report["evidence"]["paper-literal"]["verdicts"] == numbers["evidence"]["paper-literal"]["verdicts"]
    kept = {k: v for k, v in numbers["evidence"]["paper"]["verdicts"].items() if k not in CHANGED_BY_THE_SLOWER_TCAC}
    assert len(kept) == 3 and {k: report["evidence"]["paper"]["verdicts"][k] for k in kept} == kept
    md = (copy / "report.md").read_text()
    assert md.count("**absent**: no certified.toml in the scenario folder") == 6  # one cell per claim
    assert "Absent: the scenario folder has no certified.toml" in md
    assert not [k for k in report["plant_comparison"] if k.startswith("certified")]


def test_c5_certified_rule():
    sampled = {"period": 5e-4, "duration": 8.0, "periods": 16001, "level": 9.6e4, "candidate": 223.5, "holds": True}
    env = {"TCAC": {"certified": True, "continuous_certified": True, "sampled": sampled, "force_bound": 1e5,
                    "radius": [0.05] * 6, "verdict": "certified for the sampled-data loop ...", "links": []}}
    run = lambda peak, err, status="completed": {"r/TCAC": {"controller": "TCAC", "status": status,  # noqa: E731
                                                         "peak_commanded": peak, "max_abs_error": [err] * 6}}
    assert V.verdict_c5_certified(env, run(5e4, 0.04), 5e5)["verdict"] == V.HOLDS
    over = V.verdict_c5_certified(env, run(1.2e5, 0.04), 5e5)
    assert over["verdict"] == V.FAILS and "r/TCAC" in over["why"] and "1.2e+05 N" in over["why"]
    assert V.verdict_c5_certified(env, run(5e4, 0.06), 5e5)["verdict"] == V.FAILS
    assert V.verdict_c5_certified(env, run(float("nan"), 0.04), 5e5)["verdict"] == V.FAILS
    assert V.verdict_c5_certified(env, run(5e4, 0.04, "stopped"), 5e5)["verdict"] == V.UNDECIDED
    failed = {"TCAC": {"certified": False, "continuous_certified": False, "sampled": None, "force_bound": None,
                       "radius": [None] * 6, "verdict": "not certified: force under the limit: proven |tau_i| <= 6e5 N"}}
    res = V.verdict_c5_certified(failed, run(5e4, 0.04), 5e5)
    assert res["verdict"] == V.FAILS and res["why"] == ("not certified for the sampled-data loop the runs use: TCAC: "
                                                         "fails at force under the limit: proven |tau_i| <= 6e5 N")
    # only the continuous-time loop (23) certified: C5 fails at the sampled-data link, with its numbers, and
    # the runs are compared with the continuous-time envelope (a check, said so)
    text = "at T_c = 0.5 ms over 16001 periods, V <= 96000 J must stay below the tube's level 223.5 J: ..."
    only = {"TCAC": {**env["TCAC"], "certified": False, "sampled": {**sampled, "holds": False},
                     "links": [{"name": "mass", "holds": True, "text": "m_low > 0"},
                               {"name": "sampled-data tube over [0, duration]", "holds": False, "text": text}]}}
    res = V.verdict_c5_certified(only, run(5e4, 0.04), 5e5)
    assert res["verdict"] == V.FAILS
    assert res["why"] == ("not certified for the sampled-data loop the runs use: TCAC: sampled-data tube over [0, duration] "
                          "fails: V proven <= 9.6e+04 J against the tube's level 223.5 J (16001 periods of 0.5 ms). The "
                          "continuous-time loop (23) alone is certified for TCAC; every run stayed inside the envelope it has "
                          "(sampled data against the continuous-time certificate: a check by simulation, not a proof: at "
                          "most 50% of the force bound and 80% of the radius)")
    assert res["numbers"]["envelopes"]["TCAC"] == {"certified": False, "continuous_certified": True, "force_bound": 1e5,
                                                   "radius": [0.05] * 6,
                                                   "failing_link": f"sampled-data tube over [0, duration]: {text}"}
    left = V.verdict_c5_certified(only, run(5e4, 0.06), 5e5)
    assert left["verdict"] == V.FAILS and "; a run left that envelope: r/TCAC (commanded 5e+04 N" in left["why"]
    # an envelope proven for the continuous-time loop alone, which never evaluated the sampled-data link
    # (DesignRegion's path): not a certificate of the loop that runs
    continuous_path = {"TCAC": {**env["TCAC"], "sampled": None}}
    res = V.verdict_c5_certified(continuous_path, run(5e4, 0.04), 5e5)
    assert res["verdict"] == V.FAILS and res["why"].startswith("not certified for the sampled-data loop the runs use: TCAC")


def test_maneuver_is_measured_against_papers():
    from dataclasses import replace

    from stewart.reproduce.certified import maneuver
    from stewart.reproduce.runs import SCENARIO_DIR
    from stewart.simulation import load_scenario
    pap = load_scenario(SCENARIO_DIR / "paper.toml")
    small = replace(pap, q0=pap.qd + 0.25 * (pap.q0 - pap.qd))
    m = maneuver(small, pap)
    assert m["collinear"] and m["same_qd"] and m["fraction"] == pytest.approx(0.25, rel=1e-12)
    skew = replace(pap, q0=pap.qd + np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.0]))
    m = maneuver(skew, pap)
    assert not m["collinear"] and m["ratio_range"] == pytest.approx([0.0, 0.1 / 0.3])


@pytest.mark.e2e
def test_the_design_record_is_quoted_and_a_broken_one_is_refused_before_any_run(repro, tmp_path):
    """certified.design.json beside certified.toml: its provenance keys are quoted in the section;
    a file that is not a JSON object stops `stewart reproduce` with exit 2, writing nothing."""
    from typer.testing import CliRunner

    from stewart.cli import app
    from stewart.reproduce.certified import certified_section
    from stewart.reproduce.runs import SCENARIO_DIR, read_provenance
    out, _ = repro
    folder = tmp_path / "sc"
    shutil.copytree(SCENARIO_DIR, folder, ignore=shutil.ignore_patterns("*.json"))
    assert read_provenance(folder) is None
    entry = lambda name: {"controller": name, "trials": 200, "feasible": 114, "seed": 7,  # noqa: E731
                          "study": f"s-{name}", "command": f"stewart design x.toml --controller {name}"}
    record = {"maneuver_fraction": 0.04, "maneuver_rule": "q0 = q_d + 0.04 (q0_paper - q_d)", "other": "not quoted",
              "controllers": [entry("TCAC"), entry("AC")]}
    (folder / "certified.design.json").write_text(json.dumps(record))
    prov = read_provenance(folder)
    assert list(prov) == ["maneuver_rule", "controllers"]
    assert [list(e) for e in prov["controllers"]] == [["controller", "trials", "seed", "study", "command"]] * 2
    n = json.loads((out / "report.json").read_text())
    n["certified"] = {**n["certified"], "provenance": prov, "provenance_file": "certified.design.json"}
    (intro,) = [b[1] for b in certified_section(n) if b[0] == "p" and "comes from" in b[1]]
    assert ("as certified.design.json beside it records: maneuver_rule = q0 = q_d + 0.04 (q0_paper - q_d); "
            "controller = TCAC, trials = 200, seed = 7, study = s-TCAC, command = `stewart design x.toml --controller "
            "TCAC`; controller = AC, trials = 200, seed = 7, study = s-AC, command = `stewart design x.toml "
            "--controller AC`.") in intro
    assert "hand-set" not in intro and "not quoted" not in intro and "feasible" not in intro
    # a flat record (one controller) is quoted the same way
    (folder / "certified.design.json").write_text(json.dumps(entry("TCAC")))
    assert read_provenance(folder) == {k: v for k, v in entry("TCAC").items() if k != "feasible"}
    (folder / "certified.design.json").write_text("[1, 2]")
    res = CliRunner().invoke(app, ["reproduce", "--out", str(tmp_path / "never"), "--scenarios", str(folder)])
    assert res.exit_code == 2 and "certified.design.json" in res.output and "Traceback" not in res.output
    assert not (tmp_path / "never").exists()


@pytest.mark.e2e
def test_an_envelope_that_is_not_certified_is_shown_with_its_failing_link(repro):
    """If a controller's gains are not certified for either loop (here AC at the mass link), C5 on the
    column fails naming each failing link (TCAC's the sampled-data one, with its numbers), the envelope
    list says so for both loops, and AC's runs are shown with no bound to compare against."""
    from stewart.reproduce.certified import certified_section
    out, _ = repro
    n = json.loads((out / "report.json").read_text())
    text = "M is not proven positive definite and bounded over R (m_low = -inf, m_bar = inf)"
    failed = {**n["certified"]["envelopes"]["AC"], "certified": False, "continuous_certified": False, "sampled": None,
              "force_bound": None, "radius": [None] * 6, "links": [{"name": "mass", "holds": False, "violation": 1e6,
                                                                     "text": text}],
              "verdict": f"not certified: mass: {text}"}
    n["certified"]["envelopes"]["AC"] = failed
    ev = n["evidence"]["certified"]
    ev["verdicts"]["C5"] = V.verdict_c5_certified(n["certified"]["envelopes"], ev["certificate_checks"],
                                                  n["certified"]["force_budget"])
    tcac = n["certified"]["envelopes"]["TCAC"]["sampled"]
    assert ev["verdicts"]["C5"]["verdict"] == V.FAILS
    assert ev["verdicts"]["C5"]["why"].startswith(
        f"not certified for the sampled-data loop the runs use: TCAC: sampled-data tube over [0, duration] fails: V proven "
        f"<= {tcac['level']:.4g} J against the tube's level {tcac['candidate']:.4g} J (16001 periods of 0.5 ms); "
        f"AC: fails at mass: {text}. The continuous-time loop (23) alone is certified for TCAC; every run stayed inside")
    blocks = certified_section(n)
    (items,) = [b[1] for b in blocks if b[0] == "ul"]
    loop = "the loop the runs use (sampled data: zero-order hold at 0.5 ms, t in [0, 8] s)"
    assert f"AC, {loop}: **not certified**, failing link: mass: {text}" in items
    assert ("AC, the continuous-time closed loop (23) alone (the law applied at every instant: not the loop the runs use): "
            "not certified either, at the same link") in items
    (tcac_item,) = [i for i in items if i.startswith(f"TCAC, {loop}")]
    assert tcac_item.startswith(f"TCAC, {loop}: **not certified**, failing link: sampled-data tube over [0, duration]: ")
    (table,) = [b for b in blocks if b[0] == "table"]
    ac_rows = [r for r in table[2] if r[1] == "AC"]
    assert len(ac_rows) == 4 and all(r[5] == "not certified (no bound)" and r[6] == "none (not certified)"
                                     and r[-1] == V.NOT_APPLICABLE for r in ac_rows)
    assert all(r[5] == "not certified (no bound)" and r[-1] == "yes" for r in table[2] if r[1] == "TCAC")


@pytest.mark.slow
def test_evidence_is_the_same_every_time_when_theorem_1_gets_proven():
    """With epsilon = 0.1 the proofs of Theorem 1 run (no witness violates Conditions 1 and 3), and
    the evidence used to carry their wall-clock seconds: report.json then differed from run to run."""
    from dataclasses import replace

    from stewart.reproduce.evidence import scenario_evidence
    from stewart.reproduce.runs import SCENARIO_DIR
    from stewart.simulation import load_scenario, simulate
    sc = load_scenario(SCENARIO_DIR / "paper.toml")
    sc = replace(sc, duration=0.05, controllers=tuple(replace(c, params={**c.params, "epsilon": 0.1}) for c in sc.controllers))
    calm, kicked = sc.without_disturbances(), replace(sc, disturbances=(replace(sc.disturbances[0], start=0.02, stop=0.03),))
    runs = {key: {c.name: simulate(s, c.name) for c in s.controllers} for key, s in (("calm", calm), ("kicked", kicked))}
    args = [{k: r.table for k, r in runs[key].items()} for key in ("calm", "kicked")] + \
           [{k: r.status for k, r in runs[key].items()} for key in ("calm", "kicked")]
    first, second = (json.dumps(scenario_evidence(calm, (0.02, 0.03), *args, theorem_samples=50)) for _ in range(2))
    assert '"satisfied"' in first or '"undecided"' in first  # a proof did run
    assert first == second and "seconds" not in first
