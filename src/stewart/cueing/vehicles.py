"""The vehicle models behind the shipped logs: a car's brake-and-corner lap and an aircraft's take-off roll and turn.

Each vehicle is described by smooth profiles, each a chain of plateaus joined by quintic smoothsteps (so every
profile is twice continuously differentiable and known in closed form with its derivatives):

- the horizontal speed's rate ``v'(t)`` [m/s^2] (``v`` is its closed-form integral from rest),
- the path's curvature ``kappa(t)`` [1/m] (positive: a left turn), so the heading's rate is ``psi' = v kappa``,
- the vertical acceleration ``a_up(t)`` [m/s^2],
- the body's roll ``phi(t)`` and pitch ``theta(t)`` [rad] about its x (forward) and y (left) axes.

The attitude is ``R = Rz(psi) Ry(theta) Rx(phi)`` (z up: a positive pitch puts the nose down, a positive roll
lifts the left side). The eye point's acceleration in the heading frame is ``(v', v psi', a_up)``, so in the body
frame the specific force is ``f = Rx(phi)^T Ry(theta)^T ((v', v psi', a_up) + (0, 0, g))`` and the angular rate
``omega = (phi' - sin(theta) psi', cos(phi) theta' + sin(phi) cos(theta) psi', -sin(phi) theta' + cos(phi)
cos(theta) psi')``. Nothing is differentiated numerically.

The car: a 60 s lap at 100 Hz. It pulls away to 25 m/s, brakes at 0.7 g into a left corner of 40 m radius
taken at 12 m/s, accelerates out, takes a right-left chicane of 120 m radii, and brakes to a stop. Its body rolls 0.5 deg and
pitches 0.4 deg per m/s^2 of lateral and longitudinal acceleration (a stiff road car).

The aircraft: an 80 s take-off at 100 Hz. It accelerates down the runway at up to 2.6 m/s^2 to 70 m/s, rotates
to 10 deg nose up at 3 deg/s, lifts off with a load factor of 1.15 g for 4 s, climbs, then rolls into a
coordinated left turn at 25 deg of bank (``psi' = g tan|phi| / v``, no side force) and rolls out.

:func:`make_log` gives either as arrays; ``python -m stewart.cueing.vehicles DIR`` writes the shipped files.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from .vehicle_log import STANDARD_GRAVITY

__all__ = ["VEHICLES", "Profile", "make_log", "body_signals"]

#: The shipped logs: name -> (duration [s], row spacing [s]).
VEHICLES = {"car-lap": (60.0, 0.01), "aircraft-takeoff": (80.0, 0.01)}


def _smoothstep(u):
    """s(u) = 6u^5 - 15u^4 + 10u^3 on [0, 1] with s', s'' and its integral S (S(1) = 1/2)."""
    u = np.clip(u, 0.0, 1.0)
    s = u**3 * (10 - 15 * u + 6 * u**2)
    ds = 30 * u**2 * (1 - u) ** 2
    dds = 60 * u * (1 - u) * (1 - 2 * u)
    integral = u**4 * (2.5 - 3 * u + u**2)
    return s, ds, dds, integral


class Profile:
    """A C^2 function of time: ``value_0`` until ``t_0``, then a smoothstep over ``width_i`` from each plateau to the
    next, ``[(t_i, width_i, value_i), ...]`` (the first value holds from -inf).

    ``profile(t)`` gives (y, y', y'', the integral of y from 0), each shape of t.
    """

    def __init__(self, start: float, steps: list[tuple[float, float, float]]):
        self.start = start
        self.steps = steps

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        y = np.full_like(t, self.start)
        dy, ddy = np.zeros_like(t), np.zeros_like(t)
        integral = self.start * t
        previous = self.start
        for t0, width, value in self.steps:
            jump = value - previous
            s, ds, dds, S = _smoothstep((t - t0) / width)
            y += jump * s
            dy += jump * ds / width
            ddy += jump * dds / width**2
            # the integral from 0 of jump * s((tau - t0) / width): width * S within the step, then the full step
            integral += jump * np.where(t <= t0, 0.0, np.where(t < t0 + width, width * S, width / 2 + (t - t0 - width)))
            previous = value
        return y, dy, ddy, integral


def _car():
    g = STANDARD_GRAVITY
    accel = Profile(0.0, [(1.0, 1.0, 3.2), (8.5, 1.0, 0.0), (11.0, 0.6, -0.7 * g), (12.5, 0.6, 0.0),
                          (22.0, 1.0, 2.5), (27.0, 1.0, 0.0), (40.0, 1.0, -2.0), (44.5, 1.0, 0.0),
                          (52.0, 1.0, -4.5), (55.1, 0.8, 0.0)])
    curvature = Profile(0.0, [(12.8, 1.5, 1 / 40), (20.5, 1.5, 0.0), (30.0, 1.2, -1 / 120), (33.0, 1.2, 1 / 120),
                              (36.0, 1.2, 0.0)])
    up = Profile(0.0, [])
    return accel, curvature, up, ("roll_per_lateral", np.radians(0.5)), ("pitch_per_longitudinal", np.radians(0.4))


def _aircraft():
    g = STANDARD_GRAVITY
    accel = Profile(0.0, [(1.0, 2.0, 2.6), (20.0, 10.0, 2.0), (32.0, 3.0, 0.8), (40.0, 4.0, 0.0)])
    up = Profile(0.0, [(30.5, 1.0, 0.15 * g), (34.5, 1.0, 0.0)])
    pitch = Profile(0.0, [(27.0, np.radians(10) / np.radians(3) * 15 / 8, -np.radians(10.0)),
                          (42.0, 3.0, -np.radians(5.0))])  # a smoothstep's peak rate is 15/8 of its mean
    roll = Profile(0.0, [(48.0, 5.0, -np.radians(25.0)), (68.0, 5.0, 0.0)])
    return accel, roll, pitch, up


def body_signals(t: np.ndarray, v, v_dot, kappa, kappa_dot, a_up, phi, phi_dot, theta, theta_dot, psi_dot=None):
    """The body-frame specific force (n, 3) [m/s^2] and angular rate (n, 3) [rad/s] of the module's model."""
    g = STANDARD_GRAVITY
    if psi_dot is None:
        psi_dot = v * kappa
    a = np.column_stack([v_dot, v * psi_dot, a_up + g])  # heading frame, plus gravity's reaction
    cp, sp, ct, st = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta)
    # Ry(theta)^T then Rx(phi)^T
    x1 = ct * a[:, 0] - st * a[:, 2]
    z1 = st * a[:, 0] + ct * a[:, 2]
    y1 = a[:, 1]
    f = np.column_stack([x1, cp * y1 + sp * z1, -sp * y1 + cp * z1])
    omega = np.column_stack([phi_dot - st * psi_dot, cp * theta_dot + sp * ct * psi_dot,
                             -sp * theta_dot + cp * ct * psi_dot])
    return f, omega


def make_log(name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The shipped vehicle ``name`` (:data:`VEHICLES`): times (n,) [s], specific force (n, 3), angular rate (n, 3)."""
    duration, step = VEHICLES[name]
    t = np.arange(round(duration / step) + 1) * step
    if name == "car-lap":
        accel, curvature, up, (_, k_roll), (_, k_pitch) = _car()
        v_dot, v_ddot, _, v = accel(t)
        kappa, kappa_dot, _, _ = curvature(t)
        a_up = up(t)[0]
        lateral = v**2 * kappa
        lateral_dot = 2 * v * v_dot * kappa + v**2 * kappa_dot
        phi, phi_dot = k_roll * lateral, k_roll * lateral_dot  # leans out of the turn: a left turn lifts the left
        theta, theta_dot = -k_pitch * v_dot, -k_pitch * v_ddot  # dives under braking (nose down: positive)
        return t, *body_signals(t, v, v_dot, kappa, kappa_dot, a_up, phi, phi_dot, theta, theta_dot)
    accel, roll, pitch, up = _aircraft()
    v_dot, _, _, v = accel(t)
    phi, phi_dot, _, _ = roll(t)
    theta, theta_dot, _, _ = pitch(t)
    a_up = up(t)[0]
    psi_dot = STANDARD_GRAVITY * np.tan(-phi) / np.maximum(v, 1.0)  # coordinated: the bank makes the turn
    zero = np.zeros_like(t)
    return t, *body_signals(t, v, v_dot, zero, zero, a_up, phi, phi_dot, theta, theta_dot, psi_dot=psi_dot)


def write_logs(folder: Path) -> list[Path]:
    """Write each shipped log as ``<name>.csv`` into ``folder`` (each number in its shortest exact form)."""
    from ..io import write_table

    written = []
    for name in VEHICLES:
        t, f, omega = make_log(name)
        columns = {"time": t, **{c: f[:, j] for j, c in enumerate(("f_x", "f_y", "f_z"))},
                   **{c: omega[:, j] for j, c in enumerate(("omega_x", "omega_y", "omega_z"))}}
        written.append(write_table(columns, Path(folder) / f"{name}.csv", "csv"))
    return written


if __name__ == "__main__":  # python -m stewart.cueing.vehicles DIR
    for p in write_logs(Path(sys.argv[1])):
        print(p)
