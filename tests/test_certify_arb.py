"""The arb_mat conversions of stewart.certify.arb against the object-array ones: the same floats."""

import math

import numpy as np
from flint import arb

from stewart.certify.arb import (
    box_balls,
    lower_bound,
    mat_bounds,
    mat_lower_bound,
    mat_midpoints,
    mat_upper_abs,
    mat_upper_bound,
    midpoints,
    to_arb_mat,
    upper_abs,
    upper_bound,
)


def test_matrix_bounds_are_the_object_array_bounds():
    rng = np.random.default_rng(2)
    balls = np.array([arb(float(m), float(r)) * arb(1.1) for m, r in zip(rng.normal(size=18), rng.uniform(0, 1e-3, 18))],
                     dtype=object).reshape(6, 3)
    balls[0, 0] = arb(0, float("inf"))  # an unbounded entry: inf either way
    m = to_arb_mat(balls)
    for fast, slow in ((mat_upper_abs, upper_abs), (mat_upper_bound, upper_bound), (mat_lower_bound, lower_bound)):
        assert np.array_equal(fast(m), slow(balls))
    assert np.array_equal(mat_midpoints(m), midpoints(balls), equal_nan=True)
    lo, hi = mat_bounds(m)
    assert np.array_equal(lo, lower_bound(balls)) and np.array_equal(hi, upper_bound(balls))


def test_upper_abs_is_abs_then_upper():
    """abs_upper, which upper_abs reads, is |x|'s upper end as abs(x).upper() gives it, rounded up the same."""
    rng = np.random.default_rng(4)
    balls = np.array([arb(float(m), float(r)) / 3 for m, r in zip(rng.normal(size=500), 10.0 ** rng.uniform(-20, 1, 500))],
                     dtype=object)
    expected = np.array([math.nextafter(float(abs(x).upper()), math.inf) for x in balls])
    assert np.array_equal(upper_abs(balls), expected)


def test_box_balls_hold_the_box():
    lo, hi = np.array([-0.1, 0.0, 0.2, -1.0, 0.5, 1e-9]), np.array([0.1, 0.0, 0.3, -0.5, 0.5, 2e-9])
    for ball, a, b in zip(box_balls(lo, hi), lo, hi):
        assert ball.contains(arb(a)) and ball.contains(arb(b)) and ball.contains(arb(0.5 * (a + b)))
