/* The per-sample check of (25.1)-(25.5) for a reference read from the inputs: the C twin of controller/check.py's
   condition_values and SampleCheck (the offline checks of that module, before a run, are Python's only). */
#ifndef CHECK_H
#define CHECK_H

#include <stddef.h>

#define N_REFERENCE_CONDITIONS 5

/* SampleCheck: the bounds of (25.1)-(25.5) (limit.v_max, v_min, w_max, a_v, a_w), the sigmas and rates of the
   law's gains */
typedef struct {
    double bounds[N_REFERENCE_CONDITIONS];
    double sigma1, sigma2, sigma3, beta1, beta2;
} SampleCheck;

/* the left-hand sides of (25.1)-(25.5) for the trajectory bounds (check.TrajectoryBounds) */
void condition_values(double v_d_max, double v_d_min, double w_d_max, double a_vd_max, double a_wd_max, double s1,
                      double s2, double s3, double beta1, double beta2, double values[N_REFERENCE_CONDITIONS]);
/* SampleCheck(p) for the limits v_max, v_min, w_max, a_v, a_w and the gains k1-k3, beta1, beta2 */
SampleCheck sample_check(double v_max, double v_min, double w_max, double a_v, double a_w, double k1, double k2,
                         double k3, double beta1, double beta2);
/* SampleCheck.__call__: *excursions becomes the bit set of the conditions the sample breaks; the message for those
   that begin here (not in *excursions before) is written to why[n] and 1 returned, else 0 */
int check_sample(const SampleCheck *check, double t, double vd, double wd, double vd_dot, double wd_dot,
                 int *excursions, char *why, size_t n);

#endif
