"""The controllers: each type against the NumPy oracle loop, and the baselines' defining facts."""

import numpy as np
import pytest
from simulation_oracle import oracle_run

import stewart as st
from stewart.control import Tanh, sig
from stewart.control.functions import ln_cosh, tanh_sig_integral
from stewart.simulation import AXES, build_controller, scenario_from_dict, simulate

QD = [0.05, -0.03, 0.1, 0.02, -0.04, 0.1]
PHI_BOUNDS = {"phi_min": [1000, 62, 31], "phi_max": [1300, 108, 72]}
CONTROLLERS = [
    {"name": "tcac", "type": "tcac", "LP1": 5e4, "LP2": 5e4, "LD": 1e5, "KD": 0.2, "alpha": 0.6,
     "Gamma": 5.0, "epsilon": 500.0, **PHI_BOUNDS},
    {"name": "ac", "type": "ac", "LP": 1e5, "LD": 1e5, "KD": 0.2, "Gamma": [5.0, 1.0, 2.0], "epsilon": 500.0, **PHI_BOUNDS},
    {"name": "tpd", "type": "tpd", "LP1": 5e4, "LP2": 5e4, "LD": 1e5, "KD": 0.2, "alpha": 0.6},
    {"name": "pd", "type": "pd", "KP": [2e5, 2e5, 2e5, 1e5, 1e5, 1e5], "KD": 5e4},
    {"name": "pid", "type": "pid"},
]


def _scenario(q0, duration=0.02, **task):
    return scenario_from_dict({
        "plant": {"preset": "mathworks"},
        "task": {"q0": list(q0), "qd": QD, "duration": duration, "control_period": 5e-4, **task},
        "controller": CONTROLLERS,
    })


@pytest.mark.parametrize("name", [c["name"] for c in CONTROLLERS])
def test_every_controller_type_matches_the_numpy_oracle(name):
    sc = _scenario(np.array(QD) + [0.03, -0.02, 0.04, 0.05, -0.03, 0.06])
    res = simulate(sc, name)
    ref = oracle_run(sc, name, sc.n_steps)
    q = np.column_stack([res.table[f"q_{a}"] for a in AXES])
    tau = np.column_stack([res.table[f"tau_{i}"] for i in range(1, 7)])
    np.testing.assert_allclose(q, ref["q"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(tau, ref["tau"], rtol=0, atol=1e-9 * np.abs(ref["tau"]).max())


@pytest.mark.parametrize("name", ["tpd", "pd", "pid"])
def test_known_gravity_baselines_hold_the_platform_at_the_target(name):
    """Started at rest on q_d, controllers with exact gravity (and the PID with its preloaded
    integrator) command exactly the holding forces J^-T G, and the platform stays put."""
    sc = _scenario(QD, duration=0.5)
    ctrl = build_controller(sc.controller(name))
    ctrl.reset(sc.model, sc.q0, sc.qd, sc.control_period)
    hold = np.linalg.solve(st.jacobian(sc.model, sc.qd).T, st.gravity(sc.model, sc.qd))
    np.testing.assert_allclose(ctrl.step(0.0, sc.qd, np.zeros(6)), hold, rtol=1e-9)
    res = simulate(sc, name)
    err = np.abs(np.column_stack([res.table[f"e_{a}"] for a in AXES])).max()
    assert err < 1e-9


def test_adaptive_controller_at_the_target_with_wrong_estimate_moves_it():
    """TCAC at rest on q_d with phi_hat(0) = phi_min: gravity is under-estimated, so the platform
    sags, and the adaptive law raises the estimates."""
    sc = _scenario(QD, duration=0.5)
    res = simulate(sc, "tcac")
    assert res.table["phi_hat_1"][-1] > 1000.0
    assert res.table["e_Z"][5] < 0


def test_controller_state_is_time_stamped_and_visible():
    sc = _scenario(QD)
    ctrl = build_controller(sc.controller("tcac"))
    ctrl.reset(sc.model, sc.q0, sc.qd, sc.control_period)
    assert ctrl.t == 0.0
    np.testing.assert_array_equal(ctrl.phi_hat, [1000, 62, 31])
    ctrl.step(0.0, np.array(QD) - 0.01, np.zeros(6))  # below target: the estimates rise
    assert ctrl.t == pytest.approx(5e-4)
    assert not np.array_equal(ctrl.phi_hat, [1000, 62, 31])


def test_stop_condition():
    sc = scenario_from_dict({
        "plant": {"preset": "mathworks"},
        "task": {"q0": [0.0] * 6, "qd": QD, "duration": 1.0, "control_period": 5e-4},
        "simulation": {"stop_error": 0.05},
        "controller": [CONTROLLERS[0]],
    })
    res = simulate(sc, "tcac")
    assert res.status == "stopped" and res.rows == 1  # the initial error already exceeds 0.05


def test_paper_functions():
    x = np.array([-2.0, -0.3, 0.0, 0.2, 1.5])
    np.testing.assert_allclose(sig(x, 0.6), np.sign(x) * np.abs(x) ** 0.6)
    np.testing.assert_allclose(Tanh(x), np.tanh(x))
    np.testing.assert_allclose(ln_cosh(x), np.log(np.cosh(x)), rtol=1e-14, atol=1e-16)
    assert np.isfinite(ln_cosh(np.array([1e4]))[0])
    # (8) by quadrature equals the closed form at alpha = 1, and is even in dq
    K = np.array([1.0, 2.0, 0.5, 1.0, 3.0])
    np.testing.assert_allclose(tanh_sig_integral(x, K, 1.0), np.log(np.cosh(K * x)) / K, rtol=1e-12)
    np.testing.assert_allclose(tanh_sig_integral(x, K, 0.6), tanh_sig_integral(-x, K, 0.6), rtol=1e-12)
    # and its derivative is the integrand (fundamental theorem), by central differences
    h = 1e-6
    d = (tanh_sig_integral(x + h, K, 0.6) - tanh_sig_integral(x - h, K, 0.6)) / (2 * h)
    np.testing.assert_allclose(d, np.tanh(K * sig(x, 0.6)), rtol=1e-6, atol=1e-8)


def test_compiled_inverse_matches_lapack_and_flags_singular():
    from stewart._jit.control_law import inverse_or_none
    rng = np.random.default_rng(3)
    p = st.presets.mathworks()
    for q in rng.uniform(-0.3, 0.3, (100, 6)):
        J = st.jacobian(p, q)
        np.testing.assert_allclose(inverse_or_none(J), np.linalg.inv(J), rtol=1e-11, atol=1e-12)
    A = rng.standard_normal((6, 6))
    np.testing.assert_allclose(inverse_or_none(A) @ A, np.eye(6), atol=1e-10)
    A[3] = 2 * A[1]
    assert inverse_or_none(A) is None
    A[0, 0] = np.nan
    assert inverse_or_none(A) is None
