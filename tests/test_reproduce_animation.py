"""The report's 3-D animation block (stewart.reproduce.animation) of a short `paper` run: the frames
and panels asked for, legs on the simulated poses and forces, a failed run's last finite rows, and
an HTML fragment that fetches nothing."""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np
import pytest
from test_animate import _expected_top, _no_remote_request
from test_animate import _segments as _leg_ends  # (6, 2, 3): base and top end of each leg
from test_animate import sent_figure as _figure

from stewart.platform import presets
from stewart.reproduce.animation import DEMO_CONTROLLERS, DIV_ID, FPS, animation_block
from stewart.reproduce.runs import SCENARIO_DIR
from stewart.simulation import load_scenario, simulate

DURATION = 0.12  # [s]: frames at 0, 0.04, 0.08 and 0.12 s at 25 frames/s
FRAMES = 4
LEGS = ": legs (colour: |tau| / limit)"
AXES = ("X", "Y", "Z", "beta", "gamma", "delta")


@pytest.fixture(scope="module")
def paper():
    """The shipped `paper` scenario, calm and cut to DURATION, and its TCAC and AC runs."""
    sc = replace(load_scenario(SCENARIO_DIR / "paper.toml").without_disturbances(), duration=DURATION)
    runs = {name: simulate(sc, name) for name in ("TCAC", "AC")}
    return sc, {k: r.table for k, r in runs.items()}, {k: r.status for k, r in runs.items()}


def _frame_trace(fig: dict, k: int, name: str) -> dict:
    frame = fig["frames"][k]
    return next(d for i, d in zip(frame["traces"], frame["data"]) if fig["data"][i].get("name") == name)


def _table_q(table: dict, row: int) -> np.ndarray:
    return np.array([table[f"q_{a}"][row] for a in AXES])


def _table_tau(table: dict, row: int) -> np.ndarray:
    return np.array([table[f"tau_{i}"][row] for i in range(1, 7)])


def _panel_titles(fig: dict) -> list[str]:
    return [a["text"] for a in fig["layout"]["annotations"]]


def test_the_block_draws_the_paper_runs_side_by_side_on_the_frames_of_the_run(paper):
    sc, tables, statuses = paper
    kind, fragment, note = animation_block(tables, statuses, sc, include_plotlyjs=False)
    assert kind == "html"
    fig = _figure(fragment)
    assert fig["id"] == DIV_ID and fragment.count(f'id="{DIV_ID}"') == 1
    assert len(fig["frames"]) == FRAMES == int(DURATION * FPS) + 1
    assert [s["label"] for s in fig["layout"]["sliders"][0]["steps"]] == ["0.00", "0.04", "0.08", "0.12"]
    scenes = {t["name"]: t["scene"] for t in fig["data"] if t.get("name", "").endswith(LEGS)}
    assert scenes == {"TCAC" + LEGS: "scene", "AC" + LEGS: "scene2"}  # TCAC left, AC right
    assert fig["layout"]["title"]["text"] == "paper: TCAC and AC"
    assert _panel_titles(fig) == ["TCAC", "AC"]  # both completed
    assert "`paper` runs (TCAC and AC" in note and "report.html" in note


def test_the_legs_follow_the_simulated_poses_and_forces(paper):
    sc, tables, statuses = paper
    fig = _figure(animation_block(tables, statuses, sc, include_plotlyjs=False)[1])
    plat = presets.mathworks()
    moved = {}
    for name, table in tables.items():
        t = np.asarray(table["t"])
        for k in range(FRAMES):
            row = int(np.argmin(np.abs(t - k / FPS)))
            legs = _frame_trace(fig, k, name + LEGS)
            ends = _leg_ends(legs)
            np.testing.assert_allclose(ends[:, 0], plat.base_points, atol=1e-4)
            np.testing.assert_allclose(ends[:, 1], _expected_top(plat, _table_q(table, row)), atol=1e-4)
            # colour: |tau_i| over the scenario's limit (5e5 N), the same at both ends and the gap
            want = np.minimum(np.abs(_table_tau(table, row)) / 5e5, 1.0)
            np.testing.assert_allclose(legs["line"]["color"], np.repeat(want, 3), atol=1e-3)
            moved[name, k] = ends[:, 1]
        assert np.max(np.abs(moved[name, FRAMES - 1] - moved[name, 0])) > 1e-3  # the pose moves


def test_a_failed_run_is_drawn_up_to_its_last_finite_row(paper):
    sc, tables, statuses = paper
    ac = {k: np.array(v, dtype=float) for k, v in tables["AC"].items()}
    last = 199  # t = 0.0995 s; the rows after it end in NaN poses and infinite forces
    ac["q_Z"][last + 1:] = np.nan
    ac["tau_3"][last + 5:] = np.inf
    fig = _figure(animation_block({**tables, "AC": ac}, {**statuses, "AC": "diverged"}, sc,
                                  include_plotlyjs=False)[1])
    assert len(fig["frames"]) == FRAMES  # TCAC still runs to the end
    assert _panel_titles(fig) == ["TCAC", f"AC (diverged at t = {ac['t'][last]:.3g} s)"]
    plat = presets.mathworks()
    ends = _leg_ends(_frame_trace(fig, FRAMES - 1, "AC" + LEGS))  # after the run's end: its last finite pose
    np.testing.assert_allclose(ends[:, 1], _expected_top(plat, _table_q(ac, last)), atol=1e-4)
    assert np.isfinite(ends).all()


def test_the_runs_drawn_are_those_asked_for_that_the_tables_have_in_that_order(paper):
    sc, tables, statuses = paper
    demo = {"TCAC-ff": tables["TCAC"], "PID": tables["AC"], "AC": tables["AC"]}
    fig = _figure(animation_block(demo, {k: "completed" for k in demo}, sc, DEMO_CONTROLLERS, "demo-animation",
                                  include_plotlyjs=False)[1])
    assert fig["id"] == "demo-animation"
    assert _panel_titles(fig) == ["TCAC-ff", "PID"]  # AC is in the tables but not asked for
    _, fragment, note = animation_block(tables, statuses, sc, ("AC", "PID", "TCAC"), include_plotlyjs=False)
    fig = _figure(fragment)
    assert _panel_titles(fig) == ["AC", "TCAC"]  # PID is asked for but has no table
    assert fig["layout"]["title"]["text"] == "paper: AC and TCAC" and "(AC and TCAC," in note


def test_only_the_first_fragment_inlines_plotly_and_neither_fetches_anything(paper):
    sc, tables, statuses = paper
    first = animation_block(tables, statuses, sc)[1]
    later = animation_block(tables, statuses, sc, div_id="demo-animation", include_plotlyjs=False)[1]
    bundle = re.compile(r"plotly\.js v\d+\.\d+")  # the banner of the inlined plotly.js
    assert bundle.search(first) and len(first) > 1_000_000
    assert not bundle.search(later) and len(later) < 200_000
    for fragment in (first, later):
        _no_remote_request(fragment)
    a, b = _figure(first), _figure(later)
    assert (a["data"], a["frames"]) == (b["data"], b["frames"])  # the same figure either way


def test_the_same_runs_give_the_same_bytes(paper):
    sc, tables, statuses = paper
    once = animation_block(tables, statuses, sc, include_plotlyjs=False)
    again = animation_block({k: dict(v) for k, v in tables.items()}, dict(statuses), sc, include_plotlyjs=False)
    assert once == again
