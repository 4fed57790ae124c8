/* The FMI 3.0 entry points: the state machines of FMI 3.0 co-simulation and (for a model with
   continuous states) model exchange, their types and names; the work is done by the shared
   instance code (instance.c), which the FMI 2.0 entry points (fmi2Functions.c) call too.

   FMI 3.0's statuses and states, as the standard (3.0.2, sections 2.3, 3.2 and 4.2) has them:
   - a bad call (a forbidden call in the current state, a bad value, an unknown value reference)
     returns fmi3Error with a logged reason and puts the instance in Terminated (FMI 3.0 has no
     state "error"): getters, the FMU-state functions, fmi3SetDebugLogging, fmi3Reset and
     fmi3FreeInstance are accepted there, everything else is refused;
   - fmi3DoStep returns fmi3Discard when the model cannot compute the step; the FMU is then as
     before the call, still in Step Mode (FMI 3.0 has no stepFailed), and the host may retry a
     shorter step;
   - getters are allowed in every state (3.0.2: in Instantiated they return the start values);
   - there is no Event Mode in co-simulation (hasEventMode = false: eventModeUsed is refused at
     instantiation), no configuration (no structural parameters), no clocks, no intermediate
     update, no early return, no directional or adjoint derivatives;
   - fmi3Fatal is never returned.
   The independent variable ``time`` has the value reference after the table's last
   (instance.c): it can be read, not set. */
#include <math.h>
#include <string.h>

#include "fmi3Functions.h"
#include "instance.h"

typedef struct {
    Instance base; /* first: an fmi3Instance is an Instance */
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log_message;
    int stop_time_defined;
    double stop_time;
} Fmi3Instance;

static void emit(const Instance *in, Status status, const char *category, const char *text)
{
    const Fmi3Instance *self = (const Fmi3Instance *)in;
    if (self->log_message != NULL)
        self->log_message(self->environment, (fmi3Status)status, category, text);
}

#define ME(in) ((in)->interface == INTERFACE_MODEL_EXCHANGE)

/* a call these FMUs do not provide: refused where the state machine forbids it, else for what it is */
static fmi3Status not_provided(fmi3Instance instance, const char *function, Call call, const char *why)
{
    if (instance == NULL || !instance_allowed(instance, function, call))
        return fmi3Error;
    return (fmi3Status)instance_fail(instance, function, "%s", why);
}

/* -------------------------------------------------------------------- life cycle */

const char *fmi3GetVersion(void) { return fmi3Version; }

static Instance *instantiate(const char *function, fmi3String name, fmi3String token, fmi3Boolean logging_on,
                             Interface interface, fmi3InstanceEnvironment environment,
                             fmi3LogMessageCallback log_message, const char *refusal)
{
    Fmi3Instance *self;
    Instance *in = instance_new(sizeof(Fmi3Instance), name, "fmi3", interface, emit, logging_on);
    if (in == NULL)
        return NULL;
    self = (Fmi3Instance *)in;
    self->environment = environment;
    self->log_message = log_message;
    in->keep_state_on_discard = 1;
    in->time_is_variable = 1;
    if (refusal == NULL && (token == NULL || strcmp(token, INSTANTIATION_TOKEN) != 0))
        refusal = "the instantiationToken does not match this binary's " INSTANTIATION_TOKEN;
    if (refusal != NULL) {
        instance_log(in, STATUS_ERROR, function, "%s: %s", MODEL_NAME, refusal);
        instance_free(in);
        return NULL;
    }
    return instance_start(in, function);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String resource_path,
                                          fmi3Boolean visible, fmi3Boolean logging_on,
                                          fmi3InstanceEnvironment environment, fmi3LogMessageCallback log_message)
{
    (void)resource_path;
    (void)visible;
    return instantiate("fmi3InstantiateModelExchange", name, token, logging_on, INTERFACE_MODEL_EXCHANGE,
                       environment, log_message,
                       N_STATES > 0 ? NULL : "a co-simulation FMU only (no <ModelExchange>: no continuous states)");
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resource_path,
                                         fmi3Boolean visible, fmi3Boolean logging_on, fmi3Boolean event_mode_used,
                                         fmi3Boolean early_return_allowed, const fmi3ValueReference required[],
                                         size_t n_required, fmi3InstanceEnvironment environment,
                                         fmi3LogMessageCallback log_message,
                                         fmi3IntermediateUpdateCallback intermediate_update)
{
    (void)resource_path;
    (void)visible;
    (void)early_return_allowed; /* allowed, never used: fmi3DoStep does not return early */
    (void)required;
    (void)intermediate_update;
    return instantiate("fmi3InstantiateCoSimulation", name, token, logging_on, INTERFACE_CO_SIMULATION, environment,
                       log_message, event_mode_used ? "hasEventMode is false: instantiate with eventModeUsed = false"
                       : n_required > 0 ? "providesIntermediateUpdate is false: no intermediate variables" : NULL);
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String name, fmi3String token, fmi3String resource_path,
                                               fmi3Boolean visible, fmi3Boolean logging_on,
                                               fmi3InstanceEnvironment environment,
                                               fmi3LogMessageCallback log_message, fmi3ClockUpdateCallback clock_update,
                                               fmi3LockPreemptionCallback lock, fmi3UnlockPreemptionCallback unlock)
{
    (void)resource_path;
    (void)visible;
    (void)clock_update;
    (void)lock;
    (void)unlock;
    return instantiate("fmi3InstantiateScheduledExecution", name, token, logging_on, INTERFACE_CO_SIMULATION,
                       environment, log_message, "no <ScheduledExecution>: use fmi3InstantiateCoSimulation");
}

void fmi3FreeInstance(fmi3Instance instance) { instance_free(instance); }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean logging_on, size_t n, const fmi3String categories[])
{
    if (instance == NULL)
        return fmi3Error;
    return (fmi3Status)instance_set_debug_logging(instance, "fmi3SetDebugLogging", logging_on, n, categories);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean tolerance_defined, fmi3Float64 tolerance,
                                       fmi3Float64 start_time, fmi3Boolean stop_time_defined, fmi3Float64 stop_time)
{
    Instance *in = instance;
    Fmi3Instance *self = instance;
    (void)tolerance_defined;
    (void)tolerance;
    if (in == NULL || !instance_allowed(in, "fmi3EnterInitializationMode", CALL_ENTER_INITIALIZATION))
        return fmi3Error;
    if (instance_setup(in, "fmi3EnterInitializationMode", start_time) != STATUS_OK)
        return fmi3Error;
    if (stop_time_defined && !(stop_time >= start_time && stop_time < INFINITY))
        return (fmi3Status)instance_fail(in, "fmi3EnterInitializationMode", "stopTime = %.17g must be finite and "
                                         "not before startTime = %.17g", stop_time, start_time);
    self->stop_time_defined = stop_time_defined;
    self->stop_time = stop_time;
    in->now.mode = MODE_INITIALIZATION;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    Instance *in = instance;
    Status status;
    if (in == NULL || !instance_allowed(in, "fmi3ExitInitializationMode", CALL_EXIT_INITIALIZATION))
        return fmi3Error;
    status = instance_exit_initialization(in, "fmi3ExitInitializationMode");
    if (status >= STATUS_DISCARD)
        return (fmi3Status)status;
    in->now.mode = ME(in) ? MODE_EVENT : MODE_STEPPING;
    instance_refresh(in);
    return (fmi3Status)status;
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{
    Instance *in = instance;
    if (in == NULL || !instance_allowed(in, "fmi3EnterEventMode", CALL_ENTER_EVENT_MODE))
        return fmi3Error;
    in->now.mode = MODE_EVENT;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    Instance *in = instance;
    if (in == NULL || !instance_allowed(in, "fmi3Terminate", CALL_TERMINATE))
        return fmi3Error;
    in->now.mode = MODE_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance)
{
    if (instance == NULL)
        return fmi3Error;
    return (fmi3Status)instance_reset(instance, "fmi3Reset");
}

/* ------------------------------------------------------------------ get and set */

static fmi3Boolean get_boolean(Instance *in, const VariableInfo *v) { return instance_get_boolean(in, v) != 0; }

/* every variable of these FMUs is a scalar: as many values as value references */
static Status scalars(Instance *in, const char *function, size_t n, size_t n_values)
{
    if (n_values != n)
        return instance_fail(in, function, "nValues = %lu for %lu value references: every variable of %s is a "
                             "scalar", (unsigned long)n_values, (unsigned long)n, MODEL_NAME);
    return STATUS_OK;
}

/* fmi3Get{NAME} and fmi3Set{NAME} of the variables of type TYPE: the loops of instance.h; CALL the setter's
   row of the state machine (only Float64 inputs and states may be set in Continuous-Time Mode). The
   independent variable time (value reference N_VARIABLES) is a Float64 that can be read, not set. */
#define ACCESSORS(NAME, TYPE, CTYPE, READ, WRITE, CALL)                                                        \
    fmi3Status fmi3Get##NAME(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, CTYPE values[],  \
                             size_t n_values)                                                                 \
    {                                                                                                         \
        Instance *in = instance;                                                                              \
        if (in == NULL || instance_begin_get(in, "fmi3Get" #NAME, n, vr, values) != STATUS_OK                  \
            || scalars(in, "fmi3Get" #NAME, n, n_values) != STATUS_OK)                                        \
            return fmi3Error;                                                                                 \
        INSTANCE_GET_VALUES(in, "fmi3Get" #NAME, TYPE, vr, n, values, READ, fmi3Error);                      \
        return fmi3OK;                                                                                        \
    }                                                                                                         \
    fmi3Status fmi3Set##NAME(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,                  \
                             const CTYPE values[], size_t n_values)                                           \
    {                                                                                                         \
        Instance *in = instance;                                                                              \
        if (in == NULL || instance_begin_set(in, "fmi3Set" #NAME, CALL, n, vr, values) != STATUS_OK            \
            || scalars(in, "fmi3Set" #NAME, n, n_values) != STATUS_OK)                                        \
            return fmi3Error;                                                                                 \
        INSTANCE_SET_VALUES(in, "fmi3Set" #NAME, TYPE, vr, n, values, WRITE, fmi3Error);                     \
        instance_refresh(in);                                                                                 \
        return fmi3OK;                                                                                        \
    }

ACCESSORS(Float64, TYPE_REAL, fmi3Float64, instance_get_real, instance_set_real, CALL_SET_CONTINUOUS)
ACCESSORS(Boolean, TYPE_BOOLEAN, fmi3Boolean, get_boolean, instance_set_boolean, CALL_SET_DISCRETE)
ACCESSORS(String, TYPE_STRING, fmi3String, instance_get_string, instance_set_string, CALL_SET_DISCRETE)
ACCESSORS(Int32, TYPE_INTEGER, fmi3Int32, instance_get_integer, instance_set_integer, CALL_SET_DISCRETE)

/* the variable types the FMU has none of: any value reference is unknown */
#define NONE_OF(TYPE, CTYPE)                                                                                     \
    fmi3Status fmi3Get##TYPE(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, CTYPE values[],    \
                             size_t n_values)                                                                     \
    {                                                                                                            \
        (void)n_values;                                                                                          \
        return none_of(instance, "fmi3Get" #TYPE, #TYPE, CALL_GET, vr, n, values);                               \
    }                                                                                                            \
    fmi3Status fmi3Set##TYPE(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const CTYPE values[], \
                             size_t n_values)                                                                     \
    {                                                                                                            \
        (void)n_values;                                                                                          \
        return none_of(instance, "fmi3Set" #TYPE, #TYPE, CALL_SET_DISCRETE, vr, n, values);                      \
    }

static fmi3Status none_of(fmi3Instance instance, const char *function, const char *type, Call call,
                          const fmi3ValueReference vr[], size_t n, const void *values)
{
    if (instance == NULL || !instance_allowed(instance, function, call))
        return fmi3Error;
    return (fmi3Status)instance_none_of(instance, function, type, n, vr, values);
}

NONE_OF(Float32, fmi3Float32)
NONE_OF(Int8, fmi3Int8)
NONE_OF(UInt8, fmi3UInt8)
NONE_OF(Int16, fmi3Int16)
NONE_OF(UInt16, fmi3UInt16)
NONE_OF(UInt32, fmi3UInt32)
NONE_OF(Int64, fmi3Int64)
NONE_OF(UInt64, fmi3UInt64)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, size_t sizes[],
                         fmi3Binary values[], size_t n_values)
{
    (void)sizes;
    (void)n_values;
    return none_of(instance, "fmi3GetBinary", "Binary", CALL_GET, vr, n, values);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const size_t sizes[],
                         const fmi3Binary values[], size_t n_values)
{
    (void)sizes;
    (void)n_values;
    return none_of(instance, "fmi3SetBinary", "Binary", CALL_SET_DISCRETE, vr, n, values);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Clock values[])
{
    return none_of(instance, "fmi3GetClock", "Clock", CALL_ANYWHERE, vr, n, values);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3Clock values[])
{
    return none_of(instance, "fmi3SetClock", "Clock", CALL_SET_DISCRETE, vr, n, values);
}

/* -------------------------------------------------- what these FMUs do not provide */

#define NO_CLOCKS "%s has no clocks"

static fmi3Status no_clocks(fmi3Instance instance, const char *function)
{
    Instance *in = instance;
    if (in == NULL || !instance_allowed(in, function, CALL_ANYWHERE))
        return fmi3Error;
    return (fmi3Status)instance_fail(in, function, NO_CLOCKS, MODEL_NAME);
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                  fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[])
{
    (void)vr, (void)n, (void)intervals, (void)qualifiers;
    return no_clocks(instance, "fmi3GetIntervalDecimal");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                   fmi3UInt64 counters[], fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
{
    (void)vr, (void)n, (void)counters, (void)resolutions, (void)qualifiers;
    return no_clocks(instance, "fmi3GetIntervalFraction");
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Float64 shifts[])
{
    (void)vr, (void)n, (void)shifts;
    return no_clocks(instance, "fmi3GetShiftDecimal");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[])
{
    (void)vr, (void)n, (void)counters, (void)resolutions;
    return no_clocks(instance, "fmi3GetShiftFraction");
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                  const fmi3Float64 intervals[])
{
    (void)vr, (void)n, (void)intervals;
    return no_clocks(instance, "fmi3SetIntervalDecimal");
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                   const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
{
    (void)vr, (void)n, (void)counters, (void)resolutions;
    return no_clocks(instance, "fmi3SetIntervalFraction");
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                               const fmi3Float64 shifts[])
{
    (void)vr, (void)n, (void)shifts;
    return no_clocks(instance, "fmi3SetShiftDecimal");
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
{
    (void)vr, (void)n, (void)counters, (void)resolutions;
    return no_clocks(instance, "fmi3SetShiftFraction");
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clock, fmi3Float64 time)
{
    (void)clock, (void)time;
    return no_clocks(instance, "fmi3ActivateModelPartition");
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference vr, size_t *n)
{
    (void)vr, (void)n;
    return not_provided(instance, "fmi3GetNumberOfVariableDependencies", CALL_ANYWHERE,
                        "providesPerElementDependencies is false: the dependencies are in modelDescription.xml");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent, size_t element[],
                                       fmi3ValueReference independents[], size_t independent_elements[],
                                       fmi3DependencyKind kinds[], size_t n)
{
    (void)dependent, (void)element, (void)independents, (void)independent_elements, (void)kinds, (void)n;
    return not_provided(instance, "fmi3GetVariableDependencies", CALL_ANYWHERE,
                        "providesPerElementDependencies is false: the dependencies are in modelDescription.xml");
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t n_unknowns,
                                        const fmi3ValueReference knowns[], size_t n_knowns, const fmi3Float64 seed[],
                                        size_t n_seed, fmi3Float64 sensitivity[], size_t n_sensitivity)
{
    (void)unknowns, (void)n_unknowns, (void)knowns, (void)n_knowns, (void)seed, (void)n_seed, (void)sensitivity,
        (void)n_sensitivity;
    return not_provided(instance, "fmi3GetDirectionalDerivative", CALL_DIRECTIONAL_DERIVATIVE,
                        "providesDirectionalDerivatives is false");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t n_unknowns,
                                    const fmi3ValueReference knowns[], size_t n_knowns, const fmi3Float64 seed[],
                                    size_t n_seed, fmi3Float64 sensitivity[], size_t n_sensitivity)
{
    (void)unknowns, (void)n_unknowns, (void)knowns, (void)n_knowns, (void)seed, (void)n_seed, (void)sensitivity,
        (void)n_sensitivity;
    return not_provided(instance, "fmi3GetAdjointDerivative", CALL_DIRECTIONAL_DERIVATIVE,
                        "providesAdjointDerivatives is false");
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance)
{
    return not_provided(instance, "fmi3EnterConfigurationMode", CALL_ENTER_CONFIGURATION,
                        "there are no structural parameters to configure");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance)
{
    if (instance != NULL) /* never in (Re)configuration Mode: always refused */
        instance_allowed(instance, "fmi3ExitConfigurationMode", CALL_EXIT_CONFIGURATION);
    return fmi3Error;
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance)
{
    return not_provided(instance, "fmi3EvaluateDiscreteStates", CALL_UPDATE_DISCRETE_STATES,
                        "providesEvaluateDiscreteStates is false (there are no discrete states)");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *update_needed, fmi3Boolean *terminate,
                                    fmi3Boolean *nominals_changed, fmi3Boolean *values_changed,
                                    fmi3Boolean *next_event_time_defined, fmi3Float64 *next_event_time)
{
    Instance *in = instance;
    if (in == NULL || !instance_allowed(in, "fmi3UpdateDiscreteStates", CALL_UPDATE_DISCRETE_STATES))
        return fmi3Error;
    /* no discrete states and no time events: nothing changes at an event (NULL arguments are not asked for) */
    if (update_needed != NULL)
        *update_needed = fmi3False;
    if (terminate != NULL)
        *terminate = fmi3False;
    if (nominals_changed != NULL)
        *nominals_changed = fmi3False;
    if (values_changed != NULL)
        *values_changed = fmi3False;
    if (next_event_time_defined != NULL)
        *next_event_time_defined = fmi3False;
    if (next_event_time != NULL)
        *next_event_time = 0.0;
    return fmi3OK;
}

/* ------------------------------------------------------------------ co-simulation */

fmi3Status fmi3EnterStepMode(fmi3Instance instance)
{
    return not_provided(instance, "fmi3EnterStepMode", CALL_ENTER_STEP_MODE, "hasEventMode is false: there is no Event "
                        "Mode to leave (fmi3ExitInitializationMode enters Step Mode)");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                    const fmi3Int32 orders[], fmi3Float64 values[], size_t n_values)
{
    (void)vr, (void)n, (void)orders, (void)values, (void)n_values;
    return not_provided(instance, "fmi3GetOutputDerivatives", CALL_OUTPUT_DERIVATIVES,
                        "maxOutputDerivativeOrder is 0");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 t, fmi3Float64 h, fmi3Boolean no_set_prior,
                      fmi3Boolean *event_handling_needed, fmi3Boolean *terminate, fmi3Boolean *early_return,
                      fmi3Float64 *last_successful_time)
{
    Instance *in = instance;
    Fmi3Instance *self = instance;
    Status status;
    (void)no_set_prior;
    if (in == NULL || !instance_allowed(in, "fmi3DoStep", CALL_DO_STEP))
        return fmi3Error;
    if (event_handling_needed == NULL || terminate == NULL || early_return == NULL || last_successful_time == NULL)
        return (fmi3Status)instance_fail(in, "fmi3DoStep", "NULL pointer for eventHandlingNeeded, "
                                         "terminateSimulation, earlyReturn or lastSuccessfulTime");
    if (self->stop_time_defined && t + h > self->stop_time + 1e-9 * (fabs(self->stop_time) > 1.0 ? fabs(self->stop_time) : 1.0))
        return (fmi3Status)instance_fail(in, "fmi3DoStep", "a step to %.17g s goes past stopTime = %.17g s", t + h,
                                         self->stop_time);
    status = instance_step(in, "fmi3DoStep", t, h);
    *event_handling_needed = fmi3False;
    /* after a discarded step the FMU is as before the call, at lastSuccessfulTime = t: it asks the host to
       end the simulation there (an importer that can may still retry a shorter step) */
    *terminate = status == STATUS_DISCARD;
    *early_return = fmi3False;
    *last_successful_time = in->now.time;
    return (fmi3Status)status;
}

/* ------------------------------------------------------------------ model exchange */

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance)
{
    Instance *in = instance;
    if (in == NULL || !instance_allowed(in, "fmi3EnterContinuousTimeMode", CALL_ENTER_CONTINUOUS_TIME_MODE))
        return fmi3Error;
    in->now.mode = MODE_CONTINUOUS;
    return fmi3OK;
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean no_set_prior, fmi3Boolean *enter_event,
                                       fmi3Boolean *terminate)
{
    Instance *in = instance;
    (void)no_set_prior;
    if (in == NULL || !instance_allowed(in, "fmi3CompletedIntegratorStep", CALL_COMPLETED_INTEGRATOR_STEP))
        return fmi3Error;
    if (enter_event == NULL || terminate == NULL)
        return (fmi3Status)instance_fail(in, "fmi3CompletedIntegratorStep", "NULL enterEventMode or terminateSimulation");
    *enter_event = fmi3False; /* no step events */
    *terminate = fmi3False;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *n)
{
    Instance *in = instance;
    if (in == NULL || !instance_allowed(in, "fmi3GetNumberOfContinuousStates", CALL_GET_NUMBER_OF))
        return fmi3Error;
    if (n == NULL)
        return (fmi3Status)instance_fail(in, "fmi3GetNumberOfContinuousStates", "NULL nContinuousStates");
    *n = N_STATES;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *n)
{
    Instance *in = instance;
    if (in == NULL || !instance_allowed(in, "fmi3GetNumberOfEventIndicators", CALL_GET_NUMBER_OF))
        return fmi3Error;
    if (n == NULL)
        return (fmi3Status)instance_fail(in, "fmi3GetNumberOfEventIndicators", "NULL nEventIndicators");
    *n = 0;
    return fmi3OK;
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 indicators[], size_t n)
{
    Instance *in = instance;
    (void)indicators;
    if (in == NULL || !instance_allowed(in, "fmi3GetEventIndicators", CALL_GET_EVALUATED))
        return fmi3Error;
    if (n > 0)
        return (fmi3Status)instance_fail(in, "fmi3GetEventIndicators", "%lu event indicators asked for: %s has none",
                                         (unsigned long)n, MODEL_NAME);
    return fmi3OK;
}

#if N_STATES > 0
fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    Instance *in = instance;
    if (in == NULL || !instance_allowed(in, "fmi3SetTime", CALL_SET_TIME))
        return fmi3Error;
    return (fmi3Status)instance_set_time(in, "fmi3SetTime", time);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 x[], size_t n)
{
    Instance *in = instance;
    if (in == NULL || !instance_allowed(in, "fmi3SetContinuousStates", CALL_SET_STATES))
        return fmi3Error;
    return (fmi3Status)instance_set_states(in, "fmi3SetContinuousStates", x, n);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[], size_t n)
{
    Instance *in = instance;
    if (in == NULL || !instance_allowed(in, "fmi3GetContinuousStateDerivatives", CALL_GET_EVALUATED))
        return fmi3Error;
    return (fmi3Status)instance_get_derivatives(in, "fmi3GetContinuousStateDerivatives", derivatives, n);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 x[], size_t n)
{
    Instance *in = instance;
    if (in == NULL || !instance_allowed(in, "fmi3GetContinuousStates", CALL_GET_EVALUATED))
        return fmi3Error;
    return (fmi3Status)instance_get_states(in, "fmi3GetContinuousStates", x, n);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[], size_t n)
{
    Instance *in = instance;
    if (in == NULL || !instance_allowed(in, "fmi3GetNominalsOfContinuousStates", CALL_GET_NOMINALS))
        return fmi3Error;
    return (fmi3Status)instance_get_nominals(in, "fmi3GetNominalsOfContinuousStates", nominals, n);
}
#else
/* a model without states makes no model-exchange instance: these refuse every instance */
fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    (void)time;
    return instance != NULL && instance_allowed(instance, "fmi3SetTime", CALL_SET_TIME) ? fmi3OK
                                                                                                 : fmi3Error;
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 x[], size_t n)
{
    (void)x, (void)n;
    return instance != NULL && instance_allowed(instance, "fmi3SetContinuousStates", CALL_SET_STATES) ? fmi3OK
                                                                                                 : fmi3Error;
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[], size_t n)
{
    (void)derivatives, (void)n;
    return instance != NULL && instance_allowed(instance, "fmi3GetContinuousStateDerivatives", CALL_GET_EVALUATED) ? fmi3OK
                                                                                                 : fmi3Error;
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 x[], size_t n)
{
    (void)x, (void)n;
    return instance != NULL && instance_allowed(instance, "fmi3GetContinuousStates", CALL_GET_EVALUATED) ? fmi3OK
                                                                                                 : fmi3Error;
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[], size_t n)
{
    (void)nominals, (void)n;
    return instance != NULL && instance_allowed(instance, "fmi3GetNominalsOfContinuousStates", CALL_GET_NOMINALS) ? fmi3OK
                                                                                                 : fmi3Error;
}
#endif

/* ------------------------------------------------------------------------ FMU state */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *state)
{
    if (instance == NULL)
        return fmi3Error;
    return (fmi3Status)instance_get_state(instance, "fmi3GetFMUState", state);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState state)
{
    if (instance == NULL)
        return fmi3Error;
    return (fmi3Status)instance_set_state(instance, "fmi3SetFMUState", state);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *state)
{
    (void)instance;
    instance_free_state(state);
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState state, size_t *size)
{
    if (instance == NULL)
        return fmi3Error;
    return (fmi3Status)instance_serialized_size(instance, "fmi3SerializedFMUStateSize", state, size);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState state, fmi3Byte bytes[], size_t size)
{
    if (instance == NULL)
        return fmi3Error;
    return (fmi3Status)instance_serialize(instance, "fmi3SerializeFMUState", "fmi3SerializedFMUStateSize", state,
                                          bytes, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte bytes[], size_t size, fmi3FMUState *state)
{
    if (instance == NULL)
        return fmi3Error;
    return (fmi3Status)instance_deserialize(instance, "fmi3DeserializeFMUState", bytes, size, state);
}
