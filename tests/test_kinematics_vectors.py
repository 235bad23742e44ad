"""`kinematics.vectors.cross` against numpy.cross: the same bits, for every dtype the model uses."""

import numpy as np
import pytest

from stewart.certify.dual import Dual
from stewart.kinematics.vectors import cross


@pytest.mark.parametrize("shape_a,shape_b", [((3,), (3,)), ((6, 3), (6, 3)), ((3,), (6, 3)), ((6, 3), (3,)),
                                             ((4, 1, 3), (5, 3))])
def test_cross_is_numpys_bit_for_bit(shape_a, shape_b):
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=shape_a) * 1e3, rng.normal(size=shape_b) * 1e-3
    assert np.array_equal(cross(a, b), np.cross(a, b))
    za, zb = a + 1j * rng.normal(size=shape_a), b + 1j * rng.normal(size=shape_b)  # the complex step
    assert np.array_equal(cross(za, zb), np.cross(za, zb))


def test_cross_of_dual_numbers_is_the_product_rule():
    """Object arrays (the certifier's dual numbers): value a x b, derivative a' x b + a x b'."""
    rng = np.random.default_rng(4)
    a, da, b, db = (rng.normal(size=3) for _ in range(4))
    to_dual = np.vectorize(lambda v, d: Dual(float(v), (float(d),)), otypes=[object])
    c = cross(to_dual(a, da), to_dual(b, db))
    assert c.dtype == object and c.shape == (3,)
    value = np.array([float(x.val.mid()) for x in c])
    np.testing.assert_allclose(value, np.cross(a, b), rtol=1e-14)
    deriv = np.array([float(x.der[0].mid()) for x in c])
    np.testing.assert_allclose(deriv, np.cross(da, b) + np.cross(a, db), rtol=1e-14)
