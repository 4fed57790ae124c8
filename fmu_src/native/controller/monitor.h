/* The tracking monitor of every law: a robot lost, never converging, or a command chattering in saturation is said
   once per episode. The C twin of controller/monitor.py (its states and transitions are at the top of that module);
   its state, MonitorState, is in WMRController/model_state.h. Needs model.h first. */
#ifndef MONITOR_H
#define MONITOR_H

#include <stddef.h>

#define BAND 0.01            /* m: the settle band of the results (cosim/records/metrics.py) */
#define HOLD 0.5             /* s within the band before the robot counts as tracking */
#define WINDOW 1.0           /* s: time constant of the window averages */
#define CHATTER_ON 0.5       /* fractions of samples at which the command changes sign */
#define CHATTER_OFF 0.1
#define SATURATED_MOSTLY 0.5 /* fraction of saturated samples: what "in saturation" means for chatter */
#define SATURATED_OFTEN 0.3  /* fraction of saturated samples above which saturation is the likely cause */
#define NOISY_JITTER 0.25    /* RMS change of the command per sample, over tau_max, above which noise is the cause */
/* RMS change of the measured speeds per sample, over the most the torque limit allows, above which noise is the
   likely cause: the robot cannot change its speeds that fast, so the measurement does (noise or quantisation) */
#define NOISY_SPEEDS 5.0

enum { CONVERGING, TRACKING, LOST };

/* START: the state before the first sample (t_band < 0: outside the band) */
#define MONITOR_START {CONVERGING, -1.0, 0.0, 0.0, 0.0, 0, 0.0}

/* the exponentially weighted average after one sample (decay = exp(-h / WINDOW)) */
double window_average(double average, double value, double decay);
/* whether a wheel's command changed sign since the last sample */
int sign_changed(double tau, double tau_last);
/* what most likely keeps the loop off the path, in words a user acts on, into why[n] */
void likely_cause(double h, double step_bound, double saturated_fraction, double jitter_rms, double speed_change_rms,
                  double tau_max, char *why, size_t n);
/* the state after the sample at t, in place (h: the interval since the last sample; tau, tau_last: the commanded
   (right, left) torques now and at the last sample; speed_change: the larger of the measured speeds' changes since
   the last sample, each over the most the torque limit allows in h; due: when the robot should be on the path); 1
   with the warning in why[n] when an episode starts, else 0 */
int monitor_sample(MonitorState *state, double t, double h, double distance, const double tau[2],
                   const double tau_last[2], int saturated, double speed_change, double due, double step_bound,
                   double lost_distance, double converge_time, double tau_max, char *why, size_t n);

#endif
