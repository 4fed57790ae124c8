/* Speed limiter and linear-first allocation: the C twin of controller/speed_limits.py (speed_limits.h), function
   for function and in the same order of operations; Python's min and max are pyfloat.c's. No FMI call here. */
#include <math.h>

#include "model.h"
#include "pyfloat.h"
#include "speed_limits.h"
#include "trajectories.h"

double speed_limited(double a_v, double v, double v_max, double rate)
{
    return py_max(-rate * (v_max + v), py_min(rate * (v_max - v), a_v));
}

void linear_first(double tau_r, double tau_l, double tau_max, double *first_r, double *first_l)
{
    double common = 0.5 * (tau_r + tau_l), differential = 0.5 * (tau_r - tau_l), room;
    common = py_max(-tau_max, py_min(tau_max, common));
    room = tau_max - fabs(common);
    differential = py_max(-room, py_min(room, differential));
    *first_r = common + differential;
    *first_l = common - differential;
}

double linear_first_weight(double v, double vd, double v_max, double band)
{
    /* Python's max(0.0, a, b) takes a, then b, where each is larger than what it holds */
    return py_min(1.0, py_max(py_max(0.0, (fabs(v) - v_max + band) / band), 1.0 - fabs(vd) / STOPPED_SPEED));
}

void linear_first_blend(double *tau_r, double *tau_l, double weight, double tau_max)
{
    double first_r, first_l;
    linear_first(*tau_r, *tau_l, tau_max, &first_r, &first_l);
    *tau_r = *tau_r + weight * (first_r - *tau_r);
    *tau_l = *tau_l + weight * (first_l - *tau_l);
}
