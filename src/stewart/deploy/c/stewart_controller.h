/*
 * An exported stewart controller: the law of stewart_law.c with its platform, gains and reference
 * (stewart_config.c, written by `stewart export`), the actuators' limit and the stops, behind a plain
 * struct API. C99; no allocation; nothing but libm.
 *
 * Every sample k (at t_k = k T_c, T_c = config->control_period):
 *
 *     status = stewart_controller_step(&c, q, qdot, force);
 *
 * with q, qdot the measured pose and its rate [m, rad; m/s, rad/s] (q = [X, Y, Z, beta, gamma, delta],
 * Euler angles roll beta about x, pitch gamma about y, yaw delta about z, R = Ry(gamma) Rx(beta) Rz(delta))
 * gives the six leg forces [N] to hold over the period, clipped to the force limit. A status other than
 * STEWART_OK is latched: the step computes nothing more and leaves force as it was, until
 * stewart_controller_reset; the machine's own safe stop takes over.
 *
 * With a certificate's invariants (`stewart export --certificate`), each step also checks the measured state
 * and the law's force against the certified tube, speed and force bounds (monitor_flags), and with
 * STEWART_MONITOR_HOLD holds the reference where it was at the first step outside them.
 */
#ifndef STEWART_CONTROLLER_H
#define STEWART_CONTROLLER_H

#include "stewart_layout.h"

#ifdef __cplusplus
extern "C" {
#endif

/* What `stewart export` fixes: the platform, the law and its gains, the reference, the limits. */
typedef struct {
    const char *name;          /* "<scenario>/<controller>" */
    int kind;                  /* STEWART_KIND_* */
    int n_params;
    const double *params;      /* the kind's layout (stewart_layout.h) */
    int n_state;
    const double *state0;      /* the law's state at t = 0: phi_hat (3) [kg], then the PID's integrals [m s] */
    const double *model;       /* the packed platform the law knows (STEWART_MODEL_SIZE) */
    double control_period;     /* T_c [s] */
    double force_limit;        /* |force_i| <= force_limit after the clip [N] (INFINITY: none) */
    double singular_cond;      /* the step stops with STEWART_SINGULAR when cond_F(J) exceeds this */
    long n_ref;                /* reference rows: 1 for a set point, else one per sample t_k */
    const double *ref;         /* n_ref x STEWART_REF_SIZE: q_d, q_d', feedforward, L_d, L_d' per row */
    /* The certificate's invariants as a runtime monitor (NULL: none), STEWART_MONITOR_SIZE doubles: the tube's
     * radius |q_i - q_d,i| (6) [m, rad], the speed bound |q'_i| (6) [m/s, rad/s], the force bound |tau_i| (6) [N],
     * and the times [t_start, t_stop] they are proven for [s] (INFINITY: for every t >= t_start); outside them
     * nothing is checked. */
    const double *monitor;
    int monitor_action;        /* STEWART_MONITOR_REPORT, or STEWART_MONITOR_HOLD: hold the reference */
    int sense_legs;            /* 1: the scenario measures leg lengths and rates (stewart_controller_step_legs) */
    const double *q0;          /* the pose at t = 0 [m, rad]: forward kinematics starts from it */
    int feedforward;           /* 1: the law adds the feedforward wrench M(q_d) q_d'' + C(q_d, q_d') q_d' */
    int motion;                /* 1: stewart_controller_step_motion builds the rows the law reads on board (0: the
                                * leg PID with filtered rates, whose filter needs the reference's history) */
    int reference;             /* STEWART_REFERENCE_TABLE: the rows `ref`; STEWART_REFERENCE_SINE, _SPLINE or _DEMO:
                                * q_d(t_k) evaluated on board */
    const double *reference_params; /* the sine's offset, amplitude, omega, phase, omega^2 (6 each); the spline's
                                     * coefficients (4 x n_intervals x 6, highest power first); the demo's
                                     * STEWART_DEMO_SIZE parameters (stewart_law.h); or NULL */
    long n_steps;              /* the run's last sample: an on-board reference holds its value there, as a table does */
    long n_intervals;          /* the spline's intervals (0 for another reference) */
    const double *breaks;      /* the spline's n_intervals + 1 increasing times [s], or NULL */
    const double *tool_point;  /* NULL, or the point (3) [m, top frame] whose motion the on-board reference gives:
                                * it is turned into the top's reference point's (stewart_tool_point) */
} stewart_config;

enum { STEWART_REFERENCE_TABLE = 0, STEWART_REFERENCE_SINE = 1, STEWART_REFERENCE_SPLINE = 2,
       STEWART_REFERENCE_DEMO = 3 };

#define STEWART_MONITOR_SIZE 20
enum { STEWART_MONITOR_REPORT = 0, STEWART_MONITOR_HOLD = 1 };
/* the monitor's flags: which invariant the last step's measurement or force left */
enum { STEWART_LEFT_TUBE = 1, STEWART_LEFT_SPEED = 2, STEWART_LEFT_FORCE = 4 };

/* The configuration `stewart export` wrote (stewart_config.c). */
extern const stewart_config stewart_exported_config;

#define STEWART_MAX_STATE 9

typedef struct {
    const stewart_config *config;
    double state[STEWART_MAX_STATE]; /* the law's state before the next step */
    double command[6];               /* the law's force at the last step, before the limit [N] */
    double cond;                     /* cond_F(J) at the last step */
    long k;                          /* the next step's sample index */
    int status;                      /* STEWART_OK or the latched stop */
    unsigned monitor_flags;          /* STEWART_LEFT_* of the last step (0: inside the certified set) */
    long monitor_events;             /* steps with a flag since the reset */
    int holding;                     /* STEWART_MONITOR_HOLD acted: the reference is held at `held` */
    double held[STEWART_REF_SIZE];   /* the held reference row: q_d where it was, at rest */
    double guess[6];                 /* leg sensing: forward kinematics starts here (the last pose found) */
    double q[6], qdot[6];            /* leg sensing: the pose and rate found at the last step */
} stewart_controller;

enum {
    STEWART_OK = 0,
    STEWART_SINGULAR = 1,  /* cond_F(J) above config->singular_cond at the measured pose */
    STEWART_NOT_FINITE = 2, /* a measurement or the law's force not finite */
    STEWART_BAD_CONFIG = 3, /* init: a configuration this library cannot run */
    STEWART_FK_FAILED = 4   /* leg sensing: forward kinematics of the measured lengths did not converge */
};

/* Start c on config (NULL: the exported one); STEWART_OK or STEWART_BAD_CONFIG. */
int stewart_controller_init(stewart_controller *c, const stewart_config *config);
/* Back to t = 0: the law's initial state, sample 0, no stop. */
void stewart_controller_reset(stewart_controller *c);
/* One sample with the exported reference at t_k (its last row once past the end). */
int stewart_controller_step(stewart_controller *c, const double q[6], const double qdot[6], double force[6]);
/* One sample with a reference row ref (STEWART_REF_SIZE) the caller supplies, e.g. from motion cueing. */
int stewart_controller_step_ref(stewart_controller *c, const double *ref, const double q[6], const double qdot[6],
                                double force[6]);
/* One sample with the reference given as q_d, q_d', q_d'' (6 each) [m, rad, /s, /s^2], from a trajectory generator or
 * motion cueing on board: the row the law reads is built here (the feedforward, the legs' reference), as the
 * simulator builds it. STEWART_BAD_CONFIG (not latched) for a library whose config has motion = 0. */
int stewart_controller_step_motion(stewart_controller *c, const double qd[6], const double qd_dot[6],
                                   const double qd_ddot[6], const double q[6], const double qdot[6], double force[6]);
/* One sample from measured leg lengths (6) [m] and rates (6) [m/s], for a scenario that senses legs: the pose by
 * forward kinematics from the last one found (c->q, c->qdot), then stewart_controller_step. */
int stewart_controller_step_legs(stewart_controller *c, const double lengths[6], const double rates[6], double force[6]);
int stewart_controller_status(const stewart_controller *c);
const char *stewart_status_name(int status);

#ifdef __cplusplus
}
#endif

#endif
