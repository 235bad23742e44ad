"""Proven force bounds over boxes of poses (stewart.certify): checked against dense sampling, the
float bound at a point, monotone refinement and a known singular crossing."""

import numpy as np
import pytest

import stewart as st
from stewart.analysis.bounds import force_bound as float_force_bound
from stewart.analysis.bounds import force_bound_along, peak_force, peak_force_along, refine_max
from stewart.certify import BoxEnclosure, certify_gains, enclose_box, force_bound
from stewart.control.gains import BoundedGains
from stewart.errors import ValidationError

#: The `paper` scenario's TCAC gains (scenarios/paper.toml).
PAPER_TCAC = BoundedGains(LP1=5e4, LP2=5e4, LD=1e5, KP1=1.0, KP2=1.0, KD=0.2, alpha=0.6, Gamma=5.0,
                          epsilon=500.0, phi_min=[1000.0, 62.0, 31.0], phi_max=[1300.0, 108.0, 72.0],
                          phi0=[1000.0, 62.0, 31.0])
Q_REF = np.array([0.1, 0.0, 0.05, 0.02, -0.03, 0.1])


def random_box(rng, half_min=0.02, half_max=0.1):
    """A seeded box: centre within 0.3 of home, one half-width in [half_min, half_max] (m and rad)."""
    centre = rng.uniform(-0.3, 0.3, 6)
    half = rng.uniform(half_min, half_max)
    return centre - half, centre + half


def dense_maximum(platform, lo, hi, gains, seed, samples=20_000, form="rowwise"):
    """Per-leg maximum of the float row-wise bound (``form="rowwise"``) or of the peak force
    (``form="peak"``, the largest |tau_i| the law can command at a pose): 20k seeded samples, then
    L-BFGS-B per leg."""
    rng = np.random.default_rng(seed)
    Q = rng.uniform(lo, hi, (samples, 6))
    if form == "peak":
        row, at = peak_force_along(platform, Q, gains), (lambda q: peak_force(platform, q, gains))
    else:
        row, at = force_bound_along(platform, Q, gains).rowwise, (lambda q: float_force_bound(platform, q, gains).rowwise)
    best = row.max(axis=0)
    for leg in range(6):
        val, _ = refine_max(lambda q, i=leg: float(at(q)[i]), Q[int(np.argmax(row[:, leg]))], lo, hi)
        best[leg] = max(best[leg], val)
    return best


# One box per path through the branch and bound (seeds of `random_box`, 100 + seed), not twenty boxes
# down the same few paths: the per-leaf enclosures are checked entrywise on their own
# (test_leaf_enclosures_contain_sampled_values), so what these add is the search around them.
#   mathworks 9   the root alone proves the gap (one leaf, no split);
#   mathworks 3   every leaf proven regular, a few splits (8 leaves);
#   mathworks 7   a leaf not proven regular at first is split until its children are (16 leaves);
#   mathworks 15  a deep refinement, irregular leaves at several depths (117 leaves);
#   mathworks 12  the budget runs out first (64 leaves, gap above 1 + rel_gap): the bound of an
#                 unfinished search must hold too;
#   liu-6-3 3     the worse-conditioned preset (|J^-1| and the bound about six times mathworks');
#                 its boxes are kept to half-widths 0.01-0.02 so that a few hundred leaves prove
#                 them regular.
CASES = [("mathworks", 9, 0.02, 0.1, 512), ("mathworks", 3, 0.02, 0.1, 512), ("mathworks", 7, 0.02, 0.1, 512),
         ("mathworks", 15, 0.02, 0.1, 512), ("mathworks", 12, 0.02, 0.1, 64), ("liu-6-3", 3, 0.01, 0.02, 512)]


@pytest.mark.slow
@pytest.mark.parametrize("preset,seed,half_min,half_max,max_leaves", CASES)
def test_upper_bounds_dense_sampled_maximum(preset, seed, half_min, half_max, max_leaves):
    platform = st.presets.by_name(preset)
    lo, hi = random_box(np.random.default_rng(100 + seed), half_min, half_max)
    cert = force_bound(platform, lo, hi, PAPER_TCAC, rel_gap=1.0, max_leaves=max_leaves)
    sampled = dense_maximum(platform, lo, hi, PAPER_TCAC, seed)
    assert cert.singular_leaf is None and np.all(np.isfinite(cert.upper))  # else the check below is empty
    assert np.all(cert.upper_rowwise >= sampled), (cert.upper_rowwise, sampled)
    # upper (the smaller of the peak and the row-wise bound per leaf) bounds the largest force itself
    peak = dense_maximum(platform, lo, hi, PAPER_TCAC, seed, form="peak")
    assert np.all(cert.upper >= peak) and np.all(cert.upper <= cert.upper_rowwise), (cert.upper, peak)
    assert cert.upper39 >= cert.upper_rowwise.max()  # the row-wise bound's maximum is below (39)'s
    assert np.all(cert.upper >= cert.lower) and cert.gap >= 1.0
    if max_leaves < 512:  # the case is there for the budget stop: make sure it is the one taken
        assert cert.leaves == max_leaves and cert.gap > 2.0


def test_upper_bounds_dense_sampled_maximum_quick():
    platform = st.presets.mathworks()
    lo, hi = random_box(np.random.default_rng(7))
    cert = force_bound(platform, lo, hi, PAPER_TCAC, rel_gap=0.5, max_leaves=16)
    assert np.all(cert.upper_rowwise >= dense_maximum(platform, lo, hi, PAPER_TCAC, 7))
    assert np.all(cert.upper >= dense_maximum(platform, lo, hi, PAPER_TCAC, 7, form="peak"))


def test_degenerate_box_equals_float_bound():
    platform = st.presets.mathworks()
    cert = force_bound(platform, Q_REF, Q_REF, PAPER_TCAC)
    ref = float_force_bound(platform, Q_REF, PAPER_TCAC)
    assert np.all(cert.upper_rowwise >= ref.rowwise) and cert.upper39 >= ref.bound39
    np.testing.assert_allclose(cert.upper_rowwise, ref.rowwise, rtol=1e-12)
    np.testing.assert_allclose(cert.upper39, ref.bound39, rtol=1e-12)
    # upper is now the peak form (signs of J^-T Y kept), 1e-4 below the row-wise bound at this pose
    peak = peak_force(platform, Q_REF, PAPER_TCAC)
    assert np.all(cert.upper >= peak)
    np.testing.assert_allclose(cert.upper, peak, rtol=1e-12)
    np.testing.assert_allclose(cert.lower, peak, rtol=0)
    assert cert.leaves == 1 and cert.gap == pytest.approx(1.0, abs=1e-12)


@pytest.mark.slow
def test_refining_never_raises_upper_and_gap_shrinks():
    platform = st.presets.mathworks()
    lo, hi = Q_REF - 0.01, Q_REF + 0.01
    coarse = force_bound(platform, lo, hi, PAPER_TCAC, rel_gap=1e-6, max_leaves=8)
    fine = force_bound(platform, lo, hi, PAPER_TCAC, rel_gap=1e-6, max_leaves=128)
    assert np.all(fine.upper <= coarse.upper) and fine.upper39 <= coarse.upper39
    assert fine.gap < coarse.gap
    for c in (coarse, fine):
        assert np.all(c.upper >= c.lower)
        # the witness is a pose of the box and lower is the float peak force there (the quantity upper bounds)
        assert np.all(c.witness >= lo) and np.all(c.witness <= hi)
        np.testing.assert_array_equal(c.lower, peak_force(platform, c.witness, PAPER_TCAC))


@pytest.mark.slow
def test_certify_gains_reuses_enclosure():
    platform = st.presets.mathworks()
    lo, hi = Q_REF - 0.01, Q_REF + 0.01
    # rel_gap far below reach: both spend the whole budget, splitting in the same order
    enc = enclose_box(platform, lo, hi, rel_gap=1e-9, max_leaves=32, gains=PAPER_TCAC)
    assert isinstance(enc, BoxEnclosure) and enc.n_leaves == enc.leaves.shape[0] <= 32
    # the leaves tile the box: volumes add up and every leaf is inside
    vol = np.prod(enc.leaves[:, 1] - enc.leaves[:, 0], axis=1).sum()
    assert vol == pytest.approx(np.prod(hi - lo), rel=1e-9)
    assert np.all(enc.leaves[:, 0] >= lo) and np.all(enc.leaves[:, 1] <= hi)
    cert = certify_gains(enc, PAPER_TCAC)
    direct = force_bound(platform, lo, hi, PAPER_TCAC, rel_gap=1e-9, max_leaves=32)
    assert direct.leaves == cert.leaves == 32
    np.testing.assert_array_equal(cert.upper, direct.upper)
    # another gain set on the same leaves: still above a dense-sampled maximum
    other = BoundedGains(LP1=2e5, LP2=0.0, LD=3e4, KP1=1.0, KP2=1.0, KD=1.0, alpha=1.0, Gamma=0.0,
                         epsilon=0.0, phi_min=[900.0, 50.0, 20.0], phi_max=[1500.0, 120.0, 80.0],
                         phi0=[900.0, 50.0, 20.0])
    cert2 = certify_gains(enc, other)
    assert np.all(cert2.upper_rowwise >= dense_maximum(platform, lo, hi, other, 3, samples=5000))
    assert np.all(cert2.upper >= dense_maximum(platform, lo, hi, other, 3, samples=5000, form="peak"))
    assert np.all(cert2.upper >= cert2.lower)


@pytest.mark.slow
def test_singular_crossing_gives_inf_and_names_a_leaf_near_it():
    platform = st.presets.mathworks()
    q0, qd = np.array([0.6, 0.4, 1.2, 0.4, 1, 2]), np.array([0.3, 0.2, 0.6, 0.2, 0.5, 1])
    scan = st.scan_path(platform, q0, qd)
    assert scan.crosses_singularity
    q_cross = q0 + scan.crossings[0] * (qd - q0)
    half = 0.01
    cert = force_bound(platform, q_cross - half, q_cross + half, PAPER_TCAC, max_leaves=2048)
    assert np.all(np.isinf(cert.upper)) and np.isinf(cert.upper39) and np.isinf(cert.gap)
    lo, hi = cert.singular_leaf
    assert np.all(lo >= q_cross - half) and np.all(hi <= q_cross + half)
    assert np.max(hi - lo) < 1e-5  # bisected down to the minimum width
    # independent check: det J changes sign across the leaf, or J is nearly singular there
    corners = st.analysis.bounds.box_corners(lo, hi)
    dets = [np.linalg.det(st.jacobian(platform, c)) for c in corners]
    sigma = np.linalg.svd(st.jacobian(platform, 0.5 * (lo + hi)), compute_uv=False)[-1]
    assert min(dets) <= 0 <= max(dets) or sigma < 1e-4


@pytest.mark.parametrize("kwargs,field", [
    (dict(lower=np.zeros(5)), "box"),
    (dict(lower=np.full(6, 0.1), upper=np.zeros(6)), "box"),
    (dict(upper=np.array([np.nan] * 6)), "box"),
    (dict(gains="paper"), "gains"),
    (dict(rel_gap=0.0), "rel_gap"),
    (dict(max_leaves=0), "max_leaves"),
    (dict(max_leaves=True), "max_leaves"),
    (dict(samples=-1), "samples"),
    (dict(seed=1.5), "seed"),
    (dict(platform="mathworks"), "platform"),
])
def test_bad_input_names_the_argument(kwargs, field):
    args = dict(platform=st.presets.mathworks(), lower=np.zeros(6), upper=np.full(6, 0.01), gains=PAPER_TCAC)
    args.update(kwargs)
    with pytest.raises(ValidationError) as err:
        force_bound(**args)
    assert err.value.field == field


def test_certify_gains_refuses_bad_arguments():
    enc = enclose_box(st.presets.mathworks(), Q_REF, Q_REF)
    with pytest.raises(ValidationError) as err:
        certify_gains(enc, {"LP1": 1})
    assert err.value.field == "gains"
    with pytest.raises(ValidationError) as err:
        certify_gains("box", PAPER_TCAC)
    assert err.value.field == "enclosure"


@pytest.mark.slow
@pytest.mark.parametrize("preset,half", [("mathworks", 0.01), ("liu-6-3", 0.002)])
def test_leaf_enclosures_contain_sampled_values(preset, half):
    """Entrywise: |J^-T| and |Y| at 2000 seeded poses of one leaf never exceed its bounds."""
    from stewart.certify.enclose import leaf_bounds
    platform = st.presets.by_name(preset)
    lo, hi = Q_REF - half, Q_REF + half
    leaf = leaf_bounds(platform, lo, hi)
    assert leaf.regular
    Q = np.vstack([st.analysis.bounds.box_corners(lo, hi), np.random.default_rng(11).uniform(lo, hi, (2000, 6))])
    JinvT = np.abs(np.linalg.inv(np.transpose([st.jacobian(platform, q) for q in Q], (0, 2, 1))))
    Y = np.abs([st.gravity_regressor(platform, q) for q in Q])
    assert np.all(JinvT <= leaf.JinvT_abs) and np.all(Y <= leaf.Y_abs)
    # and the bounds are not vacuous: within a factor 1.5 of the sampled maxima on the large entries
    big = JinvT.max(axis=0) > 0.1 * JinvT.max()
    assert np.all(leaf.JinvT_abs[big] <= 1.5 * JinvT.max(axis=0)[big])


@pytest.mark.slow
def test_gap_within_ten_percent_at_half_width_005():
    platform = st.presets.mathworks()
    centre = np.random.default_rng(0).uniform(-0.3, 0.3, 6)
    cert = force_bound(platform, centre - 0.05, centre + 0.05, PAPER_TCAC, rel_gap=0.10)
    assert cert.singular_leaf is None and cert.gap <= 1.10
    assert cert.upper_rowwise.max() >= dense_maximum(platform, centre - 0.05, centre + 0.05, PAPER_TCAC, 0).max()
    assert cert.upper.max() >= dense_maximum(platform, centre - 0.05, centre + 0.05, PAPER_TCAC, 0, form="peak").max()


def test_gain_free_enclosure_certifies_any_gains():
    """enclose_box without gains (steered by the row sums of |J^-T|) still bounds a gain set's maximum."""
    platform = st.presets.mathworks()
    lo, hi = Q_REF - 0.02, Q_REF + 0.02
    enc = enclose_box(platform, lo, hi, rel_gap=0.05, max_leaves=64)
    assert enc.singular_leaf is None and 1 < enc.n_leaves <= 64
    cert = certify_gains(enc, PAPER_TCAC)
    assert np.all(cert.upper_rowwise >= dense_maximum(platform, lo, hi, PAPER_TCAC, 5, samples=5000))
    assert np.all(cert.upper >= dense_maximum(platform, lo, hi, PAPER_TCAC, 5, samples=5000, form="peak"))
    assert np.all(cert.upper >= cert.lower) and 1.0 <= cert.gap < 1.5


def test_a_leaf_is_enclosed_once_per_platform_and_kept_read_only():
    """Certificates over one box with other gains walk the same gain-free tree: a second one computes
    no leaf again, and the kept bounds cannot be changed behind a later certificate's back."""
    from stewart.certify.enclose import _leaf_bounds, leaf_bounds
    platform = st.presets.mathworks()
    lo, hi = Q_REF - 0.004, Q_REF + 0.004
    leaf = leaf_bounds(platform, lo, hi)
    assert leaf_bounds(platform, lo.copy(), hi.copy()) is leaf
    assert leaf_bounds(st.presets.mathworks(), lo, hi) is leaf  # the same numbers in another object
    with pytest.raises(ValueError):
        leaf.JinvT_abs[0, 0] = 0.0
    first = force_bound(platform, lo, hi, PAPER_TCAC, rel_gap=1e-9, max_leaves=2, samples=0)
    misses = _leaf_bounds.cache_info().misses
    other = BoundedGains(LP1=2e5, LP2=0.0, LD=3e4, KP1=1.0, KP2=1.0, KD=1.0, alpha=1.0, Gamma=0.0,
                         epsilon=0.0, phi_min=[900.0, 50.0, 20.0], phi_max=[1500.0, 120.0, 80.0],
                         phi0=[900.0, 50.0, 20.0])
    second = force_bound(platform, lo, hi, other, rel_gap=1e-9, max_leaves=2, samples=0)
    assert _leaf_bounds.cache_info().misses == misses and first.leaves == second.leaves == 2
