"""Theorem 1's Conditions 1-3 for TCAC (17), with the constants they need estimated honestly.

Constants (Properties 1-2 and the definition after (29)), over a region of task space:

* ``m_bar`` = max lambda_max(M(q)), ``m_low`` = min lambda_min(M(q)), ``mu_M`` = max ||M(q)||_2
  (= m_bar, M being symmetric positive definite);
* ``xi_chi``: the smallest constant with ``|chi| <= xi_chi ||q'||^2``, where (reading explained
  below) ``chi = q'^T KP1 diag(Sech^2(KP1 dq)) M q' + Tanh(KP1 dq)^T (M' - C) q'``.

The paper's definition after (29) writes ``epsilon`` in front of the second term of chi and then
uses ``epsilon chi`` in (30). Differentiating the cross term ``epsilon Tanh(KP1 dq)^T M q'`` of
(24) and substituting (23) gives ``epsilon [ (KP1 Sech^2 q')^T M q' + Tanh^T (M' - C) q' ]``, so
(30) follows from (29) only if chi carries no epsilon of its own: that is the reading used here.
``KP1 q'^T diag(...)`` is read as ``(KP1 q')^T diag(...)`` (diagonal matrices commute).

chi is a quadratic form in q': with ``A_j = dM/dq_j``, Christoffel C gives
``(M' - C) q' = 1/2 [q'^T A_j q']_j``, so ``chi = q'^T S(q) q'`` with
``S = KP1 diag(Sech^2(KP1 dq)) M + 1/2 sum_j Tanh(KP1 dq)_j A_j``. The maximum of |chi| over
unit q' at a given q is therefore exact (the spectral radius of sym(S)); only q is sampled.

Every maximum over the region is estimated by seeded sampling (uniform plus the 64 corners) and
a local L-BFGS-B refinement of the worst sample: a lower estimate of the true maximum.
"""

from __future__ import annotations

import numpy as np

from ..control.functions import Tanh, ln_cosh, tanh_sig_integral
from ..control.gains import BoundedGains
from ..dynamics import coriolis_matrix, mass_matrix, mass_matrix_partials
from ..dynamics.christoffel import _COMPLEX_STEP
from ..dynamics.model import _mass_matrices
from ..platform import Platform
from .bounds import _batched, box_corners, refine_max

__all__ = ["default_region", "mass_bounds", "chi", "chi_matrix", "chi_radii", "xi_chi_estimate", "V_M",
           "theorem1_conditions", "SATISFIED", "VIOLATED", "UNDECIDED"]

#: A condition's status: proven, refuted by a witness, or neither (the method reached no decision).
SATISFIED, VIOLATED, UNDECIDED = "satisfied", "violated", "undecided"
#: Relative margin a sampled estimate must clear to call a condition satisfied.
MARGIN = 0.10
_SAMPLED = ("estimated by sampling ({n} seeded uniform samples of the region plus its 64 corners, seed {seed}, "
            "worst sample refined by L-BFGS-B): a lower estimate of the true maximum")


def default_region(q0, qd, pad: float = 0.10) -> tuple[np.ndarray, np.ndarray]:
    """The axis-aligned box spanned by q0 and qd, widened on each side by ``pad`` times its width
    (an axis where q0 and qd agree stays a single value). Shapes (6,), (6,) [m, rad]."""
    q0, qd = np.asarray(q0, dtype=float), np.asarray(qd, dtype=float)
    lo, hi = np.minimum(q0, qd), np.maximum(q0, qd)
    w = hi - lo
    return lo - pad * w, hi + pad * w


def _samples(lower, upper, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.vstack([box_corners(lower, upper), rng.uniform(lower, upper, (int(n), 6))])


def mass_bounds(platform: Platform, lower, upper, samples: int = 2000, seed: int = 0) -> dict:
    """Sampled extremes of the eigenvalues of M(q) over the box [lower, upper] (Properties 1-2).

    Returns
    -------
    dict
        ``m_bar`` [kg, kg m^2 mixed] (lower estimate of the max eigenvalue), ``q_m_bar`` (6,),
        ``m_low`` (upper estimate of the min eigenvalue), ``q_m_low`` (6,), ``mu_M`` (max 2-norm,
        = m_bar for a positive definite M), ``samples``.
    """
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    Q = _samples(lower, upper, samples, seed)
    eig = np.linalg.eigvalsh(_batched("mass_matrix", platform, Q))  # (N, 6) ascending
    lam_max = lambda q: float(np.linalg.eigvalsh(mass_matrix(platform, q))[-1])  # noqa: E731
    neg_lam_min = lambda q: -float(np.linalg.eigvalsh(mass_matrix(platform, q))[0])  # noqa: E731
    eigenvalues = lambda P: np.linalg.eigvalsh(_batched("mass_matrix", platform, P))  # noqa: E731
    m_bar, q_bar = refine_max(lam_max, Q[int(np.argmax(eig[:, -1]))], lower, upper,
                              batch=lambda P: eigenvalues(P)[:, -1])
    neg_low, q_low = refine_max(neg_lam_min, Q[int(np.argmin(eig[:, 0]))], lower, upper,
                                batch=lambda P: -eigenvalues(P)[:, 0])
    mu_M = max(m_bar, float(np.abs(eig).max()))
    return {"m_bar": m_bar, "q_m_bar": np.asarray(q_bar), "m_low": -neg_low, "q_m_low": np.asarray(q_low),
            "mu_M": mu_M, "samples": int(Q.shape[0])}


def chi(platform: Platform, gains: BoundedGains, q, qdot, qd) -> float:
    """chi of (29)-(30), evaluated directly with Christoffel C and ``M' = sum_j q'_j dM/dq_j``:
    ``q'^T KP1 diag(Sech^2(KP1 dq)) M q' + Tanh(KP1 dq)^T (M' - C) q'`` [N, N m mixed];
    ``epsilon chi`` is the power term of (30) [W]."""
    q, qdot = np.asarray(q, dtype=float), np.asarray(qdot, dtype=float)
    dq = q - np.asarray(qd, dtype=float)
    x = gains.KP1 * dq
    M = mass_matrix(platform, q)
    M_dot = np.tensordot(qdot, mass_matrix_partials(platform, q), axes=1)
    C = coriolis_matrix(platform, q, qdot)
    sech2 = 1.0 / np.cosh(x) ** 2
    return float((gains.KP1 * sech2 * qdot) @ M @ qdot + Tanh(x) @ (M_dot - C) @ qdot)


def chi_matrix(platform: Platform, gains: BoundedGains, q, qd) -> np.ndarray:
    """Symmetric S(q), shape (6, 6), with ``chi = q'^T S q'`` for every q' (module docstring)."""
    q = np.asarray(q, dtype=float)
    x = gains.KP1 * (q - np.asarray(qd, dtype=float))
    S = (gains.KP1 / np.cosh(x) ** 2)[:, None] * mass_matrix(platform, q)
    S = S + 0.5 * np.tensordot(Tanh(x), mass_matrix_partials(platform, q), axes=1)
    return 0.5 * (S + S.T)


def chi_radii(platform: Platform, gains: BoundedGains, Q, qd) -> np.ndarray:
    """The spectral radius of S(q) (:func:`chi_matrix`) at every pose of ``Q`` (n, 6) [m, rad]: shape (n,),
    nan where S is not finite. M and its complex-step partials are evaluated for all poses in one
    stack (:func:`stewart.dynamics.model._mass_matrices`), the same expressions as chi_matrix's."""
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    n = Q.shape[0]
    x = gains.KP1 * (Q - np.asarray(qd, dtype=float))
    steps = (Q.astype(complex)[:, None, :] + 1j * _COMPLEX_STEP * np.eye(6)).reshape(6 * n, 6)
    with np.errstate(all="ignore"):
        M = _mass_matrices(platform, Q)
        dM = (_mass_matrices(platform, steps).imag / _COMPLEX_STEP).reshape(n, 6, 6, 6)
        S = (gains.KP1 / np.cosh(x) ** 2)[:, :, None] * M + 0.5 * np.einsum("nk,nkij->nij", Tanh(x), dM)
    S = 0.5 * (S + S.transpose(0, 2, 1))
    finite = np.all(np.isfinite(S), axis=(1, 2))
    out = np.full(n, np.nan)
    if finite.any():
        out[finite] = np.abs(np.linalg.eigvalsh(S[finite])).max(axis=1)
    return out


def xi_chi_estimate(platform: Platform, gains: BoundedGains, qd, lower, upper,
                    samples: int = 400, seed: int = 0) -> tuple[float, np.ndarray]:
    """``xi_chi`` = max over the box of the spectral radius of S(q): a lower estimate (q sampled,
    the q' direction exact). Returns ``(xi_chi, q_worst)``."""
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    rho = lambda q: float(np.abs(np.linalg.eigvalsh(chi_matrix(platform, gains, q, qd))).max())  # noqa: E731
    Q = _samples(lower, upper, samples, seed + 1)
    vals = chi_radii(platform, gains, Q, qd)
    start = int(np.argmax(np.where(np.isfinite(vals), vals, -np.inf)))
    return refine_max(rho, Q[start], lower, upper, batch=lambda P: chi_radii(platform, gains, P, qd))


def _active_phi_tilde(gains: BoundedGains, phi_tilde) -> tuple[np.ndarray, np.ndarray]:
    """phi_tilde and Gamma restricted to the adapted components (Gamma_k > 0)."""
    active = gains.Gamma > 0
    return np.asarray(phi_tilde, dtype=float)[..., active], gains.Gamma[active]


def V_M(gains: BoundedGains, m_bar: float, mu_M: float, dq, qdot, phi_tilde) -> float:
    """The upper bound V_M under Theorem 1, as written there [J]:

    ``1/2 m_bar ||q'||^2 + epsilon mu_M ||KP1 dq|| ||q'||
    + lambda_max(LP1) lambda_max(KP1^-1) ||sqrt(ln Cosh(KP1 dq))||^2
    + lambda_max(LP2) ||int_0^dq Tanh(KP2 sig(r)^alpha) dr|| + 1/2 lambda_max(Gamma^-1) ||phi_tilde||^2``.

    The integral enters with its 2-norm, unsquared, as Theorem 1 writes it ((27) squares it; (24)
    itself weights the sum of its components). Components with ``Gamma_k = 0`` are not adapted and
    are left out of the last term (Gamma^-1 does not exist there).
    """
    dq, qdot = np.asarray(dq, dtype=float), np.asarray(qdot, dtype=float)
    nq = float(np.linalg.norm(qdot))
    out = 0.5 * m_bar * nq**2 + gains.epsilon * mu_M * float(np.linalg.norm(gains.KP1 * dq)) * nq
    out += gains.LP1.max() / gains.KP1.min() * float(ln_cosh(gains.KP1 * dq).sum())
    out += gains.LP2.max() * float(np.linalg.norm(tanh_sig_integral(dq, gains.KP2, gains.alpha)))
    pt, G = _active_phi_tilde(gains, phi_tilde)
    if G.size:
        out += 0.5 / G.min() * float(pt @ pt)
    return float(out)


def _decide_le(lhs: float, rhs: float) -> str:
    """``lhs <= rhs`` where lhs is a lower estimate of the true lhs."""
    if lhs > rhs:
        return VIOLATED
    return SATISFIED if lhs * (1 + MARGIN) <= rhs else UNDECIDED


def theorem1_conditions(platform: Platform, gains: BoundedGains, q0, qd, qdot0=None, phi_true=None,
                        region=None, samples: int = 2000, chi_samples: int = 400, seed: int = 0) -> list[dict]:
    """Theorem 1's Conditions 1-3 at the initial state (q0, qdot0, phi_hat(0) = gains.phi0).

    Parameters
    ----------
    platform : Platform
    gains : BoundedGains
    q0, qd : array_like, shape (6,) [m, rad]
        Initial and desired pose.
    qdot0 : array_like, shape (6,) [m/s, rad/s], optional
        Initial velocity; zeros by default.
    phi_true : array_like, shape (3,) [kg], optional
        True parameters; ``platform.phi`` by default.
    region : (lower, upper), optional
        Box over which m_bar, mu_M and xi_chi are taken; ``default_region(q0, qd)`` by default.
    samples, chi_samples : int
        Sample counts for the mass-matrix and the chi estimates.
    seed : int

    Returns
    -------
    list of dict
        One per condition: ``name``, ``status`` ("satisfied" | "violated" | "undecided"),
        ``lhs``, ``rhs``, ``numbers`` (every constant used) and ``how``. JSON-serialisable.
    """
    q0, qd = np.asarray(q0, dtype=float), np.asarray(qd, dtype=float)
    qdot0 = np.zeros(6) if qdot0 is None else np.asarray(qdot0, dtype=float)
    phi_true = platform.phi if phi_true is None else np.asarray(phi_true, dtype=float)
    lower, upper = default_region(q0, qd) if region is None else (np.asarray(r, dtype=float) for r in region)
    g, eps = gains, gains.epsilon
    mb = mass_bounds(platform, lower, upper, samples, seed)
    m_bar, mu_M = mb["m_bar"], mb["mu_M"]
    xi, q_xi = xi_chi_estimate(platform, gains, qd, lower, upper, chi_samples, seed)
    dq0, phi_tilde0 = q0 - qd, g.phi0 - phi_true
    VM0 = V_M(g, m_bar, mu_M, dq0, qdot0, phi_tilde0)
    lam = {"lambda_min_LP1": float(g.LP1.min()), "lambda_min_KP1_inv": float(1 / g.KP1.max()),
           "lambda_min_LD": float(g.LD.min()), "lambda_min_KD": float(g.KD.min()), "epsilon": eps}
    region_info = {"region_lower": lower.tolist(), "region_upper": upper.tolist()}
    how_m = "m_bar and mu_M " + _SAMPLED.format(n=mb["samples"] - 64, seed=seed)
    p1 = lam["lambda_min_LP1"] * lam["lambda_min_KP1_inv"]

    # Condition 1: m_bar epsilon^2 <= lambda_min(LP1) lambda_min(KP1^-1)
    lhs1 = m_bar * eps**2
    c1 = {"name": "Condition 1: m_bar epsilon^2 <= lambda_min(LP1) lambda_min(KP1^-1)",
          "status": _decide_le(lhs1, p1), "lhs": lhs1, "rhs": p1,
          "numbers": {"m_bar": m_bar, "q_m_bar": mb["q_m_bar"].tolist(), **lam, **region_info},
          "how": how_m + "; a violation at the lower estimate is certain, a pass needs a 10 % margin."}

    # Condition 2: epsilon <= lambda_min(LP1) lambda_min(KP1^-1) / lambda_min(LD)  (gains only)
    rhs2 = p1 / lam["lambda_min_LD"]
    c2 = {"name": "Condition 2: epsilon <= lambda_min(LP1) lambda_min(KP1^-1) / lambda_min(LD)",
          "status": SATISFIED if eps <= rhs2 else VIOLATED, "lhs": eps, "rhs": rhs2,
          "numbers": dict(lam), "how": "Exact: gains only, nothing estimated."}

    # Condition 3: lambda_min(LD) lambda_min(KD) / (2 epsilon xi_chi) >= (1 + sqrt(V_M(0) / (2 m_bar)))^2
    num3 = lam["lambda_min_LD"] * lam["lambda_min_KD"]
    lhs3 = float("inf") if eps * xi == 0 else num3 / (2 * eps * xi)
    rhs3 = (1 + np.sqrt(VM0 / (2 * m_bar))) ** 2
    # V_M(0)/(2 m_bar) falls as m_bar grows (mu_M / m_bar = 1), so the rhs at m_bar -> inf is a
    # certain floor: below it the condition fails whatever the true m_bar, xi_chi are.
    nq = float(np.linalg.norm(qdot0))
    rhs3_floor = float((1 + np.sqrt(nq**2 / 4 + eps * np.linalg.norm(g.KP1 * dq0) * nq / 2)) ** 2)
    if lhs3 < rhs3_floor:
        s3 = VIOLATED
    elif lhs3 >= (1 + MARGIN) * rhs3:
        s3 = SATISFIED
    else:
        s3 = UNDECIDED
    c3 = {"name": "Condition 3: lambda_min(LD) lambda_min(KD) / (2 epsilon xi_chi) >= (1 + sqrt(V_M(0) / (2 m_bar)))^2",
          "status": s3, "lhs": float(lhs3), "rhs": float(rhs3),
          "numbers": {"xi_chi": xi, "q_xi_chi": np.asarray(q_xi).tolist(), "V_M0": VM0, "m_bar": m_bar,
                      "mu_M": mu_M, "rhs_floor": rhs3_floor, "dq0": dq0.tolist(), "qdot0": qdot0.tolist(),
                      "phi_tilde0": phi_tilde0.tolist(), **lam, **region_info},
          "how": (f"xi_chi {_SAMPLED.format(n=chi_samples, seed=seed + 1)} over q; for each q the max over "
                  "q' directions is exact (chi = q'^T S(q) q', spectral radius of S), chi read without the "
                  f"second epsilon so that (30) follows from (29). {how_m}; mu_M = max ||M||_2. V_M(0) as "
                  "written under Theorem 1 (the integral term with its unsquared 2-norm; Gamma_k = 0 "
                  "components left out) at phi_tilde(0) = phi0 - phi_true. A lower xi_chi overstates the "
                  "lhs and a lower m_bar overstates the rhs, so 'violated' is called only below rhs_floor "
                  "(the rhs as m_bar -> inf), 'satisfied' only with a 10 % margin.")}
    return [c1, c2, c3]
