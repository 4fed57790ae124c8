/* The FMI 2.0 entry points: the calling sequence of FMI 2.0 (co-simulation, and model exchange
   for a model with continuous states), its types and names; the work is done by the shared
   instance code (instance.c), which the FMI 3.0 entry points (fmi3Functions.c) call too.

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
   (fmi2SetDebugLogging); the categories are those of modelDescription.xml. */
#include <string.h>

#include "fmi2Functions.h"
#include "instance.h"

typedef struct {
    Instance base; /* first: an fmi2Component is an Instance */
    fmi2CallbackFunctions callbacks;
} Fmi2Instance;

static void emit(const Instance *in, Status status, const char *category, const char *text)
{
    const Fmi2Instance *self = (const Fmi2Instance *)in;
    /* the logger takes a printf format: pass the text as an argument, never as the format */
    if (self->callbacks.logger != NULL)
        self->callbacks.logger(self->callbacks.componentEnvironment, in->name, (fmi2Status)status, category, "%s",
                               text);
}

#define ME(in) ((in)->interface == INTERFACE_MODEL_EXCHANGE)

/* a co-simulation function called on a model-exchange instance: refused */
static int not_co_simulation(Instance *in, const char *function)
{
    if (!ME(in))
        return 0;
    instance_fail(in, function, "a co-simulation function: this instance was made for model exchange "
                  "(fmuType = fmi2ModelExchange)");
    return 1;
}

/* -------------------------------------------------------------------- life cycle */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String token, fmi2String resources,
                              const fmi2CallbackFunctions *callbacks, fmi2Boolean visible, fmi2Boolean logging_on)
{
    Instance *in;
    int model_exchange = type == fmi2ModelExchange && N_STATES > 0;
    (void)resources;
    (void)visible;
    if (callbacks == NULL || callbacks->logger == NULL)
        return NULL; /* FMI 2.0 requires a logger; there is nobody to tell */
    in = instance_new(sizeof(Fmi2Instance), name, "fmi2",
                      model_exchange ? INTERFACE_MODEL_EXCHANGE : INTERFACE_CO_SIMULATION, emit,
                      logging_on != fmi2False);
    if (in == NULL)
        return NULL;
    ((Fmi2Instance *)in)->callbacks = *callbacks;
    if ((type != fmi2CoSimulation && !model_exchange) || token == NULL || strcmp(token, INSTANTIATION_TOKEN) != 0) {
        instance_log(in, STATUS_ERROR, "fmi2Instantiate",
                     type != fmi2CoSimulation && !model_exchange
                         ? "%s is a co-simulation FMU only (fmuType = fmi2CoSimulation)"
                         : "%s: the GUID does not match this binary's " INSTANTIATION_TOKEN, MODEL_NAME);
        instance_free(in);
        return NULL;
    }
    return instance_start(in, "fmi2Instantiate");
}

void fmi2FreeInstance(fmi2Component c) { instance_free(c); }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean logging_on, size_t n, const fmi2String categories[])
{
    if (c == NULL)
        return fmi2Error;
    return (fmi2Status)instance_set_debug_logging(c, "fmi2SetDebugLogging", logging_on != fmi2False, n, categories);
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
    if (instance_refuse_if_latched(in, "fmi2SetupExperiment") != STATUS_OK)
        return fmi2Error;
    if (in->now.mode != MODE_INSTANTIATED)
        return (fmi2Status)instance_fail(in, "fmi2SetupExperiment", "only allowed after fmi2Instantiate or fmi2Reset");
    return (fmi2Status)instance_setup(in, "fmi2SetupExperiment", start_time);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    Instance *in = c;
    if (in == NULL)
        return fmi2Error;
    if (instance_refuse_if_latched(in, "fmi2EnterInitializationMode") != STATUS_OK)
        return fmi2Error;
    if (in->now.mode != MODE_INSTANTIATED)
        return (fmi2Status)instance_fail(in, "fmi2EnterInitializationMode",
                                         "only allowed once, after fmi2Instantiate or fmi2Reset");
    in->now.mode = MODE_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Instance *in = c;
    Status status;
    if (in == NULL)
        return fmi2Error;
    if (instance_refuse_if_latched(in, "fmi2ExitInitializationMode") != STATUS_OK)
        return fmi2Error;
    if (in->now.mode != MODE_INITIALIZATION)
        return (fmi2Status)instance_fail(in, "fmi2ExitInitializationMode", "only allowed in initialisation mode "
                                         "(after fmi2EnterInitializationMode; use fmi2Reset to start again)");
    status = instance_exit_initialization(in, "fmi2ExitInitializationMode");
    if (status >= STATUS_DISCARD)
        return (fmi2Status)status;
    in->now.mode = ME(in) ? MODE_EVENT : MODE_STEPPING;
    instance_refresh(in);
    return (fmi2Status)status;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    Instance *in = c;
    if (in == NULL)
        return fmi2Error;
    if (instance_refuse_if_latched(in, "fmi2Terminate") != STATUS_OK)
        return fmi2Error;
    if (ME(in) ? in->now.mode != MODE_EVENT && in->now.mode != MODE_CONTINUOUS
               : in->now.mode != MODE_STEPPING && in->now.mode != MODE_STEP_FAILED)
        return (fmi2Status)instance_fail(in, "fmi2Terminate", "only allowed after initialisation, once");
    in->now.mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    if (c == NULL)
        return fmi2Error;
    return (fmi2Status)instance_reset(c, "fmi2Reset");
}

/* ------------------------------------------------------------------ get and set */

static Status can_get(Instance *in, const char *function, size_t n, const void *vr, const void *value)
{
    if (instance_arrays(in, function, n, vr, value) != STATUS_OK)
        return STATUS_ERROR;
    if (in->now.mode == MODE_INSTANTIATED && !in->now.error) /* after an error: values for debugging */
        return instance_fail(in, function, "not allowed before fmi2EnterInitializationMode");
    instance_initial_outputs(in);
    return STATUS_OK;
}

static Status begin_set(Instance *in, const char *function, size_t n, const void *vr, const void *value)
{
    if (instance_refuse_if_latched(in, function) != STATUS_OK)
        return STATUS_ERROR;
    if (in->now.mode == MODE_TERMINATED || in->now.mode == MODE_STEP_FAILED)
        return instance_fail(in, function, "not allowed %s", in->now.mode == MODE_TERMINATED ? "after fmi2Terminate"
                             : "after a discarded step (fmi2Reset, or fmi2SetFMUstate with an earlier state)");
    if (in->now.mode == MODE_CONTINUOUS && strcmp(function, "fmi2SetReal") != 0)
        return instance_fail(in, function, "not allowed in continuous-time mode (only inputs and states are "
                             "set there; use fmi2EnterEventMode)");
    return instance_arrays(in, function, n, vr, value);
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[])
{
    Instance *in = c;
    size_t i;
    if (in == NULL || can_get(in, "fmi2GetReal", n, vr, value) != STATUS_OK)
        return fmi2Error;
    for (i = 0; i < n; i++) {
        const VariableInfo *v = instance_lookup(in, "fmi2GetReal", vr[i], TYPE_REAL);
        if (v == NULL)
            return fmi2Error;
        value[i] = instance_get_real(in, v);
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[])
{
    Instance *in = c;
    size_t i;
    if (in == NULL || can_get(in, "fmi2GetBoolean", n, vr, value) != STATUS_OK)
        return fmi2Error;
    for (i = 0; i < n; i++) {
        const VariableInfo *v = instance_lookup(in, "fmi2GetBoolean", vr[i], TYPE_BOOLEAN);
        if (v == NULL)
            return fmi2Error;
        value[i] = instance_get_boolean(in, v);
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String value[])
{
    Instance *in = c;
    size_t i;
    if (in == NULL || can_get(in, "fmi2GetString", n, vr, value) != STATUS_OK)
        return fmi2Error;
    for (i = 0; i < n; i++) {
        const VariableInfo *v = instance_lookup(in, "fmi2GetString", vr[i], TYPE_STRING);
        if (v == NULL)
            return fmi2Error;
        value[i] = instance_get_string(in, v);
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer value[])
{
    Instance *in = c;
    size_t i;
    if (in == NULL || can_get(in, "fmi2GetInteger", n, vr, value) != STATUS_OK)
        return fmi2Error;
    for (i = 0; i < n; i++) {
        const VariableInfo *v = instance_lookup(in, "fmi2GetInteger", vr[i], TYPE_INTEGER);
        if (v == NULL)
            return fmi2Error;
        value[i] = instance_get_integer(in, v);
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[])
{
    Instance *in = c;
    size_t i;
    if (in == NULL || begin_set(in, "fmi2SetReal", n, vr, value) != STATUS_OK)
        return fmi2Error;
    for (i = 0; i < n; i++) {
        const VariableInfo *v = instance_lookup(in, "fmi2SetReal", vr[i], TYPE_REAL);
        if (v == NULL || instance_set_real(in, "fmi2SetReal", v, value[i]) != STATUS_OK)
            return fmi2Error;
    }
    instance_refresh(in);
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[])
{
    Instance *in = c;
    size_t i;
    if (in == NULL || begin_set(in, "fmi2SetBoolean", n, vr, value) != STATUS_OK)
        return fmi2Error;
    for (i = 0; i < n; i++) {
        const VariableInfo *v = instance_lookup(in, "fmi2SetBoolean", vr[i], TYPE_BOOLEAN);
        if (v == NULL || instance_set_boolean(in, "fmi2SetBoolean", v, value[i] != fmi2False) != STATUS_OK)
            return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String value[])
{
    Instance *in = c;
    size_t i;
    if (in == NULL || begin_set(in, "fmi2SetString", n, vr, value) != STATUS_OK)
        return fmi2Error;
    for (i = 0; i < n; i++) {
        const VariableInfo *v = instance_lookup(in, "fmi2SetString", vr[i], TYPE_STRING);
        if (v == NULL || instance_set_string(in, "fmi2SetString", v, value[i]) != STATUS_OK)
            return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[])
{
    Instance *in = c;
    size_t i;
    if (in == NULL || begin_set(in, "fmi2SetInteger", n, vr, value) != STATUS_OK)
        return fmi2Error;
    for (i = 0; i < n; i++) {
        const VariableInfo *v = instance_lookup(in, "fmi2SetInteger", vr[i], TYPE_INTEGER);
        if (v == NULL || instance_set_integer(in, "fmi2SetInteger", v, value[i]) != STATUS_OK)
            return fmi2Error;
    }
    return fmi2OK;
}

/* ------------------------------------------------------------------------- steps */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior)
{
    Instance *in = c;
    (void)no_set_prior;
    if (in == NULL)
        return fmi2Error;
    if (in->now.error || in->now.mode != MODE_STEPPING) {
        if (instance_refuse_if_latched(in, "fmi2DoStep") != STATUS_OK || not_co_simulation(in, "fmi2DoStep"))
            return fmi2Error;
        return (fmi2Status)instance_fail(in, "fmi2DoStep", in->now.mode == MODE_TERMINATED
                                         ? "not allowed after fmi2Terminate" : in->now.mode == MODE_STEP_FAILED
                                         ? "not allowed after a discarded step (fmi2Reset, or fmi2SetFMUstate with "
                                         "an earlier state)" : "not allowed before fmi2ExitInitializationMode");
    }
    return (fmi2Status)instance_step(in, "fmi2DoStep", t, h);
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    if (c == NULL)
        return fmi2Error;
    return (fmi2Status)instance_fail(c, "fmi2CancelStep", "fmi2DoStep is synchronous here: there is no step to cancel");
}

/* the status inquiries: FMI allows them after a step (complete or failed) and after fmi2Terminate */
static Status can_inquire(Instance *in, const char *function)
{
    if (instance_refuse_if_latched(in, function) != STATUS_OK || not_co_simulation(in, function))
        return STATUS_ERROR;
    if (in->now.mode != MODE_STEPPING && in->now.mode != MODE_STEP_FAILED && in->now.mode != MODE_TERMINATED)
        return instance_fail(in, function, "only allowed after fmi2ExitInitializationMode");
    return STATUS_OK;
}

static fmi2Status no_status(fmi2Component c, const char *function)
{
    Instance *in = c;
    if (in == NULL || can_inquire(in, function) != STATUS_OK)
        return fmi2Error;
    instance_log(in, STATUS_DISCARD, function, "fmi2DoStep never returns fmi2Pending here: there is no "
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
        if (can_inquire(in, "fmi2GetRealStatus") != STATUS_OK)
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
    (void)vr;
    (void)n;
    (void)order;
    (void)value;
    if (c == NULL)
        return fmi2Error;
    return (fmi2Status)instance_fail(c, "fmi2SetRealInputDerivatives",
                                     "canInterpolateInputs is false: inputs are held over a step");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)vr;
    (void)n;
    (void)order;
    (void)value;
    if (c == NULL)
        return fmi2Error;
    return (fmi2Status)instance_fail(c, "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder is 0");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference unknown[], size_t n_unknown,
                                        const fmi2ValueReference known[], size_t n_known, const fmi2Real dv_known[],
                                        fmi2Real dv_unknown[])
{
    (void)unknown;
    (void)n_unknown;
    (void)known;
    (void)n_known;
    (void)dv_known;
    (void)dv_unknown;
    if (c == NULL)
        return fmi2Error;
    return (fmi2Status)instance_fail(c, "fmi2GetDirectionalDerivative", "providesDirectionalDerivative is false");
}

/* ------------------------------------------------------------------------ FMU state */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    if (c == NULL)
        return fmi2Error;
    return (fmi2Status)instance_get_state(c, "fmi2GetFMUstate", state);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    if (c == NULL)
        return fmi2Error;
    return (fmi2Status)instance_set_state(c, "fmi2SetFMUstate", state);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    (void)c;
    instance_free_state(state);
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size)
{
    if (c == NULL)
        return fmi2Error;
    return (fmi2Status)instance_serialized_size(c, "fmi2SerializedFMUstateSize", state, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{
    if (c == NULL)
        return fmi2Error;
    return (fmi2Status)instance_serialize(c, "fmi2SerializeFMUstate", "fmi2SerializedFMUstateSize", state,
                                          (unsigned char *)bytes, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state)
{
    if (c == NULL)
        return fmi2Error;
    return (fmi2Status)instance_deserialize(c, "fmi2DeSerializeFMUstate", (const unsigned char *)bytes, size, state);
}

/* ------------------------------------------------------------------ Model Exchange */

/* a model-exchange function called on a co-simulation instance, or on an FMU without states */
static int not_model_exchange(Instance *in, const char *function)
{
    if (ME(in))
        return 0;
    if (N_STATES > 0)
        instance_fail(in, function, "a model-exchange function: this instance was made for co-simulation "
                      "(fmuType = fmi2CoSimulation)");
    else
        instance_fail(in, function, "%s is a co-simulation FMU: Model Exchange functions are not provided",
                      MODEL_NAME);
    return 1;
}

/* the mode a model-exchange call needs; ``allowed`` is a mask of (1 << mode), the error latch
   counts as its own state (the getters of states and derivatives are allowed there) */
static Status me_call(Instance *in, const char *function, unsigned allowed, int allowed_in_error, const char *where)
{
    if (not_model_exchange(in, function))
        return STATUS_ERROR;
    if (in->now.error && !allowed_in_error)
        return instance_refuse_if_latched(in, function);
    if (!in->now.error && !(allowed & 1u << in->now.mode))
        return instance_fail(in, function, "only allowed %s", where);
    return STATUS_OK;
}

#define EVALUATED (1u << MODE_INITIALIZATION | 1u << MODE_EVENT | 1u << MODE_CONTINUOUS | 1u << MODE_TERMINATED)
#define EVALUATED_WHERE "after fmi2EnterInitializationMode"

fmi2Status fmi2EnterEventMode(fmi2Component c)
{
    Instance *in = c;
    if (in == NULL || me_call(in, "fmi2EnterEventMode", 1u << MODE_EVENT | 1u << MODE_CONTINUOUS, 0,
                              "in event or continuous-time mode") != STATUS_OK)
        return fmi2Error;
    in->now.mode = MODE_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info)
{
    Instance *in = c;
    if (in == NULL || me_call(in, "fmi2NewDiscreteStates", 1u << MODE_EVENT, 0, "in event mode") != STATUS_OK)
        return fmi2Error;
    if (info == NULL)
        return (fmi2Status)instance_fail(in, "fmi2NewDiscreteStates", "NULL eventInfo");
    /* no discrete states, no time events: nothing changes at an event */
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c)
{
    Instance *in = c;
    if (in == NULL || me_call(in, "fmi2EnterContinuousTimeMode", 1u << MODE_EVENT, 0, "in event mode") != STATUS_OK)
        return fmi2Error;
    in->now.mode = MODE_CONTINUOUS;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean no_set_prior, fmi2Boolean *enter_event,
                                       fmi2Boolean *terminate)
{
    Instance *in = c;
    (void)no_set_prior;
    if (in == NULL || me_call(in, "fmi2CompletedIntegratorStep", 1u << MODE_CONTINUOUS, 0,
                              "in continuous-time mode") != STATUS_OK)
        return fmi2Error;
    if (enter_event == NULL || terminate == NULL)
        return (fmi2Status)instance_fail(in, "fmi2CompletedIntegratorStep", "NULL enterEventMode or terminateSimulation");
    *enter_event = fmi2False; /* no step events */
    *terminate = fmi2False;
    return fmi2OK;
}

#if N_STATES > 0
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    Instance *in = c;
    if (in == NULL || me_call(in, "fmi2SetTime", 1u << MODE_CONTINUOUS, 0, "in continuous-time mode") != STATUS_OK)
        return fmi2Error;
    return (fmi2Status)instance_set_time(in, "fmi2SetTime", time);
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n)
{
    Instance *in = c;
    if (in == NULL || me_call(in, "fmi2SetContinuousStates", 1u << MODE_CONTINUOUS, 0,
                              "in continuous-time mode") != STATUS_OK)
        return fmi2Error;
    return (fmi2Status)instance_set_states(in, "fmi2SetContinuousStates", x, n);
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t n)
{
    Instance *in = c;
    if (in == NULL || me_call(in, "fmi2GetDerivatives", EVALUATED, 1, EVALUATED_WHERE) != STATUS_OK)
        return fmi2Error;
    return (fmi2Status)instance_get_derivatives(in, "fmi2GetDerivatives", derivatives, n);
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n)
{
    Instance *in = c;
    if (in == NULL || me_call(in, "fmi2GetContinuousStates", EVALUATED, 1, EVALUATED_WHERE) != STATUS_OK)
        return fmi2Error;
    return (fmi2Status)instance_get_states(in, "fmi2GetContinuousStates", x, n);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real nominals[], size_t n)
{
    Instance *in = c;
    if (in == NULL || me_call(in, "fmi2GetNominalsOfContinuousStates", EVALUATED | 1u << MODE_INSTANTIATED, 1,
                              "after fmi2Instantiate") != STATUS_OK)
        return fmi2Error;
    return (fmi2Status)instance_get_nominals(in, "fmi2GetNominalsOfContinuousStates", nominals, n);
}
#else
static fmi2Status no_states(fmi2Component c, const char *function)
{
    if (c == NULL || not_model_exchange(c, function))
        return fmi2Error;
    return fmi2OK; /* not reached: an FMU without states makes no model-exchange instance */
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    (void)time;
    return no_states(c, "fmi2SetTime");
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n)
{
    (void)x;
    (void)n;
    return no_states(c, "fmi2SetContinuousStates");
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t n)
{
    (void)derivatives;
    (void)n;
    return no_states(c, "fmi2GetDerivatives");
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n)
{
    (void)x;
    (void)n;
    return no_states(c, "fmi2GetContinuousStates");
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real nominals[], size_t n)
{
    (void)nominals;
    (void)n;
    return no_states(c, "fmi2GetNominalsOfContinuousStates");
}
#endif

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real indicators[], size_t n)
{
    Instance *in = c;
    (void)indicators;
    if (in == NULL || me_call(in, "fmi2GetEventIndicators", EVALUATED, 1, EVALUATED_WHERE) != STATUS_OK)
        return fmi2Error;
    if (n > 0)
        return (fmi2Status)instance_fail(in, "fmi2GetEventIndicators", "%lu event indicators asked for: %s has none "
                                         "(numberOfEventIndicators = 0)", (unsigned long)n, MODEL_NAME);
    return fmi2OK;
}
