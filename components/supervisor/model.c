/* Supervisor FMU: the criterion of criterion.py, one communication step per doStep. */
#include <math.h>

#include "fmi3_shell.h"

enum { EASY = 0, CLIMB = 1, SLOW = 2, EXPECTED = 3, FALLBACK = 4 };
enum { INCLINE = 0, PERFORMANCE = 1 };

static double wrap(double angle) { return atan2(sin(angle), cos(angle)); }
static double clamp(double x, double limit) { return x > limit ? limit : (x < -limit ? -limit : x); }

static fmi3Status check_parameters(Instance *inst, const char *where) {
    const ModelVariables *v = &inst->data.var;
    if (!(v->velocity_time_constant > 0.0) || !(v->pitch_time_constant > 0.0) || !(v->yaw_time_constant > 0.0)) {
        shell_log(inst, fmi3Error, "logStatusError", "%s: the filters' time constants must be positive", where);
        return fmi3Error;
    }
    if (!(v->climb_pitch_off < v->climb_pitch_on)) {
        shell_log(inst, fmi3Error, "logStatusError",
                  "%s: climb_pitch_off (%g) must be below climb_pitch_on (%g) (the hysteresis)", where,
                  v->climb_pitch_off, v->climb_pitch_on);
        return fmi3Error;
    }
    if (v->easy_gait < 0 || v->easy_gait >= N_GAITS || v->climb_gait < 0 || v->climb_gait >= N_GAITS ||
        v->slow_gait < 0 || v->slow_gait >= N_GAITS || !(v->steer_limit >= 0.0 && v->steer_limit <= 0.5)) {
        shell_log(inst, fmi3Error, "logStatusError", "%s: gaits must be 0 to %d and steer_limit within 0..0.5",
                  where, N_GAITS - 1);
        return fmi3Error;
    }
    if (v->criterion != INCLINE && v->criterion != PERFORMANCE) {
        shell_log(inst, fmi3Error, "logStatusError", "%s: criterion must be 0 (incline) or 1 (performance), not %d",
                  where, (int)v->criterion);
        return fmi3Error;
    }
    for (int k = 1; k < N_INCLINES; ++k) {
        if (!(v->incline_grid[k] > v->incline_grid[k - 1])) {
            shell_log(inst, fmi3Error, "logStatusError", "%s: incline_grid must increase (entry %d: %g after %g)",
                      where, k, v->incline_grid[k], v->incline_grid[k - 1]);
            return fmi3Error;
        }
    }
    for (int k = 0; k < N_GAITS * N_INCLINES; ++k) {
        if (!(v->expected_velocity[k] >= 0.0) || !isfinite(v->expected_velocity[k])) {
            shell_log(inst, fmi3Error, "logStatusError", "%s: expected_velocity[%d] = %g (must be finite, >= 0)",
                      where, k, v->expected_velocity[k]);
            return fmi3Error;
        }
    }
    if (!(v->line_lookahead > 0.0) || !(v->line_integral_gain >= 0.0) || !(v->retry_distance > 0.0)) {
        shell_log(inst, fmi3Error, "logStatusError",
                  "%s: line_lookahead and retry_distance must be positive, line_integral_gain >= 0", where);
        return fmi3Error;
    }
    if (!(v->stall_fraction >= 0.0 && v->stall_fraction < 1.0) || !(v->switch_margin >= 0.0)) {
        shell_log(inst, fmi3Error, "logStatusError", "%s: stall_fraction must be within 0..1 and switch_margin >= 0",
                  where);
        return fmi3Error;
    }
    return fmi3OK;
}

/* The table's velocity of `gait` at `incline` (criterion.expected_velocity, the same arithmetic). */
static double expected_velocity(const ModelVariables *v, int gait, double incline) {
    const double *grid = v->incline_grid, *table = v->expected_velocity + gait * N_INCLINES;
    if (incline <= grid[0]) return table[0];
    for (int k = 1; k < N_INCLINES; ++k) {
        if (incline <= grid[k]) {
            const double w = (incline - grid[k - 1]) / (grid[k] - grid[k - 1]);
            return table[k - 1] + w * (table[k] - table[k - 1]);
        }
    }
    return table[N_INCLINES - 1];
}

/* The allowed gait of the highest expected velocity above 0 (the first on a tie), else `fallback`. */
static int best_gait(const double *expected, const int *allowed, int fallback) {
    int best = -1;
    for (int g = 0; g < N_GAITS; ++g)
        if (allowed[g] && expected[g] > 0.0 && (best < 0 || expected[g] > expected[best])) best = g;
    return best < 0 ? fallback : best;
}

/* The table's best gait on the level: where the performance criterion starts (criterion.start_gait). */
static int start_gait(const ModelVariables *v) {
    double expected[N_GAITS];
    int all[N_GAITS];
    for (int g = 0; g < N_GAITS; ++g) all[g] = 1;
    for (int g = 0; g < N_GAITS; ++g) expected[g] = expected_velocity(v, g, 0.0);
    return best_gait(expected, all, 0);
}

/* The performance criterion's decision for this step, after the filters (criterion.performance_step). */
static void performance_step(const ModelVariables *v, ModelInternal *s, double step_s) {
    double expected[N_GAITS];
    int unmarked[N_GAITS], chosen;
    for (int g = 0; g < N_GAITS; ++g) {
        expected[g] = expected_velocity(v, g, -s->filtered_pitch);
        if (s->failed_s[g] > 0.0) {         /* a mark runs out with time or with the distance walked */
            const double advance = (s->filtered_velocity > 0.0 ? s->filtered_velocity : 0.0) * step_s;
            s->failed_s[g] = s->failed_s[g] - step_s > 0.0 ? s->failed_s[g] - step_s : 0.0;
            s->failed_m[g] = s->failed_m[g] - advance > 0.0 ? s->failed_m[g] - advance : 0.0;
            if (s->failed_m[g] <= 0.0) s->failed_s[g] = 0.0;
        }
    }
    if (s->gait < 0) s->gait = start_gait(v);     /* criterion switched to performance while running */
    if (s->in_mode_s < v->min_dwell) {
        s->slow_s = 0.0;
        return;
    }
    s->slow_s = s->filtered_velocity < v->stall_fraction * expected[s->gait] ? s->slow_s + step_s : 0.0;
    for (int g = 0; g < N_GAITS; ++g) unmarked[g] = s->failed_s[g] <= 0.0;
    if (s->slow_s >= v->slow_dwell) {
        int others[N_GAITS];
        s->failed_s[s->gait] = v->slow_retry;
        s->failed_m[s->gait] = v->retry_distance;
        for (int g = 0; g < N_GAITS; ++g) others[g] = unmarked[g] && g != s->gait;
        chosen = best_gait(expected, others, s->gait);
    } else {
        chosen = best_gait(expected, unmarked, s->gait);
        if (expected[chosen] <= (1.0 + v->switch_margin) * expected[s->gait]) chosen = s->gait;
    }
    if (chosen != s->gait) {
        s->gait = chosen;
        s->in_mode_s = 0.0;
        s->slow_s = 0.0;
    }
}

/* The heading the hold steers to (criterion.heading_to_hold). */
static double heading_to_hold(const ModelVariables *v, ModelInternal *s, double step_s) {
    const double along = v->heading_target, max_crab = 3.14159265358979323846 / 4.0;
    double ratio, crab;
    if (!v->line_follow) return along;
    s->cross_track_m = -v->position[0] * sin(along) + (v->position[1] - v->line_offset) * cos(along);
    ratio = s->cross_track_m / v->line_lookahead;
    crab = s->crab_rad + v->line_integral_gain * ratio * step_s;
    s->crab_rad = crab > max_crab ? max_crab : (crab < -max_crab ? -max_crab : crab);
    return along - atan(ratio) - s->crab_rad;
}

static int gait_of(const ModelVariables *v, const ModelInternal *s, int mode) {
    if (v->criterion == PERFORMANCE) return s->gait;
    return mode == CLIMB ? (int)v->climb_gait : (mode == SLOW ? (int)v->slow_gait : (int)v->easy_gait);
}

/* The mode after this step's filtered values (criterion.next_mode). */
static int next_mode(const ModelVariables *v, const ModelInternal *s) {
    const double inclined = fabs(s->filtered_pitch);
    if (s->in_mode_s < v->min_dwell) return s->mode;
    if (s->mode != CLIMB && inclined > v->climb_pitch_on) return CLIMB;
    if (s->mode == CLIMB) return inclined < v->climb_pitch_off ? EASY : CLIMB;
    if (s->mode == EASY && s->slow_s >= v->slow_dwell) return SLOW;
    if (s->mode == SLOW && s->in_mode_s >= v->slow_retry) return EASY;
    return s->mode;
}

fmi3Status model_update_outputs(Instance *inst) {
    ModelVariables *v = &inst->data.var;
    const ModelInternal *s = &inst->data.internal;
    v->mode = s->mode;
    v->gait = gait_of(v, s, s->mode);
    v->filtered_velocity = s->filtered_velocity;
    v->filtered_pitch = s->filtered_pitch;
    v->cross_track = s->cross_track_m;
    return fmi3OK;
}

fmi3Status model_exit_initialization(Instance *inst) {
    ModelInternal *s = &inst->data.internal;
    if (check_parameters(inst, "fmi3ExitInitializationMode") != fmi3OK) return fmi3Error;
    s->filtered_velocity = 0.0;
    s->filtered_pitch = 0.0;
    s->mode = EASY;
    s->in_mode_s = 0.0;
    s->slow_s = 0.0;
    s->heading_integral = 0.0;
    s->filtered_heading_error = 0.0;
    s->gait = -1;
    for (int g = 0; g < N_GAITS; ++g) s->failed_s[g] = s->failed_m[g] = 0.0;
    s->last_gait = -1;
    s->crab_rad = 0.0;
    s->cross_track_m = 0.0;
    if (inst->data.var.criterion == PERFORMANCE) {
        s->mode = EXPECTED;
        s->gait = start_gait(&inst->data.var);
    }
    inst->data.var.steer = 0.0;
    return model_update_outputs(inst);
}

fmi3Status model_do_step(Instance *inst, double step_s) {
    ModelVariables *v = &inst->data.var;
    ModelInternal *s = &inst->data.internal;
    int mode;
    if (check_parameters(inst, "fmi3DoStep") != fmi3OK) return fmi3Error;
    if (!isfinite(v->velocity) || !isfinite(v->rpy[0]) || !isfinite(v->rpy[1]) || !isfinite(v->rpy[2]) ||
        !isfinite(v->position[0]) || !isfinite(v->position[1])) {
        shell_log(inst, fmi3Error, "logStatusError", "fmi3DoStep: a non-finite input at t = %g s", inst->data.time);
        return fmi3Error;
    }
    s->filtered_velocity += (1.0 - exp(-step_s / v->velocity_time_constant)) * (v->velocity - s->filtered_velocity);
    s->filtered_pitch += (1.0 - exp(-step_s / v->pitch_time_constant)) * (v->rpy[1] - s->filtered_pitch);
    s->in_mode_s += step_s;
    if (v->criterion == PERFORMANCE) {
        const int before = s->gait;
        int marked = 0;
        performance_step(v, s, step_s);
        for (int g = 0; g < N_GAITS; ++g) marked |= s->failed_s[g] > 0.0;
        s->mode = marked ? FALLBACK : EXPECTED;
        if (s->gait != before && before >= 0)
            shell_log(inst, fmi3OK, "logEvents", "t = %g s: gait %d -> %d (mode %d)", inst->data.time + step_s,
                      before, s->gait, s->mode);
    } else {
        s->slow_s = (s->filtered_velocity < v->slow_velocity && fabs(s->filtered_pitch) < v->climb_pitch_off)
                    ? s->slow_s + step_s : 0.0;
        mode = next_mode(v, s);
        if (mode != s->mode) {
            shell_log(inst, fmi3OK, "logEvents", "t = %g s: mode %d -> %d, gait %d", inst->data.time + step_s,
                      s->mode, mode, gait_of(v, s, mode));
            s->mode = mode;
            s->in_mode_s = 0.0;
            s->slow_s = 0.0;
        }
    }
    {   /* another gait crabs at another angle: the line follower learns it afresh */
        const int gait = gait_of(v, s, s->mode);
        if (gait != s->last_gait) s->crab_rad = 0.0;
        s->last_gait = gait;
    }
    v->steer = 0.0;
    if (v->heading_hold) {
        const double raw = wrap(v->rpy[2] - heading_to_hold(v, s, step_s));
        double error;
        s->filtered_heading_error = wrap(s->filtered_heading_error + (1.0 - exp(-step_s / v->yaw_time_constant)) *
                                         wrap(raw - s->filtered_heading_error));
        error = s->filtered_heading_error;
        const double limit = v->steer_integral_gain > 0.0 ? v->steer_limit / v->steer_integral_gain : 0.0;
        double integral = s->heading_integral + error * step_s;
        s->heading_integral = integral > limit ? limit : (integral < -limit ? -limit : integral);
        v->steer = clamp(-(v->steer_gain * error + v->steer_integral_gain * s->heading_integral), v->steer_limit);
    }
    return fmi3OK;
}
