/* Shared FMI 3.0 Co-Simulation shell: the whole API, once for all components.
 * See fmi3_shell.h for what a component provides. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3_shell.h"

#define N_VARIABLES (sizeof(MODEL_VARIABLE_INFO) / sizeof(MODEL_VARIABLE_INFO[0]))

void shell_log(const Instance *inst, fmi3Status status, const char *category, const char *fmt, ...) {
    char message[1024];
    va_list args;
    if (!inst || !inst->log_message) return;
    if (status == fmi3OK && !inst->logging_on) return;
    va_start(args, fmt);
    vsnprintf(message, sizeof(message), fmt, args);
    va_end(args);
    inst->log_message(inst->environment, status, category, message);
}

static char *copy_string(const char *s) {
    char *copy;
    if (!s) return NULL;
    copy = (char *)malloc(strlen(s) + 1);
    if (copy) strcpy(copy, s);
    return copy;
}

static const VariableInfo *find_variable(fmi3ValueReference vr) {
    size_t i;
    for (i = 0; i < N_VARIABLES; i++) {
        if (MODEL_VARIABLE_INFO[i].vr == vr) return &MODEL_VARIABLE_INFO[i];
    }
    return NULL;
}

static fmi3Status fail(Instance *inst, const char *function, const char *fmt, ...) {
    char message[900];
    va_list args;
    va_start(args, fmt);
    vsnprintf(message, sizeof(message), fmt, args);
    va_end(args);
    shell_log(inst, fmi3Error, "logStatusError", "%s: %s", function, message);
    return fmi3Error;
}

/* ---------------------------------------------------------------- allowed states, one mask per function */

#define MODE_ANY (MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_STEP | MODE_TERMINATED | MODE_ERROR)
#define MASK_fmi3SetDebugLogging MODE_ANY
#define MASK_fmi3EnterInitializationMode MODE_INSTANTIATED
#define MASK_fmi3ExitInitializationMode MODE_INITIALIZATION
#define MASK_fmi3Terminate (MODE_INITIALIZATION | MODE_STEP)
#define MASK_fmi3Reset MODE_ANY
#define MASK_GET (MODE_INITIALIZATION | MODE_STEP | MODE_TERMINATED | MODE_ERROR)
#define MASK_SET (MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_STEP)
#define MASK_fmi3GetFloat64 MASK_GET
#define MASK_fmi3GetInt32 MASK_GET
#define MASK_fmi3GetBoolean MASK_GET
#define MASK_fmi3SetFloat64 MASK_SET
#define MASK_fmi3SetInt32 MASK_SET
#define MASK_fmi3SetBoolean MASK_SET
#define MASK_fmi3GetFMUState (MODE_INITIALIZATION | MODE_STEP | MODE_TERMINATED | MODE_ERROR)
#define MASK_fmi3SetFMUState (MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_STEP | MODE_TERMINATED | MODE_ERROR)
#define MASK_fmi3FreeFMUState MODE_ANY
#define MASK_fmi3SerializedFMUStateSize MASK_fmi3GetFMUState
#define MASK_fmi3SerializeFMUState MASK_fmi3GetFMUState
#define MASK_fmi3DeserializeFMUState MASK_fmi3SetFMUState
#define MASK_fmi3DoStep MODE_STEP
/* Functions of interfaces this shell does not implement: they say so in any state. */
#define MASK_UNSUPPORTED MODE_ANY

static const char *mode_name(InstanceMode mode) {
    switch (mode) {
    case MODE_INSTANTIATED: return "instantiated";
    case MODE_INITIALIZATION: return "initialization mode";
    case MODE_STEP: return "step mode";
    case MODE_TERMINATED: return "terminated";
    case MODE_ERROR: return "error (call fmi3Reset)";
    }
    return "unknown";
}

/* Opens every FMI function: the instance, and whether `function` may be called in its state. */
#define BEGIN(function, mask)                                                                   \
    Instance *inst = (Instance *)instance;                                                      \
    if (!inst) return fmi3Error;                                                                \
    if (!(inst->mode & (mask))) {                                                               \
        return fail(inst, function, "not allowed when the instance is %s", mode_name(inst->mode)); \
    }
#define CHECK_INSTANCE(function) BEGIN(#function, MASK_##function)
#define CHECK_UNSUPPORTED(function) BEGIN(function, MASK_UNSUPPORTED)

/* ---------------------------------------------------------------- version, logging */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    CHECK_INSTANCE(fmi3SetDebugLogging)
    (void)nCategories;
    (void)categories;
    inst->logging_on = loggingOn;
    return fmi3OK;
}

/* ---------------------------------------------------------------- life cycle */

static void set_defaults(Instance *inst) {
    memset(&inst->data, 0, sizeof(inst->data));
    model_variables_set_start(&inst->data.var);
    inst->data.time = 0.0;
    inst->mode = MODE_INSTANTIATED;
}

/* Default hooks for a model whose state is all in ModelInternal: weak definitions, so a model that defines its
 * own (the robot's Pinocchio context) replaces them when the library is linked (GCC and Clang, ELF). */
__attribute__((weak)) fmi3Status model_instantiate(Instance *inst) {
    inst->model_context = NULL;
    return fmi3OK;
}

__attribute__((weak)) void model_free_instance(Instance *inst) { (void)inst; }

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible,
                                         fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    Instance *inst;
    (void)visible;
    (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables;
    (void)intermediateUpdate;
    inst = (Instance *)calloc(1, sizeof(Instance));
    if (!inst) return NULL;
    inst->instance_name = copy_string(instanceName ? instanceName : MODEL_IDENTIFIER);
    inst->resource_path = copy_string(resourcePath);
    inst->environment = instanceEnvironment;
    inst->log_message = logMessage;
    inst->logging_on = loggingOn;
    if (!inst->instance_name || (resourcePath && !inst->resource_path)) {
        shell_log(inst, fmi3Error, "logStatusError", "fmi3InstantiateCoSimulation: out of memory");
        goto failed;
    }
    if (!instantiationToken || strcmp(instantiationToken, MODEL_TOKEN) != 0) {
        shell_log(inst, fmi3Error, "logStatusError",
                  "fmi3InstantiateCoSimulation: instantiationToken '%s' does not match '%s' "
                  "(the modelDescription.xml and the binary are from different builds)",
                  instantiationToken ? instantiationToken : "(null)", MODEL_TOKEN);
        goto failed;
    }
    if (eventModeUsed) {
        shell_log(inst, fmi3Error, "logStatusError",
                  "fmi3InstantiateCoSimulation: event mode is not supported by %s", MODEL_IDENTIFIER);
        goto failed;
    }
    set_defaults(inst);
    if (model_instantiate(inst) != fmi3OK) goto failed;
    return inst;

failed: /* the one cleanup path: everything allocated so far, in reverse */
    model_free_instance(inst);
    free(inst->instance_name);
    free(inst->resource_path);
    free(inst);
    return NULL;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible;
    (void)loggingOn;
    if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                               "Model Exchange is not supported: this FMU is Co-Simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible,
                                               fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible;
    (void)loggingOn; (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                               "Scheduled Execution is not supported: this FMU is Co-Simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
    Instance *inst = (Instance *)instance;
    if (!inst) return;
    model_free_instance(inst);
    free(inst->instance_name);
    free(inst->resource_path);
    free(inst);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    CHECK_INSTANCE(fmi3EnterInitializationMode)
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    if (!isfinite(startTime)) return fail(inst, "fmi3EnterInitializationMode", "startTime is not finite");
    inst->data.time = startTime;
    inst->mode = MODE_INITIALIZATION;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    fmi3Status status;
    CHECK_INSTANCE(fmi3ExitInitializationMode)
    status = model_exit_initialization(inst);
    if (status > fmi3Warning) {
        inst->mode = MODE_ERROR;
        return status;
    }
    inst->mode = MODE_STEP;
    return status;
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    CHECK_UNSUPPORTED("fmi3EnterEventMode")
    return fail(inst, "fmi3EnterEventMode", "event mode is not supported");
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    CHECK_INSTANCE(fmi3Terminate)
    inst->mode = MODE_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    CHECK_INSTANCE(fmi3Reset)
    set_defaults(inst);
    return fmi3OK;
}

/* ---------------------------------------------------------------- get / set */

static bool may_set(const Instance *inst, const VariableInfo *v, const char **why) {
    switch (v->causality) {
    case CAUS_OUTPUT: *why = "it is an output"; return false;
    case CAUS_LOCAL: *why = "it is a local variable"; return false;
    case CAUS_INDEPENDENT: *why = "it is the independent variable"; return false;
    case CAUS_INPUT: return true;
    case CAUS_PARAMETER:
        if (inst->mode == MODE_INSTANTIATED || inst->mode == MODE_INITIALIZATION) return true;
        if (v->variability == VARY_TUNABLE && inst->mode == MODE_STEP) return true;
        *why = "it is a fixed parameter and the instance is past initialization";
        return false;
    }
    *why = "unknown causality";
    return false;
}

/* The label of element `element` of `v` for a message: "name" or "name[i]". */
static const char *element_label(const VariableInfo *v, size_t element, char *label, size_t size) {
    if (v->count > 1) snprintf(label, size, "%s[%zu]", v->name, element);
    else snprintf(label, size, "%s", v->name);
    return label;
}

/* Whether `value` may be set as element `element` of `v` (finite, within min and max); the label is only
 * formatted for the message of a value that is refused (this runs for every element of every set). */
static fmi3Status check_range(Instance *inst, const char *function, const VariableInfo *v, size_t element,
                              double value) {
    char label[160];
    if (v->type == VAR_FLOAT64 && !isfinite(value)) {
        return fail(inst, function, "%s = %g is not finite", element_label(v, element, label, sizeof(label)), value);
    }
    if (v->has_min && value < v->min) {
        return fail(inst, function, "%s = %g is below its minimum %g", element_label(v, element, label, sizeof(label)),
                    value, v->min);
    }
    if (v->has_max && value > v->max) {
        return fail(inst, function, "%s = %g is above its maximum %g", element_label(v, element, label, sizeof(label)),
                    value, v->max);
    }
    return fmi3OK;
}

/* One function body for every supported type: resolve each vr, check type and size, copy. */
#define GETTER(NAME, CTYPE, VTYPE)                                                                \
    fmi3Status NAME(fmi3Instance instance, const fmi3ValueReference vrs[], size_t nvr,            \
                    CTYPE values[], size_t nValues) {                                             \
        size_t i, k = 0;                                                                          \
        CHECK_INSTANCE(NAME)                                                                      \
        if (inst->data.outputs_stale && inst->mode != MODE_ERROR) {                               \
            fmi3Status computed = model_update_outputs(inst);                                     \
            if (computed > fmi3Warning) {                                                         \
                if (computed >= fmi3Error) inst->mode = MODE_ERROR;                               \
                return computed;                                                                  \
            }                                                                                     \
            inst->data.outputs_stale = false;                                                     \
        }                                                                                         \
        for (i = 0; i < nvr; i++) {                                                               \
            const VariableInfo *v = find_variable(vrs[i]);                                        \
            const CTYPE *src;                                                                     \
            if (!v || v->type != VTYPE) {                                                         \
                return fail(inst, #NAME, "no variable of this type has value reference %u",       \
                            (unsigned)vrs[i]);                                                    \
            }                                                                                     \
            if (k + v->count > nValues) return fail(inst, #NAME, "nValues = %zu is too small", nValues); \
            if (v->causality == CAUS_INDEPENDENT) {                                               \
                values[k++] = (CTYPE)inst->data.time;                                             \
                continue;                                                                         \
            }                                                                                     \
            src = (const CTYPE *)((const char *)&inst->data.var + v->offset);                     \
            memcpy(&values[k], src, v->count * sizeof(CTYPE));                                    \
            k += v->count;                                                                        \
        }                                                                                         \
        if (k != nValues) return fail(inst, #NAME, "nValues = %zu but the variables hold %zu", nValues, k); \
        return fmi3OK;                                                                            \
    }

#define SETTER(NAME, CTYPE, VTYPE)                                                                \
    fmi3Status NAME(fmi3Instance instance, const fmi3ValueReference vrs[], size_t nvr,            \
                    const CTYPE values[], size_t nValues) {                                       \
        size_t i, j, k = 0;                                                                       \
        const char *why = "";                                                                     \
        CHECK_INSTANCE(NAME)                                                                      \
        for (i = 0; i < nvr; i++) {                                                               \
            const VariableInfo *v = find_variable(vrs[i]);                                        \
            if (!v || v->type != VTYPE) {                                                         \
                return fail(inst, #NAME, "no variable of this type has value reference %u",       \
                            (unsigned)vrs[i]);                                                    \
            }                                                                                     \
            if (!may_set(inst, v, &why)) return fail(inst, #NAME, "cannot set %s: %s", v->name, why); \
            if (k + v->count > nValues) return fail(inst, #NAME, "nValues = %zu is too small", nValues); \
            for (j = 0; j < v->count; j++) {                                                      \
                if (check_range(inst, #NAME, v, j, (double)values[k + j]) != fmi3OK) return fmi3Error; \
            }                                                                                     \
            k += v->count;                                                                        \
        }                                                                                         \
        if (k != nValues) return fail(inst, #NAME, "nValues = %zu but the variables hold %zu", nValues, k); \
        for (i = 0, k = 0; i < nvr; i++) { /* all checked: now write */                           \
            const VariableInfo *v = find_variable(vrs[i]);                                        \
            memcpy((char *)&inst->data.var + v->offset, &values[k], v->count * sizeof(CTYPE));    \
            k += v->count;                                                                        \
        }                                                                                         \
        return fmi3OK;                                                                            \
    }

GETTER(fmi3GetFloat64, fmi3Float64, VAR_FLOAT64)
GETTER(fmi3GetInt32, fmi3Int32, VAR_INT32)
GETTER(fmi3GetBoolean, fmi3Boolean, VAR_BOOLEAN)
SETTER(fmi3SetFloat64, fmi3Float64, VAR_FLOAT64)
SETTER(fmi3SetInt32, fmi3Int32, VAR_INT32)
SETTER(fmi3SetBoolean, fmi3Boolean, VAR_BOOLEAN)

/* Types this shell does not use: every call names the variable-type problem. */
#define NO_GETTER(NAME, CTYPE)                                                                   \
    fmi3Status NAME(fmi3Instance instance, const fmi3ValueReference vrs[], size_t nvr,           \
                    CTYPE values[], size_t nValues) {                                            \
        CHECK_UNSUPPORTED(#NAME)                                                                 \
        (void)vrs; (void)values; (void)nValues;                                                  \
        if (nvr == 0) return fmi3OK;                                                             \
        return fail(inst, #NAME, "%s has no variables of this type", MODEL_IDENTIFIER);          \
    }
#define NO_SETTER(NAME, CTYPE)                                                                   \
    fmi3Status NAME(fmi3Instance instance, const fmi3ValueReference vrs[], size_t nvr,           \
                    const CTYPE values[], size_t nValues) {                                      \
        CHECK_UNSUPPORTED(#NAME)                                                                 \
        (void)vrs; (void)values; (void)nValues;                                                  \
        if (nvr == 0) return fmi3OK;                                                             \
        return fail(inst, #NAME, "%s has no variables of this type", MODEL_IDENTIFIER);          \
    }

NO_GETTER(fmi3GetFloat32, fmi3Float32)
NO_GETTER(fmi3GetInt8, fmi3Int8)
NO_GETTER(fmi3GetUInt8, fmi3UInt8)
NO_GETTER(fmi3GetInt16, fmi3Int16)
NO_GETTER(fmi3GetUInt16, fmi3UInt16)
NO_GETTER(fmi3GetUInt32, fmi3UInt32)
NO_GETTER(fmi3GetInt64, fmi3Int64)
NO_GETTER(fmi3GetUInt64, fmi3UInt64)
NO_GETTER(fmi3GetString, fmi3String)
NO_SETTER(fmi3SetFloat32, fmi3Float32)
NO_SETTER(fmi3SetInt8, fmi3Int8)
NO_SETTER(fmi3SetUInt8, fmi3UInt8)
NO_SETTER(fmi3SetInt16, fmi3Int16)
NO_SETTER(fmi3SetUInt16, fmi3UInt16)
NO_SETTER(fmi3SetUInt32, fmi3UInt32)
NO_SETTER(fmi3SetInt64, fmi3Int64)
NO_SETTER(fmi3SetUInt64, fmi3UInt64)
NO_SETTER(fmi3SetString, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vrs[], size_t nvr,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    CHECK_UNSUPPORTED("fmi3GetBinary")
    (void)vrs; (void)valueSizes; (void)values; (void)nValues;
    if (nvr == 0) return fmi3OK;
    return fail(inst, "fmi3GetBinary", "%s has no Binary variables", MODEL_IDENTIFIER);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vrs[], size_t nvr,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    CHECK_UNSUPPORTED("fmi3SetBinary")
    (void)vrs; (void)valueSizes; (void)values; (void)nValues;
    if (nvr == 0) return fmi3OK;
    return fail(inst, "fmi3SetBinary", "%s has no Binary variables", MODEL_IDENTIFIER);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vrs[], size_t nvr,
                        fmi3Clock values[]) {
    CHECK_UNSUPPORTED("fmi3GetClock")
    (void)vrs; (void)values;
    if (nvr == 0) return fmi3OK;
    return fail(inst, "fmi3GetClock", "%s has no clocks", MODEL_IDENTIFIER);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vrs[], size_t nvr,
                        const fmi3Clock values[]) {
    CHECK_UNSUPPORTED("fmi3SetClock")
    (void)vrs; (void)values;
    if (nvr == 0) return fmi3OK;
    return fail(inst, "fmi3SetClock", "%s has no clocks", MODEL_IDENTIFIER);
}

/* ---------------------------------------------------------------- dependencies, derivatives */

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    CHECK_UNSUPPORTED("fmi3GetNumberOfVariableDependencies")
    (void)valueReference; (void)nDependencies;
    return fail(inst, "fmi3GetNumberOfVariableDependencies", "not supported");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[], size_t nDependencies) {
    CHECK_UNSUPPORTED("fmi3GetVariableDependencies")
    (void)dependent; (void)elementIndicesOfDependent; (void)independents;
    (void)elementIndicesOfIndependents; (void)dependencyKinds; (void)nDependencies;
    return fail(inst, "fmi3GetVariableDependencies", "not supported");
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
                                        const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
                                        size_t nSensitivity) {
    CHECK_UNSUPPORTED("fmi3GetDirectionalDerivative")
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
    (void)sensitivity; (void)nSensitivity;
    return fail(inst, "fmi3GetDirectionalDerivative", "not supported");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
                                    const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
                                    size_t nSensitivity) {
    CHECK_UNSUPPORTED("fmi3GetAdjointDerivative")
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
    (void)sensitivity; (void)nSensitivity;
    return fail(inst, "fmi3GetAdjointDerivative", "not supported");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vrs[], size_t nvr,
                                    const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues) {
    CHECK_UNSUPPORTED("fmi3GetOutputDerivatives")
    (void)vrs; (void)nvr; (void)orders; (void)values; (void)nValues;
    return fail(inst, "fmi3GetOutputDerivatives", "not supported (maxOutputDerivativeOrder = 0)");
}

/* ---------------------------------------------------------------- FMU state */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    ModelData *copy;
    CHECK_INSTANCE(fmi3GetFMUState)
    if (!FMUState) return fail(inst, "fmi3GetFMUState", "FMUState is NULL");
    copy = (ModelData *)(*FMUState ? *FMUState : malloc(sizeof(ModelData)));
    if (!copy) return fail(inst, "fmi3GetFMUState", "out of memory");
    memcpy(copy, &inst->data, sizeof(ModelData));
    *FMUState = copy;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    CHECK_INSTANCE(fmi3SetFMUState)
    if (!FMUState) return fail(inst, "fmi3SetFMUState", "FMUState is NULL");
    memcpy(&inst->data, FMUState, sizeof(ModelData));
    /* a state saved after initialization is a step-mode state, whatever the instance was in before */
    if (inst->mode != MODE_INSTANTIATED) inst->mode = MODE_STEP;
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    CHECK_INSTANCE(fmi3FreeFMUState)
    if (FMUState && *FMUState) {
        free(*FMUState);
        *FMUState = NULL;
    }
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    CHECK_INSTANCE(fmi3SerializedFMUStateSize)
    (void)FMUState;
    *size = sizeof(ModelData);
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size) {
    CHECK_INSTANCE(fmi3SerializeFMUState)
    if (!FMUState) return fail(inst, "fmi3SerializeFMUState", "FMUState is NULL");
    if (size != sizeof(ModelData)) {
        return fail(inst, "fmi3SerializeFMUState", "size %zu, expected %zu", size, sizeof(ModelData));
    }
    memcpy(serializedState, FMUState, sizeof(ModelData));
    return fmi3OK;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    ModelData *copy;
    CHECK_INSTANCE(fmi3DeserializeFMUState)
    if (size != sizeof(ModelData)) {
        return fail(inst, "fmi3DeserializeFMUState", "size %zu, expected %zu (state from another build?)",
                    size, sizeof(ModelData));
    }
    copy = (ModelData *)(*FMUState ? *FMUState : malloc(sizeof(ModelData)));
    if (!copy) return fail(inst, "fmi3DeserializeFMUState", "out of memory");
    memcpy(copy, serializedState, sizeof(ModelData));
    *FMUState = copy;
    return fmi3OK;
}

/* ---------------------------------------------------------------- co-simulation */

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    CHECK_UNSUPPORTED("fmi3EnterStepMode")
    return fail(inst, "fmi3EnterStepMode", "only used with event mode, which is not supported");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    fmi3Status status;
    ModelData before;
    CHECK_INSTANCE(fmi3DoStep)
    (void)noSetFMUStatePriorToCurrentPoint;
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    if (lastSuccessfulTime) *lastSuccessfulTime = inst->data.time;
    if (!(communicationStepSize > 0.0) || !isfinite(communicationStepSize)) {
        return fail(inst, "fmi3DoStep", "communicationStepSize = %g must be positive", communicationStepSize);
    }
    if (fabs(currentCommunicationPoint - inst->data.time) > 1e-9 * (1.0 + fabs(inst->data.time))) {
        return fail(inst, "fmi3DoStep", "currentCommunicationPoint = %.17g but the FMU is at t = %.17g",
                    currentCommunicationPoint, inst->data.time);
    }
    memcpy(&before, &inst->data, sizeof(ModelData));
    status = model_do_step(inst, communicationStepSize);
    if (status == fmi3Discard) {
        /* The step is not taken: the FMU stays at the last good state, so the importer may retry. */
        memcpy(&inst->data, &before, sizeof(ModelData));
        if (lastSuccessfulTime) *lastSuccessfulTime = inst->data.time;
        return fmi3Discard;
    }
    if (status > fmi3Discard) {
        inst->mode = MODE_ERROR;
        return status;
    }
    inst->data.time = currentCommunicationPoint + communicationStepSize;
    inst->data.outputs_stale = true;
    if (lastSuccessfulTime) *lastSuccessfulTime = inst->data.time;
    return status;
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    CHECK_UNSUPPORTED("fmi3ActivateModelPartition")
    (void)clockReference; (void)activationTime;
    return fail(inst, "fmi3ActivateModelPartition", "Scheduled Execution is not supported");
}

/* ---------------------------------------------------------------- configuration, clocks, ME: unsupported */

#define UNSUPPORTED0(NAME)                                                 \
    fmi3Status NAME(fmi3Instance instance) {                               \
        CHECK_UNSUPPORTED(#NAME)                                           \
        return fail(inst, #NAME, "not supported by a Co-Simulation-only FMU"); \
    }

UNSUPPORTED0(fmi3EnterConfigurationMode)
UNSUPPORTED0(fmi3ExitConfigurationMode)
UNSUPPORTED0(fmi3EvaluateDiscreteStates)
UNSUPPORTED0(fmi3EnterContinuousTimeMode)

#define UNSUPPORTED_INTERVAL(NAME, ...)                                    \
    fmi3Status NAME(fmi3Instance instance, const fmi3ValueReference vrs[], size_t nvr, __VA_ARGS__) { \
        CHECK_UNSUPPORTED(#NAME)                                           \
        (void)vrs; (void)nvr;                                              \
        return fail(inst, #NAME, "clocks are not supported");              \
    }

UNSUPPORTED_INTERVAL(fmi3GetIntervalDecimal, fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[])
UNSUPPORTED_INTERVAL(fmi3GetIntervalFraction, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                     fmi3IntervalQualifier qualifiers[])
UNSUPPORTED_INTERVAL(fmi3GetShiftDecimal, fmi3Float64 shifts[])
UNSUPPORTED_INTERVAL(fmi3GetShiftFraction, fmi3UInt64 counters[], fmi3UInt64 resolutions[])
UNSUPPORTED_INTERVAL(fmi3SetIntervalDecimal, const fmi3Float64 intervals[])
UNSUPPORTED_INTERVAL(fmi3SetIntervalFraction, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
UNSUPPORTED_INTERVAL(fmi3SetShiftDecimal, const fmi3Float64 shifts[])
UNSUPPORTED_INTERVAL(fmi3SetShiftFraction, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime) {
    CHECK_UNSUPPORTED("fmi3UpdateDiscreteStates")
    (void)discreteStatesNeedUpdate; (void)terminateSimulation; (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged; (void)nextEventTimeDefined; (void)nextEventTime;
    return fail(inst, "fmi3UpdateDiscreteStates", "event mode is not supported");
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    CHECK_UNSUPPORTED("fmi3CompletedIntegratorStep")
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    return fail(inst, "fmi3CompletedIntegratorStep", "Model Exchange is not supported");
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    CHECK_UNSUPPORTED("fmi3SetTime")
    (void)time;
    return fail(inst, "fmi3SetTime", "Model Exchange is not supported");
}

#define UNSUPPORTED_ME_ARRAY(NAME, QUAL)                                            \
    fmi3Status NAME(fmi3Instance instance, QUAL fmi3Float64 values[], size_t n) {   \
        CHECK_UNSUPPORTED(#NAME)                                                    \
        (void)values; (void)n;                                                      \
        return fail(inst, #NAME, "Model Exchange is not supported");                \
    }

UNSUPPORTED_ME_ARRAY(fmi3SetContinuousStates, const)
UNSUPPORTED_ME_ARRAY(fmi3GetContinuousStateDerivatives, )
UNSUPPORTED_ME_ARRAY(fmi3GetEventIndicators, )
UNSUPPORTED_ME_ARRAY(fmi3GetContinuousStates, )
UNSUPPORTED_ME_ARRAY(fmi3GetNominalsOfContinuousStates, )

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    CHECK_UNSUPPORTED("fmi3GetNumberOfEventIndicators")
    if (nEventIndicators) *nEventIndicators = 0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    CHECK_UNSUPPORTED("fmi3GetNumberOfContinuousStates")
    if (nContinuousStates) *nContinuousStates = 0;
    return fmi3OK;
}
