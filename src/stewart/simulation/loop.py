"""The sampled-data loop, once, with the controller and the plant plugged in.

Each period k: the controller's sample (:meth:`Sampler.sample`: record row k, sense, compute the
force, apply the actuator limit and faults, decide the status), then the plant's interval
(:meth:`stewart.simulation.engines.Plant.advance` over [t_k, t_k+1]), then the checks after it (a
runaway state, a leg past its stroke). Two samplers (a compiled law, a Python controller) and three
plants (compiled RK4, scipy's DOP853, MuJoCo) plug in.

With a compiled law on the compiled RK4 plant the whole loop is also compiled
(:func:`stewart._jit.closed_loop.run_rk4_periods`: the same steps, calling the same
``sample_step``, ``advance_interval`` and ``check_state``), because this loop costs about 40 us a
period against the compiled loop's 6 (most of it numba unboxing the groups at each call);
``tests/test_loop.py`` holds the two equal, bit for bit (``simulate(..., driver="stepwise")`` runs a
compiled law here).

Both samplers sense through the one sensing routine (:func:`stewart._jit.sampling.sense`) and
hand their command to the one actuator routine and status (:func:`~stewart._jit.sampling.apply_command`),
and every plant ends its interval with the one check (:func:`~stewart._jit.sampling.check_state`).
"""

from __future__ import annotations

import numpy as np

from .._jit.bound import Bound
from .._jit.closed_loop import STATUS_COMPLETED, STATUS_DIVERGED
from .._jit.sampling import (
    RECORDS_STOP_ROW,
    STATUS_FK_FAILED,
    STATUS_NAMES,
    apply_command,
    check_state,
    sample_step,
    sense_into,
)

__all__ = ["run_loop", "LawSampler", "PythonSampler", "is_python_controller", "STATUS_CONTROLLER_ERROR",
           "check_forces"]

#: A Python controller's step raised, or returned something that is not six real numbers: a status
#: of this loop only (the compiled laws cannot fail that way), numbered after the compiled loop's.
STATUS_CONTROLLER_ERROR = max(STATUS_NAMES) + 1
#: What a step may return: six real numbers (bool, complex, str and object values are no forces).
_REAL_KINDS = "iuf"
_BOOLS = frozenset((bool, np.bool_))


def is_python_controller(obj) -> bool:
    """An object the Python sampler can run: callable ``reset`` and ``step``."""
    return callable(getattr(obj, "reset", None)) and callable(getattr(obj, "step", None))


class LawSampler:
    """A compiled law (:class:`stewart._jit.loop_types.Law`) as the loop's controller."""

    def __init__(self, law):
        self.law = law
        self.scratch = np.empty((3, 6))
        self.step = Bound(sample_step)  # this run's argument types

    @property
    def phi_state(self) -> np.ndarray:
        return self.law.state

    def sample(self, k, problem, rec, st) -> int:
        return self.step(k, self.law, problem, rec, st, self.scratch)


class PythonSampler:
    """A controller written in Python (any object with ``reset`` and ``step(t, q, qdot)``).

    Only the controller runs in Python; the sensor (noise, stale samples, leg sensing), the
    actuator limit and faults, and the statuses are the compiled loop's (:func:`sense_into`,
    :func:`apply_command`), so that a built-in controller run here gives the compiled numbers.
    The step gets copies of the sensed q, q'; what it returns must pass :func:`check_forces`, and a
    step that raises or returns anything else ends the run as :data:`STATUS_CONTROLLER_ERROR`
    (``failure`` says why), its rows kept.
    """

    def __init__(self, ctrl, model_ctrl):
        self.ctrl, self.model = ctrl, model_ctrl
        self.qm, self.qdot_m = np.empty(6), np.empty(6)
        self.phi_state = self._phi_hat()
        self.failure = ""  #: why the run ended as controller_error (the period, t, what the step gave)
        self.sense, self.apply = Bound(sense_into), Bound(apply_command)  # this run's argument types

    def _phi_hat(self) -> np.ndarray:
        phi = getattr(self.ctrl, "phi_hat", None)
        if phi is None:
            return _NO_PHI.copy()
        try:
            return np.asarray(phi, dtype=float).reshape(3).copy()
        except (TypeError, ValueError):
            return _NO_PHI.copy()

    def sample(self, k, problem, rec, st) -> int:
        x, t = st.x, k * problem.control_period
        rec.T[k], rec.Q[k], rec.QDOT[k], rec.PHI[k] = t, x[:6], x[6:], self.phi_state
        cond = self.sense(k, problem.sensor, self.model, rec.Q, rec.QDOT, st.guess, self.qm, self.qdot_m)
        if cond != cond:  # NaN: forward kinematics of the sensed legs failed
            rec.TAU_CMD[k], rec.TAU[k], rec.COND[k] = np.nan, np.nan, np.nan
            return STATUS_FK_FAILED
        rec.COND[k] = cond
        try:
            out = self.ctrl.step(t, self.qm.copy(), self.qdot_m.copy())  # copies: the step may keep or change them
        except Exception as err:  # the user's code: end the run with its rows, and say what it raised
            return self._fail(k, t, rec, f"step raised {type(err).__name__}: {_first_line(err)}")
        tau = check_forces(out)
        if tau is None:
            return self._fail(k, t, rec, f"step returned {_shown(out)}, not six real numbers (leg forces [N])")
        try:
            self.phi_state = self._phi_hat()
        except Exception as err:  # a phi_hat property of its own that fails
            return self._fail(k, t, rec, f"phi_hat raised {type(err).__name__}: {_first_line(err)}")
        return self.apply(k, tau, cond, problem, st, rec)

    def _fail(self, k: int, t: float, rec, what: str) -> int:
        """Row k becomes the stop row (no force: NaN, never applied); the status is controller_error."""
        rec.TAU_CMD[k], rec.TAU[k] = np.nan, np.nan
        self.failure = f"stopped at period {k} (t = {t:.6g} s): the controller's {what}"
        return STATUS_CONTROLLER_ERROR


_NO_PHI = np.full(3, np.nan)


def check_forces(out) -> np.ndarray | None:
    """A controller's output as six forces, float64 of shape (6,); None if it is not six real numbers.

    A list, tuple or array of six integers or floats passes (NaN and inf too: the loop's status
    ``diverged`` reports those); booleans, complex numbers, strings, objects, None and any other
    shape do not (numpy would read ``True`` as 1 N, drop an imaginary part, parse ``"5"`` or take
    a (2, 3) array's six values as forces). About 1 us a period for a list, less for an array.
    """
    # numpy reads [True, 0.5, ...] as floats: a list's element types are looked at (bool cannot be subclassed)
    if isinstance(out, (list, tuple)) and not _BOOLS.isdisjoint(map(type, out)):
        return None
    try:
        arr = np.asarray(out)
    except Exception:  # an object numpy cannot read as an array (a ragged nesting, a failing __array__)
        return None
    if arr.shape != (6,) or arr.dtype.kind not in _REAL_KINDS:
        return None
    return arr.astype(np.float64)  # a copy: the loop keeps it, the controller may change its own


def _first_line(err: Exception, limit: int = 300) -> str:
    text = (str(err).strip().splitlines() or [""])[0]
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _shown(out, limit: int = 200) -> str:
    """What a step returned, short: its type, shape and dtype for an array, its repr cut to ``limit``."""
    if isinstance(out, np.ndarray):
        head = f"an array of shape {out.shape} and dtype {out.dtype}"
        return f"{head}: {np.array2string(out.ravel()[:12], threshold=12)[:limit]}"
    try:
        text = repr(out)
    except Exception:
        text = f"<{type(out).__name__} whose repr fails>"
    text = text if len(text) <= limit else text[: limit - 3] + "..."
    return f"{type(out).__name__} {text}"


def run_loop(sampler, plant, model_plant, problem, rec, st) -> tuple[int, int]:
    """Run the loop from the loop state ``st`` (:class:`stewart._jit.loop_types.LoopState`);
    fill ``rec``. Returns (status code, rows)."""
    L = np.empty(12)
    check = Bound(check_state)
    for k in range(problem.n_steps + 1):
        status = sampler.sample(k, problem, rec, st)
        if status != STATUS_COMPLETED:
            return plant.finish(status, k + 1)
        if k == problem.n_steps:
            break
        if not plant.advance(problem, st, k):
            return plant.finish(STATUS_DIVERGED, k + 1)
        status = check(k, st.x, model_plant, problem.stops, problem.control_period, sampler.phi_state, rec, L)
        if status != STATUS_COMPLETED:
            return plant.finish(status, k + (2 if status in RECORDS_STOP_ROW else 1))  # its offending row k + 1 is recorded
    return plant.finish(STATUS_COMPLETED, problem.n_steps + 1)
