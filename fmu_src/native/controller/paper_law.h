/* The paper's law as printed, with its errata: the C twin of controller/paper_law.py (the equations are at the top
   of that module). Its functions are the slots of PAPER_LAW (sampled.h, struct Law); the damped law fills some
   slots with its parts (damped_law.c). Needs model.h, trajectories.h and kinematic.h first: sampled.h includes
   them. */
#ifndef PAPER_LAW_H
#define PAPER_LAW_H

#include "check.h"

/* the arguments of the kinematic law besides the heading error: (x_e, y_e, v, w, v_d, w_d, v_d', w_d') */
typedef struct {
    double xe, ye, v, w, vd, wd, vd_dot, wd_dot;
} Motion;

/* what PaperLaw.__init__ sets */
typedef struct {
    double k1, k2, k3, beta1, beta2, sigma1, sigma2, sigma3;
    SampleCheck sample_check;
    double c_v, c_w, lambda1, lambda2, k_tanh, gain_v, gain_w, k_eps, k_s;
    int use_observer, use_aux, applied_from_model, anti_windup;
} PaperConstants;

extern const struct Law PAPER_LAW;

/* PaperLaw.__init__ with the gains (k1, k2, k3, beta1, beta2) of the law that runs (parameters.kinematic_gains) */
void paper_gains_build(const Parameters *p, const double gains[5], ModelConstants *c, Problem *problem);
/* the paper's law's: its gains paper.k1-k3 with unit filter rates */
void paper_build(const Parameters *p, ModelConstants *c, Problem *problem);
int paper_check_reference(const ModelConstants *c, ModelState *s, double t, double vd, double wd, double vd_dot,
                          double wd_dot, char *why, size_t n);
void paper_advance(const ModelConstants *c, ModelState *s, double dt, double tau_applied_r, double tau_applied_l);
KinematicLaw paper_kinematic(const ModelConstants *c, const ModelState *s, double theta, const Motion *motion);
void paper_law(const ModelConstants *c, ModelState *s, double xe, double ye, double theta_e, double v, double w,
               double vd, double wd, double vd_dot, double wd_dot);
/* the hooks, the identity in the paper's law */
void paper_advance_parts(const ModelConstants *c, ModelState *s, double dt);
void paper_limit_estimate(const ModelConstants *c, ModelState *s);
void paper_heading(const ModelConstants *c, const ModelState *s, double theta_e, double *theta_c, double *theta);
void paper_angular_command(const ModelConstants *c, ModelState *s, double theta_c, double theta, double wr,
                           double wr_dot, const Motion *motion, double *w_c, double *w_c_dot);
double paper_limit_acceleration(const ModelConstants *c, double a_v, double v);
void paper_allocate(const ModelConstants *c, const ModelState *s, double v, double vd, double *tau_r, double *tau_l);

#endif
