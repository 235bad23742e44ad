"""Model-predictive cueing: at each update, the platform motion over a horizon that best delivers the perceived cue,
within the legs' stroke and speed, solved as a quadratic programme (OSQP).

The prediction model, linear, per update period h = 1 / ``update_rate`` (exact for inputs held over it):

- the eye point's displacement p from home and the platform's angles theta = (beta, gamma, delta), double
  integrators of the inputs u = (a, theta''), the eye point's acceleration [m/s^2] and the Euler angles'
  acceleration [rad/s^2];
- the specific force's deviation at the eye point, to first order in the angles, ``d = a + g (-gamma, beta, 0)``
  (the tilt's share: ``R^T (0, 0, g)`` at small angles), and the angular rate ``omega = theta'``;
- the perceived cues, the vestibular model of :mod:`stewart.cueing.vestibular` on d and omega;
- the platform's pose ``q = (p - (R(theta) - I) eye, theta)`` (:func:`placement`) and the legs ``L(q)``, both
  linearised at each step of the horizon about the last plan's state there (home at the first update):
  ``L(q_k) ~ L(qbar_k) + J(qbar_k) dq/dx (x_k - xbar_k)``, and the legs' rates ``J(qbar_k) q'_k`` likewise.

Each update minimises, over the horizon's N = ``horizon`` / h steps, ``sum_k |W_f (y_f,k - r_f)|^2 + |W_w (y_w,k -
r_w)|^2 + |x_k|^2_W + |u_k|^2_R`` (the weights of ``[mpc]``, squared norms with those diagonal weights), where r
is the perceived demand now: the vestibular model's response to the demanded cue (the classical washout's step 1,
scaled and capped) at the update's time, held over the horizon, because a simulator does not know what its driver
will do next. Subject to |u| within the input limits, every linearised leg inside the stroke less ``stroke_margin``
at each end, and every leg's linearised rate within the platform's leg speed limit (if it has one).

The first input is applied over the period (the motion between updates is the double integrators' exact motion),
and the next update starts from the state reached. The platform's pose written is the exact placement, ``X = p -
(R(theta) - I) eye``. An update whose programme OSQP does not solve (infeasible, or out of iterations) keeps the
last plan's next input and is counted. The result is checked and, if need be, governed as the classical motion is
(:func:`stewart.cueing.output.cue_log`): the linearised constraints are the MPC's; the check's exact kinematics are
the proof of nothing but are what decides.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import ValidationError
from .params import WashoutParams
from .vehicle_log import VehicleLog
from .vestibular import canal_system, otolith_system, perceive
from .washout import Cue, scaled_demand, tilt_share

__all__ = ["MpcStats", "mpc_cueing", "prediction_model", "placement", "P", "V", "TH", "W"]

#: The state's slices: eye point displacement, its velocity, the angles, their rates; then 6 otolith and 6 canal
#: states (two per axis).
P, V, TH, W = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12)
_NX, _NU = 24, 6


@dataclass(frozen=True, eq=False)
class MpcStats:
    """How the optimisations went: per update, the wall time [s], OSQP's iterations and status."""

    update_period: float
    horizon_steps: int
    solve_time: np.ndarray = field(repr=False)
    iterations: np.ndarray = field(repr=False)
    status: tuple[str, ...] = field(repr=False)

    @property
    def unsolved(self) -> int:
        """Updates whose programme was not solved (their input was the last plan's)."""
        return sum(s not in ("solved", "solved inaccurate") for s in self.status)

    def to_dict(self) -> dict:
        return {"update_period_s": self.update_period, "horizon_steps": self.horizon_steps,
                "updates": len(self.status), "unsolved": self.unsolved,
                "solve_time_median_s": float(np.median(self.solve_time)),
                "solve_time_max_s": float(np.max(self.solve_time)),
                "iterations_median": float(np.median(self.iterations)),
                "faster_than_real_time": float(self.update_period / np.median(self.solve_time))}


def prediction_model(params: WashoutParams, gravity: float, step: float):
    """The continuous model (A, B) (24 x 24, 24 x 6), its exact discretisation (Ad, Bd) for inputs held over
    ``step`` [s], and the perceived cues' output matrix Cy (6 x 24: the specific force, then the angular rate, whose
    canal's direct term reads theta' from the state) (module docstring)."""
    from scipy.linalg import expm

    vp = params.vestibular
    Ao, Bo, Co, _ = otolith_system(*vp.otolith_tau)
    As, Bs, Cs, Ds = canal_system(*vp.canal_tau)
    A, B = np.zeros((_NX, _NX)), np.zeros((_NX, _NU))
    A[P, V] = np.eye(3)
    A[TH, W] = np.eye(3)
    B[V, 0:3] = np.eye(3)
    B[W, 3:6] = np.eye(3)
    tilt = gravity * np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])  # d = a + tilt theta
    Cy = np.zeros((6, _NX))
    for i in range(3):
        o, c = slice(12 + 2 * i, 14 + 2 * i), slice(18 + 2 * i, 20 + 2 * i)
        A[o, o] = Ao
        A[o, TH] += Bo @ tilt[i:i + 1]
        B[o, i] = Bo[:, 0]
        A[c, c] = As
        A[c, 9 + i] += Bs[:, 0]
        Cy[i, o] = Co[0]
        Cy[3 + i, c] = Cs[0]
        Cy[3 + i, 9 + i] += Ds[0, 0]
    M = expm(np.block([[A, B], [np.zeros((_NU, _NX + _NU))]]) * step)
    Ad, Bd = M[:_NX, :_NX], M[:_NX, _NX:]
    return A, B, Ad, Bd, Cy


def _stacked(Ad, Bd, N: int):
    """Phi (N, nx, nx) and Gamma (N, nx, N nu) with x_k = Phi[k-1] x0 + Gamma[k-1] U, k = 1..N."""
    powers = [np.eye(_NX)]
    for _ in range(N):
        powers.append(Ad @ powers[-1])
    Phi = np.stack(powers[1:])
    Gam = np.zeros((N, _NX, N * _NU))
    for k in range(N):
        for j in range(k + 1):
            Gam[k, :, j * _NU:(j + 1) * _NU] = powers[k - j] @ Bd
    return Phi, Gam


def _dense_csc(M: np.ndarray):
    """``M`` as a CSC matrix that stores every entry (zeros too), so later values can replace its data in place."""
    import scipy.sparse as sp

    rows, cols = M.shape
    return sp.csc_matrix((M.ravel(order="F"), np.tile(np.arange(rows), cols), np.arange(0, rows * cols + 1, rows)),
                         shape=M.shape)


def placement(x: np.ndarray, eye: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """At each state x (n, 24): the platform's pose ``q = (p - (R(theta) - I) eye, theta)`` (n, 6), its Jacobian
    dq/dx (n, 6, 24), and the map from x to the pose's rate at that pose, ``q' = (v + [R eye]x E theta', theta')``
    (n, 6, 24). ``d(R eye) = omega x R eye`` with ``omega = E dtheta`` gives ``dX/dtheta = [R eye]x E``."""
    from ..kinematics.rotation import euler_rate_matrices, rotations

    theta = x[:, TH]
    R, E = rotations(theta), euler_rate_matrices(theta)
    a = np.einsum("nij,j->ni", R, eye)
    q = np.column_stack([x[:, P] - (a - eye), theta])
    S = np.zeros((len(x), 3, 3))
    S[:, 0, 1], S[:, 0, 2], S[:, 1, 2] = -a[:, 2], a[:, 1], -a[:, 0]
    S[:, 1, 0], S[:, 2, 0], S[:, 2, 1] = a[:, 2], -a[:, 1], a[:, 0]
    SE = S @ E
    Jf, Jv = np.zeros((len(x), 6, _NX)), np.zeros((len(x), 6, _NX))
    Jf[:, 0:3, P], Jf[:, 0:3, TH], Jf[:, 3:6, TH] = np.eye(3), SE, np.eye(3)
    Jv[:, 0:3, V], Jv[:, 0:3, W], Jv[:, 3:6, W] = np.eye(3), SE, np.eye(3)
    return q, Jf, Jv


def _legs(platform, q: np.ndarray, qdot: np.ndarray):
    """L(q) (n, 6) [m] and J(q) (n, 6, 6) at each row of q."""
    from .. import fast
    from .._jit.packed_model import pack
    from .._jit.sampling import legs_along

    L, L_dot = np.empty_like(q), np.empty_like(q)
    legs_along(pack(platform), np.ascontiguousarray(q), np.ascontiguousarray(qdot), L, L_dot)
    return L, fast.jacobian(platform, q)


def mpc_cueing(log: VehicleLog, params: WashoutParams, platform) -> tuple[Cue, MpcStats]:
    """The MPC's platform motion for ``log`` on ``platform`` (module docstring), and how its optimisations went.

    Raises
    ------
    ValidationError
        ``mpc.horizon`` shorter than one update period, or ``mpc.update_rate`` slower than the log's rows can
        feed (the log's step must not exceed the update period).
    """
    import osqp
    import scipy.sparse as sp

    mp = params.mpc
    h = 1.0 / mp.update_rate
    if not mp.horizon >= h:
        raise ValidationError("mpc.horizon", mp.horizon, f"at least one update period, 1 / update_rate = {h:g} s")
    if log.step > h * (1 + 1e-9):
        raise ValidationError("mpc.update_rate", mp.update_rate, f"at most the log's row rate, {1 / log.step:g} Hz")
    N = int(round(mp.horizon / h))
    g = platform.gravity
    t = log.t - log.t[0]
    f_s, limited, omega_s = scaled_demand(log, params)
    r_f, r_w = perceive(t, f_s, omega_s, params.vestibular)
    _, _, Ad, Bd, Cy = prediction_model(params, g, h)
    Phi, Gam = _stacked(Ad, Bd, N)
    Qy = np.diag(np.concatenate([mp.perceived_force, mp.perceived_rate]))
    Qx = np.zeros((_NX, _NX))
    for sl, w in ((P, mp.position), (V, mp.velocity), (TH, mp.angle), (W, mp.angular_rate)):
        Qx[sl, sl] = np.diag(w)
    Qstep = Cy.T @ Qy @ Cy + Qx
    R = np.diag(np.concatenate([mp.acceleration, mp.angular_acceleration]))
    H = sum(Gam[k].T @ Qstep @ Gam[k] for k in range(N)) + np.kron(np.eye(N), R)
    H = 0.5 * (H + H.T)
    # the linear term's parts: x0's and the reference's
    G_x0 = sum(Gam[k].T @ Qstep @ Phi[k] for k in range(N))
    G_r = sum(Gam[k].T for k in range(N)) @ (Cy.T @ Qy)
    u_max = np.tile(np.concatenate([mp.acceleration_limit, mp.angular_acceleration_limit]), N)
    lo, hi = (np.inf, -np.inf) if platform.stroke is None else platform.stroke
    lo, hi = lo + mp.stroke_margin, hi - mp.stroke_margin
    speed = platform.leg_speed_limit
    n_con = N * _NU + 6 * N * (1 if speed is None else 2)
    eye = np.array(params.eye_point)

    def constraints(x0, xbar):
        """The rows of l <= A U <= u: the input box, then per step the legs linearised about the pose of the state
        xbar_k, then their rates; the pose's placement linearised too, dX/dtheta = [R eye]x E(theta)."""
        qbar, Jf, Jfv = placement(xbar, eye)
        L, J = _legs(platform, qbar, np.zeros_like(qbar))
        A = np.zeros((n_con, N * _NU))
        low, up = np.empty(n_con), np.empty(n_con)
        A[:N * _NU] = np.eye(N * _NU)
        low[:N * _NU], up[:N * _NU] = -u_max, u_max
        at = N * _NU
        for k in range(N):
            rows = slice(at + 6 * k, at + 6 * k + 6)
            JJ = J[k] @ Jf[k]
            A[rows] = JJ @ Gam[k]
            base = L[k] + JJ @ (Phi[k] @ x0 - xbar[k])
            low[rows], up[rows] = lo - base, hi - base
        if speed is not None:
            at += 6 * N
            for k in range(N):
                rows = slice(at + 6 * k, at + 6 * k + 6)
                JJ = J[k] @ Jfv[k]
                A[rows] = JJ @ Gam[k]
                base = JJ @ (Phi[k] @ x0)
                low[rows], up[rows] = -speed - base, speed - base
        return A, low, up

    n_updates = int(np.floor(t[-1] / h + 1e-9)) + 1  # every update whose time is within the log
    x = np.zeros(_NX)
    xbar = np.zeros((N, _NX))
    solver = osqp.OSQP()
    plan = np.zeros(N * _NU)
    times, iters, status = np.empty(n_updates), np.empty(n_updates), []
    states, inputs = np.empty((n_updates, _NX)), np.empty((n_updates, _NU))
    for k in range(n_updates):
        tk = k * h
        r = np.concatenate([[np.interp(tk, t, r_f[:, j]) for j in range(3)], [np.interp(tk, t, r_w[:, j]) for j in range(3)]])
        q_lin = G_x0 @ x - G_r @ r
        A_k, low, up = constraints(x, xbar)
        start = time.perf_counter()
        if k == 0:
            solver.setup(sp.triu(_dense_csc(H), format="csc"), q_lin, _dense_csc(A_k), low, up, verbose=False,
                         eps_abs=1e-7, eps_rel=1e-7, polishing=False, max_iter=20000, warm_starting=True)
        else:
            solver.update(q=q_lin, l=low, u=up, Ax=A_k.ravel(order="F"))
            solver.warm_start(x=np.concatenate([plan[_NU:], plan[-_NU:]]))
        res = solver.solve(raise_error=False)
        times[k] = time.perf_counter() - start
        iters[k] = res.info.iter
        status.append(str(res.info.status))
        if res.info.status in ("solved", "solved inaccurate") and np.all(np.isfinite(res.x)):
            plan = np.asarray(res.x, dtype=float)
        else:  # keep the last plan's next input
            plan = np.concatenate([plan[_NU:], np.zeros(_NU)])
        states[k], inputs[k] = x, plan[:_NU]
        x = Ad @ x + Bd @ plan[:_NU]
        # the next linearisation: this plan's states, one step on
        X = np.einsum("kij,j->ki", Gam, plan) + np.einsum("kij,j->ki", Phi, states[k])
        xbar = np.vstack([X[1:], X[-1:]])
    # the motion at the log's rows: the double integrators between updates
    idx = np.minimum((t / h + 1e-9).astype(int), n_updates - 1)
    tau = (t - idx * h)[:, None]
    xs, us = states[idx], inputs[idx]
    p = xs[:, P] + xs[:, V] * tau + 0.5 * us[:, 0:3] * tau**2
    theta = xs[:, TH] + xs[:, W] * tau + 0.5 * us[:, 3:6] * tau**2
    from ..kinematics.rotation import rotations

    X = p - (np.einsum("nij,j->ni", rotations(theta), eye) - eye)
    q = np.column_stack([X, theta])
    tilt = theta[:, :2].copy()
    f_dem = np.array([0.0, 0.0, g]) + f_s
    arrays = (t, q, f_dem, tilt_share(tilt, g), omega_s, limited, tilt, np.zeros((len(t), 2), dtype=bool))
    for a in arrays:
        a.setflags(write=False)
    cue = Cue(*arrays, eye)
    return cue, MpcStats(h, N, times, iters, tuple(status))
