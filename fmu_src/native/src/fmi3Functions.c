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
   (TIME_REFERENCE): it can be read, not set. */
#include <math.h>
#include <string.h>

#include "fmi3Functions.h"
#include "instance.h"

#define TIME_REFERENCE N_VARIABLES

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
#define IN(mode) (1u << (mode))
#define ANY_STATE (~0u)
/* the super state Initialized: after fmi3ExitInitializationMode, before fmi3Terminate */
#define INITIALIZED (IN(MODE_STEPPING) | IN(MODE_EVENT) | IN(MODE_CONTINUOUS))

static const char *mode_name(Mode mode)
{
    static const char *const NAMES[] = {"Instantiated", "Initialization Mode", "Step Mode", "Step Mode",
                                        "Terminated", "Event Mode", "Continuous-Time Mode"};
    return NAMES[mode];
}

/* Whether ``function`` may be called in the instance's state (a mask of IN(mode)); an instance
   latched by an error is in Terminated. A refusal is logged; it latches an unlatched instance. */
static int allowed(Instance *in, const char *function, unsigned states)
{
    if (in->now.error) {
        if (states & IN(MODE_TERMINATED))
            return 1;
        instance_refuse_if_latched(in, function);
        return 0;
    }
    if (states & IN(in->now.mode))
        return 1;
    instance_fail(in, function, "not allowed in %s (FMI 3.0 %s state machine; fmi3Reset starts again)",
                  mode_name(in->now.mode), ME(in) ? "model-exchange" : "co-simulation");
    return 0;
}

/* a function of the other interface: refused */
static int wrong_interface(Instance *in, const char *function, int needs_model_exchange)
{
    if (ME(in) == needs_model_exchange)
        return 0;
    instance_fail(in, function, needs_model_exchange
                  ? "a model-exchange function: this instance was made by fmi3InstantiateCoSimulation"
                  : "a co-simulation function: this instance was made by fmi3InstantiateModelExchange");
    return 1;
}

static fmi3Status not_provided(fmi3Instance instance, const char *function, unsigned states, const char *why)
{
    Instance *in = instance;
    if (in == NULL)
        return fmi3Error;
    if (!allowed(in, function, states))
        return fmi3Error;
    return (fmi3Status)instance_fail(in, function, "%s", why);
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
    if (in == NULL || !allowed(in, "fmi3EnterInitializationMode", IN(MODE_INSTANTIATED)))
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
    if (in == NULL || !allowed(in, "fmi3ExitInitializationMode", IN(MODE_INITIALIZATION)))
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
    if (in == NULL || wrong_interface(in, "fmi3EnterEventMode", 1)
        || !allowed(in, "fmi3EnterEventMode", IN(MODE_CONTINUOUS)))
        return fmi3Error;
    in->now.mode = MODE_EVENT;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    Instance *in = instance;
    if (in == NULL || !allowed(in, "fmi3Terminate", INITIALIZED))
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

/* where fmi3Set{VariableType} may be called (which variables: can_set of instance.c) */
#define SETTABLE (IN(MODE_INSTANTIATED) | IN(MODE_INITIALIZATION) | INITIALIZED)

static Status begin(Instance *in, const char *function, unsigned states, size_t n, const void *vr,
                    const void *value, size_t n_values)
{
    if (!allowed(in, function, states) || instance_arrays(in, function, n, vr, value) != STATUS_OK)
        return STATUS_ERROR;
    if (states == ANY_STATE) /* a getter */
        instance_initial_outputs(in);
    if (n_values != n)
        return instance_fail(in, function, "nValues = %lu for %lu value references: every variable of %s is "
                             "a scalar", (unsigned long)n_values, (unsigned long)n, MODEL_NAME);
    return STATUS_OK;
}

/* the variable of a setter; NULL (logged) for the independent variable and other refusals */
static const VariableInfo *to_set(Instance *in, const char *function, fmi3ValueReference vr, VariableType type)
{
    if (vr == TIME_REFERENCE) {
        instance_fail(in, function, "time (valueReference %u) is the independent variable: it cannot be set",
                      (unsigned)vr);
        return NULL;
    }
    if (in->now.mode == MODE_CONTINUOUS && type != TYPE_REAL) { /* only continuous inputs and states */
        instance_fail(in, function, "not allowed in Continuous-Time Mode (fmi3EnterEventMode first)");
        return NULL;
    }
    return instance_lookup(in, function, vr, type);
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Float64 values[],
                          size_t n_values)
{
    Instance *in = instance;
    size_t i;
    if (in == NULL || begin(in, "fmi3GetFloat64", ANY_STATE, n, vr, values, n_values) != STATUS_OK)
        return fmi3Error;
    for (i = 0; i < n; i++) {
        const VariableInfo *v;
        if (vr[i] == TIME_REFERENCE) {
            values[i] = in->now.time;
            continue;
        }
        if ((v = instance_lookup(in, "fmi3GetFloat64", vr[i], TYPE_REAL)) == NULL)
            return fmi3Error;
        values[i] = instance_get_real(in, v);
    }
    return fmi3OK;
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Boolean values[],
                          size_t n_values)
{
    Instance *in = instance;
    size_t i;
    if (in == NULL || begin(in, "fmi3GetBoolean", ANY_STATE, n, vr, values, n_values) != STATUS_OK)
        return fmi3Error;
    for (i = 0; i < n; i++) {
        const VariableInfo *v = instance_lookup(in, "fmi3GetBoolean", vr[i], TYPE_BOOLEAN);
        if (v == NULL)
            return fmi3Error;
        values[i] = instance_get_boolean(in, v) != 0;
    }
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Int32 values[],
                        size_t n_values)
{
    Instance *in = instance;
    size_t i;
    if (in == NULL || begin(in, "fmi3GetInt32", ANY_STATE, n, vr, values, n_values) != STATUS_OK)
        return fmi3Error;
    for (i = 0; i < n; i++) {
        const VariableInfo *v = instance_lookup(in, "fmi3GetInt32", vr[i], TYPE_INTEGER);
        if (v == NULL)
            return fmi3Error;
        values[i] = instance_get_integer(in, v);
    }
    return fmi3OK;
}

fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3String values[],
                         size_t n_values)
{
    Instance *in = instance;
    size_t i;
    if (in == NULL || begin(in, "fmi3GetString", ANY_STATE, n, vr, values, n_values) != STATUS_OK)
        return fmi3Error;
    for (i = 0; i < n; i++) {
        const VariableInfo *v = instance_lookup(in, "fmi3GetString", vr[i], TYPE_STRING);
        if (v == NULL)
            return fmi3Error;
        values[i] = instance_get_string(in, v);
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3Float64 values[],
                          size_t n_values)
{
    Instance *in = instance;
    size_t i;
    if (in == NULL || begin(in, "fmi3SetFloat64", SETTABLE, n, vr, values, n_values) != STATUS_OK)
        return fmi3Error;
    for (i = 0; i < n; i++) {
        const VariableInfo *v = to_set(in, "fmi3SetFloat64", vr[i], TYPE_REAL);
        if (v == NULL || instance_set_real(in, "fmi3SetFloat64", v, values[i]) != STATUS_OK)
            return fmi3Error;
    }
    instance_refresh(in);
    return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3Boolean values[],
                          size_t n_values)
{
    Instance *in = instance;
    size_t i;
    if (in == NULL || begin(in, "fmi3SetBoolean", SETTABLE, n, vr, values, n_values) != STATUS_OK)
        return fmi3Error;
    for (i = 0; i < n; i++) {
        const VariableInfo *v = to_set(in, "fmi3SetBoolean", vr[i], TYPE_BOOLEAN);
        if (v == NULL || instance_set_boolean(in, "fmi3SetBoolean", v, values[i]) != STATUS_OK)
            return fmi3Error;
    }
    return fmi3OK;
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3Int32 values[],
                        size_t n_values)
{
    Instance *in = instance;
    size_t i;
    if (in == NULL || begin(in, "fmi3SetInt32", SETTABLE, n, vr, values, n_values) != STATUS_OK)
        return fmi3Error;
    for (i = 0; i < n; i++) {
        const VariableInfo *v = to_set(in, "fmi3SetInt32", vr[i], TYPE_INTEGER);
        if (v == NULL || instance_set_integer(in, "fmi3SetInt32", v, values[i]) != STATUS_OK)
            return fmi3Error;
    }
    return fmi3OK;
}

fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3String values[],
                         size_t n_values)
{
    Instance *in = instance;
    size_t i;
    if (in == NULL || begin(in, "fmi3SetString", SETTABLE, n, vr, values, n_values) != STATUS_OK)
        return fmi3Error;
    for (i = 0; i < n; i++) {
        const VariableInfo *v = to_set(in, "fmi3SetString", vr[i], TYPE_STRING);
        if (v == NULL || instance_set_string(in, "fmi3SetString", v, values[i]) != STATUS_OK)
            return fmi3Error;
    }
    return fmi3OK;
}

/* the variable types the FMU has none of: any value reference is unknown */
static fmi3Status none_of(fmi3Instance instance, const char *function, const char *type, unsigned states,
                          const fmi3ValueReference vr[], size_t n, const void *values)
{
    Instance *in = instance;
    if (in == NULL || !allowed(in, function, states) || instance_arrays(in, function, n, vr, values) != STATUS_OK)
        return fmi3Error;
    if (n > 0)
        return (fmi3Status)instance_fail(in, function, "valueReference %u: %s has no %s variables", (unsigned)vr[0],
                                         MODEL_NAME, type);
    return fmi3OK;
}

#define NONE_OF(TYPE, CTYPE)                                                                                     \
    fmi3Status fmi3Get##TYPE(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, CTYPE values[],    \
                             size_t n_values)                                                                     \
    {                                                                                                            \
        (void)n_values;                                                                                          \
        return none_of(instance, "fmi3Get" #TYPE, #TYPE, ANY_STATE, vr, n, values);                              \
    }                                                                                                            \
    fmi3Status fmi3Set##TYPE(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const CTYPE values[], \
                             size_t n_values)                                                                     \
    {                                                                                                            \
        (void)n_values;                                                                                          \
        return none_of(instance, "fmi3Set" #TYPE, #TYPE, SETTABLE, vr, n, values);                               \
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
    return none_of(instance, "fmi3GetBinary", "Binary", ANY_STATE, vr, n, values);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const size_t sizes[],
                         const fmi3Binary values[], size_t n_values)
{
    (void)sizes;
    (void)n_values;
    return none_of(instance, "fmi3SetBinary", "Binary", SETTABLE, vr, n, values);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Clock values[])
{
    return none_of(instance, "fmi3GetClock", "Clock", ANY_STATE, vr, n, values);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3Clock values[])
{
    return none_of(instance, "fmi3SetClock", "Clock", SETTABLE, vr, n, values);
}

/* -------------------------------------------------- what these FMUs do not provide */

#define NO_CLOCKS "%s has no clocks"

static fmi3Status no_clocks(fmi3Instance instance, const char *function)
{
    Instance *in = instance;
    if (in == NULL || !allowed(in, function, ANY_STATE))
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
    return not_provided(instance, "fmi3GetNumberOfVariableDependencies", ANY_STATE,
                        "providesPerElementDependencies is false: the dependencies are in modelDescription.xml");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent, size_t element[],
                                       fmi3ValueReference independents[], size_t independent_elements[],
                                       fmi3DependencyKind kinds[], size_t n)
{
    (void)dependent, (void)element, (void)independents, (void)independent_elements, (void)kinds, (void)n;
    return not_provided(instance, "fmi3GetVariableDependencies", ANY_STATE,
                        "providesPerElementDependencies is false: the dependencies are in modelDescription.xml");
}

/* where the partial derivatives could be asked for, had the FMU them */
#define DERIVATIVES_STATES (IN(MODE_INITIALIZATION) | INITIALIZED | IN(MODE_TERMINATED))

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t n_unknowns,
                                        const fmi3ValueReference knowns[], size_t n_knowns, const fmi3Float64 seed[],
                                        size_t n_seed, fmi3Float64 sensitivity[], size_t n_sensitivity)
{
    (void)unknowns, (void)n_unknowns, (void)knowns, (void)n_knowns, (void)seed, (void)n_seed, (void)sensitivity,
        (void)n_sensitivity;
    return not_provided(instance, "fmi3GetDirectionalDerivative", DERIVATIVES_STATES,
                        "providesDirectionalDerivatives is false");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t n_unknowns,
                                    const fmi3ValueReference knowns[], size_t n_knowns, const fmi3Float64 seed[],
                                    size_t n_seed, fmi3Float64 sensitivity[], size_t n_sensitivity)
{
    (void)unknowns, (void)n_unknowns, (void)knowns, (void)n_knowns, (void)seed, (void)n_seed, (void)sensitivity,
        (void)n_sensitivity;
    return not_provided(instance, "fmi3GetAdjointDerivative", DERIVATIVES_STATES, "providesAdjointDerivatives is false");
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance)
{
    return not_provided(instance, "fmi3EnterConfigurationMode", IN(MODE_INSTANTIATED) | INITIALIZED,
                        "there are no structural parameters to configure");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance)
{
    Instance *in = instance;
    if (in == NULL)
        return fmi3Error;
    allowed(in, "fmi3ExitConfigurationMode", 0u); /* never in (Re)configuration Mode: always refused */
    return fmi3Error;
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance)
{
    Instance *in = instance;
    if (in == NULL || wrong_interface(in, "fmi3EvaluateDiscreteStates", 1))
        return fmi3Error;
    return not_provided(instance, "fmi3EvaluateDiscreteStates", IN(MODE_EVENT),
                        "providesEvaluateDiscreteStates is false (there are no discrete states)");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *update_needed, fmi3Boolean *terminate,
                                    fmi3Boolean *nominals_changed, fmi3Boolean *values_changed,
                                    fmi3Boolean *next_event_time_defined, fmi3Float64 *next_event_time)
{
    Instance *in = instance;
    if (in == NULL || wrong_interface(in, "fmi3UpdateDiscreteStates", 1)
        || !allowed(in, "fmi3UpdateDiscreteStates", IN(MODE_EVENT)))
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
    Instance *in = instance;
    if (in == NULL || wrong_interface(in, "fmi3EnterStepMode", 0))
        return fmi3Error;
    return not_provided(instance, "fmi3EnterStepMode", IN(MODE_EVENT), "hasEventMode is false: there is no Event "
                        "Mode to leave (fmi3ExitInitializationMode enters Step Mode)");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                    const fmi3Int32 orders[], fmi3Float64 values[], size_t n_values)
{
    Instance *in = instance;
    (void)vr, (void)n, (void)orders, (void)values, (void)n_values;
    if (in == NULL || wrong_interface(in, "fmi3GetOutputDerivatives", 0))
        return fmi3Error;
    return not_provided(instance, "fmi3GetOutputDerivatives", IN(MODE_STEPPING) | IN(MODE_TERMINATED),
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
    if (in == NULL)
        return fmi3Error;
    if (in->now.error || in->now.mode != MODE_STEPPING) {
        if (!wrong_interface(in, "fmi3DoStep", 0))
            allowed(in, "fmi3DoStep", IN(MODE_STEPPING));
        return fmi3Error;
    }
    if (event_handling_needed == NULL || terminate == NULL || early_return == NULL || last_successful_time == NULL)
        return (fmi3Status)instance_fail(in, "fmi3DoStep", "NULL pointer for eventHandlingNeeded, "
                                         "terminateSimulation, earlyReturn or lastSuccessfulTime");
    if (self->stop_time_defined && t + h > self->stop_time + 1e-9 * (fabs(self->stop_time) > 1.0 ? fabs(self->stop_time) : 1.0))
        return (fmi3Status)instance_fail(in, "fmi3DoStep", "a step to %.17g s goes past stopTime = %.17g s", t + h,
                                         self->stop_time);
    status = instance_step(in, "fmi3DoStep", t, h);
    *event_handling_needed = fmi3False;
    *terminate = fmi3False;
    *early_return = fmi3False;
    *last_successful_time = in->now.time;
    return (fmi3Status)status;
}

/* ------------------------------------------------------------------ model exchange */

/* where the model-exchange values are evaluated */
#define EVALUATED (IN(MODE_INITIALIZATION) | IN(MODE_EVENT) | IN(MODE_CONTINUOUS) | IN(MODE_TERMINATED))

static int model_exchange_call(Instance *in, const char *function, unsigned states)
{
    return in != NULL && !wrong_interface(in, function, 1) && allowed(in, function, states);
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance)
{
    Instance *in = instance;
    if (!model_exchange_call(in, "fmi3EnterContinuousTimeMode", IN(MODE_EVENT)))
        return fmi3Error;
    in->now.mode = MODE_CONTINUOUS;
    return fmi3OK;
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean no_set_prior, fmi3Boolean *enter_event,
                                       fmi3Boolean *terminate)
{
    Instance *in = instance;
    (void)no_set_prior;
    if (!model_exchange_call(in, "fmi3CompletedIntegratorStep", IN(MODE_CONTINUOUS)))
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
    if (!model_exchange_call(in, "fmi3GetNumberOfContinuousStates", IN(MODE_INSTANTIATED) | IN(MODE_EVENT)))
        return fmi3Error;
    if (n == NULL)
        return (fmi3Status)instance_fail(in, "fmi3GetNumberOfContinuousStates", "NULL nContinuousStates");
    *n = N_STATES;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *n)
{
    Instance *in = instance;
    if (!model_exchange_call(in, "fmi3GetNumberOfEventIndicators", IN(MODE_INSTANTIATED) | IN(MODE_EVENT)))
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
    if (!model_exchange_call(in, "fmi3GetEventIndicators", EVALUATED))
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
    if (!model_exchange_call(in, "fmi3SetTime", IN(MODE_CONTINUOUS)))
        return fmi3Error;
    return (fmi3Status)instance_set_time(in, "fmi3SetTime", time);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 x[], size_t n)
{
    Instance *in = instance;
    if (!model_exchange_call(in, "fmi3SetContinuousStates", IN(MODE_CONTINUOUS)))
        return fmi3Error;
    return (fmi3Status)instance_set_states(in, "fmi3SetContinuousStates", x, n);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[], size_t n)
{
    Instance *in = instance;
    if (!model_exchange_call(in, "fmi3GetContinuousStateDerivatives", EVALUATED))
        return fmi3Error;
    return (fmi3Status)instance_get_derivatives(in, "fmi3GetContinuousStateDerivatives", derivatives, n);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 x[], size_t n)
{
    Instance *in = instance;
    if (!model_exchange_call(in, "fmi3GetContinuousStates", EVALUATED))
        return fmi3Error;
    return (fmi3Status)instance_get_states(in, "fmi3GetContinuousStates", x, n);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[], size_t n)
{
    Instance *in = instance;
    if (!model_exchange_call(in, "fmi3GetNominalsOfContinuousStates", EVALUATED))
        return fmi3Error;
    return (fmi3Status)instance_get_nominals(in, "fmi3GetNominalsOfContinuousStates", nominals, n);
}
#else
/* a model without states makes no model-exchange instance: these refuse every instance */
fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    (void)time;
    return model_exchange_call(instance, "fmi3SetTime", 0u) ? fmi3OK : fmi3Error;
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 x[], size_t n)
{
    (void)x, (void)n;
    return model_exchange_call(instance, "fmi3SetContinuousStates", 0u) ? fmi3OK : fmi3Error;
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[], size_t n)
{
    (void)derivatives, (void)n;
    return model_exchange_call(instance, "fmi3GetContinuousStateDerivatives", 0u) ? fmi3OK : fmi3Error;
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 x[], size_t n)
{
    (void)x, (void)n;
    return model_exchange_call(instance, "fmi3GetContinuousStates", 0u) ? fmi3OK : fmi3Error;
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[], size_t n)
{
    (void)nominals, (void)n;
    return model_exchange_call(instance, "fmi3GetNominalsOfContinuousStates", 0u) ? fmi3OK : fmi3Error;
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
