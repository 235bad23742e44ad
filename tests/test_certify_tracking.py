"""The certified tube along a reference (stewart.certify.tracking), checked against independent truths.

Each bound the tracking chain adds is held to a value computed another way: the reference's bounds to central
differences of its own samples, the Coriolis bounds and the residual force to the NumPy model at sampled poses,
V(0) to (24) itself, xi_chi to S's eigenvalues at sampled poses and errors. The chain's verdict is held to runs:
a slow sine on `certified`'s plant and gains is certified for the continuous-time loop, and simulated runs stay
inside its tube and under its force bound; a fast one fails at a named link; a plug-in reference that declares no
bounds is refused before any proof. The certificate costs seconds, so it is computed once (through the CLI, which
passes the reference on) and the tests that read it are slow.
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from conftest import CachedCliRunner
from rich.console import Console
from tracking_loop import closed_loop_flow, reference_at

from stewart.analysis.bounds import force_bound_along
from stewart.analysis.lyapunov import lyapunov_24
from stewart.analysis.theorem import chi_matrix
from stewart.certify.decay import state_hold_bound
from stewart.certify.envelope import SAMPLED_LINK, certify_scenario, loop_assumptions, scenario_assumptions
from stewart.certify.inertia import mass_constants
from stewart.certify.reference import reference_bounds
from stewart.certify.region import mass_partial_norms
from stewart.certify.sampled import TubeConstants, acceleration_bound, hold_error_bound, jacobian_partials, regressor_partials
from stewart.certify.tracking import (
    PATH_FRACTION,
    _window_constants,
    coriolis_norm,
    path_windows,
    reference_hold,
    residual_norm,
    tracking_start_upper,
    tracking_xi_chi,
)
from stewart.cli import app
from stewart.cli.certify import _print_envelopes
from stewart.cli.check import _print_check
from stewart.control.functions import Tanh, sig
from stewart.control.laws import bounded_wrench
from stewart.control.tracking import feedforward
from stewart.dynamics import bias_forces, gravity_regressor, mass_matrix
from stewart.dynamics.christoffel import coriolis_matrix, mass_matrix_partials
from stewart.kinematics.legs import jacobian
from stewart.simulation import AXES, build_controller, scenario_from_dict
from stewart.trajectory import Reference, ReferenceBounds, Sine

ROOT = Path(__file__).parents[1]
CERTIFIED = ROOT / "scenarios" / "certified.toml"
runner = CachedCliRunner()
#: A slow, small sine: 5 mm (5 mrad) at 0.2 Hz on every axis around `certified`'s q_d.
OMEGA = 2 * math.pi * 0.2
AMPLITUDE = 0.005


def _sine_data(amplitude=AMPLITUDE, omega=OMEGA, duration=1.0, feedforward_="none") -> dict:
    """`certified`'s plant, start and gains tracking a sine around its q_d, without the impulse."""
    data = tomllib.loads(CERTIFIED.read_text())
    qd = data["task"].pop("qd")
    data["name"] = "certified-sine"
    data["task"]["duration"] = duration
    data["task"]["reference"] = {"type": "sine", "offset": qd, "amplitude": [amplitude] * 6, "omega": [omega] * 6}
    data.pop("disturbance")
    for c in data["controller"]:
        c["feedforward"] = feedforward_
    return data


def _scenario(**kw):
    return scenario_from_dict(_sine_data(**kw), source="test_certify_tracking")


@pytest.fixture(scope="module")
def scenario():
    return _scenario()


@pytest.fixture(scope="module")
def certified(tmp_path_factory):
    """`stewart certify` on the slow sine (AC, feedforward = "reference", 1 s): the JSON document and the exit code."""
    path = tmp_path_factory.mktemp("tracking") / "sine.toml"
    path.write_text(tomli_w.dumps(_sine_data(feedforward_="reference")))
    # a smaller force-bound search than the default (a looser bound, the same links): the claims below need no more
    res = runner.invoke(app, ["certify", str(path), "--controller", "AC", "--json", "--max-leaves", "128"])
    return res.exit_code, json.loads(res.output)["envelopes"][0], path


# -- the reference's bounds over the path's windows --------------------------------------------------


def test_path_windows_cover_the_run_and_hold_every_central_difference(scenario):
    """The windows tile [0, duration]; on each, q_d's samples lie in row 0 and every central difference of q_d
    (of q_d') in row 1 (row 2): by the mean-value theorem a difference quotient is an average of the derivative."""
    ref, width = scenario.reference, np.full(6, 0.004)  # narrow: the path is cut into several windows
    wins = path_windows(ref, 1.0, width)
    assert len(wins) > 1 and wins[0].t0 == 0.0 and wins[-1].t1 == 1.0
    assert all(a.t1 == b.t0 for a, b in zip(wins, wins[1:]))
    h = 1e-4
    for b in wins:
        assert np.all(b.upper[0] - b.lower[0] <= PATH_FRACTION * width)
        t = np.linspace(b.t0 + h, b.t1 - h, 41)
        q, qdot, _ = ref.evaluate(t)
        qp, qdotp, _ = ref.evaluate(t + h)
        qm, qdotm, _ = ref.evaluate(t - h)
        for row, samples in ((0, q), (1, (qp - qm) / (2 * h)), (2, (qdotp - qdotm) / (2 * h))):
            tol = 1e-9 * max(1.0, float(np.max(np.abs(b.upper[row]))))  # the rounding of the differences
            assert np.all(samples >= b.lower[row] - tol) and np.all(samples <= b.upper[row] + tol), row
        assert np.all(qdot >= b.lower[1]) and np.all(qdot <= b.upper[1])


# -- the terms V' gains along a moving reference -----------------------------------------------------


def _poses(lo, hi, n, seed):
    return np.random.default_rng(seed).uniform(lo, hi, size=(n, 6))


@pytest.mark.slow  # about a second or more: out of the quick subset
def test_coriolis_bounds_hold_and_the_identities_they_rest_on(scenario):
    """``||M'(v)|| <= c_M`` and ``||C(q, v) - C(q, v)^T|| <= 2 ||n|| ||v||`` at sampled poses and velocities, and the
    identities of the derivation: ``C(q, a) b = C(q, b) a`` and ``M'(v) = C(q, v) + C(q, v)^T`` (Christoffel C)."""
    plant, qd = scenario.plant, np.asarray(scenario.reference.offset)
    lo, hi = qd - 0.03, qd + 0.03
    n = mass_partial_norms(plant, lo, hi)
    vmax = np.array([0.01, 0.02, 0.01, 0.03, 0.01, 0.02])
    c_M, skew = coriolis_norm(n, vmax)
    rng = np.random.default_rng(3)
    worst = [0.0, 0.0]
    for q in _poses(lo, hi, 20, 1):
        a, b = rng.uniform(-vmax, vmax), rng.uniform(-vmax, vmax)
        C = coriolis_matrix(plant, q, a)
        np.testing.assert_allclose(C @ b, coriolis_matrix(plant, q, b) @ a, rtol=1e-9, atol=1e-9)
        Mdot = np.tensordot(a, mass_matrix_partials(plant, q), axes=1)
        np.testing.assert_allclose(Mdot, C + C.T, rtol=1e-9, atol=1e-9)
        worst = [max(worst[0], np.linalg.norm(Mdot, 2)), max(worst[1], np.linalg.norm(C - C.T, 2))]
    assert worst[0] <= c_M and worst[1] <= skew
    assert c_M < 20 * worst[0] and skew < 20 * worst[1]  # bounds, not vacuous ones


@pytest.mark.parametrize("name, ff", [("TCAC", False), ("AC", True)])
def test_V_rate_along_the_loop_is_the_derivations_sum(scenario, name, ff):
    """Central differences of V (24) in e, e' along the continuous-time loop (23) with a moving reference equal the
    derivation's sum: the set point's terms with e, e' (chi from S), plus ``-e'^T C_d e' + eps T^T (C_d^T - C_d) e'
    + z^T delta`` (the adaptation's term cancels; the estimates stay inside their box)."""
    plant, gains = scenario.plant, build_controller(scenario.controller(name)).bound_gains(scenario.model)
    ref = Sine(scenario.reference.offset, [0.02, 0.01, 0.02, 0.03, 0.01, 0.02], [3.0, 2.0, 4.0, 1.0, 5.0, 2.5])
    rng = np.random.default_rng(7)

    def at(t):
        return reference_at(ref, t)

    flow = closed_loop_flow(plant, plant, gains, ref, ff)

    def V(q, qdot, phi_hat, t):
        q_d, q_d1, _ = at(t)
        return lyapunov_24(plant, gains, q[None], (qdot - q_d1)[None], q_d, phi_hat[None], plant.phi)[0]

    h = 1e-6
    for _ in range(5):
        t, e, e_dot = rng.uniform(0, 2), rng.uniform(-0.03, 0.03, 6), rng.uniform(-0.05, 0.05, 6)
        q_d, q_d1, q_d2 = at(t)
        q, qdot = q_d + e, q_d1 + e_dot
        phi_hat = rng.uniform(gains.phi_min, gains.phi_max)
        dx = flow(q, qdot, phi_hat, t)
        rate = (
            V(*(x + h * d for x, d in zip((q, qdot, phi_hat), dx)), t + h)
            - V(*(x - h * d for x, d in zip((q, qdot, phi_hat), dx)), t - h)
        ) / (2 * h)
        g, eps = gains, gains.epsilon
        T, D = Tanh(g.KP1 * e), Tanh(g.KD * e_dot)
        S = Tanh(g.KP2 * sig(e, g.alpha))
        z = e_dot + eps * T
        C_d = coriolis_matrix(plant, q, q_d1)
        wrench = feedforward(plant, q_d, q_d1, q_d2) if ff else np.zeros(6)
        delta = wrench - mass_matrix(plant, q) @ q_d2 - bias_forces(plant, q, q_d1)
        terms = [
            -e_dot @ (g.LD * D),
            -eps * T @ (g.LP1 * T),
            -eps * T @ (g.LP2 * S),
            -eps * T @ (g.LD * D),
            eps * e_dot @ chi_matrix(plant, g, q, q_d) @ e_dot,
            -e_dot @ C_d @ e_dot,
            eps * T @ (C_d.T - C_d) @ e_dot,
            z @ delta,
        ]
        assert rate == pytest.approx(sum(terms), rel=1e-5, abs=1e-6 * sum(abs(x) for x in terms)), (rate, terms)


@pytest.mark.parametrize("ff", [False, True], ids=["none", "reference"])
@pytest.mark.slow  # about a second or more: out of the quick subset
def test_the_residual_bound_holds_at_sampled_poses_and_times(scenario, ff):
    """``||ff - M(q) q_d'' - C(q, q_d') q_d'||`` from the NumPy model (``bias_forces`` is the Kane form, not the
    Christoffel one the bound encloses) at poses of the region and times of the window stays under the bound."""
    model, plant, ref = scenario.model, scenario.plant, scenario.reference
    b = reference_bounds(ref, 0.0, 1.0, order=2)
    region = (b.lower[0] - 0.02, b.upper[0] + 0.02)
    bound = residual_norm(model, plant, region, b, ff)
    worst = 0.0
    times = np.linspace(0.0, 1.0, 30)
    q_d, q_d1, q_d2 = ref.evaluate(times)
    for q, k in zip(_poses(*region, 30, 2), range(30)):
        wrench = feedforward(model, q_d[k], q_d1[k], q_d2[k]) if ff else np.zeros(6)
        delta = wrench - mass_matrix(plant, q) @ q_d2[k] - bias_forces(plant, q, q_d1[k])
        worst = max(worst, float(np.linalg.norm(delta)))
    assert 0 < worst <= bound < 40 * worst, (worst, bound)


def test_V0_bound_holds_at_the_start_of_the_reference(scenario):
    """(24) at t = 0 with e = q0 - q_d(0) and e' = -q_d'(0) (the platform at rest) is at most the bound."""
    for name in ("TCAC", "AC"):
        gains = build_controller(scenario.controller(name)).bound_gains(scenario.model)
        q_d, q_d1, _ = scenario.reference.evaluate(np.array([0.0]))
        V = lyapunov_24(scenario.plant, gains, scenario.q0[None], -q_d1, q_d[0], gains.phi0[None], scenario.plant.phi)
        m_bar = float(np.linalg.eigvalsh(mass_matrix(scenario.plant, scenario.q0)).max()) * (1 + 1e-12)
        bound = float(
            tracking_start_upper(
                gains, m_bar, scenario.q0, reference_bounds(scenario.reference, 0, 0, 1), gains.phi0 - scenario.plant.phi
            ).upper()
        )
        assert V[0] <= bound <= V[0] * 1.01, (name, V[0], bound)


def test_xi_chi_bound_holds_for_errors_independent_of_the_pose(scenario):
    """Along a reference e = q - q_d(t) is not a function of q: ``rho(S(q, e))`` at sampled q and e (S from
    ``chi_matrix`` with the pose q - e as its target) stays under the bound."""
    gains = build_controller(scenario.controller("AC")).bound_gains(scenario.model)
    qd, r = np.asarray(scenario.reference.offset), np.array([0.05, 0.05, 0.05, 0.06, 0.06, 0.06])
    lo, hi = qd - 0.02, qd + 0.02
    bound = tracking_xi_chi(scenario.plant, gains, lo, hi, r, max_leaves=2)
    rng = np.random.default_rng(5)
    found = max(
        float(np.abs(np.linalg.eigvalsh(chi_matrix(scenario.plant, gains, q, q - rng.uniform(-r, r)))).max())
        for q in _poses(lo, hi, 60, 4)
    )
    assert found <= bound < 3 * found, (found, bound)


# -- what the chain takes, and what it refuses -------------------------------------------------------


class Wobble(Reference):
    """A plug-in reference type that declares no bounds on its derivatives."""

    type = "wobble"

    def compute(self, t):
        q = 0.3 + 0.001 * np.sin(t)[:, None] * np.ones(6)
        return q, 0.001 * np.cos(t)[:, None] * np.ones(6), -0.001 * np.sin(t)[:, None] * np.ones(6)


class Declared(Wobble):
    """The same motion, with its bounds declared."""

    type = "declared"

    def derivative_bounds(self, t0, t1, order=3):
        c = np.r_[[[0.3] * 6], np.zeros((order, 6))]
        return ReferenceBounds(t0, t1, c - 0.001, c + 0.001)


def test_a_plug_in_reference_without_bounds_is_refused_at_the_assumptions_link(scenario):
    env = certify_scenario(replace(scenario, reference=Wobble()), "AC")
    assert not env.certified and not env.continuous_certified and env.iterations == 0
    assert [link.name for link in env.links] == ["assumptions"]
    assert "Wobble defines no derivative_bounds" in env.verdict and "proven bounds" in env.verdict
    # declared bounds pass the link; the set point's users (design, check) still refuse every reference
    assert loop_assumptions(replace(scenario, reference=Declared()), tracking=True) == []
    refused = loop_assumptions(replace(scenario, reference=Declared()))
    assert [u.field for u in refused] == ["task.reference"]


def test_gaussian_sensor_noise_is_refused_along_a_reference(scenario):
    """Gaussian noise has no bound: the tracking chain refuses it with the reason, not ignored."""
    env = certify_scenario(replace(scenario, noise_q=np.full(6, 1e-4)), "AC")
    assert env.iterations == 0 and env.failed_link.name == "assumptions" and "Gaussian noise has no bound" in env.verdict


@pytest.mark.slow
def test_bounded_noise_along_a_reference_is_covered_and_noisy_runs_stay_inside():
    """Uniform sensor noise on the 10 ms slow sine at a 0.2 ms hold (AC with the feedforward): the chain takes it in
    (the verdict names it), the force is proven over the measured box with the gains at the measured errors' bounds,
    so its bound is at least the exact sensor's, the sampled-data level grows with the law's and the update's errors,
    and seeded runs with that noise stay inside the tube and under the force bound (an estimate, not a proof)."""
    import stewart as st

    data = _sine_data(duration=0.01, feedforward_="reference")
    data["task"]["control_period"] = 2e-4
    exact = scenario_from_dict(data, source="test_certify_tracking")
    data["sensor"] = {"noise_q": 1e-6, "noise_qdot": 1e-5, "noise_distribution": "uniform"}
    noisy = scenario_from_dict(data, source="test_certify_tracking")
    e0, env = (certify_scenario(sc, "AC", max_leaves=128) for sc in (exact, noisy))
    assert e0.certified and env.certified, env.verdict
    assert "uniform sensor noise" in env.verdict and "uniform sensor noise" not in e0.verdict
    assert env.to_dict()["noise"] == {"q": [1e-6] * 6, "qdot": [1e-5] * 6} and e0.to_dict()["noise"] is None
    assert env.force_bound >= e0.force_bound and env.sampled.level > e0.sampled.level
    for seed in (1, 2):
        res = st.simulate(replace(noisy, seed=seed), "AC")
        assert res.status == "completed", res.message
        err = np.abs(res.q - res.qd).max(axis=0)
        assert np.all(err <= env.radius) and np.abs(res.tau_cmd).max() <= env.force_bound, (seed, err)


# -- the certificate, and runs against it ------------------------------------------------------------


@pytest.mark.slow
def test_a_slow_sine_holds_the_continuous_loop_and_fails_the_sampled_data_link_with_its_numbers(certified):
    """Every continuous link holds along the sine over 1 s; at the scenario's 0.5 ms hold the sampled-data link
    does not close, and fails with its numbers: both bounds (the growth over 2001 periods, the dissipation's level)
    against the tube's level (exit 3)."""
    code, env, _ = certified
    assert code == 3 and not env["certified"] and env["continuous_certified"], env["verdict"]
    failed = [link for link in env["links"] if not link["holds"]]
    assert [link["name"] for link in failed] == [SAMPLED_LINK]
    text = failed[0]["text"]
    assert "over 2001 periods" in text and "must stay below the tube's level" in text and "by the loop's dissipation" in text
    assert env["sampled"]["level"] > env["sampled"]["candidate"] and env["path"]["hold"]["feedforward"] is not None
    assert "tracking error stays in |q_i(t) - q_d,i(t)| <=" in env["verdict"]
    assert env["force_bound"] < env["force_limit"] and env["path"]["feedforward"] == "reference"
    assert env["path"]["reference"]["type"] == "sine" and len(env["path"]["windows"]) >= 1


@pytest.mark.slow
@pytest.mark.parametrize("control_period", [5e-4, 1e-4])
def test_runs_stay_inside_the_tube_and_under_the_force_bound(certified, control_period):
    """Simulated runs of the certified scenario (the sampled loop, at the scenario's period and closer to (23)):
    an estimate that the tube and the force bound are not violated, not a proof of either."""
    import stewart as st

    _, env, path = certified
    sc = replace(st.load_scenario(path), control_period=control_period)
    res = st.simulate(sc, "AC")
    assert res.status == "completed", res.message
    t = res.table
    err = np.array([np.max(np.abs(t[f"e_{a}"])) for a in AXES])
    tau = np.max(np.abs(np.column_stack([t[f"tau_cmd_{i}"] for i in range(1, 7)])))
    assert np.all(err <= np.asarray(env["radius"])) and tau <= env["force_bound"], (err, tau)


@pytest.mark.slow  # about a second or more: out of the quick subset
def test_a_too_fast_reference_fails_at_a_named_link():
    """The same 5 mm sine at 5 Hz: the reference's share of V's growth swamps the tube; the first failing link is named
    with its numbers, and nothing is claimed for the continuous loop either."""
    sc = _scenario(omega=2 * math.pi * 5.0)
    env = certify_scenario(sc, "AC", max_iterations=1)
    assert not env.certified and not env.continuous_certified
    link = env.failed_link
    assert link.name not in ("assumptions", SAMPLED_LINK) and link.name in env.verdict and any(c.isdigit() for c in link.text)
    # `stewart certify` names the reference and the tube's region around the path, not a set point's box
    con = Console(record=True, width=400)
    _print_envelopes(con, sc, [env])
    text = con.export_text()
    assert "q_d(t) the sine reference" in text and "region R = q_d(t) +- [" in text and "over 1 window(s)" in text


# -- the sampled-data loop along the reference -------------------------------------------------------

#: A fast sine (1 cm, 1 crad at 5-8 Hz): at a 10 ms hold the reference's terms are a large share of the hold error.
FAST = Sine([0.0] * 6, [0.01] * 6, [40.0, 36.0, 44.0, 32.0, 48.0, 40.0])


def _fast_reference(scenario) -> Sine:
    return Sine(scenario.reference.offset, FAST.amplitude, FAST.omega)


@pytest.mark.slow  # about a second or more: out of the quick subset
def test_the_hold_terms_of_a_reference_hold_at_sampled_times(scenario):
    """What the hold adds along a reference (``reference_hold``), against the NumPy model's feedforward (its Kane bias
    force, not the Christoffel form the bound encloses) at seeded sample times t_k and t_k + s, s in [0, T_c]:
    ``|ff(t_k + s) - ff(t_k)| <= offset + rate s`` per axis, ``|ff| <=`` its bound, and the reference's speed and
    acceleration under theirs."""
    model, ref, T, duration = scenario.model, _fast_reference(scenario), 0.01, 0.2
    wins = path_windows(ref, duration, np.full(6, 0.06))
    assert 1 < len(wins) < 16  # several windows: those a period before a window's start count too
    hold = reference_hold(model, [reference_bounds(ref, b.t0, b.t1, order=3) for b in wins], T, True)
    rng = np.random.default_rng(11)
    tk = rng.uniform(0.0, duration - T, 80)
    s = np.r_[rng.uniform(0.0, T, 60), np.full(20, T)]
    q, q1, q2 = ref.evaluate(tk)
    p, p1, p2 = ref.evaluate(tk + s)
    ff0 = np.array([feedforward(model, *row) for row in zip(q, q1, q2)])
    ff1 = np.array([feedforward(model, *row) for row in zip(p, p1, p2)])
    bound = hold.hold[0] + hold.hold[1] * s[:, None]
    assert np.all(np.abs(ff1 - ff0) <= bound)
    assert np.all(np.abs(ff0) <= hold.feedforward) and np.all(np.abs(q1) <= hold.rate)
    assert np.all(np.linalg.norm(q2, axis=1) <= hold.acceleration)
    # bounds, not vacuous ones: over a whole period the change reaches a fair share of the bound on some axis
    assert np.max(np.abs(ff1 - ff0)[60:] / bound[60:]) > 0.05
    assert np.max(np.abs(ff0) / hold.feedforward) > 0.5 and np.max(np.abs(q1) / hold.rate) > 0.9
    # without the feedforward the law holds nothing of the reference but its rates
    plain = reference_hold(model, [reference_bounds(ref, b.t0, b.t1, order=3) for b in wins], T, False)
    assert plain.feedforward is None and plain.hold is None and plain.acceleration == hold.acceleration


@pytest.fixture(scope="module")
def tracking_motion():
    """AC with the feedforward along the fast sine at a 10 ms hold for 0.2 s, and the exact motion between its
    samples (SciPy's DOP853 from each recorded sample with the recorded held force): per period s (POINTS,), q, q',
    q'' (POINTS, 6)."""
    from scipy.integrate import solve_ivp

    import stewart as st
    from stewart.dynamics import forward_dynamics

    sc = _scenario(feedforward_="reference")
    sc = replace(sc, reference=_fast_reference(sc), control_period=0.01, duration=0.2)
    res = st.simulate(sc, "AC")
    assert res.status == "completed", res.message
    T, points = sc.control_period, 8
    s = np.linspace(0.0, T, points)
    periods = []
    for k in range(len(res.t) - 1):

        def rhs(_, x, tau=res.tau[k]):
            return np.concatenate([x[6:], forward_dynamics(sc.plant, x[:6], x[6:], tau)])

        X = solve_ivp(rhs, (0.0, T), np.r_[res.q[k], res.qdot[k]], method="DOP853", rtol=1e-10, atol=1e-12, t_eval=s).y.T
        assert np.allclose(X[-1, :6], res.q[k + 1], atol=1e-7)  # the simulator's loop: DOP853 meets its next sample
        acc = np.array([forward_dynamics(sc.plant, x[:6], x[6:], res.tau[k]) for x in X])
        periods.append((res.t[k] + s, X[:, :6], X[:, 6:], acc))
    gains = build_controller(sc.controller("AC")).bound_gains(sc.model)
    return sc, res, gains, periods


def _motion_tube(tracking_motion):
    """A tube measured from the motion (its errors, speeds and commands widened by 20 %) over the motion's box widened
    by 1 cm, with the reference's hold terms: the tube, the box and the reference's bounds over the run."""
    sc, res, gains, periods = tracking_motion
    ref, T = sc.reference, sc.control_period
    Q = np.concatenate([p[1] for p in periods])
    lo, hi = Q.min(axis=0) - 0.01, Q.max(axis=0) + 0.01
    E = Q - ref.evaluate(np.concatenate([p[0] for p in periods]))[0]
    Qd = np.concatenate([p[2] for p in periods])
    Jbar, DJ = jacobian_partials(sc.plant, lo, hi)
    Ybar, DY = regressor_partials(sc.plant, lo, hi)
    rb = reference_bounds(ref, 0.0, sc.duration, order=3)
    hold = reference_hold(sc.model, [rb], T, True)
    m_low = mass_constants(sc.plant, lo, hi, max_leaves=8, rel_gap=0.5, samples=20).m_low
    assert m_low > 0
    tube = TubeConstants(
        1.0, 1.2 * np.abs(E).max(axis=0), 1.2 * np.abs(Qd).max(axis=0), 1.0, 1.2 * np.abs(res.tau_cmd).max(axis=0),
        m_low, mass_partial_norms(sc.plant, lo, hi, 1), Jbar, DJ, Ybar, DY, np.zeros(6), 0.0,
        feedforward=hold.feedforward, reference_acceleration=hold.acceleration, reference_hold=hold.hold,
    )
    return tube, (lo, hi), rb


@pytest.mark.slow  # about a second or more: out of the quick subset
def test_the_hold_error_along_a_reference_holds_inside_every_period(tracking_motion):
    """The sampled-data link's hold error along a reference, ``|J^T(q(t)) tau_k - w(t)|`` with w(t) the law at the
    current state, time and feedforward (the held phi_hat_k), and the acceleration bound against ``||e''||``, on the
    exact motion between samples, under the bounds of a tube measured from that motion (widened by 20 %) with the
    reference's terms (``reference_hold``) in it; the set point's bound on the same tube, without them, is beaten."""
    sc, res, gains, periods = tracking_motion
    ref, T = sc.reference, sc.control_period
    tube, _, _ = _motion_tube(tracking_motion)
    a = acceleration_bound(gains, tube, T)
    s = np.linspace(0.0, T, 8)
    bounds = np.array([hold_error_bound(gains, tube, a, x) for x in s])
    plain = replace(tube, feedforward=None, reference_acceleration=0.0, reference_hold=None)
    a_plain = acceleration_bound(gains, plain, T)
    bounds_plain = np.array([hold_error_bound(gains, plain, a_plain, x) for x in s])
    worst, e_acc, beaten = 0.0, 0.0, 0
    for k, (t, Qk, Qdk, acc) in enumerate(periods):
        q_d, q_d1, q_d2 = ref.evaluate(t)
        for i in range(1, len(t)):
            w = bounded_wrench(gravity_regressor(sc.model, Qk[i]), res.phi_hat[k], Qk[i] - q_d[i], Qdk[i] - q_d1[i], gains)
            w = w + feedforward(sc.model, q_d[i], q_d1[i], q_d2[i])
            err = np.abs(jacobian(sc.plant, Qk[i]).T @ res.tau[k] - w)
            assert np.all(err <= bounds[i]), (k, i, err, bounds[i])
            worst = max(worst, float(np.max(err / bounds[i])))
            beaten += int(np.any(err > bounds_plain[i]))
        e_acc = max(e_acc, float(np.linalg.norm(acc - q_d2, axis=1).max()))
    assert 0 < e_acc <= a and worst > 0.1 and beaten > 0, (worst, beaten)


@pytest.mark.slow  # about a second or more: out of the quick subset
def test_the_state_hold_bound_along_a_reference_holds_inside_every_period(tracking_motion):
    """The hold error's bound in the state along a reference (step R of stewart.certify.decay's docstring),
    ``state_hold_bound(gains, tube, T_c).bound(e', Tanh(KP1 e))`` at the current error and its rate, against the same
    ``|J^T(q(t)) tau_k - w(t)|`` on the exact motion between samples as the test above, on its tube with the
    reference's rate (``reference_hold``'s) and residual ``||ff - M(q) q_d'' - C(q, q_d') q_d'||`` (proven by
    ``residual_norm`` over the motion's box and the run's reference bounds). It can fail: the bound on the same tube
    without the reference's terms (``reference_rate``, ``reference_residual``, ``reference_hold``) is beaten at some
    instant. Its constant part alone is not beaten on this motion."""
    sc, res, gains, periods = tracking_motion
    ref, T = sc.reference, sc.control_period
    tube, (lo, hi), rb = _motion_tube(tracking_motion)
    residual = residual_norm(sc.model, sc.plant, (lo, hi), rb, True)
    assert np.isfinite(residual)
    hold = reference_hold(sc.model, [rb], T, True)
    tube = replace(tube, reference_rate=np.asarray(hold.rate, float), reference_residual=float(residual))
    state = state_hold_bound(gains, tube, T)
    plain = state_hold_bound(gains, replace(tube, reference_rate=None, reference_residual=0.0, reference_hold=None), T)
    worst, beaten, instants = 0.0, 0, 0  # beaten: instants where some axis exceeds the bound without the reference
    for k, (t, Qk, Qdk, _) in enumerate(periods):
        q_d, q_d1, q_d2 = ref.evaluate(t)
        for i in range(len(t)):  # s = 0 too: the sample itself
            e, e_dot = Qk[i] - q_d[i], Qdk[i] - q_d1[i]
            w = bounded_wrench(gravity_regressor(sc.model, Qk[i]), res.phi_hat[k], e, e_dot, gains)
            w = w + feedforward(sc.model, q_d[i], q_d1[i], q_d2[i])
            err = np.abs(jacobian(sc.plant, Qk[i]).T @ res.tau[k] - w)
            T_vec = Tanh(gains.KP1 * e)
            bound = state.bound(e_dot, T_vec)
            assert np.all(err <= bound), (k, i, err, bound)
            worst = max(worst, float(np.max(err / bound)))
            beaten += int(np.any(err > plain.bound(e_dot, T_vec)))
            instants += 1
    # the bound is used (a quarter of it on this motion), and the reference's terms are needed: without them it is beaten
    assert worst > 0.1 and beaten > 0, (worst, beaten, instants)


@pytest.mark.slow
def test_a_short_sine_is_certified_for_the_sampled_data_loop_and_its_runs_stay_inside():
    """10 ms of the slow sine at a 0.2 ms hold (AC with the feedforward): every link holds, the sampled-data link's
    with its numbers; the verdict is about the sampled-data loop along the reference, and runs of that loop (at its
    period and at the largest one found) stay inside the tube and under the force bound (an estimate, not a proof)."""
    import stewart as st

    data = _sine_data(duration=0.01, feedforward_="reference")
    data["task"]["control_period"] = 2e-4
    sc = scenario_from_dict(data, source="test_certify_tracking")
    env = certify_scenario(sc, "AC", max_leaves=128)  # a looser force bound than the default's, the same links
    assert env.certified and env.continuous_certified and not env.always, env.verdict
    link = env.links[-1]
    assert link.name == SAMPLED_LINK and link.holds and "over 51 periods" in link.text and "must stay below" in link.text
    assert env.sampled.holds and env.sampled.level < env.sampled.candidate == pytest.approx(env.V_bar)
    assert "certified for the sampled-data loop at T_c = 0.2 ms" in env.verdict
    assert "tracking error stays in |q_i(t) - q_d,i(t)| <=" in env.verdict
    assert "along the reference q_d(t)" in env.to_dict()["covers"] and env.path.hold.feedforward is not None
    assert env.largest_period > sc.control_period
    longest = sc.duration / math.ceil(sc.duration / env.largest_period)  # a divisor of the duration, at most it
    for period in (sc.control_period, longest):
        res = st.simulate(replace(sc, control_period=period), "AC")
        assert res.status == "completed", res.message
        err = np.abs(res.q - res.qd).max(axis=0)
        assert np.all(err <= env.radius) and np.abs(res.tau_cmd).max() <= env.force_bound, (period, err)


# -- payload ranges along a reference ------------------------------------------------------------------


def test_a_payload_range_whose_end_leaves_the_projection_bounds_is_refused_along_a_reference(scenario):
    """The projection bounds of `certified` are [1000, 1300] kg on the top's mass: the end 1350 kg is named."""
    env = certify_scenario(replace(scenario, m_top_range=(1100.0, 1350.0)), "AC")
    assert env.iterations == 0 and [link.name for link in env.links] == ["assumptions"]
    assert "at m_top = 1350 kg" in env.verdict and "Assumption 3" in env.verdict
    _, broken = scenario_assumptions(replace(scenario, m_top_range=(1100.0, 1300.0)), "AC", tracking=True)
    assert broken == []


@pytest.mark.slow  # about a second or more: out of the quick subset
def test_the_window_constants_hold_at_both_ends_of_a_payload_range(scenario):
    """Over a window of the path and a payload range, m_low, m_bar, xi_chi and the residual bound hold at both ends
    (``numpy.linalg.eigvalsh`` of M and of S at seeded poses and errors, the residual with the end's M), and the
    heavier end beats what the nominal plant's constants would allow: the range is what makes them hold."""
    rng_m = (1100.0, 1300.0)
    pb, broken = scenario_assumptions(replace(scenario, m_top_range=rng_m), "AC", tracking=True)
    assert broken == []
    ref, w = scenario.reference, np.array([0.01, 0.01, 0.01, 0.012, 0.012, 0.012])
    b = reference_bounds(ref, 0.0, 0.5, order=2)
    win = _window_constants(pb, pb.gains, b, w, True, 8, 2)
    region = win.region
    rng = np.random.default_rng(2)
    poses, times = rng.uniform(*region, size=(40, 6)), rng.uniform(0.0, 0.5, 40)
    q_d, q_d1, q_d2 = ref.evaluate(times)
    found = {"low": np.inf, "bar": 0.0, "xi": 0.0, "residual": 0.0}
    for m in rng_m:
        plant = scenario.plant.with_masses(m_top=m)
        for q, t, k in zip(poses, times, range(len(times))):
            eig = np.linalg.eigvalsh(mass_matrix(plant, q))
            found["low"], found["bar"] = min(found["low"], eig[0]), max(found["bar"], eig[-1])
            e = rng.uniform(-w, w)
            found["xi"] = max(found["xi"], float(np.abs(np.linalg.eigvalsh(chi_matrix(plant, pb.gains, q, q - e))).max()))
            ff = feedforward(pb.model, q_d[k], q_d1[k], q_d2[k])
            delta = ff - mass_matrix(plant, q) @ q_d2[k] - bias_forces(plant, q, q_d1[k])
            found["residual"] = max(found["residual"], float(np.linalg.norm(delta)))
    assert win.m_low <= found["low"] and found["bar"] <= win.m_bar and found["xi"] <= win.xi_chi
    assert found["residual"] <= win.residual
    nominal = _window_constants(replace(pb, m_top_range=None, plant=scenario.plant), pb.gains, b, w, True, 8, 2)
    assert found["bar"] > nominal.m_bar and found["residual"] > nominal.residual  # the nominal plant's would not hold


# -- `stewart check` along a reference -------------------------------------------------------------------


@pytest.mark.slow  # about a second or more: out of the quick subset
def test_check_takes_a_reference_and_says_theorem1_is_not_evaluated(tmp_path):
    """`stewart check` on the sine (feedforward on): exit 0; the reference's path is scanned, the force at t = 0 is the
    law's with its feedforward and under the row-wise bound at q0, the bounds along the path add the feedforward,
    and Theorem 1 (about a set point) is not evaluated, which the report says rather than claiming it."""
    path = tmp_path / "sine.toml"
    path.write_text(tomli_w.dumps(_sine_data(feedforward_="reference")))
    res = runner.invoke(app, ["check", str(path), "--samples", "100", "--json"])
    assert res.exit_code == 0, res.output
    rep = json.loads(res.output)
    con = Console(record=True, width=400)
    _print_check(con, rep)  # the text `stewart check` prints for this report
    text = con.export_text()
    assert "straight path q0 -> q_d(0)" in text and "the reference q_d(t), 201 samples" in text
    assert "not evaluated along a reference" in text and "with the feedforward" in text
    scope = rep["theorem1_scope"]
    assert scope["evaluated"] is False and scope["covers"] is None and "set point" in scope["not_covered"][0]
    assert not rep["reference_path"]["crosses_singularity"] and rep["reference_path"]["worst_cond"] > 1
    sc = scenario_from_dict(_sine_data(feedforward_="reference"), source="test")
    t = np.linspace(0.0, sc.duration, 201)
    q_d = sc.reference.evaluate(t)[0]
    for name, c in rep["controllers"].items():
        assert "theorem1" not in c and c["bounds"]["feedforward"]
        assert c["tau_at_t0_max"] <= c["bounds"]["at_q0_rowwise_max"]
        gains = build_controller(sc.controller(name)).bound_gains(sc.model)
        plain = force_bound_along(sc.model, q_d, gains)  # the feedback law's own bound at the reference's samples
        assert c["bounds"]["path_rowwise_max"] > float(np.max(plain.rowwise))


def test_V0_bound_holds_for_a_start_in_motion(scenario):
    """A start that moves, q'(0) != 0: (24) at t = 0 with e' = q'(0) - q_d'(0) is at most the bound, and the bound
    takes q'(0) in (it differs from the bound from rest)."""
    gains = build_controller(scenario.controller("AC")).bound_gains(scenario.model)
    q_d, q_d1, _ = scenario.reference.evaluate(np.array([0.0]))
    m_bar = float(np.linalg.eigvalsh(mass_matrix(scenario.plant, scenario.q0)).max()) * (1 + 1e-12)
    start = reference_bounds(scenario.reference, 0, 0, 1)
    for qdot0 in (q_d1[0], np.array([0.01, -0.02, 0.0, 0.01, 0.0, -0.01])):
        V = lyapunov_24(scenario.plant, gains, scenario.q0[None], (qdot0 - q_d1[0])[None], q_d[0], gains.phi0[None],
                        scenario.plant.phi)
        bound = float(tracking_start_upper(gains, m_bar, scenario.q0, start, gains.phi0 - scenario.plant.phi,
                                           qdot0).upper())
        assert V[0] <= bound <= V[0] * 1.05, (qdot0, V[0], bound)  # m_bar ||e'||^2 / 2 for e'^T M e' / 2
    rest = float(tracking_start_upper(gains, m_bar, scenario.q0, start, gains.phi0 - scenario.plant.phi).upper())
    assert rest != bound


def test_a_reference_start_at_its_own_rate_is_not_refused():
    """Without q0 a tracking scenario starts on its reference, q'(0) = q_d'(0), which rounding makes 1e-17 for a
    sine from its lowest point: the tracking chain takes it into V(0) rather than refuse it as a start in motion."""
    import tomllib

    from stewart.certify.envelope import loop_assumptions
    from stewart.simulation import scenario_from_dict

    root = Path(__file__).resolve().parents[1]
    data = tomllib.loads((root / "scenarios" / "simulator.toml").read_text())
    data["plant"]["file"] = str(root / "scenarios" / "platforms" / "simulator.toml")
    data["task"].pop("q0")
    sc = scenario_from_dict(data)
    assert np.any(sc.qdot0 != 0) and np.max(np.abs(sc.qdot0)) < 1e-15
    assert loop_assumptions(sc, tracking=True) == []
    assert [u.field for u in loop_assumptions(sc)] == ["task.qdot0", "task.reference"]  # the set-point chain's refusal


@pytest.mark.slow  # about two seconds: out of the quick subset
def test_the_residual_bound_at_the_same_time_holds_in_the_tube_and_beats_the_windows_box():
    """Given the tube ``|q(t) - q_d(t)| <= w`` the mean-value forms take w itself, not the distance from the region
    to the window's box of q_d: poses ``q_d(t) + e`` with ``|e| <= w`` (the tube's corners among them) stay under that
    bound, which is well below the bound for any pose of the region on a window where q_d moves by more than w."""
    fast = _scenario(amplitude=0.05, omega=3.0)
    model, plant, ref = fast.model, fast.plant, fast.reference
    b = reference_bounds(ref, 0.2, 0.4, order=2)  # q_d moves by about 2 cm, ten times the tube
    w = np.full(6, 0.002)
    region = (b.lower[0] - w, b.upper[0] + w)
    same = residual_norm(model, plant, region, b, True, halfwidth=w)
    anywhere = residual_norm(model, plant, region, b, True)
    rng = np.random.default_rng(7)
    times = rng.uniform(0.2, 0.4, 300)
    q_d, q_d1, q_d2 = ref.evaluate(times)
    e = rng.uniform(-w, w, size=(300, 6))
    e[:100] = np.sign(e[:100]) * w  # corners of the tube
    worst = 0.0
    for k in range(300):
        q = q_d[k] + e[k]
        delta = feedforward(model, q_d[k], q_d1[k], q_d2[k]) - mass_matrix(plant, q) @ q_d2[k] - bias_forces(plant, q, q_d1[k])
        worst = max(worst, float(np.linalg.norm(delta)))
    assert 0 < worst <= same < 40 * worst, (worst, same)
    assert same < anywhere / 3, (same, anywhere)


@pytest.mark.slow  # about two seconds: out of the quick subset
def test_the_bias_parts_mean_value_bound_holds_and_is_tighter_than_a_difference_of_boxes(monkeypatch):
    """With the feedforward of a model that is the plant, ``h(q_d, q_d') - h(q, q_d')`` is bounded by the mean value
    theorem, ``sum_k w_k sup |dh/dq_k|``, instead of a difference of the boxes of h over the window and the region:
    sampled poses and times stay under the bound, and the bound is below the one without it."""
    import pickle

    import stewart.certify.tracking as tracking

    fast = _scenario(amplitude=0.05, omega=3.0)  # 0.15 m/s, 0.15 rad/s: bias forces that matter
    model, plant, ref = fast.model, fast.plant, fast.reference
    assert pickle.dumps(model) == pickle.dumps(plant)  # the branch where the inertial and bias parts nearly cancel
    b = reference_bounds(ref, 0.2, 0.25, order=2)
    region = (b.lower[0] - 0.002, b.upper[0] + 0.002)
    bound = residual_norm(model, plant, region, b, True)
    times = np.linspace(0.2, 0.25, 40)
    q_d, q_d1, q_d2 = ref.evaluate(times)
    worst = 0.0
    for q, k in zip(_poses(*region, 40, 3), range(40)):
        delta = feedforward(model, q_d[k], q_d1[k], q_d2[k]) - mass_matrix(plant, q) @ q_d2[k] - bias_forces(plant, q, q_d1[k])
        worst = max(worst, float(np.linalg.norm(delta)))
    monkeypatch.setattr(tracking, "_bias_slope", lambda *args: None)
    boxes = residual_norm(model, plant, region, b, True)
    assert 0 < worst <= bound < boxes, (worst, bound, boxes)
