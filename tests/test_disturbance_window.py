"""Disturbance windows: start + stop or start + duration, and what a campaign axis or ``--set`` on a
window's start does (it moves the window whole: the impulse keeps its length)."""

from __future__ import annotations

import copy
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from stewart._jit.closed_loop import disturbance_at
from stewart.campaign.expand import apply_overrides, apply_path, expand, load_campaign
from stewart.errors import ValidationError
from stewart.platform.toml_file import read_toml
from stewart.simulation import scenario_from_dict, simulate
from stewart.simulation.engines import interval_pieces
from stewart.simulation.simulator import _disturbance_arrays

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper.toml"  # its impulse: 5e4 N on each leg, 2.0 <= t < 2.01 s
FORCE, LENGTH = 5e4, 0.01


def paper() -> dict:
    return read_toml(PAPER, "scenario")


def impulse(data: dict) -> np.ndarray:
    """The applied disturbance's integral over the run [N s] per leg, the way the loop applies it:
    each control period cut at the window's edges, the force of each piece held over it."""
    sc = scenario_from_dict(data)
    start, stop, force, edges = _disturbance_arrays(sc)
    control_period, total, out = sc.control_period, np.zeros(6), np.zeros(6)
    for k in range(sc.n_steps):
        for a, b in interval_pieces(k * control_period, (k + 1) * control_period, edges, control_period):
            disturbance_at(0.5 * (a + b), start, stop, force, out)
            total += out * (b - a)
    return total


@pytest.mark.parametrize("window", [{"stop": 2.01}, {"duration": 0.01}])
def test_a_window_is_start_and_stop_or_start_and_duration(window):
    data = paper()
    data["disturbance"] = [{"start": 2.0, **window, "force": [FORCE] * 6}]
    (d,) = scenario_from_dict(data).disturbances
    assert d.start == 2.0 and d.stop == pytest.approx(2.01, abs=1e-15)
    np.testing.assert_allclose(impulse(data), FORCE * LENGTH, rtol=1e-9)


@pytest.mark.parametrize("window, field, words", [
    ({"stop": 2.01, "duration": 0.01}, "disturbance[0].duration", "exactly one of stop and duration"),
    ({}, "disturbance[0].stop", "stop [s] or duration [s]"),
    ({"stop": 1.5}, "disturbance[0].stop", "after start"),
    ({"duration": 0.0}, "disturbance[0].duration", "greater than 0"),
    ({"duration": 1e-20}, "disturbance[0].duration", "past start"),
])
def test_a_bad_window_is_refused_naming_the_field(window, field, words):
    data = paper()
    data["disturbance"] = [{"start": 2.0, **window, "force": [FORCE] * 6}]
    with pytest.raises(ValidationError) as err:
        scenario_from_dict(data, source="s.toml")
    assert err.value.field == field and words in str(err.value.allowed)


def test_setting_start_moves_the_window_whole():
    for window in ({"stop": 2.01}, {"duration": 0.01}):
        data = paper()
        data["disturbance"][0] = {"start": 2.0, **window, "force": [FORCE] * 6}
        apply_path(data, "disturbance.0.start", 0.7)
        (d,) = scenario_from_dict(data).disturbances
        assert d.start == 0.7 and d.stop - d.start == pytest.approx(LENGTH, abs=1e-15)
        assert set(data["disturbance"][0]) == {"start", "force", *window}  # the form the file gave is kept


def test_an_end_replaces_the_other_and_start_with_stop_is_order_free():
    data = paper()
    apply_path(data, "disturbance.0.duration", 0.5)
    assert "stop" not in data["disturbance"][0] and scenario_from_dict(data).disturbances[0].stop == 2.5
    apply_path(data, "disturbance.0.stop", 3.0)
    assert "duration" not in data["disturbance"][0] and scenario_from_dict(data).disturbances[0].stop == 3.0
    for items in ([("disturbance.0.start", 1.0, "a"), ("disturbance.0.stop", 3.0, "b")],
                  [("disturbance.0.stop", 3.0, "b"), ("disturbance.0.start", 1.0, "a")]):
        data = paper()
        apply_overrides(data, items)
        (d,) = scenario_from_dict(data).disturbances
        assert (d.start, d.stop) == (1.0, 3.0)
    data = paper()  # start with duration, either order
    apply_overrides(data, [("disturbance.0.duration", 0.2, "b"), ("disturbance.0.start", 1.0, "a")])
    assert scenario_from_dict(data).disturbances[0].stop == pytest.approx(1.2, abs=1e-15)


def _sweep(tmp_path: Path, body: str) -> list:
    camp = tmp_path / "c.toml"
    camp.write_text(f'base = "{PAPER.as_posix()}"\ncontrollers = ["TCAC"]\n' + body)
    return expand(load_campaign(camp))


def test_a_campaign_sweep_of_start_keeps_the_impulse_and_its_integral(tmp_path):
    starts = [0.25, 1.0, 2.0, 3.3]
    runs = _sweep(tmp_path, f'[[axis]]\npath = "disturbance.0.start"\nvalues = {starts}\n')
    assert [r.params["disturbance.0.start"] for r in runs] == starts
    for r, s in zip(runs, starts):
        (d,) = r.scenario.disturbances
        assert d.start == s and d.stop - d.start == pytest.approx(LENGTH, abs=1e-14)
    base = impulse(paper())
    np.testing.assert_allclose(base, FORCE * LENGTH, rtol=1e-9)
    data = paper()
    for s in starts:  # the integral of the applied disturbance does not change when start moves
        trial = copy.deepcopy(data)
        apply_overrides(trial, [("disturbance.0.start", s, "axis")])
        np.testing.assert_allclose(impulse(trial), base, rtol=1e-9)
    # and the simulated runs see it: a moved impulse changes the motion only after its new start
    early, late = (next(r.scenario for r in runs if r.params["disturbance.0.start"] == s) for s in (0.25, 3.3))
    a = simulate(replace(early, duration=0.3), "TCAC")
    b = simulate(replace(late, duration=0.3), "TCAC")
    k = round(0.25 / early.control_period)
    np.testing.assert_array_equal(a.q[:k + 1], b.q[:k + 1])
    assert np.max(np.abs(a.q[-1] - b.q[-1])) > 1e-6


def test_a_swept_start_with_a_set_or_swept_stop_gets_exactly_those(tmp_path):
    runs = _sweep(tmp_path, '[set]\n"disturbance.0.stop" = 3.5\n'
                            '[[axis]]\npath = "disturbance.0.start"\nvalues = [1.0, 3.0]\n')
    assert [(r.scenario.disturbances[0].start, r.scenario.disturbances[0].stop) for r in runs] == [(1.0, 3.5),
                                                                                                   (3.0, 3.5)]
    runs = _sweep(tmp_path, '[[axis]]\npath = "disturbance.0.duration"\nvalues = [0.1, 0.2]\n'
                            '[[axis]]\npath = "disturbance.0.start"\nvalues = [1.0]\n')
    stops = [r.scenario.disturbances[0].stop for r in runs]
    assert stops == pytest.approx([1.1, 1.2], abs=1e-15)


def test_a_campaign_that_moves_a_window_start_has_its_own_digest(tmp_path):
    """A folder of the old semantics (start moved, stop kept) is not resumed with the new rows."""
    plain = _sweep(tmp_path, '[[axis]]\npath = "task.duration"\nvalues = [3.0]\n')
    assert plain  # the digest of a campaign that does not touch a start is as before
    camp = load_campaign(tmp_path / "c.toml")
    body_old = camp.spec.model_dump(exclude={"name", "batch_size"})
    body_old["controllers"] = list(camp.controllers)
    import hashlib

    from stewart.campaign.expand import canonical_json
    assert camp.digest == hashlib.sha256(canonical_json({"base": camp.base_hash, "spec": body_old}).encode()).hexdigest()
    _sweep(tmp_path, '[[axis]]\npath = "disturbance.0.start"\nvalues = [1.0]\n')
    moved = load_campaign(tmp_path / "c.toml")
    body = moved.spec.model_dump(exclude={"name", "batch_size"})
    body["controllers"] = list(moved.controllers)
    assert moved.digest != hashlib.sha256(canonical_json({"base": moved.base_hash, "spec": body}).encode()).hexdigest()
