/*
 * stewart's control laws in C99 (stewart_law.c): one sample of a law, as the simulator runs it.
 * Arrays are row-major float64; units SI (m, rad, N, N m, s). Layouts in stewart_layout.h.
 */
#ifndef STEWART_LAW_H
#define STEWART_LAW_H

#ifdef __cplusplus
extern "C" {
#endif

/*
 * Leg forces tau (6) [N] at one sample, before the actuators' limit, and the law's state advanced by one
 * control period.
 *
 * kind            STEWART_KIND_BOUNDED (TCAC, AC, TPD), STEWART_KIND_PID or STEWART_KIND_LINEAR_PD
 * params          the kind's parameters (STEWART_*_LAYOUT in stewart_layout.h)
 * state           phi_hat (3) [kg], then for the PID its six integrals [m s]; advanced in place
 * model           the packed platform the controller knows (STEWART_MODEL_SIZE)
 * q, qdot         the measured pose and its rate (6 each) [m, rad; m/s, rad/s]
 * ref             the sample's reference rows (STEWART_REF_SIZE = 5 x 6): q_d, q_d', the feedforward
 *                 wrench, the legs' reference lengths and rates
 * control_period  T_c [s]
 *
 * Returns cond_F(J) = ||J||_F ||J^-1||_F at q (INFINITY if J is singular; then tau is NaN but for the PID).
 */
double stewart_law_step(int kind, const double *params, double *state, const double *model, const double *q,
                        const double *qdot, const double *ref, double control_period, double *tau);

/* R(theta) = Ry(gamma) Rx(beta) Rz(delta) and E(theta) (omega = E theta') for theta = (beta, gamma, delta) [rad]. */
void stewart_rotation(const double *theta, double R[3][3], double E[3][3]);

/* E'(theta, theta') theta' (3) [rad/s^2]: the part of the angular acceleration E theta'' + E' theta' without theta''. */
void stewart_euler_rate_dot(const double *theta, const double *theta_dot, double out[3]);

/* J^-1 of a 6x6 J by Gauss-Jordan elimination with partial pivoting into out; 0 if J is singular to working
 * precision or not finite (out is then not written), else 1. */
int stewart_inverse6(const double J[6][6], double out[6][6]);

/* Forward kinematics: damped Newton from the pose in q (6) to L(q) = lengths (6) [m], in place; 1 when
 * max |L(q) - lengths| <= STEWART_FK_TOL within STEWART_FK_MAX_ITER steps, else 0. */
int stewart_forward_kinematics(const double *model, const double *lengths, double *q);

/* Leg-length sensing's pose: q (6) by forward kinematics of lengths from guess (6; it then holds q), and
 * qdot = J(q)^-1 rates [m/s, rad/s]; 0 if forward kinematics failed or J is singular. */
int stewart_legs_to_pose(const double *model, const double *lengths, const double *rates, double *guess, double *q,
                         double *qdot);

/* The feedforward wrench M(q_d) q_d'' + C(q_d, q_d') q_d' (6) [N, N m] (stewart.dynamics's mass matrix and bias
 * forces, in the plant kernels' order of operations). */
void stewart_feedforward(const double *model, const double *qd, const double *qd_dot, const double *qd_ddot, double *ff);

/* One reference row (STEWART_REF_SIZE) from q_d, q_d', q_d'' (6 each): q_d, q_d', the feedforward wrench (zero unless
 * feedforward), and the legs' L(q_d) [m] and J(q_d) q_d' [m/s]. */
void stewart_reference_row(const double *model, int feedforward, const double *qd, const double *qd_dot,
                           const double *qd_ddot, double *ref);

/* The reference motions (stewart_reference.c). */

/* The sine reference q_d(t) = offset + amplitude sin(omega t + phase), per axis, and its two derivatives (6 each);
 * p = offset, amplitude, omega, phase, omega^2 (6 each; omega^2 is 0 on an axis whose amplitude is 0). */
void stewart_sine_reference(const double *p, double t, double *qd, double *qd_dot, double *qd_ddot);
/* stewart_sine_reference at n times t, into (n, 6) row-major arrays. */
void stewart_sine_rows(const double *p, const double *t, long n, double *qd, double *qd_dot, double *qd_ddot);

/* A piecewise cubic reference (a table's spline) at time t, and its two derivatives (6 each). breaks: the n + 1
 * increasing times [s]; c: the coefficients (4, n, 6) row-major, highest power first, on each interval in powers of
 * (t - breaks[i]) (scipy.interpolate.PPoly's layout). t is clipped to [breaks[0], breaks[n]]; the interval is the
 * last whose start is <= t, and each value is summed in scipy's order, so both give the same bits. */
void stewart_spline_reference(const double *breaks, const double *c, long n, double t, double *qd, double *qd_dot,
                              double *qd_ddot);
/* stewart_spline_reference at m times t, into (m, 6) row-major arrays. */
void stewart_spline_rows(const double *breaks, const double *c, long n, const double *t, long m, double *qd,
                         double *qd_dot, double *qd_ddot);

/* The MathWorks demo's motion (stewart.trajectory.demo) at time t, in stewart's angles, and its two derivatives (6 each).
 * p: STEWART_DEMO_SIZE numbers at the offsets STEWART_DEMO_OMEGA ... STEWART_DEMO_ANGLE of stewart_layout.h:
 * omega [rad/s], centred (1 or 0), the ramp's rise time [s], the lift added to Z [m], the amplitudes of X, Y, Z [m]
 * and of roll, pitch, yaw [rad]. */
void stewart_demo_reference(const double *p, double t, double *qd, double *qd_dot, double *qd_ddot);
/* stewart_demo_reference at n times t, into (n, 6) row-major arrays. */
void stewart_demo_rows(const double *p, const double *t, long n, double *qd, double *qd_dot, double *qd_ddot);

/* A tool point: qd, qd_dot, qd_ddot (6 each) hold the motion of the point `point` (3) [m, top frame] with the top's
 * orientation, and become, in place, the motion of the top's reference point (stewart.trajectory.tool). */
void stewart_tool_point(const double *point, double *qd, double *qd_dot, double *qd_ddot);
/* stewart_tool_point on n rows of (n, 6) row-major arrays. */
void stewart_tool_point_rows(const double *point, long n, double *qd, double *qd_dot, double *qd_ddot);

#ifdef __cplusplus
}
#endif

#endif
