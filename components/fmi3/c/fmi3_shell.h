/* Shared FMI 3.0 Co-Simulation shell.
 *
 * A component provides:
 *   - "model_variables.h" (generated from its Python variable table): the struct
 *     ModelVariables, the table MODEL_VARIABLE_INFO[], MODEL_IDENTIFIER, MODEL_TOKEN and
 *     model_variables_set_start();
 *   - "model_internal.h": the POD struct ModelInternal with its private state;
 *   - model_exit_initialization() and model_do_step() (below).
 * Everything else of the FMI 3.0 API lives in fmi3_shell.c, once for all components.
 */
#ifndef FMI3_SHELL_H
#define FMI3_SHELL_H

#include <stddef.h>
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "fmi3Functions.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum { VAR_FLOAT64 = 0, VAR_INT32 = 1, VAR_BOOLEAN = 2 } VariableType;
typedef enum { CAUS_PARAMETER = 0, CAUS_INPUT = 1, CAUS_OUTPUT = 2, CAUS_LOCAL = 3, CAUS_INDEPENDENT = 4 } Causality;
typedef enum { VARY_FIXED = 0, VARY_TUNABLE = 1, VARY_DISCRETE = 2, VARY_CONTINUOUS = 3 } Variability;

typedef struct {
    fmi3ValueReference vr;
    const char *name;
    VariableType type;
    Causality causality;
    Variability variability;
    size_t offset;   /* offsetof(ModelVariables, field) */
    size_t count;    /* number of scalar elements (1 for scalars) */
    bool has_min;
    double min;
    bool has_max;
    double max;
} VariableInfo;

#include "model_variables.h"
#include "model_internal.h"

/* The whole restorable state of an instance: copied by get/set FMU state. */
typedef struct {
    ModelVariables var;
    ModelInternal internal;
    double time;
    bool outputs_stale;   /* outputs not yet computed for the current state (done on the next get) */
} ModelData;

/* The FMI 3.0 Co-Simulation states this shell has, as bits: each FMI function checks the mask of the
 * states it is allowed in (MASK_<function> in fmi3_shell.c), as in the FMI 3.0 state machine. */
typedef enum {
    MODE_INSTANTIATED = 1 << 0,
    MODE_INITIALIZATION = 1 << 1,
    MODE_STEP = 1 << 2,
    MODE_TERMINATED = 1 << 3,
    MODE_ERROR = 1 << 4
} InstanceMode;

typedef struct {
    ModelData data;
    char *instance_name;
    char *resource_path;
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log_message;
    bool logging_on;
    InstanceMode mode;
    /* Component-owned objects that are not part of the FMU state (e.g. a loaded model); they
     * must not change during a step, so saved states stay valid. */
    void *model_context;
} Instance;

/* Log a message through the importer's callback (printf-style). */
void shell_log(const Instance *inst, fmi3Status status, const char *category, const char *fmt, ...);

/* Implemented by the component. */
/* Set up inst->model_context (may load resources from inst->resource_path); fmi3Error fails
 * the instantiation. Called once, after the start values are set. Optional: the shell's default
 * (a weak definition) sets no context, for a model whose state is all in ModelInternal. */
fmi3Status model_instantiate(Instance *inst);
/* Release inst->model_context. Optional: the default does nothing. */
void model_free_instance(Instance *inst);
/* Validate parameters, compute the initial internal state and the outputs at data.time. */
fmi3Status model_exit_initialization(Instance *inst);
/* Advance from inst->data.time by step_s. Must not change time. The outputs are not computed here: */
fmi3Status model_do_step(Instance *inst, double step_s);
/* Compute the outputs from the state (without changing it); the shell calls it on the first get after
 * a step, so a step whose outputs nobody reads does not pay for them. A status above fmi3Warning is
 * passed on by the getter (and fmi3Error puts the instance in the error state). */
fmi3Status model_update_outputs(Instance *inst);

#ifdef __cplusplus
}
#endif

#endif
