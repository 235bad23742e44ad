"""The decay link: the sampled-data loop's tube for every t >= 0, from the loop's own dissipation.

Notation as in :mod:`.decrease` and :mod:`.sampled` (``T = Tanh(KP1 dq)``, ``S = Tanh(KP2 sig(dq)^alpha)``,
``D = Tanh(KD q')``, ``z = q' + eps T``, the tube ``{V_x <= V_c}`` inside R with ``|dq_i| <= r_i``,
``|q'_i| <= v_i``). Split (24) as ``V = V_x + V_phi``, ``V_phi = sum_c phi~_c^2 / (2 Gamma_c)``.

**The dissipation, kept.** Between samples ``V_x' = -W + z^T u``, ``u = Y phi~_k + f_s + J^T d + f_n``
(:mod:`.sampled`, step 1; ``f_n`` a law error, e.g. from sensor noise), with

    W = q'^T LD D + eps T^T LP1 T + eps T^T LP2 S + eps T^T LD D - eps chi.

The continuous chain (:func:`.decrease.dissipation_margin`) spends all of ``eps LP1_i T_i^2`` on the
square it completes and drops ``eps LP2_i T_i S_i >= 0`` (T_i and S_i have the sign of dq_i). Here
``LP1 = (1 - theta) LP1 + theta LP1`` (0 < theta < 1): the first part completes the square as there, so

    W >= W~ = sum_i [ c_i q'_i^2 + theta eps LP1_i T_i^2 + eps LP2_i T_i S_i ],
    c_i = min(h_i(KD_i), h_i(g_i)) - eps xi_chi,   h_i(g) = LD_i g - eps LD_i^2 g^2 / (4 (1 - theta) LP1_i),

``g_i = tanh(KD_i v_i) / v_i``, each bracket >= 0 when ``c_i >= 0`` (on R, ``|chi| <= xi_chi ||q'||^2``).

**V_x from above.** ``V_x = z^T M z / 2 - eps^2 T^T M T / 2 + sum_i P_i``, ``P_i = LP1_i / KP1_i ln cosh(KP1_i dq_i)
+ LP2_i I_i(dq_i)``. With Young's inequality in the M-norm (``beta > 0``), ``eps T^T M q' <= beta q'^T M q' / 2
+ eps^2 T^T M T / (2 beta)``, so ``V_x <= sum_i [(1 + beta) m_bar q'_i^2 / 2 + eps^2 m_bar T_i^2 / (2 beta) + P_i]``.
On ``|dq_i| <= r_i``:

* ``ln cosh u <= rho_i tanh^2 u``, ``rho_i = ln cosh(KP1_i r_i) / tanh^2(KP1_i r_i)``: the ratio increases in
  ``|u|`` by the monotone form of l'Hopital's rule (both vanish at 0, and the ratio of their derivatives,
  ``tanh u / (2 tanh u sech^2 u) = cosh^2 u / 2``, increases);
* ``I_i(x) <= |x| |S_i|`` (the integrand does not decrease) and ``|x| <= |T_i| r_i / tanh(KP1_i r_i)``
  (tanh is concave on [0, inf), so ``tanh(k x) / x`` falls): ``I_i <= T_i S_i r_i / tanh(KP1_i r_i)``.

Comparing term by term, ``W~ >= lambda V_x`` on the tube with

    lambda = min_i min( 2 c_i / ((1 + beta) m_bar),
                        theta eps LP1_i / (eps^2 m_bar / (2 beta) + LP1_i rho_i / KP1_i),
                        eps tanh(KP1_i r_i) / r_i  [axes with LP2_i > 0] )          [1/s]

(:func:`decay_rate`; theta and beta from a few candidates, the best proven lambda kept).

**The perturbation.** Per axis, ``|u_j| <= u_j^max = sum_c Ybar_jc w_c + F_j(T_c) + f_n,j`` over a period:
``|phi~_c| <= w_c`` (the projection keeps phi_hat in its box, the true phi is in it; a parameter that is not
adapted equals the plant's, ``phi~_c = 0``), ``F(s)`` the hold error bound of :func:`.sampled.hold_error_bound`,
non-decreasing in s, so ``F(T_c)`` bounds it over the period. The disturbance ``J^T d`` is kept apart.
Two bounds of ``z^T u`` give two rates for ``y = sqrt(V_x)`` (V_x is C^1 between samples and continuous at
them: phi_hat's jumps do not enter it):

* ``"norm"``: ``z^T u <= ||z|| ||u^max||``, ``||z|| <= sqrt(2 V_x / m_low)``: ``y' <= -lambda y / 2 + b``,
  ``b = ||u^max|| / sqrt(2 m_low)``, ultimate ``y_u = 2 b / lambda``;
* ``"dissipation"``: ``z_i^2 <= (1 + g) q'_i^2 + (1 + 1/g) eps^2 T_i^2 <= kappa_i W~_i`` with
  ``kappa_i = 1 / c_i + eps / (theta LP1_i)`` (the best g), so by Cauchy-Schwarz
  ``z^T u <= sqrt(W~) delta``, ``delta^2 = sum_i kappa_i (u_i^max)^2``, and ``V_x' <= -W~ + sqrt(W~) delta``;
  where ``lambda V_x >= delta^2 / 4`` this is at most ``-lambda V_x + sqrt(lambda V_x) delta`` (the right side
  falls in W~ there), ``y' <= -lambda y / 2 + sqrt(lambda) delta / 2``, ultimate ``y_u = delta / sqrt(lambda)``.

The disturbance adds ``z^T J^T d <= sqrt(2 V_x) s_d`` (``z^T M z <= 2 V_x`` on the tube), ``s_d / sqrt(2)`` to y'
inside its windows. By comparison (``Y(t) = max(y(0), y_u) + int_0^t s_d / sqrt(2)`` satisfies ``Y' >= -lambda
Y / 2 + b + s_d / sqrt(2)`` since ``Y >= y_u``, and ``Y >= y_u`` keeps the second form's restriction),
for every t >= 0 while the motion stays in the tube:

    V_x(t) <= V_u = ( max(sqrt(V_x(0)), y_u) + D / sqrt(2) )^2,   D = sum_windows (stop - start) s_d.

**Link: sampled-data tube for every t >= 0** holds when ``V_u < V_c``: at the first time V_x reached V_c every
bound above held up to it, so V_x was at most ``V_u < V_c`` there; no such time exists. After the last window
``y(t) - y_u <= exp(-lambda (t - t_1) / 2) (y(t_1) - y_u)^+``: V_x ends below the ultimate level ``y_u^2``
(ultimate boundedness; with alpha < 1 no sampled loop converges to q_d, so a tube is all there is).
Nothing here uses V_phi, so the level does not grow with the duration. Every number is a ball (python-flint
``arb``) rounded outward; a min of proven lower bounds (a max of upper ones) is one.

**The hold error, state by state** (``state_hold=True``, a set point's law; docs/certify.md derives each step).
``u^max`` takes the hold error at the tube's worst (``|q''| <= a``, the speed bound v, the peak force X). With
``t = t_k + s``, ``xi = (|q'|, |T|)`` (12,) at t:

* H1: ``|q_m(t) - q_m(t_k)| <= s |q'_m(t)| + a s^2 / 2`` (``|q'_m(tau)| <= |q'_m(t)| + a (t - tau)``), so the J, Y
  and LP1 terms of ``f_s`` are ``<= sum_m B_jm (s |q'_m(t)| + a s^2 / 2)``, ``B_jm = sum_i |dJ_ij/dq_m| X_i +
  sum_c |dY_jc/dq_m| |phi|_c + [m = j] LP1_j KP1_j``; the fractional term keeps its Hoelder bound at v;
* H2: ``M q'' = Y phi~_k - LP1 T - LP2 S - LD D + f_s + J^T d - C q'``, so ``||q''(tau)|| <= (P_0 + ||LP1 T||
  + ||LD KD q'|| + c_C ||q'||) / m_low``, ``P_0`` the norm of the constant terms (with the tube-wide ``F``);
* H3: the state at tau from the state at t (``|T_j(tau)| <= |T_j(t)| + KP1_j v_j (t - tau)``,
  ``||q'(tau) - q'(t)|| <= a (t - tau)``): ``|q'_j(t) - q'_j(t_k)| <= drift + (s / m_low) g(xi)``,
  ``g = ||LP1 T|| + ||LD KD q'|| + c_C ||q'||``;
* H4: ``|f_s,j| <= constant_j + (coupling xi)_j + damping_j g(xi)`` (:class:`StateHold`, :func:`state_hold_bound`);
* H5: with ``W~ >= ||y||^2``, ``y = Dg^1/2 xi``, ``Dg = diag(c, theta eps LP1)`` and ``|z| <= |q'| + eps |T|``, the
  state's part of ``z^T f_s`` is ``<= nu W~`` (:func:`absorbed_share`: the Collatz-Wielandt bound of a non-negative
  matrix's spectral radius, and Cauchy-Schwarz for g): ``V_x' <= -(1 - nu) W~ + |z|^T u0``, so the forms hold
  with ``(1 - nu) lambda``, ``kappa / (1 - nu)`` and ``u0`` (the constant, the law's error, the uncancelled
  ``Ybar e``);
* H6: in the form ``"adaptation"`` the estimate's mismatch ``e_c |g_c(t) - g_c(t_k)|`` and the update's overshoot
  ``T Gamma_c g_c(t_k)^2 / 2`` are bounded in the state too (a share ``mu_1`` of W~ by Young, and
  ``(1 + eta) ||Ybar_c||^2 max kappa W~``), or tube-wide, whichever gives the smaller level.

**Along a reference** (step R; the tube's ``reference_rate`` and ``reference_residual`` set, :mod:`.tracking`). The
state is ``xi = (|e'|, |T|)`` with ``e = q - q_d(t)``, and the steps change in three places:

* H1: the pose moves at ``|q'_m| <= |e'_m| + |q_d'_m|``, so the J and Y terms add ``s sum_m B^JY_jm |q_d'_m|`` to the
  constant (``B^JY`` the J and Y parts of ``B``); the LP1 term reads the error, ``|e_j(t) - e_j(t_k)| <= s |e'_j(t)| +
  a s^2 / 2``; the held feedforward adds its ``o_j + rho_j s`` (:func:`.tracking.reference_hold`);
* H2: ``M e'' = M q'' - M q_d''`` and ``ff - M q_d'' - C(q, q') q' = delta - C(q, q' + q_d') e'`` (``C(q, a) b =
  C(q, b) a``), so ``||M e''|| <= P_0 + ||delta|| + ||LP1 T|| + ||LD KD e'|| + c_C ||e'||`` with ``c_C >= ||C(q, w)||``,
  ``w = q' + q_d'``: ``||C(q, w) x|| <= (sum_m n_m |w_m| / 2 + ||n|| ||w||) ||x||`` from ``C(q, w) x = (M'(w) x +
  M'(x) w - [w^T (dM/dq_k) x]_k) / 2``, at ``|w_m| <= u_m + |q_d'_m|``;
* H3, H4: as written, with ``e'`` for ``q'`` (the damping term reads ``Tanh(KD e')``) and ``a >= ||e''||``.

H5 and H6 read only ``xi``, ``W~`` (of ``e``, ``e'``) and the constants, and stand as they are. A persistent force
``||f|| <= F`` acting on z (the reference's residual and skew term) joins ``delta`` as ``sqrt(max_i kappa_i) F``.

**Sensor noise** (:mod:`.noise`): the law's error ``law_error`` (N1) joins ``u`` and the acceleration; the
update reads ``g_c + e_c``, ``|e_c| <= update_error_c`` (N2), so ``G_c + E_c`` bounds what it reads (in ``Phi``,
``J_a``, the drift) and the mismatch grows by ``e_c E_c``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from flint import arb

from ..control.gains import BoundedGains
from .arb import ball_lower, ball_upper
from .sampled import TubeConstants, _up, acceleration_bound, error_bound, hold_error_bound, regressor_rates

__all__ = ["THETAS", "BETAS", "MUS", "DecayRate", "StateHold", "DecayLevel", "decay_rate", "perturbation_bound",
           "state_hold_bound", "absorbed_share", "decay_level", "overshoot_share"]

#: Candidates of the share theta of ``eps LP1 T^2`` kept as position dissipation.
THETAS = tuple(k / 20 for k in range(1, 20))
#: Candidates of Young's weight beta on the cross term ``eps T^T M q'``.
BETAS = (0.125, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0)


def _a(x) -> arb:
    return x if type(x) is arb else arb(float(x))


@dataclass(frozen=True)
class DecayRate:
    """A proven decay rate of V_x on a tube: ``W~ >= rate V_x`` there (module docstring).

    Attributes
    ----------
    rate : float
        ``lambda`` [1/s], a proven lower bound (0 when none is proven: eps = 0 or some ``c_i < 0``).
    theta, beta : float
        The split of ``eps LP1 T^2`` and Young's weight that gave it.
    margin : ndarray, shape (6,)
        ``c_i`` from below [N s/m, N m s/rad] (the velocity dissipation per axis, with theta).
    kappa : ndarray, shape (6,)
        ``kappa_i`` from above, ``z_i^2 <= kappa_i W~_i`` [s/kg, s/(kg m^2)] (``inf`` where ``c_i <= 0``).
    limited_by : str
        Which term set ``rate``: ``"velocity"``, ``"position (LP1)"`` or ``"position (LP2)"``, with its axis.
    """

    rate: float
    theta: float
    beta: float
    margin: np.ndarray
    kappa: np.ndarray
    limited_by: str


def _margins(g: BoundedGains, xi_chi: float, speed, theta: float) -> list[arb]:
    """``c_i`` of the module docstring as balls (their lower ends are what is proven)."""
    eps, keep = _a(g.epsilon), 1 - _a(theta)
    out = []
    for i in range(6):
        ld, lp1, kd, v = (_a(x) for x in (g.LD[i], g.LP1[i], g.KD[i], speed[i]))
        gi = arb(ball_lower((kd * v).tanh() / v)) if speed[i] > 0 else kd  # tanh(kd v) / v falls in v
        h = [ld * s - eps * ld**2 * s**2 / (4 * keep * lp1) for s in (kd, gi)]
        out.append(arb(min(ball_lower(x) for x in h)) - eps * _a(xi_chi))
    return out


def decay_rate(gains: BoundedGains, m_bar: float, xi_chi: float, radius, speed, thetas=THETAS, betas=BETAS) -> list[DecayRate]:
    """Proven decay rates of V_x on the tube ``|dq_i| <= radius_i``, ``|q'_i| <= speed_i`` inside R (module
    docstring), one per theta of ``thetas`` (each with its best beta), best rate first.

    Parameters
    ----------
    gains : BoundedGains
    m_bar, xi_chi : float
        Proven over R: ``m_bar >= lambda_max(M)`` [kg, kg m^2 mixed], ``|chi| <= xi_chi ||q'||^2``.
    radius, speed : array_like, shape (6,)
        The tube's proven bounds [m, rad], [m/s, rad/s].
    """
    g = gains
    eps, mb = _a(g.epsilon), _a(m_bar)
    r = [_a(x) for x in radius]
    out = []
    if not g.epsilon > 0:
        return [DecayRate(0.0, float("nan"), float("nan"), np.full(6, np.nan), np.full(6, np.inf), "eps = 0")]
    # position terms that do not depend on theta or beta: rho_i and the LP2 comparison
    rho = [((_a(g.KP1[i]) * r[i]).cosh().log() / (_a(g.KP1[i]) * r[i]).tanh() ** 2) for i in range(6)]
    lp2 = [(ball_lower(eps * (_a(g.KP1[i]) * r[i]).tanh() / r[i]), f"position (LP2), axis {i}") for i in range(6) if g.LP2[i] > 0]
    for theta in thetas:
        c = _margins(g, xi_chi, speed, theta)
        cl = np.array([ball_lower(x) for x in c])
        kappa = np.array([ball_upper(1 / x + eps / (_a(theta) * _a(g.LP1[i]))) if cl[i] > 0 else np.inf for i, x in enumerate(c)])
        best = None
        for beta in betas:
            bt = _a(beta)
            terms = list(lp2)
            for i in range(6):
                terms.append((ball_lower(2 * c[i] / ((1 + bt) * mb)) if cl[i] > 0 else -np.inf, f"velocity, axis {i}"))
                den = eps**2 * mb / (2 * bt) + _a(g.LP1[i]) * rho[i] / _a(g.KP1[i])
                terms.append((ball_lower(_a(theta) * eps * _a(g.LP1[i]) / den), f"position (LP1), axis {i}"))
            lam, why = min(terms, key=lambda t: t[0])
            if best is None or lam > best[0]:
                best = (lam, beta, why)
        lam, beta, why = best
        out.append(DecayRate(max(float(lam), 0.0), float(theta), float(beta), cl, kappa, why))
    return sorted(out, key=lambda d: -d.rate)


def _error_widths(g: BoundedGains, phi_true) -> list[arb]:
    """``|phi~_c| <= e_c`` for every estimate the projection allows [kg, kg m]: ``phi_max_c - phi_min_c``, or
    ``max(phi_c - phi_min_c, phi_max_c - phi_c)`` with the true ``phi_true``; 0 for a parameter not adapted."""
    out = []
    for c in range(3):
        lo, hi = _a(g.phi_min[c]), _a(g.phi_max[c])
        if not g.Gamma[c] > 0:
            out.append(arb(0))
        elif phi_true is None:
            out.append(arb(ball_upper(hi - lo)))
        else:
            out.append(arb(max(ball_upper(_a(phi_true[c]) - lo), ball_upper(hi - _a(phi_true[c])))))
    return out


def perturbation_bound(
    gains: BoundedGains, tube: TubeConstants, period: float, law_error=None, phi_true=None, cancelled=(), hold=None
) -> np.ndarray:
    """Floats (6,) ``u_j^max >= |Y phi~ + f_s + f_n|_j`` over any period of the sampled loop on the tube
    (module docstring) [N, N m]: ``F_j(period) + law_error_j + sum_c Ybar_jc e_c``.

    ``e_c >= |phi~_c|`` is ``phi_max_c - phi_min_c`` for an adapted parameter (``max(phi_c - phi_min_c,
    phi_max_c - phi_c)`` when ``phi_true`` is given), 0 for one that is not (it equals the plant's), and
    left out for the parameters in ``cancelled`` (the form ``"adaptation"`` keeps their update's cancellation).
    ``law_error`` (6,) [N, N m] bounds a constant per-axis error of the applied law (zeros by default).
    ``hold`` (a :class:`StateHold`) puts its ``constant`` in place of ``F``: the bound of what is left of ``u`` once
    its state-proportional part is absorbed into the dissipation.
    """
    g = gains
    law_error = error_bound("law_error", law_error, 6)
    if hold is None:
        F = hold_error_bound(g, tube, acceleration_bound(g, tube, period, law_error), period)  # non-decreasing in s
    else:
        F = hold.constant
    fn = np.zeros(6) if law_error is None else np.asarray(law_error, float)
    e = _error_widths(g, phi_true)
    out = np.empty(6)
    for j in range(6):
        x = _a(F[j]) + _a(abs(fn[j]))
        for c in range(3):
            if c not in cancelled:
                x += _a(tube.Ybar[j, c]) * e[c]
        out[j] = ball_upper(x)
    return out


@dataclass(frozen=True)
class StateHold:
    """A hold error bound that scales with the state (module docstring, "The hold error, state by state").

    Over any period, at every t in it,

        |f_s,j(t)| <= constant_j + (coupling @ xi(t))_j + damping_j (||LP1 T||_2 + ||LD KD q'||_2 + coriolis ||q'||_2)

    with ``xi = (|q'_1|, ..., |q'_6|, |T_1|, ..., |T_6|)`` the current state's magnitudes (:meth:`bound`).

    Attributes
    ----------
    period : float
        The control period [s].
    constant : ndarray, shape (6,)
        Floats, the part that does not scale with the state [N, N m].
    coupling : ndarray, shape (6, 12)
        Floats >= 0: per axis, the coefficients of ``|q'_m|`` [N s/m, N m s/rad mixed] and ``|T_m|`` [N, N m].
    damping : ndarray, shape (6,)
        ``LD_j KD_j T_c / m_low`` [1/kg mixed]: what the acceleration's state part costs axis j.
    feedback : ndarray, shape (12,)
        ``LD KD`` (6,) and ``LP1`` (6,), the weights of ``||LD KD q'||_2`` and ``||LP1 T||_2`` [N s/m, N].
    coriolis : float
        ``c_C >= ||C q'||_2 / ||q'||_2`` on the tube [kg/s mixed].
    drift : float
        The part of ``|q'_j(t) - q'_j(t_k)|`` that does not scale with the state [m/s, rad/s] (step H3).
    acceleration : float
        ``a >= ||q''||_2`` on the tube [m/s^2, rad/s^2] (:func:`.sampled.acceleration_bound`).
    """

    period: float
    constant: np.ndarray
    coupling: np.ndarray
    damping: np.ndarray
    feedback: np.ndarray
    coriolis: float
    drift: float
    acceleration: float

    def bound(self, qdot, T) -> np.ndarray:
        """The bound (6,) [N, N m] at a state with velocity ``qdot`` (6,) and ``T = Tanh(KP1 dq)`` (6,), in floats
        (for checks against a motion; the proofs use the attributes)."""
        x = np.abs(np.concatenate([np.asarray(qdot, float), np.asarray(T, float)]))
        state = (np.linalg.norm(self.feedback[6:] * x[6:]) + np.linalg.norm(self.feedback[:6] * x[:6])
                 + self.coriolis * np.linalg.norm(x[:6]))
        return self.constant + self.coupling @ x + self.damping * state


def state_hold_bound(gains: BoundedGains, tube: TubeConstants, period: float, phi_true=None,
                     law_error=None) -> StateHold:
    """The hold error's bound in the state at ``period`` [s] on ``tube`` (module docstring, steps H1-H4; along a
    reference, step R: the tube's ``reference_rate`` and ``reference_residual``).

    ``phi_true`` (3,) [kg, kg m], the plant's parameters, tightens ``|phi~_c|`` in the acceleration (the projection
    box's width without it); ``law_error`` (6,) [N, N m], the applied law's error (sensor noise), enters the
    acceleration (the bound itself is of ``f_s``: the perturbation adds ``law_error`` apart)."""
    g, t = gains, tube
    T = _a(period)
    a_max = acceleration_bound(g, t, period, law_error)
    fn = np.zeros(6) if law_error is None else np.abs(np.asarray(law_error, float))
    a = _a(a_max)
    F = hold_error_bound(g, t, a_max, period)  # the tube-wide bound, used inside the acceleration only
    v, r = [_a(x) for x in t.speed], [_a(x) for x in t.radius]
    ve = [_a(x) for x in t.error_rate]  # the error's rate: what T, S and D read (the pose's speed for a set point)
    n = [_a(x) for x in t.mass_partials]
    phi_abs = [_a(max(abs(lo), abs(hi))) for lo, hi in zip(g.phi_min, g.phi_max)]
    e = _error_widths(g, phi_true)
    alpha, m_low = _a(g.alpha), _a(t.m_low)
    ldkd = [_a(g.LD[j]) * _a(g.KD[j]) for j in range(6)]
    norm = lambda xs: sum((x**2 for x in xs), arb(0)).sqrt()  # noqa: E731
    # along a reference (step R of the module docstring) the pose moves at |q'_m| <= |e'_m| + |q_d'_m|
    qd_rate = [arb(0)] * 6 if t.reference_rate is None else [_a(abs(x)) for x in t.reference_rate]
    # H1: |q_m(t) - q_m(t_k)| <= s |q'_m(t)| + a s^2 / 2; the J, Y and LP1 terms are Lipschitz in q
    BJY = [[sum((_a(t.DJ[m, i, j]) * _a(t.force[i]) for i in range(6)), arb(0))
            + sum((_a(t.DY[m, j, c]) * phi_abs[c] for c in range(3)), arb(0)) for m in range(6)] for j in range(6)]
    B = [[BJY[j][m] + (_a(g.LP1[j]) * _a(g.KP1[j]) if m == j else arb(0)) for m in range(6)] for j in range(6)]
    # H2: ||M e''(tau)|| <= P0 + ||LP1 T(tau)|| + ||LD KD e'(tau)|| + cC ||e'(tau)||; for a set point e = dq, and
    # cC >= ||C(q, q')||; along a reference M e'' holds -C(q, q' + q_d') e' and the residual delta (step R)
    if t.reference_rate is None:
        cC = sum((nm * vm for nm, vm in zip(n, v)), arb(0)) + norm(v) * norm(n) / 2
    else:
        w = [vm + qm for vm, qm in zip(v, qd_rate)]  # |q' + q_d'| <= u + |q_d'|
        cC = sum((nm * wm for nm, wm in zip(n, w)), arb(0)) / 2 + norm(w) * norm(n)
    lp2_cap = [(_a(g.LP2[j]) * (_a(g.KP2[j]) * r[j] ** alpha).tanh()) if g.LP2[j] > 0 else arb(0) for j in range(6)]
    p0 = [sum((_a(t.Ybar[j, c]) * e[c] for c in range(3)), arb(0)) + _a(F[j])
          + sum((_a(t.Jbar[i, j]) * _a(t.leg_disturbance[i]) for i in range(6)), arb(0)) + lp2_cap[j] + _a(fn[j])
          for j in range(6)]
    P0 = norm(p0) + _a(t.reference_residual)
    # H3: the state at tau from the state at t: |T_j(tau)| <= |T_j(t)| + KP1_j v_j (t - tau), |q'(tau) - q'(t)| <= a (t - tau)
    R = norm([_a(g.LP1[j]) * _a(g.KP1[j]) * ve[j] for j in range(6)]) + (arb(max(ball_upper(x) for x in ldkd)) + cC) * a
    drift = (T * P0 + T**2 * R / 2) / m_low  # the part of |q'_j(t) - q'_j(t_k)| that does not scale with xi(t)
    constant, coupling = np.empty(6), np.zeros((6, 12))
    for j in range(6):
        holder = arb(0)
        if g.LP2[j] > 0:  # the fractional term: only Hoelder, kept at the tube's speed
            slope = _a(g.KP2[j]) * arb(2) ** (1 - alpha) * (ve[j] * T) ** alpha
            holder = _a(g.LP2[j]) * _up(min(ball_upper(slope), ball_upper(2 * (_a(g.KP2[j]) * r[j] ** alpha).tanh())))
        # the reference's share: the pose's motion at |q_d'| under J and Y, and the held feedforward
        moving = T * sum((BJY[j][m] * qd_rate[m] for m in range(6)), arb(0))
        if t.reference_hold is not None:
            moving += _a(t.reference_hold[0, j]) + _a(t.reference_hold[1, j]) * T
        # H4: the damping term, |D_j(t) - D_j(t_k)| <= KD_j |q'_j(t) - q'_j(t_k)|
        # the pose's own acceleration, ||q''|| <= ||e''|| + ||q_d''||, moves J and Y
        pose = _a(t.reference_acceleration) * T**2 / 2 * sum(BJY[j], arb(0))
        constant[j] = ball_upper(a * T**2 / 2 * sum(B[j], arb(0)) + pose + holder + ldkd[j] * drift + moving)
        coupling[j, :6] = [ball_upper(T * x) for x in B[j]]  # H1 scales with |q'| alone
    damping = np.array([ball_upper(x * T / m_low) for x in ldkd])
    feedback = np.array([ball_upper(x) for x in ldkd] + [ball_upper(_a(x)) for x in g.LP1])
    return StateHold(float(period), constant, coupling, damping, feedback, ball_upper(cC), ball_upper(drift), a_max)


def _roots(gains: BoundedGains, rate: DecayRate) -> list[arb] | None:
    """``sqrt(Dg)`` (12,) as balls, ``Dg = (c_1..c_6, theta eps LP1_1..6)`` the weights of ``W~ >= xi^T Dg xi``
    (the LP2 term dropped); None when one is not proven positive."""
    eps = _a(gains.epsilon)
    weights = [arb(float(c)) for c in rate.margin] + [_a(rate.theta) * eps * _a(gains.LP1[i]) for i in range(6)]
    if not all(w > 0 for w in weights):
        return None
    return [w.sqrt() for w in weights]


def _feedback_weight(hold: StateHold, root: list[arb]) -> arb:
    """``omega`` with ``||LP1 T|| + ||LD KD q'|| + c_C ||q'|| <= omega ||y||``, ``y = Dg^1/2 xi`` (step H5)."""
    fb = [arb(float(x)) for x in hold.feedback]
    v_part = max(ball_upper(fb[i] / root[i]) for i in range(6))
    t_part = max(ball_upper(fb[6 + i] / root[6 + i]) for i in range(6))
    c_part = max(ball_upper(arb(float(hold.coriolis)) / root[i]) for i in range(6))
    return arb(v_part) + arb(t_part) + arb(c_part)


def absorbed_share(gains: BoundedGains, rate: DecayRate, hold: StateHold) -> float:
    """A float ``nu`` with ``sum_j |z_j| (|f_s,j| - constant_j) <= nu W~`` on the tube (module docstring, step H5):
    the share of the kept dissipation ``W~`` (of ``rate``'s theta) that the hold error's state part uses.

    ``|z| <= P xi = |q'| + eps |T|``; the linear part ``xi^T sym(P^T coupling) xi <= rho(A) ||y||^2`` with
    ``A = Dg^-1/2 sym(P^T coupling) Dg^-1/2 >= 0`` (Collatz-Wielandt: ``rho(A) <= max_a (A w)_a / w_a`` for every
    ``w > 0``); the acceleration's part by Cauchy-Schwarz. ``inf`` when some weight is not proven positive."""
    g = gains
    eps = _a(g.epsilon)
    root = _roots(g, rate)
    finite = np.all(np.isfinite(hold.coupling)) and np.all(np.isfinite(hold.damping)) and np.isfinite(hold.coriolis)
    if root is None or not finite:  # e.g. an unbounded force on the tube: nothing to absorb into
        return np.inf
    Hc = [[arb(float(x)) for x in row] for row in hold.coupling]
    # (P^T H)_ab: row a of P^T picks |q'_a| (a < 6) or eps |T_(a-6)|, both against axis a mod 6 of H
    PH = [[(Hc[a][b] if a < 6 else eps * Hc[a - 6][b]) for b in range(12)] for a in range(12)]
    A = [[(PH[a][b] + PH[b][a]) / (2 * root[a] * root[b]) for b in range(12)] for a in range(12)]
    mid = np.array([[float(x.mid()) for x in row] for row in A])
    w = np.abs(np.linalg.eigh(mid)[1][:, -1])  # near the Perron vector: any w > 0 gives a bound
    w = np.maximum(w, 1e-12 * w.max()) if w.max() > 0 else np.ones(12)
    linear = max(ball_upper(sum((A[a][b] * arb(float(w[b])) for b in range(12)), arb(0)) / arb(float(w[a])))
                 for a in range(12))
    # the acceleration's part: sum_j |z_j| damping_j <= alpha^T xi <= ||Dg^-1/2 alpha|| ||y||
    alpha = [arb(float(x)) for x in hold.damping] + [eps * arb(float(x)) for x in hold.damping]
    a_norm = sum(((x / root[i]) ** 2 for i, x in enumerate(alpha)), arb(0)).sqrt()
    return ball_upper(arb(linear) + a_norm * _feedback_weight(hold, root))

@dataclass(frozen=True)
class DecayLevel:
    """The decay link's numbers on a tube at one control period (module docstring).

    For every t >= 0 while the motion stays in the tube, ``V_x(t) <= level``; after the disturbance windows
    ``V_x`` ends below ``ultimate``.

    Attributes
    ----------
    period : float
        The control period [s].
    rate, theta, beta : float
        The decay rate ``lambda`` [1/s] and the split and weight that gave it (:class:`DecayRate`).
    limited_by : str
        The term that set the rate.
    perturbation : ndarray, shape (6,)
        ``u^max`` [N, N m] of the form kept (:func:`perturbation_bound`).
    form : str
        Which bound gave the smallest level: ``"norm"``, ``"dissipation"`` or ``"adaptation"`` (module
        docstring); ``"-"`` when no rate is proven.
    cancelled : tuple of int
        The parameters whose update's cancellation the form ``"adaptation"`` keeps (empty otherwise).
    V0 : float
        ``>= V_x(0)`` [J].
    ultimate : float
        The ultimate level [J]: ``y_u^2``, or ``U_u + T_c sum_c e_c G_c`` for ``"adaptation"``.
    disturbance : float
        The disturbance windows' share of ``level`` [J].
    level, candidate : float
        ``V_u`` [J], proven, and the tube's level ``V_c`` [J].
    hold : str
        Which bound of the hold error gave ``level``: ``"tube"`` (the tube's worst case, :mod:`.sampled`) or
        ``"state"`` (:func:`state_hold_bound`, its state-proportional part absorbed into the dissipation).
    absorbed : float
        With ``"state"``, the share ``nu`` of ``W~`` that absorbed it (:func:`absorbed_share`); ``rate`` is then
        ``(1 - nu) lambda``. NaN with ``"tube"``.
    overshoot : float
        A diagnostic, not a bound: ``T_c sum_c Gamma_c ||Ybar_c||^2 / (m_low lambda)`` over the adapted parameters,
        ``lambda`` the largest rate proven on the tube. The update's overshoot ``T_c Gamma_c g_c^2 / 2`` a second,
        bounded over the tube (``|g_c| <= ||Ybar_c|| zeta``, ``zeta = sqrt(2 V_c / m_low)`` on the chains' tubes), is
        this share of the kept dissipation ``lambda V_c``, whatever ``V_c``: at 1 or more the form ``"adaptation"``
        with that bound cannot close on any tube with these constants. NaN with nothing adapted or no rate.
    """

    period: float
    rate: float
    theta: float
    beta: float
    limited_by: str
    perturbation: np.ndarray
    form: str
    cancelled: tuple
    V0: float
    ultimate: float
    disturbance: float
    level: float
    candidate: float
    hold: str = "tube"
    absorbed: float = float("nan")
    overshoot: float = float("nan")

    @property
    def holds(self) -> bool:
        """``V_u < V_c``: the tube is invariant for every t >= 0."""
        return bool(self.level < self.candidate)

    def to_dict(self) -> dict:
        fin = lambda x: float(x) if np.isfinite(x) else None  # noqa: E731
        return {
            "period": self.period,
            "rate": fin(self.rate),
            "theta": fin(self.theta),
            "beta": fin(self.beta),
            "limited_by": self.limited_by,
            "perturbation": [fin(x) for x in self.perturbation],
            "form": self.form,
            "cancelled": list(self.cancelled),
            "V0": fin(self.V0),
            "ultimate": fin(self.ultimate),
            "disturbance": fin(self.disturbance),
            "level": fin(self.level),
            "candidate": fin(self.candidate),
            "holds": self.holds,
            "hold": self.hold,
            "absorbed": fin(self.absorbed),
            "overshoot": fin(self.overshoot),
        }


def _with_persistent(delta2: arb, share: arb) -> arb:
    """``(sqrt(delta2) + share)^2``, and ``delta2`` itself when the share is an exact zero (the same ball)."""
    return delta2 if share == 0 else (delta2.sqrt() + share) ** 2


#: Young's weights mu of the form "adaptation": ``sqrt(W~) delta <= mu W~ + delta^2 / (4 mu)``.
MUS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9)
#: How many of the best rates (of :func:`decay_rate`'s thetas) the state's hold bound is tried with: it costs
#: about ten times the tube's per rate, and the best level comes from one of the best rates.
STATE_RATES = 6
#: Shares ``mu_1`` of ``W~`` the estimate's mismatch may take in the state form (step H6).
MISMATCH_SHARES = (0.02, 0.05, 0.1, 0.2, 0.3)
#: Weights ``eta`` of ``(x + y)^2 <= (1 + eta) x^2 + (1 + 1/eta) y^2`` for the update's overshoot (step H6).
OVERSHOOT_ETAS = (0.25, 1.0, 4.0)


def decay_level(
    gains: BoundedGains,
    tube: TubeConstants,
    m_bar: float,
    xi_chi: float,
    V0: float,
    period: float,
    law_error=None,
    phi_true=None,
    phi_tilde0=None,
    rates: list[DecayRate] | None = None,
    update_error=None,
    state_hold: bool = False,
    persistent: float = 0.0,
) -> DecayLevel:
    """The proven ``V_u`` of the sampled loop at ``period`` [s] for every t >= 0 on ``tube`` (module docstring).

    Parameters
    ----------
    gains : BoundedGains
    tube : TubeConstants
        The tube ``{V_x <= V_c}`` and its proven bounds (:mod:`.sampled`).
    m_bar, xi_chi : float
        Proven over R.
    V0 : float
        ``>= V_x(0)`` [J]: V(0) without the estimate's term ``V_phi``.
    period : float
        The control period [s].
    law_error : array_like, shape (6,), optional
        ``|f_n,j| <=`` a constant per-axis error of the applied law [N, N m] (zeros by default).
    phi_true, phi_tilde0 : array_like, shape (3,), optional
        The plant's parameters (tighter ``|phi~_c|``) and the initial estimate error ``phi_hat(0) - phi`` [kg, kg m]
        (the form ``"adaptation"`` starts from ``V_phi(0)``; ``e_c^2 / (2 Gamma_c)`` per parameter without it).
    rates : list of DecayRate, optional
        :func:`decay_rate` on this tube (it does not depend on the period), to save its cost.
    update_error : array_like, shape (3,), optional
        ``|e_c| <=`` the error of the update's ``Y_c^T z`` from sensor noise (:func:`.noise.update_noise_bound`).
    state_hold : bool
        Also bound the hold error in the state (:func:`state_hold_bound`, steps H1-H6 of the module docstring): a set
        point's tube, or one along a reference that carries ``reference_rate`` (step R); ignored on other tubes.
    persistent : float
        ``F >= ||f||`` [N, N m mixed] of a force ``f`` that acts on z at every time (along a reference, its
        residual and skew term: :mod:`.tracking`). It joins ``u`` by Minkowski's inequality: ``||u^max|| + F`` in the
        form "norm", ``delta + sqrt(max_i kappa_i) F`` in the others (``sum_i kappa_i f_i^2 <= max_i kappa_i F^2``).

    Every theta is tried with every form (and, for ``"adaptation"``, every non-empty set of adapted parameters
    whose cancellation is kept, and the weights :data:`MUS`), with the tube's hold error bound and, with
    ``state_hold``, the state's; the smallest level is kept (a min of proven upper bounds).

    Raises
    ------
    ValidationError
        When ``law_error`` or ``update_error`` is not 6 (3) finite numbers >= 0, or ``persistent`` not one.
    """
    g = gains
    law_error, update_error = error_bound("law_error", law_error, 6), error_bound("update_error", update_error, 3)
    rates = decay_rate(g, m_bar, xi_chi, tube.radius, tube.error_rate) if rates is None else rates
    T = _a(period)
    e = _error_widths(g, phi_true)
    adapted = [c for c in range(3) if g.Gamma[c] > 0]
    pt0 = None if phi_tilde0 is None else np.asarray(phi_tilde0, float)
    y0, V0b = _a(V0).sqrt(), _a(V0)
    F = _a(float(error_bound("persistent", [persistent], 1)[0]))
    D = _a(tube.disturbance)
    dist_sqrt = D / arb(2).sqrt()  # the windows add at most D / sqrt(2) to the square root of each form's bound
    # the update reads g_c + e_c with |e_c| <= E_c (sensor noise): G_c + E_c bounds what it reads, and the
    # mismatch between the update and the true g_c(t) grows by e_c E_c (module docstring, "Sensor noise")
    E = [arb(0)] * 3 if update_error is None else [_a(abs(x)) for x in np.asarray(update_error, float)]
    GL = [(G + E[c], L) for c, (G, L) in enumerate(regressor_rates(g, tube, acceleration_bound(g, tube, period, law_error)))]
    sets = [tuple(c for k, c in enumerate(adapted) if mask >> k & 1) for mask in range(1, 2 ** len(adapted))]
    us = {C: perturbation_bound(g, tube, period, law_error, phi_true, cancelled=C) for C in [(), *sets]}
    # the state's hold bound is of a set point's law: along a reference (a tube with a feedforward) it is not used
    set_point = tube.feedforward is None and tube.reference_hold is None and not tube.reference_acceleration > 0
    # along a reference the state's bound needs the reference's rate and residual (step R of the module docstring)
    use_state = state_hold and (set_point or tube.reference_rate is not None) and g.epsilon > 0
    state = state_hold_bound(g, tube, period, phi_true, law_error) if use_state else None
    us_state = {} if state is None else {
        C: perturbation_bound(g, tube, period, law_error, phi_true, cancelled=C, hold=state) for C in [(), *sets]}
    best = None

    def keep(level, d, name, C, ultimate, share, u, hold, nu):
        nonlocal best
        if best is None or level < best[0]:
            best = (level, d, name, C, ultimate, share, u, hold, nu)

    def forms(d: DecayRate, u_of: dict, hold: str, nu: float, adaptation: bool = True):
        """Every form's level with the rate ``d`` and the perturbations ``u_of`` (per cancelled set)."""
        lam = _a(d.rate)
        U = [_a(x) for x in u_of[()]]
        # ||u^max|| + F (adding an exact zero leaves the ball as it was)
        plain = [("norm", 2 * (sum((x**2 for x in U), arb(0)).sqrt() + F) / ((2 * _a(tube.m_low)).sqrt() * lam))]
        finite = bool(np.all(np.isfinite(d.kappa)))
        # the persistent force's share of delta: sqrt(max_i kappa_i) F (Minkowski)
        Fk = _a(float(np.max(d.kappa))).sqrt() * F if finite else arb(0)
        if finite:
            delta2 = _with_persistent(sum((_a(k) * x**2 for k, x in zip(d.kappa, U)), arb(0)), Fk)
            plain.append(("dissipation", (delta2 / lam).sqrt()))
        for name, yu in plain:
            top = arb(max(ball_upper(y0), ball_upper(yu)))
            level = ball_upper((top + dist_sqrt) ** 2)
            keep(level, d, name, (), ball_upper(yu**2), ball_upper((top + dist_sqrt) ** 2 - top**2), u_of[()], hold, nu)
        if not (finite and adaptation):
            return
        for C in sets:
            delta2 = _with_persistent(sum((_a(k) * _a(x) ** 2 for k, x in zip(d.kappa, u_of[C])), arb(0)), Fk)
            gam = {c: _a(g.Gamma[c]) for c in C}
            drift = sum((T * e[c] * GL[c][0] for c in C), arb(0))  # |V_phi^virt - V_phi(t_k)| <= T sum e_c G_c
            Phi = sum((e[c] ** 2 / (2 * gam[c]) for c in C), arb(0)) + drift
            Ja = T**2 * sum((gam[c] * GL[c][0] ** 2 for c in C), arb(0)) / 2
            Pa = sum((e[c] * (T * GL[c][1] + E[c]) for c in C), arb(0))
            if pt0 is None:
                U0 = V0b + sum((e[c] ** 2 / (2 * gam[c]) for c in C), arb(0))
            else:
                U0 = V0b + sum((_a(pt0[c]) ** 2 / (2 * gam[c]) for c in C), arb(0))
            for mu in MUS:
                m = _a(mu)
                Uu = Ja + Phi + (delta2 / (4 * m) + Pa + Ja / T) / ((1 - m) * lam)
                top = arb(max(ball_upper(U0 + drift), ball_upper(Uu + drift))).sqrt()
                keep(ball_upper((top + dist_sqrt) ** 2), d, "adaptation", C, ball_upper(Uu + drift),
                     ball_upper((top + dist_sqrt) ** 2 - top**2), u_of[C], hold, nu)

    # per parameter: ||(sum_m DY_mjc v_m)_j||_2 (|Y_c(q) - Y_c(q_k)| per unit time) and ||Ybar_c||_2^2
    v = [_a(x) for x in tube.speed]
    dyv = [sum((sum((_a(tube.DY[m, j, c]) * v[m] for m in range(6)), arb(0)) ** 2 for j in range(6)), arb(0)).sqrt()
           for c in range(3)]
    ysq = [sum((_a(tube.Ybar[j, c]) ** 2 for j in range(6)), arb(0)) for c in range(3)]

    def state_adaptation(d: DecayRate, nu_h: float):
        """The form "adaptation" with the hold error's state part absorbed (share ``nu_h``), and the estimate's
        mismatch and the update's overshoot each either tube-wide (as in :func:`forms`) or in the state too
        (module docstring, step H6). The weights are screened in floats; the best is proven in arb."""
        root = _roots(g, d)
        if root is None or not np.all(np.isfinite(d.kappa)):
            return
        lam, eps, a = _a(d.rate), _a(g.epsilon), _a(state.acceleration)
        omega, kmax, lag = _feedback_weight(state, root), _a(max(d.kappa)), T / _a(tube.m_low)
        Fk = _a(float(np.max(d.kappa))).sqrt() * F  # the persistent force's share of delta (Minkowski)
        for C in sets:
            delta2 = _with_persistent(sum((_a(k) * _a(x) ** 2 for k, x in zip(d.kappa, us_state[C])), arb(0)), Fk)
            gam = {c: _a(g.Gamma[c]) for c in C}
            drift = sum((T * e[c] * GL[c][0] for c in C), arb(0))
            Phi = sum((e[c] ** 2 / (2 * gam[c]) for c in C), arb(0)) + drift
            Ja = T**2 * sum((gam[c] * GL[c][0] ** 2 for c in C), arb(0)) / 2
            tilde0 = [e[c] if pt0 is None else _a(pt0[c]) for c in range(3)]
            U0 = V0b + sum((tilde0[c] ** 2 / (2 * gam[c]) for c in C), arb(0))
            # the mismatch sum_C e_c |g_c(t) - g_c(t_k)|: tube-wide, or constA + B1 ||y|| (H3 for |z(t) - z_k|)
            constA = sum((e[c] * (sum((_a(tube.Ybar[j, c]) * (_a(state.drift) + eps * _a(g.KP1[j]) * a * T**2 / 2)
                                       for j in range(6)), arb(0)) + _a(tube.zeta) * T * dyv[c]) for c in C), arb(0))
            beta = [sum((e[c] * _a(tube.Ybar[m, c]) for c in C), arb(0)) * eps * _a(g.KP1[m]) * T for m in range(6)]
            B1 = (sum(((beta[m] / root[m]) ** 2 for m in range(6)), arb(0)).sqrt()
                  + sum((e[c] * _a(tube.Ybar[j, c]) for c in C for j in range(6)), arb(0)) * lag * omega)
            noise = sum((e[c] * E[c] for c in C), arb(0))  # |g_c(t_k) - g~_c(t_k)| <= E_c
            mismatch = [(arb(0), sum((e[c] * T * GL[c][1] for c in C), arb(0)) + noise)]
            mismatch += [(_a(m1), constA + noise + B1**2 / (4 * _a(m1))) for m1 in MISMATCH_SHARES]
            # the overshoot T sum_C Gamma_c g_c(t_k)^2 / 2: tube-wide, or (1 + eta) g_c(t)^2 + (1 + 1/eta) (L_c T)^2
            YY = sum((gam[c] * ysq[c] for c in C), arb(0))
            LL = sum((gam[c] * (GL[c][1] * T + E[c]) ** 2 for c in C), arb(0))  # (|g_c(t_k) - g_c(t)| + E_c)^2
            overshoot = [(arb(0), Ja / T)]
            overshoot += [(T * (1 + _a(h)) / 2 * YY * kmax, T * (1 + 1 / _a(h)) / 2 * LL) for h in OVERSHOOT_ETAS]
            # screen the weights in floats (a choice, not a proof), then prove the chosen one
            base, d2, rate = ball_upper(Ja + Phi), ball_upper(delta2), float(d.rate)
            m_f = [(ball_upper(a_), ball_upper(b_)) for a_, b_ in mismatch]
            o_f = [(ball_upper(a_), ball_upper(b_)) for a_, b_ in overshoot]
            best_float, choice = np.inf, None
            for i1, (s1, k1) in enumerate(m_f):
                for i2, (s2, k2) in enumerate(o_f):
                    for mu in MUS:
                        share = nu_h + s1 + s2 + mu
                        if share < 1:
                            x = base + (d2 / (4 * mu) + k1 + k2) / ((1 - share) * rate)
                            if x < best_float:
                                best_float, choice = x, (i1, i2, mu)
            if choice is None:
                continue
            (s1, k1), (s2, k2), mu = mismatch[choice[0]], overshoot[choice[1]], choice[2]
            share = _a(nu_h) + s1 + s2 + _a(mu)
            Uu = Ja + Phi + (delta2 / (4 * _a(mu)) + k1 + k2) / ((1 - share) * lam)
            top = arb(max(ball_upper(U0 + drift), ball_upper(Uu + drift))).sqrt()
            rec = replace(d, rate=max(ball_lower((1 - share) * lam), 0.0))
            keep(ball_upper((top + dist_sqrt) ** 2), rec, "adaptation", C, ball_upper(Uu + drift),
                 ball_upper((top + dist_sqrt) ** 2 - top**2), us_state[C], "state", ball_upper(share))

    for rank, d in enumerate(rates):
        if not d.rate > 0:
            continue
        forms(d, us, "tube", float("nan"))
        if state is None or rank >= STATE_RATES:
            continue
        nu = absorbed_share(g, d, state)
        if not nu < 1:
            continue
        # (1 - nu) W~ is what is left to dissipate: the rate falls by (1 - nu), kappa (z_i^2 <= kappa_i W~_i) grows
        left = 1 - _a(nu)
        kappa = np.array([ball_upper(_a(k) / left) if np.isfinite(k) else np.inf for k in d.kappa])
        kept = replace(d, rate=max(ball_lower(_a(d.rate) * left), 0.0), kappa=kappa)
        if kept.rate > 0:
            forms(kept, us_state, "state", float(nu), adaptation=False)
            state_adaptation(d, float(nu))
    if best is None:
        d = rates[0]
        return DecayLevel(
            float(period),
            0.0,
            d.theta,
            d.beta,
            d.limited_by,
            us[()],
            "-",
            (),
            float(V0),
            np.inf,
            np.inf,
            np.inf,
            float(tube.level),
        )
    level, d, name, C, ultimate, share, u, hold, nu = best
    return DecayLevel(
        float(period), d.rate, d.theta, d.beta, d.limited_by, u, name, C, float(V0), ultimate, share, level,
        float(tube.level), hold, nu, overshoot_share(g, tube, period, rates)
    )


def overshoot_share(gains: BoundedGains, tube: TubeConstants, period: float, rates: list[DecayRate]) -> float:
    """The tube-wide overshoot ``T_c sum_c Gamma_c G_c^2 / 2`` a second, ``G_c = ||Ybar_c|| zeta`` as in
    :func:`.sampled.regressor_rates`, over ``lambda V_c``, ``lambda`` the largest of ``rates``: ``T_c sum_c Gamma_c
    ||Ybar_c||^2 / (m_low lambda)`` where ``zeta^2 = 2 V_c / m_low`` (:attr:`DecayLevel.overshoot`; a diagnostic in
    floats, not a bound); NaN with nothing adapted or no positive rate."""
    lam = max((d.rate for d in rates if d.rate > 0), default=0.0)
    adapted = [c for c in range(3) if gains.Gamma[c] > 0]
    if not (adapted and lam > 0 and tube.level > 0):
        return float("nan")
    ysq = np.sum(np.asarray(tube.Ybar, float) ** 2, axis=0)
    per_second = sum(float(period) * float(gains.Gamma[c]) * float(ysq[c]) * float(tube.zeta) ** 2 / 2 for c in adapted)
    return per_second / (lam * float(tube.level))
