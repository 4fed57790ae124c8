/* Dynamic law, the pieces both ISMC laws share: the C twin of controller/dynamic.py (dynamic.h), function for
   function and in the same order of operations. No FMI call here. */
#include <math.h>

#include "dynamic.h"

double sliding_variable(double e, double e0, double integral, double c)
{
    return e - e0 + c * integral;
}

double reaching_acceleration(double e, double s, double c, double lambda1, double lambda2, double k_tanh)
{
    return -c * e - lambda1 * tanh(k_tanh * s) - lambda2 * s;
}

void commanded_torque(double e_v, double e_w, double s_v, double s_w, double vr_dot, double wr_dot, double aux_v,
                      double aux_w, double v, double w, double tauhat_r, double tauhat_l, double c_v, double c_w,
                      double lambda1, double lambda2, double k_tanh, const NominalModel *model, double *tau_r,
                      double *tau_l)
{
    double a_v, a_w;
    commanded_acceleration(e_v, e_w, s_v, s_w, vr_dot, wr_dot, aux_v, aux_w, c_v, c_w, lambda1, lambda2, k_tanh,
                           &a_v, &a_w);
    torque_for_acceleration(a_v, a_w, v, w, tauhat_r, tauhat_l, model, tau_r, tau_l);
}

void commanded_acceleration(double e_v, double e_w, double s_v, double s_w, double vr_dot, double wr_dot,
                            double aux_v, double aux_w, double c_v, double c_w, double lambda1, double lambda2,
                            double k_tanh, double *a_v, double *a_w)
{
    *a_v = vr_dot + reaching_acceleration(e_v, s_v, c_v, lambda1, lambda2, k_tanh) + aux_v;
    *a_w = wr_dot + reaching_acceleration(e_w, s_w, c_w, lambda1, lambda2, k_tanh) + aux_w;
}

void torque_for_acceleration(double a_v, double a_w, double v, double w, double tauhat_r, double tauhat_l,
                             const NominalModel *model, double *tau_r, double *tau_l)
{
    double torque_r, torque_l, f_r, f_l;
    nominal_torque(model, a_v, a_w, &torque_r, &torque_l);
    nominal_friction(model, v, w, &f_r, &f_l);
    *tau_r = torque_r + f_r + tauhat_r;
    *tau_l = torque_l + f_l + tauhat_l;
}

void observer_rate(double s_v, double s_w, double gain_v, double gain_w, const NominalModel *model, double *rate_r,
                   double *rate_l)
{
    nominal_torque(model, gain_v * s_v, gain_w * s_w, rate_r, rate_l);
    *rate_r = -*rate_r;
    *rate_l = -*rate_l;
}

double saturate(double tau, double tau_max)
{
    return tau > tau_max ? tau_max : (tau < -tau_max ? -tau_max : tau);
}

double filter_step(double state, double target, double decay)
{
    return decay * state + (1.0 - decay) * target;
}

static double flush(double x)
{
    /* unsaturated, eps decays towards 0 for ever; stop it before it turns subnormal */
    return fabs(x) > 1e-300 ? x : 0.0;
}

void auxiliary_step(double *eps_v, double *eps_w, double tau_applied_r, double tau_applied_l, double tau_cmd_r,
                    double tau_cmd_l, double k_eps, double decay, const NominalModel *model)
{
    double deficit_v, deficit_w;
    nominal_acceleration(model, tau_applied_r - tau_cmd_r, tau_applied_l - tau_cmd_l, &deficit_v, &deficit_w);
    *eps_v = flush(filter_step(*eps_v, deficit_v / k_eps, decay));
    *eps_w = flush(filter_step(*eps_w, deficit_w / k_eps, decay));
}
