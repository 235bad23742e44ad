"""The continuous-time tracking loop (23) as a flow, for tests that differentiate V along it.

Shared by the tests of the tracking chain and of its dissipation level: the same closed loop, written once.
"""

from __future__ import annotations

import numpy as np

from stewart.control.laws import adaptive_rate, bounded_wrench
from stewart.control.tracking import feedforward
from stewart.dynamics import bias_forces, gravity, gravity_regressor, mass_matrix


def reference_at(ref, t: float):
    """q_d, q_d', q_d'' (each (6,)) of the reference ``ref`` at time t [s]."""
    q_d, q_d1, q_d2 = ref.evaluate(np.array([t]))
    return q_d[0], q_d1[0], q_d2[0]


def closed_loop_flow(plant, model, gains, ref, ff: bool):
    """``flow(q, q', phi_hat, t) -> (q', q'', phi_hat')`` of the bounded law (17) along ``ref`` on ``plant`` (the
    feedforward of ``model`` where ``ff``; the estimate's rate unprojected: the projection's term would be <= 0)."""

    def flow(q, qdot, phi_hat, t):
        q_d, q_d1, q_d2 = reference_at(ref, t)
        e, e_dot = q - q_d, qdot - q_d1
        Y = gravity_regressor(plant, q)
        w = bounded_wrench(Y, phi_hat, e, e_dot, gains) + (feedforward(model, q_d, q_d1, q_d2) if ff else 0.0)
        qddot = np.linalg.solve(mass_matrix(plant, q), w - bias_forces(plant, q, qdot) - gravity(plant, q))
        return qdot, qddot, adaptive_rate(Y, e, e_dot, gains)

    return flow
