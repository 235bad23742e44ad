import numpy as np
import pytest
from appendix import appendix_jacobian
from conftest import random_poses, rel_err

import stewart as st
from stewart.errors import ForwardKinematicsError, ValidationError
from stewart.kinematics import euler_rate_matrix, euler_rate_matrix_dot, rotation, scan_path


def _central_difference(f, x, h):
    return np.array([(f(x + h * e) - f(x - h * e)) / (2 * h) for e in np.eye(len(x))]).T


def test_rotation_is_ry_rx_rz_and_orthonormal():
    rng = np.random.default_rng(0)
    for theta in rng.uniform(-np.pi, np.pi, (50, 3)):
        R = rotation(theta)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-14)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)
    # Elementary rotations one at a time: beta about x, gamma about y, delta about z.
    b = 0.3
    np.testing.assert_allclose(rotation([b, 0, 0]) @ [0, 1, 0], [0, np.cos(b), np.sin(b)], atol=1e-15)
    np.testing.assert_allclose(rotation([0, b, 0]) @ [0, 0, 1], [np.sin(b), 0, np.cos(b)], atol=1e-15)
    np.testing.assert_allclose(rotation([0, 0, b]) @ [1, 0, 0], [np.cos(b), np.sin(b), 0], atol=1e-15)
    # Order: Ry(gamma) Rx(beta) Rz(delta)
    np.testing.assert_allclose(rotation([0.2, 0.5, 1.0]),
                               rotation([0, 0.5, 0]) @ rotation([0.2, 0, 0]) @ rotation([0, 0, 1.0]), atol=1e-15)


def test_euler_rate_matrix_gives_angular_velocity_of_R():
    """[omega]x = R' R^T, R' by central differences along theta'."""
    rng = np.random.default_rng(1)
    h = 1e-6
    for _ in range(100):
        theta, theta_dot = rng.uniform(-1.2, 1.2, 3), rng.uniform(-1, 1, 3)
        R_dot = (rotation(theta + h * theta_dot) - rotation(theta - h * theta_dot)) / (2 * h)
        W = R_dot @ rotation(theta).T
        omega_fd = np.array([W[2, 1], W[0, 2], W[1, 0]])
        np.testing.assert_allclose(euler_rate_matrix(theta) @ theta_dot, omega_fd, atol=1e-9)
        E_dot_fd = (euler_rate_matrix(theta + h * theta_dot) - euler_rate_matrix(theta - h * theta_dot)) / (2 * h)
        np.testing.assert_allclose(euler_rate_matrix_dot(theta, theta_dot), E_dot_fd, atol=1e-9)


def test_jacobian_matches_central_differences_at_200_poses(platform):
    for q in random_poses(200, seed=2):
        J = st.jacobian(platform, q)
        J_fd = _central_difference(lambda x: st.leg_lengths(platform, x), q, 1e-5)
        assert rel_err(J, J_fd) < 1e-7


def test_jacobian_equals_appendix_a16_a25_with_erratum_2():
    a, b, d, h0 = 1.7, 0.45, 3.1, 1.8
    p = st.presets.liu_6_3(a, b, d, home_height=h0)
    for q in random_poses(100, seed=3):
        J_paper = appendix_jacobian(a, b, d, q, h0, sign_a19=+1.0, erratum_2=True)
        np.testing.assert_allclose(st.jacobian(p, q), J_paper, rtol=1e-12, atol=1e-13)


def test_appendix_a19_as_printed_has_a_sign_error():
    """(A19) prints '- dL/dY_T2 (a/sqrt 3) sin(beta) sin(delta)'; the derivative of (A3)-(A4) with
    (A10)-(A12) needs '+'. The printed sign gives a wrong column 4 for legs 3, 4 whenever
    beta sin(delta) != 0, and only there."""
    a, b, d = 2.0, 0.5, 4.0
    p = st.presets.liu_6_3(a, b, d)
    q = np.array([0.05, -0.03, 0.1, 0.25, -0.2, 0.3])
    diff = np.abs(appendix_jacobian(a, b, d, q, 2.0, sign_a19=-1.0) - st.jacobian(p, q))
    assert diff[2:4, 3].min() > 1e-3
    diff[2:4, 3] = 0
    assert diff.max() < 1e-13
    # and erratum 2 is needed: (A9) as printed is wrong as soon as beta != 0
    diff9 = np.abs(appendix_jacobian(a, b, d, q, 2.0, sign_a19=1.0, erratum_2=False) - st.jacobian(p, q))
    assert diff9[:2].max() > 1e-3


def test_leg_lengths_at_home_and_unit_vectors(platform):
    np.testing.assert_allclose(st.leg_lengths(platform, np.zeros(6)), platform.home_leg_lengths, rtol=1e-15)
    u = st.leg_unit_vectors(platform, random_poses(1, 4)[0])
    np.testing.assert_allclose(np.linalg.norm(u, axis=1), 1.0, rtol=1e-15)
    np.testing.assert_allclose(st.jacobian(platform, np.zeros(6)), platform.home_jacobian, atol=1e-15)


# Forward kinematics from home over the documented box: 10 000 poses per preset in
# tests/test_reliability.py (test_forward_kinematics_over_10000_poses, slow), which checks the residual
# and the step count too.


def test_forward_kinematics_from_displaced_guess(platform):
    rng = np.random.default_rng(6)
    for q in random_poses(200, seed=7):
        guess = q + rng.choice([-1.0, 1.0], 6) * 0.1
        res = st.forward_kinematics(platform, st.leg_lengths(platform, q), q_guess=guess)
        np.testing.assert_allclose(res.q, q, atol=1e-10, rtol=0)


def test_forward_kinematics_reports_failure():
    p = st.presets.mathworks()
    # Legs far too short to reach each other: no pose exists.
    with pytest.raises(ForwardKinematicsError) as info:
        st.forward_kinematics(p, np.full(6, 0.5))
    assert info.value.residual > 1e-11 and "did not converge" in str(info.value)
    with pytest.raises(ValidationError, match="lengths"):
        st.forward_kinematics(p, [3.0] * 5)
    with pytest.raises(ValidationError, match="q_guess"):
        st.forward_kinematics(p, [3.0] * 6, q_guess=[np.nan] * 6)


def test_singularity_measures_agree_with_svd(platform):
    q = random_poses(1, 8)[0]
    m = st.singularity_measures(platform, q)
    sv = np.linalg.svd(st.jacobian(platform, q), compute_uv=False)
    assert m.cond == pytest.approx(sv[0] / sv[-1], rel=1e-12)
    assert m.sigma_min == pytest.approx(sv[-1], rel=1e-12)
    J = st.jacobian(platform, q)  # cond_F from the matrix and its inverse, not from singular values
    assert m.cond_F == pytest.approx(np.linalg.norm(J, "fro") * np.linalg.norm(np.linalg.inv(J), "fro"), rel=1e-12)
    assert m.cond <= m.cond_F <= 6 * m.cond


def test_a_pose_is_judged_at_load_by_the_number_the_run_stops_on():
    """simulation.singular_cond between cond_2(J) and cond_F(J) of q0: the run would stop at its first
    sample on cond_F, so the loader refuses q0 and names cond_F; just above cond_F it loads and runs."""
    from stewart.errors import ValidationError
    from stewart.simulation import load_scenario, scenario_from_dict
    sc = load_scenario("paper")
    m = st.singularity_measures(sc.plant, sc.q0)
    assert m.cond < m.cond_F
    data = {"plant": {"preset": "mathworks"}, "task": {"q0": sc.q0.tolist(), "qd": sc.q0.tolist(), "duration": 0.01,
                     "control_period": 5e-4, "force_limit": 5e5},
            "controller": [{"name": "PD", "type": "pd", "KP": 1e5, "KD": 1e4}],
            "simulation": {"singular_cond": (m.cond + m.cond_F) / 2}}
    with pytest.raises(ValidationError, match=r"task\.q0.*cond_F\(J\) = "):
        scenario_from_dict(data)
    data["simulation"]["singular_cond"] = m.cond_F * 1.001
    res = st.simulate(scenario_from_dict(data), "PD")
    assert res.status == "completed", res.message

    # a reference is judged by the same number at its sampled poses (here a sine standing at q0)
    ref = dict(data, task={k: v for k, v in data["task"].items() if k != "qd"})
    ref["task"]["reference"] = {"type": "sine", "offset": sc.q0.tolist(), "amplitude": [0.0] * 6, "omega": [1.0] * 6}
    ref["simulation"] = {"singular_cond": (m.cond + m.cond_F) / 2}
    with pytest.raises(ValidationError, match=r"task\.reference.*cond_F\(J\) = "):
        scenario_from_dict(ref)
    ref["simulation"] = {"singular_cond": m.cond_F * 1.001}
    assert scenario_from_dict(ref).tracking


def test_path_scan_finds_the_twist_singularity_of_paper_literal():
    """On the mathworks plant the straight path from the paper's q(0) to q_d crosses a
    singularity near delta = 1.6 rad. Located by det J changing sign."""
    p = st.presets.mathworks()
    q0 = np.array([0.6, 0.4, 1.2, 0.4, 1.0, 2.0])
    qd = np.array([0.3, 0.2, 0.6, 0.2, 0.5, 1.0])
    scan = scan_path(p, q0, qd)
    assert scan.crosses_singularity
    assert scan.worst_cond == np.inf
    q_cross = scan.worst_q
    assert abs(np.linalg.det(st.jacobian(p, q_cross))) < 1e-10
    assert 1.4 < q_cross[5] < 1.8


def test_path_scan_without_crossing_reports_worst_conditioning():
    p = st.presets.mathworks()
    scan = scan_path(p, np.zeros(6), [0.1, 0.0, 0.1, 0.0, 0.0, 0.2], samples=51)
    assert not scan.crosses_singularity
    assert np.isfinite(scan.worst_cond)
    assert scan.worst_cond >= scan.cond.max() * (1 - 1e-9)
    assert 0.0 <= scan.worst_s <= 1.0
