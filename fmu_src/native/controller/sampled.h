/* The sampled controller every law shares, and the laws as tables of functions: the C twin of
   controller/sampled.py (its docstring says what a law implements). A law's table, struct Law, holds its
   constructor, SampledController's hooks (speeds, start, tracked, due, check_reference) and methods (advance,
   law), and PaperLaw's hooks, in the order of the Python classes: PAPER_LAW (paper_law.c), DAMPED_LAW (damped_law.c: the
   paper's with its parts in the hooks they use) and BASELINE_LAW (baseline_law.c, without the paper's hooks).
   Needs model.h first. */
#ifndef SAMPLED_H
#define SAMPLED_H

#include <stddef.h>

#include "trajectories.h"
#include "kinematic.h"
#include "nominal_model.h"
#include "dynamic.h"
#include "heading.h"
#include "speed_limits.h"
#include "speed_estimate.h"
#include "monitor.h"
#include "parameters.h"
#include "lead.h"
#include "join.h"
#include "check.h"
#include "step_bound.h"
#include "paper_law.h"
#include "damped_law.h"
#include "baseline_law.h"

typedef struct Law {
    /* the class's __init__ (MODEL_ERROR in problem on a refusal) */
    void (*build)(const Parameters *p, ModelConstants *c, Problem *problem);
    /* SampledController's hooks and methods; speeds: the measured (v, w) in, the ones the law uses out */
    void (*speeds)(const ModelConstants *c, ModelState *s, double dt, double x, double y, double theta, double *v,
                   double *w);
    void (*start)(const ModelConstants *c, ModelState *s, double t, double x, double y, double theta, double v,
                  double w, Problem *problem);
    void (*tracked)(const ModelConstants *c, const ModelState *s, double t, double t_read, int has_held, double held,
                    const Reference *on_path, Reference *ref, Problem *problem);
    double (*due)(const ModelConstants *c, const ModelState *s);
    int (*check_reference)(const ModelConstants *c, ModelState *s, double t, double vd, double wd, double vd_dot,
                           double wd_dot, char *why, size_t n);
    void (*advance)(const ModelConstants *c, ModelState *s, double dt, double tau_applied_r, double tau_applied_l);
    void (*law)(const ModelConstants *c, ModelState *s, double xe, double ye, double theta_e, double v, double w,
                double vd, double wd, double vd_dot, double wd_dot);
    /* PaperLaw's hooks (NULL in a law that is not the paper's) */
    void (*advance_parts)(const ModelConstants *c, ModelState *s, double dt);
    void (*limit_estimate)(const ModelConstants *c, ModelState *s);
    void (*heading)(const ModelConstants *c, const ModelState *s, double theta_e, double *theta_c, double *theta);
    void (*angular_command)(const ModelConstants *c, ModelState *s, double theta_c, double theta, double wr,
                            double wr_dot, const Motion *motion, double *w_c, double *w_c_dot);
    double (*limit_acceleration)(const ModelConstants *c, double a_v, double v);
    void (*allocate)(const ModelConstants *c, const ModelState *s, double v, double vd, double *tau_r,
                     double *tau_l);
} Law;

/* the attributes the classes' __init__ set */
struct ModelConstants {
    const Law *law;
    /* SampledController */
    Trajectory trajectory; /* kind KIND_INPUT: the reference comes from the inputs */
    NominalModel model;
    double tau_max, step_bound;
    char step_bound_label[LABEL_SIZE];
    DivergenceScale divergence;
    double lost_distance, converge_time; /* the tracking monitor's */
    /* the most the torque limit can change the speeds (v, w) in a second, which measured speeds that change faster
       from sample to sample exceed by their noise */
    double speed_change_limits[2];
    PaperConstants paper;       /* PaperLaw, DampedLaw */
    DampedConstants damped;     /* DampedLaw */
    BaselineConstants baseline; /* BaselineLaw */
};

/* SampledController.__init__ */
void sampled_build(const Parameters *p, ModelConstants *c, Problem *problem);
/* SampledController.sample at t (the inputs are finite: the glue refuses others) */
ModelStatus sampled_sample(const ModelConstants *c, ModelState *s, double t, const Inputs *u, char *why, size_t n);
/* the hooks, which do nothing here */
void sampled_speeds(const ModelConstants *c, ModelState *s, double dt, double x, double y, double theta, double *v,
                    double *w);
void sampled_start(const ModelConstants *c, ModelState *s, double t, double x, double y, double theta, double v,
                   double w, Problem *problem);
void sampled_tracked(const ModelConstants *c, const ModelState *s, double t, double t_read, int has_held,
                     double held, const Reference *on_path, Reference *ref, Problem *problem);
double sampled_due(const ModelConstants *c, const ModelState *s);
int sampled_check_reference(const ModelConstants *c, ModelState *s, double t, double vd, double wd, double vd_dot,
                            double wd_dot, char *why, size_t n);

#endif
