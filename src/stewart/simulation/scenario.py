"""Scenario files (TOML): the plant, the task, disturbances and the controllers to compare.

Layout::

    name = "paper"
    [plant]
    preset = "mathworks"            # or file = "my_plant.toml"
    # overrides of the nominal model (both the controllers' model and the plant):
    # m_top, m_lower, m_upper, home_height
    [plant.actual]                  # optional mismatch: the plant's true masses differ
    m_top = 1416.9
    [task]
    q0 = [0.6, 0.4, 1.2, 0.4, 1.0, 0.0]  # optional with a reference: then q(0) = q_d(0), q'(0) = q_d'(0)
    qd = [0.3, 0.2, 0.6, 0.2, 0.5, 1.0]  # a set point, or a [task.reference] table instead
    duration = 4.0
    control_period = 5e-4
    force_limit = 5e5
    tolerance = [1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3]  # optional settling tolerance per axis [m, rad]
    transient = 1.0                 # optional: tracking metrics leave out t < transient [s]
    [task.reference]                # optional, instead of qd (see docs/trajectories.md)
    type = "sine"                   # sine | table | demo
    offset = [0, 0, 0, 0, 0, 0]
    amplitude = [0.1, 0, 0, 0, 0, 0]
    omega = [3, 3, 3, 3, 3, 3]
    [actuator]                      # optional actuator dynamics and end-stops
    bandwidth = 50.0                # first-order force lag [Hz]
    rate_limit = 1e7                # force-rate limit [N/s]
    stroke = [2.0, 4.5]             # leg-length end-stops [m] (default: the platform's stroke)
    [simulation]                    # optional
    integrator = "rk4"              # or "dop853" (adaptive reference, one interval at a time)
    substeps = 2                    # 1..1000
    rtol = 1e-10                    # dop853 only: in [1e-13, 1)
    atol = 1e-12                    # dop853 only: in [1e-15, 1)
    max_rows = 1000000              # optional row budget (default: 1/4 of physical memory)
    singular_cond = 1e6
    stop_error = 10.0               # optional stop condition on max |q - q_d| [m or rad]
    [sensor]                        # optional, seeded
    measure = "pose"                # or "legs": leg lengths and rates, q by forward kinematics
    noise_q = 0.0                   # std of additive noise on q [m, rad] (legs: on L [m]), scalar or six
    noise_qdot = 0.0                # std on q' (legs: on L' [m/s])
    bias_q = 0.0                    # constant offsets, same units
    bias_qdot = 0.0
    stale_start = 1.0               # from this time [s] the sensor repeats one sample ...
    stale_periods = 20              # ... for this many control periods
    seed = 0
    [[actuator_fault]]              # optional
    leg = 1                         # 1..6
    mode = "capped"                 # or "stuck": the leg gives value [N] whatever is commanded
    value = 2e4                     # [N]; stuck within +-limit, capped in [0, limit)
    start = 1.0                     # [s], default 0
    stop = 3.0                      # [s], default the end of the run
    [[disturbance]]
    start = 2.0
    stop = 2.01                     # or duration = 0.01 [s]: exactly one of them
    force = [5e4, 5e4, 5e4, 5e4, 5e4, 5e4]
    [[controller]]
    name = "TCAC"
    type = "tcac"                   # tcac | ac | tpd | pd | pid, or a plug-in: "package.module:NAME"
    LP1 = 5e4 ...
    feedforward = "none"            # or "reference": M(q_d) q_d'' + C(q_d, q_d') q_d' (tcac, ac, tpd, pd)

A scalar gain means that value times the identity, a list of 6 (or 3 for Gamma) a diagonal.
Types are strict: a number is a TOML number (an integer is fine for a float), never a string or a
boolean. Names (``name``, ``controller.name``) become file names and follow :mod:`stewart.names`.
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass, field
from difflib import get_close_matches
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator
from pydantic import ValidationError as PydanticValidationError

from ..control import Controller
from ..control.registry import build as build_registered
from ..control.registry import lookup as lookup_type
from ..errors import ValidationError
from ..names import SafeName, check_name
from ..platform import MAX_MAGNITUDE, Platform
from ..platform_io import load_platform, raise_from_pydantic, read_toml
from .targets import check_pose, check_stroke, stroke_limits, task_target

__all__ = ["Scenario", "Disturbance", "ActuatorFault", "ControllerSpec", "load_scenario", "scenario_from_dict",
           "build_controller", "check_engine", "ROW_BYTES", "default_max_rows", "MIN_RTOL", "MIN_ATOL", "MAX_SEED"]

#: Memory a run takes per control period [bytes]. tracemalloc on ``simulate`` with sensor noise
#: measured a peak of 760 B a row: the loop's output arrays (232 B), noise (96 B, plus temporaries
#: while it is drawn), force bounds (96 B), the sensor's source index (8 B) and the result table
#: (280 B, which the run keeps); the reference rows add 240 B and the sampled reference 144 B.
#: Rounded up for the metrics and the CSV writer.
ROW_BYTES = 1280
#: Smallest relative tolerance accepted for DOP853 (scipy raises anything below 100 eps = 2.2e-14 to
#: that, with a warning; 1e-13 keeps clear of it).
MIN_RTOL = 1e-13
#: Smallest absolute tolerance accepted for DOP853 [m, rad, m/s, rad/s]. On a state component near
#: zero the error test is ``|err| <= atol``, and DOP853's error estimate there is rounding noise of
#: about eps h |f| (h the step, f the state's rate, eps = 2.2e-16): the step shrinks in proportion
#: to atol, about h = atol / (eps |f|), with no floor (scipy's smallest step is ten ulps of t). At
#: atol = 1e-30 that is 1e-15 s for |f| ~ 1, some 1e11 steps a period: a run that never ends.
#: 1e-15, a few ulps of a state of order 1, keeps h near 1 s for |f| ~ 1 and above a control
#: period up to |f| ~ 1e4 (a pure-heave run at 1e-15 takes 5 % more steps than at 1e-12).
MIN_ATOL = 1e-15
#: Largest seed: numpy's generators take any integer >= 0, the compiled code an int64.
MAX_SEED = 2**63 - 1
#: Largest count of stale periods (an int32: any real run is far shorter).
MAX_STALE_PERIODS = 2**31 - 1
#: Longest preset name or plant file path accepted (a preset name is a word; PATH_MAX is 4096).
MAX_PRESET_CHARS, MAX_PATH_CHARS = 64, 4096


@functools.cache
def default_max_rows() -> int:
    """Default row budget of a run: a quarter of the machine's physical memory at :data:`ROW_BYTES` a row.

    A run of k controllers keeps k result tables (280 B a row each) until its figure is drawn: the
    quarter leaves room for that and for everything else on the machine.
    """
    return max(1, _physical_memory() // 4 // ROW_BYTES)


@functools.cache
def _physical_memory() -> int:
    """The machine's physical memory [bytes]."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # no sysconf (not POSIX): assume a small machine
        return 4 * 2**30


Vec6 = Annotated[list[float], Field(min_length=6, max_length=6)]
Gain6 = float | Vec6


class _Strict(BaseModel):
    # strict: true, "0.2" or [5] is not a number (an integer for a float is fine)
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)


class _Masses(_Strict):
    """``[plant.actual]``: the simulated plant's true masses, where they differ from the model the
    controllers know (a mismatch)."""

    m_top: float | None = Field(None, gt=0, le=MAX_MAGNITUDE, description="Mass of the moving platform [kg]; "
                                "unset: as in the platform ([plant.actual]: as in [plant]).")
    m_lower: float | None = Field(None, ge=0, le=MAX_MAGNITUDE, description="Mass of each lower leg body [kg]; "
                                  "unset: as in the platform ([plant.actual]: as in [plant]).")
    m_upper: float | None = Field(None, ge=0, le=MAX_MAGNITUDE, description="Mass of each upper leg body [kg]; "
                                  "unset: as in the platform ([plant.actual]: as in [plant]).")


class _Plant(_Masses):
    """``[plant]``: the platform, a preset or a file (exactly one of the two); its masses
    ``m_top``, ``m_lower``, ``m_upper`` override the platform's in both the controllers' model and
    the simulated plant."""

    preset: str | None = Field(None, max_length=MAX_PRESET_CHARS, description='A preset: "mathworks" or '
                               '"liu-6-3".')
    file: str | None = Field(None, min_length=1, max_length=MAX_PATH_CHARS, description="A platform file (see "
                             "Platform files), relative to the scenario's folder.")
    engine: Literal["analytic", "mujoco"] = Field("analytic", description="The simulated plant: the task-space "
                                                  "model (analytic) or the MuJoCo multibody model (mujoco).")
    actual: _Masses | None = Field(None, description="The simulated plant's true masses, when they differ.")

    @model_validator(mode="after")
    def _one_source(self):
        if (self.preset is None) == (self.file is None):
            raise ValueError("give exactly one of 'preset' or 'file'")
        return self


class _Task(_Strict):
    """``[task]``: where the platform starts and what it must reach or follow: exactly one of ``qd``
    (a set point) or ``[task.reference]``; ``q0`` is required with ``qd``. Poses are
    [X, Y, Z, beta, gamma, delta], displacements from home [m, rad] (docs/model.md)."""

    q0: Vec6 | None = Field(None, description="Initial pose [m, rad], at rest; unset with a reference: q(0) = "
                            "q_d(0), q'(0) = q_d'(0).")
    qd: Vec6 | None = Field(None, description="Set point pose [m, rad].")
    reference: dict[str, Any] | None = Field(None, description="A reference trajectory to track instead of qd.")
    duration: float = Field(gt=0, description="Length of the run [s], a whole number of control periods.")
    control_period: float = Field(gt=0, description="Sampling period of the controllers [s].")
    force_limit: float | None = Field(None, gt=0, description="Actuator limit [N]; unset: the platform's.")
    tolerance: Vec6 | None = Field(None, description="Settling tolerance per axis [m, rad]; unset: from the "
                                   "maneuver.")
    transient: float = Field(0.0, ge=0, description="Tracking metrics leave out t < transient [s]; below "
                             "duration.")

    @model_validator(mode="after")
    def _one_target(self):
        if (self.qd is None) == (self.reference is None):
            raise ValueError("give exactly one of 'qd' (a set point) or a [task.reference] table")
        if self.q0 is None and self.reference is None:
            raise ValueError("'q0' is required with a set point 'qd' (only a reference gives a start)")
        return self


class _Actuator(_Strict):
    """``[actuator]``: actuator dynamics and end-stops (docs/control.md)."""

    bandwidth: float | None = Field(None, gt=0, le=MAX_MAGNITUDE, description="First-order lag of the delivered "
                                    "force [Hz]; unset: none.")
    rate_limit: float | None = Field(None, gt=0, le=MAX_MAGNITUDE, description="Limit on the force's rate [N/s]; "
                                     "unset: none.")
    stroke: Annotated[list[float], Field(min_length=2, max_length=2)] | None = Field(
        None, description="Leg-length end-stops [L_min, L_max] [m]; unset: the platform's stroke, if any.")


class _Simulation(_Strict):
    """``[simulation]``: the integrator and when a run stops early."""

    integrator: Literal["rk4", "dop853"] = Field("rk4", description="rk4: fixed steps; dop853: adaptive, one "
                                                 "control interval at a time (a reference).")
    substeps: int = Field(1, ge=1, le=1000, description="Integrator steps per control period (rk4).")
    rtol: float = Field(1e-10, ge=MIN_RTOL, lt=1, description="Relative tolerance (dop853 only).")
    # its floor MIN_ATOL is checked by Scenario, whose message says why (pydantic's would print 0.000000000000001)
    atol: float = Field(1e-12, gt=0, lt=1, description=f"Absolute tolerance (dop853 only) [m, rad, m/s, rad/s], at "
                        f"least {MIN_ATOL:g}: below, DOP853 compares rounding noise and its steps shrink without end.")
    singular_cond: float = Field(1e6, gt=1, description="A sample whose cond_F(J) is above this stops the run "
                                 "(status singular); given poses must have cond_F(J) below it too.")
    stop_error: float | None = Field(None, gt=0, description="Stop the run when max |q - q_d| exceeds this "
                                     "[m or rad]; unset: never.")
    max_rows: int | None = Field(None, ge=1, le=_physical_memory() // ROW_BYTES, description="Row budget of a run "
                                 f"(duration / control_period + 2 rows); unset: 1/4 of physical memory at {ROW_BYTES} "
                                 "B a row.")


class _Sensor(_Strict):
    """``[sensor]``: what the controllers measure; noise is seeded, a scalar or six values."""

    measure: Literal["pose", "legs"] = Field("pose", description="pose: q and q'; legs: leg lengths and rates, q "
                                             "by forward kinematics.")
    noise_q: Gain6 = Field(0.0, description="Standard deviation of additive noise on q [m, rad] (legs: on L [m]), "
                           ">= 0.")
    noise_qdot: Gain6 = Field(0.0, description="Standard deviation on q' [m/s, rad/s] (legs: on L' [m/s]), >= 0.")
    bias_q: Gain6 = Field(0.0, description="Constant offset on q (legs: on L), same units.")
    bias_qdot: Gain6 = Field(0.0, description="Constant offset on q' (legs: on L'), same units.")
    stale_start: float | None = Field(None, ge=0, description="From this time [s] the sensor repeats one sample for "
                                      "stale_periods periods; unset: never.")
    stale_periods: int = Field(0, ge=0, le=MAX_STALE_PERIODS, description="Control periods the stale sample lasts.")
    seed: int = Field(0, ge=0, le=MAX_SEED, description="Seed of the noise.")


class _ActuatorFault(_Strict):
    """``[[actuator_fault]]``: a leg stuck or capped for start <= t < stop."""

    leg: int = Field(ge=1, le=6, description="The leg.")
    mode: Literal["stuck", "capped"] = Field(description="stuck: the leg gives value whatever is commanded; "
                                             "capped: |tau| <= value.")
    value: float = Field(description="[N]: stuck, within +-limit; capped, in [0, limit).")
    start: float = Field(0.0, ge=0, description="[s], before the end of the run.")
    stop: float | None = Field(None, description="[s], after start; unset: the end of the run.")


class _Disturbance(_Strict):
    """``[[disturbance]]``: a force added to the actuators, after the clip, for start <= t < stop
    (stop = start + duration). A campaign axis or ``--set`` on start moves the window whole: it keeps its
    length (docs/campaigns.md)."""

    start: float = Field(ge=0, description="[s], before the end of the run.")
    stop: float | None = Field(None, description="[s], after start; or give duration (exactly one of the two).")
    duration: float | None = Field(None, gt=0, description="[s]: the window is start <= t < start + duration; "
                                   "or give stop (exactly one of the two).")
    force: Vec6 = Field(description="Force on each leg [N].")


class _Controller(_Strict):
    # the other keys are the type's own: its declaration's params model checks them
    # (stewart.control.types, or a plug-in's), so a key of another type is still refused by name
    model_config = ConfigDict(extra="allow", allow_inf_nan=False, strict=True)
    name: SafeName = Field(description="The controller's name (its output file's).")
    type: str = Field(description="Its type: a key of stewart.control.CONTROLLER_TYPES, 'package.module:NAME' or an "
                      "entry point of the group stewart.controllers.")


class _ScenarioFile(_Strict):
    """A scenario: the plant, the task, disturbances, faults and the controllers to compare."""

    name: SafeName = Field("scenario", description="The scenario's name (output metadata, file names).")
    plant: _Plant = Field(description="The platform simulated and modelled.")
    task: _Task = Field(description="Start, target and timing.")
    simulation: _Simulation = Field(_Simulation(), description="Integrator and stop conditions.")
    sensor: _Sensor = Field(_Sensor(), description="Measurement: noise, biases, a stale window.")
    disturbance: list[_Disturbance] = Field([], description="Forces added to the actuators.")
    actuator_fault: list[_ActuatorFault] = Field([], description="Legs stuck or capped.")
    actuator: _Actuator = Field(_Actuator(), description="Actuator lag, rate limit and end-stops.")
    controller: list[_Controller] = Field(min_length=1, description="The controllers to compare, each run alone.")


@dataclass(frozen=True)
class Disturbance:
    """Force added to the actuators, after the clip, for ``start <= t < stop``."""

    start: float  #: [s]
    stop: float  #: [s]
    force: np.ndarray  #: (6,) [N]


@dataclass(frozen=True)
class ActuatorFault:
    """Leg ``leg`` (1-6) is ``stuck`` at ``value`` [N], or ``capped`` at ``|tau| <= value``, for
    ``start <= t < stop``."""

    leg: int
    mode: str
    value: float  #: [N]
    start: float  #: [s]
    stop: float  #: [s]


@dataclass(frozen=True)
class ControllerSpec:
    """A controller as the scenario names it; :func:`build_controller` makes a fresh instance."""

    name: str
    type: str
    params: dict[str, Any]

    def __post_init__(self):
        check_name(self.name, "controller.name")
        lookup_type(self.type)  # a ValidationError on controller.type for a type that cannot be found


@dataclass(frozen=True, eq=False)
class Scenario:
    """A validated scenario. ``model`` is what the controllers know; ``plant`` is what is simulated
    (they differ only in masses, when ``[plant.actual]`` is given)."""

    name: str
    model: Platform
    plant: Platform
    q0: np.ndarray
    qd: np.ndarray
    duration: float
    control_period: float
    force_limit: float
    disturbances: tuple[Disturbance, ...]
    controllers: tuple[ControllerSpec, ...]
    integrator: str = "rk4"
    substeps: int = 1
    rtol: float = 1e-10
    atol: float = 1e-12
    singular_cond: float = 1e6
    stop_error: float = np.inf
    noise_q: np.ndarray = field(default_factory=lambda: np.zeros(6))
    noise_qdot: np.ndarray = field(default_factory=lambda: np.zeros(6))
    seed: int = 0
    measure: str = "pose"  #: "pose": q, q' measured; "legs": L, L' measured, q by forward kinematics
    bias_q: np.ndarray = field(default_factory=lambda: np.zeros(6))
    bias_qdot: np.ndarray = field(default_factory=lambda: np.zeros(6))
    stale_start: float | None = None  #: from here the sensor repeats one sample ...
    stale_periods: int = 0  #: ... for this many periods
    actuator_faults: tuple[ActuatorFault, ...] = ()
    source: str | None = None
    engine: str = "analytic"
    max_rows: int | None = None  #: row budget of a run; None: :func:`default_max_rows`
    reference: Any = None  #: a :class:`stewart.trajectory.Reference` to track; None: the set point qd
    qdot0: np.ndarray = field(default_factory=lambda: np.zeros(6))  #: q'(0) [m/s, rad/s]
    tolerance: np.ndarray | None = None  #: settling tolerance per axis [m, rad]; None: from the maneuver
    transient: float = 0.0  #: [s] tracking metrics start here
    actuator_bandwidth: float | None = None  #: first-order force lag [Hz]; None: none
    rate_limit: float = np.inf  #: force-rate limit [N/s]
    stroke_limits: tuple[float, float] | None = None  #: leg end-stops [m]; None: the plant's stroke
    #: The files this scenario was read from: its TOML file, ``plant.file`` and the reference table
    #: (as the scenario named them after any ``--set``, made absolute). No output may replace them.
    input_files: tuple[Path, ...] = ()

    def __post_init__(self):
        # Cheap structural checks, so that dataclasses.replace cannot build what a file could not.
        # (Poses and time windows are checked against the platform and the run by scenario_from_dict.)
        src, set_ = self.source, lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 (frozen)
        check_name(self.name, "name", src)
        for key in ("model", "plant"):
            if not isinstance(getattr(self, key), Platform):
                raise ValidationError(key, getattr(self, key), "a Platform", src)
        T = _number("task.duration", self.duration, src, low=0.0)
        control_period = _number("task.control_period", self.control_period, src, low=0.0)
        set_("max_rows", None if self.max_rows is None else
             _count("simulation.max_rows", self.max_rows, src, 1, _physical_memory() // ROW_BYTES))
        _check_timing(T, control_period, self.max_rows, src)
        set_("duration", T)
        set_("control_period", control_period)
        set_("force_limit", _number("task.force_limit", self.force_limit, src, low=0.0))
        for key in ("q0", "qd", "qdot0"):
            set_(key, _vector(f"task.{key}", getattr(self, key), src))
        if self.tolerance is not None:
            tol = _vector("task.tolerance", self.tolerance, src, nonnegative=True)
            if np.any(tol <= 0):
                raise ValidationError("task.tolerance", tol.tolist(), "six tolerances > 0 [m, rad]", src)
            set_("tolerance", tol)
        set_("transient", _number("task.transient", self.transient, src, low=0.0, closed=True))
        # the actuator's fields as a file can hold them (the pydantic bounds of [actuator])
        if self.actuator_bandwidth is not None:
            set_("actuator_bandwidth", _at_most("actuator.bandwidth", _number("actuator.bandwidth",
                                                self.actuator_bandwidth, src, low=0.0), src))
        rate = _number("actuator.rate_limit", self.rate_limit, src, low=0.0, finite=False)
        set_("rate_limit", rate if rate == np.inf else _at_most("actuator.rate_limit", rate, src, "; inf: none"))
        if self.stroke_limits is not None:
            set_("stroke_limits", check_stroke(self.stroke_limits, src))
        if self.reference is not None and not callable(getattr(self.reference, "evaluate", None)):
            raise ValidationError("task.reference", self.reference, "a stewart.trajectory.Reference", src)
        _check_sampling(self.reference, control_period, src)
        for key in ("noise_q", "noise_qdot", "bias_q", "bias_qdot"):
            set_(key, _vector(f"sensor.{key}", getattr(self, key), src, nonnegative=key.startswith("noise")))
        if not (isinstance(self.controllers, tuple) and self.controllers
                and all(isinstance(c, ControllerSpec) for c in self.controllers)):
            raise ValidationError("controller", self.controllers, "a non-empty tuple of ControllerSpec", src)
        names = [c.name for c in self.controllers]
        if len(set(names)) != len(names):
            raise ValidationError("controller.name", names, "unique controller names", src)
        for key, value, allowed in (("simulation.integrator", self.integrator, ("rk4", "dop853")),
                                    ("plant.engine", self.engine, ("analytic", "mujoco")),
                                    ("sensor.measure", self.measure, ("pose", "legs"))):
            if value not in allowed:
                raise ValidationError(key, value, f"one of {', '.join(allowed)}", src)
        set_("substeps", _count("simulation.substeps", self.substeps, src, 1, 1000))
        set_("rtol", _number("simulation.rtol", self.rtol, src, low=MIN_RTOL, high=1.0, closed=True))
        set_("atol", _number("simulation.atol", self.atol, src, low=0.0, high=1.0))
        if not self.atol >= MIN_ATOL:
            raise ValidationError("simulation.atol", self.atol, f"a tolerance in [{MIN_ATOL:g}, 1): below {MIN_ATOL:g}, "
                                  "DOP853's error estimate on a state near zero is rounding noise and its steps shrink "
                                  "without end", src)
        set_("singular_cond", _number("simulation.singular_cond", self.singular_cond, src, low=1.0))
        set_("stop_error", _number("simulation.stop_error", self.stop_error, src, low=0.0, finite=False))
        set_("seed", _count("sensor.seed", self.seed, src, 0, MAX_SEED))
        set_("stale_periods", _count("sensor.stale_periods", self.stale_periods, src, 0, MAX_STALE_PERIODS))
        if self.stale_start is not None:
            set_("stale_start", _number("sensor.stale_start", self.stale_start, src, low=0.0, closed=True))
        if not (isinstance(self.input_files, (tuple, list))
                and all(isinstance(f, (str, os.PathLike)) for f in self.input_files)):
            raise ValidationError("input_files", self.input_files, "a tuple of file paths", src)
        set_("input_files", tuple(dict.fromkeys(Path(os.path.abspath(f)) for f in self.input_files)))

    @property
    def n_steps(self) -> int:
        """Number of control periods in the run."""
        return int(round(self.duration / self.control_period))

    @property
    def tracking(self) -> bool:
        """True when the run follows a reference that moves (not a set point)."""
        return self.reference is not None and not getattr(self.reference, "constant", False)

    def require_set_point(self, what: str) -> None:
        """Refuse a tracking scenario where ``what`` needs a set point (the theory of Theorem 1 and
        the certified envelope is regulation to a fixed q_d)."""
        if self.tracking:
            raise ValidationError("task.reference", self.reference.type,
                                  f"a set point ([task] qd): {what} is about regulation to a fixed q_d; "
                                  "for a reference, certify its force bound over a box instead "
                                  "(stewart certify --box LOWER UPPER)", self.source)

    @property
    def reference_description(self) -> dict:
        """What the run's reference is, JSON-ready (for metadata)."""
        if self.reference is None:
            return {"type": "setpoint", "qd": self.qd.tolist()}
        return self.reference.describe()

    @property
    def actuator_lag(self) -> float:
        """The lag's rate 2 pi bandwidth [1/s]; 0 without a lag."""
        return 0.0 if self.actuator_bandwidth is None else 2 * np.pi * self.actuator_bandwidth

    @property
    def stroke(self) -> tuple[float, float] | None:
        """The legs' end-stops [m]: ``[actuator] stroke``, else the plant's stroke, else None."""
        return self.stroke_limits if self.stroke_limits is not None else self.plant.stroke

    def controller(self, name: str) -> ControllerSpec:
        for spec in self.controllers:
            if spec.name == name:
                return spec
        names = [c.name for c in self.controllers]
        raise ValidationError("controller", name, f"one of {names}", self.source)

    def without_disturbances(self) -> "Scenario":
        from dataclasses import replace
        return replace(self, disturbances=())


def _check_sampling(reference, control_period: float, source: str | None) -> None:
    """The reference's frequencies below the sampling's Nyquist limit (``Reference.check_sampling``)."""
    check = getattr(reference, "check_sampling", None)
    if not callable(check):
        return
    try:
        check(control_period)
    except ValidationError as err:  # the type names its own key ("omega"): name the scenario's
        field = err.field if err.field.startswith("task.") else f"task.reference.{err.field}"
        raise ValidationError(field, err.value, err.allowed, source) from None


def _check_timing(T: float, control_period: float, max_rows: int | None, source: str | None) -> None:
    """The run's length: at least one period, a whole number of them, and rows within the budget.

    Floating-point division never raises, so ``T / control_period`` is safe even for 1e308 / 1e-300 (inf); the
    budget is checked before anything rounds it to an integer or allocates.
    """
    budget = default_max_rows() if max_rows is None else max_rows
    rows = T / control_period + 2  # simulate keeps n + 2 rows
    if not rows <= budget:
        where = "simulation.max_rows" if max_rows is not None else (
            f"the default: 1/4 of physical memory at {ROW_BYTES} B a row; raise it with [simulation] max_rows")
        raise ValidationError("task.duration", T, f"a run within the row budget: task.duration / task.control_period = "
                              f"{T:g} / {control_period:g} s gives {rows:.4g} rows, more than {budget} ({where})", source)
    if control_period > T:
        raise ValidationError("task.control_period", control_period, f"at most task.duration = {T}", source)
    n = T / control_period
    if abs(n - round(n)) > 1e-9 * n:
        raise ValidationError("task.control_period", control_period,
                              f"a divisor of task.duration = {T} (got {n:.6g} periods)", source)


def _number(key: str, value, source, *, low: float, high: float = np.inf, closed: bool = False,
            finite: bool = True) -> float:
    """A float in (low, high) ([low, high) with ``closed``); booleans and strings refused."""
    if isinstance(value, (bool, np.bool_, str, bytes)) or not isinstance(value, (int, float, np.number)):
        raise ValidationError(key, value, "a number", source)
    x = float(value)
    inside = (x >= low if closed else x > low) and (x < high or high == np.inf) and (np.isfinite(x) or not finite)
    if not inside:
        bounds = f"{'>=' if closed else '>'} {low:g}" + (f" and < {high:g}" if np.isfinite(high) else "")
        raise ValidationError(key, value, f"a {'finite ' if finite else ''}number {bounds}", source)
    return x


def _at_most(key: str, x: float, source, more: str = "") -> float:
    """``x`` (already checked > 0) if it is at most :data:`~stewart.platform.MAX_MAGNITUDE`, the bound of a file's
    [actuator] numbers."""
    if not x <= MAX_MAGNITUDE:
        raise ValidationError(key, x, f"a number > 0 and <= {MAX_MAGNITUDE:g}{more}", source)
    return x


def _count(key: str, value, source, low: int, high: int | None = None) -> int:
    """An integer in [low, high]; booleans and floats refused."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValidationError(key, value, "an integer", source)
    if value < low or (high is not None and value > high):
        raise ValidationError(key, value, f"an integer >= {low}" + (f" and <= {high}" if high is not None else ""),
                              source)
    return int(value)


def _vector(key: str, value, source, nonnegative: bool = False) -> np.ndarray:
    """Six finite numbers, as a float array of shape (6,)."""
    try:
        raw = np.asarray(value)
        if raw.dtype.kind not in "iuf":
            raise TypeError
        arr = raw.astype(float).reshape(6)
    except (TypeError, ValueError):
        raise ValidationError(key, value, "six numbers", source) from None
    if not np.all(np.isfinite(arr)) or (nonnegative and np.any(arr < 0)):
        raise ValidationError(key, arr, "six finite numbers" + (" >= 0" if nonnegative else ""), source)
    return arr


def build_controller(spec: ControllerSpec) -> Controller:
    """A fresh controller from its spec (gains are validated here, so errors name the key)."""
    return build_registered(spec.name, spec.type, spec.params)


def _check_controller_keys(c: _Controller, index: int, source: str | None) -> ControllerSpec:
    given = {k: v for k, v in c.model_dump().items() if v is not None and k not in ("name", "type")}
    key = f"controller[{index}]"
    kind = lookup_type(c.type, f"{key}.type", source)
    allowed = set(kind.keys)
    for k in given:  # an unknown key first: a misspelt key is also a missing one
        if k not in allowed:
            near = get_close_matches(k, sorted(allowed), n=1)
            hint = f" (did you mean {near[0]!r}?)" if near else ""
            raise ValidationError(f"{key}.{k}", given[k], f"not a gain of type {c.type!r}{hint}; "
                                  f"allowed: {', '.join(sorted(allowed)) or 'none'}", source)
    for k in kind.required:
        if k not in given:
            raise ValidationError(f"{key}.{k}", "<missing>", f"required for type {c.type!r}", source)
    kind.check_params(given, f"{key}.", source)
    spec = ControllerSpec(c.name, c.type, given)
    try:
        build_controller(spec)
    except ValidationError as err:
        raise ValidationError(f"{key}.{err.field}", err.value, err.allowed, source) from None
    except Exception as exc:  # a plug-in's make may raise anything: one line naming the type, no traceback
        raise ValidationError(f"{key}.type", c.type, f"a type whose make builds the controller from these keys; "
                              f"it raised {type(exc).__name__}: {exc}", source) from None
    return spec


def _window(d: "_Disturbance", i: int, source) -> float:
    """The stop of disturbance ``i`` [s]: its own, or start + duration (exactly one of them given)."""
    if d.stop is not None:
        if d.duration is not None:
            raise ValidationError(f"disturbance[{i}].duration", d.duration, f"exactly one of stop and duration "
                                  f"(this window also gives stop = {d.stop})", source)
        if not d.stop > d.start:
            raise ValidationError(f"disturbance[{i}].stop", d.stop, f"a time after start ({d.start} s)", source)
        return d.stop
    if d.duration is None:
        raise ValidationError(f"disturbance[{i}].stop", "<missing>", "stop [s] or duration [s] (exactly one of them)",
                              source)
    stop = d.start + d.duration
    if not stop > d.start:  # a duration lost in the rounding of start
        raise ValidationError(f"disturbance[{i}].duration", d.duration, f"a length that moves the end past "
                              f"start = {d.start} s", source)
    return stop


def _actuator_fault(a: "_ActuatorFault", i: int, T: float, limit: float, source) -> ActuatorFault:
    key = f"actuator_fault[{i}]"
    stop = np.inf if a.stop is None else a.stop  # no stop: to the end of the run, last row included
    if not stop > a.start or a.start >= T:
        raise ValidationError(f"{key}.start", a.start, f"a window start < stop = {stop} inside the run (< {T} s)", source)
    if a.mode == "stuck" and not abs(a.value) <= limit:
        raise ValidationError(f"{key}.value", a.value, f"a stuck force within the actuator limit +-{limit:g} N", source)
    if a.mode == "capped" and not 0 <= a.value < limit:
        raise ValidationError(f"{key}.value", a.value, f"a cap in [0, {limit:g}) N (below the actuator limit)", source)
    return ActuatorFault(a.leg, a.mode, a.value, a.start, stop)


def scenario_from_dict(data: dict[str, Any], source: str | None = None, base_dir: Path | None = None,
                       path: str | Path | None = None) -> Scenario:
    """Validate a parsed scenario mapping. Errors are :class:`ValidationError` naming the key.

    ``path`` is the scenario file the mapping was read from (if any); with the platform file and
    the reference table the mapping names, it makes the scenario's ``input_files``."""
    try:
        f = _ScenarioFile.model_validate(data)
    except PydanticValidationError as err:
        raise_from_pydantic(err, _ScenarioFile, source)
    # First the run's length: cheap, and what the rest (and any allocation) relies on.
    _check_timing(f.task.duration, f.task.control_period, f.simulation.max_rows, source)
    from ..presets import by_name
    inputs = [] if path is None else [Path(path)]
    try:
        if f.plant.preset is not None:
            model = by_name(f.plant.preset)
        else:
            plant_path = Path(f.plant.file)  # type: ignore[arg-type]  # the plant table's check: no preset, a file
            plant_path = plant_path if plant_path.is_absolute() or base_dir is None else base_dir / plant_path
            if source is not None and _same_file(plant_path, Path(source)):
                raise ValidationError("file", f.plant.file, "a platform file, not this scenario file itself")
            model = load_platform(plant_path)
            inputs.append(plant_path)
    except ValidationError as err:
        field = "file" if err.field == "path" else err.field  # the file itself, as the scenario names it
        raise ValidationError(f"plant.{field}", err.value, err.allowed, source) from None
    model = model.with_masses(f.plant.m_top, f.plant.m_lower, f.plant.m_upper)
    actual = f.plant.actual or _Masses()
    plant = model.with_masses(actual.m_top, actual.m_lower, actual.m_upper)

    T, control_period = f.task.duration, f.task.control_period
    windows = [_window(d, i, source) for i, d in enumerate(f.disturbance)]
    for i, d in enumerate(f.disturbance):
        if d.start >= T:
            raise ValidationError(f"disturbance[{i}].start", d.start, f"before the end of the run ({T} s)", source)
    names = [c.name for c in f.controller]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise ValidationError("controller.name", sorted(dup)[0], "unique controller names", source)
    specs = tuple(_check_controller_keys(c, i, source) for i, c in enumerate(f.controller))
    stroke = stroke_limits(f.actuator, plant, source)
    reference, qd, q0, qdot0 = task_target(f.task, plant, stroke, f.simulation.singular_cond, source, base_dir)
    for i, spec in enumerate(specs):
        if reference is not None and not lookup_type(spec.type).tracking:
            raise ValidationError(f"controller[{i}].type", spec.type, "a type that tracks a reference, as "
                                  "[task.reference] asks (this type declares set points only)", source)
    from ..trajectory.table import Table
    if isinstance(reference, Table):
        inputs.append(Path(reference.path))
    for key, q in (("q0", q0), ("qd", qd)):
        if key == "q0" or reference is None:
            check_pose(plant, q, f"task.{key}", f.simulation.singular_cond, source, stroke)
    if f.task.transient >= T:
        raise ValidationError("task.transient", f.task.transient, f"a time within the run (< {T} s)", source)
    noise = lambda k, v: np.broadcast_to(np.asarray(v, float), (6,)).copy()  # noqa: E731
    for k in ("noise_q", "noise_qdot"):
        if np.any(np.asarray(getattr(f.sensor, k)) < 0):
            raise ValidationError(f"sensor.{k}", getattr(f.sensor, k), "standard deviations >= 0", source)
    if f.sensor.stale_start is not None and f.sensor.stale_start >= T:
        raise ValidationError("sensor.stale_start", f.sensor.stale_start, f"a time within the run (< {T} s)", source)
    limit = f.task.force_limit or model.force_limit
    faults = tuple(_actuator_fault(a, i, T, limit, source) for i, a in enumerate(f.actuator_fault))
    if f.plant.engine == "mujoco":  # what validates for the analytic model may not compile in MuJoCo
        check_engine(plant, "mujoco", limit, source)
    return Scenario(
        name=f.name, model=model, plant=plant,
        q0=q0, qd=qd, duration=T, control_period=control_period,
        force_limit=f.task.force_limit or model.force_limit,
        disturbances=tuple(Disturbance(d.start, stop, np.array(d.force)) for d, stop in zip(f.disturbance, windows)),
        controllers=specs, integrator=f.simulation.integrator, substeps=f.simulation.substeps,
        rtol=f.simulation.rtol, atol=f.simulation.atol, singular_cond=f.simulation.singular_cond,
        stop_error=f.simulation.stop_error or np.inf,
        noise_q=noise("noise_q", f.sensor.noise_q), noise_qdot=noise("noise_qdot", f.sensor.noise_qdot),
        seed=f.sensor.seed, source=source, measure=f.sensor.measure,
        bias_q=noise("bias_q", f.sensor.bias_q), bias_qdot=noise("bias_qdot", f.sensor.bias_qdot),
        stale_start=f.sensor.stale_start, stale_periods=f.sensor.stale_periods, actuator_faults=faults, engine=f.plant.engine,
        max_rows=f.simulation.max_rows, reference=reference, qdot0=qdot0,
        tolerance=None if f.task.tolerance is None else np.array(f.task.tolerance), transient=f.task.transient,
        actuator_bandwidth=f.actuator.bandwidth, rate_limit=f.actuator.rate_limit or np.inf, stroke_limits=stroke
        if f.actuator.stroke is not None else None, input_files=tuple(inputs),
    )


def _same_file(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except (OSError, ValueError):  # one of them unreadable: read_toml says why
        return False


def check_engine(plant: Platform, engine: str, force_limit: float, source: str | None = None) -> None:
    """Refuse a plant that ``engine`` cannot simulate (``"analytic"`` takes every valid Platform)."""
    if engine == "mujoco":
        from ..mujoco_plant.requirements import check_platform_for_mujoco
        check_platform_for_mujoco(plant, force_limit=force_limit, source=source)


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file, or the shipped scenario of that name (``"paper"``;
    ``stewart list``): an existing path wins over a name.

    Raises
    ------
    ValidationError
        Naming the file, the key, the value and what is allowed; for neither a file nor a shipped
        name, the names there are.
    """
    from ..shipped import resolve_scenario  # a path or a shipped name (stewart.shipped)
    path = resolve_scenario(path)
    return scenario_from_dict(read_toml(path, "scenario"), source=str(path), base_dir=path.parent, path=path)
