/* The speed estimate of the damped law, the measured speeds calibrated against the pose and then tracked: the C twin
   of controller/speed_estimate.py (the equations are at the top of that module). */
#ifndef SPEED_ESTIMATE_H
#define SPEED_ESTIMATE_H

#define KAPPA_LIMIT 1.5 /* a speed scale error beyond 50 % is a wrong parameter, not a calibration */

/* (D, U) after one sample, in place: forgetting decay = exp(-h / T_c), increments signed by the direction */
void calibration_step(double *d_sum, double *u_sum, double pose_increment, double speed_increment, double direction,
                      double decay);
/* kappa = (D + D_0) / (U + D_0) within [1/KAPPA_LIMIT, KAPPA_LIMIT]: true speed over measured */
double calibration_factor(double d_sum, double u_sum, double weight);
/* (d_v, d_w): the distance moved along the mid heading and the heading turned since the last sample */
void pose_increments(double x, double y, double theta, double x_prev, double y_prev, double theta_prev, double *d_v,
                     double *d_w);
/* (alpha, beta, gamma) of the tracking observer with its three poles at exp(-omega h) */
void tracker_gains(double omega, double h, double gains[3]);
/* (e, nu, b) of one channel, in place, after the sample that measured ``measured`` (calibrated) over h */
void tracker_step(double *innovation, double *speed, double *bias, double measured, double acceleration, double h,
                  const double gains[3]);

#endif
