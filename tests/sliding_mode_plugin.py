"""A sliding-mode law as a plug-in controller: everything it needs is in this file, including its
registration as the scenario type ``"smc"``.

``tau = J^-T [G(q) + ff - K sat(s / phi)]`` with ``s = e' + lam e`` per axis, ``e = q - q_d(t)`` and
``e' = q' - q_d'(t)``: the boundary-layer sliding-mode law (Slotine & Li, *Applied Nonlinear
Control*, section 7.2), gravity from the model, the force along each sliding variable saturated at
K inside a layer of width phi. Along a moving reference ``ff = M(q_d) q_d'' + C(q_d, q_d') q_d'``
is the wrench that moves the model along it (zero for a set point, where the law is the regulator).

Importing this module registers the type, once, so that a scenario may say::

    [[controller]]
    name = "SMC"
    type = "smc"
    K = 2e4      # [N, N m], > 0
    lam = 4.0    # [1/s], > 0
    phi = 0.05   # [m/s, rad/s], > 0
"""

import numpy as np

from stewart import fast
from stewart.control import CONTROLLER_TYPES, ControllerType, register
from stewart.errors import ValidationError

#: The scenario keys and their defaults.
DEFAULTS = {"K": 2e4, "lam": 4.0, "phi": 0.05}


def _positive(key, value):
    """``value`` as a finite float > 0; a boolean, a string or anything else is refused by key."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)) \
            or not (np.isfinite(value) and value > 0):
        raise ValidationError(key, value, "a finite number > 0")
    return float(value)


class SlidingMode:
    type = "smc"

    def __init__(self, name="SMC", K=DEFAULTS["K"], lam=DEFAULTS["lam"], phi=DEFAULTS["phi"]):
        self.name = name
        self.K, self.lam, self.phi = _positive("K", K), _positive("lam", lam), _positive("phi", phi)

    def reset(self, platform, q0, qd, control_period, reference=None):
        """Before the run; ``reference`` (a stewart.trajectory.Reference) when the scenario tracks one."""
        self.platform, self.qd, self.reference = platform, np.asarray(qd, dtype=float), reference

    def _reference_at(self, t):
        """q_d, q_d', q_d'' at t, each (6,)."""
        if self.reference is None:
            return self.qd, np.zeros(6), np.zeros(6)
        qd, qd_dot, qd_ddot = self.reference.evaluate(np.array([t]))
        return qd[0], qd_dot[0], qd_ddot[0]

    def step(self, t, q, qdot):  # on the compiled model, stewart.fast: a few us a call, NumPy's 50-100 us
        qd, qd_dot, qd_ddot = self._reference_at(t)
        s = (qdot - qd_dot) + self.lam * (q - qd)
        wrench = fast.gravity(self.platform, q) - self.K * np.clip(s / self.phi, -1.0, 1.0)
        if self.reference is not None:  # the feedforward M(q_d) q_d'' + C(q_d, q_d') q_d'
            wrench += fast.mass_matrix(self.platform, qd) @ qd_ddot + fast.bias_forces(self.platform, qd, qd_dot)
        return np.linalg.solve(fast.jacobian(self.platform, q).T, wrench)  # tau = J^-T wrench


if "smc" not in CONTROLLER_TYPES:  # imported twice (as a test module and by name): register once
    register(ControllerType(
        name="smc", required=(), optional=tuple(DEFAULTS), defaults=DEFAULTS,
        make=lambda name, p: SlidingMode(name, **p),
        summary="boundary-layer sliding-mode law (tests/sliding_mode_plugin.py)"))
