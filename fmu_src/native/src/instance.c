/* The instance code both FMI versions share (instance.h says what it holds). It contains no
   model mathematics: it calls the model through model.h and reads the variables from the
   generated table in config.h/variables.c. Function names in messages come from the caller
   (``function``) or are spelled with the version's prefix (in->fmi), so each version's FMU
   names its own calls. */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "instance.h"

#define TIME_TOLERANCE 1e-9 /* relative (absolute below 1 s): a step must start where the last ended */
/* bump when the serialized layout or its meaning changes (8: Integer parameters; the plant's sensors, lag and
   wheel angles; 9: the controller's speed estimate and tracking monitor) */
#define STATE_FORMAT 9u

static const char STATE_MAGIC[8] = {'W', 'M', 'R', 'F', 'M', 'U', 'S', '\n'};

/* the categories of modelDescription.xml (generated from fmu_src/description.py LOG_CATEGORIES):
   logStatusWarning, logStatusDiscard, logStatusError, logStatusFatal, logAll, in this order */
static const char *const CATEGORIES[] = LOG_CATEGORIES;
#define N_CATEGORIES (sizeof CATEGORIES / sizeof CATEGORIES[0])
#define ALL_CATEGORIES ((1u << N_CATEGORIES) - 1u)

/* ------------------------------------------------------------------------- logging */

static void vlog(const Instance *in, Status status, const char *function, const char *format, va_list args)
{
    unsigned category = status == STATUS_WARNING ? 0u : status == STATUS_DISCARD ? 1u
                        : status == STATUS_ERROR ? 2u : status == STATUS_FATAL ? 3u : 4u;
    char text[2 * MESSAGE_SIZE];
    int used;
    if (!in->logging_on || in->emit == NULL || !(in->categories & (1u << category | 1u << 4)))
        return;
    used = snprintf(text, sizeof text, "%s: ", function);
    vsnprintf(text + used, sizeof text - (size_t)used, format, args);
    in->emit(in, status, CATEGORIES[category], text);
}

void instance_log(const Instance *in, Status status, const char *function, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    vlog(in, status, function, format, args);
    va_end(args);
}

Status instance_fail(Instance *in, const char *function, const char *format, ...)
{
    char text[MESSAGE_SIZE];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    instance_log(in, STATUS_ERROR, function, "%s", text);
    if (!in->now.error) {
        in->now.error = 1;
        snprintf(in->now.error_message, sizeof in->now.error_message, "%.40s: %.400s", function, text);
    }
    return STATUS_ERROR;
}

Status instance_refuse_if_latched(Instance *in, const char *function)
{
    if (!in->now.error)
        return STATUS_OK;
    instance_log(in, STATUS_ERROR, function, "refused: the instance is in error since %s (use %sReset)",
                 in->now.error_message, in->fmi);
    return STATUS_ERROR;
}

/* ----------------------------------------------------------------- the state machine */

#define IN(mode) (1u << (mode))
#define LATCHED (1u << (LAST_MODE + 1)) /* FMI 2.0's state "error"; FMI 3.0's Terminated after fmi3Error */
#define ALL_MODES (IN(MODE_INSTANTIATED) | IN(MODE_INITIALIZATION) | IN(MODE_STEPPING) | IN(MODE_STEP_FAILED) \
                   | IN(MODE_TERMINATED) | IN(MODE_EVENT) | IN(MODE_CONTINUOUS))
#define INITIALIZED (IN(MODE_STEPPING) | IN(MODE_EVENT) | IN(MODE_CONTINUOUS)) /* FMI 3.0's super state */
#define EVALUATED (IN(MODE_INITIALIZATION) | IN(MODE_EVENT) | IN(MODE_CONTINUOUS) | IN(MODE_TERMINATED) | LATCHED)
#define CO_SIMULATION_MODES (IN(MODE_INSTANTIATED) | IN(MODE_INITIALIZATION) | IN(MODE_STEPPING) \
                             | IN(MODE_STEP_FAILED) | IN(MODE_TERMINATED))
#define MODEL_EXCHANGE_MODES (IN(MODE_INSTANTIATED) | IN(MODE_INITIALIZATION) | IN(MODE_EVENT) | IN(MODE_CONTINUOUS) \
                              | IN(MODE_TERMINATED))

typedef enum { EITHER, CO_SIMULATION_ONLY, MODEL_EXCHANGE_ONLY } Needs;

/* Where each call is allowed, as FMI 2.0.4 (section 4.2.4 for co-simulation, 3.2.3 for model exchange) and FMI
   3.0.2 (sections 2.3, 3.2 and 4.2) have it, for the states these FMUs reach (the modes and the error latch),
   and which interface it belongs to. A latched FMI 3.0 instance is in Terminated: wherever Terminated is
   allowed, so is LATCHED. 0: the version has no such call, or these FMUs never reach its states. */
static const struct { unsigned fmi2, fmi3; Needs needs; } STATE_MACHINE[N_CALLS] = {
    [CALL_SETUP_EXPERIMENT] = {IN(MODE_INSTANTIATED), 0, EITHER},
    [CALL_ENTER_INITIALIZATION] = {IN(MODE_INSTANTIATED), IN(MODE_INSTANTIATED), EITHER},
    [CALL_EXIT_INITIALIZATION] = {IN(MODE_INITIALIZATION), IN(MODE_INITIALIZATION), EITHER},
    [CALL_TERMINATE] = {IN(MODE_STEPPING) | IN(MODE_STEP_FAILED) | IN(MODE_EVENT) | IN(MODE_CONTINUOUS), INITIALIZED,
                        EITHER},
    /* FMI 3.0.2: in Instantiated the getters return the start values; after an error, values for debugging */
    [CALL_GET] = {(ALL_MODES & ~IN(MODE_INSTANTIATED)) | LATCHED, ALL_MODES | LATCHED, EITHER},
    [CALL_SET_CONTINUOUS] = {IN(MODE_INSTANTIATED) | IN(MODE_INITIALIZATION) | INITIALIZED,
                             IN(MODE_INSTANTIATED) | IN(MODE_INITIALIZATION) | INITIALIZED, EITHER},
    [CALL_SET_DISCRETE] = {IN(MODE_INSTANTIATED) | IN(MODE_INITIALIZATION) | IN(MODE_STEPPING) | IN(MODE_EVENT),
                           IN(MODE_INSTANTIATED) | IN(MODE_INITIALIZATION) | IN(MODE_STEPPING) | IN(MODE_EVENT),
                           EITHER},
    [CALL_DO_STEP] = {IN(MODE_STEPPING), IN(MODE_STEPPING), CO_SIMULATION_ONLY},
    [CALL_STATUS] = {IN(MODE_STEPPING) | IN(MODE_STEP_FAILED) | IN(MODE_TERMINATED), 0, CO_SIMULATION_ONLY},
    [CALL_DIRECTIONAL_DERIVATIVE] = {(ALL_MODES & ~IN(MODE_INSTANTIATED)) | LATCHED,
                                     IN(MODE_INITIALIZATION) | INITIALIZED | IN(MODE_TERMINATED) | LATCHED, EITHER},
    [CALL_INPUT_DERIVATIVES] = {IN(MODE_INSTANTIATED) | IN(MODE_INITIALIZATION) | IN(MODE_STEPPING), 0,
                                CO_SIMULATION_ONLY},
    [CALL_OUTPUT_DERIVATIVES] = {IN(MODE_STEPPING) | IN(MODE_STEP_FAILED) | IN(MODE_TERMINATED) | LATCHED,
                                 IN(MODE_STEPPING) | IN(MODE_TERMINATED) | LATCHED, CO_SIMULATION_ONLY},
    [CALL_ENTER_CONFIGURATION] = {0, IN(MODE_INSTANTIATED) | INITIALIZED, EITHER},
    [CALL_EXIT_CONFIGURATION] = {0, 0, EITHER},
    [CALL_ANYWHERE] = {ALL_MODES | LATCHED, ALL_MODES | LATCHED, EITHER},
    [CALL_ENTER_STEP_MODE] = {0, IN(MODE_EVENT), CO_SIMULATION_ONLY},
    [CALL_ENTER_EVENT_MODE] = {IN(MODE_EVENT) | IN(MODE_CONTINUOUS), IN(MODE_CONTINUOUS), MODEL_EXCHANGE_ONLY},
    [CALL_UPDATE_DISCRETE_STATES] = {IN(MODE_EVENT), IN(MODE_EVENT), MODEL_EXCHANGE_ONLY},
    [CALL_ENTER_CONTINUOUS_TIME_MODE] = {IN(MODE_EVENT), IN(MODE_EVENT), MODEL_EXCHANGE_ONLY},
    [CALL_COMPLETED_INTEGRATOR_STEP] = {IN(MODE_CONTINUOUS), IN(MODE_CONTINUOUS), MODEL_EXCHANGE_ONLY},
    [CALL_SET_TIME] = {IN(MODE_CONTINUOUS), IN(MODE_CONTINUOUS), MODEL_EXCHANGE_ONLY},
    [CALL_SET_STATES] = {IN(MODE_CONTINUOUS), IN(MODE_CONTINUOUS), MODEL_EXCHANGE_ONLY},
    [CALL_GET_EVALUATED] = {EVALUATED, EVALUATED, MODEL_EXCHANGE_ONLY},
    [CALL_GET_NOMINALS] = {EVALUATED | IN(MODE_INSTANTIATED), EVALUATED, MODEL_EXCHANGE_ONLY},
    [CALL_GET_NUMBER_OF] = {0, IN(MODE_INSTANTIATED) | IN(MODE_EVENT), MODEL_EXCHANGE_ONLY},
};

/* the states by each version's names, and where the instance is (FMI 2.0: how it got there) */
static const char *const STATE_NAMES[2][LAST_MODE + 1] = {
    {"instantiated", "initializationMode", "stepComplete", "stepFailed", "terminated", "Event Mode",
     "Continuous-Time Mode"},
    {"Instantiated", "Initialization Mode", "Step Mode", "Step Mode", "Terminated", "Event Mode",
     "Continuous-Time Mode"}};
static const char *const STATE_GLOSSES[2][LAST_MODE + 1] = {
    {", before fmi2ExitInitializationMode", ", before fmi2ExitInitializationMode", "", ", after a discarded step",
     ", after fmi2Terminate", "", ""},
    {"", "", "", "", "", "", ""}};

/* a call of the other interface: refused, naming both */
static int wrong_interface(Instance *in, const char *function, Needs needs)
{
    int model_exchange = in->interface == INTERFACE_MODEL_EXCHANGE;
    if (needs == EITHER || (needs == MODEL_EXCHANGE_ONLY) == model_exchange)
        return 0;
    if (needs == MODEL_EXCHANGE_ONLY && N_STATES == 0)
        instance_fail(in, function, "%s is a co-simulation FMU: Model Exchange functions are not provided", MODEL_NAME);
    else
        instance_fail(in, function, "a %s function: this instance was made for %s", model_exchange ? "co-simulation"
                      : "model-exchange", model_exchange ? "model exchange" : "co-simulation");
    return 1;
}

int instance_allowed(Instance *in, const char *function, Call call)
{
    unsigned where = in->version == 2 ? STATE_MACHINE[call].fmi2 : STATE_MACHINE[call].fmi3;
    unsigned ours = in->interface == INTERFACE_MODEL_EXCHANGE ? MODEL_EXCHANGE_MODES : CO_SIMULATION_MODES;
    const int v = in->version == 2 ? 0 : 1;
    char list[160] = "";
    int mode;
    if (wrong_interface(in, function, STATE_MACHINE[call].needs))
        return 0;
    if (in->now.error) {
        if (where & LATCHED)
            return 1;
        instance_refuse_if_latched(in, function);
        return 0;
    }
    if (where & IN(in->now.mode))
        return 1;
    for (mode = 0; mode <= LAST_MODE; mode++)
        if (where & ours & IN(mode) && !strstr(list, STATE_NAMES[v][mode]))
            snprintf(list + strlen(list), sizeof list - strlen(list), "%s%s", list[0] ? ", " : "",
                     STATE_NAMES[v][mode]);
    instance_fail(in, function, "not allowed in %s%s (the FMI %d.0 %s state machine allows it %s%s; %sReset starts "
                  "again)", STATE_NAMES[v][in->now.mode], STATE_GLOSSES[v][in->now.mode], in->version,
                  in->interface == INTERFACE_MODEL_EXCHANGE ? "model-exchange" : "co-simulation",
                  list[0] ? "in " : "in no state these FMUs reach", list, in->fmi);
    return 0;
}

Status instance_set_debug_logging(Instance *in, const char *function, int logging_on, size_t n,
                                  const char *const categories[])
{
    unsigned selected = 0;
    size_t i, k;
    if (n > 0 && categories == NULL)
        return instance_fail(in, function, "nCategories = %lu but categories is NULL", (unsigned long)n);
    for (i = 0; i < n; i++) {
        for (k = 0; k < N_CATEGORIES; k++)
            if (categories[i] != NULL && strcmp(categories[i], CATEGORIES[k]) == 0)
                break;
        if (k == N_CATEGORIES)
            return instance_fail(in, function, "unknown log category '%.64s' (known: logStatusWarning, "
                                 "logStatusDiscard, logStatusError, logStatusFatal, logAll)",
                                 categories[i] != NULL ? categories[i] : "(null)");
        selected |= 1u << k;
    }
    if (n == 0) {
        in->logging_on = logging_on;
        in->categories = ALL_CATEGORIES;
    } else if (logging_on) {
        in->logging_on = 1;
        in->categories = selected;
    } else {
        in->categories &= ~selected;
    }
    return STATUS_OK;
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
        else if (v->type == TYPE_INTEGER)
            *(ModelInteger *)field = (ModelInteger)v->start;
        else if (v->type == TYPE_BOOLEAN)
            *(ModelBoolean *)field = v->start != 0.0;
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
            : v->type == TYPE_INTEGER ? *(const ModelInteger *)x != *(const ModelInteger *)y
            : v->type == TYPE_BOOLEAN ? *(const ModelBoolean *)x != *(const ModelBoolean *)y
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

/* The bounds of an Integer parameter (plant/parameters.py check_value); long: a value out of ModelInteger's
   range is refused, not wrapped. */
static int check_integer_parameter(const VariableInfo *v, long value, char *why, size_t n)
{
    if ((double)value >= v->low && (double)value <= v->high)
        return 1;
    snprintf(why, n, "parameter %s = %ld must be a whole number from %.17g to %.17g (%s)", v->name, value, v->low,
             v->high, v->unit);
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

static Status build(Instance *in, const char *function)
{
    char why[MESSAGE_SIZE] = "";
    ModelConstants *constants = NULL;
    Parameters params;
    if (!copy_parameters(&params, &in->now.parameters))
        return instance_fail(in, function, "out of memory");
    if (model_build(&params, &constants, why, sizeof why) != MODEL_OK) {
        free_parameters(&params);
        return instance_fail(in, function, "%s", why);
    }
    model_free(in->constants);
    free_parameters(&in->now.model_parameters);
    in->constants = constants;
    in->now.model_parameters = params;
    return STATUS_OK;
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

Instance *instance_new(size_t size, const char *name, const char *fmi, Interface interface, Emit *emit,
                       int logging_on)
{
    Instance *in = calloc(1, size);
    if (in == NULL)
        return NULL;
    in->fmi = fmi;
    in->version = strcmp(fmi, "fmi3") == 0 ? 3 : 2;
    in->interface = interface;
    in->emit = emit;
    in->logging_on = logging_on;
    in->categories = ALL_CATEGORIES;
    in->name = copy_string(name != NULL ? name : "");
    if (in->name == NULL) {
        free(in);
        return NULL;
    }
    return in;
}

Instance *instance_start(Instance *in, const char *function)
{
    if (fresh(in) == NULL) {
        instance_log(in, STATUS_ERROR, function, "out of memory");
        instance_free(in);
        return NULL;
    }
    return in;
}

void instance_free(Instance *in)
{
    if (in == NULL)
        return;
    release(in);
    free(in->name);
    free(in);
}

Status instance_reset(Instance *in, const char *function)
{
    release(in);
    if (fresh(in) == NULL) {
        instance_log(in, STATUS_ERROR, function, "out of memory");
        return STATUS_ERROR;
    }
    return STATUS_OK;
}

/* ------------------------------------------------------- initialisation and steps */

/* What a call that completed with a warning returns: the choice of the model's parameter
   WARNING_STATUS_REFERENCE (config.h), whose choices are in the order of the statuses (ok, warning,
   discard); fmi2Warning / fmi3Warning for a model without it. Read from the parameters the model was
   built with: the ones in force. */
static Status warning_status(const Instance *in)
{
#ifdef WARNING_STATUS_REFERENCE
    const VariableInfo *v = &VARIABLES[WARNING_STATUS_REFERENCE];
    const char *choice = *(const char *const *)((const char *)&in->now.model_parameters + v->offset);
    int k;
    for (k = 0; v->choices[k] != NULL; k++)
        if (strcmp(v->choices[k], choice) == 0)
            return (Status)k;
#else
    (void)in;
#endif
    return STATUS_WARNING;
}

Status instance_setup(Instance *in, const char *function, double start_time)
{
    if (!isfinite(start_time))
        return instance_fail(in, function, "startTime = %.17g must be finite", start_time);
    in->now.start_time = start_time;
    return STATUS_OK;
}

Status instance_exit_initialization(Instance *in, const char *function)
{
    char why[MESSAGE_SIZE] = "";
    ModelState model;
    ModelStatus status;
    if (build(in, function) != STATUS_OK)
        return STATUS_ERROR;
#if N_STATES > 0
    if (in->interface == INTERFACE_MODEL_EXCHANGE && model_exchange_refusal(in->constants, why, sizeof why) != MODEL_OK)
        return instance_fail(in, function, "%s", why);
#endif
    model_reset(in->constants, &model, in->now.start_time);
    status = model_start(in->constants, &model, in->now.start_time, &in->now.inputs, why, sizeof why);
    if (status != MODEL_OK && status != MODEL_WARNING)
        return instance_fail(in, function, "%s", why);
    if (status == MODEL_WARNING) {
        if (warning_status(in) == STATUS_DISCARD) /* no discard here: the run does not start */
            return instance_fail(in, function, "%s (refused: fmi.warning_status = 'discard')", why);
        instance_log(in, STATUS_WARNING, function, "%s", why);
    }
    in->now.model = model;
    in->now.time = in->now.start_time;
    model_outputs(in->constants, &in->now.model, &in->outputs);
    return status == MODEL_WARNING ? warning_status(in) : STATUS_OK;
}

Status instance_step(Instance *in, const char *function, double t, double h)
{
    char why[MESSAGE_SIZE]; /* only its first byte is set: a step clears no bytes it never reads */
    double now = in->now.time;
    ModelState before;
    ModelStatus status;
    why[0] = '\0';
    /* a positive finite step that starts where the last one ended (NaN fails every comparison) */
    if (!(h > 0.0 && h < INFINITY && fabs(t - now) <= TIME_TOLERANCE * (fabs(now) > 1.0 ? fabs(now) : 1.0))) {
        if (!(h > 0.0 && h < INFINITY))
            return instance_fail(in, function, "communicationStepSize = %.17g s must be positive and finite", h);
        return instance_fail(in, function, "currentCommunicationPoint = %.17g s does not match the time of this "
                             "FMU, %.17g s", t, now);
    }
    if (in->keep_state_on_discard)
        before = in->now.model;
    status = model_step(in->constants, &in->now.model, t, h, &in->now.inputs, why, sizeof why);
    if (status == MODEL_ERROR)
        return instance_fail(in, function, "at t = %.17g s, h = %.17g s: %s", t, h, why);
    if (status == MODEL_WARNING && warning_status(in) == STATUS_DISCARD) {
        status = MODEL_DISCARD;
        strncat(why, " (refused: fmi.warning_status = 'discard')", MESSAGE_SIZE - strlen(why) - 1);
    }
    if (status == MODEL_DISCARD) {
        if (in->keep_state_on_discard) { /* the FMU is as before the call */
            in->now.model = before;
            instance_log(in, STATUS_DISCARD, function, "step discarded at t = %.17g s, h = %.17g s: %s (the FMU "
                         "is as before the call)", t, h, why);
        } else { /* the model state may be half advanced: latch, so that it never steps again */
            instance_log(in, STATUS_DISCARD, function, "step discarded at t = %.17g s, h = %.17g s: %s", t, h, why);
            in->now.mode = MODE_STEP_FAILED;
        }
        return STATUS_DISCARD;
    }
    in->now.time = t + h; /* the master's clock, not a running sum */
    model_outputs(in->constants, &in->now.model, &in->outputs);
    if (status == MODEL_WARNING) {
        instance_log(in, STATUS_WARNING, function, "at t = %.17g s, h = %.17g s: %s", t, h, why);
        return warning_status(in);
    }
    return STATUS_OK;
}

/* ------------------------------------------------------------------ get and set */

/* FMI 3.0's independent variable, read as the instance's time (instance_field) */
static const VariableInfo TIME_VARIABLE = {"time", TYPE_REAL, CAUSALITY_INDEPENDENT, 0, 0.0, "", -INFINITY, INFINITY, 0,
                                           NULL, "s"};

const VariableInfo *instance_lookup_failed(Instance *in, const char *function, unsigned vr, VariableType type)
{
    static const char *const TYPE_NAMES[] = {"Real", "Boolean", "String", "Integer"};
    if (vr == N_VARIABLES && in->time_is_variable && type == TYPE_REAL)
        return &TIME_VARIABLE;
    if (vr >= N_VARIABLES)
        instance_fail(in, function, "valueReference %u is not a variable of %s", vr, MODEL_NAME);
    else
        instance_fail(in, function, "%s (valueReference %u) is a %s variable, not %s", VARIABLES[vr].name, vr,
                      TYPE_NAMES[VARIABLES[vr].type], TYPE_NAMES[type]);
    return NULL;
}

Status instance_arrays(Instance *in, const char *function, size_t n, const void *vr, const void *value)
{
    if (n > 0 && (vr == NULL || value == NULL))
        return instance_fail(in, function, "NULL array for %lu values", (unsigned long)n);
    return STATUS_OK;
}

Status instance_begin_get(Instance *in, const char *function, size_t n, const void *vr, const void *value)
{
    if (!instance_allowed(in, function, CALL_GET) || instance_arrays(in, function, n, vr, value) != STATUS_OK)
        return STATUS_ERROR;
    instance_initial_outputs(in);
    return STATUS_OK;
}

Status instance_begin_set(Instance *in, const char *function, Call call, size_t n, const void *vr, const void *value)
{
    if (!instance_allowed(in, function, call))
        return STATUS_ERROR;
    return instance_arrays(in, function, n, vr, value);
}

Status instance_none_of(Instance *in, const char *function, const char *type, size_t n, const void *vr,
                        const void *value)
{
    if (instance_arrays(in, function, n, vr, value) != STATUS_OK)
        return STATUS_ERROR;
    if (n > 0)
        return instance_fail(in, function, "valueReference %u: %s has no %s variables", *(const unsigned *)vr,
                             MODEL_NAME, type);
    return STATUS_OK;
}

void instance_initial_outputs(Instance *in)
{
#ifdef MODEL_OUTPUTS_IN_INITIALIZATION
    /* A model whose outputs need no inputs (model_state.h defines MODEL_OUTPUTS_IN_INITIALIZATION) reads in
       initialisation mode as its reset values for the parameters set so far, at the start time: hosts that
       pass values before ExitInitializationMode pass these. A refusal leaves the outputs as they were;
       ExitInitializationMode reports it. */
    char why[MESSAGE_SIZE];
    ModelConstants *constants = NULL;
    ModelState model;
    if (in->now.mode != MODE_INITIALIZATION || in->now.error
        || model_build(&in->now.parameters, &constants, why, sizeof why) != MODEL_OK)
        return;
    model_reset(constants, &model, in->now.start_time);
    model_outputs(constants, &model, &in->outputs);
    model_free(constants);
#else
    (void)in;
#endif
}

#if N_STATES > 0
double instance_derivative(Instance *in, const VariableInfo *v)
{
    double dx[N_STATES];
    model_derivatives(in->constants, &in->now.model, dx);
    return dx[v->offset];
}
#endif

/* whether a value may be set now; logs and latches the reason if not */
static int can_set(Instance *in, const char *function, const VariableInfo *v)
{
    if (v->causality == CAUSALITY_OUTPUT || v->causality == CAUSALITY_LOCAL || v->causality == CAUSALITY_INDEPENDENT) {
        instance_fail(in, function, "%s is %s: it cannot be set", v->name,
                      v->causality == CAUSALITY_OUTPUT ? "an output" : v->causality == CAUSALITY_LOCAL
                      ? "the derivative of a continuous state" : "the independent variable");
        return 0;
    }
    if (v->causality == CAUSALITY_PARAMETER && in->now.mode != MODE_INSTANTIATED
        && in->now.mode != MODE_INITIALIZATION) {
        instance_fail(in, function, "parameter %s is fixed: it cannot be set after %sExitInitializationMode "
                      "(use %sReset, then set it before initialisation)", v->name, in->fmi, in->fmi);
        return 0;
    }
    return 1;
}

Status instance_set_real_checked(Instance *in, const char *function, const VariableInfo *v, double value)
{
    char why[MESSAGE_SIZE];
    if (!can_set(in, function, v))
        return STATUS_ERROR;
    if (v->causality == CAUSALITY_INPUT) {
        if (!isfinite(value))
            return instance_fail(in, function, "input %s = %.17g rejected: inputs must be finite", v->name, value);
    } else if (!check_real_parameter(v, value, why, sizeof why)) {
        return instance_fail(in, function, "%s", why);
    }
    *(double *)instance_field(in, v) = value;
    return STATUS_OK;
}

Status instance_set_boolean(Instance *in, const char *function, const VariableInfo *v, int value)
{
    if (!can_set(in, function, v))
        return STATUS_ERROR;
    *(ModelBoolean *)instance_field(in, v) = value != 0; /* any non-zero value is true, as in C (and in pythonfmu) */
    return STATUS_OK;
}

Status instance_set_integer(Instance *in, const char *function, const VariableInfo *v, long value)
{
    char why[MESSAGE_SIZE];
    if (!can_set(in, function, v))
        return STATUS_ERROR;
    if (!check_integer_parameter(v, value, why, sizeof why))
        return instance_fail(in, function, "%s", why);
    *(ModelInteger *)instance_field(in, v) = (ModelInteger)value;
    return STATUS_OK;
}

Status instance_set_string(Instance *in, const char *function, const VariableInfo *v, const char *value)
{
    char why[MESSAGE_SIZE];
    char *copy;
    if (!can_set(in, function, v))
        return STATUS_ERROR;
    if (value == NULL)
        return instance_fail(in, function, "parameter %s: NULL string", v->name);
    if (!is_utf8(value))
        return instance_fail(in, function, "parameter %s: the text is not UTF-8", v->name);
    if (!check_string_parameter(v, value, why, sizeof why))
        return instance_fail(in, function, "%s", why);
    if ((copy = copy_string(value)) == NULL)
        return instance_fail(in, function, "parameter %s: out of memory", v->name);
    free((char *)*string_slot(&in->now.parameters, v));
    *string_slot(&in->now.parameters, v) = copy;
    return STATUS_OK;
}

/* ------------------------------------------------------------- Model Exchange */

void instance_refresh(Instance *in)
{
#if N_STATES > 0
    double x[N_STATES];
    if (in->interface != INTERFACE_MODEL_EXCHANGE
        || (in->now.mode != MODE_EVENT && in->now.mode != MODE_CONTINUOUS))
        return;
    model_get_states(&in->now.model, x);
    model_set_states(in->constants, &in->now.model, in->now.time, x, &in->now.inputs);
    model_outputs(in->constants, &in->now.model, &in->outputs);
#else
    (void)in;
#endif
}

#if N_STATES > 0
static const unsigned STATE_VARIABLES[N_STATES] = STATE_REFERENCES;

static Status state_vector(Instance *in, const char *function, const void *x, size_t n)
{
    if (x == NULL && n > 0)
        return instance_fail(in, function, "NULL array for %lu continuous states", (unsigned long)n);
    if (n != N_STATES)
        return instance_fail(in, function, "%lu continuous states asked for: %s has %d", (unsigned long)n,
                             MODEL_NAME, N_STATES);
    return STATUS_OK;
}

Status instance_set_time(Instance *in, const char *function, double time)
{
    if (!isfinite(time))
        return instance_fail(in, function, "time = %.17g rejected: it must be finite", time);
    in->now.time = time;
    instance_refresh(in);
    return STATUS_OK;
}

Status instance_set_states(Instance *in, const char *function, const double x[], size_t n)
{
    size_t i;
    if (state_vector(in, function, x, n) != STATUS_OK)
        return STATUS_ERROR;
    for (i = 0; i < n; i++)
        if (!isfinite(x[i]))
            return instance_fail(in, function, "continuous state %s = %.17g rejected: states must be finite",
                                 VARIABLES[STATE_VARIABLES[i]].name, x[i]);
    model_set_states(in->constants, &in->now.model, in->now.time, x, &in->now.inputs);
    model_outputs(in->constants, &in->now.model, &in->outputs);
    return STATUS_OK;
}

Status instance_get_states(Instance *in, const char *function, double x[], size_t n)
{
    if (state_vector(in, function, x, n) != STATUS_OK)
        return STATUS_ERROR;
    model_get_states(&in->now.model, x);
    return STATUS_OK;
}

Status instance_get_derivatives(Instance *in, const char *function, double dx[], size_t n)
{
    if (state_vector(in, function, dx, n) != STATUS_OK)
        return STATUS_ERROR;
    model_derivatives(in->constants, &in->now.model, dx);
    return STATUS_OK;
}

Status instance_get_nominals(Instance *in, const char *function, double nominals[], size_t n)
{
    size_t i;
    if (state_vector(in, function, nominals, n) != STATUS_OK)
        return STATUS_ERROR;
    for (i = 0; i < n; i++)
        nominals[i] = 1.0; /* no better scale is known: m, rad, m/s and rad/s of order one */
    return STATUS_OK;
}
#endif

/* ------------------------------------------------------------------------ FMU state */

/* whether an instance of this interface and version can be in ``mode`` */
static int mode_fits(const Instance *in, Mode mode)
{
    if (mode == MODE_STEPPING || mode == MODE_STEP_FAILED)
        return in->interface == INTERFACE_CO_SIMULATION && !(mode == MODE_STEP_FAILED && in->keep_state_on_discard);
    if (mode == MODE_EVENT || mode == MODE_CONTINUOUS)
        return in->interface == INTERFACE_MODEL_EXCHANGE;
    return 1;
}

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

Status instance_get_state(Instance *in, const char *function, void **state)
{
    Snapshot *s;
    if (state == NULL)
        return instance_fail(in, function, "NULL pointer for the state");
    if ((s = snapshot_copy(&in->now)) == NULL)
        return instance_fail(in, function, "out of memory");
    if (*state != NULL) /* a non-NULL state is overwritten */
        snapshot_free(*state);
    *state = s;
    return STATUS_OK;
}

Status instance_set_state(Instance *in, const char *function, const void *state)
{
    Snapshot *s;
    if (state == NULL)
        return instance_fail(in, function, "NULL state");
    if (!mode_fits(in, ((const Snapshot *)state)->mode))
        return instance_fail(in, function, "the state was saved by an instance of the other interface "
                             "(co-simulation or model exchange)");
    if ((s = snapshot_copy(state)) == NULL)
        return instance_fail(in, function, "out of memory");
    if (!same_parameters(&s->model_parameters, &in->now.model_parameters)) {
        /* a state of another parameter set: the constants are derived from the parameters */
        char why[MESSAGE_SIZE] = "";
        ModelConstants *constants = NULL;
        if (model_build(&s->model_parameters, &constants, why, sizeof why) != MODEL_OK) {
            snapshot_free(s);
            return instance_fail(in, function, "cannot rebuild the model of the saved state: %s", why);
        }
        model_free(in->constants);
        in->constants = constants;
    }
    free_parameters(&in->now.parameters);
    free_parameters(&in->now.model_parameters);
    in->now = *s;
    free(s); /* its strings now belong to the instance */
    model_outputs(in->constants, &in->now.model, &in->outputs);
    return STATUS_OK;
}

void instance_free_state(void **state)
{
    if (state != NULL) {
        snapshot_free(*state);
        *state = NULL;
    }
}

/* Serialized layout (native byte order and struct layout; all checked when reading):
   magic[8] format:u32 byte_order:u32 total:u64 token:string
   mode:i32 error:i32 error_message:string start_time:f64 time:f64
   inputs:blob parameters:values model_parameters:values model:blob
   where string = u32 length + bytes (no NUL), blob = u64 size + bytes, values = one entry per
   parameter in table order (Real f64, Integer i32, Boolean i32, String string). */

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
        else if (v->type == TYPE_INTEGER)
            put(w, f, sizeof(ModelInteger));
        else if (v->type == TYPE_BOOLEAN)
            put_u32(w, (uint32_t) * (const ModelBoolean *)f);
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

Status instance_serialized_size(Instance *in, const char *function, const void *state, size_t *size)
{
    Writer w = {NULL, 0, 0};
    if (state == NULL || size == NULL)
        return instance_fail(in, function, "NULL state or size");
    serialize(&w, state);
    *size = w.used;
    return STATUS_OK;
}

Status instance_serialize(Instance *in, const char *function, const char *size_function, const void *state,
                          unsigned char *bytes, size_t size)
{
    Writer count = {NULL, 0, 0}, w;
    if (state == NULL || bytes == NULL)
        return instance_fail(in, function, "NULL state or buffer");
    serialize(&count, state);
    if (size < count.used)
        return instance_fail(in, function, "buffer of %lu bytes, the state needs %lu (%s)", (unsigned long)size,
                             (unsigned long)count.used, size_function);
    w.data = bytes;
    w.size = size;
    w.used = 0;
    serialize(&w, state);
    return STATUS_OK;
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
        } else if (v->type == TYPE_INTEGER) {
            if (take(r, f, sizeof(ModelInteger), v->name) && !check_integer_parameter(v, *(ModelInteger *)f, why, n))
                r->problem = v->name;
        } else if (v->type == TYPE_BOOLEAN) {
            uint32_t x = take_u32(r, v->name);
            if (x > 1u)
                r->problem = v->name;
            *(ModelBoolean *)f = (ModelBoolean)x;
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

Status instance_deserialize(Instance *in, const char *function, const unsigned char *bytes, size_t size,
                            void **state)
{
    Reader r;
    Snapshot *s;
    char magic[sizeof STATE_MAGIC], why[MESSAGE_SIZE] = "", *token, *message;
    uint32_t format, order, mode;
    uint64_t total = 0;
    if (bytes == NULL || state == NULL)
        return instance_fail(in, function, "NULL buffer or state");
    r.data = bytes;
    r.size = size;
    r.used = 0;
    r.problem = NULL;
    if (!take(&r, magic, sizeof magic, "magic") || memcmp(magic, STATE_MAGIC, sizeof magic) != 0)
        return instance_fail(in, function, "%lu bytes that are not a serialized %s state", (unsigned long)size,
                             MODEL_NAME);
    format = take_u32(&r, "format");
    order = take_u32(&r, "byte order");
    take(&r, &total, sizeof total, "size");
    if (r.problem != NULL || format != STATE_FORMAT || order != 0x01020304u || total != size)
        return instance_fail(in, function, "state format %u, byte order %#x, %lu of %lu bytes: this binary "
                             "reads format %u, native byte order, complete states", (unsigned)format,
                             (unsigned)order, (unsigned long)size, (unsigned long)total, STATE_FORMAT);
    token = take_string(&r, "GUID");
    if (token == NULL || strcmp(token, INSTANTIATION_TOKEN) != 0) {
        free(token);
        return instance_fail(in, function, "the state was saved by another FMU or build (%s differs)",
                             strcmp(in->fmi, "fmi2") == 0 ? "GUID" : "instantiationToken");
    }
    free(token);
    if ((s = calloc(1, sizeof *s)) == NULL)
        return instance_fail(in, function, "out of memory");
    mode = take_u32(&r, "mode");
    s->error = (int)take_u32(&r, "error flag");
    if (mode > (uint32_t)LAST_MODE || !mode_fits(in, (Mode)mode) || (unsigned)s->error > 1u)
        r.problem = "mode";
    s->mode = mode > (uint32_t)LAST_MODE ? MODE_INSTANTIATED : (Mode)mode;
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
        return instance_fail(in, function, "corrupt state at %s%s%s", r.problem, *why ? ": " : "", why);
    }
    if (*state != NULL)
        snapshot_free(*state);
    *state = s;
    return STATUS_OK;
}
