"""Linearisation of the platform, open loop at a pose or closed loop about a set point, as a
python-control :class:`~control.StateSpace` with its modes.

Open loop at a pose q (``controller=None``)
--------------------------------------------
The plant ``M(q) q'' + h(q, q') + G(q) = J(q)^T tau`` is held still at q by the holding force
``tau0 = J(q)^-T G(q)``. With the state ``x = [dq, dq']`` (12) and the input ``dtau = tau - tau0``,
the first-order terms about ``(q, 0, tau0)`` are:

* ``h`` is quadratic in q', so neither it nor its derivatives enter at q' = 0;
* ``J^T tau0 - G`` vanishes at q, so the derivative of ``M^-1`` multiplies zero;

which leaves ``M dq'' = K dq + J^T dtau`` with ``K = d/dq (J(q)^T tau0 - G(q))`` (tau0 held
fixed): ``A = [[0, I], [M^-1 K, 0]]``, ``B = [[0], [M^-1 J^T]]``. J is dL/dq, so ``J^T tau0`` is
the gradient of ``tau0 . L(q)`` and G that of the potential energy: K is the Hessian of a
potential (symmetric), constant leg forces are conservative, and A's eigenvalues come in pairs
``+-sqrt(mu)``, mu the (real) eigenvalues of ``M^-1 K``: the open loop is marginal or unstable,
never asymptotically stable.

Closed loop about q = q_d (``controller=...``)
----------------------------------------------
The controller's law is linearised as a linear feedback of the plant state, with its own states
where it has them, and closed around the same plant: the state is ``[dq, dq', x_c]``, the input
stays a leg-force disturbance added to the command. ``x_c`` is

* :class:`~stewart.control.LinearPD`: none (12 states);
* :class:`~stewart.control.LegPID`: the six integrators ``z = int e_L`` [m s], about ``tau0 / Ki``
  (18 states);
* :class:`~stewart.control.BoundedController` (TCAC, AC, TPD): none when it is not adaptive, or
  with ``adaptation="frozen"`` (phi_hat held at the model's masses); with ``adaptation="dynamic"``
  (the default for an adaptive law) the estimate's deviation ``dphi_hat`` [kg] (15 states), whose
  equilibrium is the model's masses and whose projection (21) is inactive there (they must lie
  strictly inside [phi_min, phi_max]). ``Tanh`` is linearised about e = 0 (slope 1). The term
  ``LP2 Tanh(KP2 sig(e)^alpha)`` with ``alpha < 1`` has an infinite slope at e = 0 and no
  linearisation: such a law is refused unless ``LP2 = 0``, or, with ``fractional="drop"``, the
  term is left out and :attr:`Linearization.notes` says so.

The controller's model is the plant itself (no model mismatch), and the loop is about a set
point: a reference trajectory and the ``feedforward`` it brings are not linearised. Continuous time: the loop's
sampling at T_c is not in ``sys``; :meth:`Linearization.discrete` gives the sampled-data loop
(the plant under a zero-order hold, the controller's states advanced by forward Euler, as the
controllers do), assuming the force computed at t_k is held over [t_k, t_k + T_c) with no delay,
and no actuator limit, lag or rate limit.

Outputs, for both: the pose deviation dq (6) [m, rad] and the leg-length deviation
``dL = J dq`` (6) [m]. The derivatives are complex-step derivatives of the NumPy model and laws
(exact to rounding); ``tests/test_linearize.py`` holds them to finite differences of the compiled
dynamics.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ..control.controllers import BoundedController, LegPID, LinearPD
from ..dynamics.model import _gravity, _gravity_regressor, _mass_matrix
from ..dynamics.solve import SINGULAR_COND
from ..errors import ValidationError
from ..kinematics import leg_geometry
from ..kinematics.arguments import finite_array
from ..kinematics.legs import _jacobian
from ..kinematics.rotation import EULER_SINGULAR_COS
from ..platform import Platform

if TYPE_CHECKING:  # python-control costs about a second to import (scipy.signal, pyplot): on use only
    import control

__all__ = ["ADAPTATION", "FRACTIONAL", "POSE_NAMES", "Linearization", "linearize", "tracking_bandwidth"]

#: Names of the pose coordinates q = [X, Y, Z, beta, gamma, delta].
POSE_NAMES = ("x", "y", "z", "beta", "gamma", "delta")
ADAPTATION = ("dynamic", "frozen")
FRACTIONAL = ("refuse", "drop")
_LEGS = tuple(f"L{i}" for i in range(1, 7))
_FORCES = tuple(f"tau{i}" for i in range(1, 7))
_PHI = ("phi_top", "phi_lower", "phi_upper")
_CS_STEP = 1e-30  # complex step [m, rad, ...]: no subtraction, so any tiny step is exact to rounding


@dataclass(frozen=True, eq=False)
class Linearization:
    """A linearised platform and its modes.

    Attributes
    ----------
    sys : control.StateSpace
        Continuous-time model, n states, 6 inputs (``tau1..tau6``: leg-force deviation [N]),
        12 outputs (``x, y, z, beta, gamma, delta`` [m, rad], then ``L1..L6`` [m]). States:
        ``x..delta``, ``xdot..deltadot`` [m/s, rad/s], then the controller's (``z1..z6`` [m s] for
        the PID, ``phi_top, phi_lower, phi_upper`` [kg] for an adaptive law).
    q : ndarray, shape (6,) [m, rad]
        The pose (the set point, for a closed loop).
    hold : ndarray, shape (6,) [N]
        ``tau0 = J^-T G(q)``, the leg forces that hold the platform still at q.
    poles : ndarray, shape (n,), complex [1/s]
        Eigenvalues of ``sys.A``, by natural frequency.
    mode_shapes : ndarray, shape (n, n), complex
        Column k is the (unit) eigenvector of ``poles[k]``.
    natural_frequencies : ndarray, shape (n,) [rad/s]
        ``|pole|``.
    damping : ndarray, shape (n,)
        ``-Re(pole) / |pole|`` (negative for an unstable pole, NaN for a pole at 0).
    controller : str or None
        The controller's name, None for the open loop.
    notes : tuple of str
        What the linearisation left out or held fixed, in words.
    """

    sys: control.StateSpace
    q: np.ndarray
    hold: np.ndarray
    poles: np.ndarray
    mode_shapes: np.ndarray
    natural_frequencies: np.ndarray
    damping: np.ndarray
    controller: str | None = None
    notes: tuple[str, ...] = ()
    _plant: tuple = field(default=(), repr=False)  # (A_p, B_p) of the open loop at q
    _law: tuple = field(default=(), repr=False)  # (Dc, Cc, Ac, Bc) of the linearised controller
    _reference: tuple = field(default=(), repr=False)  # (Dr, Br): the law's slopes in [dq_d, q_d', q_d'']

    def reference_response(self, omega) -> tuple[np.ndarray, np.ndarray]:
        """The closed loop's frequency response from the reference: pose and leg force, continuous time.

        The reference ``q_d(t) = q_d + dr(t)`` enters the law through ``dr``, ``dr'`` and ``dr''`` (the last
        with ``feedforward = "reference"`` only, whose ``M(q_d) q_d''`` is the linear part of the feedforward).
        At ``s = j omega``: ``dq = H_q(s) dr`` and ``dtau = H_tau(s) dr``, with

            x(s) = (sI - A)^-1 (B0 + B1 s + B2 s^2) dr,   B_k = [B_p Dr_k; Br_k],
            H_q = [I 0 0] x,   H_tau = [Dc Cc] x + Dr_0 + Dr_1 s + Dr_2 s^2,

        ``Dr_k`` the law's slope in the k-th derivative of the reference (``Br_k`` for its own states).

        Parameters
        ----------
        omega : array_like, shape (n,) [rad/s]

        Returns
        -------
        pose : ndarray, shape (n, 6, 6), complex [m/m, m/rad, rad/m, rad/rad]
            ``pose[k, i, j]``: axis i of q per unit of axis j of q_d.
        force : ndarray, shape (n, 6, 6), complex [N/m, N/rad]
            ``force[k, i, j]``: leg i's force per unit of axis j of q_d.

        Raises
        ------
        ValidationError
            For the open loop (no controller: no reference), or ``omega`` not finite numbers >= 0.
        """
        if self.controller is None:
            raise ValidationError("controller", None, "a closed loop (linearize with a controller): the open loop has "
                                  "no reference")
        w = np.asarray(omega, dtype=float).reshape(-1)
        if not (np.all(np.isfinite(w)) and np.all(w >= 0)):
            raise ValidationError("omega", np.asarray(omega).tolist(), "finite frequencies >= 0 [rad/s]")
        A = np.asarray(self.sys.A)
        A_p, B_p = self._plant
        Dc, Cc, _Ac, _Bc = self._law
        Dr, Br = self._reference
        B = [np.vstack([B_p @ Dr[:, 6 * k:6 * k + 6], Br[:, 6 * k:6 * k + 6]]) for k in range(3)]
        K = np.hstack([Dc, Cc])
        n = A.shape[0]
        s = (1j * w)[:, None, None]  # every frequency at once: one batched solve
        x = np.linalg.solve(s * np.eye(n) - A, B[0] + s * B[1] + s**2 * B[2])  # (m, n, 6)
        pose = x[:, :6, :]
        force = K @ x + Dr[:, :6] + s * Dr[:, 6:12] + s**2 * Dr[:, 12:]
        return pose, force

    @property
    def stable(self) -> bool:
        """True when every pole has a negative real part."""
        return bool(np.all(self.poles.real < 0))

    def discrete(self, control_period: float) -> control.StateSpace:
        """The sampled-data loop at period ``control_period`` [s], as a discrete StateSpace.

        The plant is sampled with a zero-order hold (the force computed at t_k is held over
        [t_k, t_k + T_c), no delay); the controller's states advance by forward Euler,
        ``x_c[k+1] = x_c[k] + T_c x_c'``, as the controllers' ``step`` does. The disturbance input
        is held over each period too. States, inputs and outputs as in :attr:`sys`.

        Parameters
        ----------
        control_period : float [s]

        Returns
        -------
        control.StateSpace
            Discrete time, ``dt = control_period``; A (n, n), B (n, 6), C (12, n), D (12, 6).

        Raises
        ------
        ValidationError
            If ``control_period`` is not a positive finite number.
        """
        T = float(control_period)
        if not (np.isfinite(T) and T > 0):
            raise ValidationError("control_period", control_period, "a positive number of seconds")
        A_p, B_p = self._plant
        n_p = A_p.shape[0]
        import control

        plant = control.sample_system(control.ss(A_p, B_p, np.eye(n_p), 0), T, method="zoh")
        Phi, Gam = np.asarray(plant.A), np.asarray(plant.B)
        Dc, Cc, Ac, Bc = self._law
        n_c = Ac.shape[0]
        A = np.block([[Phi + Gam @ Dc, Gam @ Cc], [T * Bc, np.eye(n_c) + T * Ac]])
        B = np.vstack([Gam, np.zeros((n_c, 6))])
        return control.ss(A, B, self.sys.C, self.sys.D, dt=T, inputs=self.sys.input_labels,
                          outputs=self.sys.output_labels, states=self.sys.state_labels, name=self.sys.name)


def tracking_bandwidth(freq_hz: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Per axis j (6,) [Hz]: the first frequency of ``freq_hz`` (n,) where |H_q[j, j]| (``pose`` (n, 6, 6), from
    :meth:`Linearization.reference_response`) falls 3 dB below its value at the first frequency; NaN where it never
    does over the band."""
    mag = np.abs(pose[:, np.arange(6), np.arange(6)])  # (n, 6)
    out = np.full(6, np.nan)
    for j in range(6):
        below = np.flatnonzero(mag[:, j] < mag[0, j] / np.sqrt(2))
        if below.size:
            out[j] = float(freq_hz[below[0]])
    return out


def linearize(platform: Platform, q: ArrayLike, controller: LinearPD | LegPID | BoundedController | None = None,
              *, adaptation: str = "dynamic", fractional: str = "refuse") -> Linearization:
    """Linearise the platform at pose q: the open loop, or the closed loop with ``controller``
    about its equilibrium at q = q_d (see the module's text for the equations).

    Parameters
    ----------
    platform : Platform
        The plant, and the controller's model.
    q : array_like, shape (6,) [m, rad]
        The pose; for a closed loop, the set point q_d (the controller's own ``qd`` is not read).
    controller : LinearPD, LegPID or BoundedController, optional
        None: the open loop, input about the holding force ``J^-T G(q)``.
    adaptation : {"dynamic", "frozen"}
        For an adaptive BoundedController: include the estimate's dynamics (3 states), or hold
        phi_hat at the model's masses. Ignored otherwise.
    fractional : {"refuse", "drop"}
        A BoundedController with ``alpha < 1`` and ``LP2 > 0``: refuse it (``sig(e)^alpha`` has no
        derivative at 0), or linearise without the LP2 term (said in ``notes``).

    Returns
    -------
    Linearization
        ``.sys`` is the python-control StateSpace; ``.poles``, ``.natural_frequencies``,
        ``.damping`` and ``.mode_shapes`` its modes.

    Raises
    ------
    ValidationError
        ``platform`` not a Platform; ``q`` not six finite numbers, or a pose where E or J is
        singular (field ``q``); an unknown controller, ``adaptation`` or ``fractional``; ``alpha``
        (fractional law, refused); ``platform.phi`` on or outside an adaptive law's box (dynamic
        adaptation).
    """
    if not isinstance(platform, Platform):
        raise ValidationError("platform", platform, "a stewart.Platform")
    q = finite_array("q", q)
    _choice("adaptation", adaptation, ADAPTATION)
    _choice("fractional", fractional, FRACTIONAL)
    if not abs(np.cos(q[3])) > EULER_SINGULAR_COS:
        raise ValidationError("q", q, f"a pose with |cos(beta)| > {EULER_SINGULAR_COS:g} (the Euler-rate map "
                              "E, and M with it, is singular there)")
    J = _jacobian(platform, q)
    cond = np.linalg.cond(J)
    if not cond < SINGULAR_COND:
        raise ValidationError("q", q, f"a pose where J is regular (cond_2(J) = {cond:.3g}, at most "
                              f"{SINGULAR_COND:g}): the holding force J^-T G is not defined at a singularity")
    M = _mass_matrix(platform, q).real
    G = _gravity(platform, q).real
    tau0 = np.linalg.solve(J.T, G)
    K = _complex_step(lambda z: _jacobian(platform, z).T @ tau0 - _gravity(platform, z), q)
    Minv = np.linalg.inv(M)
    A_p = np.block([[np.zeros((6, 6)), np.eye(6)], [Minv @ K, np.zeros((6, 6))]])
    B_p = np.vstack([np.zeros((6, 6)), Minv @ J.T])

    law, notes, name = _open_law(), ("open loop: input about the holding force J^-T G(q)",), None
    if controller is not None:
        law, notes, name = _controller_law(platform, q, tau0, controller, adaptation, fractional)
    Dc, Cc, Ac, Bc, xc_names, Dr, Br = law
    A = np.block([[A_p + B_p @ Dc, B_p @ Cc], [Bc, Ac]])
    n_c = Ac.shape[0]
    B = np.vstack([B_p, np.zeros((n_c, 6))])
    C = np.hstack([np.vstack([np.eye(6), J]), np.zeros((12, 6 + n_c))])
    states = list(POSE_NAMES) + [f"{s}dot" for s in POSE_NAMES] + list(xc_names)
    import control

    sys = control.ss(A, B, C, np.zeros((12, 6)), inputs=list(_FORCES), outputs=list(POSE_NAMES) + list(_LEGS),
                     states=states, name=name or "open_loop")
    poles, shapes, wn, zeta = _modes(A)
    return Linearization(sys, _frozen(q), _frozen(tau0), poles, shapes, wn, zeta, name, notes,
                         (A_p, B_p), (Dc, Cc, Ac, Bc), (Dr, Br))


# -- the controllers' laws, as dtau = Dc [dq, dq'] + Cc x_c + Dr dref and x_c' = Bc [dq, dq'] + Ac x_c + Br dref;
# dref = [dq_d, q_d', q_d''] (18,), the reference's deviation from the set point and its rates --------------
def _open_law():
    return np.zeros((6, 12)), np.zeros((6, 0)), np.zeros((0, 0)), np.zeros((0, 12)), (), np.zeros((6, 18)), np.zeros((0, 18))


def _controller_law(platform, q_d, tau0, ctrl, adaptation, fractional):
    """The linearised law of ``ctrl`` about (q_d, 0), with its reference input, and its notes."""
    if isinstance(ctrl, LinearPD):
        ff = _feedforward_slope(platform, q_d, ctrl)

        def force(x, xc, ref):  # tau = J^-T [G(q) + ff - KP e - KD e'], e = q - q_d(t), e' = q' - q_d'(t)
            q, qdot = x[:6], x[6:]
            w = _gravity(platform, q) - ctrl.KP * (q - q_d - ref[:6]) - ctrl.KD * (qdot - ref[6:12]) + ff @ ref[12:]
            return np.linalg.solve(_jacobian(platform, q).T, w)
        return _law(force, None, q_d, np.zeros(0)), ("PD with exact gravity compensation",), ctrl.name
    if isinstance(ctrl, LegPID):
        def force(x, z, ref):  # tau = Kp e_L + Ki z + Kd e_L', e_L = L(q_d(t)) - L(q), e_L' = J(q_d) q_d' - J(q) q'
            q, qdot, r = x[:6], x[6:], q_d + ref[:6]
            return (ctrl.Kp * (leg_geometry(platform, r).L - leg_geometry(platform, q).L) + ctrl.Ki * z
                    + ctrl.Kd * (_jacobian(platform, r) @ ref[6:12] - _jacobian(platform, q) @ qdot))

        def rate(x, z, ref):
            return leg_geometry(platform, q_d + ref[:6]).L - leg_geometry(platform, x[:6]).L
        notes = [("per-leg PID, integrators about tau0 / Ki (the set point's rate is zero, so the rate "
                  "filter does not enter)")]
        if getattr(ctrl, "rate", "analytic") == "filtered":
            notes.append("the reference's leg rate taken as J(q_d) q_d' (the filtered rate's lag is not in the "
                         "reference input)")
        return _law(force, rate, q_d, tau0 / ctrl.Ki, "z"), tuple(notes), ctrl.name
    if isinstance(ctrl, BoundedController):
        return _bounded_law(platform, q_d, ctrl, adaptation, fractional)
    raise ValidationError("controller", ctrl, "None, or a stewart.control LinearPD, LegPID or BoundedController")


def _feedforward_slope(platform, q_d, ctrl) -> np.ndarray:
    """d ff / d q_d'' about (q_d, 0, 0), (6, 6): M(q_d) with ``feedforward = "reference"`` (ff = M(q_d) q_d''
    + C(q_d, q_d') q_d', whose C term is quadratic in q_d'), else zero."""
    if getattr(ctrl, "feedforward", "none") == "reference":
        return _mass_matrix(platform, q_d).real
    return np.zeros((6, 6))


def _bounded_law(platform, q_d, ctrl: BoundedController, adaptation, fractional):
    g, notes = ctrl.gains, []
    fractional_term = g.alpha < 1 and np.any(g.LP2 > 0)
    if fractional_term and fractional == "refuse":
        raise ValidationError("alpha", g.alpha, f"1, or LP2 = 0, to linearise {ctrl.name}: LP2 Tanh(KP2 sig(e)^alpha) "
                              "with alpha < 1 has no derivative at e = 0 (fractional='drop' linearises without it)")
    LP2 = np.zeros(6) if fractional_term else g.LP2
    if fractional_term:
        notes.append(f"the term LP2 Tanh(KP2 sig(e)^{g.alpha:g}) is left out: with alpha < 1 it has no "
                     "derivative at e = 0 (its slope there is infinite)")
    phi = np.asarray(platform.phi, dtype=float)
    dynamic = ctrl.adaptive and adaptation == "dynamic"
    if dynamic and (np.any(phi <= g.phi_min) or np.any(phi >= g.phi_max)):
        raise ValidationError("platform.phi", phi, f"strictly inside [phi_min, phi_max] = [{g.phi_min.tolist()}, "
                              f"{g.phi_max.tolist()}] of {ctrl.name}: the adaptive loop's equilibrium has phi_hat = "
                              "the model's masses, where the projection (21) must be inactive (adaptation='frozen' "
                              "holds phi_hat there)")
    if ctrl.adaptive and not dynamic:
        notes.append("phi_hat held at the model's masses (adaptation='frozen')")
    notes.append("Tanh linearised about e = 0")
    ff = _feedforward_slope(platform, q_d, ctrl)

    def wrench(x, phi_hat, ref):  # the bracket of (17), alpha = 1 (sig(e)^1 = e) or LP2 = 0
        e, edot = x[:6] - q_d - ref[:6], x[6:] - ref[6:12]
        return (_gravity_regressor(platform, x[:6]) @ phi_hat - g.LP1 * np.tanh(g.KP1 * e)
                - LP2 * np.tanh(g.KP2 * e) - g.LD * np.tanh(g.KD * edot) + ff @ ref[12:])

    if not dynamic:
        def frozen_force(x, xc, ref):
            return np.linalg.solve(_jacobian(platform, x[:6]).T, wrench(x, phi, ref))
        return _law(frozen_force, None, q_d, np.zeros(0)), tuple(notes), ctrl.name

    def force(x, phi_hat, ref):
        return np.linalg.solve(_jacobian(platform, x[:6]).T, wrench(x, phi_hat, ref))

    def rate(x, phi_hat, ref):  # (20): -Gamma Y^T (e' + epsilon Tanh(KP1 e)); (21) inactive inside the box
        e, edot = x[:6] - q_d - ref[:6], x[6:] - ref[6:12]
        return -g.Gamma * (_gravity_regressor(platform, x[:6]).T @ (edot + g.epsilon * np.tanh(g.KP1 * e)))
    return _law(force, rate, q_d, phi, _PHI), tuple(notes), ctrl.name


def _law(force, rate, q_d, xc0, names="z"):
    """Complex-step Jacobians of ``force(x, xc, ref)`` and ``rate(x, xc, ref)`` about ``x = [q_d, 0]``, ``ref = 0``."""
    x0, ref0 = np.concatenate([q_d, np.zeros(6)]), np.zeros(18)
    n_c = xc0.size
    Dc = _complex_step(lambda x: force(x, xc0, ref0), x0)
    Cc = _complex_step(lambda xc: force(x0, xc, ref0), xc0) if n_c else np.zeros((6, 0))
    Dr = _complex_step(lambda ref: force(x0, xc0, ref), ref0)
    if rate is None:
        return Dc, Cc, np.zeros((0, 0)), np.zeros((0, 12)), (), Dr, np.zeros((0, 18))
    Bc = _complex_step(lambda x: rate(x, xc0, ref0), x0)
    Ac = _complex_step(lambda xc: rate(x0, xc, ref0), xc0)
    Br = _complex_step(lambda ref: rate(x0, xc0, ref), ref0)
    labels = tuple(names) if not isinstance(names, str) else tuple(f"{names}{i}" for i in range(1, n_c + 1))
    return Dc, Cc, Ac, Bc, labels, Dr, Br


def _complex_step(f, x0: np.ndarray) -> np.ndarray:
    """``df/dx`` at x0 by complex steps, shape (len(f(x0)), len(x0)): exact to rounding."""
    cols = []
    for j in range(x0.size):
        x = x0.astype(complex)
        x[j] += 1j * _CS_STEP
        cols.append(np.imag(f(x)) / _CS_STEP)
    return np.column_stack(cols)


def _modes(A: np.ndarray):
    poles, shapes = np.linalg.eig(A)
    wn = np.abs(poles)
    with np.errstate(divide="ignore", invalid="ignore"):
        zeta = np.where(wn > 0, -poles.real / np.where(wn > 0, wn, 1.0), np.nan)
    order = np.lexsort((poles.imag, wn))
    return tuple(_frozen(a) for a in (poles[order], shapes[:, order], wn[order], zeta[order]))


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a)
    a.setflags(write=False)
    return a


def _choice(key: str, value, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ValidationError(key, value, f"one of {', '.join(repr(a) for a in allowed)}")
