"""Theorem 1's Conditions 1-3, the constants behind them, and the decidability rule."""

import json

import numpy as np
import pytest
from conftest import PAPER_Q0, PAPER_QD, table1_gains

import stewart as st
from stewart.analysis.theorem import V_M, chi, chi_matrix, default_region, mass_bounds, theorem1_conditions, xi_chi_estimate
from stewart.control.functions import ln_cosh, tanh_sig_integral

Q0, QD = PAPER_Q0, PAPER_QD
FAST = dict(samples=400, chi_samples=80, seed=0)  # enough for these decisions, and quick


def _table1(**kw):
    return table1_gains(**kw)


@pytest.fixture(scope="module")
def plant():
    return st.presets.mathworks()


@pytest.fixture(scope="module")
def table1_result(plant):
    return theorem1_conditions(plant, _table1(), Q0, QD)


def test_table1_gains_violate_conditions(table1_result):
    c1, c2, c3 = table1_result
    json.dumps(table1_result, allow_nan=False)
    assert [c["status"] for c in table1_result] == ["violated"] * 3
    m_bar = c1["numbers"]["m_bar"]
    assert 1e3 < m_bar < 3e3
    np.testing.assert_allclose(c1["lhs"], m_bar * 500**2, rtol=1e-14)
    assert c1["rhs"] == 1e6 and c1["lhs"] / c1["rhs"] > 100  # orders of magnitude
    assert c2["lhs"] == 500.0
    np.testing.assert_allclose(c2["rhs"], 1e6 / 4.5e4, rtol=1e-14)
    assert c3["lhs"] < c3["numbers"]["rhs_floor"] <= c3["rhs"]
    for c in table1_result:
        assert c["how"] and c["name"].startswith("Condition")


def test_small_epsilon_and_strong_damping_satisfy_conditions(plant):
    res = theorem1_conditions(plant, _table1(epsilon=1e-3, LD=1e8, KD=2.0), Q0, QD, **FAST)
    assert [c["status"] for c in res] == ["satisfied"] * 3
    assert "sampling" in res[0]["how"] and "Exact" in res[1]["how"]


@pytest.mark.slow
def test_condition1_within_the_margin_is_undecided(plant):
    lo, hi = default_region(Q0, QD)
    m_bar = mass_bounds(plant, lo, hi, samples=FAST["samples"], seed=0)["m_bar"]
    eps = np.sqrt(0.95 * 1e6 / m_bar)  # holds at the estimate, but with only 5 % to spare
    c1 = theorem1_conditions(plant, _table1(epsilon=eps, LD=1.0), Q0, QD, **FAST)[0]
    np.testing.assert_allclose(c1["numbers"]["m_bar"], m_bar, rtol=1e-14)
    assert c1["status"] == "undecided"
    eps_ok = np.sqrt(0.85 * 1e6 / m_bar)
    assert theorem1_conditions(plant, _table1(epsilon=eps_ok, LD=1.0), Q0, QD, **FAST)[0]["status"] == "satisfied"


def test_default_region_pads_ten_percent():
    lo, hi = default_region(Q0, QD)
    w = np.abs(Q0 - QD)
    np.testing.assert_allclose(lo, np.minimum(Q0, QD) - 0.1 * w, rtol=0, atol=1e-15)
    np.testing.assert_allclose(hi, np.maximum(Q0, QD) + 0.1 * w, rtol=0, atol=1e-15)


def test_m_bar_is_a_sampled_max_of_eigenvalues(plant):
    lo, hi = default_region(Q0, QD)
    mb = mass_bounds(plant, lo, hi, samples=300, seed=4)
    lam_at = lambda q: np.linalg.eigvalsh(st.mass_matrix(plant, q))  # noqa: E731
    np.testing.assert_allclose(lam_at(mb["q_m_bar"])[-1], mb["m_bar"], rtol=1e-12)
    np.testing.assert_allclose(lam_at(mb["q_m_low"])[0], mb["m_low"], rtol=1e-12)
    corners = [lo, hi, (lo + hi) / 2]
    fresh = list(np.random.default_rng(123).uniform(lo, hi, (40, 6)))
    for q in corners + fresh:  # never above the (refined) sampled max, never below the min
        lam = lam_at(q)
        assert lam[-1] <= mb["m_bar"] * (1 + 1e-9)
        assert lam[0] >= mb["m_low"] * (1 - 1e-9)
    assert 0 < mb["m_low"] < mb["m_bar"] == mb["mu_M"]


def test_chi_is_the_quadratic_form_of_chi_matrix(plant):
    g = _table1(KP1=[0.5, 1, 2, 1.5, 0.8, 3])
    rng = np.random.default_rng(8)
    for _ in range(5):
        q = rng.uniform(-0.3, 0.3, 6)
        qdot = rng.normal(size=6) * 2
        S = chi_matrix(plant, g, q, QD)
        np.testing.assert_allclose(S, S.T, rtol=0, atol=0)
        np.testing.assert_allclose(chi(plant, g, q, qdot, QD), qdot @ S @ qdot, rtol=1e-10)


def test_xi_chi_bounds_chi_at_fresh_samples(plant):
    g = _table1()
    lo, hi = default_region(Q0, QD)
    xi, q_worst = xi_chi_estimate(plant, g, QD, lo, hi, samples=80, seed=0)
    rng = np.random.default_rng(2024)
    ratios = []
    for _ in range(25):
        q = rng.uniform(lo, hi)
        qdot = rng.normal(size=6) * rng.choice([0.01, 1.0, 10.0])
        ratios.append(abs(chi(plant, g, q, qdot, QD)) / (qdot @ qdot))
    assert max(ratios) <= 1.05 * xi  # up to sampling error
    assert max(ratios) >= 0.2 * xi  # and xi_chi is not wildly loose
    assert np.all(q_worst >= lo - 1e-12) and np.all(q_worst <= hi + 1e-12)


def test_V_M_term_by_term():
    g = _table1(KP1=[1, 2, 1, 1, 0.5, 1], LP2=[1e5, 2e5, 3e5, 1e5, 1e5, 1e5], Gamma=[5, 0, 2])
    dq = np.array([0.3, -0.2, 0.6, 0.2, 0.5, -1.0])
    qdot = np.array([0.1, 0.0, -0.2, 0.0, 0.3, 0.0])
    pt = np.array([-216.9, -30.11, -20.81])
    m_bar, mu_M = 1500.0, 1600.0
    expected = (0.5 * m_bar * qdot @ qdot
                + g.epsilon * mu_M * np.linalg.norm(g.KP1 * dq) * np.linalg.norm(qdot)
                + 1e6 / 0.5 * ln_cosh(g.KP1 * dq).sum()
                + 3e5 * np.linalg.norm(tanh_sig_integral(dq, g.KP2, 0.6))
                + 0.5 / 2.0 * (pt[0] ** 2 + pt[2] ** 2))  # Gamma_2 = 0: left out
    np.testing.assert_allclose(V_M(g, m_bar, mu_M, dq, qdot, pt), expected, rtol=1e-13)


def test_table1_V_M0_matches_its_parts(table1_result, plant):
    c3 = table1_result[2]
    n = c3["numbers"]
    g = _table1()
    dq0 = Q0 - QD
    by_hand = (1e6 * ln_cosh(dq0).sum() + 1e6 * np.linalg.norm(tanh_sig_integral(dq0, 1.0, 0.6))
               + 0.5 / 5 * np.sum((g.phi0 - plant.phi) ** 2))  # qdot0 = 0
    np.testing.assert_allclose(n["V_M0"], by_hand, rtol=1e-12)
    np.testing.assert_allclose(c3["rhs"], (1 + np.sqrt(by_hand / (2 * n["m_bar"]))) ** 2, rtol=1e-12)
    np.testing.assert_allclose(c3["lhs"], 4.5e4 / (2 * 500 * n["xi_chi"]), rtol=1e-12)


def test_chi_radii_are_the_spectral_radii_of_chi_matrix_pose_by_pose():
    """The stacked evaluation (all poses' M and complex-step partials at once) against chi_matrix at
    each pose, on both presets and far from home; a pose where M is not finite gives nan."""
    from stewart.analysis.theorem import chi_radii
    gains = table1_gains()
    rng = np.random.default_rng(7)
    for platform in (st.presets.mathworks(), st.presets.liu_6_3()):
        Q = rng.uniform(-0.3, 0.3, (25, 6))
        radii = chi_radii(platform, gains, Q, PAPER_QD - 0.4)
        each = [np.abs(np.linalg.eigvalsh(chi_matrix(platform, gains, q, PAPER_QD - 0.4))).max() for q in Q]
        np.testing.assert_allclose(radii, each, rtol=1e-12)
    bad = np.zeros((2, 6))
    bad[1, 2] = np.inf
    radii = chi_radii(st.presets.mathworks(), gains, bad, PAPER_QD)
    assert np.isfinite(radii[0]) and np.isnan(radii[1])


def test_refine_max_with_a_batch_finds_the_maximum_the_scalar_search_finds():
    """refine_max's batched value-and-gradient (one call at seven poses) against its scalar form, on a
    smooth function whose maximum is known: inside the box, and on its face (the step turns back there)."""
    from stewart.analysis.bounds import refine_max
    lower, upper = -np.ones(6), np.ones(6)
    for peak in (np.array([0.3, -0.2, 0.1, 0.5, -0.4, 0.0]), np.array([1.5, -0.2, 0.1, 0.5, -0.4, 0.0])):
        calls = []

        def f(q, peak=peak):
            return float(-np.sum((q - peak) ** 2) + 3.0)

        def batch(Q, peak=peak):
            calls.append(len(Q))
            return -np.sum((Q - peak) ** 2, axis=1) + 3.0

        start = np.zeros(6)
        scalar_val, scalar_q = refine_max(f, start, lower, upper)
        val, q = refine_max(f, start, lower, upper, batch=batch)
        expected = np.clip(peak, lower, upper)
        np.testing.assert_allclose(q, expected, atol=1e-6)
        np.testing.assert_allclose(scalar_q, expected, atol=1e-6)
        assert val == pytest.approx(f(expected), abs=1e-10) and val >= f(start)
        assert calls and set(calls) == {7} and np.all(q >= lower) and np.all(q <= upper)
