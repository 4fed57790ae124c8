/* Heading continuation, hysteresis and bumpless transfer: the C twin of controller/heading.py (heading.h),
   function for function and in the same order of operations. No FMI call here. */
#include <math.h>

#include "heading.h"
#include "kinematic.h"

double continued_heading(double theta_e, double theta_h_prev)
{
    return theta_h_prev + wrap_angle(theta_e - theta_h_prev);
}

double hysteresis_jump(double theta_c, double delta)
{
    if (theta_c > PI + delta)
        return theta_c - TWO_PI;
    if (theta_c < -PI - delta)
        return theta_c + TWO_PI;
    return theta_c;
}

void offset_step(double *offset, double *offset_dot, double rate, double dt)
{
    double decay = exp(-rate * dt);
    double slope = *offset_dot + rate * *offset;
    double next = (*offset + slope * dt) * decay;
    *offset_dot = (*offset_dot - rate * slope * dt) * decay;
    *offset = next;
}
