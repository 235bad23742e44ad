"""`stewart reproduce`: the report's numbers come from the CSVs, and each verdict follows its rule."""

import csv
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from stewart.reproduce import reproduce
from stewart.reproduce import verdicts as V
from stewart.reproduce.html_check import check_html, find_chromium
from stewart.reproduce.report import build_report
from stewart.reproduce.runs import variants

AXES = ("X", "Y", "Z", "beta", "gamma", "delta")


@pytest.fixture(scope="module")
def repro(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro") / "results"
    numbers = reproduce(out, theorem_samples=300)
    return out, numbers


def _read(path: Path) -> dict:
    """An independent reader: the csv module, not the package's loader."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return {h: np.array([float(r[i]) for r in rows[1:]]) for i, h in enumerate(rows[0])}


def _settle(t, maxabs, tol):
    above = np.flatnonzero(maxabs >= tol)
    if above.size == 0:
        return 0.0
    return None if above[-1] == len(t) - 1 else t[above[-1] + 1] - t[0]


def test_outputs_exist(repro):
    out, _ = repro
    for name in ("report.md", "report.html", "report.json"):
        assert (out / name).stat().st_size > 1000
    for stem in ("fig2_errors", "fig3_forces", "fig4_estimates", "fig5_errors_impulse", "fig6_forces_impulse",
                 "fig_literal", "fig_long"):
        assert (out / f"{stem}.png").exists() and (out / f"{stem}.svg").exists()
    for key in ("paper-literal", "paper-literal-impulse", "paper", "paper-impulse", "paper-long"):
        for name in ("TCAC", "AC"):
            assert (out / "runs" / key / f"{name}.csv").exists()
    assert not list(out.parent.glob(".results.*"))  # no temporary folder left behind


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


def test_verdict_flips_when_the_data_change(repro, tmp_path):
    """Slow TCAC down in the `paper` CSV (its errors made to persist): C1 must flip from holds to fails.
    Push an estimate outside its bounds: C3 must flip to fails."""
    out, numbers = repro
    assert numbers["evidence"]["paper"]["verdicts"]["C1"]["verdict"] == V.HOLDS
    assert numbers["evidence"]["paper"]["verdicts"]["C3"]["verdict"] == V.HOLDS
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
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
    changed = build_report(copy, variants(), theorem_samples=300)
    assert changed["evidence"]["paper"]["verdicts"]["C1"]["verdict"] == V.FAILS
    assert changed["evidence"]["paper"]["verdicts"]["C3"]["verdict"] == V.FAILS
    assert "**fails**" in (copy / "report.md").read_text()


def test_report_json_is_valid_and_states_every_verdict(repro):
    out, numbers = repro
    data = json.loads((out / "report.json").read_text())
    for base in ("paper-literal", "paper"):
        assert set(data["evidence"][base]["verdicts"]) == {"C1", "C2", "C3", "C4", "C5", "C6"}
        for v in data["evidence"][base]["verdicts"].values():
            assert v["verdict"] in (V.HOLDS, V.FAILS, V.UNDECIDED) and v["rule"]
    html = (out / "report.html").read_text()
    assert html.count("<img ") == len(numbers["figures"]) and "data:image/png;base64," in html


@pytest.mark.skipif(find_chromium() is None, reason="Debian's chromium is not installed")
def test_report_html_renders_in_headless_chromium(repro, tmp_path):
    out, numbers = repro
    res = check_html(out / "report.html", tmp_path / "shot.png")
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
    assert V.verdict_c6([c("satisfied"), c("not decidable"), c("satisfied")])["verdict"] == V.UNDECIDED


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
def test_reproduce_with_a_pd_controller_writes_the_whole_report(tmp_path, monkeypatch):
    """`stewart reproduce --scenarios DIR` with a pd controller besides TCAC and AC in both files."""
    import stewart.reproduce.runs as runs
    monkeypatch.setattr(runs, "LONG_HORIZON", 0.2)  # the long-horizon variant, shortened too
    out = tmp_path / "results"
    numbers = reproduce(out, _folder_with_extra_controllers(tmp_path / "sc"), theorem_samples=20)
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
