/* A foreign FMI 3.0 Co-Simulation FMU for the importer's tests: written against the FMI 3.0 headers alone (none
 * of this project's FMU shell), with a variable of every FMI 3.0 value type, a structural parameter `n` that sizes
 * two arrays (set in configuration mode only), a time event inside doStep and an optional discard.
 *
 * Outputs after k communication steps (t = k h, h the step of each doStep):
 *   y_f32 = p_f32 k, y_f64 = p_f64 t + u_f64, y_i8 = p_i8 + k % 20, y_u8 = p_u8 + k % 50, y_i16 = p_i16 - k,
 *   y_u16 = p_u16 + k % 5000, y_i32 = p_i32 + u_i32 + k, y_u32 = p_u32 + k, y_i64 = p_i64 + k, y_u64 = p_u64 + k,
 *   y_bool = (k odd) != p_bool, y_str = "<p_str> <k>", y_bin = p_bin followed by the byte k % 256,
 *   y_enum = 1 + k % 3, y_arr[i] = i t + u_f64 (i < n), y_mat[r][c] = 100 r + c + k (2 x n),
 *   y_event = the number of times t crossed event_time (0 or 1; the crossing happens inside a step);
 *   y_enum = 1 + (p_enum - 1 + k) % 3 (p_enum at k = 0); echo_str, echo_bin, echo_u64, echo_enum, echo_shade = the
 *   inputs u_str, u_bin, u_u64, u_enum, u_shade; y_clocked = k (a clocked variable: read in event mode only).
 *   y_stop = the stop time fmi3EnterInitializationMode was given (-1 if none); a step past it is an error.
 * Strict where FMI 3.0 is: no get in the instantiated state, and String and Binary values are served from a buffer
 * that the FMU's next call overwrites (an importer must copy them before it calls again).
 * A doStep that would end after discard_after (if >= 0) and is longer than min_step returns fmi3Discard. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>

#include "fmi3Functions.h"

#define MAX_N 64
#define MAX_TEXT 96
#define MAX_BYTES 64

typedef enum { INSTANTIATED, CONFIGURATION, INITIALIZATION, STEPPING, TERMINATED } Mode;

typedef struct {
    double time;
    uint64_t n, k;
    float p_f32; double p_f64; int8_t p_i8; uint8_t p_u8; int16_t p_i16; uint16_t p_u16; int32_t p_i32;
    uint32_t p_u32; int64_t p_i64; uint64_t p_u64; bool p_bool; char p_str[MAX_TEXT];
    uint8_t p_bin[MAX_BYTES]; size_t p_bin_size; int64_t p_enum;
    double event_time, discard_after, min_step;
    double u_f64; int32_t u_i32; char u_str[MAX_TEXT]; uint8_t u_bin[MAX_BYTES]; size_t u_bin_size; uint64_t u_u64;
    int64_t u_enum, u_shade;
    float y_f32; double y_f64; int8_t y_i8; uint8_t y_u8; int16_t y_i16; uint16_t y_u16; int32_t y_i32;
    uint32_t y_u32; int64_t y_i64; uint64_t y_u64; bool y_bool; char y_str[MAX_TEXT + 24];
    uint8_t y_bin[MAX_BYTES + 1]; size_t y_bin_size; int64_t y_enum; double y_arr[MAX_N];
    int32_t y_mat[2 * MAX_N]; double y_event; double y_clocked;
    double y_stop;   /* the stop time given to fmi3EnterInitializationMode, or -1 where none was given */
} State;

typedef struct {
    State s;
    Mode mode;
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log;
    const char *name;
    char scratch_text[4][MAX_TEXT + 24];       /* what a String get returns: overwritten by the next call */
    uint8_t scratch_bytes[4][MAX_BYTES + 1];
} Instance;

/* Every call clobbers the String and Binary values the previous get returned (FMI 3.0 allows it). */
static void clobber(Instance *inst) {
    memset(inst->scratch_text, 'X', sizeof(inst->scratch_text));
    memset(inst->scratch_bytes, 0xEE, sizeof(inst->scratch_bytes));
    for (int i = 0; i < 4; i++) inst->scratch_text[i][MAX_TEXT + 23] = '\0';
}

static fmi3Status fail(Instance *inst, const char *message) {
    if (inst->log) inst->log(inst->environment, fmi3Error, "logStatusError", message);
    return fmi3Error;
}

static void outputs(State *s) {
    const uint64_t k = s->k;
    s->y_f32 = s->p_f32 * (float)k;
    s->y_f64 = s->p_f64 * s->time + s->u_f64;
    s->y_i8 = (int8_t)(s->p_i8 + (int8_t)(k % 20));
    s->y_u8 = (uint8_t)(s->p_u8 + k % 50);
    s->y_i16 = (int16_t)(s->p_i16 - (int16_t)(k % 1000));
    s->y_u16 = (uint16_t)(s->p_u16 + k % 5000);
    s->y_i32 = s->p_i32 + s->u_i32 + (int32_t)(k % 1000000);
    s->y_u32 = s->p_u32 + (uint32_t)(k % 1000000);
    s->y_i64 = s->p_i64 + (int64_t)k;
    s->y_u64 = s->p_u64 + k;
    s->y_bool = (k % 2 == 1) != s->p_bool;
    snprintf(s->y_str, sizeof(s->y_str), "%s %llu", s->p_str, (unsigned long long)k);
    memcpy(s->y_bin, s->p_bin, s->p_bin_size);
    s->y_bin[s->p_bin_size] = (uint8_t)(k % 256);
    s->y_bin_size = s->p_bin_size + 1;
    s->y_enum = 1 + (s->p_enum - 1 + (int64_t)(k % 3)) % 3;
    s->y_clocked = (double)k;
    for (uint64_t i = 0; i < s->n; i++) {
        s->y_arr[i] = (double)i * s->time + s->u_f64;
        s->y_mat[i] = (int32_t)(i + k);
        s->y_mat[s->n + i] = (int32_t)(100 + i + k);
    }
}

/* value reference -> where the value lives; `type` a letter per FMI type */
typedef struct { unsigned vr; char type; size_t offset; int array; } Slot;
#define AT(field) offsetof(State, field)
static const Slot SLOTS[] = {
    {0, 'd', AT(time), 0}, {1, 'U', AT(n), 0},
    {10, 'f', AT(p_f32), 0}, {11, 'd', AT(p_f64), 0}, {12, 'b', AT(p_i8), 0}, {13, 'B', AT(p_u8), 0},
    {14, 'h', AT(p_i16), 0}, {15, 'H', AT(p_u16), 0}, {16, 'i', AT(p_i32), 0}, {17, 'I', AT(p_u32), 0},
    {18, 'l', AT(p_i64), 0}, {19, 'U', AT(p_u64), 0}, {20, '?', AT(p_bool), 0}, {21, 's', AT(p_str), 0},
    {22, 'y', AT(p_bin), 0}, {23, 'e', AT(p_enum), 0}, {24, 'd', AT(event_time), 0},
    {25, 'd', AT(discard_after), 0}, {26, 'd', AT(min_step), 0},
    {30, 'd', AT(u_f64), 0}, {31, 'i', AT(u_i32), 0}, {34, 'U', AT(u_u64), 0}, {35, 'e', AT(u_enum), 0},
    {36, 'e', AT(u_shade), 0},
    {40, 'f', AT(y_f32), 0}, {41, 'd', AT(y_f64), 0}, {42, 'b', AT(y_i8), 0}, {43, 'B', AT(y_u8), 0},
    {44, 'h', AT(y_i16), 0}, {45, 'H', AT(y_u16), 0}, {46, 'i', AT(y_i32), 0}, {47, 'I', AT(y_u32), 0},
    {48, 'l', AT(y_i64), 0}, {49, 'U', AT(y_u64), 0}, {50, '?', AT(y_bool), 0}, {51, 's', AT(y_str), 0},
    {52, 'y', AT(y_bin), 0}, {53, 'e', AT(y_enum), 0}, {54, 'd', AT(y_arr), 1}, {55, 'i', AT(y_mat), 2},
    {56, 'd', AT(y_event), 0}, {57, 'U', AT(u_u64), 0}, {58, 'e', AT(u_enum), 0}, {59, 'e', AT(u_shade), 0},
    {61, 'd', AT(y_clocked), 0}, {64, 'd', AT(y_stop), 0},
};

static const Slot *slot(unsigned vr, char type) {
    for (size_t i = 0; i < sizeof(SLOTS) / sizeof(SLOTS[0]); i++) {
        if (SLOTS[i].vr == vr) return SLOTS[i].type == type ? &SLOTS[i] : NULL;
    }
    return NULL;
}

static size_t slot_count(const State *s, const Slot *sl) { return sl->array == 0 ? 1 : (size_t)s->n * sl->array; }

#define NUMERIC(NAME, CTYPE, LETTER)                                                                          \
    fmi3Status fmi3Get##NAME(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, CTYPE values[], \
                             size_t nValues) {                                                            \
        Instance *inst = (Instance *)instance;                                                            \
        size_t k = 0;                                                                                     \
        clobber(inst);                                                                                    \
        if (inst->mode == INSTANTIATED) return fail(inst, "fmi3Get" #NAME ": not in the instantiated state"); \
        for (size_t i = 0; i < nvr; i++) {                                                                \
            const Slot *sl = slot(vr[i], LETTER);                                                         \
            if (!sl) return fail(inst, "fmi3Get" #NAME ": no such variable of this type");                \
            const size_t count = slot_count(&inst->s, sl);                                                \
            if (k + count > nValues) return fail(inst, "fmi3Get" #NAME ": nValues too small");            \
            memcpy(&values[k], (char *)&inst->s + sl->offset, count * sizeof(CTYPE));                     \
            k += count;                                                                                   \
        }                                                                                                 \
        return k == nValues ? fmi3OK : fail(inst, "fmi3Get" #NAME ": nValues does not match");            \
    }                                                                                                     \
    fmi3Status fmi3Set##NAME(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,             \
                             const CTYPE values[], size_t nValues) {                                      \
        Instance *inst = (Instance *)instance;                                                            \
        size_t k = 0;                                                                                     \
        clobber(inst);                                                                                    \
        for (size_t i = 0; i < nvr; i++) {                                                                \
            const Slot *sl = slot(vr[i], LETTER);                                                         \
            if (!sl || sl->vr == 0 || sl->vr >= 40) return fail(inst, "fmi3Set" #NAME ": not a settable variable of this type"); \
            if (sl->vr == 1) {                                                                            \
                if (inst->mode != CONFIGURATION) return fail(inst, "n is set in configuration mode only"); \
                if ((double)values[k] < 1 || (double)values[k] > MAX_N) return fail(inst, "n must be 1 to 64");             \
            } else if (sl->vr < 30 && inst->mode != INITIALIZATION && inst->mode != INSTANTIATED) {       \
                return fail(inst, "fmi3Set" #NAME ": parameters are fixed after initialization");         \
            }                                                                                             \
            const size_t count = slot_count(&inst->s, sl);                                                \
            if (k + count > nValues) return fail(inst, "fmi3Set" #NAME ": nValues too small");            \
            memcpy((char *)&inst->s + sl->offset, &values[k], count * sizeof(CTYPE));                     \
            k += count;                                                                                   \
        }                                                                                                 \
        if (inst->mode == STEPPING) outputs(&inst->s);                                                    \
        return k == nValues ? fmi3OK : fail(inst, "fmi3Set" #NAME ": nValues does not match");            \
    }

NUMERIC(Float32, fmi3Float32, 'f')
NUMERIC(Float64, fmi3Float64, 'd')
NUMERIC(Int8, fmi3Int8, 'b')
NUMERIC(UInt8, fmi3UInt8, 'B')
NUMERIC(Int16, fmi3Int16, 'h')
NUMERIC(UInt16, fmi3UInt16, 'H')
NUMERIC(Int32, fmi3Int32, 'i')
NUMERIC(UInt32, fmi3UInt32, 'I')
NUMERIC(UInt64, fmi3UInt64, 'U')
NUMERIC(Boolean, fmi3Boolean, '?')

/* Int64 serves Int64 and Enumeration variables (FMI 3.0: enumerations go through fmi3Get/SetInt64) */
static const Slot *int64_slot(unsigned vr) {
    const Slot *sl = slot(vr, 'l');
    return sl ? sl : slot(vr, 'e');
}

fmi3Status fmi3GetInt64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Int64 values[],
                        size_t nValues) {
    Instance *inst = (Instance *)instance;
    clobber(inst);
    if (inst->mode == INSTANTIATED) return fail(inst, "fmi3GetInt64: not in the instantiated state");
    if (nvr != nValues) return fail(inst, "fmi3GetInt64: nValues does not match");
    for (size_t i = 0; i < nvr; i++) {
        const Slot *sl = int64_slot(vr[i]);
        if (!sl) return fail(inst, "fmi3GetInt64: no such variable of this type");
        memcpy(&values[i], (char *)&inst->s + sl->offset, sizeof(int64_t));
    }
    return fmi3OK;
}

fmi3Status fmi3SetInt64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Int64 values[],
                        size_t nValues) {
    Instance *inst = (Instance *)instance;
    clobber(inst);
    if (nvr != nValues) return fail(inst, "fmi3SetInt64: nValues does not match");
    for (size_t i = 0; i < nvr; i++) {
        const Slot *sl = int64_slot(vr[i]);
        if (!sl || sl->vr >= 40) return fail(inst, "fmi3SetInt64: not a settable variable of this type");
        if (sl->type == 'e' && (values[i] < 1 || values[i] > (sl->vr == 36 ? 2 : 3))) {
            return fail(inst, "an enumeration value out of its items");
        }
        memcpy((char *)&inst->s + sl->offset, &values[i], sizeof(int64_t));
    }
    return fmi3OK;
}

fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3String values[],
                         size_t nValues) {
    Instance *inst = (Instance *)instance;
    clobber(inst);
    if (inst->mode == INSTANTIATED) return fail(inst, "fmi3GetString: not in the instantiated state");
    if (nvr != nValues || nvr > 4) return fail(inst, "fmi3GetString: nValues does not match (at most 4)");
    for (size_t i = 0; i < nvr; i++) {
        const char *text = vr[i] == 21 ? inst->s.p_str : vr[i] == 51 ? inst->s.y_str : vr[i] == 32 || vr[i] == 62
                           ? inst->s.u_str : NULL;
        if (!text) return fail(inst, "fmi3GetString: no such variable");
        strcpy(inst->scratch_text[i], text);
        values[i] = inst->scratch_text[i];
    }
    return fmi3OK;
}

fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3String values[],
                         size_t nValues) {
    Instance *inst = (Instance *)instance;
    clobber(inst);
    if (nvr != nValues) return fail(inst, "fmi3SetString: nValues does not match");
    for (size_t i = 0; i < nvr; i++) {
        char *target = vr[i] == 21 ? inst->s.p_str : vr[i] == 32 ? inst->s.u_str : NULL;
        if (!target) return fail(inst, "fmi3SetString: not a settable string");
        if (!values[i] || strlen(values[i]) >= MAX_TEXT) return fail(inst, "a string is too long");
        strcpy(target, values[i]);
    }
    if (inst->mode == STEPPING) outputs(&inst->s);
    return fmi3OK;
}

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[],
                         fmi3Binary values[], size_t nValues) {
    Instance *inst = (Instance *)instance;
    clobber(inst);
    if (inst->mode == INSTANTIATED) return fail(inst, "fmi3GetBinary: not in the instantiated state");
    if (nvr != nValues || nvr > 4) return fail(inst, "fmi3GetBinary: nValues does not match (at most 4)");
    for (size_t i = 0; i < nvr; i++) {
        const uint8_t *bytes;
        size_t size;
        if (vr[i] == 22) { bytes = inst->s.p_bin; size = inst->s.p_bin_size; }
        else if (vr[i] == 52) { bytes = inst->s.y_bin; size = inst->s.y_bin_size; }
        else if (vr[i] == 33 || vr[i] == 63) { bytes = inst->s.u_bin; size = inst->s.u_bin_size; }
        else return fail(inst, "fmi3GetBinary: no such variable");
        memcpy(inst->scratch_bytes[i], bytes, size);
        values[i] = inst->scratch_bytes[i];
        valueSizes[i] = size;
    }
    return fmi3OK;
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    Instance *inst = (Instance *)instance;
    clobber(inst);
    if (nvr != nValues) return fail(inst, "fmi3SetBinary: nValues does not match");
    for (size_t i = 0; i < nvr; i++) {
        uint8_t *target = vr[i] == 22 ? inst->s.p_bin : vr[i] == 33 ? inst->s.u_bin : NULL;
        if (!target) return fail(inst, "fmi3SetBinary: not a settable binary");
        if (valueSizes[i] > MAX_BYTES) return fail(inst, "a binary is longer than 64 bytes");
        memcpy(target, values[i], valueSizes[i]);
        if (vr[i] == 22) inst->s.p_bin_size = valueSizes[i]; else inst->s.u_bin_size = valueSizes[i];
    }
    if (inst->mode == STEPPING) outputs(&inst->s);
    return fmi3OK;
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    (void)instance; (void)loggingOn; (void)nCategories; (void)categories;
    return fmi3OK;
}

static void defaults(State *s) {
    memset(s, 0, sizeof(*s));
    s->n = 3;
    s->p_f32 = 1.5f; s->p_f64 = 2.5; s->p_i8 = -100; s->p_u8 = 200; s->p_i16 = -30000; s->p_u16 = 60000;
    s->p_i32 = -2000000000; s->p_u32 = 4000000000u; s->p_i64 = INT64_C(-9000000000000000000);
    s->p_u64 = UINT64_C(18000000000000000000); s->p_bool = false;
    strcpy(s->p_str, "hello");
    const uint8_t bin[4] = {0x0b, 0xad, 0xca, 0xfe};
    memcpy(s->p_bin, bin, 4); s->p_bin_size = 4;
    s->p_enum = 2; s->event_time = 0.1234; s->discard_after = -1.0; s->min_step = 1e-3;
    strcpy(s->u_str, "none"); s->u_enum = 1; s->u_shade = 1;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)resourcePath; (void)visible; (void)loggingOn; (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables; (void)nRequiredIntermediateVariables; (void)intermediateUpdate;
    if (eventModeUsed || strcmp(instantiationToken, "{8c4e810f-3df3-4a00-8276-176fa3c9f000}") != 0) return NULL;
    Instance *inst = calloc(1, sizeof(Instance));
    if (!inst) return NULL;
    inst->environment = instanceEnvironment;
    inst->log = logMessage;
    inst->name = instanceName;
    defaults(&inst->s);
    inst->mode = INSTANTIATED;
    return inst;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String a, fmi3String b, fmi3String c, fmi3Boolean d, fmi3Boolean e,
                                          fmi3InstanceEnvironment f, fmi3LogMessageCallback g) {
    (void)a; (void)b; (void)c; (void)d; (void)e; (void)f; (void)g;
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String a, fmi3String b, fmi3String c, fmi3Boolean d,
                                               fmi3Boolean e, fmi3InstanceEnvironment f, fmi3LogMessageCallback g,
                                               fmi3ClockUpdateCallback h, fmi3LockPreemptionCallback i,
                                               fmi3UnlockPreemptionCallback j) {
    (void)a; (void)b; (void)c; (void)d; (void)e; (void)f; (void)g; (void)h; (void)i; (void)j;
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) { free(instance); }

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    Instance *inst = (Instance *)instance;
    if (inst->mode != INSTANTIATED) return fail(inst, "fmi3EnterConfigurationMode: only from the instantiated state");
    inst->mode = CONFIGURATION;
    return fmi3OK;
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    Instance *inst = (Instance *)instance;
    if (inst->mode != CONFIGURATION) return fail(inst, "fmi3ExitConfigurationMode: not in configuration mode");
    inst->mode = INSTANTIATED;
    return fmi3OK;
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    Instance *inst = (Instance *)instance;
    (void)toleranceDefined; (void)tolerance;
    if (inst->mode != INSTANTIATED) return fail(inst, "fmi3EnterInitializationMode: not instantiated");
    inst->s.time = startTime;
    inst->s.y_stop = stopTimeDefined ? stopTime : -1.0;
    inst->mode = INITIALIZATION;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    Instance *inst = (Instance *)instance;
    if (inst->mode != INITIALIZATION) return fail(inst, "fmi3ExitInitializationMode: not initializing");
    outputs(&inst->s);
    inst->mode = STEPPING;
    return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) { return fail((Instance *)instance, "no event mode"); }

fmi3Status fmi3Terminate(fmi3Instance instance) {
    ((Instance *)instance)->mode = TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    Instance *inst = (Instance *)instance;
    defaults(&inst->s);
    inst->mode = INSTANTIATED;
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    Instance *inst = (Instance *)instance;
    (void)noSetFMUStatePriorToCurrentPoint;
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = currentCommunicationPoint;
    if (inst->mode != STEPPING) return fail(inst, "fmi3DoStep: not in step mode");
    const double end = currentCommunicationPoint + communicationStepSize;
    if (inst->s.y_stop >= 0.0 && end > inst->s.y_stop + 1e-9 * (1.0 + fabs(inst->s.y_stop)))
        return fail(inst, "fmi3DoStep: past the stop time given to fmi3EnterInitializationMode");
    if (inst->s.discard_after >= 0.0 && end > inst->s.discard_after && communicationStepSize > inst->s.min_step) {
        if (inst->log) inst->log(inst->environment, fmi3Discard, "logStatusDiscard", "step past discard_after");
        return fmi3Discard;
    }
    /* the time event inside the step: the state jumps where t crosses event_time, between two points */
    if (currentCommunicationPoint < inst->s.event_time && end >= inst->s.event_time) inst->s.y_event += 1.0;
    inst->s.time = end;
    inst->s.k += 1;
    outputs(&inst->s);
    *lastSuccessfulTime = end;
    return fmi3OK;
}

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *state) {
    Instance *inst = (Instance *)instance;
    if (!*state) *state = malloc(sizeof(State));
    if (!*state) return fail(inst, "out of memory");
    memcpy(*state, &inst->s, sizeof(State));
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState state) {
    memcpy(&((Instance *)instance)->s, state, sizeof(State));
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *state) {
    (void)instance;
    free(*state);
    *state = NULL;
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState state, size_t *size) {
    (void)instance; (void)state;
    *size = sizeof(State);
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState state, fmi3Byte serializedState[],
                                 size_t size) {
    if (size != sizeof(State)) return fail((Instance *)instance, "wrong size");
    memcpy(serializedState, state, size);
    return fmi3OK;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *state) {
    if (size != sizeof(State)) return fail((Instance *)instance, "wrong size");
    if (!*state) *state = malloc(sizeof(State));
    memcpy(*state, serializedState, size);
    return fmi3OK;
}

/* ------------------------------------------------------------------ what this FMU does not do */
#define REFUSE(NAME, ...) fmi3Status NAME(__VA_ARGS__) { return fmi3Error; }
REFUSE(fmi3GetClock, fmi3Instance i, const fmi3ValueReference v[], size_t n, fmi3Clock c[])
REFUSE(fmi3SetClock, fmi3Instance i, const fmi3ValueReference v[], size_t n, const fmi3Clock c[])
REFUSE(fmi3GetNumberOfVariableDependencies, fmi3Instance i, fmi3ValueReference v, size_t *n)
REFUSE(fmi3GetVariableDependencies, fmi3Instance i, fmi3ValueReference d, size_t e[], fmi3ValueReference f[],
       size_t g[], fmi3DependencyKind h[], size_t n)
REFUSE(fmi3GetDirectionalDerivative, fmi3Instance i, const fmi3ValueReference a[], size_t b,
       const fmi3ValueReference c[], size_t d, const fmi3Float64 e[], size_t f, fmi3Float64 g[], size_t h)
REFUSE(fmi3GetAdjointDerivative, fmi3Instance i, const fmi3ValueReference a[], size_t b,
       const fmi3ValueReference c[], size_t d, const fmi3Float64 e[], size_t f, fmi3Float64 g[], size_t h)
REFUSE(fmi3GetOutputDerivatives, fmi3Instance i, const fmi3ValueReference a[], size_t b, const fmi3Int32 c[],
       fmi3Float64 d[], size_t e)
REFUSE(fmi3GetIntervalDecimal, fmi3Instance i, const fmi3ValueReference a[], size_t b, fmi3Float64 c[],
       fmi3IntervalQualifier d[])
REFUSE(fmi3GetIntervalFraction, fmi3Instance i, const fmi3ValueReference a[], size_t b, fmi3UInt64 c[],
       fmi3UInt64 d[], fmi3IntervalQualifier e[])
REFUSE(fmi3GetShiftDecimal, fmi3Instance i, const fmi3ValueReference a[], size_t b, fmi3Float64 c[])
REFUSE(fmi3GetShiftFraction, fmi3Instance i, const fmi3ValueReference a[], size_t b, fmi3UInt64 c[], fmi3UInt64 d[])
REFUSE(fmi3SetIntervalDecimal, fmi3Instance i, const fmi3ValueReference a[], size_t b, const fmi3Float64 c[])
REFUSE(fmi3SetIntervalFraction, fmi3Instance i, const fmi3ValueReference a[], size_t b, const fmi3UInt64 c[],
       const fmi3UInt64 d[])
REFUSE(fmi3SetShiftDecimal, fmi3Instance i, const fmi3ValueReference a[], size_t b, const fmi3Float64 c[])
REFUSE(fmi3SetShiftFraction, fmi3Instance i, const fmi3ValueReference a[], size_t b, const fmi3UInt64 c[],
       const fmi3UInt64 d[])
REFUSE(fmi3EvaluateDiscreteStates, fmi3Instance i)
REFUSE(fmi3UpdateDiscreteStates, fmi3Instance i, fmi3Boolean *a, fmi3Boolean *b, fmi3Boolean *c, fmi3Boolean *d,
       fmi3Boolean *e, fmi3Float64 *f)
REFUSE(fmi3EnterContinuousTimeMode, fmi3Instance i)
REFUSE(fmi3CompletedIntegratorStep, fmi3Instance i, fmi3Boolean a, fmi3Boolean *b, fmi3Boolean *c)
REFUSE(fmi3SetTime, fmi3Instance i, fmi3Float64 t)
REFUSE(fmi3SetContinuousStates, fmi3Instance i, const fmi3Float64 a[], size_t b)
REFUSE(fmi3GetContinuousStateDerivatives, fmi3Instance i, fmi3Float64 a[], size_t b)
REFUSE(fmi3GetEventIndicators, fmi3Instance i, fmi3Float64 a[], size_t b)
REFUSE(fmi3GetContinuousStates, fmi3Instance i, fmi3Float64 a[], size_t b)
REFUSE(fmi3GetNominalsOfContinuousStates, fmi3Instance i, fmi3Float64 a[], size_t b)
REFUSE(fmi3GetNumberOfEventIndicators, fmi3Instance i, size_t *a)
REFUSE(fmi3GetNumberOfContinuousStates, fmi3Instance i, size_t *a)
REFUSE(fmi3EnterStepMode, fmi3Instance i)
REFUSE(fmi3ActivateModelPartition, fmi3Instance i, fmi3ValueReference a, fmi3Float64 b)
