"""The reference motion of the MathWorks ``mech_stewart_control`` demo.

In the demo's own terms, with omega = 3 rad/s: the top plate's centre at X = 0.5 sin(3t),
Y = 0.25 cos(3t), Z = 3 + 0.25 sin(3t) [m] above the base (home is 2.0 m up), and the orientation
Rx(roll) Ry(pitch) Rz(yaw) with roll = -0.3 sin(3t), pitch = yaw = 0.3 sin(3t) [rad].
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from pydantic import Field

from ..errors import ValidationError
from .base import Reference, ReferenceParams
from .euler import demo_to_stewart_angles
from .ramp import smooth_ramp
from .registry import register_reference

__all__ = ["DEMO_HEIGHT", "DEMO_HOME_HEIGHT", "DEMO_OMEGA", "Demo"]

#: The demo's frequency [rad/s].
DEMO_OMEGA = 3.0
#: Height of the demo's motion centre above the base [m], and the demo platform's home height [m].
DEMO_HEIGHT, DEMO_HOME_HEIGHT = 3.0, 2.0
#: Amplitudes of X, Y, Z [m] (Y is a cosine, the others sines) and of roll, pitch, yaw [rad] (sines).
_POSITION_AMPLITUDE = np.array([0.5, 0.25, 0.25])
_ANGLE_AMPLITUDE = np.array([-0.3, 0.3, 0.3])


class DemoParams(ReferenceParams):
    """``[task.reference]`` keys of ``type = "demo"``."""

    centred: bool = True
    ramp: float | None = Field(None, gt=0)  # None: 1.0 s when centred; refused when not


@register_reference
@dataclass(frozen=True, eq=False)
class Demo(Reference):
    """The demo's motion, converted to stewart's q.

    Parameters
    ----------
    centred : bool
        False: the literal demo, its motion centre ``DEMO_HEIGHT - home_height`` (1 m) above home,
        so q_d jumps away from home at t = 0. True: the same motion about home (Z = 0.25 sin 3t),
        every axis multiplied by :func:`~stewart.trajectory.ramp.smooth_ramp` after the angle
        conversion, so q_d(0) = q_d'(0) = q_d''(0) = 0 exactly.
    ramp : float [s], default 1.0
        Rise time of the smooth start (unused when not centred).
    home_height : float [m], default 2.0
        Home height of the platform the literal motion is placed on; the demo's is 2.0 m.
    """

    type: ClassVar[str] = "demo"
    Params: ClassVar = DemoParams

    centred: bool = True
    ramp: float = 1.0
    home_height: float = DEMO_HOME_HEIGHT

    def __post_init__(self):
        if not isinstance(self.centred, (bool, np.bool_)):
            raise ValidationError("centred", self.centred, "true or false")
        object.__setattr__(self, "centred", bool(self.centred))
        for key in ("ramp", "home_height"):
            value = getattr(self, key)
            if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
                raise ValidationError(key, value, "a number")
            object.__setattr__(self, key, float(value))
        # s'' peaks at 5.77 / ramp^2: below about 1e-150 s that overflows
        with np.errstate(all="ignore"):
            curvature = np.float64(1.0) / np.float64(self.ramp) ** 2
        if not (math.isfinite(self.ramp) and self.ramp > 0 and np.isfinite(curvature)):
            raise ValidationError("ramp", self.ramp, "a finite rise time > 0 s (whose 1 / ramp**2 is finite)")
        if not math.isfinite(self.home_height):
            raise ValidationError("home_height", self.home_height, "a finite height [m]")

    @classmethod
    def from_params(cls, params: DemoParams, *, base_dir, duration: float) -> Demo:
        if not params.centred and params.ramp is not None:
            raise ValidationError("ramp", params.ramp, "not given when centred = false: the literal demo starts "
                                  "without a ramp (set centred = true for a smooth start)")
        return cls(centred=params.centred, ramp=1.0 if params.ramp is None else params.ramp)

    def check_sampling(self, control_period: float) -> None:
        """The demo's 3 rad/s below the Nyquist limit pi / ``control_period``."""
        if not DEMO_OMEGA < np.pi / control_period:
            raise ValidationError("task.control_period", control_period, f"a period below pi / {DEMO_OMEGA:g} rad/s = "
                                  f"{np.pi / DEMO_OMEGA:.6g} s: the Nyquist limit of the demo's motion")

    def describe(self) -> dict:
        if self.centred:
            return {"type": self.type, "centred": True, "ramp": self.ramp}
        return {"type": self.type, "centred": False, "home_height": self.home_height}

    @property
    def c_params(self) -> np.ndarray:
        """The C core's parameters of this motion (:data:`stewart._jit.layouts.DEMO_LAYOUT`): omega, centred,
        the ramp's rise time, the lift added to Z (the literal demo's motion centre above home, else 0), the
        position and angle amplitudes; shape (10,)."""
        from .._jit.layouts import DEMO_LAYOUT, pack_params

        lift = 0.0 if self.centred else DEMO_HEIGHT - self.home_height
        return pack_params(DEMO_LAYOUT, omega=DEMO_OMEGA, centred=float(self.centred), ramp=self.ramp, lift=lift,
                           position=_POSITION_AMPLITUDE, angle=_ANGLE_AMPLITUDE)

    def compute(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The C core's ``stewart_demo_rows``: the very function an exported controller evaluates on board
        (:meth:`numpy_motion` is its oracle)."""
        from .._jit.c_core import call_rows

        t = np.ascontiguousarray(t, dtype=np.float64)
        return call_rows("stewart_demo_rows", t.shape[0], self.c_params, t, t.shape[0])

    def numpy_motion(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q_d, q_d', q_d'' (each (n, 6)) at ``t`` (n,) [s] in NumPy, through the Euler conversion of
        :func:`~stewart.trajectory.euler.demo_to_stewart_angles`: the C core's oracle (equal to rounding)."""
        w = DEMO_OMEGA
        s, c = np.sin(w * t)[:, None], np.cos(w * t)[:, None]
        # position: sines, except Y, a cosine
        wave, wave_dot, wave_ddot = np.hstack([s, c, s]), w * np.hstack([c, -s, c]), -w * w * np.hstack([s, c, s])
        p = _POSITION_AMPLITUDE * wave
        p_dot, p_ddot = _POSITION_AMPLITUDE * wave_dot, _POSITION_AMPLITUDE * wave_ddot
        if not self.centred:
            p[:, 2] += DEMO_HEIGHT - self.home_height
        phi, phi_dot, phi_ddot = _ANGLE_AMPLITUDE * s, _ANGLE_AMPLITUDE * w * c, -_ANGLE_AMPLITUDE * w * w * s
        theta, theta_dot, theta_ddot = demo_to_stewart_angles(phi, phi_dot, phi_ddot)
        q, q_dot, q_ddot = np.hstack([p, theta]), np.hstack([p_dot, theta_dot]), np.hstack([p_ddot, theta_ddot])
        if not self.centred:
            return q, q_dot, q_ddot
        r, r_dot, r_ddot = (a[:, None] for a in smooth_ramp(t, self.ramp))
        # product rule, exact: (r q)' = r' q + r q', (r q)'' = r'' q + 2 r' q' + r q''
        return r * q, r_dot * q + r * q_dot, r_ddot * q + 2.0 * r_dot * q_dot + r * q_ddot
