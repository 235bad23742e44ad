"""The law's error from bounded sensor noise: proven per-axis bounds over a box of true states.

With ``[sensor] noise_distribution = "uniform"`` the controller reads ``q_k + n_q`` and ``q'_k + n_v`` with
``|n_q,i| <= a_q,i`` and ``|n_v,i| <= a_v,i`` (the amplitudes ``noise_q``, ``noise_qdot``). The law (17)
then commands ``tau_k = J^-T(q_k + n_q) w(q_k + n_q, q'_k + n_v)`` with the task-space bracket

    w(q, q') = Y(q) phi_hat - LP1 Tanh(KP1 dq) - LP2 Tanh(KP2 sig(dq)^alpha) - LD Tanh(KD q'),   dq = q - q_d,

and updates the estimate with ``Y(q_k + n_q)^T z~``, ``z~ = q'_k + n_v + eps Tanh(KP1 (dq_k + n_q))``. This
module bounds, over a box ``[lower, upper]`` of true poses, what the noise changes (docs/certify.md, "Bounded
sensor noise"):

* :func:`law_noise_bound`, per axis j [N, N m]: ``|w(q + n_q, q' + n_v) - w(q, q')|_j``, and with ``force``
  (``|tau_k,i| <= X_i``) also ``|(J(q) - J(q + n_q))^T tau_k|_j``, the part of the held force's error that the
  sampled-data link's hold error does not see;
* :func:`update_noise_bound`, per parameter c [N/kg units mixed]: ``|Y_c(q + n_q)^T z~ - Y_c(q)^T z|``.

The bounds rest on (each term of ``w`` apart):

* Y and J through their partial derivatives over the *measured* box ``[lower - a_q, upper + a_q]``, which holds
  the segment from q to ``q + n_q`` (a box is convex), so by the mean value theorem
  ``|Y_jc(q + n_q) - Y_jc(q)| <= sum_m |dY_jc/dq_m| a_q,m`` (likewise J), with the enclosures of
  :func:`~.sampled.regressor_partials` and :func:`~.sampled.jacobian_partials`; ``|phi_hat_c| <= |phi|_c =
  max(|phi_min_c|, |phi_max_c|)`` (the projection (21));
* tanh is 1-Lipschitz, and ``|tanh x - tanh y| <= 2 tanh(max(|x|, |y|))``: with ``|dq_j| <= r_j`` and
  ``|q'_j| <= v_j`` on the box, ``LP1_j min(KP1_j a_q,j, 2 tanh(KP1_j (r_j + a_q,j)))`` and
  ``LD_j min(KD_j a_v,j, 2 tanh(KD_j (v_j + a_v,j)))``;
* the fractional term only Hoelder: ``|sig(x)^alpha - sig(y)^alpha| <= 2^(1-alpha) |x - y|^alpha`` (same signs:
  ``|x^alpha - y^alpha| <= |x - y|^alpha``; opposite signs: concavity, ``x^alpha + y^alpha <= 2^(1-alpha)
  (x + y)^alpha``), so ``LP2_j min(KP2_j 2^(1-alpha) a_q,j^alpha, 2 tanh(KP2_j (r_j + a_q,j)^alpha))``: it falls
  like ``a^alpha``, not like a;
* the update: ``|z~_j - z_j| <= dz_j = a_v,j + eps min(KP1_j a_q,j, 2 tanh(KP1_j (r_j + a_q,j)))`` and
  ``|z~_j| <= |z_j| + dz_j``, so ``|Y~_c^T z~ - Y_c^T z| <= sum_j dY_jc (|z_j| + dz_j) + sum_j |Y_jc| dz_j`` with
  ``dY_jc = sum_m |dY_jc/dq_m| a_q,m`` and ``sum_j dY_jc |z_j| <= ||dY_c||_2 zeta`` (``||z|| <= zeta``).

Every number is a python-flint ``arb`` ball rounded outward (the partials are outward-rounded floats, which
enter as exact balls); a ``min`` of two proven upper bounds is one. The feedforward of ``feedforward =
"reference"`` reads the reference only, not the sensor: the noise does not change it.
"""

from __future__ import annotations

import numpy as np
from flint import arb

from ..control.gains import BoundedGains
from ..errors import ValidationError
from ..platform import Platform
from .arb import ball_upper, check_box
from .sampled import _a, _up, jacobian_partials, regressor_partials

__all__ = ["noisy_box", "law_noise_bound", "update_noise_bound"]

_SOURCE = "stewart.certify.noise"


def _amplitudes(name: str, value) -> np.ndarray:
    """Six finite amplitudes >= 0 (one number is taken on every axis) [m, rad] or [m/s, rad/s]."""
    try:
        out = np.broadcast_to(np.asarray(value, dtype=float), (6,)).copy()
    except (TypeError, ValueError):
        raise ValidationError(name, value, "one number or six, finite and >= 0", _SOURCE) from None
    if not (np.all(np.isfinite(out)) and np.all(out >= 0)):
        raise ValidationError(name, out.tolist(), "one number or six, finite and >= 0", _SOURCE)
    return out


def _bounds(name: str, value) -> np.ndarray:
    """Optional per-axis bounds (6,) >= 0, ``inf`` allowed (no bound); None: ``inf`` on every axis."""
    if value is None:
        return np.full(6, np.inf)
    try:
        out = np.broadcast_to(np.asarray(value, dtype=float), (6,)).copy()
    except (TypeError, ValueError):
        raise ValidationError(name, value, "one number or six, >= 0 (inf: no bound)", _SOURCE) from None
    if not np.all(out >= 0):  # NaN fails it too
        raise ValidationError(name, out.tolist(), "one number or six, >= 0 (inf: no bound)", _SOURCE)
    return out


def noisy_box(lower, upper, noise_q) -> tuple[np.ndarray, np.ndarray]:
    """The box of measured poses ``[lower - a_q, upper + a_q]`` (6,) each [m, rad], rounded outward:
    every ``q + n_q`` with q in ``[lower, upper]`` and ``|n_q| <= a_q`` lies in it."""
    lo, hi = check_box(lower, upper, "box", _SOURCE)
    a = _amplitudes("noise_q", noise_q)
    return np.nextafter(lo - a, -np.inf), np.nextafter(hi + a, np.inf)


def _partials(model: Platform, lower, upper, noise_q, per_axis: int):
    box = noisy_box(lower, upper, noise_q)
    Ybar, DY = regressor_partials(model, *box, per_axis)
    return box, Ybar, DY


def law_noise_bound(
    model: Platform,
    gains: BoundedGains,
    lower,
    upper,
    noise_q,
    noise_qdot,
    radius=None,
    speed=None,
    force=None,
    per_axis: int = 1,
) -> np.ndarray:
    """A proven per-axis bound of the law's error from bounded sensor noise (module docstring).

    Parameters
    ----------
    model : Platform
        The controllers' model (its Y and J are the law's).
    gains : BoundedGains
        The law's gains and projection bounds.
    lower, upper : array_like, shape (6,) [m, rad]
        The box of true poses q.
    noise_q, noise_qdot : float or array_like, shape (6,) [m, rad], [m/s, rad/s]
        The amplitudes: ``|n_q,i| <= noise_q_i``, ``|n_v,i| <= noise_qdot_i``.
    radius, speed : array_like, shape (6,), optional [m, rad], [m/s, rad/s]
        ``|q_i - q_d,i| <= radius_i`` and ``|q'_i| <= speed_i`` on the box; they cap each tanh difference by
        ``2 tanh(...)``. None: the cap is 2 (``|tanh| <= 1``).
    force : array_like, shape (6,), optional [N]
        ``|tau_k,i| <= force_i`` for the held command; given, the bound also covers
        ``|(J(q) - J(q + n_q))^T tau_k|_j``.
    per_axis : int
        Grid cells per axis of the partials' enclosures (:func:`~.sampled.jacobian_partials`).

    Returns
    -------
    ndarray, shape (6,) [N, N m]
        Floats ``>= |w(q + n_q, q' + n_v) - w(q, q')|_j`` (plus the J term with ``force``) for every q of the
        box, every q' (within ``speed``), every ``phi_hat`` in ``[phi_min, phi_max]`` and every noise within
        its amplitudes.
    """
    if not isinstance(gains, BoundedGains):
        raise ValidationError("gains", type(gains).__name__, "BoundedGains", _SOURCE)
    a_q, a_v = _amplitudes("noise_q", noise_q), _amplitudes("noise_qdot", noise_qdot)
    r = _bounds("radius", radius)
    v = _bounds("speed", speed)
    box, _, DY = _partials(model, lower, upper, a_q, per_axis)
    g = gains
    phi_abs = [_a(max(abs(lo), abs(hi))) for lo, hi in zip(g.phi_min, g.phi_max)]
    alpha = _a(g.alpha)
    two = arb(2)

    def capped(slope_diff: arb, cap_argument) -> arb:
        """``min(slope_diff, 2 tanh(cap_argument))`` as a proven upper bound (cap 2 without a finite argument)."""
        cap = two if cap_argument is None else 2 * cap_argument.tanh()
        return _up(min(ball_upper(slope_diff), ball_upper(cap)))

    X = None
    if force is not None:
        X = _amplitudes("force", force)
        _, DJ = jacobian_partials(model, *box, per_axis)
    out = np.empty(6)
    for j in range(6):
        aq, av = _a(a_q[j]), _a(a_v[j])
        rq = None if not np.isfinite(r[j]) else _a(r[j]) + aq
        vq = None if not np.isfinite(v[j]) else _a(v[j]) + av
        # Y phi_hat: the mean value theorem over the measured box
        x = sum((_a(DY[m, j, c]) * _a(a_q[m]) * phi_abs[c] for c in range(3) for m in range(6)), arb(0))
        x += _a(g.LP1[j]) * capped(_a(g.KP1[j]) * aq, None if rq is None else _a(g.KP1[j]) * rq)
        if g.LP2[j] > 0:
            holder = _a(g.KP2[j]) * two ** (1 - alpha) * aq**alpha if a_q[j] > 0 else arb(0)
            x += _a(g.LP2[j]) * capped(holder, None if rq is None else _a(g.KP2[j]) * rq**alpha)
        x += _a(g.LD[j]) * capped(_a(g.KD[j]) * av, None if vq is None else _a(g.KD[j]) * vq)
        if X is not None:
            x += sum((_a(DJ[m, i, j]) * _a(a_q[m]) * _a(X[i]) for i in range(6) for m in range(6)), arb(0))
        out[j] = ball_upper(x)
    return out


def update_noise_bound(
    model: Platform,
    gains: BoundedGains,
    lower,
    upper,
    noise_q,
    noise_qdot,
    zeta: float,
    radius=None,
    per_axis: int = 1,
) -> np.ndarray:
    """A proven per-parameter bound of the noise's error in the estimate's update (module docstring).

    Parameters
    ----------
    model, gains, lower, upper, noise_q, noise_qdot, radius, per_axis
        As for :func:`law_noise_bound`.
    zeta : float
        ``||z||_2 <= zeta`` on the box, ``z = q' + eps Tanh(KP1 dq)`` at the true state [mixed].

    Returns
    -------
    ndarray, shape (3,)
        Floats ``>= |Y_c(q + n_q)^T z~ - Y_c(q)^T z|`` per mass parameter c, ``z~`` the noisy z read by (20).
    """
    if not isinstance(gains, BoundedGains):
        raise ValidationError("gains", type(gains).__name__, "BoundedGains", _SOURCE)
    if not (isinstance(zeta, (int, float, np.floating, np.integer)) and np.isfinite(zeta) and zeta >= 0):
        raise ValidationError("zeta", zeta, "a finite number >= 0", _SOURCE)
    a_q, a_v = _amplitudes("noise_q", noise_q), _amplitudes("noise_qdot", noise_qdot)
    r = _bounds("radius", radius)
    _, Ybar, DY = _partials(model, lower, upper, a_q, per_axis)
    g, eps = gains, _a(gains.epsilon)
    dz = []
    for j in range(6):
        slope = _a(g.KP1[j]) * _a(a_q[j])
        cap = 2 * (_a(g.KP1[j]) * (_a(r[j]) + _a(a_q[j]))).tanh() if np.isfinite(r[j]) else arb(2)
        dz.append(_a(a_v[j]) + eps * _up(min(ball_upper(slope), ball_upper(cap))))
    out = np.empty(3)
    for c in range(3):
        dY = [sum((_a(DY[m, j, c]) * _a(a_q[m]) for m in range(6)), arb(0)) for j in range(6)]
        x = sum((d**2 for d in dY), arb(0)).sqrt() * _a(zeta)
        x += sum((dY[j] * dz[j] + _a(Ybar[j, c]) * dz[j] for j in range(6)), arb(0))
        out[c] = ball_upper(x)
    return out
