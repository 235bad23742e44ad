"""What a cued motion asks of the platform, checked before it is used.

The motion is taken as the controller will be given it: the reference table written by ``stewart cue``, read back
as :class:`stewart.trajectory.table.Table` (its cubic spline gives q_d, q_d', q_d''). At every row of the log and
midway between rows it computes, for a platform that tracks it exactly:

- the leg lengths L(q_d) against the stroke less a margin at each end (room for the tracking error: a reference
  that grazes an end-stop leaves the closed loop nothing), and the leg rates J(q_d) q_d' against the leg speed
  limit;
- cond_2(J(q_d)) against a singularity margin;
- the leg forces of the inverse dynamics, J^T tau = M q_d'' + C q_d' + G, against the force limit;
- the specific force and angular rate the driver receives at the eye point (what was delivered).

These are sampled numbers (estimates) of the ideal motion. What the closed loop commands, and its force bound,
is proven by ``stewart certify`` on a scenario that tracks the table.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["MotionCheck", "check_motion", "delivered", "DEFAULT_MAX_COND"]

#: The singularity margin: cond_2(J) above this counts as too close to a singular pose.
DEFAULT_MAX_COND = 100.0


@dataclass(frozen=True, eq=False)
class MotionCheck:
    """The sampled check of a cued motion (module docstring); each array at the times ``t``.

    Attributes
    ----------
    t : ndarray, shape (m,) [s]
    L, L_dot, tau : ndarray, shape (m, 6) [m, m/s, N]
    cond : ndarray, shape (m,)
    f_delivered, omega_delivered : ndarray, shape (m, 3) [m/s^2, rad/s]
        At the eye point, in the platform's frame.
    violations : dict
        Per limit ("stroke", "leg_speed", "singularity", "force"): None, or the first time [s], the worst value
        and the limit.
    """

    t: np.ndarray = field(repr=False)
    L: np.ndarray = field(repr=False)
    L_dot: np.ndarray = field(repr=False)
    tau: np.ndarray = field(repr=False)
    cond: np.ndarray = field(repr=False)
    f_delivered: np.ndarray = field(repr=False)
    omega_delivered: np.ndarray = field(repr=False)
    violations: dict

    @property
    def feasible(self) -> bool:
        """No limit is left at any sample."""
        return all(v is None for v in self.violations.values())


def delivered(q, qd, qdd, eye_point, gravity: float) -> tuple[np.ndarray, np.ndarray]:
    """The specific force (n, 3) [m/s^2] and angular rate (n, 3) [rad/s] at the eye point, in the platform's frame,
    of the motion q, q', q'' (each (n, 6)): ``R^T (a_eye + (0, 0, g))`` and ``R^T E theta'``, with the eye point's
    acceleration ``a_eye = X'' + alpha x r + omega x (omega x r)``, ``r = R eye_point``
    (:func:`stewart.trajectory.tool.point_terms`)."""
    from ..kinematics.rotation import euler_rate_matrices, rotations
    from ..trajectory.tool import point_terms

    theta, theta_d = q[:, 3:], qd[:, 3:]
    R = rotations(theta)
    _, _, a_point = point_terms(theta, theta_d, qdd[:, 3:], eye_point)
    a_eye = qdd[:, :3] + a_point
    a_eye[:, 2] += gravity
    f = np.einsum("nji,nj->ni", R, a_eye)
    omega = np.einsum("nij,nj->ni", euler_rate_matrices(theta), theta_d)
    return f, np.einsum("nji,nj->ni", R, omega)


def _first(where: np.ndarray, t: np.ndarray, worst: float, limit, what: str) -> dict | None:
    if not where.any():
        return None
    return {"first_time": float(t[np.argmax(where)]), "worst": float(worst), "limit": limit, "what": what}


def check_motion(platform, table, eye_point, max_cond: float = DEFAULT_MAX_COND,
                 stroke_margin: float = 0.0) -> MotionCheck:
    """Check the motion of ``table`` (a :class:`~stewart.trajectory.table.Table`) on ``platform`` at its rows and
    midway between them (module docstring), the legs within the stroke shrunk by ``stroke_margin`` [m] at each
    end."""
    from .. import fast
    from .._jit.packed_model import pack
    from .._jit.sampling import legs_along

    rows = table.t
    t = np.sort(np.concatenate([rows, (rows[:-1] + rows[1:]) / 2]))
    q, qd, qdd = table.compute(t)
    L, L_dot = np.empty_like(q), np.empty_like(q)
    legs_along(pack(platform), np.ascontiguousarray(q), np.ascontiguousarray(qd), L, L_dot)
    J = fast.jacobian(platform, q)
    cond = np.linalg.cond(J)
    regular = cond < 1e12
    w = fast.mass_matrix(platform, q[regular]) @ qdd[regular][..., None]
    w = w[..., 0] + fast.bias_forces(platform, q[regular], qd[regular]) + fast.gravity(platform, q[regular])
    tau = np.full_like(q, np.nan)
    tau[regular] = np.linalg.solve(np.swapaxes(J[regular], 1, 2), w[..., None])[..., 0]
    f, omega = delivered(q, qd, qdd, eye_point, platform.gravity)
    violations = {"stroke": None, "leg_speed": None, "singularity": None, "force": None}
    if platform.stroke is not None:
        lo, hi = platform.stroke[0] + stroke_margin, platform.stroke[1] - stroke_margin
        out = (L < lo) | (L > hi)
        worst = max(float(lo - L.min()), float(L.max() - hi))
        what = "m beyond the stroke" + (f" less its margin of {stroke_margin:g} m" if stroke_margin else "")
        violations["stroke"] = _first(out.any(axis=1), t, worst, [lo, hi], what)
    if platform.leg_speed_limit is not None:
        speed = np.abs(L_dot).max(axis=1)
        violations["leg_speed"] = _first(speed > platform.leg_speed_limit, t, speed.max(), platform.leg_speed_limit,
                                         "m/s")
    violations["singularity"] = _first(~(cond <= max_cond), t, np.nanmax(cond), max_cond, "cond_2(J)")
    peak = np.abs(tau).max(axis=1)
    violations["force"] = _first(~(peak <= platform.force_limit), t, np.nanmax(peak), platform.force_limit, "N")
    return MotionCheck(t, L, L_dot, tau, cond, f, omega, violations)
