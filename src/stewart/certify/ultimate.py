"""The continuous-time tube along a reference from the loop's dissipation: a level that does not grow with time.

Along a reference the loop (23) has ``V' <= -W + z^T f`` (:mod:`.tracking`: ``f = delta + eps (C_d - C_d^T) T``, the
reference's residual and skew term, ``||f|| <= F`` proven over the tube's regions; the reference's
``-e'^T C_d e' <= c_M ||e'||^2 / 2`` taken from the velocity dissipation, so ``xi_chi`` reads ``xi_chi + c_M /
(2 eps)``; the estimate's rate cancels ``z^T Y phi~`` and the projection's term is <= 0). Adding ``z^T f`` up over
the run, as the growth bound does, gives ``sqrt(V(t)) <= sqrt(V(0)) + F t / sqrt(2 m_low)``: a level that grows
with the duration. Here the dissipation absorbs it instead. With ``V = V_x + V_phi`` as in :mod:`.decay`:

* on the tube ``{V <= L}`` (``|e_i| <= r_i``, ``|e'_i| <= v_i``) :func:`.decay.decay_rate` proves ``W >= W~ >=
  lambda V_x`` and ``z_i^2 <= kappa_i W~_i``;
* the projection keeps ``|phi~_c| <= e_c`` (the box's width, or the larger distance from the true phi to its
  ends), so ``V_phi <= Phi = sum_c e_c^2 / (2 Gamma_c)`` over the adapted parameters, and ``V_x >= V - Phi``;
* *norm*: ``z^T f <= ||z|| F <= sqrt(2 V / m_low) F`` (``V_x >= m_low ||z||^2 / 2`` and ``V_x <= V``), so
  ``V' <= -lambda (V - Phi) + b sqrt(V)``, ``b = F sqrt(2 / m_low)``, which is <= 0 once ``sqrt(V) >= y_u =
  (b + sqrt(b^2 + 4 lambda^2 Phi)) / (2 lambda)``;
* *dissipation*: ``z^T f <= sqrt(sum_i z_i^2 / kappa_i) sqrt(sum_i kappa_i f_i^2) <= sqrt(W~) delta``, ``delta =
  sqrt(max_i kappa_i) F``, so ``V' <= -W~ + sqrt(W~) delta <= 0`` where ``W~ >= delta^2``, which holds once
  ``lambda (V - Phi) >= delta^2``: ``y_u^2 = Phi + delta^2 / lambda``.

A disturbance window adds ``z^T J^T d <= sqrt(2 V) s_d`` (:func:`.decrease.disturbance_growth`). Let t_1 be the
last time before t with ``sqrt(V) <= max(sqrt(V(0)), y_u)``; on ``(t_1, t]`` the dissipation's part is <= 0, so
``d sqrt(V) / dt <= s_d / sqrt(2)`` and

    V(t) <= L_u = (max(sqrt(V(0)), y_u) + growth)^2,    growth = int s_d / sqrt(2),

for every t while the motion stays in the tube and the regions. The rate rests on the tube ``{V <= L}`` it was
proven on; the bound is a proof where ``L_u (1 + margin) <= L`` (then ``{V <= L_u (1 + margin)}`` lies in that tube:
the first time V reached ``L_u (1 + margin)`` every bound held up to it, so V was at most ``L_u`` there).
:func:`continuous_level` looks for such an L by a fixed point: it starts from the largest level whose box fits the
regions' half-width and takes each proven level as the next tube.

The level does not grow with the duration; along a reference it is still claimed over [0, duration] only, since
the reference's bounds (F, c_M, the regions) are proven there. Every number is a python-flint ``arb`` ball
rounded outward.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from flint import arb

from ..control.gains import BoundedGains
from .arb import ball_lower, ball_upper
from .decay import DecayRate, _error_widths, decay_rate
from .decrease import potential_lower, speed_bound, sublevel_radius

__all__ = ["ContinuousLevel", "estimate_share", "continuous_level", "level_from_rate"]

#: Most rounds of the tube's fixed point in :func:`continuous_level`.
ROUNDS = 6


@dataclass(frozen=True)
class ContinuousLevel:
    """The continuous-time loop's level from its dissipation (module docstring).

    Attributes
    ----------
    level : float
        ``L_u`` [J], proven: V stays below it while the motion stays in the regions.
    tube : float
        The level ``L >= L_u`` of the tube the rate was proven on [J].
    rate : DecayRate
        ``lambda`` and its split (:func:`.decay.decay_rate`).
    form : str
        ``"norm"`` or ``"dissipation"``: which bound of ``z^T f`` gave the level.
    ultimate : float
        ``y_u^2`` [J]: the level the loop returns below after the disturbance windows.
    estimate : float
        ``Phi >= V_phi`` [J], the estimate's share of ``y_u^2``.
    """

    level: float
    tube: float
    rate: DecayRate
    form: str
    ultimate: float
    estimate: float

    def to_dict(self) -> dict:
        return {
            "level": self.level,
            "tube": self.tube,
            "rate": self.rate.rate,
            "theta": self.rate.theta,
            "beta": self.rate.beta,
            "limited_by": self.rate.limited_by,
            "form": self.form,
            "ultimate": self.ultimate,
            "estimate": self.estimate,
        }


def estimate_share(gains: BoundedGains, phi_true=None) -> arb:
    """``Phi = sum_c e_c^2 / (2 Gamma_c) >= V_phi`` over the adapted parameters [J] (module docstring); ``phi_true``
    (3,) the plant's parameters, or None for every parameter the projection box allows."""
    e = _error_widths(gains, phi_true)
    return sum((e[c] ** 2 / (2 * arb(float(gains.Gamma[c]))) for c in range(3) if gains.Gamma[c] > 0), arb(0))


def level_from_rate(rate: DecayRate, m_low: float, V0: arb, force: float, Phi: arb, growth: arb):
    """``(L_u, form, y_u^2)`` for a proven rate (module docstring): the smaller of the two forms' levels, as balls.

    ``V0`` bounds V(0) [J], ``force`` ``F >= ||f||`` [N, N m mixed], ``Phi >= V_phi`` [J], ``growth`` the disturbance
    windows' ``int s_d / sqrt(2)`` [sqrt(J)]. None when no rate is proven."""
    if not rate.rate > 0:
        return None
    lam, F = arb(float(rate.rate)), arb(float(force))
    b = F * (2 / arb(float(m_low))).sqrt()
    forms = [("norm", ((b + (b**2 + 4 * lam**2 * Phi).sqrt()) / (2 * lam)) ** 2)]
    if np.all(np.isfinite(rate.kappa)):
        forms.append(("dissipation", Phi + arb(float(np.max(rate.kappa))) * F**2 / lam))
    form, ult = min(forms, key=lambda x: ball_upper(x[1]))
    top = arb(max(ball_upper(V0.sqrt()), ball_upper(ult.sqrt())))
    return (top + growth) ** 2, form, ult


def continuous_level(
    gains: BoundedGains,
    m_bar: float,
    m_low: float,
    xi_chi: float,
    V0: arb,
    force: float,
    growth: arb,
    halfwidth,
    phi_true=None,
    rounds: int = ROUNDS,
    margin: float = 1e-6,
) -> ContinuousLevel | None:
    """The smallest level the fixed point of the module docstring proves, or None.

    Parameters
    ----------
    gains : BoundedGains
    m_bar, m_low : float
        Proven over the regions [kg, kg m^2 mixed].
    xi_chi : float
        ``|chi| <= xi_chi ||e'||^2`` over the regions, with the reference's ``c_M / (2 eps)`` added.
    V0 : arb
        ``>= V(0)`` [J].
    force : float
        ``F >= ||f||`` over the regions [N, N m mixed].
    growth : arb
        The disturbance windows' growth of ``sqrt(V)`` [sqrt(J)] (:func:`.decrease.disturbance_growth`).
    halfwidth : array_like, shape (6,)
        The regions' half-width about the path [m, rad]: the first tube is the largest level whose box fits it.
    phi_true : array_like, shape (3,), optional
        The plant's parameters; None over a payload range (every estimate error the box allows).
    margin : float
        The chain's strict level is ``L_u (1 + margin)`` (``LEVEL_MARGIN``): a level is kept only where that lies in
        the tube its rate was proven on.
    """
    g = gains
    if not (g.epsilon > 0 and m_low > 0 and np.isfinite(m_bar) and np.isfinite(force)):
        return None
    Phi = estimate_share(g, phi_true)
    w = np.asarray(halfwidth, float)
    L = arb(min(potential_lower(g, m_bar, i, float(w[i])) for i in range(6)))
    best = None
    for _ in range(int(rounds)):
        if not ball_upper(L) > 0:
            break
        r = sublevel_radius(g, m_bar, L)
        if not np.all(np.isfinite(r)):
            break
        rate = decay_rate(g, m_bar, xi_chi, r, speed_bound(g, L, m_low, r))[0]
        out = level_from_rate(rate, m_low, V0, force, Phi, growth)
        if out is None:
            break
        level, form, ult = out
        # proven on the tube {V <= L}, the strict level the chain uses, L_u (1 + margin), inside it
        if ball_upper(level * (1 + arb(float(margin)))) <= ball_lower(L):
            if best is None or ball_upper(level) < best.level:
                best = ContinuousLevel(ball_upper(level), ball_upper(L), rate, form, ball_upper(ult), ball_upper(Phi))
            if ball_upper(level) > 0.99 * ball_upper(L):
                break
            L = arb(ball_upper(level * (1 + 2 * arb(float(margin)))))
        else:
            L = arb(ball_upper(level) * 1.05)  # a wider tube, whose rate may be smaller: proven again
    return best
