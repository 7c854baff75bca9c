/* Leg-mapping FMU: the outputs from the CasADi-generated mappings (legs_casadi.c); no state of its own.
 * The equations are in equations.py; this file only moves numbers and refuses targets out of reach. */
#include <math.h>

#include "fmi3_shell.h"
#include "legs_casadi.h"
#include "legs_layout.h"

#define N_Q ((int)(sizeof(((ModelVariables *)0)->q_ref) / sizeof(double)))
#define N_FEET ((int)(sizeof(((ModelVariables *)0)->reach_margin) / sizeof(double)))

static const char *const JOINT_KINDS[3] = {"hip", "knee", "ankle"};

static fmi3Status check_parameters(Instance *inst, const char *where) {
    const ModelVariables *v = &inst->data.var;
    if (v->mapping < 0 || v->mapping >= N_MAPPINGS || !(v->half_stroke >= 0.0) || !(v->lift >= 0.0)) {
        shell_log(inst, fmi3Error, "logStatusError",
                  "%s: mapping must be 0 (joint) or 1 (cartesian), half_stroke and lift >= 0", where);
        return fmi3Error;
    }
    return fmi3OK;
}

fmi3Status model_update_outputs(Instance *inst) {
    ModelVariables *v = &inst->data.var;
    casadi_int iw[CASADI_SZ_IW + 1];
    double w[CASADI_SZ_W + 1];
    double *res[3] = {v->q_ref, v->foot_target, v->reach_margin};
    int i;
    for (i = 0; i < N_Q; i++) {
        if (!isfinite(v->signals[i])) {
            shell_log(inst, fmi3Error, "logStatusError", "signals[%d] is not finite at t = %g s", i,
                      inst->data.time);
            return fmi3Error;
        }
    }
    if (v->mapping == 1) {
        const double *arg[3] = {v->signals, &v->half_stroke, &v->lift};
        legs_cartesian(arg, res, iw, w, 0);
        for (i = 0; i < N_FEET; i++) {
            if (v->reach_margin[i] < 0.0) {
                shell_log(inst, fmi3Error, "logStatusError",
                          "t = %g s: leg %d's foot target (%g, %g, %g) m is out of reach by %.3f mm",
                          inst->data.time, i + 1, v->foot_target[3 * i], v->foot_target[3 * i + 1],
                          v->foot_target[3 * i + 2], -1000.0 * v->reach_margin[i]);
                return fmi3Error;
            }
        }
    } else {
        const double *arg[3] = {v->signals, v->q_offset, v->q_gain};
        legs_joint(arg, res, iw, w, 0);
    }
    for (i = 0; i < N_Q; i++) {          /* either mapping; NaN fails the test too */
        if (!(fabs(v->q_ref[i]) <= JOINT_LIMIT_RAD)) {
            shell_log(inst, fmi3Error, "logStatusError",
                      "t = %g s: leg%d_%s: the %s mapping asks for %.3f rad, beyond the servo's +-%g rad",
                      inst->data.time, i / 3 + 1, JOINT_KINDS[i % 3], v->mapping == 1 ? "cartesian" : "joint",
                      v->q_ref[i], JOINT_LIMIT_RAD);
            return fmi3Error;
        }
    }
    return fmi3OK;
}

fmi3Status model_exit_initialization(Instance *inst) {
    if (check_parameters(inst, "fmi3ExitInitializationMode") != fmi3OK) return fmi3Error;
    return model_update_outputs(inst);
}

fmi3Status model_do_step(Instance *inst, double step_s) {
    (void)step_s;
    return check_parameters(inst, "fmi3DoStep");
}
