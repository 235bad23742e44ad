"""One error contract for the model's public functions, NumPy and compiled alike.

Wrong shapes, NaN or inf, and complex input raise stewart.ValidationError naming the argument
(complex input used to lose its imaginary part silently, NaN used to come back as NaN); a pose
where an inverse is needed and does not exist raises stewart.SingularPoseError, on both sides.
"""

import warnings

import numpy as np
import pytest

import stewart as st
from stewart import fast

P = st.presets.mathworks()
Q = np.array([0.05, -0.03, 0.1, 0.1, -0.05, 0.2])
QDOT = np.array([0.1, 0.2, -0.1, 0.05, 0.1, -0.2])  # [m/s, rad/s]
QDDOT = 2.0 * QDOT  # [m/s^2, rad/s^2]
TAU = np.full(6, 2e4)

# function, its array arguments (name, a valid value) in order
NUMPY_API = {
    "leg_lengths": (st.leg_lengths, [("q", Q)]),
    "leg_vectors": (st.leg_vectors, [("q", Q)]),
    "leg_unit_vectors": (st.leg_unit_vectors, [("q", Q)]),
    "jacobian": (st.jacobian, [("q", Q)]),
    "singularity_measures": (st.singularity_measures, [("q", Q)]),
    "scan_path": (st.scan_path, [("q_start", Q), ("q_end", -Q)]),
    "forward_kinematics": (st.forward_kinematics, [("lengths", P.home_leg_lengths), ("q_guess", Q)]),
    "mass_matrix": (st.mass_matrix, [("q", Q)]),
    "coriolis_matrix": (st.coriolis_matrix, [("q", Q), ("qdot", QDOT)]),
    "bias_forces": (st.bias_forces, [("q", Q), ("qdot", QDOT)]),
    "gravity": (st.gravity, [("q", Q)]),
    "gravity_regressor": (st.gravity_regressor, [("q", Q)]),
    "forward_dynamics": (st.forward_dynamics, [("q", Q), ("qdot", QDOT), ("tau", TAU)]),
    "inverse_dynamics": (st.inverse_dynamics, [("q", Q), ("qdot", QDOT), ("qddot", QDDOT)]),
    "kinetic_energy": (st.kinetic_energy, [("q", Q), ("qdot", QDOT)]),
    "potential_energy": (st.potential_energy, [("q", Q)]),
    "total_energy": (st.total_energy, [("q", Q), ("qdot", QDOT)]),
}
FAST_API = {
    "jacobian": (fast.jacobian, ["q"]),
    "mass_matrix": (fast.mass_matrix, ["q"]),
    "bias_forces": (fast.bias_forces, ["q", "qdot"]),
    "gravity": (fast.gravity, ["q"]),
    "gravity_regressor": (fast.gravity_regressor, ["q"]),
    "forward_dynamics": (fast.forward_dynamics, ["q", "qdot", "tau"]),
}
VALID = {"q": Q, "qdot": QDOT, "tau": TAU}


def _with(value, how: str):
    """A bad version of a valid argument."""
    x = np.array(value, dtype=float)
    if how == "shape":
        return x[..., :-1]
    if how == "nan":
        x[..., 2] = np.nan
        return x
    if how == "inf":
        x[..., -1] = -np.inf
        return x
    if how == "complex":
        return x + 1e-3j  # a cast to float would drop the 1e-3j, with no more than a warning
    if how == "complex-real":
        return x.astype(complex)  # even a zero imaginary part: complex is not accepted
    if how == "text":
        return ["0.1"] * x.shape[-1]
    raise AssertionError(how)


BAD = ("shape", "nan", "inf", "complex", "complex-real", "text")
NUMPY_CASES = [(f, i, how) for f, (_, args) in sorted(NUMPY_API.items()) for i in range(len(args)) for how in BAD]


@pytest.mark.parametrize("name, index, how", NUMPY_CASES)
def test_numpy_api_refuses_bad_arrays_naming_the_argument(name, index, how):
    fn, args = NUMPY_API[name]
    values = [v for _, v in args]
    values[index] = _with(values[index], how)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a ComplexWarning would mean a cast was tried
        with pytest.raises(st.ValidationError) as err:
            fn(P, *values)
    assert err.value.field == args[index][0]
    assert str(err.value).startswith(f"{args[index][0]} = ")


@pytest.mark.parametrize("how", BAD)
def test_rotation_functions_refuse_bad_angles(how):
    theta = Q[3:]
    for fn in (st.rotation, st.euler_rate_matrix):
        with pytest.raises(st.ValidationError) as err:
            fn(_with(theta, how))
        assert err.value.field == "theta"
    with pytest.raises(st.ValidationError) as err:
        st.kinematics.euler_rate_matrix_dot(theta, _with(theta, how))
    assert err.value.field == "theta_dot"


FAST_CASES = [(f, i, how, batch) for f, (_, args) in sorted(FAST_API.items()) for i in range(len(args))
              for how in BAD for batch in (False, True)]


@pytest.mark.parametrize("name, index, how, batch", FAST_CASES)
def test_fast_api_refuses_bad_arrays_naming_the_argument(name, index, how, batch):
    fn, args = FAST_API[name]
    values = [np.tile(VALID[a], (4, 1)) if batch else VALID[a].copy() for a in args]
    values[index] = _with(values[index], how)
    if batch and how == "nan":
        values[index][[0, 1, 3], 2] = VALID[args[index]][2]  # only state 2 is bad
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(st.ValidationError) as err:
            fn(P, *values)
    assert err.value.field == args[index]
    if batch and how == "nan":
        assert "state 2" in str(err.value)


def test_numpy_api_names_the_first_bad_argument_and_keeps_good_input_working():
    with pytest.raises(st.ValidationError, match="^qdot = "):
        st.forward_dynamics(P, Q, [0.0] * 5, TAU)
    with pytest.raises(st.ValidationError, match="^tau = .*no NaN or inf"):
        st.forward_dynamics(P, Q, QDOT, [1.0, 2.0, np.nan, 0.0, 0.0, 0.0])
    # lists, integers and read-only arrays are fine, and agree with the compiled side
    ro = Q.copy()
    ro.setflags(write=False)
    expected = fast.forward_dynamics(P, Q, QDOT, TAU)
    np.testing.assert_allclose(st.forward_dynamics(P, ro, QDOT.tolist(), [20000] * 6), expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(fast.forward_dynamics(P, Q.tolist(), QDOT.tolist(), [20000] * 6), expected, rtol=0, atol=0)


@pytest.mark.parametrize("offset", [0.0, 1e-12, -1e-9, 5e-7])
def test_singular_mass_matrix_is_a_singular_pose_on_both_sides(offset):
    """At cos(beta) = 0 E is singular and so is M; near it q'' is rounding noise. Both sides refuse
    the same poses (the NumPy side used to return numbers, or LinAlgError; fast differed at the edge)."""
    from stewart.kinematics import EULER_SINGULAR_COS
    q = np.array([0.0, 0.0, 0.0, np.pi / 2 + offset, 0.3, 0.0])
    assert abs(np.cos(q[3])) <= EULER_SINGULAR_COS
    for fn in (st.forward_dynamics, fast.forward_dynamics):
        with pytest.raises(st.SingularPoseError, match="Euler-rate map is singular"):
            fn(P, q, QDOT, TAU)
    batch = np.tile(Q, (3, 1))
    batch[1] = q
    with pytest.raises(st.SingularPoseError, match="state 1"):
        fast.forward_dynamics(P, batch, np.zeros((3, 6)), np.zeros((3, 6)))


def test_just_off_the_singular_pose_both_sides_agree():
    q = np.array([0.0, 0.0, 0.0, np.pi / 2 - 1e-3, 0.3, 0.0])
    a, b = st.forward_dynamics(P, q, QDOT, TAU), fast.forward_dynamics(P, q, QDOT, TAU)
    assert np.all(np.isfinite(a))
    np.testing.assert_allclose(a, b, rtol=1e-7, atol=1e-7 * np.abs(a).max())


def test_complex_step_inside_the_model_still_works():
    """The public functions refuse complex input, but C is still built from complex-step
    derivatives of M: they match central differences of the public M."""
    h = 1e-6
    dM = st.dynamics.mass_matrix_partials(P, Q)
    for j in range(6):
        e = np.eye(6)[j] * h
        fd = (st.mass_matrix(P, Q + e) - st.mass_matrix(P, Q - e)) / (2 * h)
        np.testing.assert_allclose(dM[j], fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())
    C = st.coriolis_matrix(P, Q, QDOT)
    np.testing.assert_allclose(C @ QDOT, st.bias_forces(P, Q, QDOT), rtol=1e-10, atol=1e-9)
