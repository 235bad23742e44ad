"""The MuJoCo plant: the platform as an independent closed-chain multibody simulation.

:class:`MujocoPlant` builds the model of :mod:`.mjcf` from a Platform and a control period,
sets a consistent state from ``(q, q')``, advances one control interval under held leg forces, and
reads back ``(q, q')`` and the constraint violation (the joint gap at the top spherical joints).
It also exposes the quantities the cross-checks need: the holding forces from ``mj_inverse``, the
platform acceleration MuJoCo computes, and the exact constrained acceleration rebuilt from MuJoCo's
mass matrix, bias forces and constraint Jacobian.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import mujoco
import numpy as np

from ..platform import Platform
from .mjcf import DEFAULT_INTEGRATOR, SOLIMP_D, build_mjcf, route_mujoco_warnings
from .requirements import check_platform_for_mujoco
from .state import (
    LEG_QVEL,
    NQ,
    NV,
    max_gap,
    pose_to_qpos,
    qddot_from_qacc,
    qdot_from_qvel,
    qpos_to_pose,
    qvel_free_from_qdot,
    read_task_state_into,
)

route_mujoco_warnings()

__all__ = ["MujocoPlant", "AssemblyError", "ASSEMBLY_TOL", "AccelerationCheck", "acceleration_check", "spin_bias"]

#: Largest top-joint gap accepted when a state is set [m]: the chain is assembled by inverse
#: kinematics, so only rounding is left (about 1e-15 m on the presets).
ASSEMBLY_TOL = 1e-12


class AssemblyError(RuntimeError):
    """The chain could not be assembled at the requested state (gap above the tolerance)."""


class MujocoPlant:
    """A MuJoCo model of ``platform`` stepped in control intervals.

    Parameters
    ----------
    platform : Platform
        The plant (geometry, bodies, gravity); the MJCF is generated from it.
    control_period : float [s]
        The interval over which a force is held.
    substeps : int
        MuJoCo steps per control period: ``timestep = control_period / substeps``.
    integrator : str
        MuJoCo's integrator ("RK4" by default, "Euler", "implicitfast", "implicit").
    solimp_d : float
        Impedance of the connect constraints (0.9999, MuJoCo's maximum).

    Raises
    ------
    ValidationError
        If MuJoCo cannot simulate ``platform`` faithfully (:func:`.check_platform_for_mujoco`).

    Attributes
    ----------
    model : mujoco.MjModel
    data : mujoco.MjData
    xml : str
        The generated MJCF.
    """

    def __init__(self, platform: Platform, control_period: float, substeps: int = 1, *,
                 integrator: str = DEFAULT_INTEGRATOR, solimp_d: float = SOLIMP_D):
        if not control_period > 0:
            raise ValueError(f"control_period must be > 0, got {control_period!r}")
        if int(substeps) < 1:
            raise ValueError(f"substeps must be >= 1, got {substeps!r}")
        # a ValidationError naming the field, rather than MuJoCo's compiler error or a bad run
        check_platform_for_mujoco(platform)
        self.platform = platform
        self.control_period = float(control_period)
        self.substeps = int(substeps)
        self.timestep = self.control_period / self.substeps
        self.integrator = integrator
        self.solimp_d = float(solimp_d)
        self.xml = build_mjcf(platform, self.timestep, integrator=integrator, solimp_d=solimp_d)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        m = self.model
        assert m.nq == NQ and m.nv == NV and m.nu == 6 and m.neq == 6
        site = lambda name: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, name)  # noqa: E731
        body = lambda name: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)  # noqa: E731
        self._tip = np.array([site(f"tip{i}") for i in range(1, 7)], dtype=np.int64)
        self._top = np.array([site(f"top{i}") for i in range(1, 7)], dtype=np.int64)
        self._upper = np.array([body(f"leg{i}_upper") for i in range(1, 7)])
        self._platform_body = body("platform")
        # actuator moment arms: ctrl i drives the slide of leg i with gear 1
        self._B = np.zeros((NV, 6))
        self._B[LEG_QVEL[:, 2], np.arange(6)] = 1.0
        self._q_ref = np.zeros(6)
        self._bad_qacc0 = 0
        self._jacp = np.zeros((3, NV))
        self._jacp2 = np.zeros((3, NV))

    # -- state ---------------------------------------------------------------------------------
    def set_state(self, q, qdot, *, tol: float = ASSEMBLY_TOL) -> None:
        """Put the model in the consistent state ``(q, q')``.

        The legs are assembled by inverse kinematics; their joint velocities solve
        ``J_c,legs qvel_legs = -J_c,free qvel_free`` (the constraint Jacobian's equations), so the
        top joints have zero gap velocity too.

        Parameters
        ----------
        q : array_like, shape (6,) [m, rad]
        qdot : array_like, shape (6,) [m/s, rad/s]
        tol : float [m]
            Largest top-joint gap accepted after assembly.

        Raises
        ------
        AssemblyError
            If the gap is above ``tol``.
        """
        m, d = self.model, self.data
        q = np.asarray(q, dtype=float)
        d.qpos[:] = pose_to_qpos(self.platform, q)
        d.qvel[:] = 0.0
        d.qvel[:6] = qvel_free_from_qdot(q, qdot)
        d.qacc_warmstart[:] = 0.0
        mujoco.mj_fwdPosition(m, d)
        gap = self.constraint_violation()
        if not gap <= tol:
            raise AssemblyError(f"top-joint gap {gap:.3g} m after assembly at q = {q.tolist()} (tol {tol:.1g} m)")
        Jc = self.constraint_jacobian()
        d.qvel[6:] = np.linalg.solve(Jc[:, 6:], -Jc[:, :6] @ d.qvel[:6])
        mujoco.mj_forward(m, d)
        self._q_ref = q.copy()
        self._bad_qacc0 = int(d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number)

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """The current ``(q, q')``, shapes (6,), (6,) [m, rad], [m/s, rad/s].

        The Euler angles are unwrapped to lie nearest to the previous ones read or set.
        """
        q = qpos_to_pose(self.platform, self.data.qpos, reference=self._q_ref)
        self._q_ref = q.copy()
        return q, qdot_from_qvel(q, self.data.qvel)

    def read_state_into(self, x: np.ndarray) -> None:
        """The current ``[q, q']`` into ``x`` (12,), compiled (the closed loop's fast path of
        :meth:`state`; the same unwrapping of the Euler angles)."""
        read_task_state_into(self.data.qpos, self.data.qvel, self.platform.home_height, self._q_ref, x)
        self._q_ref[:] = x[:6]

    def constraint_violation(self) -> float:
        """Largest top-joint gap ``max_i |tip_i - top_i|`` [m] at the last computed kinematics."""
        return max_gap(self.data.site_xpos, self._tip, self._top)

    def sampled_violation(self) -> float:
        """Top-joint gap [m] at the current qpos (recomputes the kinematics first)."""
        mujoco.mj_kinematics(self.model, self.data)
        return self.constraint_violation()

    def constraint_jacobian(self) -> np.ndarray:
        """``J_c = d(tip_i - top_i)/d qvel`` for the six top joints, shape (18, 24).

        Needs the position stage (``mj_fwdPosition`` or ``mj_forward``) at the current qpos.
        """
        m, d = self.model, self.data
        Jc = np.empty((18, NV))
        for i in range(6):
            mujoco.mj_jacSite(m, d, self._jacp, None, int(self._tip[i]))
            mujoco.mj_jacSite(m, d, self._jacp2, None, int(self._top[i]))
            Jc[3 * i:3 * i + 3] = self._jacp - self._jacp2
        return Jc

    def constraint_jacobian_dot(self) -> np.ndarray:
        """Time derivative of :meth:`constraint_jacobian`, shape (18, 24) (``mj_jacDot``).

        Needs ``mj_forward`` (positions and velocities) at the current state.
        """
        m, d = self.model, self.data
        Jd = np.empty((18, NV))
        for i in range(6):
            mujoco.mj_jacDot(m, d, self._jacp, None, d.site_xpos[self._tip[i]], int(self._upper[i]))
            mujoco.mj_jacDot(m, d, self._jacp2, None, d.site_xpos[self._top[i]], self._platform_body)
            Jd[3 * i:3 * i + 3] = self._jacp - self._jacp2
        return Jd

    # -- stepping ------------------------------------------------------------------------------
    def advance(self, tau, duration: float | None = None) -> None:
        """Integrate under the held leg forces ``tau`` (6,) [N] for one control period, or for
        ``duration`` [s] (a piece of one, e.g. up to a disturbance edge).

        A piece is covered by ``ceil(duration / timestep)`` equal MuJoCo steps, none longer than
        the nominal timestep, so no step crosses the end of the piece.
        """
        m, d = self.model, self.data
        d.ctrl[:] = tau
        if duration is None or abs(duration - self.control_period) <= 1e-12 * self.control_period:
            mujoco.mj_step(m, d, self.substeps)
            return
        n = max(1, math.ceil(duration / self.timestep * (1 - 1e-12)))
        m.opt.timestep = duration / n
        try:
            mujoco.mj_step(m, d, n)
        finally:
            m.opt.timestep = self.timestep

    def bad_qacc_warnings(self) -> int:
        """How many bad (non-finite or huge) accelerations MuJoCo flagged since :meth:`set_state`."""
        return int(self.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number) - self._bad_qacc0

    def healthy(self) -> bool:
        """False once MuJoCo flagged a bad acceleration since the last :meth:`set_state`, or the
        state is not finite."""
        d = self.data
        return self.bad_qacc_warnings() == 0 and bool(np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel)))

    # -- checks --------------------------------------------------------------------------------
    def qacc(self, tau) -> np.ndarray:
        """MuJoCo's generalised acceleration (24,) at the current state under leg forces ``tau`` [N]."""
        self.data.ctrl[:] = tau
        mujoco.mj_forward(self.model, self.data)
        return self.data.qacc.copy()

    def task_acceleration(self, tau) -> np.ndarray:
        """``q''`` (6,) [m/s^2, rad/s^2] as MuJoCo computes it (soft constraints) under ``tau``."""
        q, qdot = self.state()
        return qddot_from_qacc(q, qdot, self.qacc(tau))

    def exact_qacc(self, tau) -> np.ndarray:
        """The exactly constrained acceleration (24,), rebuilt from MuJoCo's mass matrix M, bias
        forces c, actuator forces and the constraint Jacobian:
        ``[[M, J_c^T], [J_c, 0]] [qacc, -lambda] = [B tau - c, -J_c' qvel]``."""
        m, d = self.model, self.data
        d.ctrl[:] = tau
        mujoco.mj_forward(m, d)
        M = np.empty((NV, NV))
        mujoco.mj_fullM(m, d, M)
        Jc, Jd = self.constraint_jacobian(), self.constraint_jacobian_dot()
        K = np.zeros((NV + 18, NV + 18))
        K[:NV, :NV], K[:NV, NV:], K[NV:, :NV] = M, Jc.T, Jc
        rhs = np.concatenate([d.qfrc_actuator + d.qfrc_passive - d.qfrc_bias, -Jd @ d.qvel])
        return np.linalg.solve(K, rhs)[:NV]

    def exact_task_acceleration(self, tau) -> np.ndarray:
        """``q''`` (6,) of :meth:`exact_qacc`, the hard-constraint limit of MuJoCo's model."""
        q, qdot = self.state()
        return qddot_from_qacc(q, qdot, self.exact_qacc(tau))

    def holding_forces(self, q) -> np.ndarray:
        """Leg forces (6,) [N] that hold the platform still at pose ``q``, from MuJoCo.

        ``mj_inverse`` with ``qvel = qacc = 0`` gives the generalised force the model needs,
        ``qfrc_inverse + qfrc_constraint = c(q) - qfrc_passive`` (MuJoCo splits off the part its
        soft constraint model would supply; we add it back). That force is split by least squares
        into actuator and constraint parts, ``B tau + J_c^T lambda``: 24 equations, 6 + 18 unknowns.
        """
        m, d = self.model, self.data
        self.set_state(q, np.zeros(6))
        d.qacc[:] = 0.0
        mujoco.mj_inverse(m, d)
        need = d.qfrc_inverse + d.qfrc_constraint
        A = np.hstack([self._B, self.constraint_jacobian().T])
        x, *_ = np.linalg.lstsq(A, need, rcond=None)
        return x[:6]


# -- the dynamic cross-check and its error bound ------------------------------------------------
class AccelerationCheck(NamedTuple):
    """MuJoCo's platform acceleration against our model's at one state, with the error bound.

    All norms are the task-space energy norm ``||x||_M = sqrt(x^T M(q) x)`` of our model's M
    [sqrt(kg) m/s^2]; the ``rel_*`` fields are divided by ``||qddot_model||_M``.
    """

    qddot_mujoco: np.ndarray  #: (6,) MuJoCo's (soft-constraint) acceleration, as q''
    qddot_exact: np.ndarray  #: (6,) the hard-constraint acceleration rebuilt from MuJoCo's M, bias, J_c
    qddot_model: np.ndarray  #: (6,) our forward dynamics
    error: float  #: ||qddot_mujoco - qddot_model||_M
    bound: float  #: bound_soft + bound_spin, which error must not exceed
    bound_soft: float  #: c_map s / (1 + s) ||qacc* - qacc_smooth||_M24 (soft constraints)
    bound_spin: float  #: (rho ||qddot_model||_M + ||h_spin||_M^-1) / (1 - rho) (neglected leg spin)
    s: float  #: largest generalised eigenvalue of (R, J_c M24^-1 J_c^T), MuJoCo's softness
    rho: float  #: largest generalised eigenvalue of (Delta M, M), the neglected spin inertia
    c_map: float  #: operator norm of the map from MuJoCo's qacc (M24 norm) to q'' (M norm)
    model_norm: float  #: ||qddot_model||_M
    exact_error: float  #: ||qddot_exact - qddot_model||_M (the spin part alone)

    @property
    def rel_error(self) -> float:
        """error / ||qddot_model||_M."""
        return self.error / self.model_norm

    @property
    def rel_bound(self) -> float:
        """bound / ||qddot_model||_M."""
        return self.bound / self.model_norm


def _m_norm(x, M) -> float:
    return float(np.sqrt(x @ M @ x))


def spin_bias(platform: Platform, q, qdot) -> np.ndarray:
    """Velocity-product forces (6,) [N, N m] of the neglected leg spin: the Christoffel form of
    ``Delta M`` (:func:`stewart.dynamics.spin.spin_inertia`), with its derivatives by complex step.

    ``h_k = sum_ij (d_i DeltaM_kj - 1/2 d_k DeltaM_ij) q'_i q'_j``.
    """
    from ..dynamics.spin import spin_inertia
    q, qdot = np.asarray(q, dtype=float), np.asarray(qdot, dtype=float)
    step = 1e-30
    dDM = np.array([spin_inertia(platform, q + 1j * step * e).imag / step for e in np.eye(6)])
    return (np.einsum("ikj,i,j->k", dDM, qdot, qdot) - 0.5 * np.einsum("kij,i,j->k", dDM, qdot, qdot))


def acceleration_check(plant: MujocoPlant, q, qdot, tau) -> AccelerationCheck:
    """Compare MuJoCo's platform acceleration with our forward dynamics at ``(q, q', tau)``.

    The bound (docs/mujoco.md) has two parts, each computed at the state:

    * soft constraints. MuJoCo's acceleration minimises ``1/2 |a - a0|^2_M24 + 1/2 |J_c a - a_ref|^2_R^-1``
      (Gauss's principle with a regulariser R). The exact one has R = 0. With ``A = J_c M24^-1 J_c^T``
      and ``S = A^-1/2 R A^-1/2``, their difference is ``M24^-1 J_c^T (A + R)^-1 R lambda*``, whose
      M24 norm is at most ``s / (1 + s) ||a* - a0||_M24``, ``s = lambda_max(S)``. ``a0`` is MuJoCo's
      unconstrained acceleration (``qacc_smooth``). ``c_map`` carries it to q'' in our M norm.
    * the leg spin our model neglects. MuJoCo's reduced dynamics is ``(M + Delta M) a = F - h_spin``
      (the tests check this to rounding); ours is ``M a_m = F``. So
      ``M (a_m - a) = Delta M a + h_spin`` and ``||a_m - a||_M <= (rho ||a_m||_M + ||h_spin||_M^-1) / (1 - rho)``,
      ``rho = lambda_max(Delta M, M)``.

    Parameters
    ----------
    plant : MujocoPlant
    q : array_like, shape (6,) [m, rad]
    qdot : array_like, shape (6,) [m/s, rad/s]
    tau : array_like, shape (6,) [N]
    """
    from scipy.linalg import cholesky, eigh, solve_triangular

    from ..dynamics import forward_dynamics, mass_matrix
    from ..dynamics.spin import spin_inertia
    from ..kinematics import euler_rate_matrix, rotation
    p = plant.platform
    q, qdot, tau = (np.asarray(x, dtype=float) for x in (q, qdot, tau))
    plant.set_state(q, qdot)
    m, d = plant.model, plant.data
    qacc_exact = plant.exact_qacc(tau)          # also runs mj_forward with ctrl = tau
    qacc_mj = d.qacc.copy()
    qacc_smooth = d.qacc_smooth.copy()
    R = d.efc_R[:18].copy()
    M24 = np.empty((NV, NV))
    mujoco.mj_fullM(m, d, M24)
    Jc = plant.constraint_jacobian()
    A = Jc @ np.linalg.solve(M24, Jc.T)
    s = float(eigh(np.diag(R), A, eigvals_only=True)[-1])
    dq_exact = qacc_exact - qacc_smooth
    soft_24 = s / (1 + s) * _m_norm(dq_exact, M24)
    # c_map = || Lt^T T P_f L24^-T ||_2, with M = Lt Lt^T, M24 = L24 L24^T
    Mt = mass_matrix(p, q)
    Lt = cholesky(Mt, lower=True)
    L24 = cholesky(M24, lower=True)
    Tmap = np.zeros((6, NV))
    Tmap[:3, :3] = np.eye(3)
    Tmap[3:, 3:6] = np.linalg.solve(euler_rate_matrix(q[3:]), rotation(q[3:]))
    G = Lt.T @ solve_triangular(L24, Tmap.T, lower=True, trans="T").T
    c_map = float(np.linalg.norm(G, 2))
    a_model = forward_dynamics(p, q, qdot, tau)
    DM = spin_inertia(p, q)
    rho = float(eigh(DM, Mt, eigvals_only=True)[-1])
    hs = spin_bias(p, q, qdot)
    spin = (rho * _m_norm(a_model, Mt) + float(np.sqrt(hs @ np.linalg.solve(Mt, hs)))) / (1 - rho)
    a_mj = qddot_from_qacc(q, qdot, qacc_mj)
    a_ex = qddot_from_qacc(q, qdot, qacc_exact)
    soft = c_map * soft_24
    return AccelerationCheck(a_mj, a_ex, a_model, _m_norm(a_mj - a_model, Mt), soft + spin, soft, spin,
                             s, rho, c_map, _m_norm(a_model, Mt), _m_norm(a_ex - a_model, Mt))
