/* WMRController: the model entry that the FMI glue (src/instance.c) calls, the C twin of
   fmu_src/python/controller_fmu.py and controller/__init__.py's make_controller. The controller itself is
   the C files of controller/ beside this folder, one per module of controller/ (sampled.c the sample clock,
   paper_law.c, damped_law.c and baseline_law.c the laws), each function in the same order of operations as its
   Python twin so that both runtimes compute bit-identical results (compiled with -ffp-contract=off, the same
   libm). No FMI call here. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"
#include "sampled.h"

/* make_controller: the law that the parameter law names (its values are the table's choices) */
static const Law *law_named(const char *name)
{
    if (strcmp(name, "damped") == 0)
        return &DAMPED_LAW;
    if (strcmp(name, "paper") == 0)
        return &PAPER_LAW;
    return &BASELINE_LAW;
}

ModelStatus model_build(const Parameters *p, ModelConstants **constants, char *why, size_t n)
{
    Problem problem = {MODEL_OK, NULL, 0};
    ModelConstants *c = calloc(1, sizeof *c);
    problem.why = why;
    problem.n = n;
    if (c == NULL) {
        snprintf(why, n, "out of memory");
        return MODEL_ERROR;
    }
    c->law = law_named(p->law);
    c->law->build(p, c, &problem);
    if (problem.status != MODEL_OK) {
        model_free(c);
        return MODEL_ERROR;
    }
    *constants = c;
    return MODEL_OK;
}

void model_free(ModelConstants *c)
{
    if (c == NULL)
        return;
    free_trajectory(&c->trajectory);
    free(c);
}

void model_reset(const ModelConstants *c, ModelState *s, double time)
{
    (void)time;
    memset(s, 0, sizeof *s); /* t_prev = None, every output 0.0, saturated False, the laws' states 0, no join */
    s->out.step_max = c->step_bound;
}

ModelStatus model_start(const ModelConstants *c, ModelState *s, double start_time, const Inputs *u, char *why,
                        size_t n)
{
    /* a failure of the first sample is a bad parameter set or input: fmi2Error, not a discarded step */
    ModelStatus status = sampled_sample(c, s, start_time, u, why, n);
    return status == MODEL_OK || status == MODEL_WARNING ? status : MODEL_ERROR;
}

ModelStatus model_step(const ModelConstants *c, ModelState *s, double t, double h, const Inputs *u, char *why,
                       size_t n)
{
    return sampled_sample(c, s, t + h, u, why, n);
}

void model_outputs(const ModelConstants *c, const ModelState *s, Outputs *y)
{
    (void)c;
    *y = s->out;
}
