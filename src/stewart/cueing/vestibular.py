"""What a driver perceives: a vestibular model, and the scores that compare a platform's cue with the vehicle's.

Per axis of the head (here the eye point, in the platform's or the vehicle's frame), two linear models:

- the **otoliths** sense the specific force's deviation from rest, ``d = f - (0, 0, g)``, through
  ``OTO(s) = (tau_a s + 1) / ((tau_L s + 1)(tau_S s + 1))`` with tau_a = 13.2 s, tau_L = 5.33 s, tau_S = 0.66 s
  (Young and Meiry 1968, in the form used by Reid and Nahon 1985). The literature's gain of 0.4 multiplies both the
  vehicle's and the platform's side; stewart leaves it out, so a perceived force reads in m/s^2 at low frequency;
- the **semicircular canals** sense the angular rate through ``SCC(s) = tau_L tau_a s^2 / ((tau_L s + 1)(tau_a s
  + 1))`` with tau_L = 5.73 s (the cupula) and tau_a = 80 s (the adaptation) (Zacharias 1978; Telban and Cardullo
  2005), unit gain between them.

Every filter starts at rest and is run exactly for its input interpolated linearly between samples
(:func:`stewart.cueing.washout.run_channels`). :func:`perception_scores` gives, per axis, the RMSE and the Pearson
correlation of the platform's perceived cue against the vehicle's.
"""

from __future__ import annotations

import numpy as np

from .params import Vestibular
from .washout import run_channels

__all__ = ["otolith_system", "canal_system", "perceive", "perception_scores"]


def otolith_system(tau_a: float, tau_l: float, tau_s: float):
    """(A, B, C, D) of ``(tau_a s + 1) / ((tau_L s + 1)(tau_S s + 1))``, one input, one output.

    States x = (y, y'): ``tau_L tau_S y'' + (tau_L + tau_S) y' + y = tau_a d' + d`` in the observable form with
    x1 = y and x2 = y' - (tau_a / (tau_L tau_S)) d (strictly proper: no direct term)."""
    p = tau_l * tau_s
    a1, a0 = (tau_l + tau_s) / p, 1.0 / p
    b1, b0 = tau_a / p, 1.0 / p
    # y'' + a1 y' + a0 y = b1 d' + b0 d: x1 = y, x2 = y' - b1 d
    A = np.array([[0.0, 1.0], [-a0, -a1]])
    B = np.array([[b1], [b0 - a1 * b1]])
    return A, B, np.array([[1.0, 0.0]]), np.array([[0.0]])


def canal_system(tau_l: float, tau_a: float):
    """(A, B, C, D) of ``tau_L tau_a s^2 / ((tau_L s + 1)(tau_a s + 1))``, one input, one output (a direct term:
    the model passes high frequencies at unit gain)."""
    p = tau_l * tau_a
    a1, a0 = (tau_l + tau_a) / p, 1.0 / p
    # y = w - (a1 s + a0) / (s^2 + a1 s + a0) w: the strictly proper rest in controllable form
    A = np.array([[0.0, 1.0], [-a0, -a1]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[-a0, -a1]])
    return A, B, C, np.array([[1.0]])


def perceive(t: np.ndarray, f_deviation: np.ndarray, omega: np.ndarray, params: Vestibular
             ) -> tuple[np.ndarray, np.ndarray]:
    """The perceived specific force (n, 3) [m/s^2] and angular rate (n, 3) [rad/s] of the specific force's deviation
    from rest ``f_deviation`` and the angular rate ``omega`` (each (n, 3), at the evenly spaced times ``t`` (n,) [s]),
    from rest."""
    t = np.asarray(t, dtype=float) - float(t[0])
    oto = otolith_system(*params.otolith_tau)
    scc = canal_system(*params.canal_tau)
    return run_channels([oto] * 3, np.asarray(f_deviation, float), t), run_channels([scc] * 3, np.asarray(omega, float), t)


def perception_scores(platform: np.ndarray, vehicle: np.ndarray, axes: str = "xyz") -> dict:
    """Per axis of the (n, 3) perceived cues: ``{"rmse": sqrt(mean((platform - vehicle)^2)), "correlation":
    Pearson's r}`` (r None where either side does not vary)."""
    out = {}
    for j, axis in enumerate(axes):
        p, v = platform[:, j], vehicle[:, j]
        spread = np.std(p) * np.std(v)
        corr = float(np.mean((p - p.mean()) * (v - v.mean())) / spread) if spread > 0 else None
        out[axis] = {"rmse": float(np.sqrt(np.mean((p - v) ** 2))), "correlation": corr}
    return out
