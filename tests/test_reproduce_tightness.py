"""The reproduction's tightness section (stewart.reproduce.tightness): how many draws it takes, refused before any
work when that is not a count, from the API and from the CLI. Its numbers against a Monte Carlo on `simulator`'s
certificate: test_shipped_tracking.py (which has that certificate already)."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from stewart.campaign.tightness import MAX_RUNS
from stewart.cli import app
from stewart.cli.reproduce import MAX_TIGHTNESS_RUNS
from stewart.errors import ValidationError
from stewart.reproduce import reproduce
from stewart.reproduce.runs import SCENARIO_DIR, TIGHTNESS, reproduction_inputs, tightness_scenarios


def test_the_cli_bound_is_the_monte_carlos_own():
    assert MAX_TIGHTNESS_RUNS == MAX_RUNS


@pytest.mark.parametrize("runs", [-1, MAX_RUNS + 1, 2.0, True, "3"])
def test_a_bad_count_is_refused_before_any_work(runs, tmp_path):
    with pytest.raises(ValidationError) as err:
        reproduce(tmp_path / "out", tightness_runs=runs)
    assert err.value.field == "tightness_runs" and f"[0, {MAX_RUNS}]" in str(err.value)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("runs", ["-1", str(MAX_RUNS + 1)])
def test_the_cli_refuses_a_bad_count_with_exit_2_and_writes_nothing(runs, tmp_path):
    res = CliRunner().invoke(app, ["reproduce", "--out", str(tmp_path / "out"), "--tightness-runs", runs])
    assert res.exit_code == 2
    assert f"--tightness-runs = {runs}: an integer in [0, {MAX_RUNS}]" in res.output
    assert list(tmp_path.iterdir()) == []


def test_the_shipped_folder_has_the_measured_scenario_and_it_is_an_input():
    found = tightness_scenarios(SCENARIO_DIR)
    assert tuple(found) == TIGHTNESS == ("simulator",)
    assert found["simulator"].m_top_range is not None and {c.name for c in found["simulator"].controllers} >= {"TCAC", "AC"}
    inputs = {p.resolve() for p in reproduction_inputs(SCENARIO_DIR)}
    assert (SCENARIO_DIR / "simulator.toml").resolve() in inputs
    assert all(p.resolve() in inputs for p in found["simulator"].input_files)  # its platform file too


def test_a_measured_scenario_without_tcac_or_ac_writes_nothing_and_the_section_says_so(tmp_path):
    from dataclasses import replace

    from stewart.reproduce.certified import CertifyBudget
    from stewart.reproduce.document import to_markdown
    from stewart.reproduce.tightness import run_tightness, steps, tightness_numbers, tightness_section

    sc = tightness_scenarios(SCENARIO_DIR)["simulator"]
    other = replace(sc, controllers=tuple(replace(c, name=f"my-{c.name}") for c in sc.controllers))
    assert steps({"simulator": other}) == 0
    run_tightness({"simulator": other}, tmp_path, 5, CertifyBudget())
    assert list(tmp_path.iterdir()) == []
    text = to_markdown(tightness_section(tightness_numbers(tmp_path, 5)))
    assert "5 draws a controller were asked for" in text and "with a TCAC or AC controller" in text
