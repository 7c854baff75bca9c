/* Supervisor FMU: the criterion of criterion.py, one communication step per doStep. */
#include <math.h>

#include "fmi3_shell.h"

enum { EASY = 0, CLIMB = 1, SLOW = 2 };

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
    if (v->easy_gait < 0 || v->easy_gait > 2 || v->climb_gait < 0 || v->climb_gait > 2 || v->slow_gait < 0 ||
        v->slow_gait > 2 || !(v->steer_limit >= 0.0 && v->steer_limit <= 0.5)) {
        shell_log(inst, fmi3Error, "logStatusError", "%s: gaits must be 0, 1 or 2 and steer_limit within 0..0.5",
                  where);
        return fmi3Error;
    }
    return fmi3OK;
}

static int gait_of(const ModelVariables *v, int mode) {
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
    v->gait = gait_of(v, s->mode);
    v->filtered_velocity = s->filtered_velocity;
    v->filtered_pitch = s->filtered_pitch;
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
    inst->data.var.steer = 0.0;
    return model_update_outputs(inst);
}

fmi3Status model_do_step(Instance *inst, double step_s) {
    ModelVariables *v = &inst->data.var;
    ModelInternal *s = &inst->data.internal;
    int mode;
    if (check_parameters(inst, "fmi3DoStep") != fmi3OK) return fmi3Error;
    if (!isfinite(v->velocity) || !isfinite(v->rpy[0]) || !isfinite(v->rpy[1]) || !isfinite(v->rpy[2])) {
        shell_log(inst, fmi3Error, "logStatusError", "fmi3DoStep: a non-finite input at t = %g s", inst->data.time);
        return fmi3Error;
    }
    s->filtered_velocity += (1.0 - exp(-step_s / v->velocity_time_constant)) * (v->velocity - s->filtered_velocity);
    s->filtered_pitch += (1.0 - exp(-step_s / v->pitch_time_constant)) * (v->rpy[1] - s->filtered_pitch);
    s->in_mode_s += step_s;
    s->slow_s = (s->filtered_velocity < v->slow_velocity && fabs(s->filtered_pitch) < v->climb_pitch_off)
                ? s->slow_s + step_s : 0.0;
    mode = next_mode(v, s);
    if (mode != s->mode) {
        shell_log(inst, fmi3OK, "logEvents", "t = %g s: mode %d -> %d, gait %d", inst->data.time + step_s, s->mode,
                  mode, gait_of(v, mode));
        s->mode = mode;
        s->in_mode_s = 0.0;
        s->slow_s = 0.0;
    }
    v->steer = 0.0;
    if (v->heading_hold) {
        const double raw = wrap(v->rpy[2] - v->heading_target);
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
