"""The continuous-time tube level along a reference (stewart.certify.ultimate), checked against independent truths.

* The differential inequality the level rests on, ``V' <= -lambda (V - Phi) + F sqrt(2 V / m_low)`` (the norm form),
  is held to central differences of V (24) itself along the continuous-time loop (23) (the NumPy model's mass
  matrix, Kane bias forces and gravity, the laws of stewart.control) at seeded states of the tube, with lambda
  from :func:`decay_rate`, ``m_bar``, ``m_low``, ``xi_chi`` proven over a window of the path
  (:func:`_window_constants`), and F proven from its residual and skew bounds; Phi is recomputed by hand from the
  projection box. It is also held to being used: some state comes close to it.
* :func:`level_from_rate` is held to the closed forms of its module docstring, written out in floats.
* :func:`continuous_level` is held to its own claim: its level lies below its tube, and the rate it reports is
  proven again by :func:`decay_rate` on that tube's radius and speed (:func:`sublevel_radius`, :func:`speed_bound`).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from flint import arb
from tracking_loop import closed_loop_flow, reference_at

from stewart.analysis.lyapunov import lyapunov_24
from stewart.certify.arb import ball_upper
from stewart.certify.decay import DecayRate, decay_rate
from stewart.certify.decrease import potential_lower, speed_bound, sublevel_radius
from stewart.certify.envelope import scenario_assumptions
from stewart.certify.reference import reference_bounds
from stewart.certify.tracking import _window_constants, tracking_start_upper
from stewart.certify.ultimate import ContinuousLevel, continuous_level, estimate_share, level_from_rate
from stewart.control.tracking import feedforward
from stewart.dynamics import bias_forces, mass_matrix
from stewart.simulation import build_controller, scenario_from_dict

CERTIFIED = Path(__file__).parents[1] / "scenarios" / "certified.toml"
#: The slow sine of tests/test_certify_tracking.py: 5 mm (5 mrad) at 0.2 Hz on every axis around `certified`'s q_d.
OMEGA, AMPLITUDE = 2 * math.pi * 0.2, 0.005
#: The tube's regions: the window's box of q_d widened by this half-width [m, rad].
HALFWIDTH = np.array([0.01, 0.01, 0.01, 0.012, 0.012, 0.012])
#: (controller, feedforward) as in tests/test_certify_tracking.py's V' test: TCAC without, AC with the feedforward.
CASES = [("TCAC", False), ("AC", True)]


def _scenario(feedforward_: str):
    """`certified`'s plant, start and gains tracking the slow sine around its q_d for 1 s, without the impulse."""
    data = tomllib.loads(CERTIFIED.read_text())
    qd = data["task"].pop("qd")
    data["name"] = "certified-sine"
    data["task"]["duration"] = 1.0
    data["task"]["reference"] = {"type": "sine", "offset": qd, "amplitude": [AMPLITUDE] * 6, "omega": [OMEGA] * 6}
    data.pop("disturbance")
    for c in data["controller"]:
        c["feedforward"] = feedforward_
    return scenario_from_dict(data, source="test_certify_ultimate")


_WINDOWS: dict = {}


def _window(name: str, ff: bool):
    """The scenario, its problem, and the constants proven over one window [0, 1] s of the path (cached)."""
    if (name, ff) not in _WINDOWS:
        sc = _scenario("reference" if ff else "none")
        pb, broken = scenario_assumptions(sc, name, tracking=True)
        assert broken == []
        b = reference_bounds(sc.reference, 0.0, sc.duration, order=2)
        win = _window_constants(pb, pb.gains, b, HALFWIDTH, ff, 8, 2)
        assert win.m_low > 0 and np.isfinite(win.m_bar) and np.isfinite(win.xi_chi)
        _WINDOWS[name, ff] = (sc, pb, win)
    return _WINDOWS[name, ff]


def _xi_eff(gains, win) -> float:
    """``xi_chi + c_M / (2 eps)``, rounded up: the reference's ``-e'^T C_d e'`` taken from the velocity dissipation."""
    return ball_upper(arb(float(win.xi_chi)) + arb(float(win.mdot)) / (2 * arb(float(gains.epsilon))))


def _force(gains, win, radius) -> float:
    """``F >= ||delta|| + eps ||C_d - C_d^T|| ||T||`` with ``|e_i| <= radius_i`` (``||T|| <= ||tanh(KP1 r)||``)."""
    tanh = sum(((arb(float(k)) * arb(float(x))).tanh() ** 2 for k, x in zip(gains.KP1, radius)), arb(0)).sqrt()
    return ball_upper(arb(float(win.residual)) + arb(float(gains.epsilon)) * arb(float(win.skew)) * tanh)


def _phi_share(gains, phi) -> float:
    """Phi by hand: ``sum_c e_c^2 / (2 Gamma_c)`` over the adapted parameters, ``e_c`` the farther end of the box."""
    e = np.maximum(phi - gains.phi_min, gains.phi_max - phi)
    return float(sum(e[c] ** 2 / (2 * gains.Gamma[c]) for c in range(3) if gains.Gamma[c] > 0))


# -- the norm form's differential inequality, against V (24) along the loop ----------------------------------


@pytest.mark.slow  # about a second or more: out of the quick subset
@pytest.mark.parametrize("name, ff", CASES)
def test_V_rate_along_the_loop_stays_under_the_norm_forms_bound(name, ff):
    """At 200 seeded states of the tube ``|e_i| <= r_i``, ``|e'_i| <= v_i`` (r, v of a sublevel set whose box fits the
    window's regions; 160 anywhere, phi_hat anywhere in its box, half of them at the far corner where ``V_phi = Phi``;
    40 with e ~ 0 and e' along ``M^-1 delta``, where ``z^T f`` is largest for its V), times of the window and scales
    from 1e-3 to 1 of the box, central differences of V along (23) (the moving sine, the laws'
    feedforward where ``ff``) never exceed ``-lambda (V - Phi) + F sqrt(2 V / m_low)``. The bound is not vacuous:
    for TCAC (a small eps, lambda tiny) some V' > 0 reaches more than a quarter of it; for AC (Phi large: the form
    counts V_phi in sqrt(V)) the decay term does, V' < 0 coming within a factor 5 of a negative bound, and the bound
    without the estimate's share Phi is beaten."""
    sc, pb, win = _window(name, ff)
    plant, model, ref, g = sc.plant, pb.model, sc.reference, pb.gains
    phi = np.asarray(plant.phi, float)
    assert g.epsilon > 0
    # the tube: a sublevel set whose box lies inside the regions, so q = q_d(t) + e stays where m_bar, m_low, xi_chi hold
    L = arb(0.9 * min(potential_lower(g, win.m_bar, i, float(HALFWIDTH[i])) for i in range(6)))
    r = sublevel_radius(g, win.m_bar, L)
    v = speed_bound(g, L, win.m_low, r)
    assert np.all(r <= HALFWIDTH)
    lam = decay_rate(g, win.m_bar, _xi_eff(g, win), r, v)[0].rate
    assert lam > 0
    F, Phi = _force(g, win, r), _phi_share(g, phi)
    assert ball_upper(estimate_share(g, phi)) == pytest.approx(Phi, rel=1e-12)

    def at(t):
        return reference_at(ref, t)

    flow = closed_loop_flow(plant, model, g, ref, ff)  # unprojected: the projection's term would be <= 0

    def V3(x, dx, t):
        """V at t - h, t, t + h along the flow ``dx``: one call (the LP2 integral's quadrature costs per call), the
        rows' targets q_d(t + k h) broadcast against theirs."""
        ks = np.array([-1.0, 0.0, 1.0])[:, None]
        q, qdot, phi_hat = (a + ks * h * d for a, d in zip(x, dx))
        q_d, q_d1, _ = ref.evaluate(t + ks[:, 0] * h)
        return lyapunov_24(plant, g, q, qdot - q_d1, q_d, phi_hat, phi)

    rng = np.random.default_rng(17)
    far = np.where(phi - g.phi_min > g.phi_max - phi, g.phi_min, g.phi_max)  # the corner where V_phi = Phi
    h, rows = 1e-6, []  # the central difference's step [s]
    for k in range(200):
        t, scale = rng.uniform(0.0, sc.duration), 10 ** rng.uniform(-3, 0)
        q_d, q_d1, q_d2 = at(t)
        if k < 160:  # anywhere in the tube
            e, e_dot = scale * rng.uniform(-r, r), scale * rng.uniform(-v, v)
            phi_hat = rng.uniform(g.phi_min, g.phi_max) if k % 2 else far + 1e-9 * (phi - far)
        else:  # where z^T f is largest for its V: e ~ 0, e' along M^-1 delta, phi_hat = phi (V_phi = 0)
            wrench = feedforward(model, q_d, q_d1, q_d2) if ff else np.zeros(6)
            delta = wrench - mass_matrix(plant, q_d) @ q_d2 - bias_forces(plant, q_d, q_d1)
            u = np.linalg.solve(mass_matrix(plant, q_d), delta)
            e, e_dot, phi_hat = 1e-3 * scale * rng.uniform(-r, r), scale * u * np.min(v / np.abs(u)), phi.copy()
        x = (q_d + e, q_d1 + e_dot, phi_hat)
        dx = flow(*x, t)
        V_minus, V_now, V_plus = V3(x, dx, t)
        rate = (V_plus - V_minus) / (2 * h)
        assert V_now > 0
        bound = -lam * (V_now - Phi) + F * math.sqrt(2 * V_now / win.m_low)
        tol = 1e-6 * (abs(rate) + abs(bound)) + 1e-9  # the central difference's error
        assert rate <= bound + tol, (k, rate, bound, V_now)
        rows.append((rate, bound, V_now))
    rate, bound, V_all = np.array(rows).T
    pos, neg = bound > 0, (bound < 0) & (rate < 0)
    used = float(np.max(rate[pos] / bound[pos])) if pos.any() else -math.inf
    decay = float(np.max(bound[neg] / rate[neg])) if neg.any() else 0.0
    if name == "TCAC":
        assert used > 0.25, (used, decay)
    else:
        assert decay > 0.2, (used, decay)
        without = -lam * V_all + F * np.sqrt(2 * V_all / win.m_low)  # Phi = 0: V_phi taken as dissipated too
        assert np.any(rate > without), "the estimate's share is needed"


# -- level_from_rate against its closed forms ----------------------------------------------------------------


def _rate(lam: float, kappa) -> DecayRate:
    return DecayRate(lam, 0.5, 1.0, np.full(6, 10.0), np.asarray(kappa, float), "hand-made")


def _closed_forms(lam, kappa_max, m_low, F, Phi):
    b = F * math.sqrt(2 / m_low)
    norm = ((b + math.sqrt(b**2 + 4 * lam**2 * Phi)) / (2 * lam)) ** 2
    return norm, Phi + kappa_max * F**2 / lam


@pytest.mark.parametrize("kappa_max", [1e-5, 1e-3, 1e-1])
def test_level_from_rate_is_the_smaller_closed_form(kappa_max):
    """``y_u^2`` is ``((b + sqrt(b^2 + 4 lam^2 Phi)) / (2 lam))^2`` (norm, ``b = F sqrt(2 / m_low)``) or ``Phi + max(kappa)
    F^2 / lam`` (dissipation), the smaller, to 1e-12 (upper ends); with V0 below it the level is ``(y_u + growth)^2``,
    above it ``(sqrt(V0) + growth)^2``."""
    lam, m_low, F, Phi, growth = 0.7, 350.0, 12.0, 2.5, 0.3
    kappa = kappa_max * np.array([0.2, 1.0, 0.5, 0.3, 0.9, 0.1])
    norm, diss = _closed_forms(lam, kappa_max, m_low, F, Phi)
    for V0 in (0.0, 0.5 * min(norm, diss), 4 * max(norm, diss)):
        level, form, ult = level_from_rate(_rate(lam, kappa), m_low, arb(V0), F, arb(Phi), arb(growth))
        assert form == ("norm" if norm < diss else "dissipation")
        assert ball_upper(ult) == pytest.approx(min(norm, diss), rel=1e-12)
        top = max(math.sqrt(V0), math.sqrt(min(norm, diss)))
        assert ball_upper(level) == pytest.approx((top + growth) ** 2, rel=1e-12)
        assert ball_upper(level) >= (top + growth) ** 2 * (1 - 1e-15)  # a ball rounded outward: not below


def test_level_from_rate_without_kappa_takes_the_norm_form_and_without_a_rate_none():
    lam, m_low, F, Phi = 0.2, 500.0, 3.0, 0.0
    norm, _ = _closed_forms(lam, 0.0, m_low, F, Phi)
    assert norm == pytest.approx((2 * F / (math.sqrt(2 * m_low) * lam)) ** 2, rel=1e-14)  # Phi = 0: the decay's y_u
    level, form, ult = level_from_rate(_rate(lam, np.full(6, np.inf)), m_low, arb(1e-3), F, arb(Phi), arb(0))
    assert form == "norm" and ball_upper(ult) == pytest.approx(norm, rel=1e-12)
    assert ball_upper(level) == pytest.approx(norm, rel=1e-12)
    # Phi alone (no force): the level is Phi, the estimate's share, in both forms
    _, _, ult = level_from_rate(_rate(lam, np.full(6, 1e-3)), m_low, arb(0), 0.0, arb(1.5), arb(0))
    assert ball_upper(ult) == pytest.approx(1.5, rel=1e-12)
    assert level_from_rate(_rate(0.0, np.full(6, 1e-3)), m_low, arb(1.0), F, arb(Phi), arb(0)) is None


# -- continuous_level's fixed point, against a rate proven again on its tube ----------------------------------


@pytest.mark.slow  # about a second or more: out of the quick subset
@pytest.mark.parametrize("name, ff", CASES)
def test_continuous_level_lies_in_its_tube_whose_rate_is_proven_again(name, ff):
    """With the window's constants, V(0) from the start (and V(0) = 0, the ultimate level alone): the level is at
    most its tube and at least its ultimate level, the ultimate at least Phi; :func:`decay_rate` on the tube's
    ``sublevel_radius`` and ``speed_bound`` proves at least the reported rate, and :func:`level_from_rate` with it
    gives the reported level back."""
    sc, pb, win = _window(name, ff)
    g, phi = pb.gains, np.asarray(pb.plant.phi, float)
    xi = _xi_eff(g, win)
    F = _force(g, win, HALFWIDTH)
    start = tracking_start_upper(g, win.m_bar, pb.q0, reference_bounds(sc.reference, 0.0, 0.0, 1), pb.phi_tilde0)
    for V0 in (start, arb(0)):
        dec = continuous_level(g, win.m_bar, win.m_low, xi, V0, F, arb(0), HALFWIDTH, phi)
        assert isinstance(dec, ContinuousLevel), (name, V0)
        assert dec.level <= dec.tube and dec.ultimate <= dec.level and dec.estimate <= dec.ultimate
        assert dec.estimate == pytest.approx(_phi_share(g, phi), rel=1e-12)
        assert dec.level >= ball_upper(V0) and dec.form in ("norm", "dissipation")
        r = sublevel_radius(g, win.m_bar, arb(dec.tube))
        again = decay_rate(g, win.m_bar, xi, r, speed_bound(g, arb(dec.tube), win.m_low, r))[0]
        assert again.rate >= dec.rate.rate > 0, (again.rate, dec.rate.rate)
        level, form, _ = level_from_rate(dec.rate, win.m_low, V0, F, estimate_share(g, phi), arb(0))
        assert form == dec.form and ball_upper(level) == dec.level


def test_continuous_level_refuses_what_it_cannot_prove():
    """eps = 0 (no cross term, no rate), m_low <= 0 or an unbounded force: None, not a level."""
    sc = _scenario("reference")
    g = build_controller(sc.controller("AC")).bound_gains(sc.model)
    args = (1500.0, 368.0, 1e4, arb(1.0), 2.0, arb(0), HALFWIDTH)
    assert continuous_level(replace(g, epsilon=0.0), *args) is None
    assert continuous_level(g, 1500.0, 0.0, *args[2:]) is None
    assert continuous_level(g, *args[:4], math.inf, *args[5:]) is None
