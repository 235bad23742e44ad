"""Hostile input to the model's two APIs (the NumPy reference ``stewart.*`` and the compiled ``stewart.fast.*``).

Three families, each case milliseconds:

* finite input whose answer is not finite (M at X = 1e160, q'' from tau = 1e308, C q' at q' = 1e200, ...):
  a ValidationError naming the argument and saying the result overflowed, or a refusal up front of a pose
  past POSITION_LIMIT (where J, G and Y used to come back as silently wrong finite numbers), never NaN or inf;
* inputs ``stewart.fast`` must take (other float widths, byte order, strides, memory order, read-only,
  lists, integers, empty batches): each checked against the NumPy model at the same numbers;
* inputs it must refuse (complex, object, strings, masked, wrong shapes, NaN): a one-line ValidationError
  naming the argument, the same on the NumPy side.
"""

import numpy as np
import pytest
from test_api_errors import FAST_API, NUMPY_API, QDDOT, QDOT, TAU, VALID, P, Q

import stewart as st
from stewart import fast
from stewart.kinematics.arguments import POSITION_LIMIT

# -- finite input, answer not finite -------------------------------------------------------------

#: The three cases reported, on both sides: (function name, argument name, its hostile value).
REPORTED = [
    ("mass_matrix", "q", np.array([1e160, 0, 0, 0, 0, 0.0])),
    ("forward_dynamics", "tau", np.full(6, 1e308)),
    ("bias_forces", "qdot", np.full(6, 1e200)),
]


def _call(api: dict, name: str, **given):
    """Call ``name`` of the NumPy or the fast API with valid arguments, some replaced by ``given``."""
    if api is NUMPY_API:
        fn, args = NUMPY_API[name]
        return fn(P, *[given.get(arg, value) for arg, value in args])
    fn, names = FAST_API[name]
    return fn(P, *[given.get(arg, VALID[arg]) for arg in names])


@pytest.mark.parametrize("api", [NUMPY_API, FAST_API], ids=["numpy", "fast"])
@pytest.mark.parametrize("name, arg, value", REPORTED, ids=[r[0] for r in REPORTED])
def test_the_reported_overflows_raise_instead_of_returning_nan(api, name, arg, value):
    # today: a NaN or inf matrix, returned without an error
    with pytest.raises(st.ValidationError) as err:
        _call(api, name, **{"q": np.zeros(6), "qdot": np.zeros(6), arg: value})
    assert err.value.field == arg
    message = str(err.value)
    assert "\n" not in message
    assert "overflowed float64" in message or f"at most {POSITION_LIMIT:g} m" in message


#: Functions of a pose whose answer is a function of u = s / L, so silently 0 once L overflows.
POSE_FUNCTIONS = ["jacobian", "gravity", "gravity_regressor", "mass_matrix"]


@pytest.mark.parametrize("api", [NUMPY_API, FAST_API], ids=["numpy", "fast"])
@pytest.mark.parametrize("name", POSE_FUNCTIONS)
@pytest.mark.parametrize("axis", [0, 1, 2])
def test_a_pose_past_the_position_limit_is_refused_not_answered_with_zeros(api, name, axis):
    # today J and Y come back finite and wrong (every u-column 0) at X = 1e160
    q = np.zeros(6)
    q[axis] = -1e160
    with pytest.raises(st.ValidationError, match="positions X, Y, Z of magnitude at most") as err:
        _call(api, name, q=q)
    assert err.value.field == "q"


def test_a_batch_names_the_state_past_the_position_limit_and_the_state_that_overflowed():
    Q3 = np.zeros((3, 6))
    Q3[2, 1] = 1e155
    with pytest.raises(st.ValidationError, match=r"\(state 2 is not\)"):
        fast.jacobian(P, Q3)
    Qdot3 = np.zeros((3, 6))
    Qdot3[1, 4] = 1e200
    with pytest.raises(st.ValidationError, match="overflowed float64 at state 1") as err:
        fast.bias_forces(P, np.zeros((3, 6)), Qdot3)
    assert err.value.field == "qdot"


#: Magnitudes put into one argument at a time; the answer must be finite or a ValidationError.
HUGE = [1e100, 1e150, 1e154, 1e160, 1e200, 1e300, 1.7e308]


def _huge_cases():
    for name, (_, args) in NUMPY_API.items():
        if name in ("leg_lengths", "leg_vectors", "singularity_measures", "scan_path", "forward_kinematics"):
            continue  # kinematics whose answer is the overflowed length itself, or a search
        for arg, _ in args:
            for index in (0, 3):  # a position and an angle (or the first and fourth entry)
                yield name, arg, index


HUGE_CASES = list(_huge_cases())


def _outcome(fn):
    """("refused", field) or ("answer", the result as one float array)."""
    try:
        result = fn()
    except st.ValidationError as exc:
        assert "\n" not in str(exc)
        return "refused", exc.field
    except st.SingularPoseError:
        return "singular", None
    parts = result if isinstance(result, tuple) else (result,)
    return "answer", np.concatenate([np.ravel(np.asarray(part, dtype=float)) for part in parts])


@pytest.mark.parametrize("name, arg, index", HUGE_CASES, ids=[f"{n}-{a}{i}" for n, a, i in HUGE_CASES])
def test_no_public_model_function_returns_a_non_finite_answer_for_finite_input(name, arg, index):
    held = 0
    names = [a for a, _ in NUMPY_API[name][1]]
    for sign in (1, -1):
        for magnitude in HUGE:
            x = np.array(dict(NUMPY_API[name][1])[arg], dtype=float)
            x[index] = sign * magnitude
            kind, what = _outcome(lambda: _call(NUMPY_API, name, **{arg: x}))
            if kind == "refused":
                assert what in names
            elif kind == "answer":
                assert np.isfinite(what).all(), (name, arg, index, sign * magnitude)
                held += 1
            if name in FAST_API:  # the compiled twin answers the same, or refuses the same
                fast_kind, fast_what = _outcome(lambda: _call(FAST_API, name, **{arg: x}))
                assert fast_kind == kind, (name, arg, sign * magnitude, kind, fast_kind)
                if kind == "answer":
                    np.testing.assert_allclose(fast_what, what, rtol=1e-9, atol=1e-9 * np.abs(what).max())
    assert held or name in ("mass_matrix", "jacobian")  # some extremes still have an answer (angles wrap)


# -- inputs stewart.fast must take, against the NumPy model ----------------------------------------


def _readonly(x):
    x = np.array(x)
    x.setflags(write=False)
    return x


#: How to present one valid argument x (float64, shape (6,) or (N, 6)): the presentations a user might pass.
PRESENTATIONS = {
    "float32": lambda x: x.astype(np.float32),
    "float16": lambda x: x.astype(np.float16),
    "longdouble": lambda x: x.astype(np.longdouble),
    "big-endian": lambda x: x.astype(">f8"),
    "big-endian float32": lambda x: x.astype(">f4"),
    "strided": lambda x: np.repeat(x, 2, axis=-1)[..., ::2],
    "reversed view": lambda x: x[..., ::-1][..., ::-1],
    "fortran order": np.asfortranarray,
    "read-only": _readonly,
    "list": lambda x: x.tolist(),
    "tuple": lambda x: tuple(map(tuple, x)) if x.ndim == 2 else tuple(x),
    "object of floats": lambda x: x.astype(object),
    "int64": lambda x: np.round(x * 10).astype(np.int64),
    "int8": lambda x: np.round(x * 10).astype(np.int8),
    "uint16": lambda x: np.abs(np.round(x * 10)).astype(np.uint16),
    "python ints": lambda x: np.round(x * 10).astype(int).tolist(),
    "memoryview": lambda x: memoryview(np.ascontiguousarray(x)),
    "numpy scalars": lambda x: [np.float32(v) for v in x] if x.ndim == 1 else [[np.float32(v) for v in r] for r in x],
}


def _numpy_model(name: str, args: list[np.ndarray]) -> np.ndarray:
    """The NumPy reference at the same float64 numbers, stacked over a batch."""
    fn = NUMPY_API[name][0]
    if args[0].ndim == 1:
        return np.asarray(fn(P, *args))
    if len(args[0]) == 0:
        return None
    return np.stack([np.asarray(fn(P, *[a[n] for a in args])) for n in range(len(args[0]))])


STATES = {"q": Q, "qdot": QDOT, "tau": TAU / 10}
BATCH = {"q": np.stack([Q, -Q, 0.5 * Q]), "qdot": np.stack([QDOT, -QDOT, 2 * QDOT]), "tau": np.stack([TAU, -TAU, 0.5 * TAU]) / 10}


@pytest.mark.parametrize("presentation", PRESENTATIONS)
def test_fast_takes_every_real_presentation_and_agrees_with_the_numpy_model(presentation):
    present = PRESENTATIONS[presentation]
    for name, (fn, names) in FAST_API.items():  # every function, one state and a batch of three
        for states in (STATES, BATCH):
            given = [present(states[arg]) for arg in names]
            result = fn(P, *given)
            # the oracle: the NumPy model at exactly the numbers the presentation holds (float32 rounding included)
            expected = _numpy_model(name, [np.asarray(g, dtype=float) for g in given])
            assert result.dtype == np.float64 and result.shape == expected.shape, name
            np.testing.assert_allclose(result, expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max(), err_msg=name)


def test_a_read_only_input_meets_the_compiled_specialisation_a_writeable_one_does():
    # numba types a read-only array apart: passed on as it is, it compiled a second copy of every
    # kernel (some 20 s of CPU on a cold cache) and kept two specialisations per kernel
    kernels = [getattr(fast, k) for k in dir(fast) if k.endswith(("_one", "_batch")) and hasattr(getattr(fast, k), "signatures")]
    for name, (fn, names) in FAST_API.items():
        for states in (STATES, BATCH):
            fn(P, *[states[arg] for arg in names])  # the writeable specialisation, compiled or loaded
    before = {k.__name__: len(k.signatures) for k in kernels}
    for name, (fn, names) in FAST_API.items():
        for states in (STATES, BATCH):
            given = [_readonly(states[arg]) for arg in names]
            np.testing.assert_array_equal(fn(P, *given), fn(P, *[states[arg] for arg in names]), err_msg=name)
            assert not any(g.flags.writeable for g in given)  # and the caller's arrays stay as they were
    assert {k.__name__: len(k.signatures) for k in kernels} == before


@pytest.mark.parametrize("name", sorted(FAST_API))
def test_an_empty_batch_gives_an_empty_answer_of_the_right_shape(name):
    fn, names = FAST_API[name]
    result = fn(P, *[np.zeros((0, 6))] * len(names))
    one = fn(P, *[STATES[arg] for arg in names])
    assert result.shape == (0,) + one.shape and result.dtype == np.float64


def test_fast_leaves_its_inputs_untouched():
    given = [np.asfortranarray(BATCH[a]) for a in ("q", "qdot", "tau")]
    before = [g.copy() for g in given]
    fast.forward_dynamics(P, *given)
    for g, b in zip(given, before):
        np.testing.assert_array_equal(g, b)


# -- inputs both APIs must refuse ----------------------------------------------------------------------


def _masked(x):
    return np.ma.masked_array(x, mask=np.arange(x.size).reshape(x.shape) == 0)


def _with_entry(entry):
    def make(x):
        out = np.array(x, dtype=object)
        out.flat[0] = entry
        return out

    return make


def _far_longdouble(x):
    out = np.array(x, dtype=np.longdouble)
    out.flat[0] = np.longdouble("1e400")  # finite as a long double, past float64's range
    return out


REFUSE = {
    "complex": lambda x: x + 0j,
    "complex with zero imaginary part": lambda x: x.astype(np.complex64),
    "object holding None": _with_entry(None),
    "object holding True": _with_entry(True),
    "object holding a string": _with_entry("0.1"),
    "object holding a complex": _with_entry(1 + 2j),
    "strings": lambda x: x.astype(str),
    "bytes": lambda x: b"\x00" * 6,
    "booleans": lambda x: x > 0,
    "datetimes": lambda x: np.zeros(x.shape, "M8[s]"),
    "structured": lambda x: np.zeros(x.shape, [("a", float)]),
    "masked": _masked,
    "None": lambda x: None,
    "a dict": lambda x: {"q": list(x)},
    "a scalar": lambda x: 0.5,
    "shape (5,)": lambda x: np.zeros(5),
    "shape (7,)": lambda x: np.zeros(7),
    "shape (0,)": lambda x: np.zeros(0),
    "shape (6, 5)": lambda x: np.zeros((6, 5)),
    "shape (2, 6, 1)": lambda x: np.zeros((2, 6, 1)),
    "ragged": lambda x: [list(x), list(x)[:5]],
    "NaN": lambda x: np.where(np.arange(x.size) == 2, np.nan, x),
    "inf": lambda x: np.where(np.arange(x.size) == 1, -np.inf, x),
    "long double past float64": _far_longdouble,
    "an int past float64": lambda x: [10**400] + [0] * 5,
}


@pytest.mark.parametrize("how", REFUSE)
def test_both_apis_refuse_what_is_not_real_finite_numbers_naming_the_argument(how):
    for name, (_, names) in FAST_API.items():  # every argument of every function, on both sides
        for arg in names:
            bad = REFUSE[how](np.array(STATES[arg], dtype=float))
            for api in (NUMPY_API, FAST_API):
                with pytest.raises(st.ValidationError) as err:
                    _call(api, name, **{arg: bad})
                assert err.value.field == arg, (name, api is FAST_API, str(err.value))
                assert "\n" not in str(err.value)


def test_the_messages_say_what_was_wrong():
    with pytest.raises(st.ValidationError, match="masked entries are refused"):
        fast.mass_matrix(P, _masked(Q))
    with pytest.raises(st.ValidationError, match="within float64's range"):
        fast.mass_matrix(P, _far_longdouble(Q))
    with pytest.raises(st.ValidationError, match="within float64's range"):
        st.mass_matrix(P, _far_longdouble(Q))
    with pytest.raises(st.ValidationError, match="got shape"):
        fast.bias_forces(P, np.zeros((2, 6)), np.zeros((3, 6)))
    with pytest.raises(st.ValidationError) as err:
        fast.forward_dynamics(P, np.zeros((2, 6)), np.zeros((2, 6)), np.zeros((3, 6)))
    assert err.value.field == "tau"


def test_the_checked_inputs_still_answer_as_before():
    # the new checks refuse nothing in the working range: the reference values at ordinary states
    np.testing.assert_allclose(fast.mass_matrix(P, Q), st.mass_matrix(P, Q), rtol=1e-12)
    qddot = st.forward_dynamics(P, Q, QDOT, TAU)
    tau = st.inverse_dynamics(P, Q, QDOT, qddot).tau
    np.testing.assert_allclose(tau, TAU, rtol=1e-9)
    assert np.isfinite(st.inverse_dynamics(P, Q, QDOT, QDDOT).tau).all()


# -- `stewart platform new` with degenerate geometry -----------------------------------------------------

SUB = "5e-324"  # the smallest sub-normal float
# options, the field the one error line names (and a text it holds)
DEGENERATE_REFUSED = [
    (["--base-radius", "0"], "base_radius", "a number > 0"),
    (["--top-radius", "0"], "top_radius", "a number > 0"),
    (["--base-radius", SUB], "base_radius", "sub-normal"),
    (["--top-radius", SUB], "top_radius", "sub-normal"),  # was blamed on top.mass (the plate's radius)
    (["--base-radius", "1e-300"], "base_radius", "distinct points"),  # was blamed on base_points
    (["--top-radius", "1e-12"], "top_radius", "distinct points"),
    (["--base-radius", "-1"], "base_radius", "a number > 0"),
    (["--base-half-angle", "30", "--top-half-angle", "30"], "top_half_angle_deg", "meet in pairs"),
    (["--base-half-angle", "30", "--top-half-angle", "29.9999999"], "top_half_angle_deg", "meet in pairs"),
    (["--base-half-angle", "30", "--top-half-angle", "29.99999"], "top_half_angle_deg", "a scenario starts only"),
    (
        ["--base-radius", "1", "--top-radius", "1", "--base-half-angle", "30", "--top-half-angle", "30"],
        "top_half_angle_deg",
        "meet in pairs",
    ),
    (["--base-half-angle", "60"], "base_half_angle_deg", "[0, 60)"),
    (["--home-height", "0"], "home_height", "a number > 0"),
    (["--home-height", SUB], "home_height", "sub-normal"),  # was blamed on the half angles
    (["--home-height", "1e-9"], "home_height", "nearly flat"),  # was blamed on the half angles
    (["--home-height", "1e-6"], "home_height", "a scenario starts only"),  # was written; no scenario could start
    (["--base-radius", "1e-6", "--top-radius", "1e-6", "--home-height", "1e-6"], "home_height", "a scenario starts"),
    (["--home-height", "-2"], "home_height", "a number > 0"),
    (["--density", SUB], "density", "sub-normal"),  # was blamed on top.mass
    (["--density", "0"], "density", "a number > 0"),
    (["--density", "1e-307"], "density", "mass of at least"),  # the bodies' masses underflow
    (["--plate-thickness", SUB], "plate_thickness", "sub-normal"),  # was written with a 5e-324 kg plate
    (["--tube-outer-radius", SUB, "--tube-inner-radius", "0"], "tube_outer_radius", "sub-normal"),
    (["--rod-radius", SUB], "rod_radius", "sub-normal"),
    (["--leg-fraction", SUB], "leg_fraction", "sub-normal"),
    (["--force-limit", SUB], "force_limit", "sub-normal"),  # was written and run
    (["--force-limit", "0"], "force_limit", "a number > 0"),
    (["--stroke", "3.5", "2.0"], "stroke", "0 < L_min < L_max"),
    (["--stroke", "3", "3"], "stroke", "0 < L_min < L_max"),
    (["--stroke", "-1", "4"], "stroke", "a number > 0"),
    (["--stroke", "0", "4"], "stroke", "a number > 0"),
    (["--stroke", SUB, "4"], "stroke", "sub-normal"),  # was written
    (["--stroke", "3.0", "3.0000001"], "stroke", "containing the home leg lengths"),
    (["--base-radius", "nan"], "base_radius", "a finite number"),
    (["--home-height", "inf"], "home_height", "a finite number"),
    (["--base-radius", "1e300"], "base_radius", "at most 1e+12"),
    (["--density", "1e300"], "density", "at most 1e+12"),
]


@pytest.mark.parametrize("options, field, reason", DEGENERATE_REFUSED, ids=[" ".join(o)[:40] for o, _, _ in DEGENERATE_REFUSED])
def test_platform_new_refuses_degenerate_geometry_naming_the_option(tmp_path, options, field, reason):
    from conftest import CachedCliRunner

    from stewart.cli import app

    result = CachedCliRunner().invoke(app, ["platform", "new", "--out", str(tmp_path / "plant.toml"), *options])
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert result.exit_code == 2 and len(lines) == 1, result.output
    assert lines[0].startswith(f"error: {field} = ") and reason in lines[0], lines[0]
    assert list(tmp_path.iterdir()) == []


# options a platform is written for, and then a 0.02 s run on it ends with a named status and its rows
DEGENERATE_ACCEPTED = [
    ["--base-half-angle", "0", "--top-half-angle", "0"],  # joints that meet in threes: a 3-3 platform
    ["--home-height", "1e-3"],  # nearly flat, cond_F(J) about 8e3 at home
    ["--force-limit", "1e-300"],
    ["--density", "1e-12"],  # bodies of micrograms: the run diverges, and says so
    ["--base-half-angle", "59.999", "--top-half-angle", "0"],
    ["--plate-thickness", "1e-300"],  # a plate of 2e-296 kg on legs of 144 kg
]


@pytest.mark.slow  # the first run of a process loads the compiled closed loop (seconds)
@pytest.mark.parametrize("options", DEGENERATE_ACCEPTED, ids=[" ".join(o) for o in DEGENERATE_ACCEPTED])
def test_a_degenerate_platform_that_is_written_can_start_a_short_run(tmp_path, options):
    import json

    from conftest import CachedCliRunner

    from stewart.cli import app

    runner = CachedCliRunner()
    result = runner.invoke(app, ["platform", "new", "--out", str(tmp_path / "plant.toml"), *options])
    assert result.exit_code == 0, result.output
    (tmp_path / "s.toml").write_text(
        'name = "built"\n[plant]\nfile = "plant.toml"\n[task]\nq0 = [0, 0, 0, 0, 0, 0]\n'
        'qd = [0, 0, 0, 0, 0, 0]\nduration = 0.02\ncontrol_period = 5e-4\n'
        '[[controller]]\nname = "PD"\ntype = "pd"\nKP = 1e6\nKD = 1e5\n'
    )
    result = runner.invoke(app, ["run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "res")])
    assert result.exit_code in (0, 1) and "Traceback" not in result.output, result.output
    run = json.loads((tmp_path / "res" / "summary.json").read_text())["runs"]["PD"]
    assert run["status"] in ("completed", "diverged")
    assert len((tmp_path / "res" / "PD.csv").read_text().splitlines()) > 1  # the rows so far are kept
