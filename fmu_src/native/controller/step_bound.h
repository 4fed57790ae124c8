/* The largest sample period the gains tolerate under the torque limit, and when a loop has diverged: the C twin
   of controller/step_bound.py (the derivation is at the top of that module). Needs model.h first. */
#ifndef STEP_BOUND_H
#define STEP_BOUND_H

#include <stddef.h>

#include "nominal_model.h"

#define LABEL_SIZE 160  /* the condition that sets the bound, as text */
#define ROUNDED_SIZE 32 /* a number rounded for people */

/* whether the sampled reaching/observer loop of a channel is absolutely stable at step h (circle criterion) */
int circle_criterion(double h, double lambda2, double kappa, double gain);
/* largest_passing(lambda h: circle_criterion(h, lambda2, kappa, gain)) */
double largest_circle(double lambda2, double kappa, double gain);
/* largest h of the reaching/observer loop of one channel */
double reaching_bound(double lambda2, double kappa, double gain, int use_observer);
/* largest h at which the back-calculation of (35) stays stable deep in saturation */
double auxiliary_bound(double k_eps, double k_s);
/* (h, label): the smallest of sample_period_terms and the condition that sets it */
double largest_sample_period(const Parameters *p, char label[LABEL_SIZE]);

/* divergence_scale: (v_max, w_max, a_v, a_w, g_v, g_w) */
typedef struct {
    double v_max, w_max, a_v, a_w, g_v, g_w;
} DivergenceScale;

DivergenceScale divergence_scale(const Parameters *p);
/* (V, W, T): beyond |v| > V, |w| > W or |tau| > T the loop has diverged */
void divergence_limits(const DivergenceScale *d, const NominalModel *model, double tau_max, double v0, double w0,
                       double *v_lim, double *w_lim, double *tau);
/* x > 0 with four significant digits, rounded down where rounding to the nearest would pass it */
void rounded_down(double x, char text[ROUNDED_SIZE]);
/* what the controller tells the host, once, about a step beyond the bound */
void step_warning(double h, double bound, const char *label, char *why, size_t n);
/* why a sample is refused as diverged (has_h: Python's h is not None) */
void divergence_reason(double t, const char *what, double value, double limit, int has_h, double h, double bound,
                       char *why, size_t n);

#endif
