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
    if (in == NULL || !instance_allowed(in, "fmi2SetupExperiment", CALL_SETUP_EXPERIMENT))
        return fmi2Error;
    return (fmi2Status)instance_setup(in, "fmi2SetupExperiment", start_time);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    Instance *in = c;
    if (in == NULL || !instance_allowed(in, "fmi2EnterInitializationMode", CALL_ENTER_INITIALIZATION))
        return fmi2Error;
    in->now.mode = MODE_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Instance *in = c;
    Status status;
    if (in == NULL || !instance_allowed(in, "fmi2ExitInitializationMode", CALL_EXIT_INITIALIZATION))
        return fmi2Error;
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
    if (in == NULL || !instance_allowed(in, "fmi2Terminate", CALL_TERMINATE))
        return fmi2Error;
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

static ModelBoolean get_boolean(Instance *in, const VariableInfo *v) { return instance_get_boolean(in, v); }

/* fmi2Get{NAME} and fmi2Set{NAME} of the variables of type TYPE: the loops of instance.h; CALL the setter's
   row of the state machine (only Real inputs may be set in continuous-time mode) */
#define ACCESSORS(NAME, TYPE, CTYPE, READ, WRITE, CALL)                                                     \
    fmi2Status fmi2Get##NAME(fmi2Component c, const fmi2ValueReference vr[], size_t n, CTYPE value[])       \
    {                                                                                                      \
        Instance *in = c;                                                                                  \
        if (in == NULL || instance_begin_get(in, "fmi2Get" #NAME, n, vr, value) != STATUS_OK)               \
            return fmi2Error;                                                                              \
        INSTANCE_GET_VALUES(in, "fmi2Get" #NAME, TYPE, vr, n, value, READ, fmi2Error);                    \
        return fmi2OK;                                                                                     \
    }                                                                                                      \
    fmi2Status fmi2Set##NAME(fmi2Component c, const fmi2ValueReference vr[], size_t n, const CTYPE value[]) \
    {                                                                                                      \
        Instance *in = c;                                                                                  \
        if (in == NULL || instance_begin_set(in, "fmi2Set" #NAME, CALL, n, vr, value) != STATUS_OK)         \
            return fmi2Error;                                                                              \
        INSTANCE_SET_VALUES(in, "fmi2Set" #NAME, TYPE, vr, n, value, WRITE, fmi2Error);                   \
        instance_refresh(in);                                                                              \
        return fmi2OK;                                                                                     \
    }

ACCESSORS(Real, TYPE_REAL, fmi2Real, instance_get_real, instance_set_real, CALL_SET_CONTINUOUS)
ACCESSORS(Boolean, TYPE_BOOLEAN, fmi2Boolean, get_boolean, instance_set_boolean, CALL_SET_DISCRETE)
ACCESSORS(String, TYPE_STRING, fmi2String, instance_get_string, instance_set_string, CALL_SET_DISCRETE)
ACCESSORS(Integer, TYPE_INTEGER, fmi2Integer, instance_get_integer, instance_set_integer, CALL_SET_DISCRETE)

/* ------------------------------------------------------------------------- steps */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior)
{
    Instance *in = c;
    (void)no_set_prior;
    if (in == NULL || !instance_allowed(in, "fmi2DoStep", CALL_DO_STEP))
        return fmi2Error;
    return (fmi2Status)instance_step(in, "fmi2DoStep", t, h);
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    if (c == NULL)
        return fmi2Error;
    return (fmi2Status)instance_fail(c, "fmi2CancelStep", "fmi2DoStep is synchronous here: there is no step to cancel");
}

/* The status inquiries (FMI 2.0.4, section 4.2.3): FMI allows them after a step (complete or
   failed) and after fmi2Terminate. Each kind belongs to one function: fmi2DoStepStatus to
   fmi2GetStatus and fmi2PendingStatus to fmi2GetStringStatus (both only after fmi2Pending, which
   these synchronous steps never return), fmi2LastSuccessfulTime to fmi2GetRealStatus and
   fmi2Terminated to fmi2GetBooleanStatus (asked after fmi2Discard). A kind the FMU cannot answer
   is fmi2Discard, as the standard says; a value that is no kind, or a NULL value, fmi2Error. */
static const char *const STATUS_KINDS[] = {"fmi2DoStepStatus", "fmi2PendingStatus", "fmi2LastSuccessfulTime",
                                           "fmi2Terminated"};
static const char *const STATUS_FUNCTIONS[] = {"fmi2GetStatus", "fmi2GetStringStatus", "fmi2GetRealStatus",
                                               "fmi2GetBooleanStatus"};

/* STATUS_OK if ``function`` may answer kind ``s`` into ``value`` now (logged and latched if not) */
static Status can_inquire(Instance *in, const char *function, fmi2StatusKind s, const void *value)
{
    if (!instance_allowed(in, function, CALL_STATUS))
        return STATUS_ERROR;
    if ((unsigned)s > (unsigned)fmi2Terminated)
        return instance_fail(in, function, "status kind %d is not an fmi2StatusKind (fmi2DoStepStatus, "
                             "fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated)", (int)s);
    if (value == NULL)
        return instance_fail(in, function, "NULL value for %s", STATUS_KINDS[s]);
    return STATUS_OK;
}

/* fmi2Discard, and why: the kind is another function's, or asks about an asynchronous step */
static fmi2Status cannot_answer(Instance *in, const char *function, fmi2StatusKind s)
{
    if (strcmp(function, STATUS_FUNCTIONS[s]) != 0)
        instance_log(in, STATUS_DISCARD, function, "%s is answered by %s, not by %s", STATUS_KINDS[s],
                     STATUS_FUNCTIONS[s], function);
    else
        instance_log(in, STATUS_DISCARD, function, "%s: fmi2DoStep never returns fmi2Pending here (the steps are "
                     "synchronous), so there is no asynchronous step to report", STATUS_KINDS[s]);
    return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    if (c == NULL || can_inquire(c, "fmi2GetStatus", s, value) != STATUS_OK)
        return fmi2Error;
    return cannot_answer(c, "fmi2GetStatus", s);
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    Instance *in = c;
    if (in == NULL || can_inquire(in, "fmi2GetRealStatus", s, value) != STATUS_OK)
        return fmi2Error;
    if (s != fmi2LastSuccessfulTime)
        return cannot_answer(in, "fmi2GetRealStatus", s);
    *value = in->now.time; /* the end of the last completed step: a discarded step leaves the time */
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    if (c == NULL || can_inquire(c, "fmi2GetIntegerStatus", s, value) != STATUS_OK)
        return fmi2Error;
    return cannot_answer(c, "fmi2GetIntegerStatus", s);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    Instance *in = c;
    if (in == NULL || can_inquire(in, "fmi2GetBooleanStatus", s, value) != STATUS_OK)
        return fmi2Error;
    if (s != fmi2Terminated)
        return cannot_answer(in, "fmi2GetBooleanStatus", s);
    /* after a discarded step (stepFailed) the FMU cannot step on, and after fmi2Terminate it is done: it
       asks the master to end the simulation at fmi2LastSuccessfulTime */
    *value = in->now.mode != MODE_STEPPING;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    if (c == NULL || can_inquire(c, "fmi2GetStringStatus", s, value) != STATUS_OK)
        return fmi2Error;
    return cannot_answer(c, "fmi2GetStringStatus", s);
}

/* a call these FMUs do not provide: refused where the state machine forbids it, else for what it is */
static fmi2Status not_provided(fmi2Component c, const char *function, Call call, const char *why)
{
    if (c == NULL || !instance_allowed(c, function, call))
        return fmi2Error;
    return (fmi2Status)instance_fail(c, function, "%s", why);
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr;
    (void)n;
    (void)order;
    (void)value;
    return not_provided(c, "fmi2SetRealInputDerivatives", CALL_INPUT_DERIVATIVES,
                        "canInterpolateInputs is false: inputs are held over a step");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)vr;
    (void)n;
    (void)order;
    (void)value;
    return not_provided(c, "fmi2GetRealOutputDerivatives", CALL_OUTPUT_DERIVATIVES, "maxOutputDerivativeOrder is 0");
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
    return not_provided(c, "fmi2GetDirectionalDerivative", CALL_DIRECTIONAL_DERIVATIVE,
                        "providesDirectionalDerivative is false");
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

fmi2Status fmi2EnterEventMode(fmi2Component c)
{
    Instance *in = c;
    if (in == NULL || !instance_allowed(in, "fmi2EnterEventMode", CALL_ENTER_EVENT_MODE))
        return fmi2Error;
    in->now.mode = MODE_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info)
{
    Instance *in = c;
    if (in == NULL || !instance_allowed(in, "fmi2NewDiscreteStates", CALL_UPDATE_DISCRETE_STATES))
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
    if (in == NULL || !instance_allowed(in, "fmi2EnterContinuousTimeMode", CALL_ENTER_CONTINUOUS_TIME_MODE))
        return fmi2Error;
    in->now.mode = MODE_CONTINUOUS;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean no_set_prior, fmi2Boolean *enter_event,
                                       fmi2Boolean *terminate)
{
    Instance *in = c;
    (void)no_set_prior;
    if (in == NULL || !instance_allowed(in, "fmi2CompletedIntegratorStep", CALL_COMPLETED_INTEGRATOR_STEP))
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
    if (in == NULL || !instance_allowed(in, "fmi2SetTime", CALL_SET_TIME))
        return fmi2Error;
    return (fmi2Status)instance_set_time(in, "fmi2SetTime", time);
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n)
{
    Instance *in = c;
    if (in == NULL || !instance_allowed(in, "fmi2SetContinuousStates", CALL_SET_STATES))
        return fmi2Error;
    return (fmi2Status)instance_set_states(in, "fmi2SetContinuousStates", x, n);
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t n)
{
    Instance *in = c;
    if (in == NULL || !instance_allowed(in, "fmi2GetDerivatives", CALL_GET_EVALUATED))
        return fmi2Error;
    return (fmi2Status)instance_get_derivatives(in, "fmi2GetDerivatives", derivatives, n);
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n)
{
    Instance *in = c;
    if (in == NULL || !instance_allowed(in, "fmi2GetContinuousStates", CALL_GET_EVALUATED))
        return fmi2Error;
    return (fmi2Status)instance_get_states(in, "fmi2GetContinuousStates", x, n);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real nominals[], size_t n)
{
    Instance *in = c;
    if (in == NULL || !instance_allowed(in, "fmi2GetNominalsOfContinuousStates", CALL_GET_NOMINALS))
        return fmi2Error;
    return (fmi2Status)instance_get_nominals(in, "fmi2GetNominalsOfContinuousStates", nominals, n);
}
#else
/* a model without states makes no model-exchange instance: these refuse every instance */
static fmi2Status no_states(fmi2Component c, const char *function, Call call)
{
    return c != NULL && instance_allowed(c, function, call) ? fmi2OK : fmi2Error;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    (void)time;
    return no_states(c, "fmi2SetTime", CALL_SET_TIME);
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n)
{
    (void)x;
    (void)n;
    return no_states(c, "fmi2SetContinuousStates", CALL_SET_STATES);
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t n)
{
    (void)derivatives;
    (void)n;
    return no_states(c, "fmi2GetDerivatives", CALL_GET_EVALUATED);
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n)
{
    (void)x;
    (void)n;
    return no_states(c, "fmi2GetContinuousStates", CALL_GET_EVALUATED);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real nominals[], size_t n)
{
    (void)nominals;
    (void)n;
    return no_states(c, "fmi2GetNominalsOfContinuousStates", CALL_GET_NOMINALS);
}
#endif

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real indicators[], size_t n)
{
    Instance *in = c;
    (void)indicators;
    if (in == NULL || !instance_allowed(in, "fmi2GetEventIndicators", CALL_GET_EVALUATED))
        return fmi2Error;
    if (n > 0)
        return (fmi2Status)instance_fail(in, "fmi2GetEventIndicators", "%lu event indicators asked for: %s has none "
                                         "(numberOfEventIndicators = 0)", (unsigned long)n, MODEL_NAME);
    return fmi2OK;
}
