/* The baseline law: the C twin of controller/baseline_law.py (baseline_law.h), in the same order of operations.
   It has none of the paper's law's hooks. No FMI call here. */
#include <math.h>

#include "model.h"
#include "sampled.h"

const Law BASELINE_LAW = {
    baseline_build, sampled_start, sampled_tracked, sampled_check_reference, baseline_advance, baseline_law,
    NULL, NULL, NULL, NULL, NULL, NULL,
};

void baseline_build(const Parameters *p, ModelConstants *c, Problem *problem)
{
    BaselineConstants *baseline = &c->baseline;
    sampled_build(p, c, problem);
    baseline->k_x = p->baseline_k_x;
    baseline->k_y = p->baseline_k_y;
    baseline->k_theta = p->baseline_k_theta;
    baseline->k_p = p->baseline_k_p;
}

void baseline_advance(const ModelConstants *c, ModelState *s, double dt, double tau_applied_r, double tau_applied_l)
{
    /* the baseline law is static */
    (void)c;
    (void)s;
    (void)dt;
    (void)tau_applied_r;
    (void)tau_applied_l;
}

void baseline_law(const ModelConstants *c, ModelState *s, double xe, double ye, double theta_e, double v, double w,
                  double vd, double wd, double vd_dot, double wd_dot)
{
    const BaselineConstants *baseline = &c->baseline;
    double dxe, dye, dtheta_e, cos_e, sin_e, lateral, vr, wr, vr_dot, wr_dot, ev, ew, tau_r, tau_l, f_r, f_l;
    error_rates(xe, ye, theta_e, v, w, vd, wd, &dxe, &dye, &dtheta_e);
    cos_e = cos(theta_e);
    sin_e = sin(theta_e);
    lateral = baseline->k_y * ye + baseline->k_theta * sin_e;
    vr = vd * cos_e + baseline->k_x * xe;
    wr = wd + vd * lateral;
    vr_dot = vd_dot * cos_e - vd * sin_e * dtheta_e + baseline->k_x * dxe;
    wr_dot = wd_dot + vd_dot * lateral + vd * (baseline->k_y * dye + baseline->k_theta * cos_e * dtheta_e);
    ev = v - vr;
    ew = w - wr;
    nominal_torque(&c->model, vr_dot - baseline->k_p * ev, wr_dot - baseline->k_p * ew, &tau_r, &tau_l);
    nominal_friction(&c->model, v, w, &f_r, &f_l);
    s->out.tau_r = tau_r + f_r;
    s->out.tau_l = tau_l + f_l;
    s->out.vr = vr;
    s->out.wr = wr;
    s->out.ev = ev;
    s->out.ew = ew;
}
