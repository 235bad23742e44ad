"""How close a pose, or a straight path of poses, comes to a singularity of J."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ..platform import Platform
from .arguments import finite_array
from .legs import _jacobian

__all__ = ["SingularityMeasures", "singularity_measures", "PathScan", "scan_path"]


class SingularityMeasures(NamedTuple):
    cond: float  #: 2-norm condition number of J (inf when singular)
    sigma_min: float  #: smallest singular value of J [m/m or m/rad, mixed units]
    det: float  #: det J (its sign change marks a crossing)
    #: Frobenius condition number ||J||_F ||J^-1||_F (inf when singular): the number a closed-loop run
    #: stops on (``simulation.singular_cond``); cond_2 <= cond_F <= 6 cond_2.
    cond_F: float = float("inf")


def singularity_measures(platform: Platform, q: ArrayLike) -> SingularityMeasures:
    """cond_2(J), its smallest singular value, det J and cond_F(J) at pose ``q`` (shape (6,) [m, rad]).

    Raises
    ------
    ValidationError
        If ``q`` is not six finite real numbers.
    """
    return _measures(platform, finite_array("q", q))


def _measures(platform: Platform, q: np.ndarray) -> SingularityMeasures:
    J = _jacobian(platform, q)
    sv = np.linalg.svd(J, compute_uv=False)
    if not sv[-1] > 0:
        return SingularityMeasures(float("inf"), float(sv[-1]), float(np.linalg.det(J)), float("inf"))
    # ||J||_F^2 = sum s_i^2 and ||J^-1||_F^2 = sum 1 / s_i^2, from the same singular values
    cond_F = float(np.sqrt(np.sum(sv**2) * np.sum(sv**-2.0)))
    return SingularityMeasures(float(sv[0] / sv[-1]), float(sv[-1]), float(np.linalg.det(J)), cond_F)


class PathScan(NamedTuple):
    """Worst conditioning along ``q(s) = q_start + s (q_end - q_start)``, s in [0, 1]."""

    s: np.ndarray  #: (n,) sample parameters
    cond: np.ndarray  #: (n,) cond_2(J) at each sample
    sigma_min: np.ndarray  #: (n,) smallest singular value at each sample
    worst_s: float  #: where the smallest singular value is smallest
    worst_q: np.ndarray  #: (6,) the pose there
    worst_cond: float  #: cond_2(J) there (inf at an exact crossing)
    crossings: tuple[float, ...]  #: s at which det J changes sign: the path crosses a singularity

    @property
    def crosses_singularity(self) -> bool:
        return len(self.crossings) > 0


def scan_path(platform: Platform, q_start: ArrayLike, q_end: ArrayLike, samples: int = 1001) -> PathScan:
    """Scan a straight line in task space for singularities.

    The line is sampled uniformly; a sign change of det J between samples is located to machine
    precision by Brent's method (a crossing, reported with cond = inf), otherwise the worst sample
    is refined by a bounded scalar minimisation of the smallest singular value.

    Parameters
    ----------
    platform : Platform
    q_start, q_end : array_like, shape (6,) [m, rad]
    samples : int
        Number of uniform samples, >= 2.

    Raises
    ------
    ValidationError
        If ``q_start`` or ``q_end`` is not six finite real numbers.
    """
    # here, not at the top: scipy.optimize costs most of a second to import
    from scipy.optimize import brentq
    q0 = finite_array("q_start", q_start)
    dq = finite_array("q_end", q_end) - q0
    s = np.linspace(0.0, 1.0, max(int(samples), 2))
    measures = [_measures(platform, q0 + si * dq) for si in s]
    cond = np.array([m.cond for m in measures])
    sigma = np.array([m.sigma_min for m in measures])
    det = np.array([m.det for m in measures])

    det_at = lambda x: np.linalg.det(_jacobian(platform, q0 + x * dq))  # noqa: E731
    crossings = []
    for k in np.flatnonzero(np.sign(det[:-1]) * np.sign(det[1:]) <= 0):
        if det[k] == 0:
            crossings.append(float(s[k]))
        elif det[k + 1] != 0:
            crossings.append(float(brentq(det_at, s[k], s[k + 1], xtol=1e-14)))
    crossings = sorted(set(crossings))

    if crossings:
        worst_s = crossings[0]
        worst_cond = float("inf")
    else:
        from scipy.optimize import minimize_scalar
        m = int(np.argmin(sigma))
        lo, hi = s[max(m - 1, 0)], s[min(m + 1, len(s) - 1)]
        res = minimize_scalar(lambda x: _measures(platform, q0 + x * dq).sigma_min,
                              bounds=(lo, hi), method="bounded", options={"xatol": 1e-12})
        worst_s = float(res.x) if res.fun < sigma[m] else float(s[m])
        worst_cond = _measures(platform, q0 + worst_s * dq).cond
    return PathScan(s, cond, sigma, worst_s, q0 + worst_s * dq, worst_cond, tuple(crossings))
