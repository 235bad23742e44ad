"""The sampled-data links: the loop the simulator runs, the law held by a zero-order hold at T_c.

At ``t_k = k T_c`` the law (17) reads exact ``q_k``, ``q'_k``, computes ``w_k`` with ``phi_hat_k``,
commands ``tau_k = J^-T(q_k) w_k`` (held on ``[t_k, t_{k+1})``) and updates
``phi_hat_{k+1} = clip(phi_hat_k - T_c Gamma Y_k^T z_k)`` to ``[phi_min, phi_max]``, with
``z = q' + eps Tanh(KP1 dq)`` (``dq = q - q_d``). Between samples the plant
``M q'' + C q' + G = J^T(q) (tau_k + d)`` is the exact ODE (the simulator integrates it by RK4
substeps; the certificate is about the exact ODE).

Write ``V = V_x(q, q') + V_phi``, ``V_phi = sum_c phi~_c^2 / (2 Gamma_c)`` (24). On ``[t_k, t_{k+1})``
phi_hat is constant, and with ``w(t)`` the law at the current state and ``phi_hat_k``,
``J^T(q) tau_k = w(t) + f_s(t)`` (the hold error). So, as in (30) but without the adaptation's flow,

    V_x' = -W + z^T Y(q) phi~_k + z^T f_s + z^T J^T d,      -W <= 0 by the link "V' <= 0"

and at each sample ``V_phi`` jumps. Per adapted parameter c (Gamma diagonal, the clip componentwise,
hence non-expansive in the ``Gamma^-1`` norm, the true phi in the box) one of two bounds is used
over the whole run, whichever is smaller:

* A (the update cancels): the jump is ``<= -T phi~_c Y_c^T z_k + T^2 Gamma_c (Y_c^T z_k)^2 / 2``, and
  ``int (g_c(t) - g_c(t_k)) phi~_c <= w_c L_c T^2 / 2`` (``g_c = Y_c^T z``, ``|g_c'| <= L_c``,
  ``w_c = phi_max_c - phi_min_c``): per period ``T^2 (Gamma_c G_c^2 + w_c L_c) / 2``, plus one
  partial period's ``T G_c w_c`` (``|g_c| <= G_c``);
* B (no cancellation): ``T G_c w_c`` per period, plus ``w_c^2 / (2 Gamma_c)`` once (``V_phi_c``
  stays in ``[0, w_c^2 / (2 Gamma_c)]``, so its jumps add up to at most that).

The hold error, per axis j at ``s = t - t_k`` (:func:`hold_error_bound`), from ``|q_m(t) - q_{k,m}|
<= v_m s`` (mean value theorem in the box R), ``|e'_j(t) - e'_j(t_k)| <= a s``:

    |f_s,j| <= sum_i sum_m |dJ_ij/dq_m| v_m s X_i  +  sum_c sum_m |dY_jc/dq_m| v_m s |phi|_c
             + LP1_j min(KP1_j v_j s, 2 tanh(KP1_j r_j)) + LP2_j min(KP2_j 2^(1-alpha) (v_j s)^alpha, 2 tanh(KP2_j r_j^alpha))
             + LD_j min(KD_j a s, 2 tanh(KD_j v_j))

using ``|tanh x - tanh y| <= |x - y|`` and ``|sig(x)^alpha - sig(y)^alpha| <= 2^(1-alpha) |x - y|^alpha``
(the fractional term's difference does not vanish like T_c). ``a >= ||q''||_2`` over the tube
(:func:`acceleration_bound`) from the dynamics: ``q'' = M^-1 (w_k - G + (J(q) - J(q_k))^T tau_k + J^T d
- C q')``, ``||M^-1|| <= 1 / m_low`` and ``||C q'|| <= ||v|| sum_m n_m v_m + ||v||^2 ||n|| / 2``
(``C q' = M' q' - [q'^T (dM/dq_i) q' / 2]_i``, ``n_m >= ||dM/dq_m||_2``). ``z^T f_s <= ||z|| ||f_s||``
with ``||z|| <= zeta = sqrt(2 V_c / m_low)``; ``||f_s(s)||`` does not decrease with s, so its
integral over a period is at most the upper Riemann sum.

The disturbance: ``z^T J^T d <= sqrt(2 V) sqrt(f^T M^-1 f) <= sqrt(2 V) s_d`` (``s_d >= sup_R
sqrt(f^T M^-1 f)``, ``f = J^T d``, as in the continuous chain). With ``E(t)`` the non-decreasing sum of
the bounds above up to t, ``V(t) <= V(0) + E(t) + int sqrt(2 V) sigma``, and ``psi = sqrt(V(0) + E(t)) +
int_0^t sigma / sqrt(2)`` satisfies ``(psi^2)' >= E' + sqrt(2) sigma psi`` (``psi >= sqrt(V(0) + E)``; a
jump of E raises psi^2 by at least as much), so by comparison ``V(t) <= psi(t)^2``.

Together, for t in [0, duration] while the motion is in the tube ``{V <= V_c}``:
``V(t) <= (sqrt(V(0) + E) + D / sqrt(2))^2 =: V_s``, ``E = sum_c min(A_c, B_c) + N H``, with
``N = floor(duration / T) + 1`` periods, ``H`` the hold error's integral over one period and
``D = sum (stop - start) s_d`` (with E = 0 this is the continuous chain's level). If
``V_s < V_c`` the tube is invariant over [0, duration]: at the first time V reached V_c every bound
held up to it (the jump at a sample uses the state at the previous sample), so V would be ``<= V_s <
V_c`` there. Nothing is claimed after ``duration``. Every number is a ball (python-flint ``arb``)
rounded outward; a ``min`` of two proven upper bounds is one.

The level above grows with the number of periods. :mod:`.decay` bounds the same loop on the same tube for
every t >= 0 instead, from the loop's dissipation (a proven rate ``W >= lambda V_x``); the envelope keeps the
better of the two links, and :func:`largest_period` takes either (its ``also``).

With bounded sensor noise (:mod:`.noise`) the law's error ``law_error`` (6,) joins the hold error per axis and the
acceleration's ``|w_k - G|_j``, and the update's ``update_error`` (3,) enters bound A (``G_c + E_c`` in the square,
``T w_c E_c`` a period): :func:`sampled_level` takes both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from flint import arb

from ..control.gains import BoundedGains
from ..dynamics.model import _gravity_regressor
from ..errors import ValidationError
from ..kinematics.legs import _jacobian
from ..platform import Platform
from .arb import ball_upper, box_balls, upper_abs
from .dual import dual_box, gradients, values
from .region import grid_leaves

__all__ = [
    "RIEMANN_STEPS",
    "PERIOD_STEPS",
    "TubeConstants",
    "SampledLevel",
    "jacobian_partials",
    "regressor_partials",
    "acceleration_bound",
    "hold_error_bound",
    "hold_integral",
    "regressor_rates",
    "error_bound",
    "adaptation_terms",
    "sampled_level",
    "largest_period",
]

#: Sub-intervals of the upper Riemann sum of ``||f_s(s)||`` over one period.
RIEMANN_STEPS = 32
#: The largest-period search from the scenario's period: steps down by a factor 16 (down to 2^-40 of it),
#: doublings up, and bisections of the logarithm (a relative resolution of about 4e-5 from a factor 16).
PERIOD_STEPS = (10, 10, 16)
#: The factor of each step down: a failing period is usually many octaves too long.
PERIOD_STEP_DOWN = 16.0


def jacobian_partials(platform: Platform, lower, upper, per_axis: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Floats ``Jbar`` (6, 6) >= ``|J(q)|`` and ``DJ`` (6, 6, 6) >= ``|dJ/dq_m|`` (index m first), entrywise
    for every q of the box, from dual numbers of balls through the model's ``_jacobian`` [m/m, m/rad]."""
    Jbar, DJ = np.zeros((6, 6)), np.zeros((6, 6, 6))
    for lo, hi in grid_leaves(lower, upper, per_axis):
        J = _jacobian(platform, dual_box(box_balls(lo, hi)))
        Jbar = np.maximum(Jbar, upper_abs(values(J)))
        DJ = np.maximum(DJ, upper_abs(gradients(J, 6)))
    return Jbar, DJ


def regressor_partials(platform: Platform, lower, upper, per_axis: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Floats ``Ybar`` (6, 3) >= ``|Y(q)|`` and ``DY`` (6, 6, 3) >= ``|dY/dq_m|`` (index m first) over the box
    (Y the gravity regressor (3), G = Y phi) [N/kg, N/(kg m), N/(kg rad)]."""
    Ybar, DY = np.zeros((6, 3)), np.zeros((6, 6, 3))
    for lo, hi in grid_leaves(lower, upper, per_axis):
        Y = _gravity_regressor(platform, dual_box(box_balls(lo, hi)))
        Ybar = np.maximum(Ybar, upper_abs(values(Y)))
        DY = np.maximum(DY, upper_abs(gradients(Y, 6)))
    return Ybar, DY


@dataclass(frozen=True)
class TubeConstants:
    """Proven bounds over the tube ``{V <= V_c}`` (inside a region R) that the sampled links read.

    Attributes
    ----------
    level : float
        ``V_c`` [J], the level the tube is the sublevel set of.
    radius, speed : ndarray, shape (6,)
        ``|dq_i| <= r_i`` [m, rad], ``|q'_i| <= v_i`` [m/s, rad/s] on the tube.
    zeta : float
        ``||z||_2 <= zeta = sqrt(2 V_c / m_low)`` [mixed].
    force : ndarray, shape (6,)
        ``|tau_i| <= X_i`` for every command the law can issue on the tube [N].
    m_low : float
        ``<= lambda_min(M)`` over R.
    mass_partials : ndarray, shape (6,)
        ``n_m >= ||dM/dq_m||_2`` over R.
    Jbar, DJ, Ybar, DY : ndarray
        :func:`jacobian_partials`, :func:`regressor_partials` over R.
    leg_disturbance : ndarray, shape (6,)
        ``>= |d_i|``, the largest leg disturbance of any window [N] (zeros without one).
    disturbance : float
        ``D = sum_windows (stop - start) s_d`` [sqrt(J)] (:func:`.region.disturbance_speed`): ``sqrt(V)``
        grows by at most ``D / sqrt(2)`` under the disturbances.
    feedforward : ndarray, shape (6,), optional
        Along a reference (:mod:`.tracking`): ``>= |ff_j|``, the feedforward wrench the law adds [N, N m]
        (None: no feedforward).
    reference_acceleration : float
        Along a reference: ``>= ||q_d''||_2`` [m/s^2, rad/s^2 mixed], so that the acceleration bound covers the
        error's ``||e''|| <= ||q''|| + ||q_d''||``, which the damping term and ``z'`` see (0 for a set point).
    reference_hold : ndarray, shape (2, 6), optional
        Along a reference: ``|ff_j(t) - ff_j(t_k)| <= reference_hold[0, j] + reference_hold[1, j] (t - t_k)``
        [N, N/s], the held feedforward's part of the hold error (None: no feedforward). With a reference the
        ``speed`` is the pose's, ``|q'_m| <= v_m + |q_d'_m|``, which bounds the error's rate too.
    reference_rate : ndarray, shape (6,), optional
        Along a reference: ``>= |q_d'_m|`` over the run [m/s, rad/s] (None for a set point); the state's hold bound
        (:func:`.decay.state_hold_bound`) splits the pose's motion into the error's and the reference's.
    reference_residual : float
        Along a reference: ``>= ||ff - M(q) q_d'' - C(q, q_d') q_d'||_2`` over the tube [N, N m mixed] (0 for a set
        point), the part of ``M e''`` the law does not cancel.
    error_speed : ndarray, shape (6,), optional
        Along a reference: ``>= |e'_i|`` [m/s, rad/s], the error's rate, which the law's LP1, LP2 and LD terms read
        (None: ``speed``, as for a set point, where the two are one).
    """

    level: float
    radius: np.ndarray
    speed: np.ndarray
    zeta: float
    force: np.ndarray
    m_low: float
    mass_partials: np.ndarray
    Jbar: np.ndarray
    DJ: np.ndarray
    Ybar: np.ndarray
    DY: np.ndarray
    leg_disturbance: np.ndarray
    disturbance: float
    feedforward: np.ndarray | None = None
    reference_acceleration: float = 0.0
    reference_hold: np.ndarray | None = None
    reference_rate: np.ndarray | None = None
    reference_residual: float = 0.0
    error_speed: np.ndarray | None = None

    @property
    def error_rate(self) -> np.ndarray:
        """``>= |e'_i|`` (6,) [m/s, rad/s]: what the laws' error terms read (``error_speed``, else ``speed``)."""
        return self.speed if self.error_speed is None else self.error_speed


def _a(x) -> arb:
    return x if type(x) is arb else arb(float(x))


def error_bound(name: str, value, size: int) -> np.ndarray | None:
    """``value`` as ``size`` finite numbers >= 0 (a bound of an error's magnitude per axis or parameter), or None.

    Raises
    ------
    ValidationError
        Naming ``name`` when the value is not ``size`` finite numbers >= 0.
    """
    if value is None:
        return None
    allowed = f"{size} finite numbers >= 0 (a bound of the error's magnitude), or None"
    try:
        out = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValidationError(name, value, allowed, "stewart.certify.sampled") from None
    if out.shape != (size,) or not (np.all(np.isfinite(out)) and np.all(out >= 0)):
        raise ValidationError(name, out.tolist() if out.ndim else float(out), allowed, "stewart.certify.sampled")
    return out


def _up(x) -> arb:
    """A ball from a proven float upper bound, exact (a double)."""
    return arb(ball_upper(_a(x)))


def _command_rows(g: BoundedGains, t: TubeConstants, period: float, law_error=None) -> list[arb]:
    """Per axis j, balls bounding what the held command adds to ``M q''`` beside the feedforward and the bias force
    (:func:`acceleration_bound`'s terms): ``sum_c Ybar_jc w_c + sum_c sum_m DY_mjc u_m T |phi|_c + LP1_j tanh(KP1_j r_j)
    + LP2_j tanh(KP2_j r_j^alpha) + LD_j tanh(KD_j v_j) + sum_im DJ_mij u_m T X_i + sum_i Jbar_ij |d_i| + |f_n,j|``
    (u the pose's speed, v the error's)."""
    T = _a(period)
    fn = np.zeros(6) if law_error is None else np.abs(np.asarray(law_error, float))
    width = [_a(hi) - _a(lo) for lo, hi in zip(g.phi_min, g.phi_max)]
    phi_abs = [_a(max(abs(lo), abs(hi))) for lo, hi in zip(g.phi_min, g.phi_max)]
    v, ve = [_a(x) for x in t.speed], [_a(x) for x in t.error_rate]
    alpha = _a(g.alpha)
    rows = []
    for j in range(6):
        x = arb(0)
        for c in range(3):
            x += _a(t.Ybar[j, c]) * width[c]
            x += sum((_a(t.DY[m, j, c]) * v[m] for m in range(6)), arb(0)) * T * phi_abs[c]
        x += _a(g.LP1[j]) * (_a(g.KP1[j]) * _a(t.radius[j])).tanh()
        if g.LP2[j] > 0:
            x += _a(g.LP2[j]) * (_a(g.KP2[j]) * _a(t.radius[j]) ** alpha).tanh()
        x += _a(g.LD[j]) * (_a(g.KD[j]) * ve[j]).tanh()
        x += sum((_a(t.DJ[m, i, j]) * v[m] * T * _a(t.force[i]) for i in range(6) for m in range(6)), arb(0))
        x += sum((_a(t.Jbar[i, j]) * _a(t.leg_disturbance[i]) for i in range(6)), arb(0))
        rows.append(x + _a(fn[j]))  # the noise's error of the command (0 without noise)
    return rows


def acceleration_bound(gains: BoundedGains, tube: TubeConstants, period: float, law_error=None) -> float:
    """A float ``a >= ||q''||_2`` on the tube of the sampled loop at ``period`` [s] (module docstring) [m/s^2, rad/s^2].

    ``||M q''|| <= ||w_k - G(q)|| + ||(J(q) - J(q_k))^T tau_k|| + ||J^T d|| + ||C q'||`` per axis j:
    ``|w_k - G|_j <= sum_c Ybar_jc w_c + sum_c sum_m DY_mjc v_m T |phi|_c + LP1_j tanh(KP1_j r_j)
    + LP2_j tanh(KP2_j r_j^alpha) + LD_j tanh(KD_j v_j)`` (``w_k = Y(q_k) phi_hat_k - ...``, ``G = Y(q) phi``,
    phi and phi_hat in the box). Along a reference (the tube's ``feedforward``, ``reference_acceleration``) the
    law's ``|ff_j|`` joins ``|w_k - G|_j`` and ``||q_d''||`` is added: the result bounds the error's ``||e''||``.
    ``law_error`` (6,) [N, N m] bounds the applied law's error per axis (bounded sensor noise,
    :func:`.noise.law_noise_bound`): the command is read from noisy samples, so it joins each axis too.
    """
    g, t = gains, tube
    v = [_a(x) for x in t.speed]
    norm2 = arb(0)
    for j, x in enumerate(_command_rows(g, t, period, law_error)):
        if t.feedforward is not None:  # along a reference: the law's feedforward wrench is part of w_k
            x += _a(t.feedforward[j])
        norm2 += x**2
    vnorm = sum((x**2 for x in v), arb(0)).sqrt()
    n = [_a(x) for x in t.mass_partials]
    coriolis = vnorm * sum((nm * vm for nm, vm in zip(n, v)), arb(0)) + vnorm**2 * sum((x**2 for x in n), arb(0)).sqrt() / 2
    a = (norm2.sqrt() + coriolis) / _a(t.m_low)
    if t.reference_acceleration > 0:  # along a reference: ||e''|| <= ||q''|| + ||q_d''||
        a += _a(t.reference_acceleration)
    if t.reference_rate is not None:  # the error's own dynamics, often tighter (error_acceleration_bound)
        a = arb(min(ball_upper(a), error_acceleration_bound(gains, tube, period, law_error)))
    return ball_upper(a)


def error_acceleration_bound(gains: BoundedGains, tube: TubeConstants, period: float, law_error=None) -> float:
    """A float ``>= ||e''||_2`` on a tube along a reference (``reference_rate`` and ``reference_residual`` set)
    [m/s^2, rad/s^2], from the error's dynamics rather than the pose's.

    With the held ``w_k`` (its ``ff_k = ff(t_k)``), ``M e'' = M q'' - M q_d''`` and ``ff_k - M q_d'' - C(q, q') q' =
    delta - C(q, q' + q_d') e' + (ff_k - ff(t))`` (``C(q, a) b = C(q, b) a``; ``delta`` the residual at t), so per
    axis ``|M e''|_j`` is at most :func:`acceleration_bound`'s terms without ``|ff_j|``, plus the held feedforward's
    ``o_j + rho_j T`` (``reference_hold``), and then ``||delta|| + c ||e'||`` with ``||C(q, w) x|| <= (sum_m n_m |w_m|
    / 2 + ||n|| ||w||) ||x||``, ``|w_m| <= u_m + |q_d'_m|``. The reference's ``||q_d''||`` does not enter."""
    g, t = gains, tube
    T = _a(period)
    v, ve = [_a(x) for x in t.speed], [_a(x) for x in t.error_rate]
    norm = lambda xs: sum((x**2 for x in xs), arb(0)).sqrt()  # noqa: E731
    rows = _command_rows(g, t, period, law_error)
    if t.reference_hold is not None:  # ff_k - ff(t): the held feedforward
        rows = [x + _a(t.reference_hold[0, j]) + _a(t.reference_hold[1, j]) * T for j, x in enumerate(rows)]
    n = [_a(x) for x in t.mass_partials]
    w = [vm + _a(abs(qm)) for vm, qm in zip(v, t.reference_rate)]
    c = sum((nm * wm for nm, wm in zip(n, w)), arb(0)) / 2 + norm(w) * norm(n)
    return ball_upper((norm(rows) + _a(t.reference_residual) + c * norm(ve)) / _a(t.m_low))


def hold_error_bound(gains: BoundedGains, tube: TubeConstants, acceleration: float, s: float) -> np.ndarray:
    """Floats (6,) ``>= |J^T(q(t)) tau_k - w(t)|_j`` at ``s = t - t_k`` [s] into a period (module docstring) [N, N m]."""
    g, t = gains, tube
    S, a = _a(s), _a(acceleration)
    v, ve = [_a(x) for x in t.speed], [_a(x) for x in t.error_rate]
    phi_abs = [_a(max(abs(lo), abs(hi))) for lo, hi in zip(g.phi_min, g.phi_max)]
    alpha = _a(g.alpha)
    out = np.empty(6)
    for j in range(6):
        x = sum((_a(t.DJ[m, i, j]) * v[m] * _a(t.force[i]) for i in range(6) for m in range(6)), arb(0)) * S
        x += sum((_a(t.DY[m, j, c]) * v[m] * phi_abs[c] for c in range(3) for m in range(6)), arb(0)) * S
        r = _a(t.radius[j])
        x += _a(g.LP1[j]) * _up(min(ball_upper(_a(g.KP1[j]) * ve[j] * S), ball_upper(2 * (_a(g.KP1[j]) * r).tanh())))
        if g.LP2[j] > 0:
            holder = _a(g.KP2[j]) * arb(2) ** (1 - alpha) * (ve[j] * S) ** alpha if s > 0 else arb(0)
            x += _a(g.LP2[j]) * _up(min(ball_upper(holder), ball_upper(2 * (_a(g.KP2[j]) * r**alpha).tanh())))
        x += _a(g.LD[j]) * _up(min(ball_upper(_a(g.KD[j]) * a * S), ball_upper(2 * (_a(g.KD[j]) * ve[j]).tanh())))
        if t.reference_hold is not None:  # along a reference: ff(t_k) held while ff(t) moves
            x += _a(t.reference_hold[0, j]) + _a(t.reference_hold[1, j]) * S
        out[j] = ball_upper(x)
    return out


def hold_integral(
    gains: BoundedGains, tube: TubeConstants, acceleration: float, period: float, steps: int = RIEMANN_STEPS,
    law_error=None,
) -> float:
    """A float ``>= int_0^T z^T (f_s + f_n) ds`` over one period [J]: ``zeta`` times the upper Riemann sum of
    ``||(|f_s,j(s)| + |f_n,j|)_j||_2`` (non-decreasing in s, each term of :func:`hold_error_bound` being so);
    ``law_error`` (6,) [N, N m] bounds ``|f_n|``, the applied law's error from sensor noise (zeros by default)."""
    h = _a(period) / steps
    fn = np.zeros(6) if law_error is None else np.abs(np.asarray(law_error, float))
    total = arb(0)
    for i in range(1, steps + 1):
        F = hold_error_bound(gains, tube, acceleration, ball_upper(h * i))
        total += sum(((_a(x) + _a(f)) ** 2 for x, f in zip(F, fn)), arb(0)).sqrt()
    return ball_upper(_a(tube.zeta) * h * total)


def regressor_rates(gains: BoundedGains, tube: TubeConstants, acceleration: float) -> list[tuple[arb, arb]]:
    """Per parameter c, balls ``(G_c, L_c)`` whose upper ends bound ``|Y_c^T z|`` and ``|d (Y_c^T z) / dt|`` on the
    tube (``Y_c`` the regressor's column c): ``G_c = ||Ybar_c||_2 zeta``, ``L_c = sum_j Ybar_jc (a + eps KP1_j v_j)
    + zeta ||(sum_m DY_mjc v_m)_j||_2`` (``|z_j'| <= |q''_j| + eps KP1_j |q'_j|``) [N/(kg s) mixed]."""
    g, t = gains, tube
    zeta, a = _a(t.zeta), _a(acceleration)
    v, ve = [_a(x) for x in t.speed], [_a(x) for x in t.error_rate]
    out = []
    for c in range(3):
        G = sum((_a(t.Ybar[j, c]) ** 2 for j in range(6)), arb(0)).sqrt() * zeta
        L = sum((_a(t.Ybar[j, c]) * (a + _a(g.epsilon) * _a(g.KP1[j]) * ve[j]) for j in range(6)), arb(0))
        L += zeta * sum((sum((_a(t.DY[m, j, c]) * v[m] for m in range(6)), arb(0)) ** 2 for j in range(6)), arb(0)).sqrt()
        out.append((G, L))
    return out


def adaptation_terms(
    gains: BoundedGains, tube: TubeConstants, acceleration: float, period: float, periods: int, update_error=None
) -> tuple[np.ndarray, np.ndarray, tuple]:
    """Per parameter c, floats bounding its share of V's growth: ``per_period`` (3,) per period and ``once``
    (3,) once over the run [J], and which bound gave them (``"A"`` the update cancels, ``"B"`` it does not,
    ``"-"`` not adapted), the one whose total over ``periods`` periods is smaller (module docstring).

    ``G_c >= |Y_c^T z|`` and ``L_c >= |d (Y_c^T z) / dt|`` from :func:`regressor_rates`. ``update_error`` (3,)
    bounds ``|e_c|``, the update's error from sensor noise (:func:`.noise.update_noise_bound`): the update reads
    ``g_c + e_c``, so bound A's jump is ``<= -T phi~_c g_c + T w_c E_c + T^2 Gamma_c (G_c + E_c)^2 / 2`` (a period
    adds ``T w_c E_c``; ``G_c + E_c`` in the square and in the partial period); bound B does not change (its
    per-period term is the uncancelled ``z^T Y phi~`` at the true state, its once-term V_phi's range).
    """
    g = gains
    T, N = _a(period), arb(int(periods))
    GL = regressor_rates(gains, tube, acceleration)
    E = np.zeros(3) if update_error is None else np.abs(np.asarray(update_error, float))
    per, once, how = np.zeros(3), np.zeros(3), []
    for c in range(3):
        if not g.Gamma[c] > 0:
            how.append("-")
            continue
        gam, width = _a(g.Gamma[c]), _a(g.phi_max[c]) - _a(g.phi_min[c])
        G, L = GL[c]
        Gn = G + _a(E[c])  # the update reads g_c + e_c
        cancel = (T**2 * (gam * Gn**2 + width * L) / 2 + T * width * _a(E[c]), T * Gn * width)
        plain = (T * G * width, width**2 / (2 * gam))
        if ball_upper(N * cancel[0] + cancel[1]) <= ball_upper(N * plain[0] + plain[1]):
            per[c], once[c], choice = ball_upper(cancel[0]), ball_upper(cancel[1]), "A"
        else:
            per[c], once[c], choice = ball_upper(plain[0]), ball_upper(plain[1]), "B"
        how.append(choice)
    return per, once, tuple(how)


@dataclass(frozen=True)
class SampledLevel:
    """The sampled-data loop's growth of V over [0, duration] on a tube (module docstring).

    For t in [0, duration] on the tube, ``V(t) <= (sqrt(V0 + once + per_period (floor(t / period) + 1))
    + D / sqrt(2))^2`` [J] (D of :class:`TubeConstants`); ``level`` is that at t = duration.

    Attributes
    ----------
    period, duration : float [s]
    periods : int
        ``N = floor(duration / period) + 1``.
    acceleration : float
        ``a >= ||q''||`` on the tube [m/s^2, rad/s^2].
    hold : float
        ``>= int z^T f_s`` over one period [J].
    adaptation, adaptation_once : ndarray, shape (3,)
        Each parameter's share of the growth per period and once [J]; ``adaptation_bound`` says which
        bound gave it ("A", "B", "-").
    disturbance : float
        The disturbance's share of ``level``: ``level - (V0 + E)`` [J].
    V0, level, candidate : float
        ``V(0)`` [J], the proven ``V_s`` (V stays below it) and the tube's level ``V_c`` [J].
    """

    period: float
    duration: float
    periods: int
    acceleration: float
    hold: float
    adaptation: np.ndarray
    adaptation_once: np.ndarray
    adaptation_bound: tuple
    disturbance: float
    V0: float
    level: float
    candidate: float

    @property
    def holds(self) -> bool:
        """``V_s < V_c``: the tube is invariant over [0, duration]."""
        return bool(self.level < self.candidate)

    @property
    def per_period(self) -> float:
        """A float >= V's growth over any one period apart from ``once`` and the disturbance [J]."""
        return ball_upper(_a(self.hold) + sum((_a(x) for x in self.adaptation), arb(0)))

    @property
    def once(self) -> float:
        """The part of the growth counted once over the run [J]."""
        return ball_upper(sum((_a(x) for x in self.adaptation_once), arb(0)))

    @property
    def rate(self) -> float:
        """The proven rate ``P = per_period / period`` of V's growth apart from the disturbance [W]:
        ``V(t) <= (sqrt(V0 + once + P (t + period)) + D / sqrt(2))^2`` on [0, duration] (class docstring)."""
        return ball_upper(_a(self.per_period) / _a(self.period))

    def to_dict(self) -> dict:
        fin = lambda x: float(x) if np.isfinite(x) else None  # noqa: E731
        return {
            "period": self.period,
            "duration": self.duration,
            "periods": self.periods,
            "acceleration": fin(self.acceleration),
            "hold_per_period": fin(self.hold),
            "adaptation_per_period": [fin(x) for x in self.adaptation],
            "adaptation_once": [fin(x) for x in self.adaptation_once],
            "adaptation_bound": list(self.adaptation_bound),
            "rate": fin(self.rate),
            "disturbance": fin(self.disturbance),
            "V0": fin(self.V0),
            "level": fin(self.level),
            "candidate": fin(self.candidate),
            "holds": self.holds,
        }


def sampled_level(gains: BoundedGains, tube: TubeConstants, V0: float, period: float, duration: float,
                  law_error=None, update_error=None) -> SampledLevel:
    """The proven ``V_s`` of the sampled loop at ``period`` [s] over ``[0, duration]`` on ``tube`` (module docstring).

    ``V0`` is a proven upper bound of V(0) [J]. The tube is invariant over [0, duration] iff
    ``V_s < tube.level`` (:attr:`SampledLevel.holds`). ``law_error`` (6,) [N, N m] and ``update_error`` (3,) bound
    the applied law's and the update's errors from bounded sensor noise (:mod:`.noise`; none by default).

    Raises
    ------
    ValidationError
        When ``law_error`` or ``update_error`` is not 6 (3) finite numbers >= 0.
    """
    law_error, update_error = error_bound("law_error", law_error, 6), error_bound("update_error", update_error, 3)
    N = int(math.floor(duration / period)) + 1
    a = acceleration_bound(gains, tube, period, law_error)
    H = hold_integral(gains, tube, a, period, law_error=law_error)
    per, once, how = adaptation_terms(gains, tube, a, period, N, update_error)
    E = _a(V0) + arb(N) * (_a(H) + sum((_a(x) for x in per), arb(0))) + sum((_a(x) for x in once), arb(0))
    total = (E.sqrt() + _a(tube.disturbance) / arb(2).sqrt()) ** 2
    dist = ball_upper(total - E)
    return SampledLevel(
        float(period), float(duration), N, a, H, per, once, how, dist, float(V0), ball_upper(total), float(tube.level)
    )


def largest_period(
    gains: BoundedGains,
    tube: TubeConstants,
    V0: float,
    duration: float,
    period: float,
    steps: tuple = PERIOD_STEPS,
    also=None,
    law_error=None,
    update_error=None,
) -> tuple[float, float]:
    """The largest control period [s] found for which the tube closes, and the search's relative resolution.

    Each period tried is proven or not by :func:`sampled_level` with the tube's constants (which do not
    depend on the period). From ``period`` the search divides by :data:`PERIOD_STEP_DOWN` (up to
    ``steps[0]`` times) until one closes, or doubles (up to ``steps[1]`` times) while they close, then
    bisects (``steps[2]`` times) on the logarithm between the last that closes and the first that does
    not. Returns ``(nan, nan)`` when no period tried closes, and ``(p, inf)`` when the doublings never
    failed (p then is only a lower bound). ``also`` (optional, a function of the period returning a bool) is
    another proof of the same tube at that period (the decay link of :mod:`.decay`): a period closes when
    either holds. ``law_error``, ``update_error``: as for :func:`sampled_level`.
    """
    def ok(p: float) -> bool:
        return (sampled_level(gains, tube, V0, p, duration, law_error, update_error).holds
                or (also is not None and bool(also(p))))

    lo = hi = float(period)
    if ok(lo):
        for _ in range(steps[1]):
            hi = 2 * lo
            if not ok(hi):
                break
            lo = hi
        else:
            return lo, math.inf
    else:
        for _ in range(steps[0]):
            hi, lo = lo, lo / PERIOD_STEP_DOWN
            if ok(lo):
                break
        else:
            return math.nan, math.nan
    for _ in range(steps[2]):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo, hi / lo - 1.0
