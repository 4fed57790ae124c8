/* What the generic FMI glue (instance.c, called by fmi2Functions.c and fmi3Functions.c) needs
   from a model, and nothing else. No FMI header is included here: the model is the same for
   every FMI version.

   A model folder (WMRController/, WMRPlant/) holds model.c, which implements the functions
   below with only the equations of its Python twin (controller/, plant/) and calls no FMI
   function, and model_state.h, which defines ModelState: every value the next step depends
   on, as plain data (copied with memcpy for the FMU state and serialized byte for byte).
   config.h is generated at build time from the Python parameter and signal tables
   (fmu_src/native_build.py): the Inputs, Outputs and Parameters structs, the number of
   continuous states, and the variable table with names, value references, types, starts and
   bounds. */
#ifndef MODEL_H
#define MODEL_H

#include <stddef.h>

typedef int ModelBoolean; /* the layout of fmi2Boolean; the FMI 3.0 glue converts from bool */
typedef int ModelInteger; /* fmi2Integer, fmi3Int32: 32 bits on every platform built for */

typedef enum { TYPE_REAL, TYPE_BOOLEAN, TYPE_STRING, TYPE_INTEGER } VariableType;
/* CAUSALITY_LOCAL: the derivative of a continuous state (Model Exchange), computed on request;
   CAUSALITY_INDEPENDENT: FMI 3.0's time, which the glue declares (not in the table) */
typedef enum {
    CAUSALITY_INPUT, CAUSALITY_OUTPUT, CAUSALITY_PARAMETER, CAUSALITY_LOCAL, CAUSALITY_INDEPENDENT
} Causality;

/* One row of the generated variable table; its index is the value reference. */
typedef struct {
    const char *name;
    VariableType type;
    Causality causality;
    size_t offset;               /* into Inputs, Outputs or Parameters by causality; a state index (local) */
    double start;                /* Real, Integer and Boolean */
    const char *start_string;    /* String */
    double low, high;            /* inclusive bounds of a Real or Integer parameter (-inf, inf: none) */
    int strict;                  /* the lower bound is exclusive */
    const char *const *choices;  /* NULL-terminated allowed values of a String, or NULL */
    const char *unit;
} VariableInfo;

#include "config.h"
#include "model_state.h"

/* MODEL_WARNING: the step or start is done, but the host must hear why[] (a warning status). */
typedef enum { MODEL_OK, MODEL_WARNING, MODEL_DISCARD, MODEL_ERROR } ModelStatus;

/* Constants computed once from the parameters (opaque to the glue; may own memory). */
typedef struct ModelConstants ModelConstants;

/* Build the constants for checked parameters (each within its table bounds); on failure
   write the reason to why[n] and return MODEL_ERROR. */
ModelStatus model_build(const Parameters *p, ModelConstants **constants, char *why, size_t n);
void model_free(ModelConstants *constants);
/* The library's reset values, at ``time`` (what a freshly built Python object holds). */
void model_reset(const ModelConstants *c, ModelState *s, double time);
/* ExitInitializationMode: from reset values to the start time, with the current inputs.
   model_start and model_step may return MODEL_WARNING with a reason: done, and reported. */
ModelStatus model_start(const ModelConstants *c, ModelState *s, double start_time, const Inputs *u,
                        char *why, size_t n);
/* DoStep over [t, t + h] with the inputs held; h > 0 and finite. */
ModelStatus model_step(const ModelConstants *c, ModelState *s, double t, double h, const Inputs *u,
                       char *why, size_t n);
void model_outputs(const ModelConstants *c, const ModelState *s, Outputs *y);

#if N_STATES > 0
/* Model Exchange, for a model with continuous states (N_STATES in config.h, in the order of
   the derivative variables of the table): the host integrates them. What of the model only a
   sampled step can carry is refused: model_exchange_refusal writes why to why[n] and returns
   MODEL_ERROR for constants Model Exchange cannot run (ExitInitializationMode fails with it). */
ModelStatus model_exchange_refusal(const ModelConstants *c, char *why, size_t n);
void model_get_states(const ModelState *s, double x[N_STATES]);
/* The model at ``time`` with the states x and the inputs acting now (the outputs follow). */
void model_set_states(const ModelConstants *c, ModelState *s, double time, const double x[N_STATES],
                      const Inputs *u);
/* dx/dt at the model's time, states and inputs (as set by model_set_states, or held over the
   last co-simulation step). */
void model_derivatives(const ModelConstants *c, const ModelState *s, double dx[N_STATES]);
#endif

#endif
