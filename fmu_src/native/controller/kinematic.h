/* Kinematic law with velocity constraints, (11)-(19): the C twin of controller/kinematic.py (the equations are
   at the top of that module), function for function and in the same order of operations. */
#ifndef KINEMATIC_H
#define KINEMATIC_H

#define PI 3.141592653589793
#define TWO_PI (2.0 * PI)

/* the angle wrapped to (-pi, pi] */
double wrap_angle(double angle);
/* (sigma1, sigma2, sigma3) of (19) for the paper's unit filter rates */
void sigmas(double k1, double k2, double k3, double *sigma1, double *sigma2, double *sigma3);
/* (sigma1, sigma2, sigma3) of (19) for filters of rates beta1, beta2 */
void filter_sigmas(double k1, double k2, double k3, double beta1, double beta2, double *sigma1, double *sigma2,
                   double *sigma3);
/* (x_e, y_e, theta_e) of (11): the pose error in the robot frame */
void tracking_error(double xd, double yd, double thd, double x, double y, double theta, double *xe, double *ye,
                    double *theta_e);
/* (x_e', y_e', theta_e') of the corrected error dynamics (12) */
void error_rates(double xe, double ye, double theta_e, double v, double w, double vd, double wd, double *dxe,
                 double *dye, double *dtheta_e);

/* the virtual velocities (13), their rates and the filter inputs of (14) */
typedef struct {
    double vr, wr, vr_dot, wr_dot, u1, u2;
} KinematicLaw;

/* kinematic_law_rates at the paper's unit rates */
KinematicLaw kinematic_law(double xe, double ye, double theta_e, double v, double w, double vd, double wd,
                           double vd_dot, double wd_dot, double phi1, double phi2, double sigma1, double sigma2,
                           double sigma3);
/* (13)-(14) with filter rates: phi1' = beta1 (u1 - phi1), phi2' = beta2 (u2 - phi2) */
KinematicLaw kinematic_law_rates(double xe, double ye, double theta_e, double v, double w, double vd, double wd,
                                 double vd_dot, double wd_dot, double phi1, double phi2, double sigma1, double sigma2,
                                 double sigma3, double beta1, double beta2);
/* V of (17) */
double lyapunov(double xe, double ye, double theta_e, double phi1, double phi2, double k1, double k2, double k3);

#endif
