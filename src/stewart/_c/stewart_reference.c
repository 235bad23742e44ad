/*
 * stewart's reference motions in C99: q_d(t), q_d'(t), q_d''(t) of the reference types an exported controller
 * evaluates on board (a sine, a table's cubic spline, the MathWorks demo's motion) and the tool point's change
 * of reference point. The simulator evaluates its references with these very functions, so a replay on board is
 * the simulator's run bit for bit; the NumPy forms in stewart.trajectory are their oracle in the tests.
 *
 * Notation as in stewart_law.c: q = [X, Y, Z, beta, gamma, delta], R = Ry(gamma) Rx(beta) Rz(delta),
 * omega = E theta'. Needs nothing but libm.
 */

#include <math.h>

#include "stewart_layout.h"
#include "stewart_law.h"

void stewart_sine_reference(const double *p, double t, double *qd, double *qd_dot, double *qd_ddot)
{
    for (int i = 0; i < 6; i++) { /* q_d = offset + amplitude sin(omega t + phase) */
        const double arg = p[12 + i] * t + p[18 + i];
        const double s = sin(arg), c = cos(arg);
        qd[i] = p[i] + p[6 + i] * s;
        qd_dot[i] = p[6 + i] * p[12 + i] * c;
        qd_ddot[i] = -p[6 + i] * p[24 + i] * s;
    }
}

void stewart_sine_rows(const double *p, const double *t, long n, double *qd, double *qd_dot, double *qd_ddot)
{
    for (long k = 0; k < n; k++)
        stewart_sine_reference(p, t[k], qd + 6 * k, qd_dot + 6 * k, qd_ddot + 6 * k);
}

/* The last interval i in [0, n) with breaks[i] <= t, by bisection (t within [breaks[0], breaks[n]]). */
static long spline_interval(const double *breaks, long n, double t)
{
    if (t >= breaks[n - 1])
        return n - 1;
    long lo = 0, hi = n - 1; /* breaks[lo] <= t < breaks[hi] */
    while (hi - lo > 1) {
        const long mid = lo + (hi - lo) / 2;
        if (t >= breaks[mid])
            lo = mid;
        else
            hi = mid;
    }
    return lo;
}

/* The nu-th derivative of the cubic sum_k c[3 - k] s^k at s, with the terms added from the constant up and each
 * term c s^(k - nu) times k! / (k - nu)! (the order scipy's PPoly evaluates in). stride: the distance between the
 * four coefficients [doubles]. */
static double cubic_derivative(const double *c, long stride, double s, int nu)
{
    double res = 0.0, z = 1.0;
    for (int k = 0; k < 4; k++) {
        if (k < nu)
            continue;
        double prefactor = 1.0;
        for (int j = k; j > k - nu; j--)
            prefactor *= j;
        res = res + c[(3 - k) * stride] * z * prefactor;
        if (k < 3)
            z *= s;
    }
    return res;
}

void stewart_spline_reference(const double *breaks, const double *c, long n, double t, double *qd, double *qd_dot,
                              double *qd_ddot)
{
    const double lo = breaks[0], hi = breaks[n];
    const double m = lo > t ? lo : t; /* the clip, min(max(t, lo), hi) */
    const double tc = hi < m ? hi : m;
    const long i = spline_interval(breaks, n, tc);
    const double s = tc - breaks[i];
    const long stride = 6 * n;
    for (int a = 0; a < 6; a++) {
        const double *ca = c + 6 * i + a;
        qd[a] = cubic_derivative(ca, stride, s, 0);
        qd_dot[a] = cubic_derivative(ca, stride, s, 1);
        qd_ddot[a] = cubic_derivative(ca, stride, s, 2);
    }
}

void stewart_spline_rows(const double *breaks, const double *c, long n, const double *t, long m, double *qd,
                         double *qd_dot, double *qd_ddot)
{
    for (long k = 0; k < m; k++)
        stewart_spline_reference(breaks, c, n, t[k], qd + 6 * k, qd_dot + 6 * k, qd_ddot + 6 * k);
}

/* The quintic smoothstep s = 10 x^3 - 15 x^4 + 6 x^5, x = clip(t / ramp, 0, 1), and s', s''
 * (stewart.trajectory.ramp.smooth_ramp). */
static void smooth_ramp(double t, double ramp, double s[3])
{
    const double r = t / ramp;
    const double x = r < 0.0 ? 0.0 : (r > 1.0 ? 1.0 : r);
    const double u = 1.0 - x;
    s[0] = pow(x, 3.0) * (10.0 - 15.0 * x + 6.0 * (x * x));
    s[1] = 30.0 * (x * x) * (u * u) / ramp;
    s[2] = 60.0 * x * u * (1.0 - 2.0 * x) / (ramp * ramp); /* a ramp past 1e154 s: ramp^2 is inf and s'' 0 */
}

/* The world-frame rate and acceleration of the demo's orientation Rx(roll) Ry(pitch) Rz(yaw):
 * omega = E_demo phi' and omega' = E_demo phi'' + E_demo' phi', E_demo's columns e_x, Rx e_y, Rx Ry e_z. */
static void demo_angular(const double phi[3], const double phi_dot[3], const double phi_ddot[3], double w[3],
                         double w_dot[3])
{
    const double ca = cos(phi[0]), sa = sin(phi[0]), cb = cos(phi[1]), sb = sin(phi[1]);
    const double ad = phi_dot[0], bd = phi_dot[1];
    const double E[3][3] = {{1.0, 0.0, sb}, {0.0, ca, -sa * cb}, {0.0, sa, ca * cb}};
    const double Ed[3][3] = {{0.0, 0.0, cb * bd},
                             {0.0, -sa * ad, -ca * cb * ad + sa * sb * bd},
                             {0.0, ca * ad, -sa * cb * ad - ca * sb * bd}};
    for (int i = 0; i < 3; i++) {
        w[i] = E[i][0] * phi_dot[0] + E[i][1] * phi_dot[1] + E[i][2] * phi_dot[2];
        w_dot[i] = (E[i][0] * phi_ddot[0] + E[i][1] * phi_ddot[1] + E[i][2] * phi_ddot[2])
                   + (Ed[i][0] * phi_dot[0] + Ed[i][1] * phi_dot[1] + Ed[i][2] * phi_dot[2]);
    }
}

/* theta' with E(theta) theta' = w, in closed form: E's columns (cg, 0, -sg), e_y, (sg cb, -sb, cg cb) give
 * beta' = cg w_x - sg w_z, delta' = (sg w_x + cg w_z) / cb and gamma' = w_y + sb delta'. */
static void solve_euler_rates(const double theta[3], const double w[3], double theta_dot[3])
{
    const double cb = cos(theta[0]), sb = sin(theta[0]), cg = cos(theta[1]), sg = sin(theta[1]);
    const double dd = (sg * w[0] + cg * w[2]) / cb;
    theta_dot[0] = cg * w[0] - sg * w[2];
    theta_dot[1] = w[1] + sb * dd;
    theta_dot[2] = dd;
}

void stewart_demo_reference(const double *p, double t, double *qd, double *qd_dot, double *qd_ddot)
{
    const double w = p[STEWART_DEMO_OMEGA];
    const double s = sin(w * t), c = cos(w * t);
    const double wave[3] = {s, c, s}, wave_dot[3] = {c, -s, c}; /* position: sines, but Y, a cosine */
    const double *A = p + STEWART_DEMO_POSITION, *B = p + STEWART_DEMO_ANGLE;
    double phi[3], phi_dot[3], phi_ddot[3];
    for (int i = 0; i < 3; i++) {
        qd[i] = A[i] * wave[i];
        qd_dot[i] = A[i] * (w * wave_dot[i]);
        qd_ddot[i] = A[i] * (-w * w * wave[i]);
        phi[i] = B[i] * s;
        phi_dot[i] = B[i] * w * c;
        phi_ddot[i] = -B[i] * w * w * s;
    }
    qd[2] += p[STEWART_DEMO_LIFT];
    /* the same orientation in stewart's angles, read off R = Rx(roll) Ry(pitch) Rz(yaw):
     * R[1][2] = -sin(beta), R[0][2] / R[2][2] = tan(gamma), R[1][0] / R[1][1] = tan(delta) */
    const double ca = cos(phi[0]), sa = sin(phi[0]), cb = cos(phi[1]), sb = sin(phi[1]);
    const double cc = cos(phi[2]), sc = sin(phi[2]);
    const double R02 = sb, R12 = -sa * cb, R22 = ca * cb;
    const double R10 = sa * sb * cc + ca * sc, R11 = ca * cc - sa * sb * sc;
    double theta[3], omega[3], omega_dot[3], theta_dot[3], alpha0[3], rhs[3], theta_ddot[3];
    theta[0] = atan2(-R12, hypot(R02, R22));
    theta[1] = atan2(R02, R22);
    theta[2] = atan2(R10, R11);
    demo_angular(phi, phi_dot, phi_ddot, omega, omega_dot);
    solve_euler_rates(theta, omega, theta_dot);
    /* omega' = E theta'' + E' theta' */
    stewart_euler_rate_dot(theta, theta_dot, alpha0);
    for (int i = 0; i < 3; i++)
        rhs[i] = omega_dot[i] - alpha0[i];
    solve_euler_rates(theta, rhs, theta_ddot);
    for (int i = 0; i < 3; i++) {
        qd[3 + i] = theta[i];
        qd_dot[3 + i] = theta_dot[i];
        qd_ddot[3 + i] = theta_ddot[i];
    }
    if (p[STEWART_DEMO_CENTRED] == 0.0)
        return;
    double r[3];
    smooth_ramp(t, p[STEWART_DEMO_RAMP], r);
    for (int i = 0; i < 6; i++) { /* the product rule: (r q)' = r' q + r q', (r q)'' = r'' q + 2 r' q' + r q'' */
        const double q = qd[i], q1 = qd_dot[i], q2 = qd_ddot[i];
        qd[i] = r[0] * q;
        qd_dot[i] = r[1] * q + r[0] * q1;
        qd_ddot[i] = r[2] * q + 2.0 * r[1] * q1 + r[0] * q2;
    }
}

void stewart_demo_rows(const double *p, const double *t, long n, double *qd, double *qd_dot, double *qd_ddot)
{
    for (long k = 0; k < n; k++)
        stewart_demo_reference(p, t[k], qd + 6 * k, qd_dot + 6 * k, qd_ddot + 6 * k);
}

void stewart_tool_point(const double *point, double *qd, double *qd_dot, double *qd_ddot)
{
    double R[3][3], E[3][3], a[3], w[3], alpha[3], v[3], ww[3], acc[3];
    stewart_rotation(qd + 3, R, E);
    stewart_euler_rate_dot(qd + 3, qd_dot + 3, alpha); /* E' theta' */
    for (int i = 0; i < 3; i++) {
        a[i] = R[i][0] * point[0] + R[i][1] * point[1] + R[i][2] * point[2];
        w[i] = E[i][0] * qd_dot[3] + E[i][1] * qd_dot[4] + E[i][2] * qd_dot[5];
        alpha[i] += E[i][0] * qd_ddot[3] + E[i][1] * qd_ddot[4] + E[i][2] * qd_ddot[5];
    }
    /* p = p_t - a, p' = p_t' - omega x a, p'' = p_t'' - alpha x a - omega x (omega x a) */
    v[0] = w[1] * a[2] - w[2] * a[1];
    v[1] = w[2] * a[0] - w[0] * a[2];
    v[2] = w[0] * a[1] - w[1] * a[0];
    ww[0] = w[1] * v[2] - w[2] * v[1];
    ww[1] = w[2] * v[0] - w[0] * v[2];
    ww[2] = w[0] * v[1] - w[1] * v[0];
    acc[0] = (alpha[1] * a[2] - alpha[2] * a[1]) + ww[0];
    acc[1] = (alpha[2] * a[0] - alpha[0] * a[2]) + ww[1];
    acc[2] = (alpha[0] * a[1] - alpha[1] * a[0]) + ww[2];
    for (int i = 0; i < 3; i++) {
        qd[i] -= a[i];
        qd_dot[i] -= v[i];
        qd_ddot[i] -= acc[i];
    }
}

void stewart_tool_point_rows(const double *point, long n, double *qd, double *qd_dot, double *qd_ddot)
{
    for (long k = 0; k < n; k++)
        stewart_tool_point(point, qd + 6 * k, qd_dot + 6 * k, qd_ddot + 6 * k);
}
