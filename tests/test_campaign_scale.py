"""Large campaigns: listing the runs is lazy (a run's scenario is built when it is asked for), a
campaign over MAX_RUNS runs is refused before anything is listed, and a campaign over
CHECK_EVERY_RUN runs has its first run and each axis's extremes validated up front, with the same
runs, ids and values as one whose every run is validated."""

from __future__ import annotations

import pytest
from conftest import CachedCliRunner
from test_campaign import _campaign
from test_campaign_reliability import _error_line

import stewart.campaign.expand as expand_mod
from stewart.campaign.expand import expand, iter_runs, load_campaign
from stewart.cli import app
from stewart.errors import ValidationError

UNIFORM = """
controllers = ["TCAC"]
seed = 4
[[axis]]
path = "plant.actual.m_top"
distribution = "uniform"
low = 900.0
high = 1500.0
samples = {samples}
"""


@pytest.fixture
def built(monkeypatch):
    """Counts the scenarios the expansion builds (calls of scenario_from_dict) and the draws it makes."""
    counts = {"scenarios": 0, "draws": 0}
    build, draw = expand_mod.scenario_from_dict, expand_mod.draw_value

    def counting_build(*args, **kwargs):
        counts["scenarios"] += 1
        return build(*args, **kwargs)

    def counting_draw(*args, **kwargs):
        counts["draws"] += 1
        return draw(*args, **kwargs)

    monkeypatch.setattr(expand_mod, "scenario_from_dict", counting_build)
    monkeypatch.setattr(expand_mod, "draw_value", counting_draw)
    return counts


def test_the_first_run_of_1e5_samples_is_made_without_making_the_others(tmp_path, built):
    campaign = load_campaign(_campaign(tmp_path, UNIFORM.format(samples=100_000), T=0.02))
    built.update(scenarios=0, draws=0)
    first = next(iter_runs(campaign))
    assert built == {"scenarios": 0, "draws": 1}  # one draw, no scenario yet
    assert first.scenario.plant.top.mass == first.params["plant.actual.m_top"]
    assert first.scenario is first.scenario and built["scenarios"] == 1  # built once, on first use
    assert first.draw == 0 and first.scenario.seed == first.seed


def test_a_large_campaign_checks_its_first_run_and_extremes_with_the_same_runs(tmp_path, monkeypatch, built):
    campaign = load_campaign(_campaign(tmp_path, UNIFORM.format(samples=120), T=0.02))
    built.update(scenarios=0)
    every = expand(campaign)
    assert built["scenarios"] == 120  # each run's
    monkeypatch.setattr(expand_mod, "CHECK_EVERY_RUN", 50)
    built.update(scenarios=0)
    checked = expand(campaign)
    masses = [r.params["plant.actual.m_top"] for r in checked]
    picked = {0, masses.index(min(masses)), masses.index(max(masses))}
    assert built["scenarios"] == len(picked) == 3  # the first run and the two extremes
    assert [(r.run_id, r.params, r.seed, r.draw) for r in checked] == [(r.run_id, r.params, r.seed, r.draw) for r in every]
    assert [checked[i].scenario.plant.top.mass for i in (0, 60, 119)] == [masses[i] for i in (0, 60, 119)]


def test_an_extreme_draw_that_is_invalid_is_refused_up_front(tmp_path, monkeypatch):
    monkeypatch.setattr(expand_mod, "CHECK_EVERY_RUN", 10)
    body = UNIFORM.format(samples=200).replace('"uniform"\nlow = 900.0\nhigh = 1500.0', '"normal"\nmean = 1000.0\nstd = 600.0')
    with pytest.raises(ValidationError) as err:
        expand(load_campaign(_campaign(tmp_path, body, T=0.02)))
    assert "m_top" in str(err.value) and "in the run with" in str(err.value)


@pytest.mark.parametrize("samples, cap", [(10_000_000, None), (1000, 999)])
def test_a_campaign_over_the_run_cap_is_refused_before_its_runs_are_listed(tmp_path, monkeypatch, samples, cap):
    if cap is not None:
        monkeypatch.setattr(expand_mod, "MAX_RUNS", cap)
    assert expand_mod.MAX_RUNS == (cap or 1_000_000)

    def never(*args, **kwargs):
        raise AssertionError("the runs were listed")

    monkeypatch.setattr(expand_mod, "iter_runs", never)
    out = tmp_path / "out"
    line = _error_line(
        CachedCliRunner().invoke(
            app, ["sweep", str(_campaign(tmp_path, UNIFORM.format(samples=samples))), "--out", str(out), "--no-progress"]
        )
    )
    assert "samples" in line and str(samples) in line and f"at most {expand_mod.MAX_RUNS} runs" in line
    assert not out.exists()
