"""Performance metrics of one closed-loop run, from its table of samples.

The table is the mapping that ``stewart.simulate(...).table`` returns (and that ``<name>.csv``
holds): one row per control period, columns ``t`` [s], ``e_X, e_Y, e_Z`` [m],
``e_beta, e_gamma, e_delta`` [rad] (the error ``dq = q - q_d`` of (16)), ``tau_1..tau_6`` [N]
(applied forces, after the clip) and ``phi_hat_1..phi_hat_3`` [kg]; ``cond_J`` is optional.

Conventions
-----------
* Times are measured from the first sample, ``t - t[0]``.
* One tolerance serves all six axes, in the axis's own unit (m for X, Y, Z; rad for the angles).
* An axis has settled at the first sample time from which ``|e| < tol`` holds up to the end of
  the run; 0 if it holds from the start, ``None`` if the last sample still violates it. The
  overall settling time is the latest axis's (``None`` if any axis never settles).
* IAE = int |e| dt and ITAE = int (t - t0) |e| dt, by the trapezoid rule over the samples.
* Forces are held between samples (zero-order hold), so each row stands for the interval up to
  the next row; the last row is given the last sample spacing. A leg is at the limit when
  ``|tau_i| >= force_limit (1 - 1e-9)``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from scipy.integrate import trapezoid

__all__ = ["AXES", "run_metrics", "settling_time", "hold_intervals"]

#: Axis names of the error columns ``e_<axis>``, in the order of q.
AXES = ("X", "Y", "Z", "beta", "gamma", "delta")
#: Relative slack under which a force counts as at the limit.
LIMIT_RTOL = 1e-9


def settling_time(t: np.ndarray, e: np.ndarray, tol: float) -> float | None:
    """First time (from ``t[0]``) after which ``|e| < tol`` until the end of the run.

    Parameters
    ----------
    t : ndarray, shape (N,) [s]
    e : ndarray, shape (N,) [m or rad]
    tol : float [m or rad]

    Returns
    -------
    float or None
        [s]; 0.0 if ``|e| < tol`` at every sample, None if the last sample violates it.
    """
    outside = np.flatnonzero(~(np.abs(e) < tol))  # NaN counts as outside
    if outside.size == 0:
        return 0.0
    last = int(outside[-1])
    if last == len(t) - 1:
        return None
    return float(t[last + 1] - t[0])


def hold_intervals(t: np.ndarray) -> np.ndarray:
    """Duration each row stands for under a zero-order hold, shape (N,) [s]:
    ``t[k+1] - t[k]``, and the last spacing for the last row (0 for a single row)."""
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        return np.zeros_like(t)
    dt = np.diff(t)
    return np.append(dt, dt[-1])


def _tol_key(tol: float) -> str:
    return f"{tol:g}"


def run_metrics(table: Mapping[str, np.ndarray], force_limit: float,
                tolerances: Sequence[float] = (1e-2, 1e-3, 1e-4)) -> dict:
    """Settling, error integrals, force peaks and saturation of one run.

    Parameters
    ----------
    table : mapping of str to ndarray, shape (N,)
        Columns as in the module docstring; ``t`` strictly increasing.
    force_limit : float [N]
        The actuator limit ``|tau_i| <= force_limit``.
    tolerances : sequence of float [m or rad]
        Settling tolerances, applied to every axis.

    Returns
    -------
    dict
        JSON-serialisable (floats, lists, None):

        * ``settling_time[tol][axis]`` and ``settling_time[tol]["overall"]`` [s] (tol as ``f"{tol:g}"``);
        * ``iae[axis]`` [m s or rad s], ``itae[axis]`` [m s^2 or rad s^2];
        * ``final_error[axis]`` [m or rad] and ``final_error_max_abs``;
        * ``peak_abs_tau[tau_i]`` and ``peak_abs_tau["overall"]`` [N];
        * ``time_at_limit["any"]`` and ``time_at_limit[tau_i]`` [s], ``fraction_at_limit_any``;
        * ``final_phi_hat`` (3 numbers) [kg]; ``worst_cond_J`` (only if the column is present);
        * ``duration`` [s], ``samples``, ``force_limit`` [N], ``tolerances``.
    """
    t = np.asarray(table["t"], dtype=float)
    if t.size == 0:
        raise ValueError("run_metrics needs a table with at least one row")
    E = np.column_stack([np.asarray(table[f"e_{a}"], dtype=float) for a in AXES])  # (N, 6)
    tau = np.column_stack([np.asarray(table[f"tau_{i}"], dtype=float) for i in range(1, 7)])
    phi_hat = np.column_stack([np.asarray(table[f"phi_hat_{k}"], dtype=float) for k in range(1, 4)])
    s = t - t[0]
    absE = np.abs(E)

    settling: dict[str, dict[str, float | None]] = {}
    for tol in tolerances:
        per_axis = {a: settling_time(t, E[:, i], float(tol)) for i, a in enumerate(AXES)}
        values = list(per_axis.values())
        per_axis["overall"] = None if any(v is None for v in values) else float(max(values))
        settling[_tol_key(float(tol))] = per_axis

    iae = {a: float(trapezoid(absE[:, i], t)) for i, a in enumerate(AXES)}
    itae = {a: float(trapezoid(s * absE[:, i], t)) for i, a in enumerate(AXES)}

    abs_tau = np.abs(tau)
    # nanmax: the row where a run stopped carries no applied force (NaN)
    peak = {f"tau_{i + 1}": float(np.nanmax(abs_tau[:, i])) if np.any(np.isfinite(abs_tau[:, i])) else float("nan")
            for i in range(6)}
    peak["overall"] = float(np.nanmax(abs_tau)) if np.any(np.isfinite(abs_tau)) else float("nan")

    at_limit = abs_tau >= force_limit * (1.0 - LIMIT_RTOL)  # (N, 6)
    hold = hold_intervals(t)
    time_at_limit = {"any": float(hold[at_limit.any(axis=1)].sum())}
    time_at_limit.update({f"tau_{i + 1}": float(hold[at_limit[:, i]].sum()) for i in range(6)})
    total = float(hold.sum())

    out = {
        "settling_time": settling,
        "iae": iae,
        "itae": itae,
        "final_error": {a: float(E[-1, i]) for i, a in enumerate(AXES)},
        "final_error_max_abs": float(absE[-1].max()),
        "peak_abs_tau": peak,
        "time_at_limit": time_at_limit,
        "fraction_at_limit_any": time_at_limit["any"] / total if total > 0 else 0.0,
        "final_phi_hat": phi_hat[-1].tolist(),
        "duration": float(s[-1]),
        "samples": int(t.size),
        "force_limit": float(force_limit),
        "tolerances": [float(x) for x in tolerances],
    }
    if "cond_J" in table:
        out["worst_cond_J"] = float(np.nanmax(np.asarray(table["cond_J"], dtype=float)))
    return out
