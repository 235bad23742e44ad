"""`stewart export`: the exported C library is the simulator's controller.

Each case exports a scenario's controller, builds it with the system compiler (and, where Debian's cross
compilers and qemu-user are installed, for arm64 and armhf), feeds its replay program the measurements the
simulator's controller saw (noise and all) and compares every sample's law force, clipped force, estimate
and cond_F(J) with the simulator's run.
"""

from __future__ import annotations

import copy
import shutil
import subprocess
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from stewart.deploy import EXPORT_FILES, export_controller, measurements
from stewart.simulation import scenario_from_dict, simulate

SHIPPED = Path(__file__).parents[1] / "src" / "stewart" / "scenarios"
#: (compiler prefix, qemu runner) of the cross builds
CROSS = {"arm64": ("aarch64-linux-gnu-", "qemu-aarch64"), "armhf": ("arm-linux-gnueabihf-", "qemu-arm")}


def _scenario(name: str, duration: float | None = None, sensor: dict | None = None):
    data = tomllib.loads((SHIPPED / f"{name}.toml").read_text())
    data = copy.deepcopy(data)
    if duration is not None:
        data["task"]["duration"] = duration
        data["disturbance"] = [d for d in data.get("disturbance", []) if d["start"] < duration]
        if data["task"].get("transient", 0.0) >= duration:
            data["task"]["transient"] = 0.0
    if sensor is not None:
        data["sensor"] = sensor
    return scenario_from_dict(data, source=f"{name}.toml", base_dir=SHIPPED)


#: the recorded runs: a set point (TCAC, AC), a tracking run with feedforward, the leg PID, a noisy run, and one
#: that senses leg lengths (forward kinematics in the controller)
CASES = {
    "paper-TCAC": (lambda: _scenario("paper", 2.5), "TCAC"),
    "paper-AC": (lambda: _scenario("paper", 2.5), "AC"),
    "demo-TCAC-ff": (lambda: _scenario("demo", 2.5), "TCAC-ff"),
    "demo-PID": (lambda: _scenario("demo", 2.5), "PID"),
    "paper-AC-noisy": (lambda: _scenario("paper", 2.5, {"noise_q": [2e-4] * 3 + [1e-3] * 3,
                                                        "noise_qdot": [1e-3] * 3 + [5e-3] * 3, "seed": 7,
                                                        "bias_q": [1e-4, 0, 0, 0, 0, 2e-4]}), "AC"),
    "paper-TCAC-legs": (lambda: _scenario("paper", 2.5, {"measure": "legs", "noise_q": [1e-5] * 6,
                                                         "noise_qdot": [1e-4] * 6, "seed": 3}), "TCAC"),
}


def _build(folder: Path, prefix: str = "", static: bool = False) -> Path:
    args = ["make", "-s", "-C", str(folder)]
    if prefix:
        args += [f"CC={prefix}gcc", f"AR={prefix}ar"]
    if static:
        args.append("LDFLAGS=-static")
    subprocess.run(args, check=True, capture_output=True, timeout=300)
    return folder / "stewart_replay"


def _replay(command: list[str], inputs: np.ndarray) -> np.ndarray:
    run = subprocess.run(command, input=np.ascontiguousarray(inputs, dtype="<f8").tobytes(), capture_output=True,
                         check=True, timeout=300)
    return np.frombuffer(run.stdout, dtype="<f8").reshape(-1, 24)


@pytest.fixture(scope="module", params=sorted(CASES))
def exported(request, tmp_path_factory):
    make, name = CASES[request.param]
    sc = make()
    result = simulate(sc, name)
    assert result.status == "completed"
    folder = tmp_path_factory.mktemp(request.param)
    info = export_controller(sc, name, folder)
    return sc, result, folder, info


def _assert_is_the_run(out: np.ndarray, result, n_state: int) -> None:
    rows = len(result.t)
    assert out.shape == (rows, 24)
    np.testing.assert_array_equal(out[:, 22], 0.0)  # every step ok
    for got, want in ((out[:, :3], result.phi_hat), (out[:, 9:15], result.tau_cmd), (out[:, 15:21], result.tau),
                      (out[:, 21], result.cond_J)):
        scale = np.max(np.abs(want))
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * scale)
    assert np.all(out[:, n_state:9] == 0.0)


def test_the_exported_library_replays_the_simulators_controller(exported):
    sc, result, folder, info = exported
    assert sorted(p.name for p in folder.iterdir()) == sorted(EXPORT_FILES)
    binary = _build(folder)
    out = _replay([str(binary)], measurements(sc, result))
    _assert_is_the_run(out, result, 9 if info.kind == "PID" else 3)
    # on the machine that runs the simulator, the same C with the same flags: the same bits
    np.testing.assert_array_equal(out[:, 9:15], result.tau_cmd)


#: the cases also built for arm: the bounded law with leg sensing's forward kinematics, and the PID (the others take
#: the same C on arm as these: a table's feedforward rows are computed before the run)
CROSS_CASES = ("demo-PID", "paper-TCAC-legs")


@pytest.mark.slow  # four cross builds and qemu runs: about 7 s
@pytest.mark.parametrize("case", CROSS_CASES)
@pytest.mark.parametrize("arch", sorted(CROSS))
def test_cross_built_for_arm_under_qemu_the_numbers_are_the_same(case, arch, tmp_path):
    prefix, qemu = CROSS[arch]
    if not (shutil.which(prefix + "gcc") and shutil.which(qemu)):
        pytest.skip(f"{prefix}gcc or {qemu} not installed (.ci/run installs Debian's)")
    make, name = CASES[case]
    sc = make()
    result = simulate(sc, name)
    folder = tmp_path / "export"
    folder.mkdir()
    info = export_controller(sc, name, folder)
    binary = _build(folder, prefix, static=True)
    assert int.from_bytes(binary.read_bytes()[18:20], "little") == {"arm64": 183, "armhf": 40}[arch]  # ELF e_machine
    out = _replay([qemu, str(binary)], measurements(sc, result))
    _assert_is_the_run(out, result, 9 if info.kind == "PID" else 3)


def test_leg_sensing_measurements_are_the_legs_of_the_true_state_plus_the_noise():
    from stewart.kinematics import jacobian, leg_lengths

    sc = CASES["paper-TCAC-legs"][0]()
    result = simulate(sc, "TCAC")
    m = measurements(sc, result)
    noise, _, legs = sc.sensor.for_loop(sc.n_steps + 2, sc.control_period)
    assert legs
    for k in (0, 100, len(result.t) - 1):  # the NumPy kinematics: an independent truth to rounding
        np.testing.assert_allclose(m[k, :6], leg_lengths(sc.model, result.q[k]) + noise[k, :6], rtol=1e-14)
        np.testing.assert_allclose(m[k, 6:], jacobian(sc.model, result.q[k]) @ result.qdot[k] + noise[k, 6:],
                                   rtol=1e-9, atol=1e-13)


def test_a_noisy_runs_measurements_are_the_true_state_plus_the_sensors_noise():
    sc = CASES["paper-AC-noisy"][0]()
    result = simulate(sc, "AC")
    m = measurements(sc, result)
    noise, src, _ = sc.sensor.for_loop(sc.n_steps + 2, sc.control_period)
    assert np.any(noise[: len(result.t)] != 0.0)
    np.testing.assert_array_equal(m[:, :6], result.q + noise[: len(result.t), :6])
    clean = measurements(CASES["paper-AC"][0](), simulate(CASES["paper-AC"][0](), "AC"))
    assert not np.array_equal(clean, m)


def test_past_the_run_the_on_board_reference_holds_as_a_table_of_rows_does(tmp_path):
    """The demo's motion evaluated on board, and the same run's reference as one row per sample (the form any other
    reference is exported in): a controller that runs on past the end holds the last sample in both, the same
    numbers as a table with that row written out twice more."""
    from stewart._jit.packed_model import pack
    from stewart.deploy import config_source
    from stewart.simulation.simulator import prepare_controller

    sc = _scenario("demo", 0.05)
    result = simulate(sc, "TCAC-ff")
    (tmp_path / "held").mkdir()
    info = export_controller(sc, "TCAC-ff", tmp_path / "held")
    assert info.reference == "the MathWorks demo's motion, evaluated on board" and info.reference_rows == 1
    m = measurements(sc, result)
    m = np.vstack([m, m[-1:] + 1e-4, m[-1:] + 2e-4])
    held = _replay([str(_build(tmp_path / "held"))], m)
    np.testing.assert_array_equal(held[: len(result.t), 9:15], result.tau_cmd)
    shutil.copytree(tmp_path / "held", tmp_path / "long", ignore=shutil.ignore_patterns("*.o", "*.a", "stewart_replay"))
    p = prepare_controller(sc, "TCAC-ff", sc.n_steps + 1)
    ref = np.concatenate([p.REF, p.REF[-1:], p.REF[-1:]])
    (tmp_path / "long" / "stewart_config.c").write_text(config_source(
        "long", *p.kernel, pack(sc.model), sc.control_period, sc.actuators.force_limit, sc.singular_cond, ref))
    long = _replay([str(_build(tmp_path / "long"))], m)
    assert held.shape == long.shape == (len(m), 24)
    np.testing.assert_array_equal(held, long)


def test_a_singular_pose_or_a_non_finite_measurement_latches_a_stop(tmp_path):
    sc = _scenario("paper", 0.01)
    export_controller(sc, "TCAC", tmp_path)
    binary = _build(tmp_path)
    good = np.zeros((1, 12))
    singular = good.copy()
    singular[0, 3] = np.pi / 2  # roll at 90 degrees: E, and with it J, is singular
    not_finite = good.copy()
    not_finite[0, 7] = np.inf
    for bad, status in ((singular, 1.0), (not_finite, 2.0)):
        out = _replay([str(binary)], np.vstack([good, bad, good]))
        assert out[:, 22].tolist() == [0.0, status]  # latched, and the replay stops at the stop
        assert np.all(np.isfinite(out[0, 15:21])) and np.all(np.isnan(out[1, 15:21]))


def test_stewart_export_writes_a_folder_it_can_build(tmp_path):
    from typer.testing import CliRunner

    from stewart.cli import app

    out = tmp_path / "tcac"
    res = CliRunner().invoke(app, ["export", "paper", "--controller", "TCAC", "--out", str(out),
                                   "--set", "controller.TCAC.LP1=[3e3, 3e3, 3e3, 30, 30, 30]"])
    assert res.exit_code == 0, res.output
    assert "bounded law, a set point" in res.output and f"make -C {out}" in res.output
    assert set(EXPORT_FILES) <= {p.name for p in out.iterdir()}
    assert "3000.0, 3000.0, 3000.0, 30.0, 30.0, 30.0," in (out / "stewart_config.c").read_text()  # --set reached the C
    _build(out)
    # built, the folder holds the user's build products: a second export refuses it rather than replace them
    res = CliRunner().invoke(app, ["export", "paper", "--controller", "TCAC", "--out", str(out)])
    assert res.exit_code == 2 and (out / "stewart_replay").is_file()


@pytest.mark.parametrize("case", ["unknown", "python-law"])
def test_what_cannot_be_exported_is_refused_by_name_and_nothing_is_written(tmp_path, case):
    import sliding_mode_plugin  # noqa: F401 (registers the type "smc")
    from typer.testing import CliRunner

    from stewart.cli import app

    data = tomllib.loads((SHIPPED / "paper.toml").read_text())
    data["controller"].append({"name": "SMC", "type": "smc"})
    scenario = tmp_path / "s.toml"
    scenario.write_text(tomli_w.dumps(data))
    name = {"unknown": "NOPE", "python-law": "SMC"}[case]
    out = tmp_path / "out"
    res = CliRunner().invoke(app, ["export", str(scenario), "--controller", name, "--out", str(out)])
    assert res.exit_code == 2, res.output
    expect = {"unknown": "one of ['TCAC', 'AC', 'SMC']", "python-law": "a controller with a compiled law"}[case]
    assert expect in " ".join(res.output.split()), res.output
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]


@pytest.mark.slow  # real time: 200 periods of the control rate
def test_the_fixed_rate_loop_of_the_docs_compiles_and_keeps_its_period(tmp_path):
    """docs/deploy.md's loop, built against an export with stub I/O: it runs its periods at the control
    rate (absolute deadlines: never faster) and hands on the controller's forces."""
    import re
    import time

    page = (Path(__file__).parents[1] / "docs" / "deploy.md").read_text()
    loop = next(m[1] for m in re.finditer(r"```c\n(.*?)```", page, re.S) if "run_loop" in m[1])
    sc = _scenario("paper", 0.5)
    export_controller(sc, "TCAC", tmp_path)
    (tmp_path / "loop.c").write_text(loop)
    (tmp_path / "main.c").write_text(r'''
#include <stdio.h>
#include <stdlib.h>
int run_loop(long periods);
static long writes;
static double last[6];
void read_sensors(double q[6], double qdot[6]) { for (int i = 0; i < 6; i++) { q[i] = 0.0; qdot[i] = 0.0; } }
void write_forces(const double force[6]) { writes++; for (int i = 0; i < 6; i++) last[i] = force[i]; }
int main(int argc, char **argv)
{
    const int status = run_loop(atol(argv[1]));
    printf("%d %ld %.17g %.17g\n", status, writes, last[0], last[5]);
    return 0;
}
''')
    subprocess.run(["make", "-s", "-C", str(tmp_path), "libstewart_controller.a"], check=True, capture_output=True)
    subprocess.run(["cc", "-std=c99", "-O2", "-Wall", "-Werror", "-I", str(tmp_path), "-o", str(tmp_path / "loop"),
                    str(tmp_path / "main.c"), str(tmp_path / "loop.c"), str(tmp_path / "libstewart_controller.a"), "-lm"],
                   check=True, capture_output=True)
    periods = 200
    t0 = time.monotonic()
    out = subprocess.run([str(tmp_path / "loop"), str(periods)], check=True, capture_output=True, text=True).stdout.split()
    took = time.monotonic() - t0
    assert out[:2] == ["0", str(periods)]
    assert took >= (periods - 1) * sc.control_period  # the deadlines held it to the rate
    assert float(out[2]) != 0.0 and abs(float(out[2])) <= sc.actuators.force_limit


@pytest.mark.parametrize("name", ["TCAC-ff", "PID", "AC"])
def test_rows_built_on_board_from_the_reference_give_the_simulators_run(name, tmp_path):
    """``step_motion`` takes q_d, q_d', q_d'' and builds the row the law reads (the feedforward through the mass
    matrix and the bias forces, the legs' reference) on board: the simulator's run, with no table."""
    from stewart.simulation.simulator import reference_samples

    sc = _scenario("demo", 0.5)
    result = simulate(sc, name)
    export_controller(sc, name, tmp_path)
    qd, qd_dot, qd_ddot = reference_samples(sc, len(result.t))
    inputs = np.hstack([qd, qd_dot, qd_ddot, measurements(sc, result)])
    out = _replay([str(_build(tmp_path)), "--motion"], inputs)
    _assert_is_the_run(out, result, 9 if name == "PID" else 3)
    np.testing.assert_array_equal(out[:, 9:15], result.tau_cmd)


def test_on_board_rows_are_refused_for_the_pid_with_filtered_rates(tmp_path):
    sc = _scenario("demo", 0.05)
    export_controller(sc, "PID-filtered", tmp_path)
    assert "0, /* motion */" in (tmp_path / "stewart_config.c").read_text()
    out = _replay([str(_build(tmp_path)), "--motion"], np.zeros((2, 30)))
    assert out.shape == (1, 24) and out[0, 22] == 3.0  # STEWART_BAD_CONFIG: its rate filter needs the history


@pytest.mark.parametrize("name", ["AC", "TCAC"])
def test_a_sine_reference_is_evaluated_on_board_with_no_table(name, tmp_path):
    """The shipped `simulator` tracks a sine with the feedforward: its export carries the sine's parameters, not one
    row per period, and evaluates q_d, q_d', q_d'', the feedforward and the legs' reference on board, with the C the
    simulator itself evaluates them with: the run, bit for bit."""
    from stewart.report.overrides import load_with_overrides

    sets = ("task.duration=2.0",)
    sc = load_with_overrides(SHIPPED / "simulator.toml", sets)
    result = simulate(sc, name)
    info = export_controller(sc, name, tmp_path)
    assert info.reference == "a sine, evaluated on board" and info.reference_rows == 1
    text = (tmp_path / "stewart_config.c").read_text()
    assert "STEWART_REFERENCE_SINE" in text and len(text) < 10_000  # against about 1.2 MB of rows for 2 s at 1 kHz
    m = measurements(sc, result)
    out = _replay([str(_build(tmp_path))], np.vstack([m, m[-1:]]))
    np.testing.assert_array_equal(out[: len(m), 9:15], result.tau_cmd)
    np.testing.assert_array_equal(out[: len(m), :3], result.phi_hat)
    assert out.shape[0] == len(m) + 1 and out[-1, 22] == 0.0  # past the run's end it holds the last sample, and runs


@pytest.mark.parametrize(("name", "tool_point"), [("TCAC-ff", None), ("AC", [0.05, -0.1, 0.4])])
def test_the_demo_motion_and_a_tool_points_are_evaluated_on_board(name, tool_point, tmp_path):
    """The MathWorks demo's motion (its Euler conversion and smooth start), and the same motion given for a tool
    point: the export carries the motion's ten parameters (and the point), not one row per period, and the C the
    simulator itself evaluates them with gives the run, bit for bit."""
    data = tomllib.loads((SHIPPED / "demo.toml").read_text())
    data["task"].update(duration=1.5, transient=0.5)
    if tool_point is not None:
        data["task"]["tool_point"] = tool_point
    sc = scenario_from_dict(data, source="demo.toml", base_dir=SHIPPED)
    result = simulate(sc, name)
    assert result.status == "completed"
    info = export_controller(sc, name, tmp_path)
    point = "" if tool_point is None else f" of the tool point {tool_point} m"
    assert info.reference == f"the MathWorks demo's motion{point}, evaluated on board" and info.reference_rows == 1
    text = (tmp_path / "stewart_config.c").read_text()
    assert "STEWART_REFERENCE_DEMO" in text and len(text) < 10_000
    assert ("tool_point[3]" in text) == (tool_point is not None)
    m = measurements(sc, result)
    out = _replay([str(_build(tmp_path))], m)
    np.testing.assert_array_equal(out[:, 9:15], result.tau_cmd)
    np.testing.assert_array_equal(out[:, :3], result.phi_hat)
    np.testing.assert_array_equal(out[:, 21], result.cond_J)
    # the same controller with the reference as sampled rows (--sampled-reference): the same numbers
    (tmp_path / "rows").mkdir()
    rows = export_controller(sc, name, tmp_path / "rows", sampled_reference=True)
    assert rows.reference == f"{sc.n_steps + 1} reference rows" and "STEWART_REFERENCE_TABLE" in (
        tmp_path / "rows" / "stewart_config.c").read_text()
    np.testing.assert_array_equal(_replay([str(_build(tmp_path / "rows"))], m), out)


def test_a_table_reference_is_its_spline_evaluated_on_board(tmp_path):
    """`paper-planned` reads its move from a table (a row every 10 ms): its export carries the spline's breaks and
    coefficients, not one row per period, and evaluates q_d, q_d', q_d'' on board with the C the simulator's table
    itself is evaluated with: the run, bit for bit, and past the table's last row it holds."""
    sc = _scenario("paper-planned", 1.5)
    result = simulate(sc, "TCAC")
    info = export_controller(sc, "TCAC", tmp_path)
    assert info.reference == "a cubic spline through 701 table rows, evaluated on board" and info.reference_rows == 1
    text = (tmp_path / "stewart_config.c").read_text()
    assert "STEWART_REFERENCE_SPLINE" in text
    m = measurements(sc, result)
    out = _replay([str(_build(tmp_path))], np.vstack([m, m[-1:]]))
    np.testing.assert_array_equal(out[: len(m), 9:15], result.tau_cmd)
    np.testing.assert_array_equal(out[: len(m), :3], result.phi_hat)
    assert out.shape[0] == len(m) + 1 and out[-1, 22] == 0.0
