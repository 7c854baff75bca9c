/* CPG FMU: initialization and doStep around the CasADi-generated functions (cpg_casadi.c).
 * The equations themselves are in equations.py; this file only moves numbers. */
#include <math.h>
#include <string.h>

#include "fmi3_shell.h"
#include "cpg_casadi.h"


typedef int (*CasadiFunction)(const casadi_real **arg, casadi_real **res, casadi_int *iw, casadi_real *w,
                              int mem);

static void call(CasadiFunction f, const double **arg, double **res) {
    casadi_int iw[CASADI_SZ_IW + 1];
    double w[CASADI_SZ_W + 1];
    f(arg, res, iw, w, 0);
}

static fmi3Status check_parameters(Instance *inst, const char *where) {
    const ModelVariables *v = &inst->data.var;
    double mu_max = fmax(v->mu, v->mu_body * (1.0 + fabs(v->steer)));
    double rate = 2.0 * fmax(v->alpha, v->beta) * mu_max * mu_max;
    if (!(fabs(v->steer) <= 0.5) || !(v->transition_time >= 0.0) || !(v->transition_coupling >= 0.0) ||
        !(v->transition_rate_limit > 0.0)) {
        shell_log(inst, fmi3Error, "logStatusError",
                  "%s: steer (%g) must be within +-0.5, transition_time (%g) and transition_coupling (%g) >= 0, "
                  "transition_rate_limit (%g) > 0",
                  where, v->steer, v->transition_time, v->transition_coupling, v->transition_rate_limit);
        return fmi3Error;
    }
    if (!(v->omega > 0.0) || !(v->alpha > 0.0) || !(v->beta > 0.0) || !(v->mu_body > 0.0) ||
        !(v->integrator_step > 0.0) || !(v->gait_time_constant > 0.0)) {
        shell_log(inst, fmi3Error, "logStatusError",
                  "%s: omega (%g), alpha (%g), beta (%g), mu_body (%g), integrator_step (%g) and "
                  "gait_time_constant (%g) must all be positive",
                  where, v->omega, v->alpha, v->beta, v->mu_body, v->integrator_step, v->gait_time_constant);
        return fmi3Error;
    }
    if (v->gait < 0 || v->gait >= N_GAITS || v->topology < 0 || v->topology >= N_TOPOLOGIES) {
        shell_log(inst, fmi3Error, "logStatusError", "%s: gait %d or topology %d out of range", where,
                  (int)v->gait, (int)v->topology);
        return fmi3Error;
    }
    if (v->integrator_step * rate >= RK4_STABILITY_LIMIT) {
        shell_log(inst, fmi3Error, "logStatusError",
                  "%s: integrator_step = %g s is unstable for alpha/beta = %g, mu = %g "
                  "(RK4 needs h * 2 alpha mu^2 < %g; lower integrator_step or mu)",
                  where, v->integrator_step, fmax(v->alpha, v->beta), mu_max, RK4_STABILITY_LIMIT);
        return fmi3Error;
    }
    return fmi3OK;
}

/* The gait transition: the ramp of the target phases (0 -> 1 over transition_time from the change) and the
 * weight of the raised coupling (1 until hips and limbs are within LOCK_TOLERANCE_RAD of the pattern, at least
 * for the ramp and at most MAX_HOLD_FACTOR ramps, then easing to 0 over one transition_time). */
#define LOCK_TOLERANCE_RAD (2.0 * 3.14159265358979323846 / 180.0)
#define MAX_HOLD_FACTOR 4.0
static void transition_weights(const ModelVariables *v, const ModelInternal *s, double *ramp, double *boost) {
    const double pi = 3.14159265358979323846;
    double T = v->transition_time;
    if (s->transition_elapsed < 0.0 || T <= 0.0) {
        *ramp = 1.0;
        *boost = 0.0;
        return;
    }
    *ramp = s->transition_elapsed >= T ? 1.0 : 0.5 - 0.5 * cos(pi * s->transition_elapsed / T);
    *boost = s->ease_elapsed < 0.0 ? 1.0 : (s->ease_elapsed >= T ? 0.0 : 0.5 + 0.5 * cos(pi * s->ease_elapsed / T));
}

static double wrap(double angle) { return atan2(sin(angle), cos(angle)); }

/* The hips' target phases now and the coupling (raised during a transition, for both layers). */
static void targets(const ModelVariables *v, const ModelInternal *s, double phase[6], double *k_body) {
    double ramp, boost;
    int leg;
    transition_weights(v, s, &ramp, &boost);
    for (leg = 0; leg < 6; leg++) phase[leg] = s->phase_from[leg] + ramp * (s->phase_to[leg] - s->phase_from[leg]);
    *k_body = v->k + boost * (v->transition_coupling - v->k);
}

/* The limb layer's coupling: the body's during a gait transition, raised further by a limb relock. */
static double limb_coupling(const ModelVariables *v, const ModelInternal *s, double k_body) {
    const double relock = v->k + s->limb_boost * (v->transition_coupling - v->k);
    return relock > k_body ? relock : k_body;
}

/* A gait change: the targets start where they are and move, along the shorter way per leg, to the new pattern. */
static void start_transition(Instance *inst) {
    ModelVariables *v = &inst->data.var;
    ModelInternal *s = &inst->data.internal;
    double now[6], k_body;
    int leg;
    targets(v, s, now, &k_body);
    for (leg = 0; leg < 6; leg++) {
        s->phase_from[leg] = now[leg];
        s->phase_to[leg] = now[leg] + wrap(GAIT_HIP_PHASE_RAD[v->gait][leg] - now[leg]);
    }
    s->gait_now = v->gait;
    s->transition_elapsed = 0.0;
    s->ease_elapsed = -1.0;
    shell_log(inst, fmi3OK, "logEvents", "t = %g s: gait change to %s", inst->data.time, GAIT_NAMES[v->gait]);
}

static double hip_phase_error(const ModelVariables *v, const ModelInternal *s);
static double limb_phase_error(const ModelVariables *v, const ModelInternal *s);

/* A sub-step of h of the limb relock: while the limbs are more than LOCK_TOLERANCE_RAD off their pattern (a new
 * phi_hk, a start off the pattern) their coupling is held at transition_coupling; once within, it eases back to
 * k over transition_time (cosine); off the pattern again, it is raised again. */
static void advance_limb_relock(const ModelVariables *v, ModelInternal *s, double h) {
    const double pi = 3.14159265358979323846;
    const double T = v->transition_time;
    if (!v->limb_relock || T <= 0.0) {
        s->limb_boost = 0.0;
        s->limb_ease_elapsed = -1.0;
        s->limb_locked = 0;
        return;
    }
    /* locked and the phases unchanged: the limbs stay on their pattern (a gait change raises them itself) */
    if (s->limb_locked && s->limb_locked_phase[0] == v->phi_hk && s->limb_locked_phase[1] == v->phi_ka &&
        s->transition_elapsed < 0.0) return;
    s->limb_locked = 0;
    if (limb_phase_error(v, s) > LOCK_TOLERANCE_RAD) {
        s->limb_boost = 1.0;
        s->limb_ease_elapsed = -1.0;
    } else if (s->limb_boost > 0.0) {
        if (s->limb_ease_elapsed < 0.0) s->limb_ease_elapsed = 0.0;
        s->limb_ease_elapsed += h;
        s->limb_boost = s->limb_ease_elapsed >= T ? 0.0 : 0.5 + 0.5 * cos(pi * s->limb_ease_elapsed / T);
        if (s->limb_boost == 0.0) s->limb_ease_elapsed = -1.0;
    }
    if (s->limb_boost == 0.0) {
        s->limb_locked = 1;
        s->limb_locked_phase[0] = v->phi_hk;
        s->limb_locked_phase[1] = v->phi_ka;
    }
}

/* A sub-step of h of the transition: the ramp runs, the raised coupling holds until the hips have locked (or the
 * hold ran out), then eases; at the end the targets rest on the new pattern. */
static void advance_transition(const ModelVariables *v, ModelInternal *s, double h) {
    const double T = v->transition_time;
    s->transition_elapsed += h;
    if (s->ease_elapsed >= 0.0) {
        s->ease_elapsed += h;
    } else if (s->transition_elapsed >= T &&
               ((hip_phase_error(v, s) < LOCK_TOLERANCE_RAD && limb_phase_error(v, s) < LOCK_TOLERANCE_RAD) ||
                s->transition_elapsed >= MAX_HOLD_FACTOR * T)) {
        s->ease_elapsed = 0.0;
    }
    if (s->ease_elapsed >= T || T <= 0.0) {
        s->transition_elapsed = -1.0;
        s->ease_elapsed = -1.0;
        memcpy(s->phase_from, s->phase_to, sizeof(s->phase_from));
        s->p_valid = 0;
    }
}

static void update_coefficients(Instance *inst) {
    ModelVariables *v = &inst->data.var;
    ModelInternal *s = &inst->data.internal;
    double phase[6], k_body;
    double duty = GAIT_DUTY_FACTOR[v->gait];
    const int moving = s->transition_elapsed >= 0.0;
    double key[N_COEFFICIENT_KEYS] = {v->alpha, v->beta, v->omega, v->k, v->mu_body, v->mu, v->phi_hk,
                                      v->phi_ka, (double)v->gait, v->gait_time_constant, v->steer,
                                      v->transition_coupling, s->limb_boost};
    const double *arg[14];
    double *res[1];
    double k_limb;
    if (!moving && s->p_valid && memcmp(key, s->p_key, sizeof(key)) == 0) return;
    targets(v, s, phase, &k_body);
    k_limb = limb_coupling(v, s, k_body);
    arg[0] = &v->alpha; arg[1] = &v->beta; arg[2] = &v->omega;
    arg[3] = &k_limb;                   /* the limb layer too: the knees follow their hips through the change */
    arg[4] = &v->mu_body; arg[5] = &v->mu; arg[6] = &v->phi_hk; arg[7] = &v->phi_ka;
    arg[8] = phase;
    arg[9] = GAIT_ADJACENCY[v->topology][v->gait];
    arg[10] = &duty; arg[11] = &v->gait_time_constant; arg[12] = &k_body; arg[13] = &v->steer;
    res[0] = s->p;
    call(cpg_coefficients, arg, res);
    memcpy(s->p_key, key, sizeof(key));
    s->p_valid = 1;
}

/* Largest |wrap(psi_knee - psi_hip - phi_hk)| and |wrap(psi_ankle - psi_knee - phi_ka)| over the legs: how far
 * the limb layer is from its pattern. */
static double limb_phase_error(const ModelVariables *v, const ModelInternal *s) {
    double worst = 0.0;
    int leg;
    for (leg = 0; leg < 6; leg++) {
        const double hip = atan2(s->z[6 * leg + 1], s->z[6 * leg]);
        const double knee = atan2(s->z[6 * leg + 3], s->z[6 * leg + 2]);
        const double ankle = atan2(s->z[6 * leg + 5], s->z[6 * leg + 4]);
        const double a = fabs(wrap(knee - hip - v->phi_hk)), b = fabs(wrap(ankle - knee - v->phi_ka));
        if (a > worst) worst = a;
        if (b > worst) worst = b;
    }
    return worst;
}

/* Largest |wrap((psi_l - psi_1) - (theta_l - theta_1))| over the hips, against the gait's pattern. */
static double hip_phase_error(const ModelVariables *v, const ModelInternal *s) {
    const double *target = GAIT_HIP_PHASE_RAD[v->gait];
    double first = atan2(s->z[1], s->z[0]), worst = 0.0;
    int leg;
    for (leg = 1; leg < 6; leg++) {
        double psi = atan2(s->z[6 * leg + 1], s->z[6 * leg]);
        double error = fabs(wrap((psi - first) - (target[leg] - target[0])));
        if (error > worst) worst = error;
    }
    return worst;
}

/* The network's shaped signals at state z (before any rate limit). */
static void network_signals(const double *z, double signals[N_JOINTS]) {
    const double *arg[1] = {z};
    double *res[1] = {signals};
    call(cpg_signals, arg, res);
}

/* The rate limit of a gait transition, over one communication step of step_s: while a transition is under way
 * the signals given out move towards the network's by at most transition_rate_limit / |q_gain| per second (so
 * q_ref at most transition_rate_limit); after it, by at most that or the network's own change in the step,
 * whichever is larger, so the lag closes (within a cycle: the signals turn back) and q_ref never moves faster
 * than the limit or the unlimited network. */
static void limit_signal_rate(const ModelVariables *v, ModelInternal *s, const double before[N_JOINTS],
                              int in_transition, double step_s) {
    double after[N_JOINTS];
    int j;
    network_signals(s->z, after);
    for (j = 0; j < N_JOINTS; j++) {
        const double gain = fabs(v->q_gain[j]);
        const double limit = gain > 0.0 ? v->transition_rate_limit * step_s / gain : INFINITY;
        const double most = in_transition ? limit : fmax(limit, fabs(after[j] - before[j]));
        const double given = before[j] + s->signal_gap[j];
        const double change = after[j] - given;
        if (s->signal_gap[j] == 0.0 && !in_transition) continue;       /* no lag: the network's own signals */
        s->signal_gap[j] = fabs(change) <= most ? 0.0 : given + (change > 0.0 ? most : -most) - after[j];
    }
}

/* Whether the signals given out still lag the network's (after a transition). */
static int lagging(const ModelInternal *s) {
    int j;
    for (j = 0; j < N_JOINTS; j++)
        if (s->signal_gap[j] != 0.0) return 1;
    return 0;
}

fmi3Status model_update_outputs(Instance *inst) {
    ModelVariables *v = &inst->data.var;
    ModelInternal *s = &inst->data.internal;
    int o;
    for (o = 0; o < N_NETWORK_STATES / 2; o++) {
        v->x[o] = s->z[2 * o];
        v->y[o] = s->z[2 * o + 1];
    }
    v->duty_factor = s->z[N_NETWORK_STATES];
    v->hip_phase_error = hip_phase_error(v, s);
    v->limb_phase_error = limb_phase_error(v, s);
    v->in_transition = s->transition_elapsed >= 0.0;
    network_signals(s->z, v->signals);
    for (o = 0; o < N_JOINTS; o++) {
        v->signals[o] += s->signal_gap[o];
        v->q_ref[o] = v->q_offset[o] + v->q_gain[o] * v->signals[o];
    }
    for (o = 0; o < N_JOINTS; o++) {
        if (!isfinite(v->q_ref[o])) {
            shell_log(inst, fmi3Error, "logStatusError", "computing the outputs: q_ref[%d] is not finite at t = %g s",
                      o, inst->data.time);
            return fmi3Error;
        }
    }
    return fmi3OK;
}

fmi3Status model_exit_initialization(Instance *inst) {
    ModelVariables *v = &inst->data.var;
    ModelInternal *s = &inst->data.internal;
    double duty;
    if (check_parameters(inst, "fmi3ExitInitializationMode") != fmi3OK) return fmi3Error;
    duty = GAIT_DUTY_FACTOR[v->gait];
    memcpy(s->phase_from, GAIT_HIP_PHASE_RAD[v->gait], sizeof(s->phase_from));
    memcpy(s->phase_to, GAIT_HIP_PHASE_RAD[v->gait], sizeof(s->phase_to));
    s->gait_now = v->gait;
    s->transition_elapsed = -1.0;
    s->ease_elapsed = -1.0;
    s->limb_boost = 0.0;
    s->limb_ease_elapsed = -1.0;
    s->limb_locked = 0;
    memset(s->signal_gap, 0, sizeof(s->signal_gap));
    if (v->start_on_pattern) {
        const double *arg[7] = {GAIT_HIP_PHASE_RAD[v->gait], &v->phi_hk, &v->phi_ka, &v->mu_body, &v->mu, &duty,
                                &v->steer};
        double *res[1] = {s->z};
        call(cpg_pattern, arg, res);
    } else {
        memcpy(s->z, v->state_start, sizeof(v->state_start));
        s->z[N_NETWORK_STATES] = duty;
    }
    s->p_valid = 0;
    update_coefficients(inst);
    if (model_update_outputs(inst) != fmi3OK) return fmi3Error;
    shell_log(inst, fmi3OK, "logEvents", "initialized on gait %s (%s)", GAIT_NAMES[v->gait],
              v->start_on_pattern ? "on its pattern" : "from state_start");
    return fmi3OK;
}

fmi3Status model_do_step(Instance *inst, double step_s) {
    ModelVariables *v = &inst->data.var;
    ModelInternal *s = &inst->data.internal;
    long n, i, n_sub;
    double h, z_next[N_STEP_STATES], signals_before[N_JOINTS];
    int in_transition, limiting;
    if (check_parameters(inst, "fmi3DoStep") != fmi3OK) return fmi3Error;
    if (v->gait != s->gait_now) start_transition(inst);
    in_transition = s->transition_elapsed >= 0.0;
    limiting = in_transition || lagging(s);   /* otherwise the outputs are the network's: nothing to compute */
    if (limiting) network_signals(s->z, signals_before);
    n_sub = (long)ceil(step_s / v->integrator_step - 1e-9);
    if (n_sub < 1) n_sub = 1;
    h = step_s / (double)n_sub;
    for (i = 0; i < n_sub; i++) {
        const double *arg[3] = {s->z, s->p, &h};
        double *res[1] = {z_next};
        update_coefficients(inst);          /* every sub-step while a transition moves the targets */
        call(cpg_step, arg, res);
        memcpy(s->z, z_next, sizeof(z_next));
        if (s->transition_elapsed >= 0.0) advance_transition(v, s, h);
        advance_limb_relock(v, s, h);
    }
    if (limiting) limit_signal_rate(v, s, signals_before, in_transition, step_s);  /* transitions start at a step's start */
    for (n = 0; n < N_STEP_STATES; n++) {
        if (!isfinite(s->z[n])) {
            shell_log(inst, fmi3Error, "logStatusError", "fmi3DoStep: state %ld is not finite at t = %g s",
                      n, inst->data.time + step_s);
            return fmi3Error;
        }
    }
    return fmi3OK;
}
