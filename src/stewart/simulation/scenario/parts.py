"""The frozen parts a :class:`~stewart.simulation.Scenario` is made of, each validated once, in its
own ``__post_init__``: the task and its reference, the sensor, the actuators (with their faults),
a disturbance window, the integration and the stops.

A part checks what it holds by itself (a number's range, six finite numbers, one of a few words);
what two parts decide together (the run's length against the row budget) is the Scenario's, and
what needs the platform or the run's windows is the loader's (:mod:`.consistency`). Errors name
the scenario file's key (``sensor.noise_q``), so a part built in Python reads like a file.

The sensor, the actuators and the stops are also groups of the compiled loop's inputs
(:mod:`stewart._jit.loop_types`): each part lays itself out as its group, per sample where it
varies with time (:meth:`Sensor.for_loop`, :meth:`Actuators.for_loop`, :meth:`Stops.for_loop`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...errors import ValidationError
from ..targets import check_stroke
from .values import (
    MAX_SEED,
    MAX_STALE_PERIODS,
    MIN_ATOL,
    MIN_RTOL,
    ROW_BYTES,
    at_most,
    choice,
    count,
    equal,
    number,
    physical_memory,
    real,
    six,
    vector,
)

__all__ = ["Task", "Sensor", "Actuators", "ActuatorFault", "Disturbance", "Integration", "Stops", "NOISE_DISTRIBUTIONS"]

#: The sensor noise's distributions (``sensor.noise_distribution``); the first is the default.
NOISE_DISTRIBUTIONS = ("gaussian", "uniform")


def _zeros() -> np.ndarray:
    return np.zeros(6)


def _setter(part):
    """Set a field of a frozen part from its own ``__post_init__`` (the checked, converted value)."""
    return lambda key, value: object.__setattr__(part, key, value)


class _Value:
    """A part is a value: two parts are equal when their fields are (arrays compared element by
    element), so that a scenario derived by ``replace`` compares equal part by part where nothing
    changed. Parts hold arrays, so they are not hashable."""

    __hash__ = None  # type: ignore[assignment]

    def __eq__(self, other) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return all(equal(getattr(self, f), getattr(other, f)) for f in self.__dataclass_fields__)  # type: ignore[attr-defined]


@dataclass(frozen=True, eq=False)
class Task(_Value):
    """Where the platform starts, what it must reach or follow, and for how long (``[task]``).

    Attributes
    ----------
    q0 : ndarray, shape (6,) [m, rad]
        The start pose.
    qd : ndarray, shape (6,) [m, rad]
        The set point; with a reference, q_d(0).
    duration : float [s]
        Length of the run (a whole number of control periods: the Scenario checks it).
    control_period : float [s]
        Sampling period T_c of the controllers.
    reference : stewart.trajectory.Reference or None
        The trajectory to track; None: the set point ``qd``.
    qdot0 : ndarray, shape (6,) [m/s, rad/s]
        The start velocity q'(0).
    tolerance : ndarray, shape (6,) [m, rad], or None
        Settling tolerance per axis; None: from the maneuver.
    transient : float [s]
        Tracking metrics leave out t < transient.
    tool_point : ndarray, shape (3,) [m], or None
        The point fixed on the top whose poses ``[task]`` gave (q0, qd and the reference here are already
        the top's, :mod:`stewart.trajectory.tool`); None: the top's own reference point.
    """

    q0: np.ndarray
    qd: np.ndarray
    duration: float
    control_period: float
    reference: Any = None
    qdot0: np.ndarray = field(default_factory=_zeros)
    tolerance: np.ndarray | None = None
    transient: float = 0.0
    tool_point: np.ndarray | None = None

    def __post_init__(self):
        set_ = _setter(self)
        if self.tool_point is not None:
            from ...trajectory.tool import check_point
            set_("tool_point", check_point(self.tool_point))
        set_("duration", number("task.duration", self.duration, low=0.0))
        set_("control_period", number("task.control_period", self.control_period, low=0.0))
        for key in ("q0", "qd", "qdot0"):
            set_(key, vector(f"task.{key}", getattr(self, key)))
        if self.tolerance is not None:
            tol = vector("task.tolerance", self.tolerance, nonnegative=True)
            if np.any(tol <= 0):
                raise ValidationError("task.tolerance", tol.tolist(), "six tolerances > 0 [m, rad]")
            set_("tolerance", tol)
        set_("transient", number("task.transient", self.transient, low=0.0, closed=True))
        if self.reference is not None and not callable(getattr(self.reference, "evaluate", None)):
            raise ValidationError("task.reference", self.reference, "a stewart.trajectory.Reference")
        _check_sampling(self.reference, self.control_period)

    @property
    def n_steps(self) -> int:
        """Number of control periods in the run."""
        return int(round(self.duration / self.control_period))

    @property
    def tracking(self) -> bool:
        """True when the run follows a reference that moves (not a set point)."""
        return self.reference is not None and not getattr(self.reference, "constant", False)

    @property
    def reference_description(self) -> dict:
        """What the run's reference is, JSON-ready (for metadata)."""
        if self.reference is None:
            return {"type": "setpoint", "qd": self.qd.tolist()}
        return self.reference.describe()


def _check_sampling(reference, control_period: float) -> None:
    """The reference's frequencies below the sampling's Nyquist limit (``Reference.check_sampling``)."""
    check = getattr(reference, "check_sampling", None)
    if not callable(check):
        return
    try:
        check(control_period)
    except ValidationError as err:  # the type names its own key ("omega"): name the scenario's
        key = err.field if err.field.startswith("task.") else f"task.reference.{err.field}"
        raise ValidationError(key, err.value, err.allowed) from None


@dataclass(frozen=True, eq=False)
class Sensor(_Value):
    """What the controllers measure (``[sensor]``): noise and bias are one number or six.

    Attributes
    ----------
    measure : {"pose", "legs"}
        ``"pose"``: q, q' measured; ``"legs"``: L, L' measured, q by forward kinematics.
    noise_q, noise_qdot : ndarray, shape (6,)
        The seeded additive noise [m, rad], [m/s, rad/s] (legs: [m], [m/s]): standard deviations
        (``noise_distribution = "gaussian"``) or amplitudes a, each sample's noise uniform on [-a, a]
        (``"uniform"``).
    bias_q, bias_qdot : ndarray, shape (6,)
        Constant offsets, same units.
    seed : int
        Seed of the noise.
    stale_start : float [s] or None
        From this time the sensor repeats one sample ...
    stale_periods : int
        ... for this many control periods.
    noise_distribution : {"gaussian", "uniform"}
        The noise's distribution; Gaussian noise is unbounded, uniform noise stays within its amplitude.
    """

    measure: str = "pose"
    noise_q: np.ndarray = field(default_factory=_zeros)
    noise_qdot: np.ndarray = field(default_factory=_zeros)
    bias_q: np.ndarray = field(default_factory=_zeros)
    bias_qdot: np.ndarray = field(default_factory=_zeros)
    seed: int = 0
    stale_start: float | None = None
    stale_periods: int = 0
    noise_distribution: str = "gaussian"

    def __post_init__(self):
        set_ = _setter(self)
        choice("sensor.measure", self.measure, ("pose", "legs"))
        choice("sensor.noise_distribution", self.noise_distribution, NOISE_DISTRIBUTIONS)
        for key in ("noise_q", "noise_qdot"):
            what = "standard deviations" if self.noise_distribution == "gaussian" else "amplitudes"
            set_(key, six(f"sensor.{key}", getattr(self, key), what, nonnegative=True))
        for key in ("bias_q", "bias_qdot"):
            set_(key, six(f"sensor.{key}", getattr(self, key), "offsets"))
        set_("seed", count("sensor.seed", self.seed, 0, MAX_SEED))
        set_("stale_periods", count("sensor.stale_periods", self.stale_periods, 0, MAX_STALE_PERIODS))
        if self.stale_start is not None:
            set_("stale_start", number("sensor.stale_start", self.stale_start, low=0.0, closed=True))

    def for_loop(self, rows: int, control_period: float):
        """The loop's :class:`stewart._jit.loop_types.Sensor` for a run of ``rows`` samples.

        ``noise`` (rows, 12) is the seeded noise plus the bias on [q, q'] (legs: [L, L']): Gaussian with
        the deviations ``noise_q``, ``noise_qdot``, or uniform on ``[-a, a]`` with those amplitudes;
        ``SRC`` (rows,) the sample each row reports (its own, or the stale one).
        """
        from ..._jit.loop_types import Sensor as LoopSensor

        sigma = np.concatenate([self.noise_q, self.noise_qdot])
        bias = np.concatenate([self.bias_q, self.bias_qdot])
        if not np.any(sigma > 0):
            noise = np.zeros((rows, 12)) + bias
        elif self.noise_distribution == "uniform":
            # u in [-1, 1) and a >= 0: the rounded product u a stays in [-a, a] (rounding is monotone, 1 a = a)
            noise = np.random.default_rng(self.seed).uniform(-1.0, 1.0, (rows, 12)) * sigma + bias
        else:
            noise = np.random.default_rng(self.seed).standard_normal((rows, 12)) * sigma + bias
        src = np.arange(rows, dtype=np.int64)
        if self.stale_start is not None and self.stale_periods > 0:
            k0 = int(np.ceil(self.stale_start / control_period - 1e-9))
            src[k0 : k0 + self.stale_periods] = k0
        return LoopSensor(noise, src, self.measure == "legs")


@dataclass(frozen=True)
class ActuatorFault:
    """Leg ``leg`` (1-6) is ``stuck`` at ``value`` [N], or ``capped`` at ``|tau| <= value``, for
    ``start <= t < stop`` [s] (``stop`` may be inf: to the end of the run). Its value against the
    actuator limit is checked by the :class:`Actuators` that hold it."""

    leg: int
    mode: str
    value: float  #: [N]
    start: float  #: [s]
    stop: float  #: [s]

    def __post_init__(self):
        set_ = _setter(self)
        set_("leg", count("actuator_fault.leg", self.leg, 1, 6))
        choice("actuator_fault.mode", self.mode, ("stuck", "capped"))
        value = real("actuator_fault.value", self.value)
        if not np.isfinite(value):
            raise ValidationError("actuator_fault.value", self.value, "a finite force [N]")
        set_("value", value)
        set_("start", number("actuator_fault.start", self.start, low=0.0, closed=True))
        stop = real("actuator_fault.stop", self.stop)  # inf: to the end of the run
        if not stop > self.start:
            raise ValidationError("actuator_fault.start", self.start, f"a window start < stop = {stop}")
        set_("stop", stop)


@dataclass(frozen=True, eq=False)
class Actuators(_Value):
    """The actuators (``[actuator]``, ``task.force_limit`` and ``[[actuator_fault]]``).

    Attributes
    ----------
    force_limit : float [N]
        The limit every applied force is clipped to (part of the model).
    bandwidth : float [Hz] or None
        First-order lag of the delivered force; None: none.
    rate_limit : float [N/s]
        Limit on the force's rate; inf: none.
    stroke_limits : (float, float) [m] or None
        The legs' end-stops [L_min, L_max]; None: the plant's stroke.
    faults : tuple of ActuatorFault
        Legs stuck or capped, each within the limit.
    speed_limit : float [m/s] or None
        The legs' speed limit |L'_i|; None: the plant's, if any.
    """

    force_limit: float
    bandwidth: float | None = None
    rate_limit: float = np.inf
    stroke_limits: tuple[float, float] | None = None
    faults: tuple[ActuatorFault, ...] = ()
    speed_limit: float | None = None

    def __post_init__(self):
        set_ = _setter(self)
        limit = number("task.force_limit", self.force_limit, low=0.0)
        set_("force_limit", limit)
        # the numbers as a file can hold them (the pydantic bounds of [actuator])
        if self.bandwidth is not None:
            set_("bandwidth", at_most("actuator.bandwidth", number("actuator.bandwidth", self.bandwidth, low=0.0)))
        rate = number("actuator.rate_limit", self.rate_limit, low=0.0, finite=False)
        set_("rate_limit", rate if rate == np.inf else at_most("actuator.rate_limit", rate, "; inf: none"))
        if self.stroke_limits is not None:
            set_("stroke_limits", check_stroke(self.stroke_limits))
        if self.speed_limit is not None:
            set_("speed_limit", at_most("actuator.leg_speed_limit", number("actuator.leg_speed_limit",
                                                                            self.speed_limit, low=0.0)))
        if not (isinstance(self.faults, (tuple, list)) and all(isinstance(f, ActuatorFault) for f in self.faults)):
            raise ValidationError("actuator_fault", self.faults, "a tuple of ActuatorFault")
        for i, f in enumerate(self.faults):
            if f.mode == "stuck" and not abs(f.value) <= limit:
                raise ValidationError(
                    f"actuator_fault[{i}].value", f.value, f"a stuck force within the actuator limit +-{limit:g} N"
                )
            if f.mode == "capped" and not 0 <= f.value < limit:
                raise ValidationError(
                    f"actuator_fault[{i}].value", f.value, f"a cap in [0, {limit:g}) N (below the actuator limit)"
                )
        set_("faults", tuple(self.faults))

    @property
    def lag(self) -> float:
        """The lag's rate 2 pi bandwidth [1/s]; 0 without a lag."""
        return 0.0 if self.bandwidth is None else 2 * np.pi * self.bandwidth

    def for_loop(self, rows: int, control_period: float):
        """The loop's :class:`stewart._jit.loop_types.Actuators` for ``rows`` samples: the applied
        force's bounds per row and leg (the limit, with the faults folded in), the lag and the rate limit."""
        from ..._jit.loop_types import Actuators as LoopActuators

        lo = np.full((rows, 6), -self.force_limit)
        hi = np.full((rows, 6), self.force_limit)
        t = np.arange(rows) * control_period
        for f in self.faults:
            on = (t >= f.start - 1e-12) & (t < f.stop - 1e-12)
            i = f.leg - 1
            if f.mode == "stuck":
                lo[on, i] = hi[on, i] = f.value
            else:
                lo[on, i] = np.maximum(lo[on, i], -f.value)
                hi[on, i] = np.minimum(hi[on, i], f.value)
        return LoopActuators(lo, hi, float(self.lag), float(self.rate_limit))


@dataclass(frozen=True)
class Disturbance:
    """Force added to the actuators, after the clip, for ``start <= t < stop``."""

    start: float  #: [s]
    stop: float  #: [s]
    force: np.ndarray  #: (6,) [N]

    def __post_init__(self):
        start = number("disturbance.start", self.start, low=0.0, closed=True)
        stop = real("disturbance.stop", self.stop)
        if not stop > start:
            raise ValidationError("disturbance.stop", self.stop, f"a time after start ({start} s)")
        set_ = _setter(self)
        set_("start", start)
        set_("stop", stop)
        set_("force", vector("disturbance.force", self.force))


@dataclass(frozen=True, eq=False)
class Integration(_Value):
    """How the plant is integrated over each control interval (``[simulation]``, ``plant.engine``).

    Attributes
    ----------
    integrator : {"rk4", "dop853"}
        Fixed-step RK4, or scipy's DOP853 one interval at a time (the reference).
    substeps : int
        RK4 steps per control period, 1..1000.
    rtol, atol : float
        DOP853's tolerances (rtol in [MIN_RTOL, 1), atol in [MIN_ATOL, 1) [m, rad, m/s, rad/s]).
    engine : {"analytic", "mujoco"}
        The simulated plant: the task-space model or the MuJoCo multibody model.
    max_rows : int or None
        Row budget of a run; None: :func:`~stewart.simulation.scenario.default_max_rows`.
    """

    integrator: str = "rk4"
    substeps: int = 1
    rtol: float = 1e-10
    atol: float = 1e-12
    engine: str = "analytic"
    max_rows: int | None = None

    def __post_init__(self):
        set_ = _setter(self)
        choice("simulation.integrator", self.integrator, ("rk4", "dop853"))
        choice("plant.engine", self.engine, ("analytic", "mujoco"))
        set_("substeps", count("simulation.substeps", self.substeps, 1, 1000))
        set_("rtol", number("simulation.rtol", self.rtol, low=MIN_RTOL, high=1.0, closed=True))
        set_("atol", number("simulation.atol", self.atol, low=0.0, high=1.0))
        if not self.atol >= MIN_ATOL:
            raise ValidationError(
                "simulation.atol",
                self.atol,
                f"a tolerance in [{MIN_ATOL:g}, 1): below {MIN_ATOL:g}, "
                "DOP853's error estimate on a state near zero is rounding noise and its steps shrink "
                "without end",
            )
        if self.max_rows is not None:
            set_("max_rows", count("simulation.max_rows", self.max_rows, 1, physical_memory() // ROW_BYTES))


@dataclass(frozen=True, eq=False)
class Stops(_Value):
    """When a run stops early, besides the legs' end-stops (``[simulation]``).

    Attributes
    ----------
    singular_cond : float
        A sample whose cond_F(J) is above this stops the run (status singular).
    stop_error : float [m or rad]
        Stop when max |q - q_d| exceeds this; inf: never.
    """

    singular_cond: float = 1e6
    stop_error: float = np.inf

    def __post_init__(self):
        set_ = _setter(self)
        set_("singular_cond", number("simulation.singular_cond", self.singular_cond, low=1.0))
        set_("stop_error", number("simulation.stop_error", self.stop_error, low=0.0, finite=False))

    def for_loop(self, stroke: tuple[float, float] | None, speed_limit: float | None = None):
        """The loop's :class:`stewart._jit.loop_types.Stops`, with the legs' end-stops ``stroke`` [m]
        and speed limit ``speed_limit`` [m/s] (None: none)."""
        from ..._jit.loop_types import Stops as LoopStops

        L_min, L_max = stroke or (-np.inf, np.inf)
        Ldot_max = np.inf if speed_limit is None else float(speed_limit)
        return LoopStops(float(self.singular_cond), float(L_min), float(L_max), float(self.stop_error), Ldot_max)
