"""Checks of the paper's theory along simulated runs: the Lyapunov function (24) and the bound (39)."""

from pathlib import Path

import numpy as np
import pytest

import stewart as st
from stewart.analysis import force_bound_along, lyapunov_along_table, theorem1_conditions
from stewart.simulation import AXES, build_controller, load_scenario, scenario_from_dict, simulate

SCENARIOS = Path(__file__).parents[1] / "scenarios"


def test_lyapunov_24_is_non_increasing_when_theorem_1_holds():
    """Exact gravity (phi_hat(0) = phi), no saturation, a small epsilon: Conditions 1-3 hold and
    (24) does not increase along a TCAC run from a small initial error, beyond integration error."""
    p = st.presets.mathworks()
    qd = np.array([0.05, -0.03, 0.1, 0.02, -0.04, 0.1])
    q0 = qd + 0.01
    data = {"plant": {"preset": "mathworks"},
            "task": {"q0": q0.tolist(), "qd": qd.tolist(), "duration": 1.0, "control_period": 5e-4},
            "controller": [{"name": "T", "type": "tcac", "LP1": 5e4, "LP2": 5e4, "LD": 1e5, "KD": 0.2,
                            "alpha": 0.6, "Gamma": 5.0, "epsilon": 1e-3, "phi_min": [1000, 62, 31],
                            "phi_max": [1300, 108, 72], "phi0": p.phi.tolist()}]}
    sc = scenario_from_dict(data)
    gains = build_controller(sc.controllers[0]).gains
    # 200 samples of M and 50 of S(q), not 2000 and 400: the conditions hold here by factors of 500
    # or more, and the sampled m_bar is the same to the bit, so the sample count decides nothing
    conditions = theorem1_conditions(p, gains, q0, qd, phi_true=p.phi, samples=200, chi_samples=50)
    assert [c["status"] for c in conditions] == ["satisfied"] * 3
    res = simulate(sc, "T")
    tau_cmd = np.column_stack([res.table[f"tau_cmd_{i}"] for i in range(1, 7)])
    assert np.abs(tau_cmd).max() < sc.force_limit  # no saturation
    V = lyapunov_along_table(p, gains, res.table, qd, p.phi)
    assert np.all(V >= 0)
    assert np.max(np.diff(V)) <= 1e-6 * V[0]
    assert V[-1] < 1e-2 * V[0]


@pytest.mark.parametrize("name", ["TCAC", "AC"])
def test_bound_39_is_never_below_the_commanded_force(name):
    sc = load_scenario(SCENARIOS / "paper.toml")
    res = simulate(sc, name)
    gains = build_controller(sc.controller(name)).gains
    Q = np.column_stack([res.table[f"q_{a}"] for a in AXES])
    bound = force_bound_along(sc.model, Q, gains)
    tau_cmd = np.abs(np.column_stack([res.table[f"tau_cmd_{i}"] for i in range(1, 7)]))
    assert np.all(bound.rowwise >= tau_cmd * (1 - 1e-12))
    assert np.all(bound.bound39 >= tau_cmd.max(axis=1) * (1 - 1e-12))
    assert np.all(bound.rowwise.max(axis=1) <= bound.bound39 * (1 + 1e-12))
