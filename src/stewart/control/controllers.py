"""Controllers with one small interface: ``reset``, then ``step(t, q, qdot) -> tau``.

The internal state (``phi_hat``, or the PID integrator) is an attribute, time-stamped by ``t``.
Each controller also describes itself to the compiled closed loop by :meth:`Controller.kernel_spec`
(a kind code, a flat parameter array and a flat state array) and :meth:`Controller.reference_rows`
(what it needs of the reference at each sample), so that a whole run can stay in compiled code;
``step`` is the readable NumPy version that the tests hold the loop to.

Tracking: ``reset(..., reference=r)`` with a :class:`stewart.trajectory.Reference` makes the laws
use e = q - q_d(t_k) and e' = q' - q_d'(t_k); ``feedforward = "reference"`` adds
``M(q_d) q_d'' + C(q_d, q_d') q_d'`` from the controller's model (:mod:`.tracking`). Without a
reference (or with a set point) every law is its regulator exactly.

Available types (scenario ``type``): ``tcac``, ``ac``, ``pd`` (PD with exact gravity compensation),
``tpd`` (the terminal PD with gravity compensation of ref. [23]) and ``pid`` (the MathWorks demo's
per-leg PID on leg lengths).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._internal.names import check_name
from ..dynamics import gravity, gravity_regressor
from ..errors import ValidationError
from ..kinematics import jacobian, leg_lengths
from ..platform import Platform
from .gains import BoundedGains, diagonal, real
from .laws import adaptive_rate, bounded_wrench, lift_to_legs, project_step
from .tracking import base_rows, feedforward, feedforward_rows, filter_step, filtered_rates, leg_rows

FEEDFORWARD = ("none", "reference")
PID_RATES = ("analytic", "filtered")
#: The MathWorks demo's derivative filter: a s / (s + a) [rad/s].
DEMO_FILTER = 15.0

# the KIND_* codes are this module's __getattr__'s (below)
__all__ = ["Controller", "BoundedController", "LegPID", "LinearPD", "KIND_BOUNDED", "KIND_PID",  # noqa: F822
           "KIND_LINEAR_PD"]

#: The compiled kind codes, re-exported on first use. They and the parameter layouts live beside
#: the kernels that read them (:mod:`stewart._jit.control_law`: numba freezes module constants into
#: its cached code), and importing them loads numba, which building and checking a controller
#: does not need: only ``kernel_spec`` and ``reference_rows`` import them.
_COMPILED_KINDS = ("KIND_BOUNDED", "KIND_PID", "KIND_LINEAR_PD")


def __getattr__(name: str):
    if name in _COMPILED_KINDS:
        from .._jit import control_law
        value = getattr(control_law, name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class Controller:
    """Base class. Subclasses set ``name`` and implement ``reset``, ``step`` and ``kernel_spec``."""

    # Set by each subclass: name (the scenario's label), type (tcac, ac, ...), t (the time stamp
    # of the internal state: the time up to which the state has been advanced).
    name: str
    type: str
    t: float

    @property
    def phi_hat(self) -> np.ndarray:
        """Current gravity-parameter estimate, shape (3,) [kg] (the model's masses if not adaptive)."""
        return self._phi_hat.copy()

    def reset(self, platform: Platform, q0, qd, control_period: float, reference=None) -> None:  # pragma: no cover
        """Start a run at q0 toward the set point qd, or along ``reference`` (a
        :class:`stewart.trajectory.Reference`; then qd is q_d(0))."""
        raise NotImplementedError

    def step(self, t: float, q, qdot) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    def kernel_spec(self) -> tuple[int, np.ndarray, np.ndarray]:  # pragma: no cover
        raise NotImplementedError

    def _start(self, platform: Platform, qd, control_period: float, reference) -> None:
        """What every built-in controller keeps at reset."""
        self.platform, self.control_period, self.t = platform, float(control_period), 0.0
        self.qd = np.asarray(qd, dtype=float).copy()
        self.reference = None if reference is None or getattr(reference, "constant", False) else reference

    def _reference_at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q_d, q_d', q_d'' at t, each (6,)."""
        if self.reference is None:
            return self.qd, np.zeros(6), np.zeros(6)
        # compute, not evaluate: t is the loop's own sample time, and evaluate's checks of a
        # user's times cost more than the reference itself
        qd, qd_dot, qd_ddot = self.reference.compute(np.array([t]))
        return qd[0], qd_dot[0], qd_ddot[0]

    def _feedforward(self, qd, qd_dot, qd_ddot) -> np.ndarray:
        if getattr(self, "feedforward", "none") == "reference" and self.reference is not None:
            return feedforward(self.platform, qd, qd_dot, qd_ddot)
        return np.zeros(6)

    def reference_rows(self, qd: np.ndarray, qd_dot: np.ndarray, qd_ddot: np.ndarray) -> np.ndarray:
        """The reference rows the compiled law reads at each sample, shape (rows, 5, 6), from the
        reference sampled at every t_k (each (rows, 6)): q_d, q_d' and, with ``feedforward =
        "reference"``, the feedforward wrench."""
        REF = base_rows(qd, qd_dot)
        if getattr(self, "feedforward", "none") == "reference" and self.reference is not None:
            from .._jit.control_law import REF_FF
            from .._jit.kernels import pack
            REF[:, REF_FF] = feedforward_rows(pack(self.platform), qd, qd_dot, qd_ddot)
        return REF


@dataclass
class BoundedController(Controller):
    """TCAC (17), AC (22) lifted by J^-T, or the terminal PD of [23] (``adaptive=False``: known G).

    Parameters
    ----------
    name : str
    gains : BoundedGains
    adaptive : bool
        True: gravity through ``Y phi_hat`` with the adaptive law (19)-(21). False: the model's exact
        ``G(q)`` (``phi_hat`` stays at the model's masses).
    type : str
        Label ("tcac", "ac" or "tpd").
    feedforward : {"none", "reference"}
        ``"reference"`` adds ``M(q_d) q_d'' + C(q_d, q_d') q_d'`` to the bracket when tracking.
    """

    name: str
    gains: BoundedGains
    adaptive: bool = True
    type: str = "tcac"
    feedforward: str = "none"
    t: float = field(default=0.0, init=False)

    def __post_init__(self):
        check_name(self.name, "name")
        if not isinstance(self.gains, BoundedGains):
            raise ValidationError("gains", self.gains, "a BoundedGains")
        _choice("feedforward", self.feedforward, FEEDFORWARD)

    def bound_gains(self, platform: Platform) -> BoundedGains:
        """The gains whose ``phi_max`` bounds the gravity term this law commands, for the force
        bounds (39) and row-wise: ``phi_max`` itself for the adaptive laws (the projection keeps
        ``phi_hat`` below it), the model's masses for the terminal PD (it uses the known G)."""
        if self.adaptive:
            return self.gains
        from dataclasses import replace
        phi = np.asarray(platform.phi, dtype=float)
        return replace(self.gains, phi_min=phi, phi_max=phi, phi0=phi)

    def reset(self, platform: Platform, q0, qd, control_period: float, reference=None) -> None:
        self._start(platform, qd, control_period, reference)
        self._phi_hat = self.gains.phi0.copy() if self.adaptive else platform.phi.copy()

    def step(self, t: float, q, qdot) -> np.ndarray:
        """Leg forces at sample t (before the actuator clip); advances phi_hat to t + T_c."""
        q, qdot = np.asarray(q, dtype=float), np.asarray(qdot, dtype=float)
        qd, qd_dot, qd_ddot = self._reference_at(t)
        e, e_dot = q - qd, qdot - qd_dot  # (16), along the reference
        Y = gravity_regressor(self.platform, q)
        w = bounded_wrench(Y, self._phi_hat, e, e_dot, self.gains) + self._feedforward(qd, qd_dot, qd_ddot)
        tau = lift_to_legs(jacobian(self.platform, q), w)
        if self.adaptive:
            rate = adaptive_rate(Y, e, e_dot, self.gains)
            self._phi_hat = project_step(self._phi_hat, rate, self.control_period, self.gains)
        self.t = t + self.control_period
        return tau

    def kernel_spec(self):
        from .._jit.control_law import BOUNDED_LAYOUT, KIND_BOUNDED, pack_params
        g = self.gains
        params = pack_params(BOUNDED_LAYOUT, LP1=g.LP1, LP2=g.LP2, LD=g.LD, KP1=g.KP1, KP2=g.KP2, KD=g.KD,
                             alpha=g.alpha, epsilon=g.epsilon, Gamma=g.Gamma, phi_min=g.phi_min, phi_max=g.phi_max,
                             adaptive=1.0 if self.adaptive else 0.0)
        return KIND_BOUNDED, params, self._phi_hat.copy()


@dataclass
class LinearPD(Controller):
    """PD with exact gravity compensation: ``tau = J^-T [G(q) + ff - KP e - KD e']``.

    Parameters
    ----------
    KP : array_like, shape (6,) or scalar [N/m, N m/rad]
    KD : array_like, shape (6,) or scalar [N s/m, N m s/rad]
    feedforward : {"none", "reference"}
    """

    name: str
    KP: np.ndarray
    KD: np.ndarray
    type: str = "pd"
    feedforward: str = "none"
    t: float = field(default=0.0, init=False)

    def __post_init__(self):
        check_name(self.name, "name")
        self.KP = diagonal("KP", self.KP, 6)
        self.KD = diagonal("KD", self.KD, 6)
        _choice("feedforward", self.feedforward, FEEDFORWARD)

    def reset(self, platform: Platform, q0, qd, control_period: float, reference=None) -> None:
        self._start(platform, qd, control_period, reference)
        self._phi_hat = platform.phi.copy()

    def step(self, t: float, q, qdot) -> np.ndarray:
        q, qdot = np.asarray(q, dtype=float), np.asarray(qdot, dtype=float)
        qd, qd_dot, qd_ddot = self._reference_at(t)
        w = (gravity(self.platform, q) + self._feedforward(qd, qd_dot, qd_ddot)
             - self.KP * (q - qd) - self.KD * (qdot - qd_dot))
        self.t = t + self.control_period
        return lift_to_legs(jacobian(self.platform, q), w)

    def kernel_spec(self):
        from .._jit.control_law import KIND_LINEAR_PD, PD_LAYOUT, pack_params
        return KIND_LINEAR_PD, pack_params(PD_LAYOUT, KP=self.KP, KD=self.KD), self._phi_hat.copy()


@dataclass
class LegPID(Controller):
    """The MathWorks demo's PID on each leg's length:
    ``tau_i = Kp e_i + Ki int e_i + Kd e_i'`` with ``e_i = L_d,i(t) - L_i`` (``L_d = L(q_d(t))``)
    and ``e_i' = L_d,i'(t) - L_i'``.

    The integrator is preloaded so that at t = 0 it supplies the leg forces that hold the platform
    still at q(0) (each leg's share of gravity), ``J(q0)^-T G(q0)``, which needs ``Ki > 0``.

    Parameters
    ----------
    Kp : float [N/m], >= 0
    Ki : float [N/(m s)], > 0
    Kd : float [N s/m], >= 0
    rate : {"analytic", "filtered"}
        The reference rate L_d': ``J(q_d) q_d'``, or the demo's filtered derivative
        ``15 s / (s + 15)`` of the sampled L_d (:mod:`.tracking`).
    """

    name: str
    Kp: float = 4e6
    Ki: float = 1e6
    Kd: float = 1e4
    type: str = "pid"
    rate: str = "analytic"
    t: float = field(default=0.0, init=False)

    def __post_init__(self):
        check_name(self.name, "name")
        for key in ("Kp", "Ki", "Kd"):
            value = real(key, getattr(self, key))
            # Ki divides the integrator preload; negative Kp or Kd would push the legs away
            if not (np.isfinite(value) and (value > 0 if key == "Ki" else value >= 0)):
                raise ValidationError(key, getattr(self, key), "a finite number " + ("> 0 (the integrator preload "
                                      "divides by it)" if key == "Ki" else ">= 0"))
            setattr(self, key, value)
        _choice("rate", self.rate, PID_RATES)

    def reset(self, platform: Platform, q0, qd, control_period: float, reference=None) -> None:
        self._start(platform, qd, control_period, reference)
        self.L_d = leg_lengths(platform, qd)
        self._z = self.L_d.copy()  # the rate filter's state, at rest on the reference
        self._L_prev = None  # L_d at the previous sample
        self._phi_hat = platform.phi.copy()
        hold = lift_to_legs(jacobian(platform, q0), gravity(platform, q0))
        self.integral = hold / self.Ki  # [m s]

    def _legs_reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """L_d(t) and its rate; the rate filter is advanced from the previous sample to t."""
        qd, qd_dot, _ = self._reference_at(t)
        L_d = leg_lengths(self.platform, qd)
        if self.rate == "analytic":
            return L_d, jacobian(self.platform, qd) @ qd_dot
        if self._L_prev is not None:  # no look-ahead: the reference is never asked past the run
            self._z = filter_step(self._z, self._L_prev, L_d, self.control_period, DEMO_FILTER)
        self._L_prev = L_d
        return L_d, DEMO_FILTER * (L_d - self._z)

    def step(self, t: float, q, qdot) -> np.ndarray:
        q, qdot = np.asarray(q, dtype=float), np.asarray(qdot, dtype=float)
        L_d, L_d_dot = self._legs_reference(t)
        e = L_d - leg_lengths(self.platform, q)
        e_dot = L_d_dot - jacobian(self.platform, q) @ qdot
        tau = self.Kp * e + self.Ki * self.integral + self.Kd * e_dot
        self.integral = self.integral + self.control_period * e  # forward Euler on the sample, like the force
        self.t = t + self.control_period
        return tau

    def reference_rows(self, qd, qd_dot, qd_ddot):
        from .._jit.control_law import REF_LD, REF_LD_DOT
        from .._jit.kernels import pack
        REF = super().reference_rows(qd, qd_dot, qd_ddot)
        if self.reference is None:  # a set point: the legs' reference is constant
            REF[:, REF_LD] = self.L_d
            return REF
        REF[:, REF_LD], REF[:, REF_LD_DOT] = leg_rows(pack(self.platform), qd, qd_dot)
        if self.rate == "filtered":
            REF[:, REF_LD_DOT] = filtered_rates(REF[:, REF_LD], self.control_period, DEMO_FILTER)
        return REF

    def kernel_spec(self):
        from .._jit.control_law import KIND_PID, PID_LAYOUT, pack_params
        params = pack_params(PID_LAYOUT, Kp=self.Kp, Ki=self.Ki, Kd=self.Kd)
        return KIND_PID, params, np.concatenate([self._phi_hat, self.integral])


def _choice(key: str, value, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ValidationError(key, value, f"one of {', '.join(repr(a) for a in allowed)}")
