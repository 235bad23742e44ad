"""The classical washout (Reid and Nahon 1985; Nahon and Reid, J. Guidance 13, 1990): a vehicle's specific force
and angular rate in, a platform motion out.

Per sample of the log (times t_k, evenly spaced; every linear filter is run exactly for its input interpolated
linearly between the rows, :func:`scipy.signal.lsim` with ``interp=True``):

1. **Scale and limit.** The specific force's deviation from rest, ``d = f - (0, 0, g_v)`` (g_v: the standard
   gravity), is multiplied by ``k_f`` and capped at ``limit`` per axis: ``f_s = clip(k_f d, -limit, limit)``.
   The demanded specific force is ``f_dem = (0, 0, g) + f_s`` (g: the platform's gravity). The angular rate is
   multiplied by the rotation's ``scale``: ``omega_s``.
2. **Tilt coordination.** ``f_s``'s x and y pass a second-order low-pass ``omega_t^2 / (s^2 + 2 zeta_t omega_t s
   + omega_t^2)``. The platform's roll and pitch that turn gravity into that force in the platform's frame,
   ``R^T (0, 0, g) = (-g sin gamma, g cos gamma sin beta, .)``, are the tilt's target; the tilt follows it at
   most at ``rate_limit`` (rad/s, each axis, per sample). With zeta_t >= 1 the low-pass never leaves its input's
   bounds, so the target exists whenever ``limit_x^2 + limit_y^2 < g^2`` (checked). Its angular acceleration is
   limited too (``acceleration_limit``, :func:`rate_limited`): a rate limit alone makes the rate jump, an
   impulse of angular acceleration that the legs would have to push. With ``smoothing = w_s > 0`` the limited tilt
   then passes ``w_s^2 / (s + w_s)^2``: its impulse response is positive with unit area, so the tilt's rate and
   angular acceleration stay within their limits, and its angular jerk is at most ``2 w_s / e`` times the
   acceleration limit (the integral of the response's |derivative|) where the limits alone let the angular
   acceleration jump by up to ``2 acceleration_limit`` in one sample.
3. **Rotation.** The angular rate, as Euler rates of the platform's convention at the tilt's angles
   (``theta' = E(theta)^-1 R(theta) omega_s``), is high-passed: ``s / (s + omega_r)`` (order 1) or
   ``s^2 / (s^2 + 2 zeta_r omega_r s + omega_r^2)`` (order 2), and integrated. The platform's angles are that
   rotation plus the tilt.
4. **Translation.** The demanded specific force in the world frame, ``a = R(theta) f_dem + (0, 0, -g)``, the
   acceleration the eye point would need, is high-passed at order 2, ``s^2 / (s^2 + 2 zeta omega_n s +
   omega_n^2)``, or 3 (times ``s / (s + omega_b)``), and integrated twice: the eye point's displacement. Its
   transfer from ``a`` is ``1 / (s^2 + 2 zeta omega_n s + omega_n^2)`` at order 2, which holds a sustained
   acceleration a_0 at a standing offset a_0 / omega_n^2; order 3 brings the eye point back.
5. **The pose.** The platform's reference point is placed so that the eye point (``eye_point`` in the
   platform's frame) moves as step 4 says: ``X = p_eye - (R(theta) - I) eye_point``, ``q = (X, theta)`` from
   home.

Every filter starts at rest. A log that does not start at rest (f = (0, 0, g_v), omega = 0) starts with the
filters' transient. The tilt's low-passed force is taken out of what the translation must deliver by step 4's
rotation R(theta): at a steady acceleration the tilt delivers it all, and the translation's high-pass holds
nothing. The tilt's own rotation is a false cue, kept below perception by its rate limit.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import ValidationError
from ..kinematics.rotation import euler_rate_matrices, rotations
from .params import WashoutParams
from .vehicle_log import STANDARD_GRAVITY, VehicleLog

__all__ = ["Cue", "classical_washout", "translation_system", "rotation_system", "run_channels", "scaled_demand",
           "tilt_system", "rate_limited", "tilt_share"]


@dataclass(frozen=True, eq=False)
class Cue:
    """A cued platform motion and what it was made from, all at the log's times.

    Attributes
    ----------
    t : ndarray, shape (n,) [s]
        The log's times, from 0.
    q : ndarray, shape (n, 6) [m, rad]
        The platform's pose from home.
    f_demanded : ndarray, shape (n, 3) [m/s^2]
        The scaled, limited specific force the driver should feel, ``(0, 0, g) + f_s``.
    f_tilt : ndarray, shape (n, 3) [m/s^2]
        The part of it the tilt delivers, ``R_tilt^T (0, 0, g) - (0, 0, g)``.
    omega_demanded : ndarray, shape (n, 3) [rad/s]
        The scaled angular rate.
    limited : ndarray, shape (n, 3) of bool
        Samples where the specific force's cap acted, per axis.
    tilt : ndarray, shape (n, 2) [rad]
        The tilt coordination's roll and pitch (part of ``q[:, 3:5]``).
    rate_limited : ndarray, shape (n, 2) of bool
        Samples where the tilt's rate or acceleration limit acted (roll, pitch).
    eye_point : ndarray, shape (3,) [m]
    """

    t: np.ndarray = field(repr=False)
    q: np.ndarray = field(repr=False)
    f_demanded: np.ndarray = field(repr=False)
    f_tilt: np.ndarray = field(repr=False)
    omega_demanded: np.ndarray = field(repr=False)
    limited: np.ndarray = field(repr=False)
    tilt: np.ndarray = field(repr=False)
    rate_limited: np.ndarray = field(repr=False)
    eye_point: np.ndarray = field(repr=False)


def _block(systems: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]):
    """One state space of independent channels (each one input), block-diagonal."""
    from scipy.linalg import block_diag

    A = block_diag(*[s[0] for s in systems])
    B = block_diag(*[s[1] for s in systems])
    C = block_diag(*[s[2] for s in systems])
    D = block_diag(*[s[3] for s in systems])
    return A, B, C, D


def translation_system(order: int, omega_n: float, zeta: float, omega_b: float):
    """(A, B, C, D) from the acceleration to (displacement, velocity, acceleration) of the translation channel:
    ``x'' = HP(a)`` with HP of ``order`` 2 or 3 (the module's step 4)."""
    w2, c = omega_n**2, 2.0 * zeta * omega_n
    if order == 2:  # x = [p, v]: v' = a - w2 p - c v
        A = np.array([[0.0, 1.0], [-w2, -c]])
        B = np.array([[0.0], [1.0]])
        C = np.array([[1.0, 0.0], [0.0, 1.0], [-w2, -c]])
        D = np.array([[0.0], [0.0], [1.0]])
    else:  # x = [z, p, v]: z' = a - omega_b z (s / (s + omega_b) a = a - omega_b z), v' = (a - omega_b z) - w2 p - c v
        A = np.array([[-omega_b, 0.0, 0.0], [0.0, 0.0, 1.0], [-omega_b, -w2, -c]])
        B = np.array([[1.0], [0.0], [1.0]])
        C = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-omega_b, -w2, -c]])
        D = np.array([[0.0], [0.0], [1.0]])
    return A, B, C, D


def rotation_system(order: int, omega_n: float, zeta: float):
    """(A, B, C, D) from an Euler rate to (angle, rate) of the rotation channel (the module's step 3)."""
    if order == 1:  # angle' = r - omega angle
        return (np.array([[-omega_n]]), np.array([[1.0]]), np.array([[1.0], [-omega_n]]), np.array([[0.0], [1.0]]))
    w2, c = omega_n**2, 2.0 * zeta * omega_n  # x1'' + c x1' + w2 x1 = r, angle = x1'
    return (np.array([[0.0, 1.0], [-w2, -c]]), np.array([[0.0], [1.0]]), np.array([[0.0, 1.0], [-w2, -c]]),
            np.array([[0.0], [1.0]]))


def tilt_system(omega_n: float, zeta: float):
    """(A, B, C, D) of the tilt's low-pass ``omega_n^2 / (s^2 + 2 zeta omega_n s + omega_n^2)``, output its value."""
    w2, c = omega_n**2, 2.0 * zeta * omega_n
    return np.array([[0.0, 1.0], [-w2, -c]]), np.array([[0.0], [w2]]), np.array([[1.0, 0.0]]), np.array([[0.0]])


def run_channels(systems, u: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The block system's outputs (n, outputs) for inputs ``u`` (n, channels), from rest, exact for u linear
    between the samples."""
    from scipy.signal import lsim

    A, B, C, D = _block(systems)
    _, y, _ = lsim((A, B, C, D), u, t, interp=True)
    return np.asarray(y, dtype=float).reshape(len(t), -1)


def rate_limited(target: np.ndarray, rate: float, acceleration: float, step: float) -> tuple[np.ndarray, np.ndarray]:
    """``target`` (n, m) followed from its first row, at rates of at most ``rate`` and changes of rate of at most
    ``acceleration``: the followed values (n, m) and where a limit acted (n, m) of bool.

    Per sample k and column, with the error ``e = target_k - y_(k-1)``, the rate wanted is the largest that can
    still stop at the target in steps of ``acceleration * step``, ``v = sign(e) min(rate, a (sqrt(h^2 / 4 + 2 |e| /
    a) - h / 2), |e| / h)`` (a: ``acceleration``, h: ``step``; from ``v^2 / (2 a) + v h / 2 = |e|``); the rate ``w_k``
    moves towards it by at most ``acceleration * step``, and ``y_k = y_(k-1) + w_k step``. So ``|w_k| <= rate`` and
    ``|w_k - w_(k-1)| <= acceleration * step`` at every sample: the tilt's angular rate and acceleration are
    bounded, which a rate limit alone (a rate that jumps) would not give.
    """
    out = np.empty_like(target)
    acted = np.zeros(target.shape, dtype=bool)
    out[0] = target[0]
    w = np.zeros(target.shape[1])
    dw = acceleration * step
    for k in range(1, target.shape[0]):
        e = target[k] - out[k - 1]
        free = np.abs(e) / step
        stop = acceleration * (np.sqrt(0.25 * step**2 + 2.0 * np.abs(e) / acceleration) - 0.5 * step)
        v = np.sign(e) * np.minimum(np.minimum(rate, stop), free)
        change = v - w
        w = w + np.clip(change, -dw, dw)  # the algorithm's limits: reported in `acted`
        acted[k] = (np.abs(change) > dw) | (free > np.minimum(rate, stop))
        out[k] = out[k - 1] + w * step
    return out, acted


def tilt_share(tilt: np.ndarray, gravity: float) -> np.ndarray:
    """The specific force a tilt (n, 2) [rad] (roll, pitch) makes of gravity in the platform's frame, less the
    upright's: ``R^T (0, 0, g) - (0, 0, g)``, shape (n, 3) [m/s^2]."""
    g_vec = np.array([0.0, 0.0, gravity])
    R = rotations(np.column_stack([tilt, np.zeros(len(tilt))]))
    return np.einsum("nji,j->ni", R, g_vec) - g_vec


def scaled_demand(log: VehicleLog, params: WashoutParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Step 1 (module docstring): the scaled, capped deviation of the specific force from rest ``f_s`` (n, 3)
    [m/s^2], where the cap acted (n, 3) of bool, and the scaled angular rate (n, 3) [rad/s]."""
    limit = np.array(params.specific_force.limit)
    deviation = np.array(params.specific_force.scale) * (log.f - np.array([0.0, 0.0, STANDARD_GRAVITY]))
    limited = np.abs(deviation) > limit
    f_s = np.clip(deviation, -limit, limit)  # the algorithm's cap: reported in `limited`
    return f_s, limited, np.array(params.rotation.scale) * log.omega


def classical_washout(log: VehicleLog, params: WashoutParams, gravity: float) -> Cue:
    """The platform motion of the classical washout (module docstring) for ``log``, on a platform under
    ``gravity`` [m/s^2].

    Raises
    ------
    ValidationError
        ``specific_force.limit`` whose x and y allow a force the tilt cannot make (``limit_x^2 + limit_y^2 >=
        g^2``).
    """
    sf, tr, tl, ro = params.specific_force, params.translation, params.tilt, params.rotation
    limit = np.array(sf.limit)
    if not np.hypot(limit[0], limit[1]) < gravity:
        raise ValidationError("specific_force.limit", sf.limit, f"x and y limits with limit_x^2 + limit_y^2 < g^2 "
                              f"(g = {gravity:g} m/s^2): the tilt must be able to make the low-passed force")
    t = log.t - log.t[0]
    h = log.step
    f_s, limited, omega_s = scaled_demand(log, params)
    g_vec = np.array([0.0, 0.0, gravity])
    f_dem = g_vec + f_s
    # 2. tilt coordination: low-pass, the angles that make it from gravity, rate-limited
    f_lp = run_channels([tilt_system(tl.omega_n, tl.zeta)] * 2, f_s[:, :2], t)
    gamma_t = -np.arcsin(f_lp[:, 0] / gravity)
    beta_t = np.arcsin(f_lp[:, 1] / (gravity * np.cos(gamma_t)))
    tilt, rate_acted = rate_limited(np.column_stack([beta_t, gamma_t]), tl.rate_limit, tl.acceleration_limit, h)
    if tl.smoothing > 0:  # from the limited tilt's first row, which the low-pass holds at rest
        tilt = tilt[0] + run_channels([tilt_system(tl.smoothing, 1.0)] * 2, tilt - tilt[0], t)
    tilt3 = np.column_stack([tilt, np.zeros(len(t))])
    R_tilt = rotations(tilt3)
    # 3. rotation: Euler rates at the tilt's angles, high-passed
    world = np.einsum("nij,nj->ni", R_tilt, omega_s)
    rates = np.linalg.solve(euler_rate_matrices(tilt3), world[..., None])[..., 0]
    rot = run_channels([rotation_system(ro.order, w, z) for w, z in zip(ro.omega_n, ro.zeta)], rates, t)
    theta = tilt3 + rot[:, 0::2]
    # 4. translation of the eye point
    R = rotations(theta)
    a = np.einsum("nij,nj->ni", R, f_dem) - g_vec
    trans = run_channels([translation_system(tr.order, w, z, b) for w, z, b in zip(tr.omega_n, tr.zeta, tr.omega_b)], a, t)
    p_eye = trans[:, 0::3]
    # 5. the pose of the platform's reference point
    eye = np.array(params.eye_point)
    X = p_eye - (np.einsum("nij,j->ni", R, eye) - eye)
    f_tilt = tilt_share(tilt, gravity)
    for a_ in (t, f_dem, f_tilt, omega_s, limited, tilt, rate_acted):
        a_.setflags(write=False)
    q = np.column_stack([X, theta])
    q.setflags(write=False)
    return Cue(t, q, f_dem, f_tilt, omega_s, limited, tilt, rate_acted, eye)
