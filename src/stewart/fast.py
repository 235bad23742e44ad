"""Compiled task-space model: the NumPy API of :mod:`stewart.kinematics` / :mod:`stewart.dynamics`,
evaluated by the numba kernels of :mod:`stewart._jit.kernels`.

Same names and argument order as the reference, and the same numbers to rounding (the tests hold
them to 1e-12 relative). Every function takes either one state, ``q`` of shape (6,), or a batch,
``q`` of shape (N, 6), and returns the matching shape: (6, 6) or (N, 6, 6) and so on, never
squeezed. Unlike the reference these take real input only (no complex step); inputs are converted
to C-contiguous, writeable float64 (a read-only array is copied: numba would otherwise compile a
read-only variant of each kernel, some 20 s of CPU on a cold cache).

The arguments are checked as on the NumPy side: a wrong shape, NaN or inf, complex input (whose
imaginary part a cast would drop), a masked array, or a pose whose position is past
:data:`~stewart.kinematics.arguments.POSITION_LIMIT` raise :class:`~stewart.errors.ValidationError`
naming the argument (and, for a batch, the first bad state), and so does a result that overflowed
float64 (it names the argument of largest magnitude); a state where M is not positive definite
raises :class:`~stewart.errors.SingularPoseError`. These tests run inside the compiled call, in the
same dispatch as the kernel (a NumPy ``isfinite(...).all()`` costs more than the kernel itself),
and an input that already is C-contiguous float64 is used as it is.

The platform is packed into a flat float64 array once and cached per :class:`Platform` object
(platforms are frozen, so the packed copy can never go stale). For the lowest overhead in a tight
loop call the ``*_into`` kernels of :mod:`stewart._jit.kernels` directly with
``model = fast.packed(platform)`` and preallocated outputs; see ``benchmarks/bench_model.py``.
"""

from __future__ import annotations

import math
import weakref

import numpy as np
from numba import njit

from ._jit import kernels as _k
from .errors import SingularPoseError, ValidationError
from .kinematics.arguments import POSITION_LIMIT, overflow_error, position_error, real_array
from .kinematics.rotation import EULER_SINGULAR_COS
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
_F64 = np.dtype(float)
_ARRAY = np.ndarray


def _real(x, name: str) -> np.ndarray:
    """``x`` as C-contiguous, writeable float64: as it is when it already is one (the hot path),
    else converted, refusing complex, strings, booleans and ragged input. A read-only array is
    copied, so that every call meets the one compiled specialisation (a read-only array type would
    compile a second copy of each kernel)."""
    if type(x) is _ARRAY and x.dtype is _F64:
        flags = x.flags  # one flags object for both tests (each .flags builds a new one)
        if flags.c_contiguous and flags.writeable:
            return x
    a = np.ascontiguousarray(real_array(name, x, "(6,) or (N, 6)"))
    return a if a.flags.writeable else a.copy()


def _batch(x: np.ndarray, raw, name: str = "q") -> int:
    """The N of an argument given as a (N, 6) batch, or a ValidationError."""
    if x.ndim != 2 or x.shape[1] != 6:
        raise ValidationError(name, raw, f"an array of shape (6,) or (N, 6), got shape {np.shape(raw)}")
    return x.shape[0]


def _like(q: np.ndarray, x: np.ndarray, name: str, raw) -> None:
    """A ValidationError unless x has the shape of q."""
    if x.shape != q.shape:
        raise ValidationError(name, raw, f"an array of the shape of q, {q.shape}, got shape {np.shape(raw)}")


def _shapes(q: np.ndarray, raw_q, others) -> int:
    """The N of a batch: q must be (N, 6) and every other argument of its shape. Called when the
    arguments are not all (6,), so with q of shape (6,) some other argument is refused; the error
    names the argument whose shape is wrong."""
    if q.shape != _ONE:
        _batch(q, raw_q)
    for name, x, raw in others:
        _like(q, x, name, raw)
    return q.shape[0]


def _not_finite(name: str, raw, x: np.ndarray) -> ValidationError:
    """The error for an argument holding NaN or inf, or (a pose) a position past
    :data:`~stewart.kinematics.arguments.POSITION_LIMIT`: the compiled check found one."""
    rows = x.reshape(-1, 6) if x.size else x.reshape(0, 6)
    finite = np.isfinite(rows).all(axis=1)
    if finite.all():  # only a pose gets here with finite numbers: its position is too far out
        far = np.flatnonzero(np.abs(rows[:, :3]).max(axis=1) > POSITION_LIMIT)
        err = position_error(name, raw)
        if x.ndim == 2:
            err = ValidationError(name, raw, f"{err.allowed} (state {int(far[0])} is not)")
        return err
    where = f" (state {int(np.flatnonzero(~finite)[0])} is not)" if x.ndim == 2 else ""
    return ValidationError(name, raw, f"finite real numbers, no NaN or inf{where}")


def _overflow(what: str, out: np.ndarray, arguments) -> ValidationError:
    """The error for finite arguments whose result ``out`` (one state or a batch) is not finite."""
    state = None
    if out.ndim > len(_SHAPES[what]):
        state = int(np.flatnonzero(~np.isfinite(out.reshape(out.shape[0], -1)).all(axis=1))[0])
    return overflow_error(what, arguments, state)


#: The shape of one state's result, by the name the messages give it.
_SHAPES = {"J(q)": (6, 6), "M(q)": (6, 6), "G(q)": (6,), "Y(q)": (6, 3), "h = C(q, q') q'": (6,), "q''": (6,)}


def _singular(q: np.ndarray, state: int | None = None) -> SingularPoseError:
    at = q.tolist() if state is None else q[state].tolist()
    which = "" if state is None else f"state {state}, "
    return SingularPoseError(f"mass matrix not positive definite at {which}q = {at} "
                             f"(|cos(beta)| <= {EULER_SINGULAR_COS:g}: the Euler-rate map is singular)")


# -- compiled checks, in the same call as the kernel ----------------------------------------------
# These call the kernels of stewart._jit.kernels. Numba's cache does not notice a change in a
# callee defined in another file: after editing a module of stewart._jit, clear the __pycache__ of
# this module too (the kernels of stewart._jit, which call each other across their modules, have
# the same limitation; CONTRIBUTING.md gives the command).
#
# Return codes: 0 success; 1, 2, 3 when the first, second, third argument holds NaN or inf (or, a
# pose, a position past POSITION_LIMIT); 4 when M is not positive definite (forward dynamics);
# 5 when the result is not finite (it overflowed float64).

_LIMIT = POSITION_LIMIT  # a module global: numba freezes it into the compiled code


@njit(cache=True)
def _finite(x) -> bool:
    """Every entry of a batch (or of a result) finite."""
    for v in x.flat:
        if not math.isfinite(v):
            return False
    return True


@njit(cache=True)
def _finite_one(x) -> bool:
    """Every entry of one state (6,) finite (an indexed loop: cheaper than the flat iterator)."""
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    return True


@njit(cache=True)
def _pose_one(q) -> bool:
    """One pose (6,): finite, its position within POSITION_LIMIT."""
    if not _finite_one(q):
        return False
    return abs(q[0]) <= _LIMIT and abs(q[1]) <= _LIMIT and abs(q[2]) <= _LIMIT


@njit(cache=True)
def _pose_batch(Q) -> bool:
    """Every pose of a batch (N, 6): finite, its position within POSITION_LIMIT."""
    if not _finite(Q):
        return False
    for n in range(Q.shape[0]):
        if not (abs(Q[n, 0]) <= _LIMIT and abs(Q[n, 1]) <= _LIMIT and abs(Q[n, 2]) <= _LIMIT):
            return False
    return True


@njit(cache=True)
def _regular(q) -> bool:
    """False where E, and with it M, is singular to working precision."""
    return abs(math.cos(q[3])) > EULER_SINGULAR_COS


@njit(cache=True)
def _jacobian_one(model, q, out):
    if not _pose_one(q):
        return 1
    _k.jacobian_into(model, q, out)
    return 0 if _finite(out) else 5


@njit(cache=True)
def _jacobian_batch(model, Q, out):
    if not _pose_batch(Q):
        return 1
    _k.jacobian_batch_into(model, Q, out)
    return 0 if _finite(out) else 5


@njit(cache=True)
def _mass_matrix_one(model, q, out):
    if not _pose_one(q):
        return 1
    _k.mass_matrix_into(model, q, out)
    return 0 if _finite(out) else 5


@njit(cache=True)
def _mass_matrix_batch(model, Q, out):
    if not _pose_batch(Q):
        return 1
    _k.mass_matrix_batch_into(model, Q, out)
    return 0 if _finite(out) else 5


@njit(cache=True)
def _gravity_one(model, q, out):
    if not _pose_one(q):
        return 1
    _k.gravity_into(model, q, out)
    return 0 if _finite_one(out) else 5


@njit(cache=True)
def _gravity_batch(model, Q, out):
    if not _pose_batch(Q):
        return 1
    _k.gravity_batch_into(model, Q, out)
    return 0 if _finite(out) else 5


@njit(cache=True)
def _gravity_regressor_one(model, q, out):
    if not _pose_one(q):
        return 1
    _k.gravity_regressor_into(model, q, out)
    return 0 if _finite(out) else 5


@njit(cache=True)
def _gravity_regressor_batch(model, Q, out):
    if not _pose_batch(Q):
        return 1
    _k.gravity_regressor_batch_into(model, Q, out)
    return 0 if _finite(out) else 5


@njit(cache=True)
def _bias_forces_one(model, q, qdot, out):
    if not _pose_one(q):
        return 1
    if not _finite_one(qdot):
        return 2
    _k.bias_forces_into(model, q, qdot, out)
    return 0 if _finite_one(out) else 5


@njit(cache=True)
def _bias_forces_batch(model, Q, Qdot, out):
    if not _pose_batch(Q):
        return 1
    if not _finite(Qdot):
        return 2
    _k.bias_forces_batch_into(model, Q, Qdot, out)
    return 0 if _finite(out) else 5


@njit(cache=True)
def _forward_dynamics_one(model, q, qdot, tau, out):
    if not _pose_one(q):
        return 1
    if not _finite_one(qdot):
        return 2
    if not _finite_one(tau):
        return 3
    if not _regular(q) or not _k.forward_dynamics_into(model, q, qdot, tau, out):
        return 4
    return 0 if _finite_one(out) else 5


@njit(cache=True)
def _forward_dynamics_batch(model, Q, Qdot, Tau, out):
    """The codes above; with code 4, ``out[0, 0]`` is the index of the first state whose M is not
    positive definite."""
    if not _pose_batch(Q):
        return 1
    if not _finite(Qdot):
        return 2
    if not _finite(Tau):
        return 3
    for n in range(Q.shape[0]):
        if not _regular(Q[n]):
            out[0, 0] = n
            return 4
    bad = _k.forward_dynamics_batch_into(model, Q, Qdot, Tau, out)
    if bad >= 0:
        out[0, 0] = bad
        return 4
    return 0 if _finite(out) else 5


def _raise(code: int, what: str, out: np.ndarray, arguments) -> None:
    """The error for a nonzero code of the compiled checks (``arguments``: (name, raw, array))."""
    if code in (1, 2, 3):
        raise _not_finite(*arguments[code - 1])
    raise _overflow(what, out, [(name, raw, x) for name, raw, x in arguments])


def _pose_kernel(platform: Platform, q, single, batch, shape: tuple[int, ...], what: str) -> np.ndarray:
    """Run a checked kernel of the pose alone on one state (``single``) or a batch (``batch``)."""
    model = packed(platform)
    q_ = _real(q, "q")
    if q_.shape == _ONE:
        out = np.empty(shape)
        code = single(model, q_, out)
    else:
        out = np.empty((_batch(q_, q),) + shape)
        code = batch(model, q_, out)
    if code:
        _raise(code, what, out, (("q", q, q_),))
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

    Raises
    ------
    ValidationError
        If ``q`` is not of shape (6,) or (N, 6), holds NaN or inf, or is complex.
    """
    return _pose_kernel(platform, q, _jacobian_one, _jacobian_batch, (6, 6), "J(q)")


def mass_matrix(platform: Platform, q) -> np.ndarray:
    """M(q), the task-space inertia matrix (symmetric positive definite where cos(beta) != 0).

    Parameters
    ----------
    platform : Platform
    q : array_like, shape (6,) or (N, 6) [m, rad]

    Returns
    -------
    M : ndarray, shape (6, 6) or (N, 6, 6) [kg, kg m, kg m^2]

    Raises
    ------
    ValidationError
        If ``q`` is not of shape (6,) or (N, 6), holds NaN or inf, or is complex.
    """
    return _pose_kernel(platform, q, _mass_matrix_one, _mass_matrix_batch, (6, 6), "M(q)")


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

    Raises
    ------
    ValidationError
        If ``q`` or ``qdot`` has the wrong shape, holds NaN or inf, or is complex.
    """
    model = packed(platform)
    q_, qdot_ = _real(q, "q"), _real(qdot, "qdot")
    if q_.shape == _ONE and qdot_.shape == _ONE:
        out = np.empty(6)
        code = _bias_forces_one(model, q_, qdot_, out)
    else:
        n = _shapes(q_, q, (("qdot", qdot_, qdot),))
        out = np.empty((n, 6))
        code = _bias_forces_batch(model, q_, qdot_, out)
    if code:
        _raise(code, "h = C(q, q') q'", out, (("q", q, q_), ("qdot", qdot, qdot_)))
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

    Raises
    ------
    ValidationError
        If ``q`` is not of shape (6,) or (N, 6), holds NaN or inf, or is complex.
    """
    return _pose_kernel(platform, q, _gravity_one, _gravity_batch, (6,), "G(q)")


def gravity_regressor(platform: Platform, q) -> np.ndarray:
    """Y(q) with G(q) = Y(q) phi, phi = [m_top, m_lower, m_upper].

    Parameters
    ----------
    platform : Platform
    q : array_like, shape (6,) or (N, 6) [m, rad]

    Returns
    -------
    Y : ndarray, shape (6, 3) or (N, 6, 3) [N/kg]

    Raises
    ------
    ValidationError
        If ``q`` is not of shape (6,) or (N, 6), holds NaN or inf, or is complex.
    """
    return _pose_kernel(platform, q, _gravity_regressor_one, _gravity_regressor_batch, (6, 3), "Y(q)")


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
    ValidationError
        If ``q``, ``qdot`` or ``tau`` has the wrong shape, holds NaN or inf, or is complex.
    SingularPoseError
        If M is not numerically positive definite at some state: E singular to working
        precision, ``|cos(beta)| <=`` :data:`stewart.kinematics.rotation.EULER_SINGULAR_COS`
        (the NumPy :func:`stewart.forward_dynamics` refuses the same states).
    """
    model = packed(platform)
    q_, qdot_, t = _real(q, "q"), _real(qdot, "qdot"), _real(tau, "tau")
    arguments = (("q", q, q_), ("qdot", qdot, qdot_), ("tau", tau, t))
    if q_.shape == _ONE and qdot_.shape == _ONE and t.shape == _ONE:
        out = np.empty(6)
        code = _forward_dynamics_one(model, q_, qdot_, t, out)
        state = None
    else:
        out = np.empty((_shapes(q_, q, (("qdot", qdot_, qdot), ("tau", t, tau))), 6))
        code = _forward_dynamics_batch(model, q_, qdot_, t, out)
        state = int(out[0, 0]) if code == 4 else None
    if code == 4:
        # M is not positive definite: singular, unless M itself overflowed (a platform of huge masses)
        mass_matrix(platform, q_)  # raises the overflow error itself
        raise _singular(q_, state)
    if code:
        _raise(code, "q''", out, arguments)
    return out
