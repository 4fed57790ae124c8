/* What the FMI 2.0 and FMI 3.0 entry points (fmi2Functions.c, fmi3Functions.c) share: the
   instance, parameter storage and checks, logging with categories, the error latch, the
   steps, FMU state snapshots and their serialization. It includes no FMI header: the entry
   points check the calling sequence of their version, convert their types and call these.

   The statuses are those of both versions (fmi2Status and fmi3Status have the same first five
   values). Every failure here logs its reason, names the variable, and latches the instance
   (FMI 2.0's state "error"; FMI 3.0's "Terminated" after fmi3Error); a latched instance keeps
   its first reason. There are no global variables: every call touches only its own instance. */
#ifndef INSTANCE_H
#define INSTANCE_H

#include <math.h>
#include <stddef.h>

#include "model.h"

#define MESSAGE_SIZE 2048 /* a step's warnings together: the step bound's, the reference's and the monitor's */

typedef enum { STATUS_OK, STATUS_WARNING, STATUS_DISCARD, STATUS_ERROR, STATUS_FATAL } Status;

/* MODE_STEPPING: FMI 2.0's stepComplete, FMI 3.0's Step Mode; MODE_STEP_FAILED: FMI 2.0 only
   (FMI 3.0 keeps Step Mode after a discarded step); MODE_EVENT and MODE_CONTINUOUS: Model
   Exchange. The error latch is a flag beside the mode. */
typedef enum {
    MODE_INSTANTIATED, MODE_INITIALIZATION, MODE_STEPPING, MODE_STEP_FAILED, MODE_TERMINATED,
    MODE_EVENT, MODE_CONTINUOUS
} Mode;
#define LAST_MODE MODE_CONTINUOUS

typedef enum { INTERFACE_CO_SIMULATION, INTERFACE_MODEL_EXCHANGE } Interface;

/* The calls of both FMI versions by where they are allowed: one row each of the state-machine table
   (instance.c, STATE_MACHINE) that both entry points ask through instance_allowed. */
typedef enum {
    CALL_SETUP_EXPERIMENT, CALL_ENTER_INITIALIZATION, CALL_EXIT_INITIALIZATION, CALL_TERMINATE,
    CALL_GET,                  /* fmi2Get{Real,Integer,Boolean,String}, fmi3Get{VariableType} */
    CALL_SET_CONTINUOUS,       /* fmi2SetReal, fmi3SetFloat64: also in Continuous-Time Mode */
    CALL_SET_DISCRETE,         /* the other setters */
    CALL_DO_STEP, CALL_STATUS, /* the FMI 2.0 status inquiries */
    CALL_DIRECTIONAL_DERIVATIVE, CALL_INPUT_DERIVATIVES, CALL_OUTPUT_DERIVATIVES,
    CALL_ENTER_CONFIGURATION, CALL_EXIT_CONFIGURATION,
    CALL_ANYWHERE,             /* FMI 3.0's clocks and per-element dependencies: refused for what they are */
    CALL_ENTER_STEP_MODE, CALL_ENTER_EVENT_MODE, CALL_UPDATE_DISCRETE_STATES, CALL_ENTER_CONTINUOUS_TIME_MODE,
    CALL_COMPLETED_INTEGRATOR_STEP, CALL_SET_TIME, CALL_SET_STATES,
    CALL_GET_EVALUATED,        /* states, derivatives, event indicators */
    CALL_GET_NOMINALS, CALL_GET_NUMBER_OF,
    N_CALLS
} Call;

/* everything an FMU state holds; an Instance holds one as its current state */
typedef struct {
    Mode mode;
    int error;                   /* latched */
    char error_message[MESSAGE_SIZE];
    double start_time, time;
    Inputs inputs;
    Parameters parameters;       /* strings owned */
    Parameters model_parameters; /* what the constants were built from (strings owned) */
    ModelState model;
} Snapshot;

typedef struct Instance Instance;

/* hands one formatted message to the host's logger (the version's callback) */
typedef void Emit(const Instance *in, Status status, const char *category, const char *text);

struct Instance {
    char *name;
    const char *fmi;           /* "fmi2" or "fmi3": the prefix of function names in messages */
    int version;               /* 2 or 3: the column of the state-machine table */
    Interface interface;
    int keep_state_on_discard; /* FMI 3.0: a discarded step leaves the FMU as before the call */
    int time_is_variable;      /* FMI 3.0: the independent variable time has value reference N_VARIABLES */
    Emit *emit;
    int logging_on;
    unsigned categories;
    Snapshot now;
    ModelConstants *constants;
    Outputs outputs;
};

/* ------------------------------------------------------------------- life cycle */

/* A fresh instance in a block of ``size`` bytes (>= sizeof(Instance), the version's callbacks
   after it), or NULL without memory. */
Instance *instance_new(size_t size, const char *name, const char *fmi, Interface interface, Emit *emit,
                       int logging_on);
/* NULL after logging why (wrong token, out of memory); otherwise ``in`` */
Instance *instance_start(Instance *in, const char *function);
void instance_free(Instance *in);
Status instance_reset(Instance *in, const char *function);

/* ------------------------------------------------------------- logging, the latch */

void instance_log(const Instance *in, Status status, const char *function, const char *format, ...);
/* log an error, latch it (the first reason is kept) and return STATUS_ERROR */
Status instance_fail(Instance *in, const char *function, const char *format, ...);
/* STATUS_OK, or STATUS_ERROR (logged) if the instance is latched */
Status instance_refuse_if_latched(Instance *in, const char *function);
/* 1 if ``function``, the call ``call`` of the state-machine table, may be made now (in this interface, this
   state, latched or not); otherwise 0 after logging why and latching */
int instance_allowed(Instance *in, const char *function, Call call);
Status instance_set_debug_logging(Instance *in, const char *function, int logging_on, size_t n,
                                  const char *const categories[]);

/* ------------------------------------------------------- initialisation and steps */

Status instance_setup(Instance *in, const char *function, double start_time);
/* build the model from the parameters, start it at the start time; the mode is the caller's */
Status instance_exit_initialization(Instance *in, const char *function);
/* a step of a stepping instance: checks h and t, calls the model */
Status instance_step(Instance *in, const char *function, double t, double h);

/* ---------------------------------------------------------------- get and set */

/* The getters and setters run for every value of every FMI call: the value-reference lookup, the
   getters and the setting of a finite input are inline here (the entry points call them in their
   loops), everything that fails or checks a parameter is in instance.c. */

/* NULL after logging why: vr is not a variable of this model, or not of this type */
const VariableInfo *instance_lookup_failed(Instance *in, const char *function, unsigned vr, VariableType type);

static inline const VariableInfo *instance_lookup(Instance *in, const char *function, unsigned vr, VariableType type)
{
    if (vr >= N_VARIABLES || VARIABLES[vr].type != type)
        return instance_lookup_failed(in, function, vr, type);
    return &VARIABLES[vr];
}

/* NULL arrays for n > 0 values are refused */
Status instance_arrays(Instance *in, const char *function, size_t n, const void *vr, const void *value);
/* the start of every getter (setter) of both versions: the state machine, the arrays, and for a getter in
   initialisation mode the outputs a model gives there; STATUS_OK or the refusal (logged, latched) */
Status instance_begin_get(Instance *in, const char *function, size_t n, const void *vr, const void *value);
Status instance_begin_set(Instance *in, const char *function, Call call, size_t n, const void *vr, const void *value);

/* The loop of every typed getter of both versions, written once: value[i] = READ(in, v) of the variable v
   with value reference vr[i] and type TYPE (a variable of another type, an unknown value reference: the
   version's error status ERROR, logged and latched). */
#define INSTANCE_GET_VALUES(in, function, TYPE, vr, n, value, READ, ERROR)                       \
    do {                                                                                        \
        size_t i_;                                                                              \
        for (i_ = 0; i_ < (n); i_++) {                                                          \
            const VariableInfo *v_ = instance_lookup(in, function, (vr)[i_], TYPE);             \
            if (v_ == NULL)                                                                     \
                return ERROR;                                                                   \
            (value)[i_] = READ(in, v_);                                                         \
        }                                                                                       \
    } while (0)

/* ... and of every typed setter: WRITE(in, function, v, value[i]) != STATUS_OK returns ERROR */
#define INSTANCE_SET_VALUES(in, function, TYPE, vr, n, value, WRITE, ERROR)                      \
    do {                                                                                        \
        size_t i_;                                                                              \
        for (i_ = 0; i_ < (n); i_++) {                                                          \
            const VariableInfo *v_ = instance_lookup(in, function, (vr)[i_], TYPE);             \
            if (v_ == NULL || WRITE(in, function, v_, (value)[i_]) != STATUS_OK)                \
                return ERROR;                                                                   \
        }                                                                                       \
    } while (0)

/* the value of v in the instance: its input, output or parameter */
static inline char *instance_field(const Instance *in, const VariableInfo *v)
{
    const char *base = v->causality == CAUSALITY_INPUT ? (const char *)&in->now.inputs
                       : v->causality == CAUSALITY_OUTPUT ? (const char *)&in->outputs
                       : v->causality == CAUSALITY_INDEPENDENT ? (const char *)&in->now.time
                       : (const char *)&in->now.parameters;
    return (char *)base + v->offset;
}

#if N_STATES > 0
/* the derivative of a continuous state (Model Exchange), computed on request */
double instance_derivative(Instance *in, const VariableInfo *v);
#endif

static inline double instance_get_real(Instance *in, const VariableInfo *v)
{
#if N_STATES > 0
    if (v->causality == CAUSALITY_LOCAL)
        return instance_derivative(in, v);
#endif
    return *(const double *)instance_field(in, v);
}

static inline ModelBoolean instance_get_boolean(const Instance *in, const VariableInfo *v)
{
    return *(const ModelBoolean *)instance_field(in, v);
}

static inline ModelInteger instance_get_integer(const Instance *in, const VariableInfo *v)
{
    return *(const ModelInteger *)instance_field(in, v);
}

static inline const char *instance_get_string(const Instance *in, const VariableInfo *v)
{
    return *(const char *const *)instance_field(in, v);
}

/* instance_set_real for all that is not a finite input: refusals, parameters and their bounds */
Status instance_set_real_checked(Instance *in, const char *function, const VariableInfo *v, double value);

static inline Status instance_set_real(Instance *in, const char *function, const VariableInfo *v, double value)
{
    if (v->causality == CAUSALITY_INPUT && isfinite(value)) {
        *(double *)instance_field(in, v) = value;
        return STATUS_OK;
    }
    return instance_set_real_checked(in, function, v, value);
}

Status instance_set_boolean(Instance *in, const char *function, const VariableInfo *v, int value);
Status instance_set_integer(Instance *in, const char *function, const VariableInfo *v, long value);
/* the type none of these FMUs' variables has (FMI 3.0's Float32, Int8 ... Binary, Clock but Int32): every value
   reference is refused, naming the type */
Status instance_none_of(Instance *in, const char *function, const char *type, size_t n, const void *vr,
                        const void *value);
Status instance_set_string(Instance *in, const char *function, const VariableInfo *v, const char *value);
/* a getter in initialisation mode: the outputs of a model that defines MODEL_OUTPUTS_IN_INITIALIZATION
   (they need no inputs) follow the parameters set so far */
void instance_initial_outputs(Instance *in);
/* after inputs, time or states changed in Model Exchange: the outputs follow */
void instance_refresh(Instance *in);

#if N_STATES > 0
Status instance_set_time(Instance *in, const char *function, double time);
Status instance_set_states(Instance *in, const char *function, const double x[], size_t n);
Status instance_get_states(Instance *in, const char *function, double x[], size_t n);
Status instance_get_derivatives(Instance *in, const char *function, double dx[], size_t n);
Status instance_get_nominals(Instance *in, const char *function, double nominals[], size_t n);
#endif

/* ------------------------------------------------------------------ FMU state */

/* ``function`` names the call; ``size_function`` the one that gives the size (in messages) */
Status instance_get_state(Instance *in, const char *function, void **state);
Status instance_set_state(Instance *in, const char *function, const void *state);
void instance_free_state(void **state);
Status instance_serialized_size(Instance *in, const char *function, const void *state, size_t *size);
Status instance_serialize(Instance *in, const char *function, const char *size_function, const void *state,
                          unsigned char *bytes, size_t size);
Status instance_deserialize(Instance *in, const char *function, const unsigned char *bytes, size_t size,
                            void **state);

#endif
