"""The vestibular model against closed forms (the otolith's and the canals' step responses) and the perception
scores against cases with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from stewart.cueing.params import Vestibular
from stewart.cueing.vestibular import perceive, perception_scores

T = np.arange(0.0, 60.0, 0.01)


def test_the_otoliths_step_response_is_the_closed_form():
    """(tau_a s + 1) / ((tau_L s + 1)(tau_S s + 1)) of a unit step: 1 + (tau_a - tau_L) / (tau_L - tau_S) e^(-t/tau_L)
    + (tau_a - tau_S) / (tau_S - tau_L) e^(-t/tau_S), by partial fractions."""
    p = Vestibular()
    ta, tl, ts = p.otolith_tau
    f = np.zeros((len(T), 3))
    f[:, 1] = 1.0
    got, rate = perceive(T, f, np.zeros((len(T), 3)), p)
    want = 1 + (ta - tl) / (tl - ts) * np.exp(-T / tl) + (ta - ts) / (ts - tl) * np.exp(-T / ts)
    np.testing.assert_allclose(got[:, 1], want, atol=1e-10)
    assert np.all(got[:, [0, 2]] == 0.0) and np.all(rate == 0.0)
    assert got[:, 1].max() > 2.0  # the otoliths' lead: a step is felt more than twice its size at first


def test_the_canals_step_response_is_the_closed_form():
    """tau_L tau_a s^2 / ((tau_L s + 1)(tau_a s + 1)) of a unit step of angular rate: (tau_a e^(-t/tau_L) - tau_L
    e^(-t/tau_a)) / (tau_a - tau_L): felt at once, then fading with the cupula and below zero with the adaptation."""
    p = Vestibular(canal_tau=[5.73, 80.0])
    tl, ta = p.canal_tau
    w = np.zeros((len(T), 3))
    w[:, 2] = 1.0
    _, got = perceive(T, np.zeros((len(T), 3)), w, p)
    want = (ta * np.exp(-T / tl) - tl * np.exp(-T / ta)) / (ta - tl)
    np.testing.assert_allclose(got[:, 2], want, atol=1e-10)
    assert got[0, 2] == pytest.approx(1.0) and got[-1, 2] < 0.0


def test_the_scores_are_zero_and_one_for_the_same_cue_and_scale_free_in_correlation():
    rng = np.random.default_rng(5)
    v = rng.normal(size=(500, 3))
    same = perception_scores(v, v)
    assert all(s["rmse"] == 0.0 and s["correlation"] == pytest.approx(1.0) for s in same.values())
    half = perception_scores(0.5 * v, v)
    for j, axis in enumerate("xyz"):
        assert half[axis]["correlation"] == pytest.approx(1.0)
        assert half[axis]["rmse"] == pytest.approx(0.5 * np.sqrt(np.mean(v[:, j] ** 2)))
    flat = perception_scores(np.zeros((500, 3)), v)
    assert flat["x"]["correlation"] is None and flat["x"]["rmse"] == pytest.approx(np.sqrt(np.mean(v[:, 0] ** 2)))
