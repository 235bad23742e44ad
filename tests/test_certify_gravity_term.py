"""The force bound with proven enclosures of the gravity and feedforward terms (stewart.certify.bound's
peak form): checked against the law's forces at thousands of seeded poses and estimates, against the
holding force computed from stewart.dynamics' G and J, against the row-wise bound leaf by leaf, and the
feedforward enclosure against the NumPy feedforward at sampled reference states."""

import numpy as np
import pytest

import stewart as st
from stewart.analysis.bounds import box_corners
from stewart.certify import certify_gains, enclose_box, force_bound
from stewart.certify.enclose import enclose_feedforward, leaf_bounds
from stewart.control.gains import BoundedGains
from stewart.control.laws import bounded_wrench, lift_to_legs
from stewart.control.tracking import feedforward
from stewart.errors import ValidationError
from stewart.platform.bodies import RigidBody

#: A motion-simulator-like platform: 1.5 m base radius, 1 m top radius, an 800 kg top (the legs' weight
#: is about a third of the moving mass), so that gravity dominates the force of gentle gains.
SIMULATOR = st.presets.circular(
    1.5, 1.0, 10.0, 10.0, 1.2, top=RigidBody(800.0, np.diag([130.0, 130.0, 250.0])), force_limit=2e4, name="simulator"
)
PHI = SIMULATOR.phi
#: Adaptive gains whose projection box spans +-20 % of the true masses: phi_hat at its vertices matters.
ADAPTIVE = BoundedGains(
    LP1=300.0,
    LP2=200.0,
    LD=500.0,
    KP1=20.0,
    KP2=5.0,
    KD=5.0,
    alpha=0.7,
    Gamma=1.0,
    epsilon=0.5,
    phi_min=0.8 * PHI,
    phi_max=1.2 * PHI,
    phi0=PHI,
)
#: The gravity part alone: the estimate is the true masses and the saturated terms are negligible.
HOLD = BoundedGains(
    LP1=1e-6, LP2=0.0, LD=1e-6, KP1=1.0, KP2=1.0, KD=1.0, alpha=1.0, Gamma=0.0, epsilon=0.0, phi_min=PHI, phi_max=PHI, phi0=PHI
)
#: A tilted pose where the row-wise bound's gravity term is 2.6 % above the holding force (the worst
#: of 20000 seeded poses of +-0.1 m/rad): its absolute values drop the signs of J^-T Y's terms.
TILTED = np.array([0.099, 0.036, -0.094, -0.095, -0.091, 0.064])


def _phi_vertices(gains, inside, rng):
    """The 8 vertices of the estimate's box [phi_min, phi_max] and ``inside`` seeded points in it, (8 + inside, 3)."""
    bits = (np.arange(8)[:, None] >> np.arange(3)) & 1
    return np.vstack([np.where(bits == 1, gains.phi_max, gains.phi_min), rng.uniform(gains.phi_min, gains.phi_max, (inside, 3))])


def _law_forces(platform, Q, gains, phis, ff=None):
    """|tau| of (17) at every pose of Q (N, 6), for every estimate of ``phis`` (m, 3) and, per leg, the
    saturated terms at +-1 with the signs that push that leg hardest (the supremum over velocities and
    errors), plus the feedforward wrenches ``ff`` (k, 6) if given: the largest |tau_i| seen, shape (6,).

    The force is (17) itself, ``J^-T [Y phi_hat + ff - LP1 T - LP2 S - LD D]``, with each tanh term's
    value chosen, not the bound's formula."""
    L = gains.LP1 + gains.LP2 + gains.LD
    ffs = np.zeros((1, 6)) if ff is None else np.asarray(ff)
    seen = np.zeros(6)
    for q in Q:
        JinvT = np.linalg.inv(st.jacobian(platform, q).T)
        Y = st.gravity_regressor(platform, q)
        bracket = (Y @ phis.T)[:, :, None] + ffs.T[:, None, :]  # (6, m, k): every estimate with every ff
        for sign in (1.0, -1.0):
            # leg i with -L_j tanh(.)_j = sign L_j sign((J^-T)_ij): each saturated term at the value that
            # pushes leg i hardest (a tanh value of +-1, the supremum)
            pushed = np.einsum("ij,ij->i", JinvT, sign * np.sign(JinvT) * L)
            tau = np.einsum("ij,jmk->imk", JinvT, bracket) + pushed[:, None, None]
            seen = np.maximum(seen, np.abs(tau).max(axis=(1, 2)))
    return seen


@pytest.mark.parametrize(
    "platform, centre, half",
    [(SIMULATOR, TILTED, 0.01), (st.presets.mathworks(), np.array([0.1, 0.0, 0.05, 0.02, -0.03, 0.1]), 0.01)],
)
@pytest.mark.slow
def test_bound_holds_every_force_the_law_commands(platform, centre, half):
    """2000 seeded poses and the corners, the estimate at the box's 8 vertices and 2 points inside, the
    saturated terms at their extremes: no |tau_i| exceeds the proven bound, which is within 25 % of the
    largest one seen, and never above the row-wise bound."""
    lo, hi = centre - half, centre + half
    cert = force_bound(platform, lo, hi, ADAPTIVE, rel_gap=0.2, max_leaves=32, samples=64)
    rng = np.random.default_rng(3)
    Q = np.vstack([box_corners(lo, hi), rng.uniform(lo, hi, (2000, 6))])
    seen = _law_forces(platform, Q, ADAPTIVE, _phi_vertices(ADAPTIVE, 2, rng))
    assert np.all(np.isfinite(cert.upper)) and np.all(seen <= cert.upper), (seen, cert.upper)
    assert np.max(cert.upper) <= 1.25 * np.max(seen)
    assert np.all(cert.upper <= cert.upper_rowwise) and cert.upper39 >= np.max(cert.upper_rowwise)
    # the shipped law agrees with the force written out above, at a few saturating states
    q, phi_hat = Q[5], ADAPTIVE.phi_max
    big = 1e3 * np.sign(np.linalg.inv(st.jacobian(platform, q).T)[0])
    tau = lift_to_legs(st.jacobian(platform, q), bounded_wrench(st.gravity_regressor(platform, q), phi_hat, -big, -big, ADAPTIVE))
    assert abs(tau[0]) <= cert.upper[0]


def test_gravity_part_is_close_to_the_holding_force_on_a_heavy_platform():
    """With the estimate at the true masses and the saturated terms negligible, the bound is the holding
    force J^-T G (from stewart.dynamics' G and stewart.kinematics' J at 2000 seeded poses) within 2 %;
    the row-wise bound's absolute values put it 3.4 % above, (39)'s product of norms 42 times above."""
    lo, hi = TILTED - 0.005, TILTED + 0.005
    cert = force_bound(SIMULATOR, lo, hi, HOLD, rel_gap=0.002, max_leaves=16, samples=64)
    Q = np.vstack([box_corners(lo, hi), np.random.default_rng(1).uniform(lo, hi, (2000, 6))])
    holding = np.max([np.abs(np.linalg.solve(st.jacobian(SIMULATOR, q).T, st.gravity(SIMULATOR, q))) for q in Q], axis=0)
    assert np.all(cert.upper >= holding)
    assert np.max(cert.upper) <= 1.02 * np.max(holding), np.max(cert.upper) / np.max(holding)
    assert np.max(cert.upper_rowwise) >= 1.025 * np.max(holding)  # the signs the peak form keeps
    assert cert.upper39 >= 30 * np.max(holding)  # (39) is kept as the paper states it


def test_peak_bound_is_below_the_rowwise_bound_on_every_leaf():
    """Leaf by leaf, the certificate is at most the row-wise bound computed here from the leaf's own
    |J^-T| and |Y| enclosures, and strictly below it on most leaves of the heavy platform."""
    lo, hi = TILTED - 0.02, TILTED + 0.02
    enc = enclose_box(SIMULATOR, lo, hi, rel_gap=0.05, max_leaves=24, gains=ADAPTIVE)
    L = ADAPTIVE.LP1 + ADAPTIVE.LP2 + ADAPTIVE.LD
    lower_count = 0
    for k in range(enc.n_leaves):
        one = certify_gains(enc.subset([k]), ADAPTIVE)
        rowwise = enc.JinvT_abs[k] @ (enc.Y_abs[k] @ ADAPTIVE.phi_max + L)
        assert np.all(one.upper <= rowwise * (1 + 1e-12)), k
        lower_count += int(np.all(one.upper < rowwise * (1 - 1e-3)))
    assert enc.n_leaves > 1 and lower_count >= enc.n_leaves // 2, (lower_count, enc.n_leaves)


@pytest.mark.parametrize("preset, half", [("mathworks", 0.01), ("simulator", 0.01)])
def test_leaf_enclosures_contain_sampled_holding_force_maps(preset, half):
    """Entrywise, at 1000 seeded poses and the corners of a leaf: J^-T and A = J^-T Y lie in their
    enclosures, and |A|'s enclosure is never above |J^-T| |Y|'s."""
    platform = SIMULATOR if preset == "simulator" else st.presets.by_name(preset)
    lo, hi = TILTED - half, TILTED + half
    leaf = leaf_bounds(platform, lo, hi)
    assert leaf.regular
    Q = np.vstack([box_corners(lo, hi), np.random.default_rng(11).uniform(lo, hi, (1000, 6))])
    JinvT = np.linalg.inv(np.transpose([st.jacobian(platform, q) for q in Q], (0, 2, 1)))
    A = JinvT @ np.array([st.gravity_regressor(platform, q) for q in Q])
    assert np.all(leaf.JinvT_lower <= JinvT) and np.all(JinvT <= leaf.JinvT_upper)
    assert np.all(leaf.A_lower <= A) and np.all(A <= leaf.A_upper)
    # to 1e-8: arb keeps a radius to 30 bits, so an intersected ball may exceed one of its parents by that much
    assert np.all(np.maximum(-leaf.A_lower, leaf.A_upper) <= (leaf.JinvT_abs @ leaf.Y_abs) * (1 + 1e-8))
    with pytest.raises(ValueError):  # kept per process, shared: read-only
        leaf.A_upper[0, 0] = 0.0


REFERENCE_BOXES = dict(
    qd=(TILTED - 0.01, TILTED + 0.01),
    qd_dot=(np.full(6, -0.1) + 0.05, np.full(6, 0.1) + 0.05),
    qd_ddot=(np.full(6, -0.5), np.full(6, 0.8)),
)


def _sampled_feedforward(platform, n, seed):
    """The NumPy feedforward M(q_d) q_d'' + C(q_d, q_d') q_d' at the boxes' corners (each box's 64, in
    step) and n seeded states inside, shape (64 + n, 6); and, ff being linear in q_d'', at each sampled
    (q_d, q_d') the acceleration vertex that makes axis i largest and the one that makes it smallest,
    shape (2, 64 + n, 6): values of ff at states of the boxes, axis by axis."""
    rng = np.random.default_rng(seed)
    qd, v, a = (
        np.vstack([box_corners(*REFERENCE_BOXES[k]), rng.uniform(*REFERENCE_BOXES[k], (n, 6))])
        for k in ("qd", "qd_dot", "qd_ddot")
    )
    ff = np.array([feedforward(platform, *state) for state in zip(qd, v, a)])
    a_lo, a_hi = REFERENCE_BOXES["qd_ddot"]
    extremes = np.empty((2,) + ff.shape)
    for k, (q, w) in enumerate(zip(qd, v)):
        M, h = st.mass_matrix(platform, q), feedforward(platform, q, w, np.zeros(6))
        extremes[0, k] = h + np.minimum(M * a_lo, M * a_hi).sum(axis=1)
        extremes[1, k] = h + np.maximum(M * a_lo, M * a_hi).sum(axis=1)
    return ff, extremes


def test_feedforward_enclosure_contains_sampled_values():
    box = enclose_feedforward(SIMULATOR, *REFERENCE_BOXES["qd"], *REFERENCE_BOXES["qd_dot"], *REFERENCE_BOXES["qd_ddot"])
    ff, extremes = _sampled_feedforward(SIMULATOR, 400, 5)
    assert box.shape == (2, 6) and np.all(box[0] <= ff) and np.all(ff <= box[1])
    low, high = extremes[0].min(axis=0), extremes[1].max(axis=0)
    assert np.all(box[0] <= low) and np.all(high <= box[1])
    # not vacuous: the box is at most twice as wide as the range the sampled states reach, on every axis
    assert np.all(box[1] - box[0] <= 2 * (high - low)), (box, low, high)


def test_force_bound_with_feedforward_holds_the_law_with_feedforward():
    """The proven feedforward box enters the bound: every force of the law with a sampled feedforward
    wrench (and with the box's own per-leg worst vertex) stays under it, and it is above the bound
    without feedforward by about what J^-T ff adds."""
    box = enclose_feedforward(SIMULATOR, *REFERENCE_BOXES["qd"], *REFERENCE_BOXES["qd_dot"], *REFERENCE_BOXES["qd_ddot"])
    lo, hi = TILTED - 0.01, TILTED + 0.01
    with_ff = force_bound(SIMULATOR, lo, hi, ADAPTIVE, rel_gap=0.2, max_leaves=32, samples=64, feedforward=box)
    without = force_bound(SIMULATOR, lo, hi, ADAPTIVE, rel_gap=0.2, max_leaves=32, samples=64)
    rng = np.random.default_rng(8)
    Q = np.vstack([box_corners(lo, hi), rng.uniform(lo, hi, (500, 6))])
    ff = np.vstack([_sampled_feedforward(SIMULATOR, 20, 9)[0], box_corners(*box)])
    seen = _law_forces(SIMULATOR, Q, ADAPTIVE, _phi_vertices(ADAPTIVE, 0, rng), ff)
    assert np.all(seen <= with_ff.upper), (seen, with_ff.upper)
    assert np.all(with_ff.upper > without.upper) and np.max(with_ff.upper) <= 1.25 * np.max(seen)
    # certify_gains takes the box for every leaf, or one per leaf: the same leaves give the same bound
    enc = enclose_box(SIMULATOR, lo, hi, rel_gap=0.2, max_leaves=8, gains=ADAPTIVE)
    shared = certify_gains(enc, ADAPTIVE, feedforward=box)
    per_leaf = certify_gains(enc, ADAPTIVE, feedforward=np.broadcast_to(box, (enc.n_leaves, 2, 6)))
    np.testing.assert_array_equal(shared.upper, per_leaf.upper)
    assert np.all(shared.upper > certify_gains(enc, ADAPTIVE).upper)


#: Hostile feedforward boxes: each names the argument, says what was found and what is allowed.
BAD_FEEDFORWARD = [
    np.zeros(6),
    np.zeros((3, 6)),
    np.zeros((2, 5)),
    np.full((2, 6), np.nan),
    np.array([[0.0] * 6, [np.inf] * 6]),
    np.array([[1.0] * 6, [0.0] * 6]),
    "box",
    [[0.0] * 6, ["a"] * 6],
    [[0.0] * 6, [1.0] * 5],
    True,
    np.zeros((5, 2, 6)),
]


@pytest.mark.parametrize("bad", BAD_FEEDFORWARD)
def test_bad_feedforward_box_is_refused_naming_it(bad):
    enc = enclose_box(st.presets.mathworks(), TILTED, TILTED)
    for call in (
        lambda: force_bound(SIMULATOR, TILTED, TILTED, HOLD, samples=0, feedforward=bad),
        lambda: certify_gains(enc, HOLD, feedforward=bad),
    ):
        with pytest.raises(ValidationError) as err:
            call()
        assert err.value.field == "feedforward"
        assert "shape (2, 6)" in err.value.allowed or "finite" in err.value.allowed or "lower <= upper" in err.value.allowed


@pytest.mark.parametrize(
    "args, field",
    [
        ((np.zeros(5), np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(6)), "qd"),
        ((np.zeros(6), np.zeros(6), np.ones(6), np.zeros(6), np.zeros(6), np.zeros(6)), "qd_dot"),
        ((np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(6), np.full(6, np.nan), np.zeros(6)), "qd_ddot"),
    ],
)
def test_bad_reference_box_is_refused_naming_it(args, field):
    with pytest.raises(ValidationError) as err:
        enclose_feedforward(SIMULATOR, *args)
    assert err.value.field == field
    with pytest.raises(ValidationError) as err:
        enclose_feedforward("simulator", *[np.zeros(6)] * 6)
    assert err.value.field == "platform"


def test_a_mask_bounds_the_same_leaves_as_their_subset():
    """DesignRegion bounds the leaves that meet the sublevel box through a mask: the same certificate
    as the leaves copied out, and a bad mask is refused naming it."""
    enc = enclose_box(SIMULATOR, TILTED - 0.02, TILTED + 0.02, rel_gap=0.05, max_leaves=12, gains=ADAPTIVE)
    keep = np.arange(enc.n_leaves) % 3 != 0
    masked, copied = certify_gains(enc, ADAPTIVE, mask=keep), certify_gains(enc.subset(keep), ADAPTIVE)
    np.testing.assert_array_equal(masked.upper, copied.upper)
    np.testing.assert_array_equal(masked.upper_rowwise, copied.upper_rowwise)
    np.testing.assert_array_equal(masked.witness, copied.witness)
    assert masked.leaves == copied.leaves == int(keep.sum()) < enc.n_leaves
    assert np.all(masked.upper <= certify_gains(enc, ADAPTIVE).upper)
    for bad in (keep.astype(int), keep[:-1], np.zeros(enc.n_leaves, bool), "all"):
        with pytest.raises(ValidationError) as err:
            certify_gains(enc, ADAPTIVE, mask=bad)
        assert err.value.field == "mask" and "boolean array of shape" in err.value.allowed
