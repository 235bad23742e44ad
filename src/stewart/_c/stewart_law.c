/*
 * stewart's control laws in C99: the one implementation of the compiled laws. The simulator calls
 * stewart_law_step at every sample of its compiled loop, and `stewart export` ships this very file
 * with a controller; the NumPy laws (stewart.control) are its oracle in the tests.
 *
 * Notation as in stewart.kinematics and stewart.control: q = [X, Y, Z, beta, gamma, delta],
 * R = Ry(gamma) Rx(beta) Rz(delta), omega = E theta', a_i = R r_i, s_i = p + a_i - b_i, L_i = |s_i|,
 * u_i = s_i / L_i, row i of J = [u_i^T, (a_i x u_i)^T E]. Equation numbers are the paper's.
 *
 * The arithmetic is written in the order of the compiled (numba) plant kernels of the same names, and
 * compiled without contraction into fused multiply-adds (-ffp-contract=off), so that a platform's
 * kinematics here and in the plant agree to the last bit on the same machine.
 *
 * The layouts (the packed model, the laws' parameters, the reference rows) are in stewart_layout.h,
 * which is written from the Python definitions (stewart._jit.control_law and .packed_model).
 * Needs nothing but libm.
 */

#include <math.h>

#include "stewart_layout.h"
#include "stewart_law.h"

void stewart_rotation(const double *theta, double R[3][3], double E[3][3])
{
    const double cb = cos(theta[0]), sb = sin(theta[0]);
    const double cg = cos(theta[1]), sg = sin(theta[1]);
    const double cd = cos(theta[2]), sd = sin(theta[2]);
    /* R = Ry(gamma) Rx(beta) Rz(delta), (A7)-(A15), multiplied out */
    R[0][0] = cg * cd + sg * sb * sd;
    R[0][1] = sg * sb * cd - cg * sd;
    R[0][2] = sg * cb;
    R[1][0] = cb * sd;
    R[1][1] = cb * cd;
    R[1][2] = -sb;
    R[2][0] = cg * sb * sd - sg * cd;
    R[2][1] = sg * sd + cg * sb * cd;
    R[2][2] = cg * cb;
    /* E: columns Ry e_x, e_y, Ry Rx e_z */
    E[0][0] = cg;  E[0][1] = 0.0; E[0][2] = sg * cb;
    E[1][0] = 0.0; E[1][1] = 1.0; E[1][2] = -sb;
    E[2][0] = -sg; E[2][1] = 0.0; E[2][2] = cg * cb;
}

/* E' theta' from the cosines and sines of beta and gamma and theta' = (beta', gamma', delta') */
static void rate_dot(double cb, double sb, double cg, double sg, double bd, double gd, double dd, double out[3])
{
    out[0] = -sg * gd * bd + (-sb * sg * bd + cb * cg * gd) * dd;
    out[1] = -cb * bd * dd;
    out[2] = -cg * gd * bd + (-sb * cg * bd - cb * sg * gd) * dd;
}

void stewart_euler_rate_dot(const double *theta, const double *theta_dot, double out[3])
{
    rate_dot(cos(theta[0]), sin(theta[0]), cos(theta[1]), sin(theta[1]), theta_dot[0], theta_dot[1], theta_dot[2], out);
}

/* The pose's geometry: R, E (3x3), a, u (6x3), L (6), J (6x6), row-major (stewart.kinematics.legs). */
static void pose_geometry(const double *model, const double *q, double R[3][3], double E[3][3], double a[6][3],
                          double L[6], double u[6][3], double J[6][6])
{
    stewart_rotation(q + 3, R, E);
    const double px = q[0], py = q[1], pz = q[2] + model[STEWART_HOME_HEIGHT];
    for (int i = 0; i < 6; i++) {
        const double rx = model[STEWART_TOP + 3 * i], ry = model[STEWART_TOP + 3 * i + 1];
        const double rz = model[STEWART_TOP + 3 * i + 2];
        const double aix = R[0][0] * rx + R[0][1] * ry + R[0][2] * rz;
        const double aiy = R[1][0] * rx + R[1][1] * ry + R[1][2] * rz;
        const double aiz = R[2][0] * rx + R[2][1] * ry + R[2][2] * rz;
        a[i][0] = aix; a[i][1] = aiy; a[i][2] = aiz;
        const double sx = (px + aix) - model[STEWART_BASE + 3 * i];
        const double sy = (py + aiy) - model[STEWART_BASE + 3 * i + 1];
        const double sz = (pz + aiz) - model[STEWART_BASE + 3 * i + 2];
        const double Li = sqrt(sx * sx + sy * sy + sz * sz);
        const double ux = sx / Li, uy = sy / Li, uz = sz / Li;
        L[i] = Li;
        u[i][0] = ux; u[i][1] = uy; u[i][2] = uz;
        /* row i of J = dL/dq: [u_i^T, (a_i x u_i)^T E], (A25) with erratum 2 */
        const double cx = aiy * uz - aiz * uy, cy = aiz * ux - aix * uz, cz = aix * uy - aiy * ux;
        J[i][0] = ux; J[i][1] = uy; J[i][2] = uz;
        J[i][3] = cx * E[0][0] + cy * E[1][0] + cz * E[2][0];
        J[i][4] = cx * E[0][1] + cy * E[1][1] + cz * E[2][1];
        J[i][5] = cx * E[0][2] + cy * E[1][2] + cz * E[2][2];
    }
}

/* Y(q), the gravity regressor: G = Y phi with phi = [m_top, m_lower, m_upper] (stewart.dynamics). */
static void gravity_regressor(const double *model, const double R[3][3], const double E[3][3], const double a[6][3],
                              const double L[6], const double u[6][3], double Y[6][3])
{
    const double g = model[STEWART_GRAVITY], l_d = model[STEWART_L_LOWER], l_u = model[STEWART_L_UPPER];
    double cw[3]; /* c_w = R c, the moving body's centre of mass off the frame's origin, world frame */
    for (int r = 0; r < 3; r++)
        cw[r] = R[r][0] * model[STEWART_COM] + R[r][1] * model[STEWART_COM + 1] + R[r][2] * model[STEWART_COM + 2];
    double f1x = 0.0, f1y = 0.0, f1z = 0.0, t1x = 0.0, t1y = 0.0, t1z = 0.0;
    double f2x = 0.0, f2y = 0.0, f2z = 0.0, t2x = 0.0, t2y = 0.0, t2z = 0.0;
    for (int i = 0; i < 6; i++) {
        const double ux = u[i][0], uy = u[i][1], uz = u[i][2];
        const double aix = a[i][0], aiy = a[i][1], aiz = a[i][2];
        /* P_i e_z = e_z - u_i u_z,i */
        const double pex = -ux * uz, pey = -uy * uz, pez = 1.0 - uz * uz;
        const double iL = 1.0 / L[i];
        const double c1 = g * l_d * iL, c2 = g * l_u * iL;
        /* lower bodies: g l_d P e_z / L; upper bodies: g (e_z - l_u P e_z / L) */
        const double ax = c1 * pex, ay = c1 * pey, az = c1 * pez;
        const double bx = -c2 * pex, by = -c2 * pey, bz = g - c2 * pez;
        f1x += ax; f1y += ay; f1z += az;
        f2x += bx; f2y += by; f2z += bz;
        t1x += aiy * az - aiz * ay; t1y += aiz * ax - aix * az; t1z += aix * ay - aiy * ax;
        t2x += aiy * bz - aiz * by; t2y += aiz * bx - aix * bz; t2z += aix * by - aiy * bx;
    }
    for (int r = 0; r < 6; r++)
        Y[r][0] = 0.0;
    Y[2][0] = g;
    for (int k = 0; k < 3; k++) /* c_w x g e_z = g (c_wy, -c_wx, 0), through E^T */
        Y[3 + k][0] = g * (E[0][k] * cw[1] - E[1][k] * cw[0]);
    Y[0][1] = f1x; Y[1][1] = f1y; Y[2][1] = f1z;
    Y[0][2] = f2x; Y[1][2] = f2y; Y[2][2] = f2z;
    for (int k = 0; k < 3; k++) {
        Y[3 + k][1] = E[0][k] * t1x + E[1][k] * t1y + E[2][k] * t1z;
        Y[3 + k][2] = E[0][k] * t2x + E[1][k] * t2y + E[2][k] * t2z;
    }
}

int stewart_inverse6(const double J[6][6], double out[6][6])
{
    double A[6][12];
    double scale = 0.0;
    for (int i = 0; i < 6; i++)
        for (int j = 0; j < 6; j++) {
            const double v = J[i][j];
            if (!isfinite(v))
                return 0;
            A[i][j] = v;
            A[i][6 + j] = i == j ? 1.0 : 0.0;
            scale = fmax(scale, fabs(v));
        }
    if (scale == 0.0)
        return 0;
    for (int c = 0; c < 6; c++) { /* Gauss-Jordan with partial pivoting */
        int p = c;
        for (int r = c + 1; r < 6; r++)
            if (fabs(A[r][c]) > fabs(A[p][c]))
                p = r;
        if (fabs(A[p][c]) <= 1e-15 * scale)
            return 0;
        if (p != c)
            for (int j = 0; j < 12; j++) {
                const double t = A[c][j];
                A[c][j] = A[p][j];
                A[p][j] = t;
            }
        const double inv_pivot = 1.0 / A[c][c];
        for (int j = 0; j < 12; j++)
            A[c][j] *= inv_pivot;
        for (int r = 0; r < 6; r++)
            if (r != c) {
                const double f = A[r][c];
                if (f != 0.0)
                    for (int j = 0; j < 12; j++)
                        A[r][j] -= f * A[c][j];
            }
    }
    for (int i = 0; i < 6; i++)
        for (int j = 0; j < 6; j++)
            out[i][j] = A[i][6 + j];
    return 1;
}

/* cond_F(J) = ||J||_F ||J^-1||_F, inf if not finite */
static double cond_frobenius(const double J[6][6], const double Jinv[6][6])
{
    double nJ = 0.0, nI = 0.0;
    for (int i = 0; i < 6; i++)
        for (int j = 0; j < 6; j++) {
            nJ += J[i][j] * J[i][j];
            nI += Jinv[i][j] * Jinv[i][j];
        }
    const double c = sqrt(nJ * nI);
    return isfinite(c) ? c : INFINITY;
}

static double sign(double x)
{
    return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : x); /* numpy's sign: 0 and NaN stay themselves */
}

static double clamp(double x, double lo, double hi)
{
    const double m = lo > x ? lo : x; /* min(max(x, lo), hi) as Python orders it: NaN stays NaN */
    return hi < m ? hi : m;
}

double stewart_law_step(int kind, const double *params, double *state, const double *model, const double *q,
                        const double *qdot, const double *ref, double control_period, double *tau)
{
    double R[3][3], E[3][3], a[6][3], L[6], u[6][3], J[6][6], Jinv[6][6], Y[6][3], w[6];
    const double *qd = ref + 6 * STEWART_REF_QD, *qd_dot = ref + 6 * STEWART_REF_QD_DOT;
    const double *ff = ref + 6 * STEWART_REF_FF;
    pose_geometry(model, q, R, E, a, L, u, J);
    const int invertible = stewart_inverse6(J, Jinv);
    if (kind == STEWART_KIND_PID) {
        /* PID on leg lengths: e_L = L_d(t) - L(q), e_L' = L_d'(t) - J(q) q' */
        const double *Ld = ref + 6 * STEWART_REF_LD, *Ld_dot = ref + 6 * STEWART_REF_LD_DOT;
        const double Kp = params[STEWART_P_KP], Ki = params[STEWART_P_KI], Kd = params[STEWART_P_KD];
        for (int i = 0; i < 6; i++) {
            const double e = Ld[i] - L[i];
            double Ldot = 0.0;
            for (int j = 0; j < 6; j++)
                Ldot += J[i][j] * qdot[j];
            tau[i] = Kp * e + Ki * state[3 + i] + Kd * (Ld_dot[i] - Ldot);
            state[3 + i] += control_period * e;
        }
        return invertible ? cond_frobenius(J, Jinv) : INFINITY;
    }
    if (!invertible) {
        for (int i = 0; i < 6; i++)
            tau[i] = NAN;
        return INFINITY;
    }
    const double cond = cond_frobenius(J, Jinv);
    gravity_regressor(model, R, E, a, L, u, Y);
    if (kind == STEWART_KIND_LINEAR_PD) {
        /* PD with exact gravity: w = G(q) + ff - KP e - KD e' */
        const double m0 = model[STEWART_M_TOP], m1 = model[STEWART_M_LOWER], m2 = model[STEWART_M_UPPER];
        for (int j = 0; j < 6; j++) {
            const double G = Y[j][0] * m0 + Y[j][1] * m1 + Y[j][2] * m2;
            w[j] = (G + ff[j] - params[STEWART_D_KP + j] * (q[j] - qd[j]) - params[STEWART_D_KD + j] * (qdot[j] - qd_dot[j]));
        }
    } else {
        const double alpha = params[STEWART_B_ALPHA], eps = params[STEWART_B_EPSILON];
        for (int j = 0; j < 6; j++) {
            const double dq = q[j] - qd[j]; /* (16), with q_d(t_k) */
            const double yphi = Y[j][0] * state[0] + Y[j][1] * state[1] + Y[j][2] * state[2];
            const double sig = pow(fabs(dq), alpha) * sign(dq); /* (7) */
            /* (17): Y phi_hat + ff - LP1 Tanh(KP1 e) - LP2 Tanh(KP2 sig(e)^alpha) - LD Tanh(KD e') */
            w[j] = (yphi + ff[j] - params[STEWART_B_LP1 + j] * tanh(params[STEWART_B_KP1 + j] * dq)
                    - params[STEWART_B_LP2 + j] * tanh(params[STEWART_B_KP2 + j] * sig)
                    - params[STEWART_B_LD + j] * tanh(params[STEWART_B_KD + j] * (qdot[j] - qd_dot[j])));
        }
        if (params[STEWART_B_ADAPTIVE] > 0.5)
            /* (19)-(21): phi_hat += T_c Omega, Omega = -Gamma Y^T (e' + eps Tanh(KP1 e)), then the projection */
            for (int c = 0; c < 3; c++) {
                double acc = 0.0;
                for (int j = 0; j < 6; j++)
                    acc += Y[j][c] * (qdot[j] - qd_dot[j] + eps * tanh(params[STEWART_B_KP1 + j] * (q[j] - qd[j])));
                const double x = state[c] - control_period * params[STEWART_B_GAMMA + c] * acc;
                state[c] = clamp(x, params[STEWART_B_PHI_MIN + c], params[STEWART_B_PHI_MAX + c]);
            }
    }
    /* tau = J^-T w (erratum 1) */
    for (int i = 0; i < 6; i++) {
        double acc = 0.0;
        for (int j = 0; j < 6; j++)
            acc += Jinv[j][i] * w[j];
        tau[i] = acc;
    }
    return cond;
}

/* max_i |L_i - lengths_i|, in the order Python's max takes it (a NaN difference is passed over) */
static double residual(const double L[6], const double *lengths)
{
    double res = 0.0;
    for (int i = 0; i < 6; i++) {
        const double d = fabs(L[i] - lengths[i]);
        res = d > res ? d : res;
    }
    return res;
}

int stewart_forward_kinematics(const double *model, const double *lengths, double *q)
{
    double R[3][3], E[3][3], a[6][3], L[6], u[6][3], J[6][6], Jinv[6][6], trial[6], step[6];
    pose_geometry(model, q, R, E, a, L, u, J);
    double res = residual(L, lengths), next = res;
    for (int it = 0; it < STEWART_FK_MAX_ITER; it++) {
        if (res <= STEWART_FK_TOL)
            return 1;
        if (!stewart_inverse6(J, Jinv))
            return 0;
        for (int i = 0; i < 6; i++) { /* the Newton step J^-1 (L(q) - lengths) */
            double acc = 0.0;
            for (int j = 0; j < 6; j++)
                acc += Jinv[i][j] * (L[j] - lengths[j]);
            step[i] = acc;
        }
        double alpha = 1.0;
        for (;;) { /* halved until the residual decreases: the damping */
            for (int i = 0; i < 6; i++)
                trial[i] = q[i] - alpha * step[i];
            pose_geometry(model, trial, R, E, a, L, u, J);
            next = residual(L, lengths);
            if (next < res || alpha < 1e-4)
                break;
            alpha *= 0.5;
        }
        if (!(next < res))
            return 0;
        for (int i = 0; i < 6; i++)
            q[i] = trial[i];
        res = next;
    }
    return res <= STEWART_FK_TOL;
}

int stewart_legs_to_pose(const double *model, const double *lengths, const double *rates, double *guess, double *q,
                         double *qdot)
{
    double R[3][3], E[3][3], a[6][3], L[6], u[6][3], J[6][6], Jinv[6][6];
    for (int i = 0; i < 6; i++)
        q[i] = guess[i];
    if (!stewart_forward_kinematics(model, lengths, q))
        return 0;
    for (int i = 0; i < 6; i++)
        guess[i] = q[i];
    pose_geometry(model, q, R, E, a, L, u, J);
    if (!stewart_inverse6(J, Jinv))
        return 0;
    for (int i = 0; i < 6; i++) { /* q' = J^-1 L' */
        double acc = 0.0;
        for (int j = 0; j < 6; j++)
            acc += Jinv[i][j] * rates[j];
        qdot[i] = acc;
    }
    return 1;
}

/* I_w = R I_c R^T, the moving body's inertia in the world frame */
static void world_inertia(const double *model, const double R[3][3], double Iw[3][3])
{
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
            double acc = 0.0;
            for (int k = 0; k < 3; k++)
                acc += R[r][k] * (model[STEWART_I_TOP + 3 * k] * R[c][0] + model[STEWART_I_TOP + 3 * k + 1] * R[c][1]
                                  + model[STEWART_I_TOP + 3 * k + 2] * R[c][2]);
            Iw[r][c] = acc;
        }
}

static void com_world(const double *model, const double R[3][3], double cw[3])
{
    for (int r = 0; r < 3; r++)
        cw[r] = R[r][0] * model[STEWART_COM] + R[r][1] * model[STEWART_COM + 1] + R[r][2] * model[STEWART_COM + 2];
}

/* a point mass m at (x, y, z) added to the first moment w and the inertia S (upper triangle) about the origin */
static void add_point_mass(double m, double x, double y, double z, double w[3], double S[3][3])
{
    w[0] += m * x;
    w[1] += m * y;
    w[2] += m * z;
    S[0][0] += m * (y * y + z * z);
    S[1][1] += m * (x * x + z * z);
    S[2][2] += m * (x * x + y * y);
    S[0][1] -= m * x * y;
    S[0][2] -= m * x * z;
    S[1][2] -= m * y * z;
}

/* M(q) from the pose geometry (stewart.dynamics.mass_matrix; the plant kernel's order of operations) */
static void mass_matrix(const double *model, const double E[3][3], const double a[6][3], const double L[6],
                        const double J[6][6], const double Iw[3][3], const double cw[3], double M[6][6])
{
    const double m_u = model[STEWART_M_UPPER], l_u = model[STEWART_L_UPPER], k0 = model[STEWART_K_LEG];
    double S[3][3] = {{0.0, 0.0, 0.0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 0.0}}, c1[6], w[3] = {0.0, 0.0, 0.0};
    double c2_sum = 0.0;
    for (int i = 0; i < 6; i++) {
        const double Li = L[i], d = Li - l_u;
        const double c2 = (k0 + m_u * d * d) / (Li * Li); /* k_i / L_i^2 */
        c1[i] = m_u - c2;
        c2_sum += c2;
        add_point_mass(c2, a[i][0], a[i][1], a[i][2], w, S); /* the leg's point mass c2_i at a_i */
    }
    if (cw[0] != 0.0 || cw[1] != 0.0 || cw[2] != 0.0) /* the body's own centre of mass off the origin */
        add_point_mass(model[STEWART_M_TOP], cw[0], cw[1], cw[2], w, S);
    S[1][0] = S[0][1];
    S[2][0] = S[0][2];
    S[2][1] = S[1][2];
    for (int r = 0; r < 6; r++) /* J^T diag(c1) J, upper triangle */
        for (int c = r; c < 6; c++) {
            double acc = 0.0;
            for (int i = 0; i < 6; i++)
                acc += c1[i] * J[i][r] * J[i][c];
            M[r][c] = acc;
        }
    const double mt = model[STEWART_M_TOP] + c2_sum;
    for (int r = 0; r < 3; r++)
        M[r][r] += mt;
    for (int k = 0; k < 3; k++) { /* -[w]x E: column k is E[:, k] x w */
        const double ex = E[0][k], ey = E[1][k], ez = E[2][k];
        M[0][3 + k] += ey * w[2] - ez * w[1];
        M[1][3 + k] += ez * w[0] - ex * w[2];
        M[2][3 + k] += ex * w[1] - ey * w[0];
    }
    for (int r = 0; r < 3; r++) /* E^T (R I_c R^T + S) E */
        for (int c = r; c < 3; c++) {
            double acc = 0.0;
            for (int k = 0; k < 3; k++)
                acc += E[k][r] * ((Iw[k][0] + S[k][0]) * E[0][c] + (Iw[k][1] + S[k][1]) * E[1][c]
                                  + (Iw[k][2] + S[k][2]) * E[2][c]);
            M[3 + r][3 + c] += acc;
        }
    for (int r = 0; r < 6; r++)
        for (int c = 0; c < r; c++)
            M[r][c] = M[c][r];
}

/* a x b into o */
static void cross(double ax, double ay, double az, double bx, double by, double bz, double o[3])
{
    o[0] = ay * bz - az * by;
    o[1] = az * bx - ax * bz;
    o[2] = ax * by - ay * bx;
}

/* h(q, q') = C(q, q') q' in Kane's form (stewart.dynamics.bias_forces; the plant kernel's order of operations) */
static void bias_forces(const double *model, const double *qdot, const double E[3][3], const double trig[4],
                        const double a[6][3], const double L[6], const double u[6][3], const double Iw[3][3],
                        const double cw[3], double h[6])
{
    const double m_d = model[STEWART_M_LOWER], l_d = model[STEWART_L_LOWER];
    const double m_u = model[STEWART_M_UPPER], l_u = model[STEWART_L_UPPER];
    const double it = model[STEWART_IT_SUM];
    const double vx = qdot[0], vy = qdot[1], vz = qdot[2];
    const double bd = qdot[3], gd = qdot[4], dd = qdot[5];
    const double wx = E[0][0] * bd + E[0][1] * gd + E[0][2] * dd; /* omega = E theta' */
    const double wy = E[1][0] * bd + E[1][1] * gd + E[1][2] * dd;
    const double wz = E[2][0] * bd + E[2][1] * gd + E[2][2] * dd;
    const double cb = trig[0], sb = trig[1], cg = trig[2], sg = trig[3];
    double alpha0[3]; /* alpha0 = Edot theta' */
    rate_dot(cb, sb, cg, sg, bd, gd, dd, alpha0);
    const double ax0 = alpha0[0], ay0 = alpha0[1], az0 = alpha0[2];
    double fx_sum = 0.0, fy_sum = 0.0, fz_sum = 0.0, tx = 0.0, ty = 0.0, tz = 0.0;
    double c[3], e[3], g[3], m[3];
    for (int i = 0; i < 6; i++) {
        const double aix = a[i][0], aiy = a[i][1], aiz = a[i][2];
        const double ux = u[i][0], uy = u[i][1], uz = u[i][2];
        const double Li = L[i], iL = 1.0 / Li;
        cross(wx, wy, wz, aix, aiy, aiz, c); /* s_i' = p' + omega x a_i */
        const double sdx = vx + c[0], sdy = vy + c[1], sdz = vz + c[2];
        cross(ax0, ay0, az0, aix, aiy, aiz, e); /* s_i''0 = alpha0 x a_i + omega x (omega x a_i) */
        cross(wx, wy, wz, c[0], c[1], c[2], g);
        const double sddx = e[0] + g[0], sddy = e[1] + g[1], sddz = e[2] + g[2];
        const double Ld = ux * sdx + uy * sdy + uz * sdz;
        const double perpx = sdx - ux * Ld, perpy = sdy - uy * Ld, perpz = sdz - uz * Ld;
        const double udx = perpx * iL, udy = perpy * iL, udz = perpz * iL;
        const double Ldd = (perpx * perpx + perpy * perpy + perpz * perpz) * iL + (ux * sddx + uy * sddy + uz * sddz);
        const double uddx = (sddx - ux * Ldd - 2.0 * udx * Ld) * iL;
        const double uddy = (sddy - uy * Ldd - 2.0 * udy * Ld) * iL;
        const double uddz = (sddz - uz * Ldd - 2.0 * udz * Ld) * iL;
        const double dl = Li - l_u;
        const double xdx = l_d * uddx, xdy = l_d * uddy, xdz = l_d * uddz;
        const double xux = Ldd * ux + 2.0 * Ld * udx + dl * uddx;
        const double xuy = Ldd * uy + 2.0 * Ld * udy + dl * uddy;
        const double xuz = Ldd * uz + 2.0 * Ld * udz + dl * uddz;
        const double kd = m_d * l_d * iL, ku = m_u * dl * iL, kt = it * iL;
        double fx = kd * xdx + ku * xux + kt * uddx;
        double fy = kd * xdy + ku * xuy + kt * uddy;
        double fz = kd * xdz + ku * xuz + kt * uddz;
        const double uf = ux * fx + uy * fy + uz * fz;
        const double ux_up = m_u * (ux * xux + uy * xuy + uz * xuz);
        fx = fx - ux * uf + ux * ux_up;
        fy = fy - uy * uf + uy * ux_up;
        fz = fz - uz * uf + uz * ux_up;
        fx_sum += fx;
        fy_sum += fy;
        fz_sum += fz;
        cross(aix, aiy, aiz, fx, fy, fz, m);
        tx += m[0];
        ty += m[1];
        tz += m[2];
    }
    if (cw[0] != 0.0 || cw[1] != 0.0 || cw[2] != 0.0) {
        const double m_top = model[STEWART_M_TOP];
        cross(wx, wy, wz, cw[0], cw[1], cw[2], c);
        cross(ax0, ay0, az0, cw[0], cw[1], cw[2], e);
        cross(wx, wy, wz, c[0], c[1], c[2], g);
        const double fx = m_top * (e[0] + g[0]), fy = m_top * (e[1] + g[1]), fz = m_top * (e[2] + g[2]);
        fx_sum += fx;
        fy_sum += fy;
        fz_sum += fz;
        cross(cw[0], cw[1], cw[2], fx, fy, fz, m);
        tx += m[0];
        ty += m[1];
        tz += m[2];
    }
    const double Iwx = Iw[0][0] * wx + Iw[0][1] * wy + Iw[0][2] * wz;
    const double Iwy = Iw[1][0] * wx + Iw[1][1] * wy + Iw[1][2] * wz;
    const double Iwz = Iw[2][0] * wx + Iw[2][1] * wy + Iw[2][2] * wz;
    cross(wx, wy, wz, Iwx, Iwy, Iwz, g);
    tx += Iw[0][0] * ax0 + Iw[0][1] * ay0 + Iw[0][2] * az0 + g[0];
    ty += Iw[1][0] * ax0 + Iw[1][1] * ay0 + Iw[1][2] * az0 + g[1];
    tz += Iw[2][0] * ax0 + Iw[2][1] * ay0 + Iw[2][2] * az0 + g[2];
    h[0] = fx_sum;
    h[1] = fy_sum;
    h[2] = fz_sum;
    h[3] = E[0][0] * tx + E[1][0] * ty + E[2][0] * tz;
    h[4] = E[0][1] * tx + E[1][1] * ty + E[2][1] * tz;
    h[5] = E[0][2] * tx + E[1][2] * ty + E[2][2] * tz;
}

void stewart_feedforward(const double *model, const double *qd, const double *qd_dot, const double *qd_ddot, double *ff)
{
    double R[3][3], E[3][3], a[6][3], L[6], u[6][3], J[6][6], Iw[3][3], cw[3], M[6][6], h[6], trig[4];
    pose_geometry(model, qd, R, E, a, L, u, J);
    trig[0] = cos(qd[3]);
    trig[1] = sin(qd[3]);
    trig[2] = cos(qd[4]);
    trig[3] = sin(qd[4]);
    world_inertia(model, R, Iw);
    com_world(model, R, cw);
    mass_matrix(model, E, a, L, J, Iw, cw, M);
    bias_forces(model, qd_dot, E, trig, a, L, u, Iw, cw, h);
    for (int r = 0; r < 6; r++) { /* M(q_d) q_d'' + h(q_d, q_d') */
        double acc = 0.0;
        for (int c = 0; c < 6; c++)
            acc += M[r][c] * qd_ddot[c];
        ff[r] = acc + h[r];
    }
}

void stewart_reference_row(const double *model, int feedforward, const double *qd, const double *qd_dot,
                           const double *qd_ddot, double *ref)
{
    double R[3][3], E[3][3], a[6][3], L[6], u[6][3], J[6][6];
    pose_geometry(model, qd, R, E, a, L, u, J);
    double *row_qd = ref + 6 * STEWART_REF_QD, *row_qd_dot = ref + 6 * STEWART_REF_QD_DOT;
    double *row_ff = ref + 6 * STEWART_REF_FF, *row_Ld = ref + 6 * STEWART_REF_LD;
    double *row_Ld_dot = ref + 6 * STEWART_REF_LD_DOT;
    for (int i = 0; i < 6; i++) {
        row_qd[i] = qd[i];
        row_qd_dot[i] = qd_dot[i];
        row_Ld[i] = L[i]; /* L(q_d) and J(q_d) q_d': the leg PID's reference */
        double acc = 0.0;
        for (int j = 0; j < 6; j++)
            acc += J[i][j] * qd_dot[j];
        row_Ld_dot[i] = acc;
        row_ff[i] = 0.0;
    }
    if (feedforward)
        stewart_feedforward(model, qd, qd_dot, qd_ddot, row_ff);
}
