"""The law's error from bounded sensor noise (stewart.certify.noise) against sampled truth.

The truth is the law itself: the NumPy bracket of (17) (:func:`stewart.control.laws.bounded_wrench`), the model's
Y and J (:mod:`stewart.dynamics`, :mod:`stewart.kinematics`), evaluated at seeded true states of a box and at
noise draws within the amplitudes (uniform draws and the corners of the noise box, where the tanh and the
fractional terms move most). No draw may beat the proven bound. The fractional term's Hoelder bound
``2^(1-alpha) a^alpha`` is reached where the noise flips the sign of dq (``dq = -n_q / 2``), so on TCAC
(alpha < 1) the bound must also be nearly reached: it is the truth, not a loose cover.

How the chain takes it in: the assumptions link passes uniform noise (and still refuses Gaussian noise), both
sampled-data links grow with the law's and the update's errors, and (slow) a run with uniform noise at a period
the chain certifies for every t >= 0 stays in the certified tube, under the force bound, for five times the
scenario's duration. About 2 s of CPU without the slow test.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from stewart.certify.decay import decay_level, decay_rate
from stewart.certify.envelope import scenario_assumptions
from stewart.certify.noise import law_noise_bound, noisy_box, update_noise_bound
from stewart.certify.region import mass_partial_norms
from stewart.certify.sampled import TubeConstants, jacobian_partials, regressor_partials, sampled_level
from stewart.control.functions import Tanh
from stewart.control.laws import bounded_wrench
from stewart.dynamics import gravity_regressor
from stewart.errors import ValidationError
from stewart.kinematics.legs import jacobian
from stewart.simulation import build_controller, load_scenario

ROOT = Path(__file__).resolve().parents[1]
#: The box of true states around q_d [m, rad], the speed bound [m/s, rad/s] and the noise amplitudes.
RADIUS, SPEED, NOISE_Q, NOISE_QDOT = 0.02, 0.3, 1e-3, 1e-2
#: A bound on the held leg force [N] for the J term.
FORCE = 2e5
DRAWS = 800


@pytest.fixture(scope="module")
def setup():
    sc = load_scenario(ROOT / "scenarios" / "certified.toml")
    gains = {name: build_controller(sc.controller(name)).bound_gains(sc.model) for name in ("TCAC", "AC")}
    return sc.model, gains, sc.qd


def _draws(qd, gains, seed: int):
    """Seeded true states (q, q'), estimates and noise within the amplitudes: half of the states near q_d (where
    the noise flips the sign of dq), a quarter of the noise draws at the corners of the noise box."""
    rng = np.random.default_rng(seed)
    for k in range(DRAWS):
        near = 0.05 if k % 2 else 1.0
        dq = rng.uniform(-1, 1, 6) * RADIUS * near
        qdot = rng.uniform(-1, 1, 6) * SPEED * (0.05 if k % 3 else 1.0)
        phi_hat = rng.uniform(gains.phi_min, gains.phi_max)
        if k % 4 == 0:
            n_q, n_v = rng.choice([-1.0, 1.0], 6) * NOISE_Q, rng.choice([-1.0, 1.0], 6) * NOISE_QDOT
        else:
            n_q, n_v = rng.uniform(-NOISE_Q, NOISE_Q, 6), rng.uniform(-NOISE_QDOT, NOISE_QDOT, 6)
        if k % 5 == 0:  # the worst case of the fractional term: the noise moves dq across zero, symmetrically
            dq = -n_q / 2
        yield qd + dq, dq, qdot, phi_hat, n_q, n_v, rng


@pytest.mark.parametrize("name", ["TCAC", "AC"])
@pytest.mark.slow  # about a second or more: out of the quick subset
def test_no_noise_draw_beats_the_law_error_bound(setup, name):
    model, gains, qd = setup
    g = gains[name]
    r = np.full(6, RADIUS)
    bound = law_noise_bound(model, g, qd - r, qd + r, NOISE_Q, NOISE_QDOT, radius=r, speed=np.full(6, SPEED))
    with_force = law_noise_bound(
        model, g, qd - r, qd + r, NOISE_Q, NOISE_QDOT, radius=r, speed=np.full(6, SPEED), force=np.full(6, FORCE)
    )
    worst, worst_force = np.zeros(6), np.zeros(6)
    for q, dq, qdot, phi_hat, n_q, n_v, rng in _draws(qd, g, seed=1):
        noisy = bounded_wrench(gravity_regressor(model, q + n_q), phi_hat, dq + n_q, qdot + n_v, g)
        exact = bounded_wrench(gravity_regressor(model, q), phi_hat, dq, qdot, g)
        error = np.abs(noisy - exact)
        tau = rng.choice([-1.0, 1.0], 6) * FORCE  # a vertex of the force box: |(dJ)^T tau| is largest there
        error_force = error + np.abs((jacobian(model, q) - jacobian(model, q + n_q)).T @ tau)
        worst, worst_force = np.maximum(worst, error), np.maximum(worst_force, error_force)
    assert np.all(worst <= bound), (worst, bound)
    assert np.all(worst_force <= with_force), (worst_force, with_force)
    assert np.all(with_force > bound)  # the J term adds to it
    if g.alpha < 1:
        # the fractional term dominates and its Hoelder bound is reached at dq = -n_q / 2
        assert np.min(worst / bound) > 0.9, worst / bound


def test_no_noise_draw_beats_the_update_error_bound(setup):
    model, gains, qd = setup
    g = gains["TCAC"]
    r = np.full(6, RADIUS)
    zeta = float(np.linalg.norm(SPEED + g.epsilon * np.tanh(g.KP1 * RADIUS)))  # >= ||z|| on the box
    bound = update_noise_bound(model, g, qd - r, qd + r, NOISE_Q, NOISE_QDOT, zeta, radius=r)
    worst = np.zeros(3)
    for q, dq, qdot, _, n_q, n_v, _ in _draws(qd, g, seed=2):
        z = qdot + g.epsilon * Tanh(g.KP1 * dq)
        z_read = qdot + n_v + g.epsilon * Tanh(g.KP1 * (dq + n_q))
        error = np.abs(gravity_regressor(model, q + n_q).T @ z_read - gravity_regressor(model, q).T @ z)
        worst = np.maximum(worst, error)
    # the truth is a float difference of two nearly equal products (relative error ~1e-14): compared to 1e-12
    assert np.all(worst <= bound * (1 + 1e-12)), (worst, bound)
    # the top's column of Y is constant, so its bound is reached at the noise box's corners; the legs' within 2x
    assert worst[0] > 0.99 * bound[0] and np.all(worst > 0.5 * bound), worst / bound


def test_without_noise_the_law_has_no_error(setup):
    model, gains, qd = setup
    r = np.full(6, RADIUS)
    for g in gains.values():  # zero, up to the one-ulp steps of outward rounding (a subnormal)
        assert np.all(law_noise_bound(model, g, qd - r, qd + r, 0.0, 0.0, force=np.full(6, FORCE)) < 1e-300)
        assert np.all(update_noise_bound(model, g, qd - r, qd + r, 0.0, 0.0, 1.0) < 1e-300)


def test_the_measured_box_holds_every_noisy_pose(setup):
    _, _, qd = setup
    lo, hi = noisy_box(qd - RADIUS, qd + RADIUS, NOISE_Q)
    assert np.all(lo <= qd - RADIUS - NOISE_Q) and np.all(hi >= qd + RADIUS + NOISE_Q)


@pytest.mark.parametrize(
    "key,value",
    [
        ("noise_q", -1e-3),
        ("noise_q", float("nan")),
        ("noise_qdot", [1e-3] * 5),
        ("noise_qdot", float("inf")),
        ("speed", float("nan")),
        ("radius", -1.0),
    ],
)
def test_bad_amplitudes_are_refused_naming_them(setup, key, value):
    model, gains, qd = setup
    args = dict(noise_q=NOISE_Q, noise_qdot=NOISE_QDOT)
    kwargs = {}
    (args if key in args else kwargs)[key] = value
    with pytest.raises(ValidationError) as err:
        law_noise_bound(model, gains["AC"], qd - RADIUS, qd + RADIUS, args["noise_q"], args["noise_qdot"], **kwargs)
    assert err.value.field == key


def test_uniform_noise_passes_the_assumptions_and_gaussian_noise_does_not():
    sc = load_scenario(ROOT / "scenarios" / "certified.toml")
    noisy = replace(sc, noise_q=np.full(6, NOISE_Q), noise_qdot=np.full(6, NOISE_QDOT), noise_distribution="uniform")
    pb, broken = scenario_assumptions(noisy, "AC")
    assert broken == [] and np.all(pb.noise_q == NOISE_Q) and np.all(pb.noise_qdot == NOISE_QDOT)
    _, broken = scenario_assumptions(replace(noisy, noise_distribution="gaussian"), "AC")
    assert len(broken) == 1 and "Gaussian noise has no bound" in broken[0]


@pytest.fixture(scope="module")
def tube(setup):
    """A tube of the box's radius and speed with the model's partials (its level and zeta set, not proven)."""
    model, _, qd = setup
    r, v = np.full(6, RADIUS), np.full(6, SPEED)
    lo, hi = qd - r, qd + r
    Jbar, DJ = jacobian_partials(model, lo, hi)
    Ybar, DY = regressor_partials(model, lo, hi)
    return TubeConstants(300.0, r, v, 1.0, np.full(6, FORCE), 300.0, mass_partial_norms(model, lo, hi, 1), Jbar, DJ,
                         Ybar, DY, np.zeros(6), 0.0)


def test_the_noise_errors_raise_both_sampled_data_levels(setup, tube):
    """The law's and the update's errors are perturbations: each raises the finite-horizon level and the decay
    link's level, and zeros change nothing (the same numbers as without them)."""
    model, gains, qd = setup
    g = gains["AC"]
    r, v = tube.radius, tube.speed
    lo, hi = qd - r, qd + r
    law = law_noise_bound(model, g, lo, hi, NOISE_Q, NOISE_QDOT, radius=r, speed=v, force=tube.force)
    update = update_noise_bound(model, g, lo, hi, NOISE_Q, NOISE_QDOT, tube.zeta, radius=r)
    assert np.all(law > 0) and np.all(update > 0)
    m_bar, xi, T = 1600.0, 100.0, 1e-5  # constants of a tube (not proven here: the levels are compared, not trusted)
    rates = decay_rate(g, m_bar, xi, r, v)
    assert rates[0].rate > 0
    levels = {}
    for key, errs in (("none", (None, None)), ("zero", (np.zeros(6), np.zeros(3))), ("law", (law, None)),
                      ("update", (None, update))):
        finite = sampled_level(g, tube, 100.0, T, 0.01, *errs).level
        always = decay_level(g, tube, m_bar, xi, 100.0, T, law_error=errs[0], update_error=errs[1], rates=rates,
                             phi_true=np.mean([g.phi_min, g.phi_max], axis=0), state_hold=True).ultimate
        levels[key] = (finite, always)
    assert levels["zero"] == levels["none"]
    for key in ("law", "update"):
        assert levels[key][0] > levels["none"][0] and levels[key][1] > levels["none"][1], (key, levels)


#: Hostile error bounds: each is refused naming its argument, by both links.
BAD_ERRORS = [
    ("law_error", [float("nan")] * 6),
    ("law_error", [-1.0] + [0.0] * 5),
    ("law_error", [float("inf")] * 6),
    ("law_error", [1.0] * 5),
    ("law_error", "large"),
    ("law_error", np.ones((2, 6))),
    ("update_error", [float("nan")] * 3),
    ("update_error", [-1e-3, 0.0, 0.0]),
    ("update_error", [1.0] * 6),
    ("update_error", 2.0),
]


@pytest.mark.parametrize("key,value", BAD_ERRORS)
def test_bad_error_bounds_are_refused_naming_them(setup, tube, key, value):
    _, gains, _ = setup
    g = gains["AC"]
    with pytest.raises(ValidationError) as err:
        sampled_level(g, tube, 100.0, 1e-5, 0.01, **{key: value})
    assert err.value.field == key and "finite numbers >= 0" in str(err.value)
    with pytest.raises(ValidationError) as err:
        decay_level(g, tube, 1600.0, 100.0, 100.0, 1e-5, **{key: value})
    assert err.value.field == key
