/* A test FMU (FMI 3.0 co-simulation) that asks to end the simulation: its step that reaches the
   parameter stop_at sets terminateSimulation. Output y = its time. fmi3Terminate logs the time it
   was called at, so that a test sees the importer call it. The test appends a stub returning
   fmi3Error for every other fmi3 function that fmpy loads. C99. */

#include <stdlib.h>
#include <stdio.h>

#include "fmi3PlatformTypes.h"

typedef enum { fmi3OK, fmi3Warning, fmi3Discard, fmi3Error, fmi3Fatal } fmi3Status;
typedef void (*fmi3LogMessageCallback)(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                                       fmi3String message);

typedef struct {
    double time, stop_at;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
} Stopper;

const char *fmi3GetVersion(void) { return "3.0"; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean on, size_t n, const fmi3String categories[])
{
    (void)instance; (void)on; (void)n; (void)categories;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resources,
                                         fmi3Boolean visible, fmi3Boolean logging, fmi3Boolean event_mode,
                                         fmi3Boolean early_return, const fmi3ValueReference required[],
                                         size_t n_required, fmi3InstanceEnvironment env,
                                         fmi3LogMessageCallback log, void *intermediate_update)
{
    (void)name; (void)token; (void)resources; (void)visible; (void)logging; (void)event_mode;
    (void)early_return; (void)required; (void)n_required; (void)intermediate_update;
    Stopper *s = calloc(1, sizeof *s);
    if (s == NULL) return NULL;
    s->stop_at = 0.5;
    s->env = env;
    s->log = log;
    return s;
}

void fmi3FreeInstance(fmi3Instance instance) { free(instance); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean tolerance_defined, fmi3Float64 tolerance,
                                       fmi3Float64 start, fmi3Boolean stop_defined, fmi3Float64 stop)
{
    (void)tolerance_defined; (void)tolerance; (void)stop_defined; (void)stop;
    ((Stopper *)instance)->time = start;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) { (void)instance; return fmi3OK; }

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    Stopper *s = instance;
    char text[64];
    snprintf(text, sizeof text, "fmi3Terminate at t = %g", s->time);
    s->log(s->env, fmi3OK, "logAll", text);
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) { ((Stopper *)instance)->time = 0.0; return fmi3OK; }

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Float64 values[],
                          size_t n_values)
{
    Stopper *s = instance;
    if (n != n_values) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] > 2) return fmi3Error;
        values[i] = vr[i] == 1 ? s->stop_at : s->time;
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                          const fmi3Float64 values[], size_t n_values)
{
    if (n != n_values) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 1) return fmi3Error;
        ((Stopper *)instance)->stop_at = values[i];
    }
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 t, fmi3Float64 h, fmi3Boolean no_set_state,
                      fmi3Boolean *event_handling_needed, fmi3Boolean *terminate, fmi3Boolean *early_return,
                      fmi3Float64 *last_successful_time)
{
    Stopper *s = instance;
    (void)no_set_state;
    s->time = t + h;
    *event_handling_needed = fmi3False;
    *early_return = fmi3False;
    *terminate = s->time >= s->stop_at - 1e-12;
    *last_successful_time = s->time;
    return fmi3OK;
}
