"""The plants the sampled-data loop (:mod:`.loop`) plugs in. Each advances the loop state over one
control interval [t_k, t_k+1] under the actuators' force plus the disturbance, never stepping across
a disturbance edge (the interval is cut there), and says at the end whether the run stays healthy.

* :class:`Rk4Plant`: the analytic model by fixed-step RK4, compiled
  (:func:`stewart._jit.closed_loop.advance_period`);
* :class:`Dop853Plant`: the analytic model by scipy's adaptive DOP853, one piece at a time, so that
  no adaptive step crosses a corner of the controller (scipy issue 18039): the reference mode;
* :class:`MujocoLoopPlant`: MuJoCo's model of the same machine (:mod:`stewart.mujoco_plant`,
  imported only when it is used).

With actuator dynamics (a lag, a rate limit) the force varies inside the interval: RK4 and DOP853
evaluate its closed form at each stage; MuJoCo holds it over each of its own steps at the step's
midpoint value. All three take it from the one actuator routine
(:func:`stewart._jit.sampling.actuator_forces`, then :func:`~stewart._jit.sampling.actuators_carry_over`
at the interval's end).
"""

from __future__ import annotations

import numpy as np

from .._jit.bound import Bound
from .._jit.closed_loop import STATUS_COMPLETED, STATUS_DIVERGED, advance_period, disturbance_at
from .._jit.kernels import forward_dynamics_into
from .._jit.sampling import actuator_forces, actuators_carry_over, has_actuator_dynamics

__all__ = ["Plant", "Rk4Plant", "Dop853Plant", "MujocoLoopPlant", "interval_pieces"]


def interval_pieces(t: float, t_end: float, edges, control_period: float) -> list[tuple[float, float]]:
    """[t, t_end] cut at the disturbance edges strictly inside it."""
    cuts = [float(e) for e in edges if t + 1e-12 * control_period < e < t_end - 1e-12 * control_period]
    bounds = [t] + cuts + [t_end]
    return list(zip(bounds[:-1], bounds[1:]))


def _forces_at(problem, st, s: float, dist: np.ndarray) -> np.ndarray:
    """The actuators' force s [s] into the period plus the disturbance ``dist``, shape (6,) [N]."""
    out = np.empty(6)
    actuator_forces(st.F, st.u, problem.actuators.lag, problem.actuators.rate_limit, s, dist, out)
    return out


def _carry_over(problem, st) -> None:
    """The actuators' output at the period's end, into ``st.F``."""
    actuators_carry_over(st.F, st.u, problem.actuators.lag, problem.actuators.rate_limit, problem.control_period)


class Plant:
    """The interface: ``advance(problem, st, k) -> bool`` (False: the model failed) and
    ``finish(status, rows) -> (status, rows)``, which may turn a completed run into a diverged one
    (MuJoCo's health check) and records the plant's statistics."""

    stats: dict

    def advance(self, problem, st, k: int) -> bool:  # pragma: no cover
        raise NotImplementedError

    def finish(self, status: int, rows: int) -> tuple[int, int]:
        return status, rows


class Rk4Plant(Plant):
    def __init__(self, model_plant: np.ndarray):
        self.model, self.stats = model_plant, {}
        self.advance_period = Bound(advance_period)  # one plant serves one run: one set of argument types

    def advance(self, problem, st, k):
        return self.advance_period(self.model, k, problem.control_period, problem.substeps, problem.disturbances,
                                   problem.actuators, st)


class Dop853Plant(Plant):
    """scipy's DOP853 over each piece; ``stats`` counts its ``dop853_rhs_evaluations`` (what a tight
    tolerance costs)."""

    def __init__(self, model_plant: np.ndarray, rtol: float, atol: float):
        self.model, self.rtol, self.atol = model_plant, rtol, atol
        self.stats = {"dop853_rhs_evaluations": 0}
        self.qddot, self.dist = np.empty(6), np.empty(6)

    def advance(self, problem, st, k):
        from scipy.integrate import solve_ivp
        control_period, t_k = problem.control_period, k * problem.control_period
        dynamics = has_actuator_dynamics(problem.actuators)
        d_start, d_stop, d_force, edges = problem.disturbances

        def rhs(t, y, dist):
            force = _forces_at(problem, st, t - t_k, dist) if dynamics else st.u + dist
            forward_dynamics_into(self.model, y[:6], y[6:], force, self.qddot)
            return np.concatenate([y[6:], self.qddot])

        for a, b in interval_pieces(t_k, t_k + control_period, edges, control_period):
            disturbance_at(0.5 * (a + b), d_start, d_stop, d_force, self.dist)
            sol = solve_ivp(rhs, (a, b), st.x, method="DOP853", rtol=self.rtol, atol=self.atol,
                            args=(self.dist.copy(),))
            self.stats["dop853_rhs_evaluations"] += int(sol.nfev)
            if not sol.success:
                return False
            st.x[:] = sol.y[:, -1]
        if dynamics:
            _carry_over(problem, st)
        return True


class MujocoLoopPlant(Plant):
    """MuJoCo as the loop's plant. ``stats`` gets ``worst_constraint_violation`` (the largest
    top-joint gap over the samples [m]), ``mujoco_bad_qacc_warnings`` (a completed run with any is
    reported as diverged), ``mujoco_timestep`` [s], ``mujoco_integrator`` and ``mujoco_version``."""

    def __init__(self, platform, control_period: float, substeps: int, x0: np.ndarray, integrator: str | None = None, plant=None):
        from ..mujoco_plant import MujocoPlant, mujoco_version
        if plant is None:
            kw = {} if integrator is None else {"integrator": integrator}
            plant = MujocoPlant(platform, control_period, substeps, **kw)
        self.plant = plant
        self.stats = {"worst_constraint_violation": 0.0, "mujoco_timestep": plant.timestep,
                      "mujoco_integrator": plant.integrator, "mujoco_version": mujoco_version()}
        plant.set_state(x0[:6], x0[6:])
        self.worst = plant.constraint_violation()
        self.dist = np.empty(6)

    def advance(self, problem, st, k):
        control_period, t_k = problem.control_period, k * problem.control_period
        d_start, d_stop, d_force, edges = problem.disturbances
        dynamics = has_actuator_dynamics(problem.actuators)
        pieces = interval_pieces(t_k, t_k + control_period, edges, control_period)
        for a, b in pieces:
            disturbance_at(0.5 * (a + b), d_start, d_stop, d_force, self.dist)
            if dynamics:
                n = max(1, int(np.ceil((b - a) / self.plant.timestep * (1 - 1e-12))))
                h = (b - a) / n
                for i in range(n):
                    self.plant.advance(_forces_at(problem, st, a + (i + 0.5) * h - t_k, self.dist), h)
            else:
                self.plant.advance(st.u + self.dist, None if len(pieces) == 1 else b - a)
        if dynamics:
            _carry_over(problem, st)
        self.plant.read_state_into(st.x)
        if np.all(np.isfinite(st.x)):
            self.worst = max(self.worst, self.plant.sampled_violation())
        return True

    def finish(self, status, rows):
        self.stats["worst_constraint_violation"] = self.worst
        self.stats["mujoco_bad_qacc_warnings"] = self.plant.bad_qacc_warnings()
        if status == STATUS_COMPLETED and not self.plant.healthy():
            status = STATUS_DIVERGED
        return status, rows
