"""Controllers with one small interface: ``reset``, then ``step(t, q, qdot) -> tau``.

The internal state (``phi_hat``, or the PID integrator) is an attribute, time-stamped by ``t``.
Each controller also describes itself to the compiled closed loop by :meth:`Controller.kernel_spec`
(a kind code, a flat parameter array and a flat state array), so that a whole run can stay in
compiled code; ``step`` is the readable NumPy version that the tests hold the loop to.

Available types (scenario ``type``): ``tcac``, ``ac``, ``pd`` (PD with exact gravity compensation),
``tpd`` (the terminal PD with gravity compensation of ref. [23]) and ``pid`` (the MathWorks demo's
per-leg PID on leg lengths).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# the compiled kinds and their parameter layouts: one definition, beside the kernels that read them
from .._jit.control_law import (BOUNDED_LAYOUT, KIND_BOUNDED, KIND_LINEAR_PD, KIND_PID, PD_LAYOUT, PID_LAYOUT,
                                pack_params)
from ..dynamics import gravity, gravity_regressor
from ..errors import ValidationError
from ..kinematics import jacobian, leg_lengths
from ..names import check_name
from ..platform import Platform
from .gains import BoundedGains, diagonal, real
from .laws import adaptive_rate, bounded_wrench, lift_to_legs, project_step

__all__ = ["Controller", "BoundedController", "LegPID", "LinearPD", "KIND_BOUNDED", "KIND_PID",
           "KIND_LINEAR_PD"]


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

    def reset(self, platform: Platform, q0, qd, control_period: float) -> None:  # pragma: no cover
        raise NotImplementedError

    def step(self, t: float, q, qdot) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    def kernel_spec(self) -> tuple[int, np.ndarray, np.ndarray]:  # pragma: no cover
        raise NotImplementedError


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
    """

    name: str
    gains: BoundedGains
    adaptive: bool = True
    type: str = "tcac"
    t: float = field(default=0.0, init=False)

    def __post_init__(self):
        check_name(self.name, "name")
        if not isinstance(self.gains, BoundedGains):
            raise ValidationError("gains", self.gains, "a BoundedGains")

    def bound_gains(self, platform: Platform) -> BoundedGains:
        """The gains whose ``phi_max`` bounds the gravity term this law commands, for the force
        bounds (39) and row-wise: ``phi_max`` itself for the adaptive laws (the projection keeps
        ``phi_hat`` below it), the model's masses for the terminal PD (it uses the known G)."""
        if self.adaptive:
            return self.gains
        from dataclasses import replace
        phi = np.asarray(platform.phi, dtype=float)
        return replace(self.gains, phi_min=phi, phi_max=phi, phi0=phi)

    def reset(self, platform: Platform, q0, qd, control_period: float) -> None:
        self.platform = platform
        self.qd = np.asarray(qd, dtype=float).copy()
        self.dt = float(control_period)
        self.t = 0.0
        self._phi_hat = self.gains.phi0.copy() if self.adaptive else platform.phi.copy()

    def step(self, t: float, q, qdot) -> np.ndarray:
        """Leg forces at sample t (before the actuator clip); advances phi_hat to t + T_c."""
        q, qdot = np.asarray(q, dtype=float), np.asarray(qdot, dtype=float)
        dq = q - self.qd  # (16)
        Y = gravity_regressor(self.platform, q)
        tau = lift_to_legs(jacobian(self.platform, q), bounded_wrench(Y, self._phi_hat, dq, qdot, self.gains))
        if self.adaptive:
            self._phi_hat = project_step(self._phi_hat, adaptive_rate(Y, dq, qdot, self.gains), self.dt, self.gains)
        self.t = t + self.dt
        return tau

    def kernel_spec(self):
        g = self.gains
        params = pack_params(BOUNDED_LAYOUT, LP1=g.LP1, LP2=g.LP2, LD=g.LD, KP1=g.KP1, KP2=g.KP2, KD=g.KD,
                             alpha=g.alpha, epsilon=g.epsilon, Gamma=g.Gamma, phi_min=g.phi_min, phi_max=g.phi_max,
                             adaptive=1.0 if self.adaptive else 0.0)
        return KIND_BOUNDED, params, self._phi_hat.copy()


@dataclass
class LinearPD(Controller):
    """PD with exact gravity compensation: ``tau = J^-T [G(q) - KP dq - KD q']``.

    Parameters
    ----------
    KP : array_like, shape (6,) or scalar [N/m, N m/rad]
    KD : array_like, shape (6,) or scalar [N s/m, N m s/rad]
    """

    name: str
    KP: np.ndarray
    KD: np.ndarray
    type: str = "pd"
    t: float = field(default=0.0, init=False)

    def __post_init__(self):
        check_name(self.name, "name")
        self.KP = diagonal("KP", self.KP, 6)
        self.KD = diagonal("KD", self.KD, 6)

    def reset(self, platform: Platform, q0, qd, control_period: float) -> None:
        self.platform, self.qd, self.dt, self.t = platform, np.asarray(qd, dtype=float).copy(), float(control_period), 0.0
        self._phi_hat = platform.phi.copy()

    def step(self, t: float, q, qdot) -> np.ndarray:
        q, qdot = np.asarray(q, dtype=float), np.asarray(qdot, dtype=float)
        w = gravity(self.platform, q) - self.KP * (q - self.qd) - self.KD * qdot
        self.t = t + self.dt
        return lift_to_legs(jacobian(self.platform, q), w)

    def kernel_spec(self):
        return KIND_LINEAR_PD, pack_params(PD_LAYOUT, KP=self.KP, KD=self.KD), self._phi_hat.copy()


@dataclass
class LegPID(Controller):
    """The MathWorks demo's PID on each leg's length:
    ``tau_i = Kp e_i + Ki int e_i + Kd e_i'`` with ``e_i = L_d,i - L_i``, ``e_i' = -L_i'``.

    The integrator is preloaded so that at t = 0 it supplies the leg forces that hold the platform
    still at q(0) (each leg's share of gravity), ``J(q0)^-T G(q0)``, which needs ``Ki > 0``.

    Parameters
    ----------
    Kp : float [N/m], >= 0
    Ki : float [N/(m s)], > 0
    Kd : float [N s/m], >= 0
    """

    name: str
    Kp: float = 4e6
    Ki: float = 1e6
    Kd: float = 1e4
    type: str = "pid"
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

    def reset(self, platform: Platform, q0, qd, control_period: float) -> None:
        self.platform, self.dt, self.t = platform, float(control_period), 0.0
        self.L_d = leg_lengths(platform, qd)
        self._phi_hat = platform.phi.copy()
        hold = lift_to_legs(jacobian(platform, q0), gravity(platform, q0))
        self.integral = hold / self.Ki  # [m s]

    def step(self, t: float, q, qdot) -> np.ndarray:
        q, qdot = np.asarray(q, dtype=float), np.asarray(qdot, dtype=float)
        e = self.L_d - leg_lengths(self.platform, q)
        e_dot = -jacobian(self.platform, q) @ qdot
        tau = self.Kp * e + self.Ki * self.integral + self.Kd * e_dot
        self.integral = self.integral + self.dt * e  # forward Euler on the sample, like the force
        self.t = t + self.dt
        return tau

    def kernel_spec(self):
        params = pack_params(PID_LAYOUT, Kp=self.Kp, Ki=self.Ki, Kd=self.Kd, L_d=self.L_d)
        return KIND_PID, params, np.concatenate([self._phi_hat, self.integral])
