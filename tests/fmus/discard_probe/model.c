/* Test FMU for the master's rollback: x' = u, and any step longer than max_step is discarded
 * (as a variable-step FMU would refuse a step it cannot take accurately). */
#include "fmi3_shell.h"

fmi3Status model_update_outputs(Instance *inst) { (void)inst; return fmi3OK; }

fmi3Status model_exit_initialization(Instance *inst) {
    inst->data.var.x = inst->data.var.x_start;
    return fmi3OK;
}

fmi3Status model_do_step(Instance *inst, double step_s) {
    ModelVariables *v = &inst->data.var;
    if (step_s > v->max_step * (1.0 + 1e-12)) {
        shell_log(inst, fmi3Discard, "logStatusDiscard", "fmi3DoStep: step %g s is longer than max_step = %g s",
                  step_s, v->max_step);
        return fmi3Discard;
    }
    v->x += v->u * step_s;
    return fmi3OK;
}
