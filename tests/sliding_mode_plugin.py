"""A sliding-mode law as a plug-in controller: everything it needs is in this file.

``tau = J^-T [G(q) - K sat(s / phi)]`` with ``s = q' + lam (q - q_d)`` per axis: the boundary-layer
sliding-mode regulator (Slotine & Li, *Applied Nonlinear Control*, section 7.2), gravity from the
model, the force along each sliding variable saturated at K inside a layer of width phi.
"""

import numpy as np

import stewart as st


class SlidingMode:
    type = "sliding-mode"

    def __init__(self, name="SMC", K=2e4, lam=4.0, phi=0.05):
        self.name, self.K, self.lam, self.phi = name, K, lam, phi

    def reset(self, platform, q0, qd, control_period):
        self.platform, self.qd = platform, np.asarray(qd, dtype=float)

    def step(self, t, q, qdot):
        s = qdot + self.lam * (q - self.qd)
        wrench = st.gravity(self.platform, q) - self.K * np.clip(s / self.phi, -1.0, 1.0)
        return np.linalg.solve(st.jacobian(self.platform, q).T, wrench)  # tau = J^-T wrench
