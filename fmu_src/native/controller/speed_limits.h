/* Speed limiter and linear-first torque allocation near v_max (parts of the damped law): the C twin of
   controller/speed_limits.py (the equations are at the top of that module). */
#ifndef SPEED_LIMITS_H
#define SPEED_LIMITS_H

/* a_v cut so that v' <= rate (v_max - v) and v' >= -rate (v_max + v) */
double speed_limited(double a_v, double v, double v_max, double rate);
/* (tau_r, tau_l) within +-tau_max keeping the common mode before the differential */
void linear_first(double tau_r, double tau_l, double tau_max, double *first_r, double *first_l);
/* q in [0, 1]: how much of the linear-first command replaces the command */
double linear_first_weight(double v, double vd, double v_max, double band);
/* the command (tau_r, tau_l) moved by weight towards its linear_first allocation, in place */
void linear_first_blend(double *tau_r, double *tau_l, double weight, double tau_max);

#endif
