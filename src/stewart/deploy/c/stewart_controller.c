/* The struct API of stewart_controller.h over stewart_law.c. */
#include <math.h>
#include <stddef.h>

#include "stewart_controller.h"
#include "stewart_law.h"

static int state_size(int kind)
{
    switch (kind) {
    case STEWART_KIND_BOUNDED: return STEWART_BOUNDED_STATE;
    case STEWART_KIND_PID: return STEWART_PID_STATE;
    case STEWART_KIND_LINEAR_PD: return STEWART_LINEAR_PD_STATE;
    default: return -1;
    }
}

static int params_size(int kind)
{
    switch (kind) {
    case STEWART_KIND_BOUNDED: return STEWART_BOUNDED_PARAMS;
    case STEWART_KIND_PID: return STEWART_PID_PARAMS;
    case STEWART_KIND_LINEAR_PD: return STEWART_LINEAR_PD_PARAMS;
    default: return -1;
    }
}

int stewart_controller_init(stewart_controller *c, const stewart_config *config)
{
    if (c == NULL)
        return STEWART_BAD_CONFIG;
    c->config = config != NULL ? config : &stewart_exported_config;
    config = c->config;
    const int n = state_size(config->kind);
    if (n < 0 || config->n_state != n || config->n_params != params_size(config->kind) || config->n_ref < 1
        || !(config->control_period > 0.0) || config->params == NULL || config->state0 == NULL
        || config->model == NULL || config->ref == NULL
        || (config->monitor_action != STEWART_MONITOR_REPORT && config->monitor_action != STEWART_MONITOR_HOLD)
        || config->q0 == NULL
        || (config->reference != STEWART_REFERENCE_TABLE && (config->reference_params == NULL || !config->motion))
        || (config->reference == STEWART_REFERENCE_SPLINE && (config->breaks == NULL || config->n_intervals < 1))
        || (config->reference != STEWART_REFERENCE_TABLE && config->reference != STEWART_REFERENCE_SINE
            && config->reference != STEWART_REFERENCE_SPLINE && config->reference != STEWART_REFERENCE_DEMO)
        || (config->tool_point != NULL && config->reference == STEWART_REFERENCE_TABLE)) {
        c->status = STEWART_BAD_CONFIG;
        return c->status;
    }
    stewart_controller_reset(c);
    return STEWART_OK;
}

void stewart_controller_reset(stewart_controller *c)
{
    for (int i = 0; i < STEWART_MAX_STATE; i++)
        c->state[i] = i < c->config->n_state ? c->config->state0[i] : 0.0;
    for (int i = 0; i < 6; i++)
        c->command[i] = 0.0;
    c->cond = NAN;
    c->k = 0;
    c->status = STEWART_OK;
    c->monitor_flags = 0;
    c->monitor_events = 0;
    c->holding = 0;
    for (int i = 0; i < STEWART_REF_SIZE; i++)
        c->held[i] = 0.0;
    for (int i = 0; i < 6; i++) {
        c->guess[i] = c->config->q0[i];
        c->q[i] = NAN;
        c->qdot[i] = NAN;
    }
}

/* The certificate's invariants at this step, within the times it proves them for: the measured error to the tube,
 * the measured rate to the speed bound, the law's force to the force bound; with STEWART_MONITOR_HOLD the first
 * step outside holds the reference there, at rest (no rate, no feedforward). */
static void monitor(stewart_controller *c, const double *ref, const double *q, const double *qdot, double t)
{
    const double *m = c->config->monitor;
    unsigned flags = 0;
    if (!(t >= m[18] && t <= m[19])) { /* outside the times the certificate proves anything for: no claim to check */
        c->monitor_flags = 0;
        return;
    }
    for (int i = 0; i < 6; i++) {
        if (fabs(q[i] - ref[6 * STEWART_REF_QD + i]) > m[i])
            flags |= STEWART_LEFT_TUBE;
        if (fabs(qdot[i]) > m[6 + i])
            flags |= STEWART_LEFT_SPEED;
        if (fabs(c->command[i]) > m[12 + i])
            flags |= STEWART_LEFT_FORCE;
    }
    c->monitor_flags = flags;
    if (flags == 0)
        return;
    c->monitor_events += 1;
    if (c->config->monitor_action == STEWART_MONITOR_HOLD && !c->holding) {
        for (int i = 0; i < STEWART_REF_SIZE; i++)
            c->held[i] = ref[i];
        for (int i = 0; i < 6; i++) {
            c->held[6 * STEWART_REF_QD_DOT + i] = 0.0;
            c->held[6 * STEWART_REF_FF + i] = 0.0;
            c->held[6 * STEWART_REF_LD_DOT + i] = 0.0;
        }
        c->holding = 1;
    }
}

/* No latched stop, and twelve finite measurements (else the stop STEWART_NOT_FINITE latches). */
static int ready(stewart_controller *c, const double a[6], const double b[6])
{
    if (c->status != STEWART_OK)
        return 0;
    for (int i = 0; i < 6; i++)
        if (!isfinite(a[i]) || !isfinite(b[i])) {
            c->status = STEWART_NOT_FINITE;
            return 0;
        }
    return 1;
}

int stewart_controller_step_ref(stewart_controller *c, const double *ref, const double q[6], const double qdot[6],
                                double force[6])
{
    if (!ready(c, q, qdot))
        return c->status;
    const stewart_config *cfg = c->config;
    const double t = (double)c->k * cfg->control_period;
    c->monitor_flags = 0;
    double tau[6];
    c->cond = stewart_law_step(cfg->kind, cfg->params, c->state, cfg->model, q, qdot, ref, cfg->control_period, tau);
    c->k += 1;
    int finite = 1;
    for (int i = 0; i < 6; i++) {
        c->command[i] = tau[i];
        finite &= isfinite(tau[i]) != 0;
    }
    /* the stops in the simulator's order: the singularity, then a force that is not finite */
    if (c->cond > cfg->singular_cond)
        c->status = STEWART_SINGULAR;
    else if (!finite)
        c->status = STEWART_NOT_FINITE;
    if (c->status != STEWART_OK)
        return c->status;
    if (cfg->monitor != NULL)
        monitor(c, ref, q, qdot, t);
    const double lo = -cfg->force_limit, hi = cfg->force_limit;
    for (int i = 0; i < 6; i++) { /* the clip, min(max(tau, lo), hi) */
        const double m = lo > tau[i] ? lo : tau[i];
        force[i] = hi < m ? hi : m;
    }
    return STEWART_OK;
}

int stewart_controller_step(stewart_controller *c, const double q[6], const double qdot[6], double force[6])
{
    const stewart_config *cfg = c->config;
    if (c->holding)
        return stewart_controller_step_ref(c, c->held, q, qdot, force);
    if (cfg->reference != STEWART_REFERENCE_TABLE) { /* q_d at t_k evaluated on board, held at the run's end */
        double qd[6], qd_dot[6], qd_ddot[6];
        const long k = c->k < cfg->n_steps ? c->k : cfg->n_steps;
        const double t = (double)k * cfg->control_period;
        if (cfg->reference == STEWART_REFERENCE_SINE)
            stewart_sine_reference(cfg->reference_params, t, qd, qd_dot, qd_ddot);
        else if (cfg->reference == STEWART_REFERENCE_SPLINE)
            stewart_spline_reference(cfg->breaks, cfg->reference_params, cfg->n_intervals, t, qd, qd_dot, qd_ddot);
        else
            stewart_demo_reference(cfg->reference_params, t, qd, qd_dot, qd_ddot);
        if (cfg->tool_point != NULL) /* the point's motion, turned into the top's */
            stewart_tool_point(cfg->tool_point, qd, qd_dot, qd_ddot);
        return stewart_controller_step_motion(c, qd, qd_dot, qd_ddot, q, qdot, force);
    }
    const long row = c->k < cfg->n_ref ? c->k : cfg->n_ref - 1;
    return stewart_controller_step_ref(c, cfg->ref + (size_t)row * STEWART_REF_SIZE, q, qdot, force);
}

int stewart_controller_step_motion(stewart_controller *c, const double qd[6], const double qd_dot[6],
                                   const double qd_ddot[6], const double q[6], const double qdot[6], double force[6])
{
    if (!c->config->motion)
        return STEWART_BAD_CONFIG;
    double ref[STEWART_REF_SIZE];
    stewart_reference_row(c->config->model, c->config->feedforward, qd, qd_dot, qd_ddot, ref);
    return stewart_controller_step_ref(c, ref, q, qdot, force);
}

int stewart_controller_step_legs(stewart_controller *c, const double lengths[6], const double rates[6], double force[6])
{
    if (!ready(c, lengths, rates))
        return c->status;
    if (!stewart_legs_to_pose(c->config->model, lengths, rates, c->guess, c->q, c->qdot)) {
        c->status = STEWART_FK_FAILED;
        return c->status;
    }
    return stewart_controller_step(c, c->q, c->qdot, force);
}

int stewart_controller_status(const stewart_controller *c)
{
    return c->status;
}

const char *stewart_status_name(int status)
{
    switch (status) {
    case STEWART_OK: return "ok";
    case STEWART_SINGULAR: return "singular";
    case STEWART_NOT_FINITE: return "not_finite";
    case STEWART_BAD_CONFIG: return "bad_config";
    case STEWART_FK_FAILED: return "fk_failed";
    default: return "unknown";
    }
}
