/* Kinematic law with velocity constraints, (11)-(19): the C twin of controller/kinematic.py (kinematic.h).
   Python's ``%`` is pyfloat.c's py_mod. No FMI call here. */
#include <math.h>

#include "kinematic.h"
#include "pyfloat.h"

double wrap_angle(double angle)
{
    angle = py_mod(angle, TWO_PI);
    return angle > PI ? angle - TWO_PI : angle;
}

void sigmas(double k1, double k2, double k3, double *sigma1, double *sigma2, double *sigma3)
{
    filter_sigmas(k1, k2, k3, 1.0, 1.0, sigma1, sigma2, sigma3);
}

void filter_sigmas(double k1, double k2, double k3, double beta1, double beta2, double *sigma1, double *sigma2,
                   double *sigma3)
{
    *sigma1 = 1.0 / (2.0 * k2 * beta1);
    *sigma2 = k1 / (4.0 * k3 * beta2);
    *sigma3 = 4.0 / k1;
}

void tracking_error(double xd, double yd, double thd, double x, double y, double theta, double *xe, double *ye,
                    double *theta_e)
{
    double cos_theta = cos(theta), sin_theta = sin(theta);
    double dx = xd - x, dy = yd - y;
    *xe = cos_theta * dx + sin_theta * dy;
    *ye = -sin_theta * dx + cos_theta * dy;
    *theta_e = wrap_angle(thd - theta);
}

void error_rates(double xe, double ye, double theta_e, double v, double w, double vd, double wd, double *dxe,
                 double *dye, double *dtheta_e)
{
    *dxe = w * ye - v + vd * cos(theta_e);
    *dye = -w * xe + vd * sin(theta_e);
    *dtheta_e = wd - w;
}

KinematicLaw kinematic_law(double xe, double ye, double theta_e, double v, double w, double vd, double wd,
                           double vd_dot, double wd_dot, double phi1, double phi2, double sigma1, double sigma2,
                           double sigma3)
{
    return kinematic_law_rates(xe, ye, theta_e, v, w, vd, wd, vd_dot, wd_dot, phi1, phi2, sigma1, sigma2, sigma3,
                               1.0, 1.0);
}

KinematicLaw kinematic_law_rates(double xe, double ye, double theta_e, double v, double w, double vd, double wd,
                                 double vd_dot, double wd_dot, double phi1, double phi2, double sigma1, double sigma2,
                                 double sigma3, double beta1, double beta2)
{
    KinematicLaw r;
    double sh = sin(0.5 * theta_e), ch = cos(0.5 * theta_e);
    double gamma2 = 1.0 + xe * xe + ye * ye;
    double gamma = sqrt(gamma2);
    double g = (ye * ch - xe * sh) / gamma;
    double dxe, dye, dtheta_e, g_dot;
    r.u1 = sigma1 * xe / gamma;
    r.u2 = sigma2 * sh;
    error_rates(xe, ye, theta_e, v, w, vd, wd, &dxe, &dye, &dtheta_e);
    g_dot = ((dye * ch - 0.5 * dtheta_e * ye * sh - dxe * sh - 0.5 * dtheta_e * xe * ch) / gamma
             - g * (xe * dxe + ye * dye) / gamma2);
    r.vr = vd + phi1;
    r.wr = wd + phi2 + sigma3 * vd * g;
    r.vr_dot = vd_dot + beta1 * (r.u1 - phi1);
    r.wr_dot = wd_dot + beta2 * (r.u2 - phi2) + sigma3 * (vd_dot * g + vd * g_dot);
    return r;
}

double lyapunov(double xe, double ye, double theta_e, double phi1, double phi2, double k1, double k2, double k3)
{
    return sqrt(1.0 + xe * xe + ye * ye) - 1.0 + k1 * (1.0 - cos(0.5 * theta_e)) + k2 * phi1 * phi1
           + k3 * phi2 * phi2;
}
