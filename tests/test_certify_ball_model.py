"""The leaf model of stewart.certify.ball_model against the model's NumPy code on balls and dual
numbers: the same balls where it says so (the geometry, J and its gradient, the centre's Y, M and its
gradient, and so the enclosures of M), and enclosures of the true values and derivatives (sampled
poses, complex-step partials) for Y."""

import dataclasses

import numpy as np
import pytest
from flint import arb

import stewart as st
from stewart.certify.arb import box_balls, to_arb_mat
from stewart.certify.ball_model import (
    ball_gravity_regressor,
    ball_jacobian,
    ball_leg_geometry,
    ball_mass_matrix,
    ball_point_model,
    dual_leaf,
    gradient_matrices,
    value_matrix,
)
from stewart.certify.dual import dual_box, gradients, sparse_dual_box, values
from stewart.dynamics.model import _gravity_regressor, _gravity_regressor_from, _mass_matrix
from stewart.kinematics.legs import _jacobian_from, leg_geometry


def _same(x: arb, y: arb) -> bool:
    return bool(x.mid() == y.mid()) and bool(x.rad() == y.rad())


def _same_mat(a, b) -> bool:
    return all(_same(a[i, j], b[i, j]) for i in range(a.nrows()) for j in range(a.ncols()))


def _boxes(n=6, seed=5):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        centre = np.concatenate([rng.uniform(-0.3, 0.3, 3), rng.uniform(-0.5, 0.5, 3)])
        half = rng.uniform(1e-4, 0.03, 6)
        yield centre - half, centre + half


PLATFORMS = [st.presets.mathworks(), st.presets.liu_6_3()]


@pytest.mark.parametrize("platform", PLATFORMS, ids=["mathworks", "liu-6-3"])
def test_on_balls_the_same_balls_as_numpy(platform):
    """At a leaf's centre (point balls) and over a box: leg_geometry, J and Y (and ball_point_model's
    J and Y), ball for ball."""
    for lo, hi in _boxes():
        for balls in (box_balls(lo, hi), box_balls(0.5 * (lo + hi), 0.5 * (lo + hi))):
            g, gb = leg_geometry(platform, balls), ball_leg_geometry(platform, list(balls))
            assert _same_mat(to_arb_mat(g.s), value_matrix(gb.s)) and _same_mat(to_arb_mat(g.u), value_matrix(gb.u))
            assert _same_mat(to_arb_mat(_jacobian_from(g)), value_matrix(ball_jacobian(gb)))
            assert _same_mat(to_arb_mat(_gravity_regressor_from(platform, g)), value_matrix(ball_gravity_regressor(platform, gb)))
            J, Y = ball_point_model(platform, balls)
            assert _same_mat(to_arb_mat(_jacobian_from(g)), J) and _same_mat(to_arb_mat(_gravity_regressor_from(platform, g)), Y)


@pytest.mark.parametrize("platform", PLATFORMS, ids=["mathworks", "liu-6-3"])
def test_on_sparse_duals_the_same_balls_as_dense_duals(platform):
    for lo, hi in _boxes():
        balls = box_balls(lo, hi)
        g = leg_geometry(platform, dual_box(balls))
        gb = ball_leg_geometry(platform, sparse_dual_box(list(balls)))
        for dense, sparse in ((_jacobian_from(g), ball_jacobian(gb)),
                              (_gravity_regressor_from(platform, g), ball_gravity_regressor(platform, gb))):
            assert _same_mat(to_arb_mat(values(dense)), value_matrix(sparse))
            assert all(_same_mat(to_arb_mat(D), S) for D, S in zip(gradients(dense, 6), gradient_matrices(sparse)))


@pytest.mark.parametrize("platform", PLATFORMS, ids=["mathworks", "liu-6-3"])
def test_dual_leaf_J_is_the_dense_duals_J_bit_for_bit(platform):
    for lo, hi in _boxes():
        balls = box_balls(lo, hi)
        J = _jacobian_from(leg_geometry(platform, dual_box(balls)))
        leaf = dual_leaf(platform, balls)
        assert leaf is not None
        assert _same_mat(to_arb_mat(values(J)), leaf.J)
        assert all(_same_mat(to_arb_mat(D), S) for D, S in zip(gradients(J, 6), leaf.dJ))


@pytest.mark.parametrize("platform", PLATFORMS, ids=["mathworks", "liu-6-3"])
def test_dual_leaf_Y_encloses_the_regressor_and_its_partials(platform):
    """Y's re-associated sums: the box's Y holds Y at sampled poses, its gradient the complex-step
    partials there; and its balls are as tight as the element-by-element evaluation's (to rounding)."""
    rng = np.random.default_rng(8)
    for lo, hi in _boxes(4):
        balls = box_balls(lo, hi)
        leaf = dual_leaf(platform, balls)
        Y_dual = _gravity_regressor_from(platform, leg_geometry(platform, dual_box(balls)))
        Y_ref, dY_ref = to_arb_mat(values(Y_dual)), [to_arb_mat(D) for D in gradients(Y_dual, 6)]
        for mat, ref in zip([leaf.Y] + leaf.dY, [Y_ref] + dY_ref):
            for i in range(6):
                for j in range(3):
                    assert mat[i, j].overlaps(ref[i, j])
                    assert float(mat[i, j].rad()) <= 1.001 * float(ref[i, j].rad()) + 1e-300
        for q in rng.uniform(lo, hi, (20, 6)):
            Yq = _gravity_regressor(platform, q)
            assert all(leaf.Y[i, j].contains(arb(float(Yq[i, j]))) for i in range(6) for j in range(3))
            for k in range(6):
                step = np.zeros(6, complex)
                step[k] = 1e-30j
                partial = _gravity_regressor(platform, q + step).imag / 1e-30
                assert all(leaf.dY[k][i, j].contains(arb(float(partial[i, j]))) for i in range(6) for j in range(3))


def test_dual_leaf_declines_a_platform_whose_constants_it_would_skip():
    """A constant 0 or 1 (no gravity, a leg's centre of mass at its joint) is left to the general route."""
    platform = st.presets.mathworks()
    lo, hi = next(_boxes(1))
    weightless = dataclasses.replace(platform, gravity=0.0)
    assert dual_leaf(weightless, box_balls(lo, hi)) is None


def test_a_leaf_without_the_shortcut_has_the_same_J_bounds():
    """leaf_bounds on a platform dual_leaf declines (no gravity) takes the general route: J does not
    depend on gravity and both routes give its balls bit for bit, so the J^-T bounds are the same floats."""
    from stewart.certify.enclose import leaf_bounds
    platform = st.presets.mathworks()
    weightless = dataclasses.replace(platform, gravity=0.0)
    lo, hi = np.array([0.29, 0.19, 0.59, 0.19, 0.49, 0.99]), np.array([0.31, 0.21, 0.61, 0.21, 0.51, 1.01])
    leaf, other = leaf_bounds(platform, lo, hi), leaf_bounds(weightless, lo, hi)
    assert leaf.regular and other.regular
    for name in ("JinvT_abs", "JinvT_lower", "JinvT_upper", "centre_JinvT"):
        assert np.array_equal(getattr(leaf, name), getattr(other, name))
    tiny = np.nextafter(0.0, 1.0)  # zero, rounded up
    assert np.all(other.A_lower <= 0) and np.all(other.A_upper >= 0) and np.all(other.Y_abs[:, 1:] <= tiny)


def _tilted_top(platform):
    """The platform with a top inertia that is not diagonal (rotated about e_x), and no off-diagonal zero."""
    c, s = np.cos(0.4), np.sin(0.4)
    rot = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]) @ np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    inertia = rot @ platform.top.inertia @ rot.T
    inertia = 0.5 * (inertia + inertia.T)
    return dataclasses.replace(platform, top=dataclasses.replace(platform.top, inertia=inertia))


MASS_PLATFORMS = PLATFORMS + [_tilted_top(st.presets.mathworks())]
MASS_IDS = ["mathworks", "liu-6-3", "tilted-top"]


@pytest.mark.parametrize("platform", MASS_PLATFORMS, ids=MASS_IDS)
def test_mass_matrix_on_balls_the_same_balls_as_numpy(platform):
    """ball_mass_matrix on the balls of a box and of its centre: _mass_matrix's balls, entry by entry."""
    for lo, hi in _boxes():
        for balls in (box_balls(lo, hi), box_balls(0.5 * (lo + hi), 0.5 * (lo + hi))):
            M = ball_mass_matrix(platform, ball_leg_geometry(platform, list(balls)))
            assert all(type(x) is arb for row in M for x in row)
            assert _same_mat(to_arb_mat(_mass_matrix(platform, balls)), value_matrix(M))


@pytest.mark.parametrize("platform", MASS_PLATFORMS, ids=MASS_IDS)
def test_mass_matrix_on_sparse_duals_the_same_balls_as_dense_duals(platform):
    """On sparse duals (the written-out sums) and on dense Dual numbers (the general route): the value
    and gradient balls of _mass_matrix on Dual numbers, entry by entry."""
    for lo, hi in _boxes(4):
        balls = box_balls(lo, hi)
        dense = _mass_matrix(platform, dual_box(balls))
        ref_val, ref_grad = to_arb_mat(values(dense)), [to_arb_mat(D) for D in gradients(dense, 6)]
        sparse = ball_mass_matrix(platform, ball_leg_geometry(platform, sparse_dual_box(list(balls))))
        assert _same_mat(ref_val, value_matrix(sparse))
        assert all(_same_mat(D, S) for D, S in zip(ref_grad, gradient_matrices(sparse)))
        general = ball_mass_matrix(platform, ball_leg_geometry(platform, list(dual_box(balls))))
        assert _same_mat(ref_val, to_arb_mat(values(np.array(general, dtype=object))))
        assert all(_same_mat(D, to_arb_mat(G)) for D, G in zip(ref_grad, gradients(np.array(general, dtype=object), 6)))


def test_mass_matrix_encloses_M_and_its_partials():
    """Over a box: M at sampled poses and its complex-step partials there lie in the balls."""
    platform = st.presets.mathworks()
    rng = np.random.default_rng(2)
    lo, hi = next(_boxes(1, seed=9))
    M = ball_mass_matrix(platform, ball_leg_geometry(platform, sparse_dual_box(list(box_balls(lo, hi)))))
    value, grads = value_matrix(M), gradient_matrices(M)
    for q in rng.uniform(lo, hi, (10, 6)):
        Mq = _mass_matrix(platform, q)
        assert all(value[i, j].contains(arb(float(Mq[i, j]))) for i in range(6) for j in range(6))
        for k in range(6):
            step = np.zeros(6, complex)
            step[k] = 1e-30j
            partial = _mass_matrix(platform, q + step).imag / 1e-30
            assert all(grads[k][i, j].contains(arb(float(partial[i, j]))) for i in range(6) for j in range(6))


@pytest.mark.parametrize("platform", [st.presets.mathworks(), _tilted_top(st.presets.liu_6_3())], ids=["mathworks", "liu-tilted"])
def test_mass_enclosure_is_the_numpy_routes_ball_for_ball(platform):
    """inertia's enclosure of M, now from ball_mass_matrix: the same balls as from the model's
    _mass_matrix on dense Dual numbers and on the centre's balls (its former route)."""
    from stewart.certify.inertia import _meet, _symmetric_enclosure, mass_enclosure
    lo, hi = next(_boxes(1, seed=11))
    M_box, M_centre, D, dq = mass_enclosure(platform, lo, hi)
    balls = box_balls(lo, hi)
    centre = 0.5 * (lo + hi)
    dense = _mass_matrix(platform, dual_box(balls))
    ref_D, ref_centre = gradients(dense, 6), _mass_matrix(platform, box_balls(centre, centre))
    ref_mv = ref_centre + sum(ref_D[j] * dq[j] for j in range(6))
    ref_box = _symmetric_enclosure(np.array([[_meet(x, y) for x, y in zip(rx, ry)] for rx, ry in zip(values(dense), ref_mv)],
                                            dtype=object))
    assert _same_mat(to_arb_mat(ref_centre), to_arb_mat(M_centre))
    assert all(_same_mat(to_arb_mat(a), to_arb_mat(b)) for a, b in zip(ref_D, D))
    assert _same_mat(to_arb_mat(ref_box), to_arb_mat(M_box))
