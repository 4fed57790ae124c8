/* The speed estimate of the damped law: the C twin of controller/speed_estimate.py (speed_estimate.h), function for
   function and in the same order of operations; Python's min and max are pyfloat.c's. No FMI call here. */
#include <math.h>

#include "kinematic.h"
#include "pyfloat.h"
#include "speed_estimate.h"

void calibration_step(double *d_sum, double *u_sum, double pose_increment, double speed_increment, double direction,
                      double decay)
{
    *d_sum = decay * *d_sum + direction * pose_increment;
    *u_sum = decay * *u_sum + direction * speed_increment;
}

double calibration_factor(double d_sum, double u_sum, double weight)
{
    double denominator = u_sum + weight;
    if (!(denominator > 0.0)) /* the measured speeds moved against the pose: no information on the scale */
        return 1.0;
    return py_min(KAPPA_LIMIT, py_max(1.0 / KAPPA_LIMIT, (d_sum + weight) / denominator));
}

void pose_increments(double x, double y, double theta, double x_prev, double y_prev, double theta_prev, double *d_v,
                     double *d_w)
{
    double d_theta = wrap_angle(theta - theta_prev);
    double mid = theta_prev + 0.5 * d_theta;
    *d_v = cos(mid) * (x - x_prev) + sin(mid) * (y - y_prev);
    *d_w = d_theta;
}

void tracker_gains(double omega, double h, double gains[3])
{
    double z = exp(-omega * h);
    gains[0] = 1.0 - z * z * z;
    gains[1] = 1.5 * (1.0 - z) * (1.0 - z) * (1.0 + z);
    gains[2] = (1.0 - z) * (1.0 - z) * (1.0 - z);
}

void tracker_step(double *innovation, double *speed, double *bias, double measured, double acceleration, double h,
                  const double gains[3])
{
    double alpha = gains[0], beta = gains[1], gamma = gains[2];
    double driven = acceleration + *bias;
    double r = *innovation + h * measured - h * *speed - 0.5 * h * h * driven;
    *innovation = (1.0 - alpha) * r;
    *speed = *speed + h * driven + beta / h * r;
    *bias = *bias + gamma / (h * h) * r;
}
