"""Hostile runs: references through ``stewart run``, plug-in controllers through ``stewart.simulate``,
the actuator's fields and the adaptive integrator's tolerances.

Every bad input is one ``error:`` line naming its field (exit 2, nothing written) or a
ValidationError naming it; every accepted extreme ends with a named status and keeps its rows;
never a traceback, a hang or a number silently reinterpreted. Runs are 0.02 s (40 periods).
"""

import copy
import dataclasses
import json

import numpy as np
import pytest
import tomli_w
from conftest import CachedCliRunner
from malformed import DEVICE, EIO, FIFO, HUGE, LOOP, SCENARIO, Case, make

import stewart as st
from stewart.cli import app
from stewart.errors import ValidationError
from stewart.simulation import scenario_from_dict
from stewart.simulation.scenario import MIN_ATOL
from stewart.trajectory.table import MAX_TABLE_BYTES

runner = CachedCliRunner()

#: Every status a run may end with (docs/control.md, "Statuses").
STATUSES = {"completed", "singular", "diverged", "stopped", "fk_failed", "stroke_limit", "controller_error"}
CONTROL_PERIOD = SCENARIO["task"]["control_period"]
NYQUIST = np.pi / CONTROL_PERIOD  # [rad/s]
DURATION = 0.02  # [s]: 40 periods


# -- helpers --------------------------------------------------------------------------------------


def _tracking(reference: dict) -> dict:
    """``paper`` (0.02 s, no impulse) following ``reference`` from q_d(0)."""
    data = copy.deepcopy(SCENARIO)
    del data["task"]["q0"], data["task"]["qd"], data["disturbance"]
    data["task"].update(duration=DURATION, reference=reference)
    return data


def _short() -> dict:
    data = copy.deepcopy(SCENARIO)
    del data["disturbance"]
    data["task"]["duration"] = DURATION
    return data


def _run(tmp_path, data: dict, *args: str):
    (tmp_path / "s.toml").write_text(tomli_w.dumps(data))
    return runner.invoke(app, ["run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "out"), *args])


def _refused(res, tmp_path, *expect: str) -> str:
    """Exit 2, one ``error:`` line holding each of ``expect``, nothing written."""
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert res.exit_code == 2, (res.output[-3000:], res.exception)
    assert len(lines) == 1 and lines[0].startswith("error:"), res.output[-3000:]
    for text in expect:
        assert text in lines[0], (text, lines[0])
    assert not (tmp_path / "out").exists()
    return lines[0]


def _ran(res, tmp_path) -> dict:
    """Every run of summary.json has a named status and its rows; exit 0 if all completed, else 1."""
    assert res.exit_code in (0, 1) and "Traceback" not in res.output, (res.output[-3000:], res.exception)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    for run in summary["runs"].values():
        assert run["status"] in STATUSES and run["rows"] >= 1, run
        if run["status"] == "completed":
            assert run["rows"] == round(DURATION / CONTROL_PERIOD) + 1
    assert res.exit_code == (0 if all(r["status"] == "completed" for r in summary["runs"].values()) else 1)
    return summary


def _sine(x_amplitude: float, every_omega: float, **keys) -> dict:
    """A sine on X (amplitude [m], omega [rad/s] on every axis); ``keys`` replace whole keys."""
    ref = {"type": "sine", "offset": [0.0] * 6, "amplitude": [x_amplitude] + [0.0] * 5, "omega": [every_omega] * 6}
    return {**ref, **keys}


HEADER = "t,X,Y,Z,beta,gamma,delta\n"


def _rows(*rows: tuple) -> str:
    """CSV rows (t, X, beta) with the other axes 0."""
    return HEADER + "".join(f"{t!r},{x!r},0,0,{b!r},0,0\n" for t, x, b in rows)


GOOD_TIMES = (0.0, 0.01, 0.02, 0.03)


def _table(times=GOOD_TIMES, x=None, beta=None) -> str:
    x = x or [0.0] * len(times)
    beta = beta or [0.0] * len(times)
    return _rows(*zip(times, x, beta))


# -- [task.reference] through `stewart run` -------------------------------------------------------

SINE_REFUSED = {
    "at Nyquist": (_sine(0.01, NYQUIST), ("task.reference.omega", "Nyquist", f"{NYQUIST:.6g}")),
    "above Nyquist": (_sine(0.01, 2 * NYQUIST), ("task.reference.omega", "Nyquist")),
    "negative at Nyquist": (_sine(0.01, -NYQUIST), ("task.reference.omega", "Nyquist")),
    "Nyquist on a second axis": (
        _sine(0.01, 1.0, amplitude=[0.01, 0.01, 0, 0, 0, 0], omega=[1.0, NYQUIST, 1.0, 1.0, 1.0, 1.0]),
        ("task.reference.omega",),
    ),
    "omega at the float's edge": (_sine(0.01, 1.7e308), ("task.reference.omega",)),
    "amplitude through a singularity": (_sine(1e6, 1.0), ("task.reference", "cond_F(J)")),
    "amplitude 1e150": (_sine(1e150, 1e10), ("task.reference",)),
    "ramp whose 1 / ramp**2 overflows": ({"type": "demo", "ramp": 1e-300}, ("task.reference.ramp",)),
    "ramp at the smallest float": ({"type": "demo", "ramp": 5e-324}, ("task.reference.ramp",)),
}


@pytest.mark.parametrize("case", list(SINE_REFUSED))
def test_a_reference_the_sampled_loop_cannot_follow_is_refused(tmp_path, case):
    reference, expect = SINE_REFUSED[case]
    _refused(_run(tmp_path, _tracking(reference)), tmp_path, *expect)


REFERENCE_ACCEPTED = {
    "just below Nyquist": _sine(1e-3, 0.99 * NYQUIST),
    "half Nyquist": _sine(0.05, 0.5 * NYQUIST),
    "sub-normal amplitude": _sine(5e-324, 1.0),
    "fast axes that do not move": _sine(0.01, 1.0, omega=[1.0] + [1e300] * 5),
    "ramp of 1e-150 s": {"type": "demo", "ramp": 1e-150},
    "ramp of 1e300 s": {"type": "demo", "ramp": 1e300},
    "ramp at the largest float": {"type": "demo", "ramp": 1.7976931348623157e308},
}


@pytest.mark.parametrize("case", list(REFERENCE_ACCEPTED))
def test_an_accepted_extreme_reference_ends_with_a_named_status_and_its_rows(tmp_path, case):
    _ran(_run(tmp_path, _tracking(REFERENCE_ACCEPTED[case])), tmp_path)


def test_a_sine_whose_q_d_double_dot_overflows_is_refused_when_built():
    with pytest.raises(ValidationError) as err:  # 1e-300 * 1e200 * 1e200 is finite, omega**2 is not
        st.trajectory.Sine(offset=[0.0] * 6, amplitude=[1e-300] + [0.0] * 5, omega=[1e200] * 6)
    assert err.value.field == "omega"
    still = st.trajectory.Sine(offset=[0.0] * 6, amplitude=[0.1] + [0.0] * 5, omega=[3.0] + [1e300] * 5)
    qd_ddot = still.evaluate(np.array([0.0, 0.1]))[2]
    np.testing.assert_allclose(qd_ddot[:, 0], -0.1 * 9.0 * np.sin(3.0 * np.array([0.0, 0.1])), rtol=1e-15, atol=0)
    np.testing.assert_array_equal(qd_ddot[:, 1:], 0.0)


def _table_case(kind: str, payload=None, name: str = "track.csv") -> Case:
    return Case("table", ((name, kind, payload),), ())


TABLE_REFUSED = {  # (the file, what the error line names)
    "unsorted": (_table((0.0, 0.02, 0.01, 0.03)), "strictly increasing"),
    "a duplicated time": (_table((0.0, 0.01, 0.01, 0.03)), "strictly increasing"),
    "three rows": (_table((0.0, 0.01, 0.03)), "at least 4 rows"),
    "a NaN pose": (_table(x=[0.0, float("nan"), 0.0, 0.0]), "X = nan"),
    "a NaN time": (_table((0.0, float("nan"), 0.02, 0.03)), "t = nan"),
    "an infinite pose": (_table(x=[0.0, float("inf"), 0.0, 0.0]), "X = inf"),
    "an empty cell": (HEADER + "0,0,0,0,0,0,0\n0.01,,0,0,0,0,0\n0.02,0,0,0,0,0,0\n0.03,0,0,0,0,0,0\n", "X = nan"),
    "text in a cell": (HEADER + "0,0,0,0,0,0,0\n0.01,abc,0,0,0,0,0\n0.02,0,0,0,0,0,0\n0.03,0,0,0,0,0,0\n", "abc"),
    "an empty file": ("", "Empty CSV"),
    "a header alone": (HEADER, "at least 4 rows"),
    "short of the run": (_table((0.0, 0.005, 0.01, 0.015)), "spanning the run"),
    "sub-normal spacing": (_table((0.0, 5e-324, 1e-323, 0.03)), "finite q_d' and q_d''"),
    "sub-normal spacing through a move": (_table((0.0, 5e-324, 1e-323, 0.03), x=[0.0, 0.01, 0.0, 0.0]), "finite q_d' and q_d''"),
    "rows 1e-300 s apart": (_table((0.0, 1e-300, 0.02, 0.03), x=[0.0, 0.01, 0.0, 0.0]), "finite q_d' and q_d''"),
    "a time at the float's edge": (_table((0.0, 0.01, 0.03, 1.7e308)), "finite q_d' and q_d''"),
    "a start at the float's edge": (_table((-1.7e308, 0.0, 0.01, 0.03)), "finite q_d' and q_d''"),
    "through beta = pi/2": (_table(beta=[0.0, np.pi / 2, 0.0, 0.0]), "Euler-angle singularity"),
    "across beta = pi/2": (_table(beta=[0.0, 3.0, 0.0, 0.0]), "Euler-angle singularity"),
    "through a singular pose": (_table(x=[0.0, 1e6, 0.0, 0.0]), "cond_F(J)"),
    "a pose past the model's range": (_table(x=[0.0, 1e300, 0.0, 0.0]), "stay within"),
}


@pytest.mark.parametrize("case", list(TABLE_REFUSED))
def test_a_bad_reference_table_is_one_error_line_naming_the_reference(tmp_path, case):
    text, expect = TABLE_REFUSED[case]
    (tmp_path / "track.csv").write_text(text)
    line = _refused(_run(tmp_path, _tracking({"type": "table", "file": "track.csv"})), tmp_path, "task.reference", expect)
    assert "Traceback" not in line


UNREADABLE_TABLES = {  # (kind, payload, name, what the line says)
    "binary": ("bytes", bytes(range(256)) * 4, "track.csv", "a CSV table"),
    "a FIFO": (FIFO, None, "track.csv", "a FIFO"),
    "a device": (DEVICE, "/dev/zero", "track.csv", "a character device"),
    "a read that fails": (EIO, None, "track.csv", "Input/output error"),
    "a folder": ("directory", None, "track.csv", "a folder"),
    "missing": ("missing", None, "track.csv", "no such file"),
    "a symlink loop": (LOOP, None, "track.csv", "symbolic links"),
    "over the size cap": (HUGE, MAX_TABLE_BYTES + 1, "track.csv", "at most 1024 MiB"),
    "not Parquet": ("bytes", b"PAR1" + bytes(64) + b"PAR1", "track.parquet", "a Parquet table"),
    "an unknown suffix": ("text", _table(), "track.txt", "ending in .csv or .parquet"),
}


@pytest.mark.parametrize("case", list(UNREADABLE_TABLES))
def test_an_unreadable_reference_table_is_one_error_line_naming_the_file_key(tmp_path, case):
    kind, payload, name, expect = UNREADABLE_TABLES[case]
    make(_table_case(kind, payload, name), tmp_path)
    data = _tracking({"type": "table", "file": name})
    _refused(_run(tmp_path, data), tmp_path, "task.reference.file", expect)


def test_a_good_table_runs(tmp_path):
    (tmp_path / "track.csv").write_text(_table(x=[0.0, 0.001, 0.002, 0.003]))
    _ran(_run(tmp_path, _tracking({"type": "table", "file": "track.csv"})), tmp_path)


# -- plug-in controllers through stewart.simulate ---------------------------------------------------


@pytest.fixture(scope="module")
def short():
    return scenario_from_dict(_short(), "s.toml")


HALF = 20  # the period at which a plug-in below turns bad (t = 0.01 s)


class Plugin:
    """Zero forces, then from period ``HALF`` on whatever ``out(q, qdot)`` gives (or raises)."""

    name = "plug"

    def __init__(self, out):
        self.out = out

    def reset(self, platform, q0, qd, control_period):
        self.control_period = control_period

    def step(self, t, q, qdot):
        if t < HALF * self.control_period - 1e-12:
            return np.zeros(6)
        return self.out(q, qdot)


def _raise(exc):
    def out(q, qdot):
        raise exc

    return out


BAD_OUTPUTS = {
    "strings": lambda q, qd: ["1"] * 6,
    "one string": lambda q, qd: "123456",
    "bytes": lambda q, qd: b"123456",
    "complex array": lambda q, qd: np.ones(6) * (1 + 1j),
    "complex list": lambda q, qd: [1 + 0j] * 6,
    "booleans": lambda q, qd: [True] * 6,
    "one boolean among numbers": lambda q, qd: [True, 0.0, 0.0, 0.0, 0.0, 0.0],
    "a boolean array": lambda q, qd: np.ones(6, dtype=bool),
    "a (2, 3) array": lambda q, qd: np.ones((2, 3)),
    "a (6, 1) array": lambda q, qd: np.ones((6, 1)),
    "five forces": lambda q, qd: np.ones(5),
    "seven forces": lambda q, qd: [1.0] * 7,
    "no forces": lambda q, qd: [],
    "None": lambda q, qd: None,
    "a scalar": lambda q, qd: 3.0,
    "objects": lambda q, qd: np.array([object()] * 6, dtype=object),
    "a dict": lambda q, qd: {"tau": np.zeros(6)},
    "a ragged list": lambda q, qd: [[1.0, 2.0], [3.0]],
    "a generator": lambda q, qd: (0.0 for _ in range(6)),
}


@pytest.mark.parametrize("case", list(BAD_OUTPUTS))
def test_a_plug_in_returning_what_is_not_six_forces_ends_the_run_keeping_its_rows(short, case):
    res = st.simulate(short, Plugin(BAD_OUTPUTS[case]))
    assert res.status == "controller_error" and res.rows == HALF + 1
    assert f"period {HALF}" in res.message and "t = 0.01 s" in res.message and "returned" in res.message
    assert np.all(np.isnan(res.tau[-1])) and np.all(np.isnan(res.tau_cmd[-1]))  # the stop row: no force
    np.testing.assert_array_equal(res.tau_cmd[:HALF], 0.0)  # the rows before it, as the law gave them
    assert np.all(np.isfinite(res.q))


@pytest.mark.parametrize(
    "exc",
    [
        ZeroDivisionError("float division by zero"),
        ValueError("bad\nsecond line"),
        KeyError("gain"),
        ValidationError("K", -1.0, "a gain > 0"),
    ],
)
def test_a_plug_in_that_raises_half_way_ends_as_controller_error_with_the_rows_so_far(short, exc):
    res = st.simulate(short, Plugin(_raise(exc)))
    assert res.status == "controller_error" and res.rows == HALF + 1
    assert f"period {HALF}" in res.message and type(exc).__name__ in res.message
    assert "\n" not in res.message  # the first line of the exception's text
    assert np.all(np.isnan(res.tau[-1])) and res.t[-1] == pytest.approx(HALF * CONTROL_PERIOD)


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_non_finite_forces_end_as_diverged_naming_the_period_and_the_values(short, value):
    res = st.simulate(short, Plugin(lambda q, qd: np.full(6, value)))
    assert res.status == "diverged" and res.rows == HALF + 1
    assert f"period {HALF}" in res.message and str(value) in res.message


ACCEPTED_OUTPUTS = {
    "a list": lambda q, qd: [1e3] * 6,
    "a tuple of ints": lambda q, qd: (1000,) * 6,
    "float32": lambda q, qd: np.full(6, 1e3, dtype=np.float32),
    "int64": lambda q, qd: np.full(6, 1000, dtype=np.int64),
    "numpy scalars": lambda q, qd: [np.float64(1e3)] * 6,
    "0-d arrays": lambda q, qd: [np.array(1e3)] * 6,
}


@pytest.mark.parametrize("case", list(ACCEPTED_OUTPUTS))
def test_six_real_numbers_in_any_container_are_the_same_forces(short, case):
    res = st.simulate(short, Plugin(ACCEPTED_OUTPUTS[case]))
    array = st.simulate(short, Plugin(lambda q, qd: np.full(6, 1e3)))
    assert res.status == array.status == "completed"
    np.testing.assert_array_equal(res.tau_cmd, array.tau_cmd)
    np.testing.assert_array_equal(res.q, array.q)


def test_forces_of_1e300_are_clipped_to_the_actuator_limit_which_is_the_model(short):
    res = st.simulate(short, Plugin(lambda q, qd: np.full(6, 1e300)))
    assert res.rows >= HALF + 1 and res.status in STATUSES
    np.testing.assert_array_equal(res.tau_cmd[HALF], 1e300)  # recorded as commanded ...
    np.testing.assert_array_equal(res.tau[HALF], short.force_limit)  # ... and delivered at the limit


class KeepsTheStart:
    """A plug-in that keeps the arrays reset gives it and moves its target as it goes."""

    name = "keeper"

    def reset(self, platform, q0, qd, control_period):
        self.q0, self.qd = q0, qd

    def step(self, t, q, qdot):
        self.qd += 0.01  # a plug-in's own bookkeeping, on the scenario's array
        return np.zeros(6)


def test_a_plug_in_cannot_rewrite_the_scenario_it_is_reset_with(short):
    qd, q0 = short.qd.copy(), short.q0.copy()
    res = st.simulate(short, KeepsTheStart())
    assert res.status == "controller_error" and res.rows == 1 and "read-only" in res.message
    np.testing.assert_array_equal(short.qd, qd)
    np.testing.assert_array_equal(short.q0, q0)

    class WritesAtReset(KeepsTheStart):
        def reset(self, platform, q0, qd, control_period):
            q0[:] = 0.0

    with pytest.raises(ValidationError, match="read-only") as err:  # before any row: nothing to keep
        st.simulate(short, WritesAtReset())
    assert err.value.field == "controller" and "ValueError" in err.value.allowed
    np.testing.assert_array_equal(short.q0, q0)
    again = st.simulate(short, "TCAC")
    np.testing.assert_array_equal(again.q[0], q0)


def test_a_plug_in_changing_the_measured_arrays_changes_nothing_else(short):
    def out(q, qdot):
        forces = np.full(6, 1e3)
        q[:], qdot[:] = 1e3, np.nan  # its own copies
        return forces

    mutating = st.simulate(short, Plugin(out))
    clean = st.simulate(short, Plugin(lambda q, qd: np.full(6, 1e3)))
    assert mutating.status == clean.status == "completed"
    np.testing.assert_array_equal(mutating.q, clean.q)
    np.testing.assert_array_equal(mutating.qdot, clean.qdot)


def test_a_plug_in_that_changes_its_returned_array_later_leaves_the_rows_alone(short):
    class Reuses:
        name = "reuse"

        def reset(self, platform, q0, qd, control_period):
            self.buffer = np.zeros(6)

        def step(self, t, q, qdot):
            self.buffer[:] = 1e3 * t  # the same array every period
            return self.buffer

    res = st.simulate(short, Reuses())
    np.testing.assert_allclose(res.tau_cmd[:, 0], 1e3 * res.t, rtol=0, atol=1e-12)


def test_a_plug_in_error_through_stewart_run_is_a_status_in_the_summary(tmp_path, monkeypatch):
    """A registered plug-in type whose step raises: exit 0, the run's status and message in summary.json."""
    from sliding_mode_plugin import SlidingMode

    monkeypatch.setattr(SlidingMode, "step", lambda self, t, q, qdot: 1 / 0 if t > 0.0052 else np.zeros(6))
    data = _short()
    data["controller"] = [{"name": "SMC", "type": "smc"}]
    summary = _ran(_run(tmp_path, data), tmp_path)
    run = summary["runs"]["SMC"]
    assert run["status"] == "controller_error" and run["rows"] == 12 and "ZeroDivisionError" in run["message"]


def test_a_plug_in_whose_reset_raises_is_one_error_line_through_stewart_run(tmp_path, monkeypatch):
    from sliding_mode_plugin import SlidingMode

    def reset(self, platform, q0, qd, control_period, reference=None):
        raise RuntimeError("no gains\nsecond line")

    monkeypatch.setattr(SlidingMode, "reset", reset)
    data = _short()
    data["controller"] = [{"name": "SMC", "type": "smc"}]
    _refused(_run(tmp_path, data), tmp_path, "controller = 'SMC'", "RuntimeError: no gains")


def test_a_phi_hat_that_raises_ends_the_run_keeping_its_rows(short):
    class Estimating(Plugin):
        calls = 0

        @property
        def phi_hat(self):
            if self.calls > HALF:
                raise ArithmeticError("estimate lost")
            return np.ones(3)

        def step(self, t, q, qdot):
            self.calls += 1
            return np.zeros(6)

    res = st.simulate(short, Estimating(None))
    assert res.status == "controller_error" and "ArithmeticError: estimate lost" in res.message
    assert res.rows == HALF + 1 and np.all(res.phi_hat == 1.0)


# -- actuator fields and the adaptive integrator's tolerances ---------------------------------------

REPLACE_REFUSED = [
    ({"stroke_limits": (np.nan, np.nan)}, "actuator.stroke"),
    ({"stroke_limits": (5.0, 1.0)}, "actuator.stroke"),
    ({"stroke_limits": (2.0, 2.0)}, "actuator.stroke"),
    ({"stroke_limits": (-1.0, 5.0)}, "actuator.stroke"),
    ({"stroke_limits": (0.0, np.inf)}, "actuator.stroke"),
    ({"stroke_limits": (1.0,)}, "actuator.stroke"),
    ({"stroke_limits": "ab"}, "actuator.stroke"),
    ({"stroke_limits": (True, 3.0)}, "actuator.stroke"),
    ({"stroke_limits": (1.0, 2.0, 3.0)}, "actuator.stroke"),
    ({"stroke_limits": 3.0}, "actuator.stroke"),
    ({"actuator_bandwidth": 0.0}, "actuator.bandwidth"),
    ({"actuator_bandwidth": -1.0}, "actuator.bandwidth"),
    ({"actuator_bandwidth": np.nan}, "actuator.bandwidth"),
    ({"actuator_bandwidth": np.inf}, "actuator.bandwidth"),
    ({"actuator_bandwidth": 1e308}, "actuator.bandwidth"),
    ({"actuator_bandwidth": True}, "actuator.bandwidth"),
    ({"rate_limit": 0.0}, "actuator.rate_limit"),
    ({"rate_limit": -1.0}, "actuator.rate_limit"),
    ({"rate_limit": np.nan}, "actuator.rate_limit"),
    ({"rate_limit": 1e308}, "actuator.rate_limit"),
    ({"rate_limit": -np.inf}, "actuator.rate_limit"),
    ({"atol": 1e-30}, "simulation.atol"),
    ({"atol": 1e-23}, "simulation.atol"),
    ({"atol": 1e-16}, "simulation.atol"),
    ({"atol": 0.0}, "simulation.atol"),
    ({"atol": np.nan}, "simulation.atol"),
    ({"atol": 1.0}, "simulation.atol"),
    ({"rtol": 1e-300}, "simulation.rtol"),
    (
        {"reference": st.trajectory.Sine(offset=[0.0] * 6, amplitude=[0.01] + [0.0] * 5, omega=[NYQUIST] * 6)},
        "task.reference.omega",
    ),
    ({"reference": st.trajectory.Demo(), "control_period": 1.25, "duration": 2.5, "max_rows": None}, "task.control_period"),
]


@pytest.mark.parametrize("change,key", REPLACE_REFUSED, ids=[f"{k}-{i}" for i, (_, k) in enumerate(REPLACE_REFUSED)])
def test_replace_cannot_build_actuators_or_tolerances_no_file_could_hold(short, change, key):
    with pytest.raises(ValidationError) as err:
        dataclasses.replace(short, **change)
    assert err.value.field == key and err.value.source == "s.toml"


ACTUATOR_EXTREMES = [
    {"actuator_bandwidth": 1e12},
    {"actuator_bandwidth": 1e-300},
    {"rate_limit": 1e12},
    {"rate_limit": 1e-300},
    {"actuator_bandwidth": 1e12, "rate_limit": 1e-300},
    {"actuator_bandwidth": 1e-300, "rate_limit": 1e12},
    {"stroke_limits": (0.0, 1e12)},
    {"stroke_limits": (0, 100)},
    {"rate_limit": np.inf},
]


@pytest.mark.parametrize("change", ACTUATOR_EXTREMES, ids=[str(c) for c in ACTUATOR_EXTREMES])
def test_accepted_extreme_actuators_end_with_a_named_status_and_finite_rows(short, change):
    for controller in ("TCAC", Plugin(lambda q, qd: np.full(6, 1e4))):
        res = st.simulate(dataclasses.replace(short, **change), controller)
        assert res.status in STATUSES and res.rows >= 1
        assert np.all(np.isfinite(res.q)) and np.all(np.isfinite(res.tau[:-1]))


def test_a_stroke_just_around_the_start_stops_the_run_at_the_end_stop(short):
    from stewart.kinematics import leg_lengths

    L0 = leg_lengths(short.plant, short.q0)
    sc = dataclasses.replace(short, stroke_limits=(float(L0.min()) - 1e-6, float(L0.max()) + 1e-6))
    res = st.simulate(sc, Plugin(lambda q, qd: np.zeros(6)))  # it falls from the first period
    assert res.status == "stroke_limit" and 2 <= res.rows <= HALF + 2 and "reached the stroke" in res.message


@pytest.mark.parametrize(
    "setting,key",
    [
        # (the file's actuator bounds through --set are tests/test_input_hardening.py's)
        ("simulation.atol=1e-30", "simulation.atol"),
        ("simulation.atol=1e-23", "simulation.atol"),
        ("simulation.atol=1e-16", "simulation.atol"),
    ],
)
def test_a_bad_tolerance_or_actuator_through_set_is_one_error_line(tmp_path, setting, key):
    _refused(_run(tmp_path, _short(), "--integrator", "dop853", "--set", setting), tmp_path, key)


def test_the_atol_refusal_gives_the_value_and_the_range(tmp_path):
    line = _refused(_run(tmp_path, _short(), "--set", "simulation.atol=1e-30"), tmp_path, "simulation.atol")
    assert "= 1e-30:" in line and "[1e-15, 1)" in line


def test_dop853_honours_the_smallest_atol_it_accepts():
    """A pure heave keeps X, Y and the angles at rounding noise: there the error test is atol alone,
    and below the floor DOP853's step shrinks with atol (at 1e-20 some 40 times the default's steps,
    at 1e-30 a period never ends). At the floor it costs a few per cent more than the default."""
    data = _short()
    data["task"].update(q0=[0, 0, 0.1, 0, 0, 0], qd=[0, 0, 0.2, 0, 0, 0])
    data["simulation"] = {"integrator": "dop853"}
    default = scenario_from_dict(data)
    floor = dataclasses.replace(default, atol=MIN_ATOL, rtol=1e-13)
    runs = [st.simulate(sc, "TCAC") for sc in (default, floor)]
    assert [r.status for r in runs] == ["completed"] * 2
    cost = [r.meta["dop853_rhs_evaluations"] for r in runs]
    assert cost[1] <= 1.5 * cost[0], cost
    np.testing.assert_allclose(runs[1].q, runs[0].q, rtol=0, atol=1e-9)  # the two agree


def test_a_file_may_hold_the_floor_and_the_default():
    data = _short()
    data["simulation"] = {"integrator": "dop853", "atol": MIN_ATOL}
    assert scenario_from_dict(copy.deepcopy(data)).atol == MIN_ATOL
    data["simulation"]["atol"] = MIN_ATOL / 2
    with pytest.raises(ValidationError) as err:
        scenario_from_dict(data, "s.toml")
    assert err.value.field == "simulation.atol"
