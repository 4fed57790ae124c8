/* The baseline, Kanayama's kinematic law with a computed-torque velocity loop: the C twin of
   controller/baseline_law.py (the equations are at the top of that module). Needs what paper_law.h needs;
   sampled.h includes it. */
#ifndef BASELINE_LAW_H
#define BASELINE_LAW_H

/* what BaselineLaw.__init__ sets */
typedef struct {
    double k_x, k_y, k_theta, k_p;
} BaselineConstants;

extern const struct Law BASELINE_LAW;

void baseline_build(const Parameters *p, ModelConstants *c, Problem *problem);
void baseline_advance(const ModelConstants *c, ModelState *s, double dt, double tau_applied_r, double tau_applied_l);
void baseline_law(const ModelConstants *c, ModelState *s, double xe, double ye, double theta_e, double v, double w,
                  double vd, double wd, double vd_dot, double wd_dot);

#endif
