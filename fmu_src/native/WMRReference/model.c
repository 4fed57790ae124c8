/* WMRReference: the C twin of controller/trajectories.py's Generator and of
   fmu_src/python/reference_fmu.py: a trajectory of the built-in kinds or the CSV fit (controller/trajectories.c,
   the code the controller samples internally) as the seven desired.* outputs. No FMI call here.

   The template for a planner of your own: keep the outputs (their names connect to the controller's
   inputs), replace the trajectory by your planner in model_build (what it needs once) and in sample
   (one reference sample at time t), and list its parameters in the parameter table. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"
#include "trajectories.h"

struct ModelConstants {
    Trajectory trajectory;
};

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
    from_parameters(&c->trajectory, p, &problem);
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

/* Generator.sample */
static ModelStatus sample(const ModelConstants *c, ModelState *s, double t, char *why, size_t n)
{
    Problem problem = {MODEL_OK, NULL, 0};
    Reference ref;
    problem.why = why;
    problem.n = n;
    /* a reference that stands still keeps the heading it had: the previous theta_d */
    trajectory_sample(&c->trajectory, sample_time(&c->trajectory, t, s->has_t, s->t), s->has_t, s->out.theta_d,
                      &ref, &problem);
    if (problem.status != MODEL_OK)
        return problem.status;
    s->out.x_d = ref.xd;
    s->out.y_d = ref.yd;
    s->out.theta_d = ref.thd;
    s->out.v_d = ref.vd;
    s->out.w_d = ref.wd;
    s->out.v_d_dot = ref.vd_dot;
    s->out.w_d_dot = ref.wd_dot;
    s->t = t;
    s->has_t = 1;
    return MODEL_OK;
}

/* Generator.__init__ and reset(time): the sample at ``time``, or the start values (desired.v = -1: not set)
   where the trajectory is not defined there */
void model_reset(const ModelConstants *c, ModelState *s, double time)
{
    char why[256];
    memset(s, 0, sizeof *s);
    s->out.v_d = NOT_SET_SPEED;
    if (sample(c, s, time, why, sizeof why) != MODEL_OK) {
        memset(s, 0, sizeof *s);
        s->out.v_d = NOT_SET_SPEED;
    }
}

/* ------------------------------------------------------ fmu_src/python/reference_fmu.py */

ModelStatus model_start(const ModelConstants *c, ModelState *s, double start_time, const Inputs *u, char *why,
                        size_t n)
{
    (void)u;
    /* a failure of the first sample is a bad parameter set: fmi2Error, not a discarded step */
    return sample(c, s, start_time, why, n) == MODEL_OK ? MODEL_OK : MODEL_ERROR;
}

ModelStatus model_step(const ModelConstants *c, ModelState *s, double t, double h, const Inputs *u, char *why,
                       size_t n)
{
    (void)u;
    return sample(c, s, t + h, why, n);
}

void model_outputs(const ModelConstants *c, const ModelState *s, Outputs *y)
{
    (void)c;
    *y = s->out;
}
