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
    q0 = [0.6, 0.4, 1.2, 0.4, 1.0, 0.0]
    qd = [0.3, 0.2, 0.6, 0.2, 0.5, 1.0]
    duration = 4.0
    control_period = 5e-4
    force_limit = 5e5
    [simulation]                    # optional
    integrator = "rk4"              # or "dop853" (adaptive reference, one interval at a time)
    substeps = 2                    # 1..1000
    rtol = 1e-10                    # dop853 only: in [1e-13, 1)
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
    stop = 2.01
    force = [5e4, 5e4, 5e4, 5e4, 5e4, 5e4]
    [[controller]]
    name = "TCAC"
    type = "tcac"                   # tcac | ac | tpd | pd | pid
    LP1 = 5e4 ...

A scalar gain means that value times the identity, a list of 6 (or 3 for Gamma) a diagonal.
Types are strict: a number is a TOML number (an integer is fine for a float), never a string or a
boolean. Names (``name``, ``controller.name``) become file names and follow :mod:`stewart.names`.
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator
from pydantic import ValidationError as PydanticValidationError

from ..control import BoundedController, BoundedGains, Controller, LegPID, LinearPD
from ..errors import ValidationError
from ..names import SafeName, check_name
from ..platform import MAX_MAGNITUDE, Platform
from ..platform_io import load_platform, raise_from_pydantic, read_toml

__all__ = ["Scenario", "Disturbance", "ActuatorFault", "ControllerSpec", "load_scenario", "scenario_from_dict",
           "build_controller", "check_engine", "ROW_BYTES", "default_max_rows", "MIN_RTOL", "MAX_SEED"]

#: Memory a run takes per control period [bytes]. tracemalloc on ``simulate`` with sensor noise
#: measures a peak of 760 B a row: the loop's output arrays (232 B), noise (96 B, plus temporaries
#: while it is drawn), force bounds (96 B), the sensor's source index (8 B) and the result table
#: (280 B, which the run keeps). Rounded up for the metrics and the CSV writer.
ROW_BYTES = 1024
#: Smallest relative tolerance accepted for DOP853 (scipy raises anything below 100 eps = 2.2e-14 to
#: that, with a warning; 1e-13 keeps clear of it).
MIN_RTOL = 1e-13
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
Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Gain6 = float | Vec6
Gain3 = float | Vec3


class _Strict(BaseModel):
    # strict: true, "0.2" or [5] is not a number (an integer for a float is fine)
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)


class _Masses(_Strict):
    m_top: float | None = Field(None, gt=0, le=MAX_MAGNITUDE)
    m_lower: float | None = Field(None, ge=0, le=MAX_MAGNITUDE)
    m_upper: float | None = Field(None, ge=0, le=MAX_MAGNITUDE)


class _Plant(_Masses):
    preset: str | None = Field(None, max_length=MAX_PRESET_CHARS)
    file: str | None = Field(None, min_length=1, max_length=MAX_PATH_CHARS)
    engine: Literal["analytic", "mujoco"] = "analytic"
    actual: _Masses | None = None

    @model_validator(mode="after")
    def _one_source(self):
        if (self.preset is None) == (self.file is None):
            raise ValueError("give exactly one of 'preset' or 'file'")
        return self


class _Task(_Strict):
    q0: Vec6
    qd: Vec6
    duration: float = Field(gt=0)
    control_period: float = Field(gt=0)
    force_limit: float | None = Field(None, gt=0)


class _Simulation(_Strict):
    integrator: Literal["rk4", "dop853"] = "rk4"
    substeps: int = Field(1, ge=1, le=1000)
    rtol: float = Field(1e-10, ge=MIN_RTOL, lt=1)
    atol: float = Field(1e-12, gt=0)
    singular_cond: float = Field(1e6, gt=1)
    stop_error: float | None = Field(None, gt=0)
    max_rows: int | None = Field(None, ge=1, le=_physical_memory() // ROW_BYTES)


class _Sensor(_Strict):
    measure: Literal["pose", "legs"] = "pose"
    noise_q: Gain6 = 0.0
    noise_qdot: Gain6 = 0.0
    bias_q: Gain6 = 0.0
    bias_qdot: Gain6 = 0.0
    stale_start: float | None = Field(None, ge=0)
    stale_periods: int = Field(0, ge=0, le=MAX_STALE_PERIODS)
    seed: int = Field(0, ge=0, le=MAX_SEED)


class _ActuatorFault(_Strict):
    leg: int = Field(ge=1, le=6)
    mode: Literal["stuck", "capped"]
    value: float
    start: float = Field(0.0, ge=0)
    stop: float | None = None


class _Disturbance(_Strict):
    start: float = Field(ge=0)
    stop: float
    force: Vec6

    @model_validator(mode="after")
    def _ordered(self):
        if not self.stop > self.start:
            raise ValueError(f"stop ({self.stop}) must be after start ({self.start})")
        return self


class _Controller(_Strict):
    name: SafeName
    type: Literal["tcac", "ac", "tpd", "pd", "pid"]
    LP1: Gain6 | None = None
    LP2: Gain6 | None = None
    LP: Gain6 | None = None
    LD: Gain6 | None = None
    KP1: Gain6 | None = None
    KP2: Gain6 | None = None
    KP: Gain6 | None = None
    KD: Gain6 | None = None
    alpha: float | None = None
    Gamma: Gain3 | None = None
    epsilon: float | None = None
    phi_min: Vec3 | None = None
    phi_max: Vec3 | None = None
    phi0: Vec3 | None = None
    Kp: float | None = None
    Ki: float | None = None
    Kd: float | None = None


class _ScenarioFile(_Strict):
    name: SafeName = "scenario"
    plant: _Plant
    task: _Task
    simulation: _Simulation = _Simulation()
    sensor: _Sensor = _Sensor()
    disturbance: list[_Disturbance] = []
    actuator_fault: list[_ActuatorFault] = []
    controller: list[_Controller] = Field(min_length=1)


# Keys each controller type accepts, and what the others mean for it.
_REQUIRED = {
    "tcac": ("LP1", "LP2", "LD", "alpha", "Gamma", "epsilon", "phi_min", "phi_max"),
    "ac": ("LP", "LD", "Gamma", "epsilon", "phi_min", "phi_max"),
    "tpd": ("LP1", "LP2", "LD", "alpha"),
    "pd": ("KP", "KD"),
    "pid": (),
}
_OPTIONAL = {
    "tcac": ("KP1", "KP2", "KD", "phi0"),
    "ac": ("KP", "KD", "phi0"),
    "tpd": ("KP1", "KP2", "KD"),
    "pd": (),
    "pid": ("Kp", "Ki", "Kd"),
}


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
        if self.type not in _REQUIRED:
            raise ValidationError("controller.type", self.type, f"one of {', '.join(_REQUIRED)}")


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

    def __post_init__(self):
        # Cheap structural checks, so that dataclasses.replace cannot build what a file could not.
        # (Poses and time windows are checked against the platform and the run by scenario_from_dict.)
        src, set_ = self.source, lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 (frozen)
        check_name(self.name, "name", src)
        for key in ("model", "plant"):
            if not isinstance(getattr(self, key), Platform):
                raise ValidationError(key, getattr(self, key), "a Platform", src)
        T = _number("task.duration", self.duration, src, low=0.0)
        Tc = _number("task.control_period", self.control_period, src, low=0.0)
        set_("max_rows", None if self.max_rows is None else
             _count("simulation.max_rows", self.max_rows, src, 1, _physical_memory() // ROW_BYTES))
        _check_timing(T, Tc, self.max_rows, src)
        set_("duration", T)
        set_("control_period", Tc)
        set_("force_limit", _number("task.force_limit", self.force_limit, src, low=0.0))
        for key in ("q0", "qd"):
            set_(key, _vector(f"task.{key}", getattr(self, key), src))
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
        set_("atol", _number("simulation.atol", self.atol, src, low=0.0))
        set_("singular_cond", _number("simulation.singular_cond", self.singular_cond, src, low=1.0))
        set_("stop_error", _number("simulation.stop_error", self.stop_error, src, low=0.0, finite=False))
        set_("seed", _count("sensor.seed", self.seed, src, 0, MAX_SEED))
        set_("stale_periods", _count("sensor.stale_periods", self.stale_periods, src, 0, MAX_STALE_PERIODS))
        if self.stale_start is not None:
            set_("stale_start", _number("sensor.stale_start", self.stale_start, src, low=0.0, closed=True))

    @property
    def n_steps(self) -> int:
        """Number of control periods in the run."""
        return int(round(self.duration / self.control_period))

    def controller(self, name: str) -> ControllerSpec:
        for spec in self.controllers:
            if spec.name == name:
                return spec
        names = [c.name for c in self.controllers]
        raise ValidationError("controller", name, f"one of {names}", self.source)

    def without_disturbances(self) -> "Scenario":
        from dataclasses import replace
        return replace(self, disturbances=())


def _check_timing(T: float, Tc: float, max_rows: int | None, source: str | None) -> None:
    """The run's length: at least one period, a whole number of them, and rows within the budget.

    Floating-point division never raises, so ``T / Tc`` is safe even for 1e308 / 1e-300 (inf); the
    budget is checked before anything rounds it to an integer or allocates.
    """
    budget = default_max_rows() if max_rows is None else max_rows
    rows = T / Tc + 2  # simulate keeps n + 2 rows
    if not rows <= budget:
        where = "simulation.max_rows" if max_rows is not None else (
            f"the default: 1/4 of physical memory at {ROW_BYTES} B a row; raise it with [simulation] max_rows")
        raise ValidationError("task.duration", T, f"a run within the row budget: task.duration / task.control_period = "
                              f"{T:g} / {Tc:g} s gives {rows:.4g} rows, more than {budget} ({where})", source)
    if Tc > T:
        raise ValidationError("task.control_period", Tc, f"at most task.duration = {T}", source)
    n = T / Tc
    if abs(n - round(n)) > 1e-9 * n:
        raise ValidationError("task.control_period", Tc, f"a divisor of task.duration = {T} (got {n:.6g} periods)", source)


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
    p, t = spec.params, spec.type
    if t == "pid":
        return LegPID(spec.name, **{k: p[k] for k in ("Kp", "Ki", "Kd") if k in p})
    if t == "pd":
        return LinearPD(spec.name, KP=p["KP"], KD=p["KD"])
    if t == "ac":  # (22): AC is the family (17) with LP2 = 0
        gains = dict(LP1=p["LP"], LP2=0.0, KP1=p.get("KP", 1.0), KP2=1.0, alpha=1.0)
    else:
        gains = dict(LP1=p["LP1"], LP2=p["LP2"], KP1=p.get("KP1", 1.0), KP2=p.get("KP2", 1.0), alpha=p["alpha"])
    adaptive = t != "tpd"
    gains.update(
        LD=p["LD"], KD=p.get("KD", 1.0),
        Gamma=p["Gamma"] if adaptive else 0.0,
        epsilon=p["epsilon"] if adaptive else 0.0,
        phi_min=p["phi_min"] if adaptive else [1.0, 1.0, 1.0],
        phi_max=p["phi_max"] if adaptive else [1.0, 1.0, 1.0],
    )
    gains["phi0"] = p.get("phi0", gains["phi_min"])
    return BoundedController(spec.name, BoundedGains(**gains), adaptive=adaptive, type=t)


def _check_controller_keys(c: _Controller, index: int, source: str | None) -> ControllerSpec:
    given = {k: v for k, v in c.model_dump().items() if v is not None and k not in ("name", "type")}
    key = f"controller[{index}]"
    for k in _REQUIRED[c.type]:
        if k not in given:
            raise ValidationError(f"{key}.{k}", "<missing>", f"required for type {c.type!r}", source)
    allowed = set(_REQUIRED[c.type]) | set(_OPTIONAL[c.type])
    for k in given:
        if k not in allowed:
            raise ValidationError(f"{key}.{k}", given[k], f"not a gain of type {c.type!r}; "
                                  f"allowed: {', '.join(sorted(allowed)) or 'none'}", source)
    spec = ControllerSpec(c.name, c.type, given)
    try:
        build_controller(spec)
    except ValidationError as err:
        raise ValidationError(f"{key}.{err.field}", err.value, err.allowed, source) from None
    return spec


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


def _check_pose(platform: Platform, q: np.ndarray, key: str, singular_cond: float, source: str | None) -> None:
    """A start or target pose must be reachable: legs inside the stroke, J far from singular."""
    from ..kinematics import leg_lengths, singularity_measures
    if abs(np.cos(q[3])) < 1e-6:
        raise ValidationError(key, q.tolist(), "beta away from +-pi/2 (the Euler-angle singularity)", source)
    with np.errstate(all="ignore"):  # a wild pose overflows: say so below, not as a warning
        L = leg_lengths(platform, q)
    if not np.all(np.isfinite(L)):
        raise ValidationError(key, q.tolist(), "a pose with finite leg lengths", source)
    if platform.stroke is not None and (np.any(L < platform.stroke[0]) or np.any(L > platform.stroke[1])):
        raise ValidationError(key, q.tolist(), f"a pose whose leg lengths {np.round(L, 4).tolist()} lie within the "
                              f"stroke {list(platform.stroke)} m", source)
    try:
        with np.errstate(all="ignore"):
            cond = singularity_measures(platform, q).cond
    except np.linalg.LinAlgError:
        cond = np.inf
    if not cond < singular_cond:
        raise ValidationError(key, q.tolist(), f"a pose away from singularities: cond(J) = {cond:.3g} >= "
                              f"simulation.singular_cond = {singular_cond:.3g}", source)


def scenario_from_dict(data: dict[str, Any], source: str | None = None, base_dir: Path | None = None) -> Scenario:
    """Validate a parsed scenario mapping. Errors are :class:`ValidationError` naming the key."""
    try:
        f = _ScenarioFile.model_validate(data)
    except PydanticValidationError as err:
        raise_from_pydantic(err, _ScenarioFile, source)
    # First the run's length: cheap, and what the rest (and any allocation) relies on.
    _check_timing(f.task.duration, f.task.control_period, f.simulation.max_rows, source)
    from ..presets import by_name
    try:
        if f.plant.preset is not None:
            model = by_name(f.plant.preset)
        else:
            path = Path(f.plant.file)
            path = path if path.is_absolute() or base_dir is None else base_dir / path
            if source is not None and _same_file(path, Path(source)):
                raise ValidationError("file", f.plant.file, "a platform file, not this scenario file itself")
            model = load_platform(path)
    except ValidationError as err:
        field = "file" if err.field == "path" else err.field  # the file itself, as the scenario names it
        raise ValidationError(f"plant.{field}", err.value, err.allowed, source) from None
    model = model.with_masses(f.plant.m_top, f.plant.m_lower, f.plant.m_upper)
    actual = f.plant.actual or _Masses()
    plant = model.with_masses(actual.m_top, actual.m_lower, actual.m_upper)

    T, Tc = f.task.duration, f.task.control_period
    for i, d in enumerate(f.disturbance):
        if d.start >= T:
            raise ValidationError(f"disturbance[{i}].start", d.start, f"before the end of the run ({T} s)", source)
    names = [c.name for c in f.controller]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise ValidationError("controller.name", sorted(dup)[0], "unique controller names", source)
    specs = tuple(_check_controller_keys(c, i, source) for i, c in enumerate(f.controller))
    for key in ("q0", "qd"):
        _check_pose(plant, np.array(getattr(f.task, key)), f"task.{key}", f.simulation.singular_cond, source)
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
        q0=np.array(f.task.q0), qd=np.array(f.task.qd), duration=T, control_period=Tc,
        force_limit=f.task.force_limit or model.force_limit,
        disturbances=tuple(Disturbance(d.start, d.stop, np.array(d.force)) for d in f.disturbance),
        controllers=specs, integrator=f.simulation.integrator, substeps=f.simulation.substeps,
        rtol=f.simulation.rtol, atol=f.simulation.atol, singular_cond=f.simulation.singular_cond,
        stop_error=f.simulation.stop_error or np.inf,
        noise_q=noise("noise_q", f.sensor.noise_q), noise_qdot=noise("noise_qdot", f.sensor.noise_qdot),
        seed=f.sensor.seed, source=source, measure=f.sensor.measure,
        bias_q=noise("bias_q", f.sensor.bias_q), bias_qdot=noise("bias_qdot", f.sensor.bias_qdot),
        stale_start=f.sensor.stale_start, stale_periods=f.sensor.stale_periods, actuator_faults=faults, engine=f.plant.engine,
        max_rows=f.simulation.max_rows,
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
    """Read and validate a scenario TOML file.

    Raises
    ------
    ValidationError
        Naming the file, the key, the value and what is allowed.
    """
    path = Path(path)
    return scenario_from_dict(read_toml(path, "scenario"), source=str(path), base_dir=path.parent)
