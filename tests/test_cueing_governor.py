"""The governor: never above each pose's largest scale, the largest scale exact to its bisection, and a log that
would leave the stroke brought back inside every limit, untouched where it was inside."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from stewart.cueing import WashoutParams, cue_log, read_vehicle_log, washout_params_from_dict
from stewart.cueing.governor import _legs_inside, pose_scale_limit, smooth_below
from stewart.platform.toml_file import load_platform

LOGS = Path(__file__).parents[1] / "src" / "stewart" / "cueing" / "logs"
PLATFORM = load_platform(LOGS.parents[1] / "scenarios" / "platforms" / "simulator.toml")
HOT = {"specific_force": {"scale": [1.0, 1.0, 1.0], "limit": [6.0, 6.0, 4.0]}}


def test_the_smoothed_scale_never_exceeds_the_largest_and_is_smooth():
    rng = np.random.default_rng(2)
    kappa_max = np.ones(3000)
    for start in rng.integers(0, 2900, 12):
        kappa_max[start:start + rng.integers(1, 80)] = rng.uniform(0.2, 0.95)
    kappa = smooth_below(kappa_max, 50)
    assert np.all(kappa <= kappa_max) and np.all(kappa >= kappa_max.min() - 1e-15)
    assert np.abs(np.diff(kappa, 2)).max() < 4 * np.pi**2 / (2 * 52) ** 2 * 1.01  # a Hann window's curvature, at most
    far = np.convolve(kappa_max < 1, np.ones(205), mode="same") == 0  # no dip within two half-widths
    assert far.any() and np.all(kappa[far] == 1.0)


def test_each_poses_scale_is_the_largest_inside_the_shrunk_stroke():
    rng = np.random.default_rng(4)
    q = rng.uniform(-1, 1, (200, 6)) * [0.5, 0.5, 0.4, 0.4, 0.4, 0.5]
    margin = 0.005
    kappa = pose_scale_limit(PLATFORM, q, margin)
    lo, hi = PLATFORM.stroke[0] + margin, PLATFORM.stroke[1] - margin
    assert _legs_inside(PLATFORM, kappa[:, None] * q, lo, hi).all()
    cut = kappa < 1
    assert cut.sum() > 50
    assert not _legs_inside(PLATFORM, (kappa[cut] + 1e-9)[:, None] * q[cut], lo, hi).any()


@pytest.fixture(scope="module")
def hot_car():
    log = read_vehicle_log(LOGS / "car-lap.csv")
    return log, cue_log(log, washout_params_from_dict(HOT), PLATFORM)


def test_a_log_that_would_leave_the_stroke_is_brought_back_inside(hot_car):
    log, run = hot_car
    classical = run.summary["classical"]["check"]
    assert not classical["feasible"] and classical["violations"]["stroke"] is not None
    gov = run.summary["governor"]
    assert gov["acted"] and gov["feasible"] and run.check.feasible and run.summary["feasible"]
    margin = WashoutParams().governor.stroke_margin
    assert run.check.L.min() >= PLATFORM.stroke[0] + margin and run.check.L.max() <= PLATFORM.stroke[1] - margin
    np.testing.assert_allclose(run.q, run.kappa[:, None] * run.cue.q)
    # untouched until the first corner, where the classical motion is far inside the stroke
    early = run.cue.t < 10.0
    assert np.all(run.kappa[early] == 1.0) and np.array_equal(run.q[early], run.cue.q[early])
    assert 0.0 < gov["min_scale"] < 1.0 and gov["cut"]["Y"]["max"] > 0.0


def test_a_motion_inside_every_limit_is_left_alone():
    log = read_vehicle_log(LOGS / "aircraft-takeoff.csv")
    run = cue_log(log, WashoutParams(), PLATFORM)
    assert run.summary["classical"]["check"]["feasible"] and not run.summary["governor"]["acted"]
    assert np.array_equal(run.q, run.cue.q) and np.all(run.kappa == 1.0)


def test_a_motion_that_grazes_the_stroke_is_held_its_margin_away():
    """The car lap's classical motion stays inside the stroke but comes within 0.3 mm of its upper end, inside the
    5 mm the check keeps free for the tracking error: the governor scales it by about a percent there, and without
    the margin the motion is left alone."""
    log = read_vehicle_log(LOGS / "car-lap.csv")
    run = cue_log(log, WashoutParams(), PLATFORM)
    stroke = run.summary["classical"]["check"]["violations"]["stroke"]
    assert stroke is not None and 0 < stroke["worst"] < 0.005 and "margin" in stroke["what"]
    assert 0.98 < run.kappa.min() < 1.0 and run.summary["feasible"]
    assert PLATFORM.stroke[1] - 0.005 - 1e-4 < run.check.L.max() <= PLATFORM.stroke[1] - 0.005
    bare = cue_log(log, washout_params_from_dict({"governor": {"stroke_margin": 0.0}}), PLATFORM)
    assert not bare.summary["governor"]["acted"] and PLATFORM.stroke[1] - 1e-3 < bare.check.L.max() < PLATFORM.stroke[1]
