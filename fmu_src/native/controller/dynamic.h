/* Dynamic law: integral sliding mode (26)-(28), disturbance observer (33), auxiliary anti-saturation system
   (35)-(36) and the saturation model (34): the C twin of controller/dynamic.py (the equations are at the top of
   that module), the pieces the paper's law and the damped law share. */
#ifndef DYNAMIC_H
#define DYNAMIC_H

#include "nominal_model.h"

/* s of (26) for one channel, offset so that s(0) = 0 */
double sliding_variable(double e, double e0, double integral, double c);
/* -c e - lambda1 tanh(k s) - lambda2 s */
double reaching_acceleration(double e, double s, double c, double lambda1, double lambda2, double k_tanh);
/* tau_c of (36): commanded_acceleration, then torque_for_acceleration */
void commanded_torque(double e_v, double e_w, double s_v, double s_w, double vr_dot, double wr_dot, double aux_v,
                      double aux_w, double v, double w, double tauhat_r, double tauhat_l, double c_v, double c_w,
                      double lambda1, double lambda2, double k_tanh, const NominalModel *model, double *tau_r,
                      double *tau_l);
/* (a_v, a_w) of (28)/(36) */
void commanded_acceleration(double e_v, double e_w, double s_v, double s_w, double vr_dot, double wr_dot,
                            double aux_v, double aux_w, double c_v, double c_w, double lambda1, double lambda2,
                            double k_tanh, double *a_v, double *a_w);
/* Mbar a + Vbar nu + tau_hat as (right, left) */
void torque_for_acceleration(double a_v, double a_w, double v, double w, double tauhat_r, double tauhat_l,
                             const NominalModel *model, double *tau_r, double *tau_l);
/* tau_hat' = -Mbar L s of the observer (33) */
void observer_rate(double s_v, double s_w, double gain_v, double gain_w, const NominalModel *model, double *rate_r,
                   double *rate_l);
/* tau clipped to +-tau_max: the model of the wheel-torque saturation, and the damped law's bound of the estimate */
double saturate(double tau, double tau_max);
/* exact zero-order-hold step of x' = -(x - target)/T, decay = exp(-dt/T) */
double filter_step(double state, double target, double decay);
/* eps after a step of (35) with the torque deficit held over it; decay = exp(-k_eps dt) */
void auxiliary_step(double *eps_v, double *eps_w, double tau_applied_r, double tau_applied_l, double tau_cmd_r,
                    double tau_cmd_l, double k_eps, double decay, const NominalModel *model);

#endif
