"""The links of the certified envelope: from the Lyapunov function (24) to a box the motion stays in.

Every function here is one inequality of the chain derived in docs/certify.md ("The certified
envelope"), evaluated in ball arithmetic (python-flint ``arb``) so that float rounding cannot make
a link hold that does not. Inputs are proven constants over a region R of poses (``m_bar >=
lambda_max(M)``, ``m_low <= lambda_min(M)``, ``xi_chi >= |chi| / ||q'||^2``), all gains diagonal.

Notation (per axis i): ``T = Tanh(KP1 dq)``, ``D = Tanh(KD q')``, ``S = Tanh(KP2 sig(dq)^alpha)``,
``z = q' + eps T``, and

    I_i(x)  = int_0^|x| tanh(KP2_i r^alpha) dr                              (the LP2 term of (24))
    p_i(x)  = LP1_i / KP1_i ln cosh(KP1_i x) - eps^2 m_bar tanh(KP1_i x)^2 / 2 + LP2_i I_i(x)
    h_i(g)  = LD_i g - eps LD_i^2 g^2 / (4 LP1_i)

With the square completed as in (25) and Property 1, ``V >= m_low ||z||^2 / 2 + sum_i p_i(dq_i) +
phi~^T Gamma^-1 phi~ / 2``; each ``p_i`` is even, non-negative and increasing in ``|x|`` when
``eps^2 m_bar KP1_i <= LP1_i`` (Condition 1 read per axis, which Condition 1 implies).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from flint import arb

from ..control.gains import BoundedGains
from .arb import ball_lower, ball_upper

__all__ = ["INTEGRAL_STEPS", "integral_bounds", "condition1_margin", "lyapunov_start_upper", "disturbance_growth",
           "sublevel_value", "potential_lower", "sublevel_radius", "speed_bound", "dissipation_margin",
           "effective_gains"]

#: Sub-intervals of the Riemann sums that enclose ``I_i``.
INTEGRAL_STEPS = 256


def integral_bounds(x: float, k: float, alpha: float, steps: int = INTEGRAL_STEPS) -> tuple[arb, arb]:
    """Balls whose lower end of the first and upper end of the second enclose
    ``int_0^|x| tanh(k r^alpha) dr`` (k > 0): the lower and upper Riemann sums of the non-decreasing
    integrand on a uniform grid [m or rad]."""
    x = abs(float(x))
    if x == 0.0:
        return arb(0), arb(0)
    h = arb(x) / steps
    values = [(arb(float(k)) * (h * i) ** arb(float(alpha))).tanh() for i in range(steps + 1)]
    return h * sum(values[:-1], arb(0)), h * sum(values[1:], arb(0))


def condition1_margin(gains: BoundedGains, m_bar: float) -> np.ndarray:
    """``eps^2 m_bar KP1_i / LP1_i`` per axis, rounded up, shape (6,): the link holds where it is <= 1.

    This is Condition 1 of Theorem 1 read per axis: with diagonal gains,
    ``lambda_min(LP1) lambda_min(KP1^-1) <= min_i LP1_i / KP1_i``, so Condition 1 implies it."""
    e2m = arb(float(gains.epsilon)) ** 2 * arb(float(m_bar))
    return np.array([ball_upper(e2m * arb(float(k)) / arb(float(lp))) for k, lp in zip(gains.KP1, gains.LP1)])


def lyapunov_start_upper(gains: BoundedGains, dq0, phi_tilde0, steps: int = INTEGRAL_STEPS) -> arb:
    """A ball whose upper end bounds V (24) at the initial state, the platform at rest (q'(0) = 0) [J].

    ``V(0) = sum_i [LP1_i / KP1_i ln cosh(KP1_i dq0_i) + LP2_i I_i(dq0_i)] + sum_k phi~_k^2 / (2 Gamma_k)``,
    the sum over the adapted parameters (``Gamma_k > 0``); the kinetic and cross terms vanish at rest.
    """
    g = gains
    out = arb(0)
    for lp1, k1, lp2, k2, d in zip(g.LP1, g.KP1, g.LP2, g.KP2, np.asarray(dq0, dtype=float)):
        out += arb(float(lp1)) / arb(float(k1)) * (arb(float(k1)) * arb(float(d))).cosh().log()
        if lp2 > 0:
            out += arb(float(lp2)) * integral_bounds(d, k2, g.alpha, steps)[1]
    for gam, pt in zip(g.Gamma, np.asarray(phi_tilde0, dtype=float)):
        if gam > 0:
            out += arb(float(pt)) ** 2 / (2 * arb(float(gam)))
    # V >= 0, so the upper end is >= 0: kept as an exact ball, since near a start on the target ln cosh's ball
    # straddles zero and a square root of it would be indeterminate
    return arb(ball_upper(out))


def disturbance_growth(windows) -> arb:
    """Upper end: how much ``sqrt(V)`` can grow under the disturbances [sqrt(J)].

    A leg force ``d`` adds ``z^T f`` to V', ``f = J^T d`` (the dynamics are ``M q'' + ... = J^T (tau + d)``).
    ``V >= z^T M z / 2`` on R, so ``z^T f <= ||M^(1/2) z|| ||M^(-1/2) f|| <= sqrt(2 V) sqrt(f^T M^-1 f)``
    and ``d sqrt(V) / dt <= sqrt(f^T M^-1 f / 2)``. ``windows`` holds ``(start, stop, s)`` with
    ``s >= sup_R sqrt(f^T M^-1 f)`` (:func:`stewart.certify.region.disturbance_speed`); overlapping
    windows add, by the triangle inequality.
    """
    total = arb(0)
    for start, stop, speed in windows:
        total += (arb(float(stop)) - arb(float(start))) * arb(float(speed))
    return total / arb(2).sqrt()


def sublevel_value(V0: arb, growth: arb, margin: float) -> arb:
    """``(sqrt(V(0)) + growth)^2 (1 + margin)``: a value V never reaches while the pose is in R [J].
    The margin (> 0) makes the bound strict, which the invariance argument needs."""
    return (V0.sqrt() + growth) ** 2 * (1 + arb(float(margin)))


def potential_lower(gains: BoundedGains, m_bar: float, i: int, x: float, steps: int = INTEGRAL_STEPS) -> float:
    """A float <= p_i(x) (module docstring) [J]."""
    g = gains
    k1 = arb(float(g.KP1[i]))
    u = k1 * arb(float(x))
    p = arb(float(g.LP1[i])) / k1 * u.cosh().log() - arb(float(g.epsilon)) ** 2 * arb(float(m_bar)) * u.tanh() ** 2 / 2
    if g.LP2[i] > 0:
        p += arb(float(g.LP2[i])) * integral_bounds(x, g.KP2[i], g.alpha, steps)[0]
    return ball_lower(p)


def _potential_float(g: BoundedGains, m_bar: float, i: int, x: float) -> float:
    u = g.KP1[i] * x
    p = g.LP1[i] / g.KP1[i] * (np.logaddexp(u, -u) - np.log(2.0)) - 0.5 * g.epsilon ** 2 * m_bar * np.tanh(u) ** 2
    if g.LP2[i] > 0:
        r = (np.arange(256) + 0.5) / 256 * abs(x)  # midpoint rule: only a starting guess for the proof
        p += g.LP2[i] * abs(x) * float(np.mean(np.tanh(g.KP2[i] * r ** g.alpha)))
    return float(p)


def sublevel_radius(gains: BoundedGains, m_bar: float, V_bar: arb, steps: int = INTEGRAL_STEPS) -> np.ndarray:
    """Radii r (6,) [m, rad] with ``p_i(r_i) >= V_bar`` proven: on ``{V <= V_bar}`` every ``|dq_i| <= r_i``.

    Needs ``condition1_margin <= 1`` on every axis (``p_i`` increasing). ``r_i`` is found by bisection
    on the float ``p_i``, then raised until the proven lower bound of ``p_i(r_i)`` clears the upper end
    of ``V_bar``.
    """
    target = ball_upper(V_bar)
    r = np.empty(6)
    for i in range(6):
        lo, hi = 0.0, 1e-3
        while _potential_float(gains, m_bar, i, hi) < target:
            lo, hi = hi, 2 * hi
            if hi > 1e6:
                r[i] = np.inf
                break
        else:
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if _potential_float(gains, m_bar, i, mid) < target else (lo, mid)
            x, step = hi, 1e-9
            while potential_lower(gains, m_bar, i, x, steps) < target:  # the float guess is a little low
                x, step = x * (1 + step), 2 * step
            r[i] = x
    return r


def speed_bound(gains: BoundedGains, V_bar: arb, m_low: float, r: np.ndarray) -> np.ndarray:
    """``|q'_i| <= sqrt(2 V_bar / m_low) + eps tanh(KP1_i r_i)`` on the sublevel set, rounded up, (6,)
    [m/s, rad/s] (``q' = z - eps T`` and ``||z||^2 <= 2 V / m_low``)."""
    base = (2 * V_bar / arb(float(m_low))).sqrt()
    eps = arb(float(gains.epsilon))
    return np.array([ball_upper(base + eps * (arb(float(k)) * arb(float(x))).tanh()) for k, x in zip(gains.KP1, r)])


def dissipation_margin(gains: BoundedGains, xi_chi: float, v_bar: np.ndarray) -> np.ndarray:
    """Per axis, a float <= ``min(h_i(KD_i), h_i(g_i)) - eps xi_chi`` with ``g_i = tanh(KD_i v_i) / v_i``
    (module docstring), shape (6,) [N/(m/s), mixed]. V' <= 0 on the sublevel set where it is >= 0.

    From (30), dropping the LP2 cross term and the projection term (both <= 0), and maximising the
    ``-eps LP1_i T_i^2 - eps LD_i T_i D_i`` part over T_i, each axis contributes at most
    ``q'_i^2 (eps xi_chi - h_i(D_i / q'_i))``; ``D_i / q'_i`` lies in ``[g_i, KD_i]`` for
    ``|q'_i| <= v_i`` and h_i is concave, so its minimum there is at an end.
    """
    g = gains
    eps = arb(float(g.epsilon))
    need = eps * arb(float(xi_chi))
    out = np.empty(6)
    for i in range(6):
        ld, lp1, kd, v = (arb(float(x)) for x in (g.LD[i], g.LP1[i], g.KD[i], v_bar[i]))
        # g_i from below: tanh(kd v) / v falls as v grows, and v_bar is rounded up
        gi = arb(ball_lower((kd * v).tanh() / v)) if v_bar[i] > 0 else kd
        out[i] = min(ball_lower(ld * s - eps * ld ** 2 * s ** 2 / (4 * lp1) - need) for s in (kd, gi))
    return out


def effective_gains(gains: BoundedGains, r: np.ndarray, v_bar: np.ndarray) -> BoundedGains:
    """Gains whose force bound bounds the law on the sublevel set: each L scaled by the largest value
    its tanh takes there (``|T_i| <= tanh(KP1_i r_i)``, ``|S_i| <= tanh(KP2_i r_i^alpha)``,
    ``|D_i| <= tanh(KD_i v_i)``), rounded up. The row-wise bound is linear in the L's, so it carries over."""
    g = gains

    def scaled(L, K, x, power=1.0):
        top = [arb(float(l_)) * (arb(float(k)) * arb(float(v)) ** arb(power)).tanh() for l_, k, v in zip(L, K, x)]
        return np.array([ball_upper(t) if l_ > 0 else 0.0 for t, l_ in zip(top, L)])

    return replace(g, LP1=scaled(g.LP1, g.KP1, r), LP2=scaled(g.LP2, g.KP2, r, g.alpha), LD=scaled(g.LD, g.KD, v_bar))
