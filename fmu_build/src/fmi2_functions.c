/* fmi2_functions.c - the FMI 2.0 Co-Simulation interface of the shoulder model, written once for the
 * variable table of fmu_variables.h. The biomechanics never sees FMI types: fmi2DoStep is inputs -> causal
 * posture derivatives -> one sm_step -> outputs.
 *
 * Every function starts with a guard that checks the call against the state table below (FMI 2.0,
 * section 4.2.4) and otherwise logs "illegal call sequence" and returns fmi2Error. An FMU state is a copy
 * of the instance: its flat fmu_state plus the core's flat sm_data. docs/fmu.md describes the behaviour. */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmu_variables.h"
#include "posture_filter.h"

/* ---- the call-sequence state table ---------------------------------------------------------------------- */
enum {
    INSTANTIATED = 1 << 0,
    INITIALIZATION_MODE = 1 << 1,
    STEP_COMPLETE = 1 << 2,
    STEP_IN_PROGRESS = 1 << 3,
    STEP_FAILED = 1 << 4,
    STEP_CANCELED = 1 << 5,
    TERMINATED = 1 << 6,
    ERROR_STATE = 1 << 7
};
#define ANY_STATE                                                                                                      \
    (INSTANTIATED | INITIALIZATION_MODE | STEP_COMPLETE | STEP_FAILED | STEP_CANCELED | TERMINATED | ERROR_STATE)
#define AFTER_INIT   (INITIALIZATION_MODE | STEP_COMPLETE | STEP_FAILED | STEP_CANCELED | TERMINATED | ERROR_STATE)
#define SETTABLE     (INSTANTIATED | INITIALIZATION_MODE | STEP_COMPLETE)
#define STATUS_QUERY (STEP_COMPLETE | STEP_IN_PROGRESS | STEP_FAILED | TERMINATED)

/* X(function, states in which it may be called) */
// clang-format off
#define CALL_TABLE(X)                                                                                       \
    X(SetDebugLogging, ANY_STATE | STEP_IN_PROGRESS) X(SetupExperiment, INSTANTIATED)                        \
    X(EnterInitializationMode, INSTANTIATED) X(ExitInitializationMode, INITIALIZATION_MODE)                  \
    X(Terminate, STEP_COMPLETE | STEP_FAILED) X(Reset, ANY_STATE)                                           \
    X(GetReal, AFTER_INIT) X(GetInteger, AFTER_INIT) X(GetBoolean, AFTER_INIT) X(GetString, AFTER_INIT)     \
    X(SetReal, SETTABLE) X(SetInteger, SETTABLE) X(SetBoolean, SETTABLE) X(SetString, SETTABLE)             \
    X(GetFMUstate, ANY_STATE) X(SetFMUstate, ANY_STATE) X(FreeFMUstate, ANY_STATE)                          \
    X(SerializedFMUstateSize, ANY_STATE) X(SerializeFMUstate, ANY_STATE) X(DeSerializeFMUstate, ANY_STATE)   \
    X(GetDirectionalDerivative, AFTER_INIT) X(SetRealInputDerivatives, SETTABLE)                             \
    X(GetRealOutputDerivatives, STEP_COMPLETE | STEP_FAILED | STEP_CANCELED | TERMINATED | ERROR_STATE)     \
    X(DoStep, STEP_COMPLETE) X(CancelStep, STEP_IN_PROGRESS) X(GetStatus, STATUS_QUERY)                     \
    X(GetRealStatus, STATUS_QUERY) X(GetIntegerStatus, STATUS_QUERY) X(GetBooleanStatus, STATUS_QUERY)      \
    X(GetStringStatus, STATUS_QUERY)
// clang-format on

#define CALL_ID_(fn, states) CALL_##fn,
enum { CALL_TABLE(CALL_ID_) NCALL };
#define CALL_ROW_(fn, states) {"fmi2" #fn, states},
static const struct {
    const char* name;
    unsigned states;
} CALLS[NCALL] = {CALL_TABLE(CALL_ROW_)};

static const char* state_name(int state) {
    switch (state) {
    case INSTANTIATED: return "instantiated";
    case INITIALIZATION_MODE: return "in initialization mode";
    case STEP_COMPLETE: return "between steps";
    case STEP_FAILED: return "after a discarded step";
    case TERMINATED: return "terminated";
    case ERROR_STATE: return "in the error state";
    default: return "in an unknown state";
    }
}

/* ---- the instance --------------------------------------------------------------------------------------- */

/* Everything an FMU state saves, apart from the core's sm_data. Flat. */
typedef struct {
    int state;                   /* one of the call-sequence states */
    double time;                 /* the current communication point */
    double last_successful_time; /* end of the last completed step */
    sm_options parameters;       /* the FMU's parameters are the core's options */
    double inputs[SM_NIN];       /* as set, before any mirroring (the core mirrors) */
    posture_filter filter;       /* the posture samples of the completed steps */
    /* posture rates (order 1) and accelerations (order 2) given by fmi2SetRealInputDerivatives for the
     * current communication point; they replace the filter's estimates until the step is done */
    double input_derivative[2][SM_NQ];
    int has_input_derivative[2][SM_NQ];
    double outputs[SM_NOUT];
    int outputs_stale; /* inputs or parameters set since the outputs were computed */
} fmu_state;

typedef struct {
    fmu_state s;
    /* the frame at s.time computed from the current inputs but not yet committed by fmi2DoStep */
    int pending;
    fmi2Status pending_status;
    posture_filter pending_filter;
    sm_data* pending_data;
    sm_data* data; /* the core's data after the last completed step (warm start) */
    sm_model* model;
    sm_options model_parameters; /* the parameters model was made from */
    fmi2CallbackFunctions callbacks;
    char* name;
    int logging_on; /* fmi2Instantiate's loggingOn, restored by fmi2Reset */
    int log_enabled[FMU_NLOG];
} instance;

static void default_logging(instance* in) {
    for (int c = 0; c < FMU_NLOG; c++) in->log_enabled[c] = c == FMU_LOG_CALLS ? in->logging_on : 1;
}

/* The FMI logger treats the message as a format: '%' and '#' are escaped (FMI 2.0, 2.1.5). */
static void format_message(char* out, size_t size, const char* fmt, va_list ap) {
    char raw[512];
    vsnprintf(raw, sizeof raw, fmt, ap);
    size_t k = 0;
    for (const char* p = raw; *p && k + 2 < size; p++) {
        if (*p == '%' || *p == '#') out[k++] = *p;
        out[k++] = *p;
    }
    out[k] = '\0';
}

/* "fmi2Instantiate: " and the escaped message, for the one log line written without an instance. */
static void format_instantiate_problem(char* out, size_t size, const char* fmt, ...)
#ifdef __GNUC__
    __attribute__((format(printf, 3, 4)))
#endif
    ;
static void format_instantiate_problem(char* out, size_t size, const char* fmt, ...) {
    static const char PREFIX[] = "fmi2Instantiate: ";
    va_list ap;
    va_start(ap, fmt);
    memcpy(out, PREFIX, sizeof PREFIX);
    format_message(out + sizeof PREFIX - 1, size - sizeof PREFIX + 1, fmt, ap);
    va_end(ap);
}

static void log_line(instance* in, fmi2Status status, int category, const char* fmt, ...)
#ifdef __GNUC__
    __attribute__((format(printf, 4, 5)))
#endif
    ;
static void log_line(instance* in, fmi2Status status, int category, const char* fmt, ...) {
    if (!in->callbacks.logger || !in->log_enabled[category]) return;
    char message[1024];
    va_list ap;
    va_start(ap, fmt);
    format_message(message, sizeof message, fmt, ap);
    va_end(ap);
    in->callbacks.logger(in->callbacks.componentEnvironment, in->name, status, fmu_log_category_name(category),
                         message);
}

#define log_error(in, ...) log_line(in, fmi2Error, FMU_LOG_ERROR, __VA_ARGS__)

static int allowed(instance* in, int call) {
    if (!in) return 0;
    if (!(in->s.state & CALLS[call].states)) {
        log_error(in, "%s: illegal call sequence (the instance is %s)", CALLS[call].name, state_name(in->s.state));
        return 0;
    }
    return 1;
}

// clang-format off
#define GUARD(fn)                                          \
    instance* in = (instance*)c;                           \
    if (!allowed(in, CALL_##fn)) return fmi2Error;         \
    log_line(in, fmi2OK, FMU_LOG_CALLS, "fmi2" #fn "()")
// clang-format on

static void set_start_values(instance* in) {
    memset(&in->s, 0, sizeof in->s);
    in->s.state = INSTANTIATED;
    sm_default_options(&in->s.parameters);
    for (int i = 0; i < SM_NIN; i++) in->s.inputs[i] = FMU_INPUT_START;
    posture_filter_reset(&in->s.filter);
    in->s.outputs_stale = 1;
    in->pending = 0;
    sm_data_reset(in->data);
}

/* Makes the model for the current parameters when they changed (the parameters are fixed after
 * initialization, so this runs before the first frame and after fmi2SetFMUstate only). */
static fmi2Status ensure_model(instance* in, const char* caller) {
    if (in->model && memcmp(&in->model_parameters, &in->s.parameters, sizeof(sm_options)) == 0) return fmi2OK;
    char err[256];
    sm_model* m = NULL;
    if (sm_model_create(&in->s.parameters, &m, err, sizeof err) != SM_OK) {
        log_error(in, "%s: invalid parameter: %s", caller, err);
        return fmi2Error;
    }
    sm_model_free(in->model);
    in->model = m;
    memcpy(&in->model_parameters, &in->s.parameters, sizeof in->model_parameters); /* bytes, for the memcmp */
    sm_data_reset(in->data);
    in->pending = 0;
    return fmi2OK;
}

static fmi2Status status_of(sm_status s) {
    switch (s) {
    case SM_OK: return fmi2OK;
    case SM_WARNING: return fmi2Warning;
    case SM_DISCARD: return fmi2Discard;
    default: return fmi2Error;
    }
}

/* The frame at the current time from the current inputs: derivatives from the committed filter, the core
 * stepped on a copy of the committed data, so that nothing is committed until fmi2DoStep. */
static fmi2Status compute_frame(instance* in, const char* caller) {
    if (ensure_model(in, caller) != fmi2OK) return fmi2Error;
    if (in->pending) return in->pending_status;
    sm_input frame;
    memset(&frame, 0, sizeof frame); /* the girdle from the shoulder rhythm: the FMU has no measured-girdle inputs */
    memcpy(frame.q, in->s.inputs, sizeof frame.q);
    memcpy(frame.hand_force, in->s.inputs + SM_IN_HAND_FORCE_X, sizeof frame.hand_force);
    memcpy(frame.hand_moment, in->s.inputs + SM_IN_HAND_MOMENT_X, sizeof frame.hand_moment);
    in->pending_filter = in->s.filter;
    posture_filter_update(&in->pending_filter, in->s.parameters.filter_cutoff, in->s.time, frame.q, frame.qd,
                          frame.qdd);
    for (int j = 0; j < SM_NQ; j++) {
        if (in->s.has_input_derivative[0][j]) frame.qd[j] = in->s.input_derivative[0][j];
        if (in->s.has_input_derivative[1][j]) frame.qdd[j] = in->s.input_derivative[1][j];
    }
    memcpy(in->pending_data, in->data, sm_data_size());
    const sm_status s = sm_step(in->model, in->pending_data, &frame, in->s.outputs);
    const fmi2Status fs = status_of(s);
    in->pending = 1;
    in->pending_status = fs;
    in->s.outputs_stale = 0;
    if (fs == fmi2Warning)
        log_line(in, fs, FMU_LOG_WARNING, "%s at t = %g s: %s", caller, in->s.time, sm_data_message(in->pending_data));
    if (fs == fmi2Discard)
        log_line(in, fs, FMU_LOG_DISCARD, "%s at t = %g s: %s", caller, in->s.time, sm_data_message(in->pending_data));
    if (fs == fmi2Error) log_error(in, "%s at t = %g s: %s", caller, in->s.time, sm_data_message(in->pending_data));
    return fs;
}

/* ---- inquiry, logging, lifetime ------------------------------------------------------------------------- */
const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char* fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    GUARD(SetDebugLogging);
    if (nCategories > 0 && !categories) {
        log_error(in, "fmi2SetDebugLogging: categories is NULL for %zu categories", nCategories);
        return fmi2Error;
    }
    int wanted[FMU_NLOG] = {0};
    for (size_t i = 0; i < nCategories; i++) {
        int found = -1;
        for (int k = 0; k < FMU_NLOG; k++)
            if (categories[i] && strcmp(categories[i], fmu_log_category_name(k)) == 0) found = k;
        if (found < 0) {
            log_error(in,
                      "fmi2SetDebugLogging: unknown log category \"%s\" (expected logStatusError, logStatusDiscard, "
                      "logStatusWarning or logFmiCalls)",
                      categories[i] ? categories[i] : "(null)");
            return fmi2Error;
        }
        wanted[found] = 1;
    }
    for (int k = 0; k < FMU_NLOG; k++)
        if (nCategories == 0 || wanted[k]) in->log_enabled[k] = loggingOn != fmi2False;
    return fmi2OK;
}

void fmi2FreeInstance(fmi2Component c) {
    instance* in = (instance*)c;
    if (!in) return;
    sm_data_free(in->pending_data);
    sm_data_free(in->data);
    sm_model_free(in->model);
    free(in->name);
    free(in);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions* functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)fmuResourceLocation;
    (void)visible;
    char guid[39], problem[256] = "";
    fmu_guid(guid);
    if (!functions || !functions->logger)
        format_instantiate_problem(problem, sizeof problem, "functions or functions->logger is NULL");
    else if (!instanceName || !*instanceName)
        format_instantiate_problem(problem, sizeof problem, "instanceName is empty");
    else if (fmuType != fmi2CoSimulation)
        format_instantiate_problem(problem, sizeof problem,
                                   "this FMU supports Co-Simulation only (fmuType = fmi2CoSimulation)");
    else if (!fmuGUID || strcmp(fmuGUID, guid) != 0)
        format_instantiate_problem(problem, sizeof problem, "fmuGUID %s does not match the GUID of this binary, %s",
                                   fmuGUID ? fmuGUID : "(null)", guid);
    instance* in = problem[0] ? NULL : calloc(1, sizeof *in);
    if (in) {
        in->callbacks = *functions;
        in->logging_on = loggingOn != fmi2False;
        default_logging(in);
        in->name = malloc(strlen(instanceName) + 1);
        if (in->name) strcpy(in->name, instanceName);
        sm_default_options(&in->model_parameters);
        if (!in->name || sm_model_create(&in->model_parameters, &in->model, NULL, 0) != SM_OK ||
            sm_data_create(in->model, &in->data) != SM_OK || sm_data_create(in->model, &in->pending_data) != SM_OK) {
            fmi2FreeInstance(in);
            in = NULL;
        }
    }
    if (!in) {
        if (!problem[0]) format_instantiate_problem(problem, sizeof problem, "out of memory");
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                              fmu_log_category_name(FMU_LOG_ERROR), problem);
        return NULL;
    }
    set_start_values(in);
    log_line(in, fmi2OK, FMU_LOG_CALLS, "fmi2Instantiate(\"%s\", GUID %s)", instanceName, guid);
    return in;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    GUARD(SetupExperiment);
    if (!isfinite(startTime)) {
        log_error(in, "fmi2SetupExperiment: startTime = %g is not a finite number", startTime);
        return fmi2Error;
    }
    in->s.time = in->s.last_successful_time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    GUARD(EnterInitializationMode);
    in->s.state = INITIALIZATION_MODE;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    GUARD(ExitInitializationMode);
    if (ensure_model(in, "fmi2ExitInitializationMode") != fmi2OK) {
        in->s.state = ERROR_STATE;
        return fmi2Error;
    }
    in->s.state = STEP_COMPLETE;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    GUARD(Terminate);
    in->s.state = TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    GUARD(Reset);
    set_start_values(in);
    default_logging(in);
    return fmi2OK;
}

/* ---- getting and setting variables ---------------------------------------------------------------------- */
static const char* TYPE_NAMES[FMU_NTYPE] = {"Real", "Integer", "Boolean", "Enumeration"};

/* The variable of a value reference if it has one of the two types (Integer also covers Enumeration). */
static const fmu_variable* lookup(instance* in, const char* caller, fmi2ValueReference vr, int type, int alt_type) {
    const fmu_variable* v = fmu_variable_by_vr(vr);
    if (!v) {
        log_error(in, "%s: unknown value reference %u", caller, vr);
        return NULL;
    }
    if (v->type != type && v->type != alt_type) {
        log_error(in, "%s: %s (value reference %u) is of type %s", caller, v->name, vr, TYPE_NAMES[v->type]);
        return NULL;
    }
    return v;
}

static int null_arguments(instance* in, const char* caller, size_t nvr, const void* vr, const void* value) {
    if (nvr > 0 && (!vr || !value)) {
        log_error(in, "%s: vr[] or value[] is NULL for %zu values", caller, nvr);
        return 1;
    }
    return 0;
}

static fmi2Status get_values(instance* in, const char* caller, const fmi2ValueReference vr[], size_t nvr, int type,
                             int alt_type, double* out) {
    if (null_arguments(in, caller, nvr, vr, out)) return fmi2Error;
    fmi2Status status = fmi2OK;
    for (size_t i = 0; i < nvr; i++) {
        const fmu_variable* v = lookup(in, caller, vr[i], type, alt_type);
        if (!v) return fmi2Error;
        if (v->causality == FMU_OUTPUT && in->s.outputs_stale) {
            const fmi2Status s = compute_frame(in, caller);
            if (s == fmi2Error) return s;
            if (s > status) status = s;
        }
        out[i] = v->causality == FMU_PARAMETER ? sm_option_get(&in->s.parameters, v->index)
                 : v->causality == FMU_INPUT   ? in->s.inputs[v->index]
                                               : in->s.outputs[v->index];
    }
    return status;
}

/* Checks every value first, then sets them all: a rejected call changes nothing. */
static fmi2Status set_values(instance* in, const char* caller, const fmi2ValueReference vr[], size_t nvr, int type,
                             int alt_type, const double* value) {
    if (null_arguments(in, caller, nvr, vr, value)) return fmi2Error;
    for (size_t i = 0; i < nvr; i++) {
        const fmu_variable* v = lookup(in, caller, vr[i], type, alt_type);
        if (!v) return fmi2Error;
        if (v->causality == FMU_OUTPUT) {
            log_error(in, "%s: %s is an output and cannot be set", caller, v->name);
            return fmi2Error;
        }
        if (v->causality == FMU_PARAMETER && !(in->s.state & (INSTANTIATED | INITIALIZATION_MODE))) {
            log_error(in, "%s: parameter %s is fixed: set it before fmi2ExitInitializationMode", caller, v->name);
            return fmi2Error;
        }
        if (!isfinite(value[i])) {
            log_error(in, "%s: %s = %g is not a finite number; the value is rejected", caller, v->name, value[i]);
            return fmi2Error;
        }
        const int items = fmu_enumeration_size(v);
        if (items && (value[i] < 0 || value[i] >= items)) {
            log_error(in, "%s: %s = %g: expected 0 to %d (%s)", caller, v->name, value[i], items - 1, v->items);
            return fmi2Error;
        }
    }
    for (size_t i = 0; i < nvr; i++) {
        const fmu_variable* v = fmu_variable_by_vr(vr[i]);
        if (v->causality == FMU_PARAMETER)
            sm_option_set(&in->s.parameters, v->index, value[i]);
        else
            in->s.inputs[v->index] = value[i];
    }
    if (nvr > 0) {
        in->s.outputs_stale = 1;
        in->pending = 0;
    }
    return fmi2OK;
}

/* Integer and Boolean values pass through a small buffer of doubles, in chunks. */
enum { CHUNK = 64 };

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    GUARD(GetReal);
    return get_values(in, "fmi2GetReal", vr, nvr, FMU_REAL, FMU_REAL, value);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    GUARD(GetInteger);
    if (null_arguments(in, "fmi2GetInteger", nvr, vr, value)) return fmi2Error;
    fmi2Status status = fmi2OK;
    for (size_t done = 0; done < nvr; done += CHUNK) {
        double buf[CHUNK];
        const size_t n = nvr - done < CHUNK ? nvr - done : CHUNK;
        const fmi2Status s = get_values(in, "fmi2GetInteger", vr + done, n, FMU_INTEGER, FMU_ENUMERATION, buf);
        if (s == fmi2Error) return s;
        if (s > status) status = s;
        for (size_t i = 0; i < n; i++) value[done + i] = (fmi2Integer)lround(buf[i]);
    }
    return status;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    GUARD(GetBoolean);
    if (null_arguments(in, "fmi2GetBoolean", nvr, vr, value)) return fmi2Error;
    fmi2Status status = fmi2OK;
    for (size_t done = 0; done < nvr; done += CHUNK) {
        double buf[CHUNK];
        const size_t n = nvr - done < CHUNK ? nvr - done : CHUNK;
        const fmi2Status s = get_values(in, "fmi2GetBoolean", vr + done, n, FMU_BOOLEAN, FMU_BOOLEAN, buf);
        if (s == fmi2Error) return s;
        if (s > status) status = s;
        for (size_t i = 0; i < n; i++) value[done + i] = buf[i] != 0.0 ? fmi2True : fmi2False;
    }
    return status;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    GUARD(GetString);
    if (null_arguments(in, "fmi2GetString", nvr, vr, value)) return fmi2Error;
    if (nvr > 0) {
        log_error(in, "fmi2GetString: the FMU has no String variables (value reference %u)", vr[0]);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    GUARD(SetReal);
    return set_values(in, "fmi2SetReal", vr, nvr, FMU_REAL, FMU_REAL, value);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    GUARD(SetInteger);
    if (null_arguments(in, "fmi2SetInteger", nvr, vr, value)) return fmi2Error;
    double buf[CHUNK];
    if (nvr > CHUNK) {
        log_error(in, "fmi2SetInteger: at most %d values per call", CHUNK);
        return fmi2Error;
    }
    for (size_t i = 0; i < nvr; i++) buf[i] = value[i];
    return set_values(in, "fmi2SetInteger", vr, nvr, FMU_INTEGER, FMU_ENUMERATION, buf);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    GUARD(SetBoolean);
    if (null_arguments(in, "fmi2SetBoolean", nvr, vr, value)) return fmi2Error;
    double buf[CHUNK];
    if (nvr > CHUNK) {
        log_error(in, "fmi2SetBoolean: at most %d values per call", CHUNK);
        return fmi2Error;
    }
    for (size_t i = 0; i < nvr; i++) buf[i] = value[i] != fmi2False;
    return set_values(in, "fmi2SetBoolean", vr, nvr, FMU_BOOLEAN, FMU_BOOLEAN, buf);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    GUARD(SetString);
    if (null_arguments(in, "fmi2SetString", nvr, vr, value)) return fmi2Error;
    if (nvr > 0) {
        log_error(in, "fmi2SetString: the FMU has no String variables (value reference %u)", vr[0]);
        return fmi2Error;
    }
    return fmi2OK;
}

/* ---- FMU state: a copy of the instance ------------------------------------------------------------------ */

/* A saved FMU state is this header, the fmu_state and the core's sm_data. Its serialized form is the same
 * bytes followed by their CRC-32 (ISO-HDLC, the checksum of zip and zlib), least significant byte first. */
typedef struct {
    char magic[8];
    char guid[40];
    uint64_t state_size, data_size;
} snapshot_header;
static const char SNAPSHOT_MAGIC[8] = "SMFMU03";
enum { CHECKSUM_SIZE = 4 };

static size_t snapshot_size(void) { return sizeof(snapshot_header) + sizeof(fmu_state) + sm_data_size(); }
static size_t serialized_size(void) { return snapshot_size() + CHECKSUM_SIZE; }

static uint32_t crc32_of(const unsigned char* bytes, size_t size) {
    uint32_t table[256];
    for (uint32_t n = 0; n < 256; n++) {
        uint32_t c = n;
        for (int k = 0; k < 8; k++) c = c & 1u ? 0xEDB88320u ^ (c >> 1) : c >> 1;
        table[n] = c;
    }
    uint32_t crc = 0xFFFFFFFFu;
    for (size_t i = 0; i < size; i++) crc = table[(crc ^ bytes[i]) & 0xFFu] ^ (crc >> 8);
    return crc ^ 0xFFFFFFFFu;
}

static snapshot_header this_header(void) {
    snapshot_header h;
    memset(&h, 0, sizeof h);
    memcpy(h.magic, SNAPSHOT_MAGIC, sizeof h.magic);
    fmu_guid(h.guid);
    h.state_size = sizeof(fmu_state);
    h.data_size = sm_data_size();
    return h;
}

static const char* header_problem(const unsigned char* bytes) {
    const snapshot_header expected = this_header();
    snapshot_header h;
    memcpy(&h, bytes, sizeof h);
    if (memcmp(h.magic, expected.magic, sizeof h.magic) != 0) return "it is not a state of this FMU";
    if (memcmp(h.guid, expected.guid, sizeof h.guid) != 0) return "it was saved by an FMU with another GUID";
    if (memcmp(&h, &expected, sizeof h) != 0) return "it was saved by another build of this FMU";
    return NULL;
}

/* Writes the reason a state is rejected; returns 0 (rejected). */
static int reject(char* why, size_t n, const char* fmt, ...)
#ifdef __GNUC__
    __attribute__((format(printf, 3, 4)))
#endif
    ;
static int reject(char* why, size_t n, const char* fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(why, n, fmt, ap);
    va_end(ap);
    return 0;
}

static int all_finite(const double* v, size_t n) {
    for (size_t i = 0; i < n; i++)
        if (!isfinite(v[i])) return 0;
    return 1;
}

static int all_flags(const int* v, size_t n) {
    for (size_t i = 0; i < n; i++)
        if (v[i] != 0 && v[i] != 1) return 0;
    return 1;
}

/* Whether s holds only values the FMI functions could have put there, and, for a state after initialization,
 * parameters the core makes a model from: *model receives that model when the instance's own does not fit
 * (NULL otherwise). The checksum catches corruption; this catches a well-formed state with a foreign body,
 * before anything in the instance is changed. Writes the reason to why and returns 0 when s is rejected. */
static int restorable(const instance* in, const fmu_state* s, sm_model** model, char* why, size_t n) {
    *model = NULL;
    const unsigned known = INSTANTIATED | INITIALIZATION_MODE | STEP_COMPLETE | STEP_FAILED | TERMINATED | ERROR_STATE;
    if (s->state <= 0 || (s->state & (s->state - 1)) != 0 || !((unsigned)s->state & known))
        return reject(why, n, "its call-sequence state (%d) is not one of this FMU's", s->state);
    if (!isfinite(s->time) || !isfinite(s->last_successful_time))
        return reject(why, n, "its time is not a finite number");
    sm_options canonical;
    sm_default_options(&canonical);
    for (int i = 0; i < fmu_variable_count(); i++) {
        const fmu_variable* v = fmu_variable_at(i);
        if (v->causality != FMU_PARAMETER) continue;
        const double value = sm_option_get(&s->parameters, v->index);
        const int items = fmu_enumeration_size(v);
        if (!isfinite(value) || (items && (value < 0 || value >= items)))
            return reject(why, n, "its parameter %s = %g is not a value of the parameter", v->name, value);
        sm_option_set(&canonical, v->index, value);
    }
    if (memcmp(&canonical, &s->parameters, sizeof canonical) != 0)
        return reject(why, n, "its model options include values that are not FMU parameters");
    const posture_filter* f = &s->filter;
    if (!all_finite(s->inputs, SM_NIN) || !all_finite(f->t, 2) || !all_finite(&f->u[0][0], 2 * SM_NQ) ||
        !all_finite(f->y, SM_NQ) || !all_finite(f->yd, SM_NQ) || !all_finite(&s->input_derivative[0][0], 2 * SM_NQ) ||
        !all_finite(s->outputs, SM_NOUT))
        return reject(why, n, "it holds a value that is not a finite number");
    if (f->samples < 0 || f->samples > 3 || !all_flags(&s->has_input_derivative[0][0], 2 * SM_NQ) ||
        !all_flags(&s->outputs_stale, 1))
        return reject(why, n, "it holds a count or flag out of its range");
    const int has_model = s->state & (STEP_COMPLETE | STEP_FAILED | TERMINATED);
    if (!has_model || (in->model && memcmp(&in->model_parameters, &s->parameters, sizeof s->parameters) == 0)) return 1;
    char err[256];
    if (sm_model_create(&s->parameters, model, err, sizeof err) != SM_OK) {
        *model = NULL;
        return reject(why, n, "its parameters are invalid: %s", err);
    }
    return 1;
}

/* Checks a saved state's header and content; on success *model is as for restorable(). */
static int snapshot_restorable(const instance* in, const unsigned char* bytes, sm_model** model, char* why, size_t n) {
    const char* problem = header_problem(bytes);
    if (problem) return reject(why, n, "%s", problem);
    fmu_state s;
    memcpy(&s, bytes + sizeof(snapshot_header), sizeof s);
    return restorable(in, &s, model, why, n);
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* FMUstate) {
    GUARD(GetFMUstate);
    if (!FMUstate) {
        log_error(in, "fmi2GetFMUstate: FMUstate is NULL");
        return fmi2Error;
    }
    unsigned char* bytes = *FMUstate ? *FMUstate : malloc(snapshot_size());
    if (!bytes) {
        log_error(in, "fmi2GetFMUstate: out of memory");
        return fmi2Error;
    }
    const snapshot_header h = this_header();
    memcpy(bytes, &h, sizeof h);
    memcpy(bytes + sizeof h, &in->s, sizeof in->s);
    memcpy(bytes + sizeof h + sizeof in->s, in->data, sm_data_size());
    *FMUstate = bytes;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    GUARD(SetFMUstate);
    const unsigned char* bytes = FMUstate;
    sm_model* model = NULL;
    char why[320] = "it is NULL";
    if (!bytes || !snapshot_restorable(in, bytes, &model, why, sizeof why)) {
        log_error(in, "fmi2SetFMUstate: the FMU state is rejected: %s", why);
        return fmi2Error;
    }
    memcpy(&in->s, bytes + sizeof(snapshot_header), sizeof in->s);
    memcpy(in->data, bytes + sizeof(snapshot_header) + sizeof in->s, sm_data_size());
    if (model) {
        sm_model_free(in->model);
        in->model = model;
        memcpy(&in->model_parameters, &in->s.parameters, sizeof in->model_parameters);
    }
    in->pending = 0; /* a pending frame is recomputed, bit for bit, from the restored data */
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* FMUstate) {
    GUARD(FreeFMUstate);
    if (FMUstate) {
        free(*FMUstate);
        *FMUstate = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t* size) {
    GUARD(SerializedFMUstateSize);
    if (!FMUstate || !size) {
        log_error(in, "fmi2SerializedFMUstateSize: FMUstate or size is NULL");
        return fmi2Error;
    }
    *size = serialized_size();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    GUARD(SerializeFMUstate);
    if (!FMUstate || !serializedState || size < serialized_size()) {
        log_error(in, "fmi2SerializeFMUstate: expected a state and a buffer of %zu bytes (got %zu)", serialized_size(),
                  size);
        return fmi2Error;
    }
    unsigned char* out = (unsigned char*)serializedState;
    memcpy(out, FMUstate, snapshot_size());
    const uint32_t crc = crc32_of(out, snapshot_size());
    for (int k = 0; k < CHECKSUM_SIZE; k++) out[snapshot_size() + k] = (unsigned char)(crc >> (8 * k));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate* FMUstate) {
    GUARD(DeSerializeFMUstate);
    const unsigned char* bytes = (const unsigned char*)serializedState;
    char why[320] = "";
    sm_model* model = NULL;
    if (!bytes || !FMUstate)
        snprintf(why, sizeof why, "serializedState or FMUstate is NULL");
    else if (size != serialized_size())
        snprintf(why, sizeof why, "its size does not match this FMU's state size (%zu bytes, expected %zu)", size,
                 serialized_size());
    else {
        uint32_t stored = 0;
        for (int k = 0; k < CHECKSUM_SIZE; k++) stored |= (uint32_t)bytes[snapshot_size() + k] << (8 * k);
        if (stored != crc32_of(bytes, snapshot_size()))
            snprintf(why, sizeof why,
                     "its checksum does not match its content (it was changed or is not a state of this FMU)");
        else if (snapshot_restorable(in, bytes, &model, why, sizeof why))
            sm_model_free(model); /* it was made to check the parameters; fmi2SetFMUstate makes it again */
    }
    if (why[0]) {
        log_error(in, "fmi2DeSerializeFMUstate: the serialized state is rejected: %s", why);
        return fmi2Error;
    }
    unsigned char* state = *FMUstate ? *FMUstate : malloc(snapshot_size());
    if (!state) {
        log_error(in, "fmi2DeSerializeFMUstate: out of memory");
        return fmi2Error;
    }
    memcpy(state, bytes, snapshot_size());
    *FMUstate = state;
    return fmi2OK;
}

/* ---- co-simulation -------------------------------------------------------------------------------------- */
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    GUARD(DoStep);
    const double t = currentCommunicationPoint, h = communicationStepSize;
    if (!isfinite(h) || h <= 0.0) {
        log_error(in, "fmi2DoStep: communicationStepSize = %g s: expected a positive step", h);
        return fmi2Error;
    }
    if (!(fabs(t - in->s.time) <= 1e-9 * (1.0 + fabs(t)))) {
        log_error(in, "fmi2DoStep: currentCommunicationPoint = %.17g s, but the FMU is at t = %.17g s", t, in->s.time);
        return fmi2Error;
    }
    const fmi2Status status = compute_frame(in, "fmi2DoStep");
    if (status == fmi2Discard || status == fmi2Error) {
        in->s.state = status == fmi2Discard ? STEP_FAILED : ERROR_STATE;
        return status;
    }
    /* commit: the frame's filter and data become the instance's */
    in->s.filter = in->pending_filter;
    sm_data* committed = in->pending_data;
    in->pending_data = in->data;
    in->data = committed;
    in->pending = 0;
    memset(in->s.has_input_derivative, 0, sizeof in->s.has_input_derivative);
    in->s.time = in->s.last_successful_time = t + h;
    return status;
}

static fmi2Status unsupported(instance* in, const char* what) {
    log_error(in, "%s", what);
    return fmi2Error;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    GUARD(GetDirectionalDerivative);
    return unsupported(in, "fmi2GetDirectionalDerivative: not provided (providesDirectionalDerivative = false)");
}

/* Exact posture rates and accelerations from the master, for the frame at the current communication point.
 * Derivatives of the hand load, and orders above 2, are accepted and not needed: a step is one frame at t. */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    GUARD(SetRealInputDerivatives);
    const char* caller = "fmi2SetRealInputDerivatives";
    if (null_arguments(in, caller, nvr, vr, value) || null_arguments(in, caller, nvr, vr, order)) return fmi2Error;
    for (size_t i = 0; i < nvr; i++) {
        const fmu_variable* v = lookup(in, caller, vr[i], FMU_REAL, FMU_REAL);
        if (!v) return fmi2Error;
        if (v->causality != FMU_INPUT || order[i] < 1 || !isfinite(value[i])) {
            log_error(in, "%s: %s, order %d, value %g: expected an input, an order of 1 or more and a finite value",
                      caller, v->name, (int)order[i], value[i]);
            return fmi2Error;
        }
    }
    for (size_t i = 0; i < nvr; i++) {
        const fmu_variable* v = fmu_variable_by_vr(vr[i]);
        if (v->index >= SM_NQ || order[i] > 2) continue;
        in->s.input_derivative[order[i] - 1][v->index] = value[i];
        in->s.has_input_derivative[order[i] - 1][v->index] = 1;
    }
    if (nvr > 0) {
        in->s.outputs_stale = 1;
        in->pending = 0;
    }
    return fmi2OK;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    GUARD(GetRealOutputDerivatives);
    return unsupported(in, "fmi2GetRealOutputDerivatives: not supported (maxOutputDerivativeOrder = 0)");
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    GUARD(CancelStep);
    return unsupported(in, "fmi2CancelStep: fmi2DoStep is never asynchronous in this FMU");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status* value) {
    (void)s, (void)value;
    GUARD(GetStatus);
    return unsupported(
        in, "fmi2GetStatus: fmi2DoStepStatus exists only for an asynchronous fmi2DoStep, which this FMU does not have");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real* value) {
    GUARD(GetRealStatus);
    if (s != fmi2LastSuccessfulTime || !value)
        return unsupported(in, "fmi2GetRealStatus: only fmi2LastSuccessfulTime is defined");
    *value = in->s.last_successful_time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer* value) {
    (void)s, (void)value;
    GUARD(GetIntegerStatus);
    return unsupported(in, "fmi2GetIntegerStatus: FMI 2.0 defines no integer status");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean* value) {
    GUARD(GetBooleanStatus);
    if (s != fmi2Terminated || !value) return unsupported(in, "fmi2GetBooleanStatus: only fmi2Terminated is defined");
    /* true after a discarded step: a shorter step would not help (an input is outside the model's domain);
     * the master may still restore a saved state and go on */
    *value = in->s.state == STEP_FAILED ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String* value) {
    (void)s, (void)value;
    GUARD(GetStringStatus);
    return unsupported(in, "fmi2GetStringStatus: fmi2PendingStatus exists only for an asynchronous fmi2DoStep");
}
