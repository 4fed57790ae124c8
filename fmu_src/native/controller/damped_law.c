/* The default law, the paper's law with its named parts: the C twin of controller/damped_law.py (damped_law.h),
   part for part and in the same order of operations. No FMI call here. */
#include "model.h"
#include "sampled.h"

const Law DAMPED_LAW = {
    damped_build, damped_start, damped_tracked, paper_check_reference, paper_advance, paper_law,
    damped_advance_parts, damped_limit_estimate, damped_heading, damped_angular_command, damped_limit_acceleration,
    damped_allocate,
};

void damped_build(const Parameters *p, ModelConstants *c, Problem *problem)
{
    const double gains[5] = {p->damped_k1, p->damped_k2, p->damped_k3, p->damped_beta1, p->damped_beta2};
    DampedConstants *damped = &c->damped;
    paper_gains_build(p, gains, c, problem);
    damped->hysteresis = p->heading_hysteresis;
    damped->bumpless_rate = p->heading_bumpless_rate;
    damped->v_max = p->limit_v_max;
    damped->speed_rate = p->limit_speed_rate;
    damped->speed_band = p->limit_speed_band;
    damped->estimate_limit = p->observer_limit;
    /* a reference from the inputs has no future to plan on */
    damped->join_max = c->trajectory.kind != KIND_INPUT ? p->start_join_max : 0.0;
    damped->lead_max = c->trajectory.kind != KIND_INPUT ? p->start_lead_max : 0.0;
}

/* -- start plan: join, lead -- */

void damped_start(const ModelConstants *c, ModelState *s, double t, const Inputs *u, Problem *problem)
{
    const DampedConstants *damped = &c->damped;
    DampedState *state = &s->damped;
    state->t_start = t;
    if (damped->join_max != 0.0) {
        join_plan(&c->trajectory, t, u->x, u->y, u->theta, u->v, u->w, damped->join_max, c->model.m_half_r,
                  c->model.ib_half_r, c->tau_max, damped->v_max, state->join, problem);
        if (problem->status != MODEL_OK)
            return;
    }
    if (damped->lead_max != 0.0 && state->join[JOIN_DURATION] == 0.0)
        state->lead = start_lead(&c->trajectory, t, u->x, u->y, u->theta, damped->lead_max, problem);
}

void damped_tracked(const ModelConstants *c, const ModelState *s, double t, double t_read, int has_held, double held,
                    const Reference *on_path, Reference *ref, Problem *problem)
{
    const DampedState *state = &s->damped;
    double since_start = t - state->t_start;
    if (since_start < state->join[JOIN_DURATION])
        join_sample(state->join, since_start, ref);
    else if (state->lead != 0.0 && since_start < lead_merge_time(state->lead))
        read_ahead(&c->trajectory, t_read, since_start, state->lead, has_held, held, ref, problem);
    else
        *ref = *on_path;
}

/* -- heading continuation and hysteresis, bumpless transfer -- */

void damped_heading(const ModelConstants *c, const ModelState *s, double theta_e, double *theta_c, double *theta)
{
    *theta_c = s->has_prev ? continued_heading(theta_e, s->out.theta_h) : theta_e;
    *theta = hysteresis_jump(*theta_c, c->damped.hysteresis);
}

void damped_angular_command(const ModelConstants *c, ModelState *s, double theta_c, double theta, double wr,
                            double wr_dot, const Motion *motion, double *w_c, double *w_c_dot)
{
    if (theta != theta_c) {
        /* the offset takes up the jump of w_r and w_r', so that the command stays continuous */
        KinematicLaw before = paper_kinematic(c, s, theta_c, motion);
        s->out.off_w += before.wr - wr;
        s->damped.off_w_dot += before.wr_dot - wr_dot;
    }
    *w_c = wr + s->out.off_w;
    *w_c_dot = wr_dot + s->damped.off_w_dot;
}

void damped_advance_parts(const ModelConstants *c, ModelState *s, double dt)
{
    offset_step(&s->out.off_w, &s->damped.off_w_dot, c->damped.bumpless_rate, dt);
}

/* -- speed limiter, linear-first allocation -- */

double damped_limit_acceleration(const ModelConstants *c, double a_v, double v)
{
    return speed_limited(a_v, v, c->damped.v_max, c->damped.speed_rate);
}

void damped_allocate(const ModelConstants *c, const ModelState *s, double v, double vd, double *tau_r,
                     double *tau_l)
{
    if (!s->out.saturated)
        return;
    linear_first_blend(tau_r, tau_l, linear_first_weight(v, vd, c->damped.v_max, c->damped.speed_band), c->tau_max);
}

/* -- estimate bound -- */

void damped_limit_estimate(const ModelConstants *c, ModelState *s)
{
    /* a wound-up estimate would hold the command in saturation */
    s->out.tauhat_r = saturate(s->out.tauhat_r, c->damped.estimate_limit);
    s->out.tauhat_l = saturate(s->out.tauhat_l, c->damped.estimate_limit);
}
