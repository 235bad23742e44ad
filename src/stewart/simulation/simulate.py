"""Run a scenario for one controller: the sampled-data semantics of docs/control.md.

At t_k = k T_c the controller reads q, q' (plus seeded sensor noise, if any) and computes a force.
The force is clipped to the actuator limit and held for T_c (zero-order hold). The disturbance is
added after the clip. The adaptive law is integrated over the period and projected. The plant is
integrated over each interval by fixed-step RK4 (``substeps`` per interval, and per piece where a
disturbance edge splits it), or by scipy's DOP853 one interval at a time (``integrator =
"dop853"``, the reference mode). No step ever crosses a corner of the controller.

A run ends with a status:

* ``completed``: the whole duration ran;
* ``singular``: cond_F(J) = ||J||_F ||J^-1||_F at a sample went above ``singular_cond`` (1e6 by
  default). cond_F bounds the 2-norm condition number: cond_2 <= cond_F <= 6 cond_2. Past it,
  J^-T amplifies any model error by more than a million;
* ``diverged``: a non-finite state or force, a rate above 1e3 m/s or rad/s after an interval (the
  integration ran away; that state is not recorded), or a leg outside its stroke;
* ``stopped``: the stop condition, max_j |q_j - q_d,j| > ``stop_error`` at a sample (off unless
  the scenario sets ``[simulation] stop_error``).

Every status keeps the rows up to the stop. The stop row's applied force is NaN: it is never applied.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .._jit import pack
from .._jit.closed_loop import STATUS_NAMES, run_rk4_chunked
from .._jit.sampling import legs_along
from ..control import Controller
from ..errors import ValidationError
from .python_loop import is_python_controller, run_python
from .scenario import Scenario, build_controller

__all__ = ["SimResult", "simulate", "AXES", "table_columns", "DRIVERS"]

AXES = ("X", "Y", "Z", "beta", "gamma", "delta")
_STATUS = STATUS_NAMES


def table_columns() -> list[str]:
    """Column order of a result table: the contract columns first (t, e_*, tau_*, phi_hat_*), then the extras."""
    cols = ["t"] + [f"e_{a}" for a in AXES] + [f"tau_{i}" for i in range(1, 7)] + [f"phi_hat_{i}" for i in range(1, 4)]
    cols += [f"q_{a}" for a in AXES] + [f"qdot_{a}" for a in AXES]
    cols += [f"tau_cmd_{i}" for i in range(1, 7)] + ["cond_J"]
    cols += [f"qd_{a}" for a in AXES] + [f"L_{i}" for i in range(1, 7)] + [f"Ldot_{i}" for i in range(1, 7)]
    return cols


@dataclass
class SimResult:
    """Outcome of :func:`simulate`: the run's arrays, one row per control period (``rows`` of them).

    Attributes
    ----------
    status : str
        "completed", "singular", "diverged", "stopped" or "fk_failed".
    controller : str
    t : ndarray, shape (rows,) [s]
    q, qdot : ndarray, shape (rows, 6) [m, rad], [m/s, rad/s]
        The true state at each sample.
    qd, qd_dot : ndarray, shape (rows, 6)
        The desired pose and its rate at each sample (a set point: constant, and zero).
    tau_cmd : ndarray, shape (rows, 6) [N]
        The controller's forces, before the actuator limit.
    tau : ndarray, shape (rows, 6) [N]
        The applied forces, after the limit and faults, before the disturbance (NaN on a stop row).
    phi_hat : ndarray, shape (rows, 3) [kg]
        The estimate as used at each sample.
    cond_J : ndarray, shape (rows,)
        cond_F(J) at the pose the controller saw.
    message, scenario : str
    meta : dict

    ``e`` (q - q_d), ``L`` and ``Ldot`` (leg lengths and rates of the plant) are derived, and so is
    ``table``: a mapping from the column names of :func:`table_columns` to 1-D arrays, from which
    every output file is written.
    """

    status: str
    controller: str
    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    qd: np.ndarray
    qd_dot: np.ndarray
    tau_cmd: np.ndarray
    tau: np.ndarray
    phi_hat: np.ndarray
    cond_J: np.ndarray
    message: str = ""
    scenario: str = ""
    meta: dict = field(default_factory=dict)
    plant_packed: np.ndarray | None = field(default=None, repr=False)  #: for L and Ldot (the plant's legs)

    @property
    def rows(self) -> int:
        return int(self.t.shape[0])

    @property
    def e(self) -> np.ndarray:
        """``q - q_d`` at each sample, shape (rows, 6) [m, rad]."""
        return self.q - self.qd

    @cached_property
    def _legs(self) -> tuple[np.ndarray, np.ndarray]:
        L, Ldot = np.full((self.rows, 6), np.nan), np.full((self.rows, 6), np.nan)
        if self.plant_packed is not None and self.rows:
            legs_along(self.plant_packed, self.q, self.qdot, L, Ldot)
        return L, Ldot

    @property
    def L(self) -> np.ndarray:
        """The plant's leg lengths at each sample, shape (rows, 6) [m]."""
        return self._legs[0]

    @property
    def Ldot(self) -> np.ndarray:
        """The plant's leg rates J(q) q' at each sample, shape (rows, 6) [m/s]."""
        return self._legs[1]

    @cached_property
    def table(self) -> dict[str, np.ndarray]:
        """The columns of :func:`table_columns`, each shape (rows,), built from the arrays."""
        out = {"t": self.t.copy()}
        E = self.e
        groups = [("e_", AXES, E), ("tau_", range(1, 7), self.tau), ("phi_hat_", range(1, 4), self.phi_hat),
                  ("q_", AXES, self.q), ("qdot_", AXES, self.qdot), ("tau_cmd_", range(1, 7), self.tau_cmd)]
        for prefix, names, A in groups:
            for j, a in enumerate(names):
                out[f"{prefix}{a}"] = A[:, j].copy()
        out["cond_J"] = self.cond_J.copy()
        legs = (("qd_", AXES, self.qd), ("L_", range(1, 7), self.L), ("Ldot_", range(1, 7), self.Ldot))
        for prefix, names, A in legs:
            for j, a in enumerate(names):
                out[f"{prefix}{a}"] = A[:, j].copy()
        return out


def _noise(scenario: Scenario, n_rows: int) -> np.ndarray:
    """Seeded Gaussian noise plus the constant bias, per sample, shape (rows, 12)."""
    sigma = np.concatenate([scenario.noise_q, scenario.noise_qdot])
    bias = np.concatenate([scenario.bias_q, scenario.bias_qdot])
    if not np.any(sigma > 0):
        return np.zeros((n_rows, 12)) + bias
    rng = np.random.default_rng(scenario.seed)
    return rng.standard_normal((n_rows, 12)) * sigma + bias


def _sensor_source(scenario: Scenario, n_rows: int) -> np.ndarray:
    """Which sample the sensor reports at each row: its own, or a stale one, shape (rows,)."""
    src = np.arange(n_rows, dtype=np.int64)
    if scenario.stale_start is not None and scenario.stale_periods > 0:
        k0 = int(np.ceil(scenario.stale_start / scenario.control_period - 1e-9))
        src[k0:k0 + scenario.stale_periods] = k0
    return src


def _force_bounds(scenario: Scenario, n_rows: int) -> tuple[np.ndarray, np.ndarray]:
    """Applied-force bounds per row and leg: the actuator limit, with actuator faults folded in."""
    lo = np.full((n_rows, 6), -scenario.force_limit)
    hi = np.full((n_rows, 6), scenario.force_limit)
    t = np.arange(n_rows) * scenario.control_period
    for f in scenario.actuator_faults:
        on = (t >= f.start - 1e-12) & (t < f.stop - 1e-12)
        i = f.leg - 1
        if f.mode == "stuck":
            lo[on, i] = hi[on, i] = f.value
        else:
            lo[on, i] = np.maximum(lo[on, i], -f.value)
            hi[on, i] = np.minimum(hi[on, i], f.value)
    return lo, hi


def _disturbance_arrays(scenario: Scenario):
    d = scenario.disturbances
    start = np.array([x.start for x in d], dtype=float)
    stop = np.array([x.stop for x in d], dtype=float)
    force = np.array([x.force for x in d], dtype=float).reshape(len(d), 6)
    edges = np.unique(np.concatenate([start, stop])) if d else np.zeros(0)
    return start, stop, force, edges


def _controller(scenario: Scenario, controller):
    """A fresh controller for one of the scenario's names, or the given controller object."""
    if isinstance(controller, str):
        return build_controller(scenario.controller(controller))  # an unknown name: ValidationError
    if isinstance(controller, Controller) or is_python_controller(controller):
        return controller
    names = [c.name for c in scenario.controllers]
    raise ValidationError("controller", controller, f"one of {names} (a name of the scenario's controllers), "
                          "a stewart.control.Controller, or an object with reset(platform, q0, qd, "
                          "control_period) and step(t, q, qdot) -> 6 leg forces", scenario.source)


def _kernel(ctrl):
    """The compiled description of a controller, or None if it has none (a Python controller)."""
    spec = getattr(ctrl, "kernel_spec", None)
    if not callable(spec):
        return None
    try:
        return spec()
    except NotImplementedError:
        return None


DRIVERS = ("auto", "compiled", "python")


def simulate(scenario: Scenario, controller, driver: str = "auto") -> SimResult:
    """Run ``scenario`` with one of its controllers (by ``name``) or a controller object.

    Parameters
    ----------
    scenario : Scenario
    controller : str or object
        A name of the scenario's controllers, a :class:`stewart.control.Controller`, or any object
        with ``reset(platform, q0, qd, control_period)`` and ``step(t, q, qdot)`` returning the six
        leg forces [N] (optionally ``name``, ``type`` and ``phi_hat``).
    driver : {"auto", "compiled", "python"}
        ``"auto"``: the compiled loop when the controller describes itself to it (``kernel_spec``,
        the built-in laws), else the Python loop (:mod:`.python_loop`: the controller's ``step`` is
        called every period; the analytic plant with RK4 only). ``"python"`` forces the Python loop.

    Raises
    ------
    ValidationError
        ``controller`` is none of these, ``driver`` is unknown, or the Python loop is asked for on
        the MuJoCo plant or with DOP853.

    Returns
    -------
    SimResult
        ``.status`` and ``.table`` (columns of :func:`table_columns`, one row per period).
    """
    if driver not in DRIVERS:
        raise ValidationError("driver", driver, f"one of {', '.join(DRIVERS)}", scenario.source)
    ctrl = _controller(scenario, controller)
    ctrl.reset(scenario.model, scenario.q0, scenario.qd, scenario.control_period)
    kernel = _kernel(ctrl) if driver != "python" else None
    if kernel is None and driver == "compiled":
        raise ValidationError("driver", driver, "'auto' or 'python' for a controller without a compiled kernel "
                              "(no kernel_spec)", scenario.source)
    if kernel is None and (scenario.engine != "analytic" or scenario.integrator != "rk4"):
        raise ValidationError("controller", getattr(ctrl, "name", type(ctrl).__name__),
                              "a built-in controller on this plant: a Python controller runs on the analytic plant "
                              f"with rk4 (this scenario: engine {scenario.engine!r}, integrator "
                              f"{scenario.integrator!r})", scenario.source)
    n = scenario.n_steps
    rows = n + 2  # one spare for the row that records a stroke violation
    T, COND = np.zeros(rows), np.zeros(rows)
    Q, QD, TAU_CMD, TAU = (np.zeros((rows, 6)) for _ in range(4))
    PHI = np.zeros((rows, 3))
    x0 = np.concatenate([scenario.q0, np.zeros(6)])
    L_min, L_max = scenario.plant.stroke or (-np.inf, np.inf)
    d_start, d_stop, d_force, edges = _disturbance_arrays(scenario)
    noise = _noise(scenario, rows)
    rest = (x0, scenario.qd, scenario.control_period, n, scenario.substeps, *_force_bounds(scenario, rows),
            d_start, d_stop, d_force, edges, noise, _sensor_source(scenario, rows), scenario.measure == "legs",
            scenario.singular_cond, L_min, L_max, scenario.stop_error, T, Q, QD, TAU_CMD, TAU, PHI, COND)
    extra = {}
    if kernel is None:
        code, used = run_python(ctrl, pack(scenario.model), pack(scenario.plant), *rest)
    else:
        args = (pack(scenario.model), pack(scenario.plant), *kernel, *rest)
        if scenario.engine == "mujoco":
            from .mujoco_loop import run_mujoco
            code, used = run_mujoco(*args, platform=scenario.plant, stats=extra)
        elif scenario.integrator == "rk4":
            code, used = run_rk4_chunked(*args)  # calls of < 0.1 s: Ctrl-C and SIGTERM act at once
        else:
            from .reference import run_dop853
            code, used = run_dop853(*args, rtol=scenario.rtol, atol=scenario.atol)
    status = _STATUS[code]
    message = {"completed": f"ran {scenario.duration:g} s",
               "singular": f"stopped at t = {T[used - 1]:.6g} s: cond_F(J) = {COND[used - 1]:.3g} > {scenario.singular_cond:.3g}",
               "diverged": f"stopped at t = {T[used - 1]:.6g} s: non-finite state or force, or a leg outside its stroke",
               "stopped": f"stopped at t = {T[used - 1]:.6g} s: max |q - q_d| > stop_error = {scenario.stop_error:g}",
               "fk_failed": f"stopped at t = {T[used - 1]:.6g} s: forward kinematics of the measured leg lengths did not converge"}[status]
    name = str(getattr(ctrl, "name", type(ctrl).__name__))
    qd = np.broadcast_to(np.asarray(scenario.qd, dtype=float), (used, 6)).copy()
    return SimResult(status, name, T[:used].copy(), Q[:used].copy(), QD[:used].copy(), qd, np.zeros((used, 6)),
                     TAU_CMD[:used].copy(), TAU[:used].copy(), PHI[:used].copy(), COND[:used].copy(), message,
                     scenario.name,
                     meta={"type": str(getattr(ctrl, "type", type(ctrl).__name__)), "integrator": scenario.integrator,
                           "engine": scenario.engine, "driver": "python" if kernel is None else "compiled",
                           "warnings": _warnings(T[:used], COND[:used]), **extra},
                     plant_packed=pack(scenario.plant))


#: cond_F(J) above which a run gets a warning (it stops at ``singular_cond``).
SINGULAR_WARN = 1e3


def _warnings(t: np.ndarray, cond: np.ndarray) -> list[str]:
    """Warnings about the run: so far, passing close to a singularity."""
    out = []
    over = np.flatnonzero(cond > SINGULAR_WARN)
    if over.size:
        out.append(f"cond_F(J) went above {SINGULAR_WARN:g} at t = {t[over[0]]:.4g} s "
                   f"({over.size} samples, max {np.nanmax(cond):.3g}): forces near a singularity are unreliable")
    return out
