/* The per-sample check of (25): the C twin of controller/check.py's condition_values and SampleCheck (check.h),
   the texts of its REFERENCE_CONDITIONS word for word. No FMI call here. */
#include <math.h>
#include <stdio.h>

#include "check.h"
#include "kinematic.h"

/* REFERENCE_CONDITIONS: (25.1)-(25.5), their kind (1: value <= bound, 0: value >= bound) and what the
   law does when a reference sample breaks them */
static const char *const CONDITION_LABELS[N_REFERENCE_CONDITIONS] = {"(25.1)", "(25.2)", "(25.3)", "(25.4)",
                                                                      "(25.5)"};
static const char *const CONDITION_EXPRESSIONS[N_REFERENCE_CONDITIONS] = {
    "v_d_max + sigma1 <= v_max", "v_d_min - sigma1 >= v_min", "w_d_max + sigma2 + sigma3 v_d_max <= w_max",
    "a_vd_max + 2 beta1 sigma1 <= a_v",
    "a_wd_max + 7 v_d_max + 3 sigma1 + (2 beta2 + 3) sigma2 + 3 sigma3 v_d_max + w_d_max <= a_w"};
static const int CONDITION_AT_MOST[N_REFERENCE_CONDITIONS] = {1, 0, 1, 1, 1};
static const char *const CONDITION_CONSEQUENCES[N_REFERENCE_CONDITIONS] = {
    "the virtual speed v_r = v_d + phi1 may pass v_max",
    "v_r may fall below v_min, and the lateral correction, proportional to v_d, weakens (none at v_d = 0)",
    "w_r may pass w_max",
    "v_r' may pass a_v, so the torque command saturates sooner (anti-windup and the auxiliary system act)",
    "w_r' may pass a_w, so the torque command saturates sooner (anti-windup and the auxiliary system act)"};

void condition_values(double v_d_max, double v_d_min, double w_d_max, double a_vd_max, double a_wd_max, double s1,
                      double s2, double s3, double beta1, double beta2, double values[N_REFERENCE_CONDITIONS])
{
    values[0] = v_d_max + s1;
    values[1] = v_d_min - s1;
    values[2] = w_d_max + s2 + s3 * v_d_max;
    values[3] = a_vd_max + 2.0 * beta1 * s1;
    values[4] = a_wd_max + 7.0 * v_d_max + 3.0 * s1 + (2.0 * beta2 + 3.0) * s2 + 3.0 * s3 * v_d_max + w_d_max;
}

SampleCheck sample_check(double v_max, double v_min, double w_max, double a_v, double a_w, double k1, double k2,
                         double k3, double beta1, double beta2)
{
    SampleCheck check;
    check.beta1 = beta1;
    check.beta2 = beta2;
    filter_sigmas(k1, k2, k3, beta1, beta2, &check.sigma1, &check.sigma2, &check.sigma3);
    check.bounds[0] = v_max;
    check.bounds[1] = v_min;
    check.bounds[2] = w_max;
    check.bounds[3] = a_v;
    check.bounds[4] = a_w;
    return check;
}

int check_sample(const SampleCheck *check, double t, double vd, double wd, double vd_dot, double wd_dot,
                 int *excursions, char *why, size_t n)
{
    double values[N_REFERENCE_CONDITIONS], w = fabs(wd), a_v = fabs(vd_dot), a_w = fabs(wd_dot);
    int broken = 0, begun = 0, i;
    size_t used;
    condition_values(vd, vd, w, a_v, a_w, check->sigma1, check->sigma2, check->sigma3, check->beta1, check->beta2,
                     values);
    used = (size_t)snprintf(why, n, "the reference input at t = %.6g s leaves the bounds the gains are certified for: ",
                            t);
    for (i = 0; i < N_REFERENCE_CONDITIONS; i++) {
        double excess = CONDITION_AT_MOST[i] ? values[i] - check->bounds[i] : check->bounds[i] - values[i];
        if (!(excess > 0.0))
            continue;
        broken |= 1 << i;
        if (*excursions & (1 << i))
            continue;
        if (used < n)
            used += (size_t)snprintf(why + used, n - used, "%s%s %s broken by %.3g (%.6g %s %.6g fails): %s",
                                     begun ? "; " : "", CONDITION_LABELS[i], CONDITION_EXPRESSIONS[i], excess,
                                     values[i], CONDITION_AT_MOST[i] ? "<=" : ">=", check->bounds[i],
                                     CONDITION_CONSEQUENCES[i]);
        begun = 1;
    }
    *excursions = broken;
    if (begun && used < n)
        snprintf(why + used, n - used, ". The law tracks the reference as given; reported once until the reference "
                 "is back within the bound");
    return begun;
}
