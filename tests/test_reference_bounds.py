"""Proven bounds of a reference's q_d, q_d', q_d'', q_d''' over a window of time
(``stewart.certify.reference.reference_bounds``), checked against the reference's own samples.

The truths are independent of the bounds' code: ``compute`` sampled 10^4 times per window (the
float formulas of each type, through ``np.arctan2`` and a linear solve for the demo's angles, scipy
for the table), central differences of the order below (by the mean-value theorem, the central
difference ``(f(t + h) - f(t - h)) / 2h`` is an average of f' over ``[t - h, t + h]``, so it lies in
any valid bound of f' over that interval), scipy's own derivatives of the spline on each side of a
row, and closed forms (a sine's extremes over a period).
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest
from flint import arb

from stewart.certify.reference import polynomial_range, reference_bounds
from stewart.errors import ValidationError
from stewart.trajectory import Demo, Reference, ReferenceBounds, SetPoint, Sine, Table

#: Samples per window (``compute`` at evenly spaced times).
SAMPLES = 10_000
#: ``compute`` evaluates the formulas in floats: its samples may stray from the exact function by
#: rounding, a few ulps of the values involved; this much of each order's scale is allowed.
ROUNDING = 1e-13
#: The proven bounds must reach within this much of each order's scale of the true extremes.
TIGHT = 1e-9

rng = np.random.default_rng(22)
_rows_t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.04, 0.12, 24))])
TABLE = Table("random-rows", _rows_t, rng.normal(scale=0.05, size=(_rows_t.size, 6)))

REFERENCES = {
    "setpoint": SetPoint([0.1, -0.05, 0.2, 0.01, -0.02, 0.3]),
    # a negative omega, an axis at rest (omega = 0) and one without amplitude
    "sine": Sine(
        offset=[0.1, -0.2, 0.05, 0.02, -0.03, 0.4],
        amplitude=[0.3, 0.2, 0.1, 0.15, 0.0, 0.2],
        omega=[2.0, -7.5, 40.0, 0.0, 1.0, 3.0],
        phase=[0.0, 0.3, -1.0, 2.0, 0.5, -0.2],
    ),
    "demo": Demo(),
    "demo-literal": Demo(centred=False),
    "table": TABLE,
}

#: Seeded windows per reference: a 0.5 ms control period, 10 ms, and a quarter of a second.
WINDOWS = [
    (float(t0), float(t0) + width)
    for width in (5e-4, 1e-2, 0.25)
    for t0 in np.random.default_rng(int(width * 1e4)).uniform(0.0, TABLE.span[1] - 0.3, 1)
]
WINDOWS.append((0.995, 1.005))  # across the demo's ramp end (and a table row or two)


@cache
def bounds(name: str, t0: float, t1: float, order: int = 3) -> ReferenceBounds:
    return reference_bounds(REFERENCES[name], t0, t1, order)


def scale(b: ReferenceBounds) -> np.ndarray:
    """Each order's scale, shape (order + 1, 1): the largest bound over the axes (at least 1e-300)."""
    return np.maximum(b.abs_max.max(axis=1, keepdims=True), 1e-300)


@pytest.mark.parametrize("window", WINDOWS, ids=lambda w: f"{w[0]:.4f}+{w[1] - w[0]:g}")
@pytest.mark.parametrize("name", REFERENCES)
def test_every_sample_lies_inside_the_bounds_and_the_bounds_are_tight(name, window):
    t0, t1 = window
    b = bounds(name, t0, t1)
    assert b.lower.shape == b.upper.shape == (4, 6) and (b.t0, b.t1, b.order) == (t0, t1, 3)
    t = np.linspace(t0, t1, SAMPLES)
    step = t[1] - t[0]
    s = scale(b)
    for n, q in enumerate(REFERENCES[name].evaluate(t)):
        slack = ROUNDING * s[n]
        assert np.all(q >= b.lower[n] - slack) and np.all(q <= b.upper[n] + slack), (name, n)
        # an extremum lies within step / 2 of a sample, where q^(n) moves by at most |q^(n+1)| step / 2
        grid = b.abs_max[n + 1] * step / 2
        assert np.all(b.upper[n] - q.max(axis=0) <= TIGHT * s[n] + grid + slack), (name, n)
        assert np.all(q.min(axis=0) - b.lower[n] <= TIGHT * s[n] + grid + slack), (name, n)


@pytest.mark.parametrize("window", WINDOWS[:2] + WINDOWS[3:], ids=lambda w: f"{w[0]:.4f}+{w[1] - w[0]:g}")
@pytest.mark.parametrize("name", REFERENCES)
def test_each_order_bounds_the_central_differences_of_the_order_below(name, window):
    """The bound of q^(n) over [t0 - h, t1 + h] holds every central difference of ``compute``'s q^(n-1)
    at t in [t0, t1], and reaches close to their extremes: the formulas bounded are the derivatives
    of the reference that runs (orders 1 and 2 of the angles through arctan2 and a linear solve)."""
    t0, t1 = window
    h = 1e-5
    wide = bounds(name, t0 - h, t1 + h)
    t = np.linspace(t0, t1, 1000)
    ref = REFERENCES[name]
    ahead, behind = ref.evaluate(t + h), ref.evaluate(t - h)
    s = scale(wide)
    for n in (1, 2, 3):
        central = (ahead[n - 1] - behind[n - 1]) / (2 * h)
        # the difference of two rounded values, divided by 2h
        slack = ROUNDING * s[n - 1] / h + ROUNDING * s[n]
        assert np.all(central >= wide.lower[n] - slack) and np.all(central <= wide.upper[n] + slack), (name, n)
        # the bound also covers the h beyond each end, and 1000 samples leave a grid's distance
        near = 1e-3 * s[n] + slack + _moves(ref, wide, n, (t[1] - t[0]) / 2 + h)
        assert np.all(wide.upper[n] - central.max(axis=0) <= near), (name, n)
        assert np.all(central.min(axis=0) - wide.lower[n] <= near), (name, n)


def _moves(ref: Reference, b: ReferenceBounds, n: int, dt: float) -> np.ndarray:
    """How much q^(n) may move in ``dt``: |q^(n+1)| dt. For n = 3, q'''' is zero on a table's cubic
    pieces, and at most 40 |q'''| for these sines (omega up to 40 rad/s) and the demo (3 rad/s)."""
    if n < 3:
        return b.abs_max[n + 1] * dt
    if isinstance(ref, Table):
        return np.zeros(6)
    return np.full(6, b.abs_max[3].max() * 40.0 * dt)


@pytest.mark.parametrize("t0", [0.0, 0.37, 12.5])
def test_a_sine_over_a_whole_period_reaches_amplitude_times_omega_to_the_n(t0):
    amplitude, omega, offset = np.array([0.3, 0.2, 0.1, 0.15, 0.05, 0.2]), np.array([2.0, -7.5, 40.0, 0.5, 1.0, 3.0]), 0.1
    ref = Sine(offset=[offset] * 6, amplitude=amplitude, omega=omega, phase=[0.0, 0.3, -1.0, 2.0, 0.5, -0.2])
    period = 2 * math.pi / np.abs(omega).min() * (1 + 1e-12)  # at least a full period of every axis
    for t1 in (t0 + period, math.inf):
        b = reference_bounds(ref, t0, t1)
        for n in range(4):
            peak = amplitude * np.abs(omega) ** n
            shift = offset if n == 0 else 0.0
            np.testing.assert_allclose(b.upper[n], shift + peak, rtol=1e-15, atol=1e-16)
            np.testing.assert_allclose(b.lower[n], shift - peak, rtol=1e-15, atol=1e-16)
            assert np.all(b.upper[n] >= shift + peak) and np.all(b.lower[n] <= shift - peak)  # outward


@pytest.mark.parametrize("t0", [1e9, 1e15, 1e17])
def test_a_sine_far_from_t_0_is_still_bounded(t0):
    """At 1e17 s, t0 + 1 rounds to t0 (a point); past about 1e19 rad the bound is the full [-1, 1]."""
    ref = Sine([0.1] * 6, [1.0] * 6, [1.0, -1.0, 3.0, 0.5, 2.0, 7.0], [0.0] * 6)
    b = reference_bounds(ref, t0, t0 + 1.0)
    for n, q in enumerate(ref.evaluate(np.linspace(t0, t0 + 1.0, 1000))):
        assert np.all(q >= b.lower[n] - 1e-12) and np.all(q <= b.upper[n] + 1e-12)
    assert np.all(b.upper[0] - b.lower[0] <= 2.0 * np.abs(ref.amplitude) + 1e-15)


@pytest.mark.parametrize("seed", range(8))
def test_a_polynomial_range_holds_every_value_and_reaches_its_extremes(seed):
    """Random polynomials of degree 2 to 5 (interior extrema, close roots) against 10^5 samples."""
    generator = np.random.default_rng(seed)
    roots = np.sort(generator.uniform(-1.0, 1.0, 1 + seed % 4))
    roots[-1] = roots[0] + 1e-6 if seed % 3 == 0 else roots[-1]  # two critical points almost together
    coeffs = np.polynomial.polynomial.polyint(np.polynomial.polynomial.polyfromroots(roots)) * generator.uniform(-3, 3)
    coeffs[0] = generator.normal()
    lo, hi = polynomial_range([arb(float(c)) for c in coeffs], -1.0, 1.0)
    values = np.polynomial.polynomial.polyval(np.linspace(-1.0, 1.0, 100_001), coeffs)
    size = np.abs(values).max()
    assert lo <= values.min() + 1e-14 * size and values.max() - 1e-14 * size <= hi
    assert values.min() - lo <= 1e-9 * size and hi - values.max() <= 1e-9 * size


def test_a_polynomial_past_the_float_range_is_bounded_not_an_error():
    huge = arb(10) ** 400  # its midpoint is inf as a float: no float root search
    lo, hi = polynomial_range([arb(1.0), arb(0.0), -huge, huge], 0.0, 1.0)
    assert lo == -math.inf and hi == math.inf
    demo = reference_bounds(Demo(ramp=1e-150), 0.5, 0.6, 2)  # past its (tiny) ramp: finite
    assert np.isfinite(demo.lower).all() and np.isfinite(demo.upper).all()


def test_a_window_across_a_table_row_holds_q_triple_dot_on_both_sides():
    spline = TABLE._spline
    row = float(TABLE.t[7])
    for t0, t1 in ((row - 1e-3, row + 1e-3), (row, row)):
        b = reference_bounds(TABLE, t0, t1)
        # scipy's own q''' just before and just after the row: a constant on each cubic piece
        sides = np.vstack([spline(row - 1e-9, 3), spline(row + 1e-9, 3)])
        assert not np.allclose(sides[0], sides[1])  # it does jump there
        np.testing.assert_allclose(b.lower[3], sides.min(axis=0), rtol=1e-9)
        np.testing.assert_allclose(b.upper[3], sides.max(axis=0), rtol=1e-9)
        q = TABLE.evaluate(np.array([row]))
        for n in range(3):
            assert np.all(b.lower[n] <= q[n][0] + 1e-13) and np.all(q[n][0] <= b.upper[n] + 1e-13)


@pytest.mark.slow
def test_past_the_end_a_held_reference_is_bounded_for_all_time_and_a_table_refuses():
    demo = REFERENCES["demo"]
    for_ever = reference_bounds(demo, 1.5, math.inf)
    later = np.linspace(100.0, 103.0, SAMPLES)  # a hundred seconds on: the same periodic motion
    for n, q in enumerate(demo.evaluate(later)):
        assert np.all(q >= for_ever.lower[n] - 1e-12) and np.all(q <= for_ever.upper[n] + 1e-12)
    one_period = reference_bounds(demo, 1.5, 1.5 + 2 * math.pi / 3 + 1e-9)
    np.testing.assert_allclose(for_ever.upper, one_period.upper, rtol=1e-9, atol=1e-12)
    # before t = 0 the ramp holds its start: q_d and every derivative are 0 (to outward rounding)
    before = reference_bounds(demo, -2.0, -0.5)
    assert np.all(np.abs(before.lower) < 1e-300) and np.all(np.abs(before.upper) < 1e-300)
    # at t = 0 itself the third derivative jumps from 0 to s'''(0+) q(0) = 60 / ramp^3 * 0.25 on Y
    start = reference_bounds(demo, -2.0, 0.0)
    assert start.upper[3, 1] == pytest.approx(15.0, rel=1e-12) and np.all(np.abs(start.upper[:3]) < 1e-300)
    point = reference_bounds(REFERENCES["setpoint"], 0.0, math.inf)
    assert np.all(point.lower == point.upper) and np.all(point.upper[0] == REFERENCES["setpoint"].qd)
    assert np.all(point.upper[1:] == 0.0)
    end = TABLE.span[1]
    for t0, t1, field in ((end - 0.1, math.inf, "t1"), (end - 0.1, end + 1e-3, "t1"), (-1.0, 0.5, "t0")):
        with pytest.raises(ValidationError) as err:
            reference_bounds(TABLE, t0, t1)
        assert err.value.field == field and "table's span" in str(err.value) and "random-rows" in str(err.value)


class Wobble(Reference):
    """A plug-in reference type that declares no bounds."""

    type = "wobble"

    def compute(self, t):
        q = np.sin(t)[:, None] * np.ones(6)
        return q, q, q


class FastSine(Sine):
    """A built-in type's subclass that changes the motion: the parent's bounds would be wrong."""

    def compute(self, t):
        q, qd, qdd = super().compute(2 * t)
        return q, 2 * qd, 4 * qdd


class Declared(Wobble):
    """A plug-in that declares bounds: |sin| <= 1 for every derivative."""

    type = "declared"

    def derivative_bounds(self, t0, t1, order=3):
        return ReferenceBounds(t0, t1, -np.ones((order + 1, 6)), np.ones((order + 1, 6)))


class Careless(Wobble):
    type = "careless"

    def derivative_bounds(self, t0, t1, order=3):
        return ReferenceBounds(0.0, 1.0, -np.ones((2, 6)), np.ones((2, 6)))


def test_a_type_that_declares_no_bounds_is_refused_naming_it_and_a_declared_one_is_trusted():
    for ref, name in ((Wobble(), "Wobble"), (FastSine([0] * 6, [0.1] * 6, [1.0] * 6), "FastSine")):
        with pytest.raises(ValidationError) as err:
            reference_bounds(ref, 0.0, 1.0)
        assert err.value.field == "task.reference.type" and name in str(err.value)
        assert "declares bounds" in str(err.value) and "\n" not in str(err.value)
    with pytest.raises(ValidationError, match="Wobble defines no derivative_bounds"):
        Wobble().derivative_bounds(0.0, 1.0)
    declared = reference_bounds(Declared(), 0.5, math.inf, 2)
    assert declared.order == 2 and declared.t1 == math.inf and np.all(declared.upper == 1.0)
    with pytest.raises(TypeError, match=r"Careless.derivative_bounds\(0.5, 2.0, 3\) returned t0 = 0.0"):
        reference_bounds(Careless(), 0.5, 2.0)


BAD_WINDOWS = [
    ("t0", dict(t0=math.nan)),
    ("t0", dict(t0=math.inf)),
    ("t0", dict(t0=-math.inf)),
    ("t0", dict(t0="0")),
    ("t0", dict(t0=True)),
    ("t0", dict(t0=None)),
    ("t0", dict(t0=1j)),
    ("t1", dict(t1=math.nan)),
    ("t1", dict(t1=-0.5)),
    ("t1", dict(t1=-math.inf)),
    ("t1", dict(t1="1")),
    ("t1", dict(t1=False)),
    ("t1", dict(t1=[1.0])),
    ("order", dict(order=-1)),
    ("order", dict(order=4)),
    ("order", dict(order=1.5)),
    ("order", dict(order=True)),
    ("order", dict(order="3")),
    ("order", dict(order=None)),
]


@pytest.mark.parametrize("name", ["sine", "table", "demo", "setpoint"])
@pytest.mark.parametrize("field, change", BAD_WINDOWS, ids=[f"{f}={next(iter(c.values()))!r}" for f, c in BAD_WINDOWS])
def test_a_bad_window_or_order_is_refused_naming_the_argument(name, field, change):
    args = dict(t0=0.0, t1=1.0, order=3) | change
    with pytest.raises(ValidationError) as err:
        reference_bounds(REFERENCES[name], **args)
    assert err.value.field == field and "\n" not in str(err.value)


BAD_BOUNDS = [
    ("lower", dict(lower=np.zeros((5, 6)), upper=np.zeros((5, 6)))),
    ("lower", dict(lower=np.zeros((2, 5)))),
    ("lower", dict(lower=np.zeros(6))),
    ("lower", dict(lower="low")),
    ("upper", dict(upper=np.zeros((3, 6)))),
    ("lower[1, 4]", dict(lower=np.where(np.arange(12).reshape(2, 6) == 10, np.nan, -1.0))),
    ("lower[0, 2]", dict(lower=np.where(np.arange(12).reshape(2, 6) == 2, 2.0, -1.0))),
    ("t1", dict(t1=-1.0)),
    ("t0", dict(t0=math.nan)),
]


@pytest.mark.parametrize("field, change", BAD_BOUNDS, ids=[f for f, _ in BAD_BOUNDS])
def test_malformed_bounds_are_refused_naming_the_field(field, change):
    args = dict(t0=0.0, t1=1.0, lower=-np.ones((2, 6)), upper=np.ones((2, 6))) | change
    with pytest.raises(ValidationError) as err:
        ReferenceBounds(**args)
    assert err.value.field == field


def test_bounds_are_read_only_copies():
    lower = -np.ones((2, 6))
    b = ReferenceBounds(0.0, 1.0, lower, np.ones((2, 6)))
    lower[0, 0] = -5.0
    assert b.lower[0, 0] == -1.0 and not b.lower.flags.writeable and not b.upper.flags.writeable
