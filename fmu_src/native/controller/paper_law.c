/* The paper's law as printed, with its errata: the C twin of controller/paper_law.py (paper_law.h), function for
   function and in the same order of operations; each hook of PaperLaw is a slot of PAPER_LAW. No FMI call here. */
#include <math.h>
#include <string.h>

#include "model.h"
#include "sampled.h"

const Law PAPER_LAW = {
    paper_build, sampled_start, sampled_tracked, paper_check_reference, paper_advance, paper_law,
    paper_advance_parts, paper_limit_estimate, paper_heading, paper_angular_command, paper_limit_acceleration,
    paper_allocate,
};

void paper_gains_build(const Parameters *p, const double gains[5], ModelConstants *c, Problem *problem)
{
    PaperConstants *paper = &c->paper;
    sampled_build(p, c, problem);
    paper->k1 = gains[0];
    paper->k2 = gains[1];
    paper->k3 = gains[2];
    paper->beta1 = gains[3];
    paper->beta2 = gains[4];
    filter_sigmas(paper->k1, paper->k2, paper->k3, paper->beta1, paper->beta2, &paper->sigma1, &paper->sigma2, &paper->sigma3);
    paper->sample_check = sample_check(p->limit_v_max, p->limit_v_min, p->limit_w_max, p->limit_a_v, p->limit_a_w,
                                     paper->k1, paper->k2, paper->k3, paper->beta1, paper->beta2);
    paper->c_v = p->gain_c_v;
    paper->c_w = p->gain_c_w;
    paper->lambda1 = p->gain_lambda1;
    paper->lambda2 = p->gain_lambda2;
    paper->k_tanh = p->gain_k_tanh;
    paper->gain_v = p->observer_gain_v;
    paper->gain_w = p->observer_gain_w;
    paper->k_eps = p->aux_k_eps;
    paper->k_s = p->aux_k_s;
    paper->use_observer = p->switch_observer;
    paper->use_aux = p->switch_aux;
    paper->applied_from_model = strcmp(p->aux_applied_torque, "model") == 0;
    paper->anti_windup = p->switch_anti_windup;
}

void paper_build(const Parameters *p, ModelConstants *c, Problem *problem)
{
    const double gains[5] = {p->paper_k1, p->paper_k2, p->paper_k3, 1.0, 1.0};
    paper_gains_build(p, gains, c, problem);
}

int paper_check_reference(const ModelConstants *c, ModelState *s, double t, double vd, double wd, double vd_dot,
                          double wd_dot, char *why, size_t n)
{
    return check_sample(&c->paper.sample_check, t, vd, wd, vd_dot, wd_dot, &s->excursions, why, n);
}

void paper_advance(const ModelConstants *c, ModelState *s, double dt, double tau_applied_r, double tau_applied_l)
{
    const PaperConstants *paper = &c->paper;
    PaperState *state = &s->paper;
    double u1 = state->held_u1, u2 = state->held_u2;
    if (dt != state->dt) {
        state->dt = dt;
        state->aux_decay = exp(-paper->k_eps * dt);
        state->decay1 = exp(-paper->beta1 * dt);
        state->decay2 = exp(-paper->beta2 * dt);
    }
    state->phi1 = filter_step(state->phi1, u1, state->decay1);
    state->phi2 = filter_step(state->phi2, u2, state->decay2);
    c->law->advance_parts(c, s, dt);
    if (!(paper->anti_windup && s->out.saturated)) {
        state->int_v += dt * s->out.ev;
        state->int_w += dt * s->out.ew;
        if (paper->use_observer) {
            double rate_r, rate_l;
            observer_rate(s->out.s_v, s->out.s_w, paper->gain_v, paper->gain_w, &c->model, &rate_r, &rate_l);
            s->out.tauhat_r += dt * rate_r;
            s->out.tauhat_l += dt * rate_l;
            c->law->limit_estimate(c, s);
        }
    }
    if (paper->use_aux) {
        if (paper->applied_from_model) { /* what the actuators applied, if they saturate at limit.tau_max */
            tau_applied_r = saturate(s->out.tau_r, c->tau_max);
            tau_applied_l = saturate(s->out.tau_l, c->tau_max);
        }
        auxiliary_step(&s->out.eps_v, &s->out.eps_w, tau_applied_r, tau_applied_l, s->out.tau_r, s->out.tau_l,
                       paper->k_eps, state->aux_decay, &c->model);
    }
}

KinematicLaw paper_kinematic(const ModelConstants *c, const ModelState *s, double theta, const Motion *motion)
{
    const PaperConstants *paper = &c->paper;
    return kinematic_law_rates(motion->xe, motion->ye, theta, motion->v, motion->w, motion->vd, motion->wd,
                               motion->vd_dot, motion->wd_dot, s->paper.phi1, s->paper.phi2, paper->sigma1, paper->sigma2,
                               paper->sigma3, paper->beta1, paper->beta2);
}

void paper_law(const ModelConstants *c, ModelState *s, double xe, double ye, double theta_e, double v, double w,
               double vd, double wd, double vd_dot, double wd_dot)
{
    const PaperConstants *paper = &c->paper;
    PaperState *state = &s->paper;
    const Motion motion = {xe, ye, v, w, vd, wd, vd_dot, wd_dot};
    double theta_c, theta, w_c, w_c_dot, ev, ew, s_v, s_w, aux_v, aux_w, a_v, a_w, tau_r, tau_l;
    KinematicLaw k;
    c->law->heading(c, s, theta_e, &theta_c, &theta);
    k = paper_kinematic(c, s, theta, &motion);
    c->law->angular_command(c, s, theta_c, theta, k.wr, k.wr_dot, &motion, &w_c, &w_c_dot);
    ev = v - k.vr;
    ew = w - w_c;
    if (!s->has_prev) {
        state->e0_v = ev;
        state->e0_w = ew;
    }
    s_v = sliding_variable(ev, state->e0_v, state->int_v, paper->c_v);
    s_w = sliding_variable(ew, state->e0_w, state->int_w, paper->c_w);
    aux_v = paper->use_aux ? paper->k_s * s->out.eps_v : 0.0;
    aux_w = paper->use_aux ? paper->k_s * s->out.eps_w : 0.0;
    commanded_acceleration(ev, ew, s_v, s_w, k.vr_dot, w_c_dot, aux_v, aux_w, paper->c_v, paper->c_w, paper->lambda1,
                           paper->lambda2, paper->k_tanh, &a_v, &a_w);
    a_v = c->law->limit_acceleration(c, a_v, v);
    torque_for_acceleration(a_v, a_w, v, w, s->out.tauhat_r, s->out.tauhat_l, &c->model, &tau_r, &tau_l);
    s->out.saturated = fabs(tau_r) > c->tau_max || fabs(tau_l) > c->tau_max;
    c->law->allocate(c, s, v, vd, &tau_r, &tau_l);
    s->out.tau_r = tau_r;
    s->out.tau_l = tau_l;
    s->out.vr = k.vr;
    s->out.wr = k.wr;
    s->out.ev = ev;
    s->out.ew = ew;
    s->out.s_v = s_v;
    s->out.s_w = s_w;
    s->out.theta_h = theta;
    s->out.lyapunov = lyapunov(xe, ye, theta, state->phi1, state->phi2, paper->k1, paper->k2, paper->k3);
    state->held_u1 = k.u1;
    state->held_u2 = k.u2;
}

/* -- the hooks: the identity in the paper's law -- */

void paper_advance_parts(const ModelConstants *c, ModelState *s, double dt)
{
    (void)c;
    (void)s;
    (void)dt;
}

void paper_limit_estimate(const ModelConstants *c, ModelState *s)
{
    (void)c;
    (void)s;
}

void paper_heading(const ModelConstants *c, const ModelState *s, double theta_e, double *theta_c, double *theta)
{
    (void)c;
    (void)s;
    *theta_c = theta_e;
    *theta = theta_e;
}

void paper_angular_command(const ModelConstants *c, ModelState *s, double theta_c, double theta, double wr,
                           double wr_dot, const Motion *motion, double *w_c, double *w_c_dot)
{
    (void)c;
    (void)s;
    (void)theta_c;
    (void)theta;
    (void)motion;
    *w_c = wr;
    *w_c_dot = wr_dot;
}

double paper_limit_acceleration(const ModelConstants *c, double a_v, double v)
{
    (void)c;
    (void)v;
    return a_v;
}

void paper_allocate(const ModelConstants *c, const ModelState *s, double v, double vd, double *tau_r, double *tau_l)
{
    (void)c;
    (void)s;
    (void)v;
    (void)vd;
    (void)tau_r;
    (void)tau_l;
}
