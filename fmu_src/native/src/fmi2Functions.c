/* Generic FMI 2.0 co-simulation glue: instance, state machine, logging, get/set, FMU state
   and its serialization. It contains no model mathematics: it calls the model through
   model.h and reads the variables from the generated table in config.h/variables.c.

   The statuses follow the FMI 2.0 standard, which the pythonfmu runtime cannot:
   - a bad call (non-finite or out-of-range value, wrong type, unknown value reference, a
     parameter after initialisation, a call in the wrong state, text that is not UTF-8)
     returns fmi2Error, logs the reason with the variable's name, and latches the instance
     (FMI's state "error"): from then on only getters, the FMU-state functions,
     fmi2SetDebugLogging, fmi2Reset and fmi2FreeInstance are accepted;
   - fmi2DoStep returns fmi2Discard when the model cannot compute the step (the reference
     ends, the plant would need too many substeps): FMI's state "stepFailed", in which
     getters, fmi2Terminate, fmi2Reset and the FMU-state functions are accepted;
   - fmi2Fatal is never returned: no input can corrupt an instance.
   Messages go to the host's logger only if loggingOn is true and their category is enabled
   (fmi2SetDebugLogging); the categories are those of modelDescription.xml.
   There are no global variables: every call touches only its own instance. */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model.h"

#define TIME_TOLERANCE 1e-9 /* relative (absolute below 1 s): a step must start where the last ended */
#define STATE_FORMAT 3u     /* bump when the serialized layout or its meaning changes */
#define MESSAGE_SIZE 512

static const char STATE_MAGIC[8] = {'W', 'M', 'R', 'F', 'M', 'U', 'S', '\n'};

/* the categories of modelDescription.xml (generated from fmu_src/description.py LOG_CATEGORIES):
   logStatusWarning, logStatusDiscard, logStatusError, logStatusFatal, logAll, in this order */
static const char *const CATEGORIES[] = LOG_CATEGORIES;
#define N_CATEGORIES (sizeof CATEGORIES / sizeof CATEGORIES[0])
#define ALL_CATEGORIES ((1u << N_CATEGORIES) - 1u)

/* the FMI 2.0 co-simulation states a synchronous FMU can be in (error is the latch below) */
typedef enum { MODE_INSTANTIATED, MODE_INITIALIZATION, MODE_STEPPING, MODE_STEP_FAILED, MODE_TERMINATED } Mode;

/* everything an FMU state holds; an Instance holds one as its current state */
typedef struct {
    Mode mode;
    int error;                   /* latched: only the calls listed above are accepted */
    char error_message[MESSAGE_SIZE];
    double start_time, time;
    Inputs inputs;
    Parameters parameters;       /* strings owned */
    Parameters model_parameters; /* what the constants were built from (strings owned) */
    ModelState model;
} Snapshot;

typedef struct {
    char *name;
    fmi2CallbackFunctions callbacks;
    int logging_on;
    unsigned categories;
    Snapshot now;
    ModelConstants *constants;
    Outputs outputs;
} Instance;

/* ------------------------------------------------------------------------- logging */

static void log_message(const Instance *in, fmi2Status status, const char *function, const char *format, ...)
{
    unsigned category = status == fmi2Warning ? 0u : status == fmi2Discard ? 1u : status == fmi2Error ? 2u
                        : status == fmi2Fatal ? 3u : 4u;
    char text[2 * MESSAGE_SIZE];
    va_list args;
    int used;
    if (!in->logging_on || in->callbacks.logger == NULL || !(in->categories & (1u << category | 1u << 4)))
        return;
    used = snprintf(text, sizeof text, "%s: ", function);
    va_start(args, format);
    vsnprintf(text + used, sizeof text - (size_t)used, format, args);
    va_end(args);
    /* the logger takes a printf format: pass the text as an argument, never as the format */
    in->callbacks.logger(in->callbacks.componentEnvironment, in->name, status, CATEGORIES[category], "%s", text);
}

/* Log an error, latch it (the first reason is kept) and return fmi2Error. */
static fmi2Status fail(Instance *in, const char *function, const char *format, ...)
{
    char text[MESSAGE_SIZE];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    log_message(in, fmi2Error, function, "%s", text);
    if (!in->now.error) {
        in->now.error = 1;
        snprintf(in->now.error_message, sizeof in->now.error_message, "%.40s: %.400s", function, text);
    }
    return fmi2Error;
}

static fmi2Status refuse_if_latched(Instance *in, const char *function)
{
    if (!in->now.error)
        return fmi2OK;
    log_message(in, fmi2Error, function, "refused: the instance is in error since %s (use fmi2Reset)",
                in->now.error_message);
    return fmi2Error;
}

/* --------------------------------------------------------------- parameter storage */

static char *copy_string(const char *text)
{
    size_t n = strlen(text) + 1;
    char *copy = malloc(n);
    if (copy != NULL)
        memcpy(copy, text, n);
    return copy;
}

/* whether text is well-formed UTF-8 (no overlong forms, surrogates or code points past U+10FFFF) */
static int is_utf8(const char *text)
{
    const unsigned char *p = (const unsigned char *)text;
    while (*p) {
        int n = *p < 0x80 ? 0 : (*p & 0xE0) == 0xC0 ? 1 : (*p & 0xF0) == 0xE0 ? 2 : (*p & 0xF8) == 0xF0 ? 3 : -1;
        unsigned long code = n == 0 ? *p : n == 1 ? *p & 0x1Fu : n == 2 ? *p & 0x0Fu : *p & 0x07u;
        int k;
        if (n < 0)
            return 0;
        for (k = 1; k <= n; k++) {
            if ((p[k] & 0xC0) != 0x80)
                return 0;
            code = code << 6 | (p[k] & 0x3Fu);
        }
        if ((n == 1 && code < 0x80) || (n == 2 && code < 0x800) || (n == 3 && code < 0x10000) || code > 0x10FFFF
            || (code >= 0xD800 && code <= 0xDFFF))
            return 0;
        p += n + 1;
    }
    return 1;
}

static const char **string_slot(Parameters *p, const VariableInfo *v)
{
    return (const char **)((char *)p + v->offset);
}

static void free_parameters(Parameters *p)
{
    size_t i;
    for (i = 0; i < N_VARIABLES; i++) {
        const VariableInfo *v = &VARIABLES[i];
        if (v->causality == CAUSALITY_PARAMETER && v->type == TYPE_STRING) {
            free((char *)*string_slot(p, v));
            *string_slot(p, v) = NULL;
        }
    }
}

/* deep copy; on allocation failure ``to`` holds no strings and 0 is returned */
static int copy_parameters(Parameters *to, const Parameters *from)
{
    size_t i;
    memcpy(to, from, sizeof *to);
    for (i = 0; i < N_VARIABLES; i++) {
        const VariableInfo *v = &VARIABLES[i];
        if (v->causality == CAUSALITY_PARAMETER && v->type == TYPE_STRING)
            *string_slot(to, v) = NULL;
    }
    for (i = 0; i < N_VARIABLES; i++) {
        const VariableInfo *v = &VARIABLES[i];
        if (v->causality == CAUSALITY_PARAMETER && v->type == TYPE_STRING) {
            *string_slot(to, v) = copy_string(*string_slot((Parameters *)from, v));
            if (*string_slot(to, v) == NULL) {
                free_parameters(to);
                return 0;
            }
        }
    }
    return 1;
}

static int default_parameters(Parameters *p)
{
    size_t i;
    memset(p, 0, sizeof *p);
    for (i = 0; i < N_VARIABLES; i++) {
        const VariableInfo *v = &VARIABLES[i];
        char *field = (char *)p + v->offset;
        if (v->causality != CAUSALITY_PARAMETER)
            continue;
        if (v->type == TYPE_REAL)
            *(double *)field = v->start;
        else if (v->type == TYPE_BOOLEAN)
            *(fmi2Boolean *)field = v->start != 0.0;
        else if ((*(const char **)field = copy_string(v->start_string)) == NULL) {
            free_parameters(p);
            return 0;
        }
    }
    return 1;
}

/* the inputs at their start values (modelDescription.xml), what they hold until a host sets them */
static void start_inputs(Inputs *u)
{
    size_t i;
    for (i = 0; i < N_VARIABLES; i++)
        if (VARIABLES[i].causality == CAUSALITY_INPUT)
            *(double *)((char *)u + VARIABLES[i].offset) = VARIABLES[i].start;
}

static int same_parameters(const Parameters *a, const Parameters *b)
{
    size_t i;
    for (i = 0; i < N_VARIABLES; i++) {
        const VariableInfo *v = &VARIABLES[i];
        const char *x = (const char *)a + v->offset, *y = (const char *)b + v->offset;
        if (v->causality != CAUSALITY_PARAMETER)
            continue;
        if (v->type == TYPE_REAL ? *(const double *)x != *(const double *)y
            : v->type == TYPE_BOOLEAN ? *(const fmi2Boolean *)x != *(const fmi2Boolean *)y
            : strcmp(*(const char *const *)x, *(const char *const *)y) != 0)
            return 0;
    }
    return 1;
}

/* The bounds of the table, as controller/parameters.py check_value; why[n] says what is wrong. */
static int check_real_parameter(const VariableInfo *v, double value, char *why, size_t n)
{
    int too_low = v->strict ? value <= v->low : value < v->low;
    if (isfinite(value) && !too_low && value <= v->high)
        return 1;
    snprintf(why, n, "parameter %s = %.17g must be finite, %s %.17g and <= %.17g (%s)", v->name, value,
             v->strict ? ">" : ">=", v->low, v->high, v->unit);
    return 0;
}

static int check_string_parameter(const VariableInfo *v, const char *value, char *why, size_t n)
{
    const char *const *choice;
    char list[256] = "";
    if (v->choices == NULL)
        return 1;
    for (choice = v->choices; *choice != NULL; choice++) {
        if (strcmp(*choice, value) == 0)
            return 1;
        if (choice != v->choices)
            strncat(list, ", ", sizeof list - strlen(list) - 1);
        strncat(list, *choice, sizeof list - strlen(list) - 1);
    }
    snprintf(why, n, "parameter %s = '%.64s' must be one of %s", v->name, value, list);
    return 0;
}

/* -------------------------------------------------------------------------- model */

static fmi2Status build(Instance *in, const char *function)
{
    char why[MESSAGE_SIZE] = "";
    ModelConstants *constants = NULL;
    Parameters params;
    if (!copy_parameters(&params, &in->now.parameters))
        return fail(in, function, "out of memory");
    if (model_build(&params, &constants, why, sizeof why) != MODEL_OK) {
        free_parameters(&params);
        return fail(in, function, "%s", why);
    }
    model_free(in->constants);
    free_parameters(&in->now.model_parameters);
    in->constants = constants;
    in->now.model_parameters = params;
    return fmi2OK;
}

static Instance *fresh(Instance *in)
{
    char why[MESSAGE_SIZE];
    memset(&in->now, 0, sizeof in->now);
    in->constants = NULL;
    in->now.mode = MODE_INSTANTIATED;
    start_inputs(&in->now.inputs);
    if (!default_parameters(&in->now.parameters) || !copy_parameters(&in->now.model_parameters, &in->now.parameters)
        || model_build(&in->now.model_parameters, &in->constants, why, sizeof why) != MODEL_OK)
        return NULL;
    /* the outputs read as the library's reset values before initialisation, as in Python */
    model_reset(in->constants, &in->now.model, 0.0);
    model_outputs(in->constants, &in->now.model, &in->outputs);
    return in;
}

static void release(Instance *in)
{
    model_free(in->constants);
    in->constants = NULL;
    free_parameters(&in->now.parameters);
    free_parameters(&in->now.model_parameters);
}

/* -------------------------------------------------------------------- life cycle */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String token, fmi2String resources,
                              const fmi2CallbackFunctions *callbacks, fmi2Boolean visible, fmi2Boolean logging_on)
{
    Instance *in;
    (void)resources;
    (void)visible;
    if (callbacks == NULL || callbacks->logger == NULL)
        return NULL; /* FMI 2.0 requires a logger; there is nobody to tell */
    in = calloc(1, sizeof *in);
    if (in == NULL)
        return NULL;
    in->callbacks = *callbacks;
    in->logging_on = logging_on != fmi2False;
    in->categories = ALL_CATEGORIES;
    in->name = copy_string(name != NULL ? name : "");
    if (in->name == NULL) {
        free(in);
        return NULL;
    }
    if (type != fmi2CoSimulation || token == NULL || strcmp(token, INSTANTIATION_TOKEN) != 0) {
        log_message(in, fmi2Error, "fmi2Instantiate",
                    type != fmi2CoSimulation ? "%s is a co-simulation FMU only (fmuType = fmi2CoSimulation)"
                                             : "%s: the GUID does not match this binary's " INSTANTIATION_TOKEN,
                    MODEL_NAME);
        free(in->name);
        free(in);
        return NULL;
    }
    if (fresh(in) == NULL) {
        log_message(in, fmi2Error, "fmi2Instantiate", "out of memory");
        release(in);
        free(in->name);
        free(in);
        return NULL;
    }
    return in;
}

void fmi2FreeInstance(fmi2Component c)
{
    Instance *in = c;
    if (in == NULL)
        return;
    release(in);
    free(in->name);
    free(in);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean logging_on, size_t n, const fmi2String categories[])
{
    Instance *in = c;
    unsigned selected = 0;
    size_t i, k;
    if (in == NULL)
        return fmi2Error;
    if (n > 0 && categories == NULL)
        return fail(in, "fmi2SetDebugLogging", "nCategories = %lu but categories is NULL", (unsigned long)n);
    for (i = 0; i < n; i++) {
        for (k = 0; k < N_CATEGORIES; k++)
            if (categories[i] != NULL && strcmp(categories[i], CATEGORIES[k]) == 0)
                break;
        if (k == N_CATEGORIES)
            return fail(in, "fmi2SetDebugLogging", "unknown log category '%.64s' (known: logStatusWarning, "
                        "logStatusDiscard, logStatusError, logStatusFatal, logAll)",
                        categories[i] != NULL ? categories[i] : "(null)");
        selected |= 1u << k;
    }
    if (n == 0) {
        in->logging_on = logging_on != fmi2False;
        in->categories = ALL_CATEGORIES;
    } else if (logging_on) {
        in->logging_on = 1;
        in->categories = selected;
    } else {
        in->categories &= ~selected;
    }
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolerance_defined, fmi2Real tolerance,
                               fmi2Real start_time, fmi2Boolean stop_time_defined, fmi2Real stop_time)
{
    Instance *in = c;
    (void)tolerance_defined;
    (void)tolerance;
    (void)stop_time_defined;
    (void)stop_time;
    if (in == NULL)
        return fmi2Error;
    if (refuse_if_latched(in, "fmi2SetupExperiment") != fmi2OK)
        return fmi2Error;
    if (in->now.mode != MODE_INSTANTIATED)
        return fail(in, "fmi2SetupExperiment", "only allowed after fmi2Instantiate or fmi2Reset");
    if (!isfinite(start_time))
        return fail(in, "fmi2SetupExperiment", "startTime = %.17g must be finite", start_time);
    in->now.start_time = start_time;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    Instance *in = c;
    if (in == NULL)
        return fmi2Error;
    if (refuse_if_latched(in, "fmi2EnterInitializationMode") != fmi2OK)
        return fmi2Error;
    if (in->now.mode != MODE_INSTANTIATED)
        return fail(in, "fmi2EnterInitializationMode", "only allowed once, after fmi2Instantiate or fmi2Reset");
    in->now.mode = MODE_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Instance *in = c;
    char why[MESSAGE_SIZE] = "";
    ModelState model;
    ModelStatus status;
    if (in == NULL)
        return fmi2Error;
    if (refuse_if_latched(in, "fmi2ExitInitializationMode") != fmi2OK)
        return fmi2Error;
    if (in->now.mode != MODE_INITIALIZATION)
        return fail(in, "fmi2ExitInitializationMode", "only allowed in initialisation mode "
                    "(after fmi2EnterInitializationMode; use fmi2Reset to start again)");
    if (build(in, "fmi2ExitInitializationMode") != fmi2OK)
        return fmi2Error;
    model_reset(in->constants, &model, in->now.start_time);
    status = model_start(in->constants, &model, in->now.start_time, &in->now.inputs, why, sizeof why);
    if (status != MODEL_OK && status != MODEL_WARNING)
        return fail(in, "fmi2ExitInitializationMode", "%s", why);
    if (status == MODEL_WARNING)
        log_message(in, fmi2Warning, "fmi2ExitInitializationMode", "%s", why);
    in->now.model = model;
    in->now.time = in->now.start_time;
    in->now.mode = MODE_STEPPING;
    model_outputs(in->constants, &in->now.model, &in->outputs);
    return status == MODEL_WARNING ? fmi2Warning : fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    Instance *in = c;
    if (in == NULL)
        return fmi2Error;
    if (refuse_if_latched(in, "fmi2Terminate") != fmi2OK)
        return fmi2Error;
    if (in->now.mode != MODE_STEPPING && in->now.mode != MODE_STEP_FAILED)
        return fail(in, "fmi2Terminate", "only allowed after initialisation, once");
    in->now.mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    Instance *in = c;
    if (in == NULL)
        return fmi2Error;
    release(in);
    if (fresh(in) == NULL) {
        log_message(in, fmi2Error, "fmi2Reset", "out of memory");
        return fmi2Error;
    }
    return fmi2OK;
}

/* ------------------------------------------------------------------ get and set */

static const VariableInfo *lookup(Instance *in, const char *function, fmi2ValueReference vr, VariableType type)
{
    static const char *const TYPE_NAMES[] = {"Real", "Boolean", "String"};
    if (vr >= N_VARIABLES) {
        fail(in, function, "valueReference %u is not a variable of %s", (unsigned)vr, MODEL_NAME);
        return NULL;
    }
    if (VARIABLES[vr].type != type) {
        fail(in, function, "%s (valueReference %u) is a %s variable, not %s", VARIABLES[vr].name, (unsigned)vr,
             TYPE_NAMES[VARIABLES[vr].type], TYPE_NAMES[type]);
        return NULL;
    }
    return &VARIABLES[vr];
}

static const char *field(const Instance *in, const VariableInfo *v)
{
    const char *base = v->causality == CAUSALITY_INPUT ? (const char *)&in->now.inputs
                       : v->causality == CAUSALITY_OUTPUT ? (const char *)&in->outputs
                       : (const char *)&in->now.parameters;
    return base + v->offset;
}

#ifdef MODEL_OUTPUTS_IN_INITIALIZATION
/* A model whose outputs need no inputs (model_state.h defines MODEL_OUTPUTS_IN_INITIALIZATION) reads in
   initialisation mode as its reset values for the parameters set so far, at the start time: hosts that
   pass values before fmi2ExitInitializationMode pass these. A refusal leaves the outputs as they were;
   fmi2ExitInitializationMode reports it. */
static void initial_outputs(Instance *in)
{
    char why[MESSAGE_SIZE];
    ModelConstants *constants = NULL;
    ModelState model;
    if (model_build(&in->now.parameters, &constants, why, sizeof why) != MODEL_OK)
        return;
    model_reset(constants, &model, in->now.start_time);
    model_outputs(constants, &model, &in->outputs);
    model_free(constants);
}
#endif

static fmi2Status can_get(Instance *in, const char *function, size_t n, const void *vr, const void *value)
{
    if (n > 0 && (vr == NULL || value == NULL))
        return fail(in, function, "NULL array for %lu values", (unsigned long)n);
    if (in->now.mode == MODE_INSTANTIATED && !in->now.error) /* after an error: values for debugging */
        return fail(in, function, "not allowed before fmi2EnterInitializationMode");
#ifdef MODEL_OUTPUTS_IN_INITIALIZATION
    if (in->now.mode == MODE_INITIALIZATION && !in->now.error)
        initial_outputs(in);
#endif
    return fmi2OK;
}

/* whether a value may be set now; logs and latches the reason if not */
static int can_set(Instance *in, const char *function, const VariableInfo *v)
{
    if (v->causality == CAUSALITY_OUTPUT) {
        fail(in, function, "%s is an output: it cannot be set", v->name);
        return 0;
    }
    if (v->causality == CAUSALITY_PARAMETER && in->now.mode == MODE_STEPPING) {
        fail(in, function, "parameter %s is fixed: it cannot be set after fmi2ExitInitializationMode "
             "(use fmi2Reset, then set it before initialisation)", v->name);
        return 0;
    }
    return 1;
}

static fmi2Status begin_set(Instance *in, const char *function, size_t n, const void *vr, const void *value)
{
    if (refuse_if_latched(in, function) != fmi2OK)
        return fmi2Error;
    if (in->now.mode == MODE_TERMINATED || in->now.mode == MODE_STEP_FAILED)
        return fail(in, function, "not allowed %s", in->now.mode == MODE_TERMINATED ? "after fmi2Terminate"
                    : "after a discarded step (fmi2Reset, or fmi2SetFMUstate with an earlier state)");
    if (n > 0 && (vr == NULL || value == NULL))
        return fail(in, function, "NULL array for %lu values", (unsigned long)n);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[])
{
    Instance *in = c;
    size_t i;
    if (in == NULL || can_get(in, "fmi2GetReal", n, vr, value) != fmi2OK)
        return fmi2Error;
    for (i = 0; i < n; i++) {
        const VariableInfo *v = lookup(in, "fmi2GetReal", vr[i], TYPE_REAL);
        if (v == NULL)
            return fmi2Error;
        value[i] = *(const double *)field(in, v);
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[])
{
    Instance *in = c;
    size_t i;
    if (in == NULL || can_get(in, "fmi2GetBoolean", n, vr, value) != fmi2OK)
        return fmi2Error;
    for (i = 0; i < n; i++) {
        const VariableInfo *v = lookup(in, "fmi2GetBoolean", vr[i], TYPE_BOOLEAN);
        if (v == NULL)
            return fmi2Error;
        value[i] = *(const fmi2Boolean *)field(in, v);
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String value[])
{
    Instance *in = c;
    size_t i;
    if (in == NULL || can_get(in, "fmi2GetString", n, vr, value) != fmi2OK)
        return fmi2Error;
    for (i = 0; i < n; i++) {
        const VariableInfo *v = lookup(in, "fmi2GetString", vr[i], TYPE_STRING);
        if (v == NULL)
            return fmi2Error;
        value[i] = *(const char *const *)field(in, v);
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer value[])
{
    Instance *in = c;
    if (in == NULL || can_get(in, "fmi2GetInteger", n, vr, value) != fmi2OK)
        return fmi2Error;
    if (n > 0)
        return fail(in, "fmi2GetInteger", "valueReference %u: %s has no Integer variables", (unsigned)vr[0],
                    MODEL_NAME);
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[])
{
    Instance *in = c;
    char why[MESSAGE_SIZE];
    size_t i;
    if (in == NULL || begin_set(in, "fmi2SetReal", n, vr, value) != fmi2OK)
        return fmi2Error;
    for (i = 0; i < n; i++) {
        const VariableInfo *v = lookup(in, "fmi2SetReal", vr[i], TYPE_REAL);
        if (v == NULL || !can_set(in, "fmi2SetReal", v))
            return fmi2Error;
        if (v->causality == CAUSALITY_INPUT) {
            if (!isfinite(value[i]))
                return fail(in, "fmi2SetReal", "input %s = %.17g rejected: inputs must be finite", v->name,
                            value[i]);
            *(double *)((char *)&in->now.inputs + v->offset) = value[i];
        } else {
            if (!check_real_parameter(v, value[i], why, sizeof why))
                return fail(in, "fmi2SetReal", "%s", why);
            *(double *)((char *)&in->now.parameters + v->offset) = value[i];
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[])
{
    Instance *in = c;
    size_t i;
    if (in == NULL || begin_set(in, "fmi2SetBoolean", n, vr, value) != fmi2OK)
        return fmi2Error;
    for (i = 0; i < n; i++) {
        const VariableInfo *v = lookup(in, "fmi2SetBoolean", vr[i], TYPE_BOOLEAN);
        if (v == NULL || !can_set(in, "fmi2SetBoolean", v))
            return fmi2Error;
        /* any non-zero value is true, as in C (and in pythonfmu) */
        *(fmi2Boolean *)((char *)&in->now.parameters + v->offset) = value[i] != fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String value[])
{
    Instance *in = c;
    char why[MESSAGE_SIZE];
    size_t i;
    if (in == NULL || begin_set(in, "fmi2SetString", n, vr, value) != fmi2OK)
        return fmi2Error;
    for (i = 0; i < n; i++) {
        const VariableInfo *v = lookup(in, "fmi2SetString", vr[i], TYPE_STRING);
        char *copy;
        if (v == NULL || !can_set(in, "fmi2SetString", v))
            return fmi2Error;
        if (value[i] == NULL)
            return fail(in, "fmi2SetString", "parameter %s: NULL string", v->name);
        if (!is_utf8(value[i]))
            return fail(in, "fmi2SetString", "parameter %s: the text is not UTF-8", v->name);
        if (!check_string_parameter(v, value[i], why, sizeof why))
            return fail(in, "fmi2SetString", "%s", why);
        if ((copy = copy_string(value[i])) == NULL)
            return fail(in, "fmi2SetString", "parameter %s: out of memory", v->name);
        free((char *)*string_slot(&in->now.parameters, v));
        *string_slot(&in->now.parameters, v) = copy;
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[])
{
    Instance *in = c;
    if (in == NULL || begin_set(in, "fmi2SetInteger", n, vr, value) != fmi2OK)
        return fmi2Error;
    if (n > 0)
        return fail(in, "fmi2SetInteger", "valueReference %u: %s has no Integer variables", (unsigned)vr[0],
                    MODEL_NAME);
    return fmi2OK;
}

/* ------------------------------------------------------------------------- steps */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior)
{
    Instance *in = c;
    char why[MESSAGE_SIZE] = "";
    double now;
    ModelStatus status;
    (void)no_set_prior;
    if (in == NULL)
        return fmi2Error;
    now = in->now.time;
    /* the common case in one test: no error, stepping, a positive finite step that starts where
       the last one ended (NaN fails every comparison); anything else is diagnosed below */
    if (!(!in->now.error && in->now.mode == MODE_STEPPING && h > 0.0 && h < INFINITY
          && fabs(t - now) <= TIME_TOLERANCE * (fabs(now) > 1.0 ? fabs(now) : 1.0))) {
        if (refuse_if_latched(in, "fmi2DoStep") != fmi2OK)
            return fmi2Error;
        if (in->now.mode != MODE_STEPPING)
            return fail(in, "fmi2DoStep", in->now.mode == MODE_TERMINATED ? "not allowed after fmi2Terminate"
                        : in->now.mode == MODE_STEP_FAILED ? "not allowed after a discarded step (fmi2Reset, or "
                        "fmi2SetFMUstate with an earlier state)" : "not allowed before fmi2ExitInitializationMode");
        if (!(h > 0.0 && h < INFINITY))
            return fail(in, "fmi2DoStep", "communicationStepSize = %.17g s must be positive and finite", h);
        return fail(in, "fmi2DoStep", "currentCommunicationPoint = %.17g s does not match the time of this FMU, "
                    "%.17g s", t, now);
    }
    status = model_step(in->constants, &in->now.model, t, h, &in->now.inputs, why, sizeof why);
    if (status == MODEL_ERROR)
        return fail(in, "fmi2DoStep", "at t = %.17g s, h = %.17g s: %s", t, h, why);
    if (status == MODEL_DISCARD) {
        /* the model state may be half advanced: latch, so that it never steps again */
        log_message(in, fmi2Discard, "fmi2DoStep", "step discarded at t = %.17g s, h = %.17g s: %s", t, h, why);
        in->now.mode = MODE_STEP_FAILED;
        return fmi2Discard;
    }
    in->now.time = t + h; /* the master's clock, not a running sum */
    model_outputs(in->constants, &in->now.model, &in->outputs);
    if (status == MODEL_WARNING) {
        log_message(in, fmi2Warning, "fmi2DoStep", "at t = %.17g s, h = %.17g s: %s", t, h, why);
        return fmi2Warning;
    }
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    Instance *in = c;
    if (in == NULL)
        return fmi2Error;
    return fail(in, "fmi2CancelStep", "fmi2DoStep is synchronous here: there is no step to cancel");
}

/* the status inquiries: FMI allows them after a step (complete or failed) and after fmi2Terminate */
static fmi2Status can_inquire(Instance *in, const char *function)
{
    if (refuse_if_latched(in, function) != fmi2OK)
        return fmi2Error;
    if (in->now.mode != MODE_STEPPING && in->now.mode != MODE_STEP_FAILED && in->now.mode != MODE_TERMINATED)
        return fail(in, function, "only allowed after fmi2ExitInitializationMode");
    return fmi2OK;
}

static fmi2Status no_status(fmi2Component c, const char *function)
{
    Instance *in = c;
    if (in == NULL || can_inquire(in, function) != fmi2OK)
        return fmi2Error;
    log_message(in, fmi2Discard, function, "fmi2DoStep never returns fmi2Pending here: there is no "
                "asynchronous status to report");
    return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)s;
    (void)value;
    return no_status(c, "fmi2GetStatus");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    Instance *in = c;
    if (in != NULL && s == fmi2LastSuccessfulTime && value != NULL) {
        if (can_inquire(in, "fmi2GetRealStatus") != fmi2OK)
            return fmi2Error;
        *value = in->now.time;
        return fmi2OK;
    }
    return no_status(c, "fmi2GetRealStatus");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s;
    (void)value;
    return no_status(c, "fmi2GetIntegerStatus");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    (void)s;
    (void)value;
    return no_status(c, "fmi2GetBooleanStatus");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)s;
    (void)value;
    return no_status(c, "fmi2GetStringStatus");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    Instance *in = c;
    (void)vr;
    (void)n;
    (void)order;
    (void)value;
    if (in == NULL)
        return fmi2Error;
    return fail(in, "fmi2SetRealInputDerivatives", "canInterpolateInputs is false: inputs are held over a step");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[])
{
    Instance *in = c;
    (void)vr;
    (void)n;
    (void)order;
    (void)value;
    if (in == NULL)
        return fmi2Error;
    return fail(in, "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder is 0");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference unknown[], size_t n_unknown,
                                        const fmi2ValueReference known[], size_t n_known, const fmi2Real dv_known[],
                                        fmi2Real dv_unknown[])
{
    Instance *in = c;
    (void)unknown;
    (void)n_unknown;
    (void)known;
    (void)n_known;
    (void)dv_known;
    (void)dv_unknown;
    if (in == NULL)
        return fmi2Error;
    return fail(in, "fmi2GetDirectionalDerivative", "providesDirectionalDerivative is false");
}

/* ------------------------------------------------------------------------ FMU state */

static Snapshot *snapshot_copy(const Snapshot *from)
{
    Snapshot *s = malloc(sizeof *s);
    if (s == NULL)
        return NULL;
    memcpy(s, from, sizeof *s);
    if (!copy_parameters(&s->parameters, &from->parameters)) {
        free(s);
        return NULL;
    }
    if (!copy_parameters(&s->model_parameters, &from->model_parameters)) {
        free_parameters(&s->parameters);
        free(s);
        return NULL;
    }
    return s;
}

static void snapshot_free(Snapshot *s)
{
    if (s == NULL)
        return;
    free_parameters(&s->parameters);
    free_parameters(&s->model_parameters);
    free(s);
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    Instance *in = c;
    Snapshot *s;
    if (in == NULL)
        return fmi2Error;
    if (state == NULL)
        return fail(in, "fmi2GetFMUstate", "NULL pointer for the state");
    if ((s = snapshot_copy(&in->now)) == NULL)
        return fail(in, "fmi2GetFMUstate", "out of memory");
    if (*state != NULL) /* FMI 2.0: a non-NULL state is overwritten */
        snapshot_free(*state);
    *state = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    Instance *in = c;
    Snapshot *s;
    if (in == NULL)
        return fmi2Error;
    if (state == NULL)
        return fail(in, "fmi2SetFMUstate", "NULL state");
    if ((s = snapshot_copy(state)) == NULL)
        return fail(in, "fmi2SetFMUstate", "out of memory");
    if (!same_parameters(&s->model_parameters, &in->now.model_parameters)) {
        /* a state of another parameter set: the constants are derived from the parameters */
        char why[MESSAGE_SIZE] = "";
        ModelConstants *constants = NULL;
        if (model_build(&s->model_parameters, &constants, why, sizeof why) != MODEL_OK) {
            snapshot_free(s);
            return fail(in, "fmi2SetFMUstate", "cannot rebuild the model of the saved state: %s", why);
        }
        model_free(in->constants);
        in->constants = constants;
    }
    free_parameters(&in->now.parameters);
    free_parameters(&in->now.model_parameters);
    in->now = *s;
    free(s); /* its strings now belong to the instance */
    model_outputs(in->constants, &in->now.model, &in->outputs);
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    (void)c;
    if (state != NULL) {
        snapshot_free(*state);
        *state = NULL;
    }
    return fmi2OK;
}

/* Serialized layout (native byte order and struct layout; all checked when reading):
   magic[8] format:u32 byte_order:u32 total:u64 token:string
   mode:i32 error:i32 error_message:string start_time:f64 time:f64
   inputs:blob parameters:values model_parameters:values model:blob
   where string = u32 length + bytes (no NUL), blob = u64 size + bytes, values = one entry per
   parameter in table order (Real f64, Boolean i32, String string). */

typedef struct {
    unsigned char *data; /* NULL: only count */
    size_t size, used;
} Writer;

static void put(Writer *w, const void *bytes, size_t n)
{
    if (w->data != NULL && w->used + n <= w->size)
        memcpy(w->data + w->used, bytes, n);
    w->used += n;
}

static void put_u32(Writer *w, uint32_t x) { put(w, &x, sizeof x); }

static void put_string(Writer *w, const char *text)
{
    size_t n = strlen(text);
    put_u32(w, (uint32_t)n);
    put(w, text, n);
}

static void put_blob(Writer *w, const void *bytes, uint64_t n)
{
    put(w, &n, sizeof n);
    put(w, bytes, (size_t)n);
}

static void put_parameters(Writer *w, const Parameters *p)
{
    size_t i;
    for (i = 0; i < N_VARIABLES; i++) {
        const VariableInfo *v = &VARIABLES[i];
        const char *f = (const char *)p + v->offset;
        if (v->causality != CAUSALITY_PARAMETER)
            continue;
        if (v->type == TYPE_REAL)
            put(w, f, sizeof(double));
        else if (v->type == TYPE_BOOLEAN)
            put_u32(w, (uint32_t) * (const fmi2Boolean *)f);
        else
            put_string(w, *(const char *const *)f);
    }
}

static void serialize(Writer *w, const Snapshot *s)
{
    uint64_t total = 0;
    size_t total_at;
    put(w, STATE_MAGIC, sizeof STATE_MAGIC);
    put_u32(w, STATE_FORMAT);
    put_u32(w, 0x01020304u);
    total_at = w->used;
    put(w, &total, sizeof total);
    put_string(w, INSTANTIATION_TOKEN);
    put_u32(w, (uint32_t)s->mode);
    put_u32(w, (uint32_t)s->error);
    put_string(w, s->error_message);
    put(w, &s->start_time, sizeof s->start_time);
    put(w, &s->time, sizeof s->time);
    put_blob(w, &s->inputs, sizeof s->inputs);
    put_parameters(w, &s->parameters);
    put_parameters(w, &s->model_parameters);
    put_blob(w, &s->model, sizeof s->model);
    total = w->used;
    if (w->data != NULL && total <= w->size)
        memcpy(w->data + total_at, &total, sizeof total);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size)
{
    Instance *in = c;
    Writer w = {NULL, 0, 0};
    if (in == NULL)
        return fmi2Error;
    if (state == NULL || size == NULL)
        return fail(in, "fmi2SerializedFMUstateSize", "NULL state or size");
    serialize(&w, state);
    *size = w.used;
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{
    Instance *in = c;
    Writer count = {NULL, 0, 0}, w;
    if (in == NULL)
        return fmi2Error;
    if (state == NULL || bytes == NULL)
        return fail(in, "fmi2SerializeFMUstate", "NULL state or buffer");
    serialize(&count, state);
    if (size < count.used)
        return fail(in, "fmi2SerializeFMUstate", "buffer of %lu bytes, the state needs %lu "
                    "(fmi2SerializedFMUstateSize)", (unsigned long)size, (unsigned long)count.used);
    w.data = (unsigned char *)bytes;
    w.size = size;
    w.used = 0;
    serialize(&w, state);
    return fmi2OK;
}

typedef struct {
    const unsigned char *data;
    size_t size, used;
    const char *problem; /* first thing that did not read */
} Reader;

static int take(Reader *r, void *bytes, size_t n, const char *what)
{
    if (r->problem != NULL)
        return 0;
    if (n > r->size - r->used) {
        r->problem = what;
        return 0;
    }
    memcpy(bytes, r->data + r->used, n);
    r->used += n;
    return 1;
}

static uint32_t take_u32(Reader *r, const char *what)
{
    uint32_t x = 0;
    take(r, &x, sizeof x, what);
    return x;
}

/* a malloc'd string, or NULL with r->problem set */
static char *take_string(Reader *r, const char *what)
{
    uint32_t n = take_u32(r, what);
    char *text;
    if (r->problem != NULL)
        return NULL;
    if (n > r->size - r->used || memchr(r->data + r->used, 0, n) != NULL) {
        r->problem = what;
        return NULL;
    }
    if ((text = malloc((size_t)n + 1)) == NULL) {
        r->problem = "memory";
        return NULL;
    }
    memcpy(text, r->data + r->used, n);
    text[n] = '\0';
    r->used += n;
    return text;
}

static void take_blob(Reader *r, void *bytes, size_t expected, const char *what)
{
    uint64_t n = 0;
    if (take(r, &n, sizeof n, what) && n != expected)
        r->problem = what;
    take(r, bytes, expected, what);
}

static void take_parameters(Reader *r, Parameters *p, char *why, size_t n)
{
    size_t i;
    for (i = 0; i < N_VARIABLES && r->problem == NULL; i++) {
        const VariableInfo *v = &VARIABLES[i];
        char *f = (char *)p + v->offset;
        if (v->causality != CAUSALITY_PARAMETER)
            continue;
        if (v->type == TYPE_REAL) {
            if (take(r, f, sizeof(double), v->name) && !check_real_parameter(v, *(double *)f, why, n))
                r->problem = v->name;
        } else if (v->type == TYPE_BOOLEAN) {
            uint32_t x = take_u32(r, v->name);
            if (x > 1u)
                r->problem = v->name;
            *(fmi2Boolean *)f = (fmi2Boolean)x;
        } else {
            char *text = take_string(r, v->name);
            if (text != NULL) {
                *(char **)f = text;
                if (!check_string_parameter(v, text, why, n))
                    r->problem = v->name;
            }
        }
    }
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state)
{
    Instance *in = c;
    Reader r;
    Snapshot *s;
    char magic[sizeof STATE_MAGIC], why[MESSAGE_SIZE] = "", *token, *message;
    uint32_t format, order;
    uint64_t total = 0;
    if (in == NULL)
        return fmi2Error;
    if (bytes == NULL || state == NULL)
        return fail(in, "fmi2DeSerializeFMUstate", "NULL buffer or state");
    r.data = (const unsigned char *)bytes;
    r.size = size;
    r.used = 0;
    r.problem = NULL;
    if (!take(&r, magic, sizeof magic, "magic") || memcmp(magic, STATE_MAGIC, sizeof magic) != 0)
        return fail(in, "fmi2DeSerializeFMUstate", "%lu bytes that are not a serialized %s state",
                    (unsigned long)size, MODEL_NAME);
    format = take_u32(&r, "format");
    order = take_u32(&r, "byte order");
    take(&r, &total, sizeof total, "size");
    if (r.problem != NULL || format != STATE_FORMAT || order != 0x01020304u || total != size)
        return fail(in, "fmi2DeSerializeFMUstate", "state format %u, byte order %#x, %lu of %lu bytes: this binary "
                    "reads format %u, native byte order, complete states", (unsigned)format, (unsigned)order,
                    (unsigned long)size, (unsigned long)total, STATE_FORMAT);
    token = take_string(&r, "GUID");
    if (token == NULL || strcmp(token, INSTANTIATION_TOKEN) != 0) {
        free(token);
        return fail(in, "fmi2DeSerializeFMUstate", "the state was saved by another FMU or build (GUID differs)");
    }
    free(token);
    if ((s = calloc(1, sizeof *s)) == NULL)
        return fail(in, "fmi2DeSerializeFMUstate", "out of memory");
    s->mode = (Mode)take_u32(&r, "mode");
    s->error = (int)take_u32(&r, "error flag");
    if ((unsigned)s->mode > MODE_TERMINATED || (unsigned)s->error > 1u)
        r.problem = "mode";
    message = take_string(&r, "error message");
    if (message != NULL) {
        snprintf(s->error_message, sizeof s->error_message, "%s", message);
        free(message);
    }
    take(&r, &s->start_time, sizeof s->start_time, "start time");
    take(&r, &s->time, sizeof s->time, "time");
    take_blob(&r, &s->inputs, sizeof s->inputs, "inputs");
    take_parameters(&r, &s->parameters, why, sizeof why);
    take_parameters(&r, &s->model_parameters, why, sizeof why);
    take_blob(&r, &s->model, sizeof s->model, "model state");
    if (r.problem == NULL && r.used != size)
        r.problem = "trailing bytes";
    if (r.problem != NULL) {
        snapshot_free(s); /* frees the strings read so far; the others are NULL */
        return fail(in, "fmi2DeSerializeFMUstate", "corrupt state at %s%s%s", r.problem, *why ? ": " : "", why);
    }
    if (*state != NULL)
        snapshot_free(*state);
    *state = s;
    return fmi2OK;
}

/* --------------------------------------------------------- Model Exchange: not provided */

#define NOT_MODEL_EXCHANGE(function)                                                                             \
    {                                                                                                            \
        Instance *in = c;                                                                                        \
        if (in == NULL)                                                                                          \
            return fmi2Error;                                                                                    \
        return fail(in, function, "%s is a co-simulation FMU: Model Exchange functions are not provided",       \
                    MODEL_NAME);                                                                                 \
    }

fmi2Status fmi2EnterEventMode(fmi2Component c) NOT_MODEL_EXCHANGE("fmi2EnterEventMode")
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info)
{
    (void)info;
    NOT_MODEL_EXCHANGE("fmi2NewDiscreteStates")
}
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) NOT_MODEL_EXCHANGE("fmi2EnterContinuousTimeMode")
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean no_set_prior, fmi2Boolean *enter_event,
                                       fmi2Boolean *terminate)
{
    (void)no_set_prior;
    (void)enter_event;
    (void)terminate;
    NOT_MODEL_EXCHANGE("fmi2CompletedIntegratorStep")
}
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    (void)time;
    NOT_MODEL_EXCHANGE("fmi2SetTime")
}
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n)
{
    (void)x;
    (void)n;
    NOT_MODEL_EXCHANGE("fmi2SetContinuousStates")
}
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t n)
{
    (void)derivatives;
    (void)n;
    NOT_MODEL_EXCHANGE("fmi2GetDerivatives")
}
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real indicators[], size_t n)
{
    (void)indicators;
    (void)n;
    NOT_MODEL_EXCHANGE("fmi2GetEventIndicators")
}
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n)
{
    (void)x;
    (void)n;
    NOT_MODEL_EXCHANGE("fmi2GetContinuousStates")
}
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real nominals[], size_t n)
{
    (void)nominals;
    (void)n;
    NOT_MODEL_EXCHANGE("fmi2GetNominalsOfContinuousStates")
}
