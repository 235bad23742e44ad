"""The sparse dual numbers of stewart.certify.dual against the dense ones: the same value and gradient
balls, bit for bit, operation by operation and through the model's own NumPy code."""

import numpy as np
import pytest
from flint import arb

import stewart as st
from stewart.certify.arb import box_balls
from stewart.certify.dual import Dual, SparseDual, dual_box, gradients, sparse_dual_box, values
from stewart.dynamics.model import _gravity_regressor, _mass_matrix
from stewart.kinematics.legs import _jacobian


def _same(x: arb, y: arb) -> bool:
    """The same ball: equal midpoints and equal radii (both exact)."""
    return bool(x.mid() == y.mid()) and bool(x.rad() == y.rad())


def _dense(d: SparseDual) -> list:
    return [arb(0) if a is None else a for a in d.der]


def _pair(val, der):
    """A Dual and the SparseDual of the same value and gradient (zeros of ``der`` left out)."""
    return Dual(val, der), SparseDual(val, [None if a == 0 and a.is_exact() else a for a in der])


def _assert_same(dense, sparse):
    if isinstance(dense, Dual):
        assert type(sparse) is SparseDual and _same(dense.val, sparse.val)
        assert all(_same(a, b) for a, b in zip(dense.der, _dense(sparse)))
    else:  # a plain constant (the int 0 of a product by zero, say)
        assert sparse == dense and type(sparse) is type(dense)


RNG = np.random.default_rng(3)


def _random_pair(zeros):
    val = arb(float(RNG.uniform(0.5, 2.0)), float(RNG.uniform(0, 1e-3)))
    der = [arb(0) if j in zeros else arb(float(RNG.normal()), float(RNG.uniform(0, 1e-4))) for j in range(6)]
    return _pair(val, der)


@pytest.mark.parametrize("zeros_x,zeros_y", [((), ()), ((0, 1, 2), ()), ((), (3, 4)), ((0, 5), (0, 1, 2, 5))])
def test_each_operation_gives_the_dense_balls(zeros_x, zeros_y):
    (dx, sx), (dy, sy) = _random_pair(zeros_x), _random_pair(zeros_y)
    for op in (lambda a, b: a + b, lambda a, b: a - b, lambda a, b: a * b, lambda a, b: a / b,
               lambda a, b: -a, lambda a, b: a.sqrt(), lambda a, b: a.sin(), lambda a, b: a.cos(),
               lambda a, b: 2.5 * a, lambda a, b: a * 0, lambda a, b: a * 1, lambda a, b: a + 0.0,
               lambda a, b: a + 1, lambda a, b: 1.5 - a, lambda a, b: a - 0.25, lambda a, b: 3.0 / a,
               lambda a, b: a / 4.0, lambda a, b: arb(0.3, 1e-6) * a, lambda a, b: a**2, lambda a, b: a**3,
               lambda a, b: a**1, lambda a, b: a**0, lambda a, b: (a - 1.25) ** np.int64(2)):
        _assert_same(op(dx, dy), op(sx, sy))


def test_powers_are_non_negative_integers_only():
    _, s = _random_pair(())
    for k in (-1, 0.5, 2.0):
        with pytest.raises(TypeError):
            s**k
    assert all(d is None for d in (s**0).der) and (s**0).val == 1


def test_cos_sin_is_cos_and_sin():
    d, s = _random_pair((0, 1, 2, 4, 5))
    c, sn = s.cos_sin()
    _assert_same(d.cos(), c)
    _assert_same(d.sin(), sn)


def test_a_structural_zero_stays_none():
    x, y = sparse_dual_box([arb(0.1, 1e-3), arb(0.2, 1e-3)])
    assert x.der[1] is None and (x * x).der[1] is None and (x + y).der == [x.der[0], y.der[1]]
    assert x * 0 == 0 and x * 1 is x and x + 0 is x  # as Dual has them
    assert x.gradient()[1] == 0 and x.gradient()[1].is_exact()


@pytest.mark.parametrize("model", [_jacobian, _gravity_regressor, _mass_matrix])
def test_the_model_on_sparse_duals_gives_the_dense_balls(model):
    """The model's own NumPy code on object arrays of each kind: the same balls, entry by entry."""
    platform = st.presets.mathworks()
    lo = np.array([0.1, -0.05, 0.02, 0.1, 0.3, -0.2])
    balls = box_balls(lo, lo + 0.02)
    dense = model(platform, dual_box(balls))
    sparse = model(platform, np.array(sparse_dual_box(list(balls)), dtype=object))
    for d, s in zip(values(dense).ravel(), np.array([x.val if type(x) is SparseDual else arb(x) for x in sparse.ravel()])):
        assert _same(d, s)
    for d, s in zip(gradients(dense, 6).reshape(6, -1).T, [x.gradient() if type(x) is SparseDual else [arb(0)] * 6
                                                           for x in sparse.ravel()]):
        assert all(_same(a, b) for a, b in zip(d, s))
