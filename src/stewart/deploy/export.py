"""``stewart export``: a scenario's controller as a self-contained C99 library.

What is written is the C core the simulator itself runs (``stewart/_c``: the law, the platform's inverse
kinematics and Jacobian, the gravity regressor, the estimate's update with its projection), the struct API
over it (``deploy/c``: init, step, reset, status, the clip to the force limit, the stops), a replay program,
a Makefile, and one generated file, ``stewart_config.c``: the platform, the law's gains and initial state,
the reference (a sine's parameters or a table's spline, evaluated on board; else sampled at every t_k, one row for
a set point), the force limit and the singularity stop, as
the simulator has them when a run starts (:func:`stewart.simulation.simulator.prepare_controller`).

The exported controller reads the pose and its rate as measured, or for a scenario that senses leg lengths the
lengths and rates, from which it finds the pose by the simulator's forward kinematics (the C core's). The
scenario's sensor noise, bias and staleness are the simulated sensor's, not the controller's, and its actuator
faults are the simulated actuators'.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ValidationError

__all__ = ["ExportResult", "OnBoardReference", "on_board_reference", "export_controller", "config_source", "measurements",
           "monitor_from_certificate", "EXPORT_FILES", "TEMPLATES"]

#: The struct API, the replay program and the Makefile, copied as they are.
TEMPLATES = ("stewart_controller.h", "stewart_controller.c", "stewart_replay.c", "Makefile")
_TEMPLATE_DIR = Path(__file__).resolve().parent / "c"
#: Every file an export writes.
EXPORT_FILES = ("stewart_law.c", "stewart_reference.c", "stewart_law.h", "stewart_layout.h", *TEMPLATES, "stewart_config.c")


@dataclass(frozen=True)
class ExportResult:
    """What :func:`export_controller` wrote: the folder, the files, the law's kind, the reference rows it carries and
    how the reference is given, in words ("a set point", "a sine, evaluated on board", "N reference rows")."""

    folder: Path
    files: tuple[str, ...]
    kind: str
    reference_rows: int
    reference: str


def _c_double(x: float) -> str:
    """A C literal for the float64 x that reads back as x exactly (the shortest repr round-trips)."""
    if np.isnan(x):
        return "NAN"
    if np.isinf(x):
        return "INFINITY" if x > 0 else "-INFINITY"
    return repr(float(x))


def _array(name: str, values: np.ndarray, per_line: int = 6) -> str:
    flat = [_c_double(v) for v in np.ravel(values)]
    lines = [", ".join(flat[i:i + per_line]) for i in range(0, len(flat), per_line)]
    return f"static const double {name}[{len(flat)}] = {{\n    " + ",\n    ".join(lines) + "\n};\n"


@dataclass(frozen=True)
class OnBoardReference:
    """A reference an exported controller evaluates on board from its definition.

    Attributes
    ----------
    kind : {"sine", "spline", "demo"}
        ``STEWART_REFERENCE_<KIND>`` of ``stewart_controller.h``.
    params : ndarray
        The C core's parameters: a sine's (30,), a spline's coefficients (4, intervals, 6), the demo's (10,).
    breaks : ndarray or None
        A spline's breaks (intervals + 1,) [s].
    point : ndarray or None
        A tool point (3,) [m]: the reference is the motion of that point, turned on board into the top's.
    words : str
        What it is, for the user.
    """

    kind: str
    params: np.ndarray
    breaks: np.ndarray | None = None
    point: np.ndarray | None = None
    words: str = ""


def on_board_reference(reference) -> OnBoardReference | None:
    """The on-board form of ``reference``: a sine, a table's spline or the MathWorks demo's motion, each also as a
    tool point's; None for any other (its rows are then sampled for the run)."""
    from ..trajectory.demo import Demo
    from ..trajectory.sine import Sine
    from ..trajectory.table import Table
    from ..trajectory.tool import ToolPoint

    point = None
    if type(reference) is ToolPoint:
        point, reference = reference.point, reference.inner
    if type(reference) is Sine:
        kind, params, breaks, words = "sine", reference.c_params, None, "a sine"
    elif type(reference) is Table:
        breaks, params = reference.c_params
        kind, words = "spline", f"a cubic spline through {len(breaks)} table rows"
    elif type(reference) is Demo:
        kind, params, breaks, words = "demo", reference.c_params, None, "the MathWorks demo's motion"
    else:
        return None
    if point is not None:
        words += f" of the tool point {np.asarray(point).tolist()} m"
    return OnBoardReference(kind, params, breaks, point, words)


def _named(array: str, present: bool) -> str:
    """A pointer field of ``stewart_config``: the array's name, or NULL."""
    return array if present else "NULL"


def config_source(name: str, kind: int, params: np.ndarray, state0: np.ndarray, model: np.ndarray, control_period: float,
                  force_limit: float, singular_cond: float, ref: np.ndarray, monitor: np.ndarray | None = None,
                  monitor_action: str = "report", sense_legs: bool = False, q0=None, feedforward: bool = False,
                  motion: bool = True, n_steps: int = 0, on_board: OnBoardReference | None = None) -> str:
    """``stewart_config.c``: ``stewart_exported_config`` with its arrays.

    Parameters
    ----------
    ref : ndarray, shape (rows, 5, 6)
        The reference rows (:data:`stewart._jit.layouts.REF_ROWS`), one per sample.
    monitor : ndarray, shape (20,), optional
        The certificate's invariants (:func:`monitor_from_certificate`); None: no monitor.
    monitor_action : {"report", "hold"}
    sense_legs : bool
        The scenario measures leg lengths and rates (``stewart_controller_step_legs``).
    q0 : array_like, shape (6,), optional
        The pose at t = 0 [m, rad], where forward kinematics starts (default home).
    feedforward : bool
        The law adds the feedforward wrench (``stewart_controller_step_motion`` computes it on board).
    motion : bool
        ``stewart_controller_step_motion`` builds the rows the law reads (False: the leg PID with filtered rates).
    n_steps : int
        The run's last sample, where a reference evaluated on board holds.
    on_board : OnBoardReference, optional
        The reference evaluated on board (:func:`on_board_reference`) instead of ``ref``'s rows.
    """
    from .._jit.layouts import KINDS

    ref = np.asarray(ref, dtype=float).reshape(len(ref), -1)
    text = (f"/* stewart_config.c: written by `stewart export` for {name}; do not edit (export again). */\n"
            "#include <math.h>\n#include <stddef.h>\n\n#include \"stewart_controller.h\"\n\n")
    text += _array("params", params) + _array("state0", state0) + _array("model", model, per_line=3)
    text += _array("ref", ref)
    if monitor is not None:
        text += ("/* the certificate's invariants: tube radius (6), speed bound (6), force bound (6), t_start, t_stop */\n"
                 + _array("monitor", np.asarray(monitor, dtype=float)))
    action = {"report": "STEWART_MONITOR_REPORT", "hold": "STEWART_MONITOR_HOLD"}[monitor_action]
    text += _array("q0", np.zeros(6) if q0 is None else np.asarray(q0, dtype=float))
    if on_board is not None:
        text += f"/* the reference evaluated on board: {on_board.words} */\n" + _array("reference_params", on_board.params)
        if on_board.breaks is not None:
            text += "/* the spline's breaks [s] */\n" + _array("breaks", on_board.breaks)
        if on_board.point is not None:
            text += "/* the tool point in the top frame [m]: the reference is its motion */\n" + _array("tool_point",
                                                                                                     on_board.point)
    kind_name = "TABLE" if on_board is None else on_board.kind.upper()
    n_intervals = 0 if on_board is None or on_board.breaks is None else len(on_board.breaks) - 1
    cname = name.replace("\\", "\\\\").replace('"', '\\"')
    text += (f"\nconst stewart_config stewart_exported_config = {{\n"
             f"    \"{cname}\",\n    STEWART_KIND_{KINDS[kind]},\n    {len(params)},\n    params,\n    {len(state0)},\n"
             f"    state0,\n    model,\n    {_c_double(control_period)}, /* T_c [s] */\n"
             f"    {_c_double(force_limit)}, /* force limit [N] */\n    {_c_double(singular_cond)}, /* singular_cond */\n"
             f"    {len(ref)}L,\n    ref,\n    {'monitor' if monitor is not None else 'NULL'},\n    {action},\n"
             f"    {int(bool(sense_legs))}, /* sense_legs */\n    q0,\n    {int(bool(feedforward))}, /* feedforward */\n"
             f"    {int(bool(motion))}, /* motion */\n"
             f"    STEWART_REFERENCE_{kind_name},\n    {_named('reference_params', on_board is not None)},\n"
             f"    {int(n_steps)}L, /* n_steps */\n    {n_intervals}L, /* n_intervals */\n"
             f"    {_named('breaks', n_intervals > 0)},\n"
             f"    {_named('tool_point', on_board is not None and on_board.point is not None)},\n}};\n")
    return text


def _refuse_uncovered(scenario, prepared, name: str) -> None:
    if prepared.kernel is None:
        raise ValidationError("--controller", name, "a controller with a compiled law (type tcac, ac, tpd, pd or pid, "
                              "or a bounded plug-in): a Python controller's step has no C form to export", scenario.source)


def monitor_from_certificate(certificate, scenario, controller: str, scenario_file: Path | None = None,
                             sets: tuple[str, ...] = (), source: str = "--certificate") -> np.ndarray:
    """The runtime monitor's invariants from a certificate (:func:`stewart.certify.record.read_certificate`):
    the tube's radius (6) [m, rad], the speed bound (6) [m/s, rad/s], the force bound per leg (6) [N], and
    [t_start, t_stop] [s], the times they are proven for (t_stop inf for every t >= t_start); shape (20,).

    Only a certified envelope of this controller on this scenario is taken: with ``scenario_file``, the
    certificate must name that file's bytes (its SHA-256) and the same ``--set`` overrides, in order.

    Raises
    ------
    ValidationError
        Naming ``source``: no envelope of ``controller``, one that is not certified or lacks a bound, or one of
        another scenario.
    """
    import hashlib

    found = [c for c in certificate.certificates if c.kind == "envelope" and c.controller == controller]
    if not found:
        have = [f"{c.controller} ({c.kind})" for c in certificate.certificates]
        raise ValidationError(source, controller, f"a certificate holding the envelope of controller {controller!r} "
                              f"(it holds {', '.join(have)})", scenario.source)
    env = found[0]
    if not env.verdict.certified:
        raise ValidationError(source, controller, "a certified envelope: the monitor carries proven invariants only "
                              f"(this one is not certified: {env.verdict.text})", scenario.source)
    rec = certificate.scenario
    if rec.name != scenario.name or env.control_period != scenario.control_period:
        raise ValidationError(source, f"{rec.name} at T_c = {env.control_period}", f"a certificate of scenario "
                              f"{scenario.name!r} at T_c = {scenario.control_period:g} s", scenario.source)
    if scenario_file is not None:
        digest = hashlib.sha256(Path(scenario_file).read_bytes()).hexdigest()
        if rec.sha256 != digest or list(rec.overrides) != list(sets):
            raise ValidationError(source, f"{rec.file} with {rec.overrides}", f"a certificate of {scenario_file} "
                                  f"(sha256 {digest[:12]}...) with the same --set overrides {list(sets)}: the monitor "
                                  "must be proven for the loop exported", scenario.source)
        # and of the files it reads as they are now (a platform file, a reference table)
        proven = {str(Path(f.file).resolve()): f.sha256 for f in rec.inputs}
        for path in getattr(scenario, "input_files", ()):
            now = hashlib.sha256(Path(path).read_bytes()).hexdigest()
            if proven.get(str(Path(path).resolve()), now) != now:
                raise ValidationError(source, str(path), f"a certificate of the scenario's files as they are: {path} "
                                      f"changed since it was certified (sha256 now {now[:12]}...)", scenario.source)
    parts = (env.tube.radius, env.speed.bound, env.force.per_leg)
    if any(v is None for part in parts for v in part):
        raise ValidationError(source, controller, "an envelope with every tube radius, speed and force bound proven",
                              scenario.source)
    t_stop = np.inf if env.tube.t_stop is None else float(env.tube.t_stop)
    return np.array([*parts[0], *parts[1], *parts[2], float(env.tube.t_start), t_stop], dtype=float)


def export_controller(scenario, controller: str, folder: Path, monitor: np.ndarray | None = None,
                      monitor_action: str = "report", sampled_reference: bool = False) -> ExportResult:
    """Write ``controller`` of ``scenario`` as a C99 library into the existing, empty ``folder``.

    Parameters
    ----------
    monitor : ndarray, shape (20,), optional
        The certificate's invariants to carry as a runtime monitor (:func:`monitor_from_certificate`).
    monitor_action : {"report", "hold"}
        What the monitor does when a step leaves them: report (``monitor_flags``), or also hold the reference.
    sampled_reference : bool
        Carry the reference as one row per control period (with its feedforward and the legs' reference
        precomputed) even where :func:`on_board_reference` could evaluate it on board: the step reads a row instead
        of evaluating the motion and the feedforward (about 0.7 us less on this machine), for a library that grows
        with the run.

    Raises
    ------
    ValidationError
        The controller has no compiled law.
    """
    if monitor_action not in ("report", "hold"):
        raise ValidationError("--monitor-action", monitor_action, "report or hold", scenario.source)
    from .._jit import c_core
    from .._jit.layouts import KINDS
    from .._jit.packed_model import pack
    from ..simulation.simulator import prepare_controller

    rows = scenario.n_steps + 1
    prepared = prepare_controller(scenario, controller, rows)
    _refuse_uncovered(scenario, prepared, controller)
    kind, params, state0 = prepared.kernel
    ctrl = prepared.controller
    motion = getattr(ctrl, "rate", None) != "filtered"
    on_board = (on_board_reference(scenario.reference) if scenario.tracking and motion and not sampled_reference
                else None)
    ref = prepared.REF if scenario.tracking and on_board is None else prepared.REF[:1]  # else evaluated on board
    folder = Path(folder)
    c_core.write_sources(folder)
    for template in TEMPLATES:
        shutil.copyfile(_TEMPLATE_DIR / template, folder / template)
    source = config_source(f"{scenario.name}/{controller}", kind, params, state0, pack(scenario.model),
                           scenario.control_period, scenario.actuators.force_limit, scenario.singular_cond, ref,
                           monitor, monitor_action, scenario.sensor.measure == "legs", scenario.q0,
                           feedforward=scenario.tracking and getattr(ctrl, "feedforward", "none") == "reference",
                           motion=motion, n_steps=scenario.n_steps, on_board=on_board)
    (folder / "stewart_config.c").write_text(source)
    words = (f"{on_board.words}, evaluated on board" if on_board is not None else
             "a set point" if not scenario.tracking else f"{len(ref)} reference rows")
    return ExportResult(folder, EXPORT_FILES, KINDS[kind], len(ref), words)


def measurements(scenario, result) -> np.ndarray:
    """What the controller measured at each row of a run, as the simulator's sensor made it (its seeded noise and
    bias, its stale samples): the input of ``stewart_replay``, shape (rows, 12). The pose and its rate
    [m, rad, m/s, rad/s], or with leg sensing the leg lengths and rates [m, m/s] (computed as the sensor does,
    with the compiled kinematics of the controller's model).

    Parameters
    ----------
    scenario : Scenario
        The scenario that ran.
    result : SimResult
        Its run: the true states ``q``, ``qdot`` (rows, 6).
    """
    from .._jit.packed_model import pack
    from .._jit.sampling import legs_along

    rows = len(result.t)
    noise, src, legs = scenario.sensor.for_loop(scenario.n_steps + 2, scenario.control_period)
    j = np.asarray(src[:rows])
    Q, QDOT = np.ascontiguousarray(result.q[j]), np.ascontiguousarray(result.qdot[j])
    if legs:
        L, Ldot = np.empty_like(Q), np.empty_like(Q)
        legs_along(pack(scenario.model), Q, QDOT, L, Ldot)
        Q, QDOT = L, Ldot
    return np.hstack([Q + noise[j, :6], QDOT + noise[j, 6:]])
