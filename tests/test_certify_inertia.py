"""Proven eigenvalue bounds of M over boxes (stewart.certify.inertia) against independent truths:
dense sampling of the compiled mass matrix (stewart.fast, its own kernels) refined by scipy,
numpy's eigenvalues at a point, Arb's own eigenvalue enclosures, complex-step partials."""

from fractions import Fraction

import numpy as np
import pytest
from conftest import table1_gains  # noqa: E402
from flint import arb_mat
from scipy.optimize import minimize
from scipy.stats import ortho_group

import stewart as st
from stewart import fast
from stewart.analysis.theorem import chi_matrix
from stewart.certify.arb import box_balls, lower_bound, upper_bound
from stewart.certify.dual import dual_box, gradients, values
from stewart.certify.inertia import (
    MassConstants,
    XiChiBound,
    leaf_eigen_bounds,
    mass_constants,
    mass_enclosure,
    spectral_radius_bound,
    symmetric_eigen_range,
    xi_chi_bound,
)
from stewart.dynamics import mass_matrix, mass_matrix_partials
from stewart.errors import ValidationError

MW = st.presets.mathworks()
LIU = st.presets.liu_6_3()


def _random_box(rng):
    centre = rng.uniform(-0.3, 0.3, 6)
    half = rng.uniform(0.02, 0.1)
    return centre - half, centre + half


def _dense_extremes(platform, lo, hi, n=20000, seed=0):
    """Largest lambda_max and smallest lambda_min met over n uniform samples and the 64 corners,
    each refined by scipy's L-BFGS-B: the witness truth (values of the true function)."""
    rng = np.random.default_rng(seed)
    corners = np.array(np.meshgrid(*zip(lo, hi), indexing="ij")).reshape(6, -1).T
    Q = np.vstack([corners, rng.uniform(lo, hi, (n, 6))])
    eig = np.linalg.eigvalsh(fast.mass_matrix(platform, Q))
    lam = lambda q, i: float(np.linalg.eigvalsh(fast.mass_matrix(platform, q))[i])  # noqa: E731
    bounds = list(zip(lo, hi))
    top = minimize(lambda q: -lam(q, -1), Q[np.argmax(eig[:, -1])], method="L-BFGS-B", bounds=bounds)
    low = minimize(lambda q: lam(q, 0), Q[np.argmin(eig[:, 0])], method="L-BFGS-B", bounds=bounds)
    return min(float(eig[:, 0].min()), float(low.fun)), max(float(eig[:, -1].max()), float(-top.fun))


# One box per way the branch and bound ends (seeds of `_random_box`; an odd seed gets 20 leaves, an
# even one 3), not twenty boxes down the same few ways. The two tightest of the twenty boxes this
# family used to hold (m_bar within 1.7 % and 1.9 % of the sampled maximum, m_low within 2 % and 5 %
# of the minimum) are kept: they are the ones that catch a bound a few per cent off.
#   mathworks 7   converged (both gaps reach rel_gap in 18 leaves): the tightest box;
#   mathworks 11  the 20-leaf budget runs out with m_low proven positive: the second tightest;
#   mathworks 15  the 20-leaf budget runs out with m_low not proven (a lower bound <= 0 is sound too);
#   mathworks 2   3 leaves, m_low proven;
#   mathworks 4   3 leaves, m_low not proven;
#   liu-6-3 16, 17  the other preset's geometry and masses, with 3 and with 20 leaves.
CASES = [("mathworks", MW, s) for s in (7, 11, 15, 2, 4)] + [("liu-6-3", LIU, s) for s in (16, 17)]


@pytest.mark.parametrize("name, platform, seed", CASES, ids=[f"{c[0]}-{c[2]}" for c in CASES])
@pytest.mark.slow
def test_bounds_enclose_dense_sampled_extremes(name, platform, seed):
    lo, hi = _random_box(np.random.default_rng(seed))
    res = mass_constants(platform, lo, hi, max_leaves=20 if seed % 2 else 3, samples=50, seed=seed)
    true_min, true_max = _dense_extremes(platform, lo, hi, seed=seed + 100)
    assert res.m_bar >= true_max
    assert res.m_low <= true_min
    # the witness side: values met at poses of the box, below the proof
    assert res.m_low <= res.m_low_sampled and res.m_bar_sampled <= res.m_bar
    for q, value, i in ((res.q_m_bar_sampled, res.m_bar_sampled, -1), (res.q_m_low_sampled, res.m_low_sampled, 0)):
        assert np.all((lo <= np.array(q)) & (np.array(q) <= hi))
        assert value == pytest.approx(np.linalg.eigvalsh(mass_matrix(platform, q))[i], rel=1e-12)


@pytest.mark.parametrize("platform", [MW, LIU], ids=["mathworks", "liu-6-3"])
def test_degenerate_box_gives_numpys_eigenvalues(platform):
    q = np.array([0.12, -0.05, 0.2, 0.1, -0.15, 0.25])
    res = mass_constants(platform, q, q)
    w = np.linalg.eigvalsh(mass_matrix(platform, q))
    assert res.m_bar == pytest.approx(w[-1], rel=1e-9) and res.m_low == pytest.approx(w[0], rel=1e-9)
    assert res.m_low <= w[0] * (1 + 1e-13) and res.m_bar >= w[-1] * (1 - 1e-13)
    assert res.leaves == 1 and res.converged and res.m_low_proven


def test_branch_and_bound_closes_the_gap_on_a_small_box():
    q = np.array([0.05, -0.02, 0.1, 0.05, -0.1, 0.08])
    res = mass_constants(MW, q - 0.004, q + 0.004, max_leaves=64, rel_gap=0.02)
    assert res.converged and res.gap_bar <= 1.02 and res.gap_low <= 1.02
    true_min, true_max = _dense_extremes(MW, q - 0.004, q + 0.004, n=4000)
    assert res.m_low <= true_min <= res.m_low_sampled * (1 + 1e-12)
    assert res.m_bar_sampled * (1 - 1e-12) <= true_max <= res.m_bar


@pytest.mark.slow
def test_more_leaves_never_loosen_and_budget_is_respected():
    lo, hi = _random_box(np.random.default_rng(7))
    coarse = mass_constants(MW, lo, hi, max_leaves=1, rel_gap=1e-6, samples=20)
    fine = mass_constants(MW, lo, hi, max_leaves=12, rel_gap=1e-6, samples=20)
    assert coarse.leaves == 1 and fine.leaves == 12 and not fine.converged
    assert fine.m_bar <= coarse.m_bar and fine.m_low >= coarse.m_low
    assert fine.m_bar < coarse.m_bar and fine.m_low > coarse.m_low  # bisection does tighten


def test_mass_enclosure_contains_the_compiled_model_and_its_partials():
    rng = np.random.default_rng(3)
    lo, hi = _random_box(rng)
    M_box, M_centre, D, dq = mass_enclosure(MW, lo, hi)
    Q = rng.uniform(lo, hi, (200, 6))
    Ms = fast.mass_matrix(MW, Q)
    M_lo, M_hi = lower_bound(M_box), upper_bound(M_box)
    assert np.all((M_lo <= Ms) & (Ms <= M_hi))
    D_lo, D_hi = lower_bound(D), upper_bound(D)
    for q in Q[:20]:
        A = mass_matrix_partials(MW, q)  # complex-step derivatives: an independent route
        assert np.all((D_lo <= A + 1e-9 * np.abs(A).max()) & (A - 1e-9 * np.abs(A).max() <= D_hi))
    c = 0.5 * (lo + hi)
    Mc = mass_matrix(MW, c)
    assert np.all((lower_bound(M_centre) <= Mc + 1e-9) & (Mc - 1e-9 <= upper_bound(M_centre)))


def test_mass_enclosure_is_computed_once_per_leaf_and_kept_read_only():
    """The mass constants, xi_chi and the disturbance speeds ask for the same leaves: the second ask
    is the kept result, which no caller can change."""
    lo, hi = _random_box(np.random.default_rng(5))
    first = mass_enclosure(MW, lo, hi)
    again = mass_enclosure(MW, lo.copy(), hi.copy())
    assert all(a is b for a, b in zip(first, again))
    with pytest.raises(ValueError):
        first[0][0, 0] = 0.0


def test_dual_numbers_at_a_point_match_complex_step_partials():
    q = np.array([0.1, 0.2, -0.1, 0.2, 0.1, -0.3])
    M_dual = st.dynamics.model._mass_matrix(LIU, dual_box(box_balls(q, q)))
    A = mass_matrix_partials(LIU, q)
    D = gradients(M_dual, 6)
    mid = 0.5 * (lower_bound(D) + upper_bound(D))
    assert np.max(np.abs(mid - A)) <= 1e-9 * np.abs(A).max()
    M = values(M_dual)
    assert np.max(np.abs(0.5 * (lower_bound(M) + upper_bound(M)) - mass_matrix(LIU, q))) <= 1e-12 * 2000


@pytest.mark.parametrize("seed", range(6))
def test_symmetric_eigen_range_encloses_arbs_eigenvalues(seed):
    rng = np.random.default_rng(seed)
    Q = ortho_group.rvs(6, random_state=seed)
    w = np.sort(rng.uniform(1, 1000, 6))
    if seed % 2:
        w[:2] = w[0]  # a double eigenvalue, as M has at home by symmetry
    A = Q @ np.diag(w) @ Q.T
    A = 0.5 * (A + A.T)
    lo, hi = symmetric_eigen_range(A)
    eig = arb_mat(A.tolist()).eig(multiple=True)  # Arb's own rigorous enclosures of the float matrix's eigenvalues
    reals = [e.real for e in eig]
    assert lo <= min(float(r.lower()) for r in reals) and max(float(r.upper()) for r in reals) <= hi
    assert hi - lo <= (w[-1] - w[0]) * (1 + 1e-10) + 1e-9


@pytest.mark.parametrize("seed", range(6))
def test_spectral_radius_bound_is_above_numpys(seed):
    rng = np.random.default_rng(seed)
    R = rng.uniform(0, 1, (6, 6)) * (rng.uniform(0, 1, (6, 6)) < 0.7)
    R = R + R.T
    w, V = np.linalg.eigh(R)
    rho = float(np.abs(w).max())
    # A proven lower bound on rho: the Rayleigh quotient at numpy's Perron vector, in exact
    # rational arithmetic (numpy's rho itself may sit an ulp above the true one).
    x = [Fraction(float(v)) for v in V[:, np.argmax(np.abs(w))]]
    Rq = [[Fraction(float(r)) for r in row] for row in R]
    rayleigh = sum(x[i] * Rq[i][j] * x[j] for i in range(6) for j in range(6)) / sum(v * v for v in x)
    bound = spectral_radius_bound(R)
    assert rayleigh <= Fraction(bound) <= Fraction(float(np.abs(R).sum(axis=1).max() * (1 + 1e-15)))
    assert bound <= rho * (1 + 1e-6)  # at the Perron vector the ratio is sharp


def test_leaf_bounds_widen_with_the_box():
    q = np.array([0.0, 0.1, 0.0, 0.1, 0.0, 0.0])
    inner = leaf_eigen_bounds(MW, q - 0.01, q + 0.01)
    outer = leaf_eigen_bounds(MW, q - 0.03, q + 0.03)
    w = np.linalg.eigvalsh(mass_matrix(MW, q))
    assert outer[0] <= inner[0] <= w[0] and w[-1] <= inner[1] <= outer[1]


@pytest.mark.parametrize("kwargs, field", [
    ({"lower": np.zeros(5)}, "lower, upper"),
    ({"lower": np.full(6, np.nan)}, "lower, upper"),
    ({"lower": np.full(6, 0.2)}, "lower, upper"),
    ({"lower": np.full(6, 1e-3j)}, "lower, upper"),
    ({"lower": "abc"}, "lower, upper"),
    ({"max_leaves": 0}, "max_leaves"),
    ({"max_leaves": 2.5}, "max_leaves"),
    ({"rel_gap": 0.0}, "rel_gap"),
    ({"rel_gap": float("inf")}, "rel_gap"),
    ({"rel_gap": "0.1"}, "rel_gap"),
    ({"samples": -1}, "samples"),
    ({"seed": True}, "seed"),
    ({"platform": "mathworks"}, "platform"),
])
def test_bad_input_names_the_argument(kwargs, field):
    args = {"platform": MW, "lower": np.full(6, -0.1), "upper": np.full(6, 0.1), **kwargs}
    with pytest.raises(ValidationError) as err:
        mass_constants(**args)
    assert err.value.field == field and "mass_constants" in str(err.value)


def test_result_is_frozen():
    q = np.zeros(6)
    res = mass_constants(MW, q, q)
    assert isinstance(res, MassConstants)
    with pytest.raises(AttributeError):
        res.m_bar = 0.0


def _rho_chi(platform, gains, q, qd):
    return float(np.abs(np.linalg.eigvalsh(chi_matrix(platform, gains, q, qd))).max())


@pytest.mark.parametrize("platform, kp1", [(MW, 1.0), (LIU, 5.0)], ids=["mathworks-KP1=1", "liu-6-3-KP1=5"])
def test_xi_chi_bound_at_a_point_is_the_spectral_radius(platform, kp1):
    gains = table1_gains(KP1=kp1)
    q, qd = np.array([0.1, -0.05, 0.15, 0.1, -0.2, 0.1]), np.array([0.0, 0.1, 0.0, -0.1, 0.0, 0.2])
    res = xi_chi_bound(platform, gains, qd, q, q, samples=5)
    truth = _rho_chi(platform, gains, q, qd)  # complex-step partials of M: an independent route
    assert isinstance(res, XiChiBound) and res.leaves == 1
    assert res.xi_chi == pytest.approx(truth, rel=1e-9) and res.xi_chi >= truth * (1 - 1e-12)


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.slow
def test_xi_chi_bound_encloses_dense_sampled_maximum(seed):
    rng = np.random.default_rng(50 + seed)
    platform = (MW, LIU)[seed % 2]
    gains = table1_gains(KP1=(1.0, 5.0)[seed // 2])
    lo, hi = _random_box(rng)
    qd = rng.uniform(-0.3, 0.3, 6)
    res = xi_chi_bound(platform, gains, qd, lo, hi, max_leaves=3, samples=20, seed=seed)
    # the 64 corners and 100 inner samples: each evaluation of S(q) costs 2 ms of complex-step partials,
    # and the maximum of these boxes lies at a corner (600 samples found the same truth, to the bit)
    Q = np.vstack([np.array(np.meshgrid(*zip(lo, hi), indexing="ij")).reshape(6, -1).T,
                   rng.uniform(lo, hi, (100, 6))])
    vals = [_rho_chi(platform, gains, q, qd) for q in Q]
    refined = minimize(lambda q: -_rho_chi(platform, gains, q, qd), Q[int(np.argmax(vals))], method="L-BFGS-B",
                       bounds=list(zip(lo, hi)), options={"maxiter": 30})
    truth = max(max(vals), -float(refined.fun))
    assert res.xi_chi >= truth
    assert res.xi_chi_sampled <= res.xi_chi
    assert res.xi_chi_sampled == pytest.approx(_rho_chi(platform, gains, np.array(res.q_sampled), qd), rel=1e-12)


@pytest.mark.parametrize("kwargs, field", [
    ({"gains": None}, "gains"),
    ({"qd": np.zeros(5)}, "qd"),
    ({"qd": [np.nan] * 6}, "qd"),
    ({"lower": np.full(6, 0.3)}, "lower, upper"),
    ({"max_leaves": -3}, "max_leaves"),
])
def test_xi_chi_bad_input_names_the_argument(kwargs, field):
    args = {"platform": MW, "gains": table1_gains(), "qd": np.zeros(6), "lower": np.full(6, -0.1),
            "upper": np.full(6, 0.1), **kwargs}
    with pytest.raises(ValidationError) as err:
        xi_chi_bound(**args)
    assert err.value.field == field and "xi_chi_bound" in str(err.value)
