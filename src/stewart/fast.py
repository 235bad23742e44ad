"""Compiled task-space model: the NumPy API of :mod:`stewart.kinematics` / :mod:`stewart.dynamics`,
evaluated by the numba kernels of :mod:`stewart._jit.kernels`.

Same names and argument order as the reference, and the same numbers to rounding (the tests hold
them to 1e-12 relative). Every function takes either one state, ``q`` of shape (6,), or a batch,
``q`` of shape (N, 6), and returns the matching shape: (6, 6) or (N, 6, 6) and so on, never
squeezed. Unlike the reference these take real input only (no complex step); inputs are converted
to C-contiguous float64 (a read-only input array makes numba compile, once, a read-only variant).

The platform is packed into a flat float64 array once and cached per :class:`Platform` object
(platforms are frozen, so the packed copy can never go stale). For the lowest overhead in a tight
loop call the ``*_into`` kernels of :mod:`stewart._jit.kernels` directly with
``model = fast.packed(platform)`` and preallocated outputs; see ``benchmarks/bench_model.py``.
"""

from __future__ import annotations

import weakref

import numpy as np

from ._jit import kernels as _k
from .errors import SingularPoseError, ValidationError
from .platform import Platform

__all__ = ["packed", "jacobian", "mass_matrix", "bias_forces", "gravity", "gravity_regressor",
           "forward_dynamics"]

_MODELS: "weakref.WeakKeyDictionary[Platform, np.ndarray]" = weakref.WeakKeyDictionary()
# The last platform used and its model: a weakref call is cheaper than a WeakKeyDictionary lookup
# (which builds a new weakref every time), and consecutive calls almost always share a platform.
_LAST: tuple = (lambda: None, None)


def packed(platform: Platform) -> np.ndarray:
    """The packed model array of ``platform`` (cached; read-only).

    Parameters
    ----------
    platform : Platform

    Returns
    -------
    model : ndarray, shape (MODEL_SIZE,) [mixed SI units]
        The layout is documented in :mod:`stewart._jit.kernels`.
    """
    global _LAST
    ref, model = _LAST
    if ref() is platform:
        return model
    model = _MODELS.get(platform) if isinstance(platform, Platform) else None
    if model is None:
        if not isinstance(platform, Platform):
            raise ValidationError("platform", platform, "a stewart.Platform")
        model = _k.pack(platform)
        _MODELS[platform] = model
    _LAST = (weakref.ref(platform), model)
    return model


_ONE = (6,)


def _batch(x: np.ndarray, raw) -> int:
    """The N of q given as a (N, 6) batch, or a ValidationError."""
    if x.ndim != 2 or x.shape[1] != 6:
        raise ValidationError("q", raw, f"an array of shape (6,) or (N, 6), got shape {np.shape(raw)}")
    return x.shape[0]


def _like(q: np.ndarray, x: np.ndarray, name: str, raw) -> None:
    """A ValidationError unless x has the shape of q."""
    if x.shape != q.shape:
        raise ValidationError(name, raw, f"an array of the shape of q, {q.shape}, got shape {np.shape(raw)}")


def _pose_kernel(platform: Platform, q, single, batch, shape: tuple[int, ...]) -> np.ndarray:
    """Run a kernel of the pose alone on one state (``single``) or a batch (``batch``)."""
    model = packed(platform)
    q_ = np.ascontiguousarray(q, dtype=float)
    if q_.shape == _ONE:
        out = np.empty(shape)
        single(model, q_, out)
        return out
    out = np.empty((_batch(q_, q),) + shape)
    batch(model, q_, out)
    return out


def jacobian(platform: Platform, q) -> np.ndarray:
    """J = dL/dq, row i ``[u_i^T, (a_i x u_i)^T E]``: ``L' = J q'``.

    Parameters
    ----------
    platform : Platform
    q : array_like, shape (6,) or (N, 6) [m, rad]
        ``[X, Y, Z, beta, gamma, delta]``, displacement from home.

    Returns
    -------
    J : ndarray, shape (6, 6) or (N, 6, 6) [m/m, m/rad]
    """
    return _pose_kernel(platform, q, _k.jacobian_into, _k.jacobian_batch_into, (6, 6))


def mass_matrix(platform: Platform, q) -> np.ndarray:
    """M(q), the task-space inertia matrix (symmetric positive definite where cos(beta) != 0).

    Parameters
    ----------
    platform : Platform
    q : array_like, shape (6,) or (N, 6) [m, rad]

    Returns
    -------
    M : ndarray, shape (6, 6) or (N, 6, 6) [kg, kg m, kg m^2]
    """
    return _pose_kernel(platform, q, _k.mass_matrix_into, _k.mass_matrix_batch_into, (6, 6))


def bias_forces(platform: Platform, q, qdot) -> np.ndarray:
    """Coriolis and centrifugal forces ``h(q, q') = C(q, q') q'`` (Kane's form).

    Parameters
    ----------
    platform : Platform
    q : array_like, shape (6,) or (N, 6) [m, rad]
    qdot : array_like, same shape as q [m/s, rad/s]

    Returns
    -------
    h : ndarray, shape (6,) or (N, 6) [N, N m]
    """
    model = packed(platform)
    q_ = np.ascontiguousarray(q, dtype=float)
    qd = np.ascontiguousarray(qdot, dtype=float)
    if q_.shape == _ONE and qd.shape == _ONE:
        out = np.empty(6)
        _k.bias_forces_into(model, q_, qd, out)
        return out
    _like(q_, qd, "qdot", qdot)
    n = _batch(q_, q)
    out = np.empty((n, 6))
    _k.bias_forces_batch_into(model, q_, qd, out)
    return out


def gravity(platform: Platform, q) -> np.ndarray:
    """G(q) = Y(q) phi, the gravity forces.

    Parameters
    ----------
    platform : Platform
    q : array_like, shape (6,) or (N, 6) [m, rad]

    Returns
    -------
    G : ndarray, shape (6,) or (N, 6) [N, N m]
    """
    return _pose_kernel(platform, q, _k.gravity_into, _k.gravity_batch_into, (6,))


def gravity_regressor(platform: Platform, q) -> np.ndarray:
    """Y(q) with G(q) = Y(q) phi, phi = [m_top, m_lower, m_upper].

    Parameters
    ----------
    platform : Platform
    q : array_like, shape (6,) or (N, 6) [m, rad]

    Returns
    -------
    Y : ndarray, shape (6, 3) or (N, 6, 3) [N/kg]
    """
    return _pose_kernel(platform, q, _k.gravity_regressor_into, _k.gravity_regressor_batch_into, (6, 3))


def forward_dynamics(platform: Platform, q, qdot, tau) -> np.ndarray:
    """q'' from leg forces: ``M q'' = J^T tau - C q' - G`` (solved by a 6x6 Cholesky).

    Parameters
    ----------
    platform : Platform
    q : array_like, shape (6,) or (N, 6) [m, rad]
    qdot : array_like, same shape as q [m/s, rad/s]
    tau : array_like, same shape as q [N]
        Leg forces, positive extends the leg.

    Returns
    -------
    qddot : ndarray, shape (6,) or (N, 6) [m/s^2, rad/s^2]

    Raises
    ------
    SingularPoseError
        If M is not numerically positive definite at some state (E singular, cos(beta) = 0, or
        non-finite input).
    """
    model = packed(platform)
    q_ = np.ascontiguousarray(q, dtype=float)
    qd = np.ascontiguousarray(qdot, dtype=float)
    t = np.ascontiguousarray(tau, dtype=float)
    if q_.shape == _ONE and qd.shape == _ONE and t.shape == _ONE:
        out = np.empty(6)
        if not _k.forward_dynamics_into(model, q_, qd, t, out):
            raise SingularPoseError(f"mass matrix not positive definite at q = {q_.tolist()}")
        return out
    _like(q_, qd, "qdot", qdot)
    _like(q_, t, "tau", tau)
    n = _batch(q_, q)
    out = np.empty((n, 6))
    bad = _k.forward_dynamics_batch_into(model, q_, qd, t, out)
    if bad >= 0:
        raise SingularPoseError(
            f"mass matrix not positive definite at state {bad}, q = {q_[bad].tolist()}")
    return out
