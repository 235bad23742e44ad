"""Numba kernels for the task-space model, written as scalar loops over the six legs.

These compute exactly what the NumPy reference computes (:mod:`stewart.kinematics.legs`,
:mod:`stewart.dynamics.model`, :mod:`stewart.dynamics.solve`), with the same equations, and agree
with it to rounding (the tests hold them to 1e-12 relative). They do no input checking: shapes and
dtypes are the caller's business (:mod:`stewart.fast` does it); arrays that are not float64 and
C-contiguous work but make numba compile another specialisation. Every ``*_into`` kernel fills
the outputs it is given and allocates one small scratch buffer; the ``*_batch_into`` kernels
allocate it once and loop over the rows of (N, 6) inputs. Forward dynamics solves the 6x6
system with a hand-written Cholesky (see :func:`_cholesky_solve_6` for why not LAPACK).

Packed model
------------
A :class:`~stewart.platform.Platform` is flattened by :func:`pack` into one contiguous float64
array of length :data:`MODEL_SIZE` (the kernels read it through the index constants below):

=========================  ======  ==========================================================
slice                      length  content
=========================  ======  ==========================================================
``BASE : BASE + 18``       18      base joints ``b_i``, row-major (6, 3), world frame [m]
``TOP : TOP + 18``         18      top joints ``r_i``, row-major (6, 3), platform frame [m]
``HOME_HEIGHT``            1       ``h0``: z of the platform's centre of mass at home [m]
``M_TOP``                  1       ``m_top`` [kg]
``I_TOP : I_TOP + 9``      9       ``I_c``, row-major (3, 3), platform frame [kg m^2]
``M_LOWER``                1       ``m_d`` [kg]
``L_LOWER``                1       ``l_d``, lower-body c.o.m. distance from the base joint [m]
``IT_LOWER``               1       ``I_td``, lower-body transverse inertia [kg m^2]
``M_UPPER``                1       ``m_u`` [kg]
``L_UPPER``                1       ``l_u``, upper-body c.o.m. distance from the top joint [m]
``IT_UPPER``               1       ``I_tu``, upper-body transverse inertia [kg m^2]
``GRAVITY``                1       ``g`` (acts along -z) [m/s^2]
``K_LEG``                  1       derived: ``m_d l_d^2 + I_td + I_tu`` [kg m^2]
``IT_SUM``                 1       derived: ``I_td + I_tu`` [kg m^2]
=========================  ======  ==========================================================

``MODEL_SIZE = 56``. The axial leg inertias are not packed: the task-space model neglects them.

Notation (as in the reference): ``q = [X, Y, Z, beta, gamma, delta]``,
``R = Ry(gamma) Rx(beta) Rz(delta)``, ``omega = E theta'``, ``a_i = R r_i``,
``s_i = p + a_i - b_i``, ``L_i = |s_i|``, ``u_i = s_i / L_i``, ``P_i = I - u_i u_i^T``, and the
top-vertex Jacobian ``J_s,i = [I_3, -[a_i]x E]`` (``s_i' = J_s,i q'``).
"""

from __future__ import annotations

from math import cos, sin, sqrt

import numpy as np
from numba import njit

__all__ = [
    "MODEL_SIZE", "pack",
    "jacobian_into", "mass_matrix_into", "bias_forces_into", "gravity_regressor_into",
    "gravity_into", "terms_into", "forward_dynamics_into",
    "jacobian_batch_into", "mass_matrix_batch_into", "bias_forces_batch_into",
    "gravity_regressor_batch_into", "gravity_batch_into", "terms_batch_into",
    "forward_dynamics_batch_into",
]

# -- packed layout (see the module docstring) -------------------------------------------------
BASE = 0
TOP = 18
HOME_HEIGHT = 36
M_TOP = 37
I_TOP = 38
M_LOWER = 47
L_LOWER = 48
IT_LOWER = 49
M_UPPER = 50
L_UPPER = 51
IT_UPPER = 52
GRAVITY = 53
K_LEG = 54
IT_SUM = 55
MODEL_SIZE = 56


def pack(platform) -> np.ndarray:
    """Flatten a platform into the packed model array the kernels read.

    Parameters
    ----------
    platform : Platform

    Returns
    -------
    model : ndarray, shape (MODEL_SIZE,) [mixed SI units, see the module docstring]
        Read-only, C-contiguous float64.
    """
    lo, up = platform.lower_leg, platform.upper_leg
    model = np.zeros(MODEL_SIZE)
    model[BASE:BASE + 18] = np.asarray(platform.base_points, dtype=float).ravel()
    model[TOP:TOP + 18] = np.asarray(platform.top_points, dtype=float).ravel()
    model[HOME_HEIGHT] = platform.home_height
    model[M_TOP] = platform.top.mass
    model[I_TOP:I_TOP + 9] = np.asarray(platform.top.inertia, dtype=float).ravel()
    model[M_LOWER] = lo.mass
    model[L_LOWER] = lo.com_distance
    model[IT_LOWER] = lo.inertia_transverse
    model[M_UPPER] = up.mass
    model[L_UPPER] = up.com_distance
    model[IT_UPPER] = up.inertia_transverse
    model[GRAVITY] = platform.gravity
    model[K_LEG] = lo.mass * lo.com_distance**2 + lo.inertia_transverse + up.inertia_transverse
    model[IT_SUM] = lo.inertia_transverse + up.inertia_transverse
    model.setflags(write=False)
    return model


# =============================================================================================
# Building blocks. The closed loop's RK4 step inlines them at numba-IR level (inline='always'):
# called as separate functions, passing their many array arguments made forward dynamics about a
# third slower at this size. The public kernels below call their compiled twins (_outlined).
# =============================================================================================

@njit(cache=True, fastmath=False)
def _cross(ax, ay, az, bx, by, bz):
    """``a x b`` as a 3-tuple. Not inlined at numba-IR level: each IR inlining deep-copies the
    callee's IR, and this one is called nine times inside the other blocks; LLVM inlines it all the
    same (it takes and returns scalars), with the same run time."""
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@njit(cache=True, fastmath=False, inline='always')
def _workspace():
    """Scratch for one state, as views of a single (7, 6, 6) buffer.

    One allocation: at this size each np.empty costs about as much as a leg's arithmetic (and
    reshaping slices of a flat buffer goes through a C helper, which is worse).

    ======  ===========================================================
    w[0]    R = [:3, :3], E = [3:, 3:], Iw = [:3, 3:], S = [3:, :3]
    w[1]    a = [:, :3], u = [:, 3:]
    w[2]    rows L, trig = [cb, sb, cg, sg, cd, sd], c1, h, G, rhs
    w[3]    J       w[4]  M       w[5]  C (Cholesky factor)
    w[6]    Y = [:, :3]
    ======  ===========================================================
    """
    w = np.empty((7, 6, 6))
    return (w[0, :3, :3], w[0, 3:, 3:], w[0, :3, 3:], w[0, 3:, :3],  # R, E, Iw, S
            w[1, :, :3], w[1, :, 3:],  # a, u
            w[2, 0], w[2, 1], w[2, 2], w[2, 3], w[2, 4], w[2, 5],  # L, trig, c1, h, G, rhs
            w[3], w[4], w[5], w[6, :, :3])  # J, M, C, Y


@njit(cache=True, fastmath=False, inline='always')
def _pose_geometry(model, q, R, E, trig, a, L, u, J):
    """Orientation, leg geometry and the Jacobian at pose q (kinematics.legs.leg_geometry and
    kinematics.legs.jacobian). Fills R, E (3, 3), trig (6,) = [cb, sb, cg, sg, cd, sd],
    a, u (6, 3), L (6,), J (6, 6)."""
    cb, sb = cos(q[3]), sin(q[3])
    cg, sg = cos(q[4]), sin(q[4])
    cd, sd = cos(q[5]), sin(q[5])
    trig[0], trig[1], trig[2], trig[3], trig[4], trig[5] = cb, sb, cg, sg, cd, sd
    # R = Ry(gamma) Rx(beta) Rz(delta)   (rotation.rotation, (A7)-(A15)), multiplied out.
    R[0, 0] = cg * cd + sg * sb * sd
    R[0, 1] = sg * sb * cd - cg * sd
    R[0, 2] = sg * cb
    R[1, 0] = cb * sd
    R[1, 1] = cb * cd
    R[1, 2] = -sb
    R[2, 0] = cg * sb * sd - sg * cd
    R[2, 1] = sg * sd + cg * sb * cd
    R[2, 2] = cg * cb
    # E: omega = E theta', columns Ry e_x, e_y, Ry Rx e_z   (rotation.euler_rate_matrix)
    E[0, 0], E[0, 1], E[0, 2] = cg, 0.0, sg * cb
    E[1, 0], E[1, 1], E[1, 2] = 0.0, 1.0, -sb
    E[2, 0], E[2, 1], E[2, 2] = -sg, 0.0, cg * cb
    # p = (X, Y, h0 + Z)   (legs.pose_position)
    px, py, pz = q[0], q[1], q[2] + model[HOME_HEIGHT]
    for i in range(6):
        rx, ry, rz = model[TOP + 3 * i], model[TOP + 3 * i + 1], model[TOP + 3 * i + 2]
        # a_i = R r_i
        aix = R[0, 0] * rx + R[0, 1] * ry + R[0, 2] * rz
        aiy = R[1, 0] * rx + R[1, 1] * ry + R[1, 2] * rz
        aiz = R[2, 0] * rx + R[2, 1] * ry + R[2, 2] * rz
        a[i, 0], a[i, 1], a[i, 2] = aix, aiy, aiz
        # s_i = p + a_i - b_i,  L_i = |s_i|,  u_i = s_i / L_i
        sx = (px + aix) - model[BASE + 3 * i]
        sy = (py + aiy) - model[BASE + 3 * i + 1]
        sz = (pz + aiz) - model[BASE + 3 * i + 2]
        Li = sqrt(sx * sx + sy * sy + sz * sz)
        ux, uy, uz = sx / Li, sy / Li, sz / Li
        L[i] = Li
        u[i, 0], u[i, 1], u[i, 2] = ux, uy, uz
        # Row i of J = dL/dq: [u_i^T, (a_i x u_i)^T E]   (legs.jacobian, (A25) with erratum 2)
        cx, cy, cz = _cross(aix, aiy, aiz, ux, uy, uz)
        J[i, 0], J[i, 1], J[i, 2] = ux, uy, uz
        J[i, 3] = cx * E[0, 0] + cy * E[1, 0] + cz * E[2, 0]
        J[i, 4] = cx * E[0, 1] + cy * E[1, 1] + cz * E[2, 1]
        J[i, 5] = cx * E[0, 2] + cy * E[1, 2] + cz * E[2, 2]


@njit(cache=True, fastmath=False, inline='always')
def _world_inertia(model, R, Iw):
    """``I_w = R I_c R^T``, the platform's inertia in the world frame
    (model._platform_inertia_world)."""
    for r in range(3):
        for c in range(3):
            acc = 0.0
            for k in range(3):
                acc += R[r, k] * (model[I_TOP + 3 * k] * R[c, 0] + model[I_TOP + 3 * k + 1] * R[c, 1]
                                  + model[I_TOP + 3 * k + 2] * R[c, 2])
            Iw[r, c] = acc


@njit(cache=True, fastmath=False, inline='always')
def _mass_from_geometry(model, E, a, L, J, Iw, S, c1, M):
    """M(q) from the pose geometry   (model.mass_matrix).

    M = M_top + sum_i J_s,i^T M_s,i J_s,i with M_s,i = m_u u_i u_i^T + k_i / L_i^2 P_i and
    k_i = m_d l_d^2 + m_u (L_i - l_u)^2 + I_td + I_tu. Writing c2_i = k_i / L_i^2 and
    c1_i = m_u - c2_i, M_s,i = c1_i u_i u_i^T + c2_i I, and since u_i^T J_s,i = J_i (row i of the
    Jacobian),

        J_s,i^T M_s,i J_s,i = c1_i J_i^T J_i + c2_i J_s,i^T J_s,i.

    The first terms sum to J^T diag(c1) J. The second is a point mass c2_i at top vertex i: with
    J_s,i = [I, -[a_i]x E] it is [[c2 I, -c2 [a_i]x E], [., c2 E^T (|a_i|^2 I - a_i a_i^T) E]], so
    the legs' point masses add a mass sum(c2_i), a first moment w = sum(c2_i a_i) and an inertia
    S = sum c2_i (|a_i|^2 I - a_i a_i^T) about the centre of mass to the platform's.
    Iw must hold R I_c R^T; S (3, 3) and c1 (6,) are scratch.
    """
    m_u, l_u, k0 = model[M_UPPER], model[L_UPPER], model[K_LEG]
    for r in range(3):
        for c in range(3):
            S[r, c] = 0.0
    c2_sum, wx, wy, wz = 0.0, 0.0, 0.0, 0.0
    for i in range(6):
        Li = L[i]
        d = Li - l_u
        c2 = (k0 + m_u * d * d) / (Li * Li)  # k_i / L_i^2
        c1[i] = m_u - c2
        # point mass c2_i at a_i
        aix, aiy, aiz = a[i, 0], a[i, 1], a[i, 2]
        c2_sum += c2
        wx += c2 * aix
        wy += c2 * aiy
        wz += c2 * aiz
        S[0, 0] += c2 * (aiy * aiy + aiz * aiz)
        S[1, 1] += c2 * (aix * aix + aiz * aiz)
        S[2, 2] += c2 * (aix * aix + aiy * aiy)
        S[0, 1] -= c2 * aix * aiy
        S[0, 2] -= c2 * aix * aiz
        S[1, 2] -= c2 * aiy * aiz
    S[1, 0], S[2, 0], S[2, 1] = S[0, 1], S[0, 2], S[1, 2]
    # rank-one parts along the legs: J^T diag(c1) J (upper triangle)
    for r in range(6):
        for c in range(r, 6):
            acc = 0.0
            for i in range(6):
                acc += c1[i] * J[i, r] * J[i, c]
            M[r, c] = acc
    # translation: (m_top + sum c2_i) I
    mt = model[M_TOP] + c2_sum
    for r in range(3):
        M[r, r] += mt
    # coupling: sum_i -c2_i [a_i]x E = -[w]x E; column k is E[:, k] x w
    for k in range(3):
        cx, cy, cz = _cross(E[0, k], E[1, k], E[2, k], wx, wy, wz)
        M[0, 3 + k] += cx
        M[1, 3 + k] += cy
        M[2, 3 + k] += cz
    # rotation: E^T (R I_c R^T + S) E
    for r in range(3):
        for c in range(r, 3):
            acc = 0.0
            for k in range(3):
                acc += E[k, r] * ((Iw[k, 0] + S[k, 0]) * E[0, c] + (Iw[k, 1] + S[k, 1]) * E[1, c]
                                  + (Iw[k, 2] + S[k, 2]) * E[2, c])
            M[3 + r, 3 + c] += acc
    # mirror the upper triangle
    for r in range(6):
        for c in range(r):
            M[r, c] = M[c, r]


@njit(cache=True, fastmath=False, inline='always')
def _bias_from_geometry(model, qdot, E, trig, a, L, u, Iw, h):
    """h(q, q') = C(q, q') q' in Kane's form   (model.leg_rates and model.bias_forces).

    For each leg, with q'' = 0: s_i' = p' + omega x a_i, s_i''0 = alpha0 x a_i + omega x (omega x a_i),
    L_i' = u_i . s_i', u_i' = P_i s_i' / L_i, L_i''0 = |P_i s_i'|^2 / L_i + u_i . s_i''0,
    u_i''0 = (s_i''0 - L_i''0 u_i - 2 L_i' u_i') / L_i. The centres of mass accelerate by
    x_d''0 = l_d u_i''0 and x_u''0 = L_i''0 u_i + 2 L_i' u_i' + (L_i - l_u) u_i''0; mapped back
    through their Jacobians (l_d/L) P J_s and (u u^T + (L - l_u)/L P) J_s, with the transverse
    inertias as point masses I_t at u (Jacobian P J_s / L), the top-vertex force is

        f_i = P_i [m_d l_d / L x_d''0 + m_u (L - l_u) / L x_u''0 + (I_td + I_tu) / L u''0]
              + m_u u_i (u_i . x_u''0),

    and h = sum_i J_s,i^T f_i + [0; E^T (I_w alpha0 + omega x I_w omega)], with
    J_s,i^T f = [f; E^T (a_i x f)]. Iw must hold R I_c R^T.
    """
    m_d, l_d = model[M_LOWER], model[L_LOWER]
    m_u, l_u = model[M_UPPER], model[L_UPPER]
    it = model[IT_SUM]
    vx, vy, vz = qdot[0], qdot[1], qdot[2]
    bd, gd, dd = qdot[3], qdot[4], qdot[5]
    # omega = E theta'
    wx = E[0, 0] * bd + E[0, 1] * gd + E[0, 2] * dd
    wy = E[1, 0] * bd + E[1, 1] * gd + E[1, 2] * dd
    wz = E[2, 0] * bd + E[2, 1] * gd + E[2, 2] * dd
    # alpha0 = Edot theta'   (rotation.euler_rate_matrix_dot)
    cb, sb, cg, sg = trig[0], trig[1], trig[2], trig[3]
    ax0 = -sg * gd * bd + (-sb * sg * bd + cb * cg * gd) * dd
    ay0 = -cb * bd * dd
    az0 = -cg * gd * bd + (-sb * cg * bd - cb * sg * gd) * dd
    fx_sum, fy_sum, fz_sum = 0.0, 0.0, 0.0
    tx, ty, tz = 0.0, 0.0, 0.0  # sum_i a_i x f_i
    for i in range(6):
        aix, aiy, aiz = a[i, 0], a[i, 1], a[i, 2]
        ux, uy, uz = u[i, 0], u[i, 1], u[i, 2]
        Li = L[i]
        iL = 1.0 / Li  # one division per leg; the rest are multiplications
        # s_i' = p' + omega x a_i
        cx, cy, cz = _cross(wx, wy, wz, aix, aiy, aiz)
        sdx, sdy, sdz = vx + cx, vy + cy, vz + cz
        # s_i''0 = alpha0 x a_i + omega x (omega x a_i)
        ex, ey, ez = _cross(ax0, ay0, az0, aix, aiy, aiz)
        gx, gy, gz = _cross(wx, wy, wz, cx, cy, cz)
        sddx, sddy, sddz = ex + gx, ey + gy, ez + gz
        # L_i' = u_i . s_i',  u_i' = P_i s_i' / L_i
        Ld = ux * sdx + uy * sdy + uz * sdz
        perpx, perpy, perpz = sdx - ux * Ld, sdy - uy * Ld, sdz - uz * Ld
        udx, udy, udz = perpx * iL, perpy * iL, perpz * iL
        # L_i''0 and u_i''0
        Ldd = (perpx * perpx + perpy * perpy + perpz * perpz) * iL + (ux * sddx + uy * sddy + uz * sddz)
        uddx = (sddx - ux * Ldd - 2.0 * udx * Ld) * iL
        uddy = (sddy - uy * Ldd - 2.0 * udy * Ld) * iL
        uddz = (sddz - uz * Ldd - 2.0 * udz * Ld) * iL
        # velocity-product accelerations of the two centres of mass
        dl = Li - l_u
        xdx, xdy, xdz = l_d * uddx, l_d * uddy, l_d * uddz
        xux = Ldd * ux + 2.0 * Ld * udx + dl * uddx
        xuy = Ldd * uy + 2.0 * Ld * udy + dl * uddy
        xuz = Ldd * uz + 2.0 * Ld * udz + dl * uddz
        # f_i = P_i [ ... ] + m_u u_i (u_i . x_u''0)
        kd, ku, kt = m_d * l_d * iL, m_u * dl * iL, it * iL
        fx = kd * xdx + ku * xux + kt * uddx
        fy = kd * xdy + ku * xuy + kt * uddy
        fz = kd * xdz + ku * xuz + kt * uddz
        uf = ux * fx + uy * fy + uz * fz
        ux_up = m_u * (ux * xux + uy * xuy + uz * xuz)
        fx = fx - ux * uf + ux * ux_up
        fy = fy - uy * uf + uy * ux_up
        fz = fz - uz * uf + uz * ux_up
        # J_s,i^T f_i = [f_i; E^T (a_i x f_i)]
        fx_sum += fx
        fy_sum += fy
        fz_sum += fz
        mx, my, mz = _cross(aix, aiy, aiz, fx, fy, fz)
        tx += mx
        ty += my
        tz += mz
    # platform: I_w alpha0 + omega x I_w omega
    Iwx = Iw[0, 0] * wx + Iw[0, 1] * wy + Iw[0, 2] * wz
    Iwy = Iw[1, 0] * wx + Iw[1, 1] * wy + Iw[1, 2] * wz
    Iwz = Iw[2, 0] * wx + Iw[2, 1] * wy + Iw[2, 2] * wz
    gx, gy, gz = _cross(wx, wy, wz, Iwx, Iwy, Iwz)
    tx += Iw[0, 0] * ax0 + Iw[0, 1] * ay0 + Iw[0, 2] * az0 + gx
    ty += Iw[1, 0] * ax0 + Iw[1, 1] * ay0 + Iw[1, 2] * az0 + gy
    tz += Iw[2, 0] * ax0 + Iw[2, 1] * ay0 + Iw[2, 2] * az0 + gz
    h[0], h[1], h[2] = fx_sum, fy_sum, fz_sum
    h[3] = E[0, 0] * tx + E[1, 0] * ty + E[2, 0] * tz
    h[4] = E[0, 1] * tx + E[1, 1] * ty + E[2, 1] * tz
    h[5] = E[0, 2] * tx + E[1, 2] * ty + E[2, 2] * tz


@njit(cache=True, fastmath=False, inline='always')
def _regressor_from_geometry(model, E, a, L, u, Y):
    """Y(q), G = Y phi with phi = [m_top, m_lower, m_upper]   (model.gravity_regressor).

    Column 1: g at the platform's z. Columns 2 and 3: the gradients of g l_d u_z,i and
    g (L_i - l_u) u_z,i, i.e. top-vertex forces g l_d P_i e_z / L_i and g (e_z - l_u P_i e_z / L_i),
    projected by sum_i J_s,i^T.
    """
    g, l_d, l_u = model[GRAVITY], model[L_LOWER], model[L_UPPER]
    f1x, f1y, f1z, t1x, t1y, t1z = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    f2x, f2y, f2z, t2x, t2y, t2z = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    for i in range(6):
        ux, uy, uz = u[i, 0], u[i, 1], u[i, 2]
        aix, aiy, aiz = a[i, 0], a[i, 1], a[i, 2]
        # P_i e_z = e_z - u_i u_z,i
        pex, pey, pez = -ux * uz, -uy * uz, 1.0 - uz * uz
        iL = 1.0 / L[i]
        c1 = g * l_d * iL
        c2 = g * l_u * iL
        # lower bodies: g l_d P e_z / L;  upper bodies: g (e_z - l_u P e_z / L)
        ax, ay, az = c1 * pex, c1 * pey, c1 * pez
        bx, by, bz = -c2 * pex, -c2 * pey, g - c2 * pez
        f1x += ax
        f1y += ay
        f1z += az
        f2x += bx
        f2y += by
        f2z += bz
        mx, my, mz = _cross(aix, aiy, aiz, ax, ay, az)
        t1x += mx
        t1y += my
        t1z += mz
        mx, my, mz = _cross(aix, aiy, aiz, bx, by, bz)
        t2x += mx
        t2y += my
        t2z += mz
    for r in range(6):
        Y[r, 0] = 0.0
    Y[2, 0] = g
    Y[0, 1], Y[1, 1], Y[2, 1] = f1x, f1y, f1z
    Y[0, 2], Y[1, 2], Y[2, 2] = f2x, f2y, f2z
    for k in range(3):
        Y[3 + k, 1] = E[0, k] * t1x + E[1, k] * t1y + E[2, k] * t1z
        Y[3 + k, 2] = E[0, k] * t2x + E[1, k] * t2y + E[2, k] * t2z


@njit(cache=True, fastmath=False, inline='always')
def _gravity_from_regressor(model, Y, G):
    """G = Y phi   (model.gravity)."""
    m0, m1, m2 = model[M_TOP], model[M_LOWER], model[M_UPPER]
    for r in range(6):
        G[r] = Y[r, 0] * m0 + Y[r, 1] * m1 + Y[r, 2] * m2


@njit(cache=True, fastmath=False, inline='always')
def _cholesky_solve_6(M, b, C, x):
    """Solve M x = b for the 6x6 SPD mass matrix by Cholesky, M = C C^T (C lower, scratch; its
    diagonal holds 1 / C_jj).

    Why not np.linalg.solve: inside numba it copies M into a new Fortran-ordered array, allocates
    the pivot and result arrays and calls LAPACK dgesv through a wrapper; at 6x6 that fixed
    overhead is several times the ~130 flops of the factorisation and solves themselves, and it
    alone kept forward dynamics above 3 us per state (benchmarks/bench_model.py times both).
    M is symmetric positive definite wherever E is regular, so Cholesky needs no pivoting and is
    backward stable.

    Returns False (x = NaN) when a pivot is not positive, i.e. M is not numerically positive
    definite (cos(beta) = 0, where E is singular, or non-finite input).
    """
    # The diagonal of C is stored inverted (it is only ever divided by), so that the factorisation
    # and the two triangular solves take six divisions in all.
    for j in range(6):
        d = M[j, j]
        for k in range(j):
            d -= C[j, k] * C[j, k]
        if not d > 0.0:
            for r in range(6):
                x[r] = np.nan
            return False
        inv = 1.0 / sqrt(d)
        C[j, j] = inv
        for i in range(j + 1, 6):
            acc = M[i, j]
            for k in range(j):
                acc -= C[i, k] * C[j, k]
            C[i, j] = acc * inv
    # C y = b
    for i in range(6):
        acc = b[i]
        for k in range(i):
            acc -= C[i, k] * x[k]
        x[i] = acc * C[i, i]
    # C^T x = y
    for i in range(5, -1, -1):
        acc = x[i]
        for k in range(i + 1, 6):
            acc -= C[k, i] * x[k]
        x[i] = acc * C[i, i]
    return True


@njit(cache=True, fastmath=False, inline='always')
def _rhs(J, tau, h, G, rhs):
    """``J^T tau - h - G``   (solve.forward_dynamics, erratum 1: J^T)."""
    for c in range(6):
        acc = 0.0
        for r in range(6):
            acc += J[r, c] * tau[r]
        rhs[c] = acc - h[c] - G[c]


@njit(cache=True, fastmath=False, inline='always')
def _terms(model, q, qdot, ws, J, M, h, G, Y):
    """Everything at one state, sharing the geometry; outputs J, M, h, G, Y, scratch ws."""
    R, E, Iw, S, a, u, L, trig, c1 = ws[0], ws[1], ws[2], ws[3], ws[4], ws[5], ws[6], ws[7], ws[8]
    _pose_geometry(model, q, R, E, trig, a, L, u, J)
    _world_inertia(model, R, Iw)
    _mass_from_geometry(model, E, a, L, J, Iw, S, c1, M)
    _bias_from_geometry(model, qdot, E, trig, a, L, u, Iw, h)
    _regressor_from_geometry(model, E, a, L, u, Y)
    _gravity_from_regressor(model, Y, G)


@njit(cache=True, fastmath=False, inline='always')
def _forward_dynamics(model, q, qdot, tau, ws, qddot):
    """q'' at one state into qddot with scratch ws; False if M is not positive definite."""
    h, G, rhs, J, M, C, Y = ws[9], ws[10], ws[11], ws[12], ws[13], ws[14], ws[15]
    _terms(model, q, qdot, ws, J, M, h, G, Y)
    # M q'' = J^T tau - h - G
    _rhs(J, tau, h, G, rhs)
    return _cholesky_solve_6(M, rhs, C, qddot)


@njit(cache=True, fastmath=False)
def pose_geometry(model, q, R, E, trig, a, L, u, J):
    """:func:`_pose_geometry` as a function of its own, not inlined. The control law, the loop's
    forward kinematics and the sensor call the pose geometry in six places; inlining it into
    each multiplied the compile time (about 2.5 s per copy) for no gain at run time there."""
    _pose_geometry(model, q, R, E, trig, a, L, u, J)


def _outlined(block):
    """``block`` compiled as a function of its own (numba's default, ``inline='never'``), for the
    public kernels below.

    The closed loop's RK4 step inlines the model at numba-IR level, where it pays at run time. The
    public kernels call these twins instead: each building block is then compiled once, not once per
    kernel that uses it (numba's IR inlining deep-copies the callee's IR at every nesting level:
    that took most of the cold compile of stewart.fast), and LLVM still inlines the small ones.
    The twins run the same operations in the same order, so the results are bit for bit the same.
    (The pose geometry's twin is :func:`pose_geometry`.)

    Parameters
    ----------
    block : numba dispatcher
        A building block above, declared with ``inline='always'``.

    Returns
    -------
    numba dispatcher
        The same Python function, compiled on its own. It shares numba's cache file with ``block``,
        which is never compiled on its own (it is only ever inlined), so the two never meet there.
    """
    return njit(cache=True, fastmath=False)(block.py_func)


_world_inertia_outlined = _outlined(_world_inertia)
_mass_from_geometry_outlined = _outlined(_mass_from_geometry)
_bias_from_geometry_outlined = _outlined(_bias_from_geometry)
_regressor_from_geometry_outlined = _outlined(_regressor_from_geometry)
_gravity_from_regressor_outlined = _outlined(_gravity_from_regressor)
_terms_outlined = _outlined(_terms)
_forward_dynamics_outlined = _outlined(_forward_dynamics)


# =============================================================================================
# Single-state kernels: q, qdot, tau are (6,) float64; outputs are preallocated.
# =============================================================================================

@njit(cache=True, fastmath=False)
def jacobian_into(model, q, J):
    """J(q) = dL/dq into J (6, 6) [m/m, m/rad]."""
    ws = _workspace()
    pose_geometry(model, q, ws[0], ws[1], ws[7], ws[4], ws[6], ws[5], J)


@njit(cache=True, fastmath=False)
def mass_matrix_into(model, q, M):
    """M(q) into M (6, 6) [kg, kg m, kg m^2]."""
    ws = _workspace()
    R, E, Iw, S, a, u, L, trig, c1, J = ws[0], ws[1], ws[2], ws[3], ws[4], ws[5], ws[6], ws[7], ws[8], ws[12]
    pose_geometry(model, q, R, E, trig, a, L, u, J)
    _world_inertia_outlined(model, R, Iw)
    _mass_from_geometry_outlined(model, E, a, L, J, Iw, S, c1, M)


@njit(cache=True, fastmath=False)
def bias_forces_into(model, q, qdot, h):
    """h(q, q') = C(q, q') q' into h (6,) [N, N m]."""
    ws = _workspace()
    R, E, Iw, a, u, L, trig, J = ws[0], ws[1], ws[2], ws[4], ws[5], ws[6], ws[7], ws[12]
    pose_geometry(model, q, R, E, trig, a, L, u, J)
    _world_inertia_outlined(model, R, Iw)
    _bias_from_geometry_outlined(model, qdot, E, trig, a, L, u, Iw, h)


@njit(cache=True, fastmath=False)
def gravity_regressor_into(model, q, Y):
    """Y(q) into Y (6, 3) [N/kg]."""
    ws = _workspace()
    R, E, a, u, L, trig, J = ws[0], ws[1], ws[4], ws[5], ws[6], ws[7], ws[12]
    pose_geometry(model, q, R, E, trig, a, L, u, J)
    _regressor_from_geometry_outlined(model, E, a, L, u, Y)


@njit(cache=True, fastmath=False)
def gravity_into(model, q, G):
    """G(q) = Y(q) phi into G (6,) [N, N m]."""
    ws = _workspace()
    R, E, a, u, L, trig, J, Y = ws[0], ws[1], ws[4], ws[5], ws[6], ws[7], ws[12], ws[15]
    pose_geometry(model, q, R, E, trig, a, L, u, J)
    _regressor_from_geometry_outlined(model, E, a, L, u, Y)
    _gravity_from_regressor_outlined(model, Y, G)


@njit(cache=True, fastmath=False)
def terms_into(model, q, qdot, J, M, h, G, Y):
    """J (6, 6), M (6, 6), h (6,), G (6,) and Y (6, 3) at one state, in one pass sharing the
    geometry."""
    _terms_outlined(model, q, qdot, _workspace(), J, M, h, G, Y)


@njit(cache=True, fastmath=False)
def forward_dynamics_into(model, q, qdot, tau, qddot):
    """q'' from ``M q'' = J^T tau - h - G`` into qddot (6,) [m/s^2, rad/s^2].

    Returns True on success, False (qddot = NaN) when M is not numerically positive definite.
    """
    return _forward_dynamics_outlined(model, q, qdot, tau, _workspace(), qddot)


@njit(cache=True, fastmath=False)
def _forward_dynamics_lapack_into(model, q, qdot, tau, qddot):
    """:func:`forward_dynamics_into` solving with np.linalg.solve (LAPACK dgesv) instead of the
    Cholesky. Not used by the package: kept so that benchmarks/bench_model.py can show the cost
    that motivated :func:`_cholesky_solve_6`."""
    ws = _workspace()
    h, G, rhs, J, M, Y = ws[9], ws[10], ws[11], ws[12], ws[13], ws[15]
    _terms_outlined(model, q, qdot, ws, J, M, h, G, Y)
    _rhs(J, tau, h, G, rhs)
    qddot[:] = np.linalg.solve(M, rhs)
    return True


# =============================================================================================
# Batched kernels: Q, Qdot, Tau are (N, 6); outputs have a leading N axis. Scratch is
# allocated once per call; the states are independent and evaluated in order.
# =============================================================================================

@njit(cache=True, fastmath=False)
def jacobian_batch_into(model, Q, J):
    """J(q_n) into J (N, 6, 6)."""
    ws = _workspace()
    for n in range(Q.shape[0]):
        pose_geometry(model, Q[n], ws[0], ws[1], ws[7], ws[4], ws[6], ws[5], J[n])


@njit(cache=True, fastmath=False)
def mass_matrix_batch_into(model, Q, M):
    """M(q_n) into M (N, 6, 6)."""
    ws = _workspace()
    R, E, Iw, S, a, u, L, trig, c1, J = ws[0], ws[1], ws[2], ws[3], ws[4], ws[5], ws[6], ws[7], ws[8], ws[12]
    for n in range(Q.shape[0]):
        pose_geometry(model, Q[n], R, E, trig, a, L, u, J)
        _world_inertia_outlined(model, R, Iw)
        _mass_from_geometry_outlined(model, E, a, L, J, Iw, S, c1, M[n])


@njit(cache=True, fastmath=False)
def bias_forces_batch_into(model, Q, Qdot, h):
    """h(q_n, q'_n) into h (N, 6)."""
    ws = _workspace()
    R, E, Iw, a, u, L, trig, J = ws[0], ws[1], ws[2], ws[4], ws[5], ws[6], ws[7], ws[12]
    for n in range(Q.shape[0]):
        pose_geometry(model, Q[n], R, E, trig, a, L, u, J)
        _world_inertia_outlined(model, R, Iw)
        _bias_from_geometry_outlined(model, Qdot[n], E, trig, a, L, u, Iw, h[n])


@njit(cache=True, fastmath=False)
def gravity_regressor_batch_into(model, Q, Y):
    """Y(q_n) into Y (N, 6, 3)."""
    ws = _workspace()
    R, E, a, u, L, trig, J = ws[0], ws[1], ws[4], ws[5], ws[6], ws[7], ws[12]
    for n in range(Q.shape[0]):
        pose_geometry(model, Q[n], R, E, trig, a, L, u, J)
        _regressor_from_geometry_outlined(model, E, a, L, u, Y[n])


@njit(cache=True, fastmath=False)
def gravity_batch_into(model, Q, G):
    """G(q_n) into G (N, 6)."""
    ws = _workspace()
    R, E, a, u, L, trig, J, Y = ws[0], ws[1], ws[4], ws[5], ws[6], ws[7], ws[12], ws[15]
    for n in range(Q.shape[0]):
        pose_geometry(model, Q[n], R, E, trig, a, L, u, J)
        _regressor_from_geometry_outlined(model, E, a, L, u, Y)
        _gravity_from_regressor_outlined(model, Y, G[n])


@njit(cache=True, fastmath=False)
def terms_batch_into(model, Q, Qdot, J, M, h, G, Y):
    """J, M, h, G, Y at every state, into (N, 6, 6), (N, 6, 6), (N, 6), (N, 6), (N, 6, 3)."""
    ws = _workspace()
    for n in range(Q.shape[0]):
        _terms_outlined(model, Q[n], Qdot[n], ws, J[n], M[n], h[n], G[n], Y[n])


@njit(cache=True, fastmath=False)
def forward_dynamics_batch_into(model, Q, Qdot, Tau, Qddot):
    """q''_n into Qddot (N, 6). Returns the index of the first state whose M is not numerically
    positive definite (its row is NaN; the other rows are still computed), or -1."""
    ws = _workspace()
    first_bad = -1
    for n in range(Q.shape[0]):
        if not _forward_dynamics_outlined(model, Q[n], Qdot[n], Tau[n], ws, Qddot[n]) and first_bad < 0:
            first_bad = n
    return first_bad
