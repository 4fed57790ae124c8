/* The sampled controller every law shares: the C twin of controller/sampled.py (sampled.h), in the same order of
   operations; the law's own steps are the slots of its table. No FMI call here. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "model.h"
#include "pyfloat.h"
#include "sampled.h"

void sampled_build(const Parameters *p, ModelConstants *c, Problem *problem)
{
    double unused; /* the other channel's acceleration of each torque pair */
    if (strcmp(p->trajectory_kind, "input") == 0)
        c->trajectory.kind = KIND_INPUT;
    else
        from_parameters(&c->trajectory, p, problem);
    c->model = nominal_model(p->model_mass, p->model_inertia, p->model_wheel_radius, p->model_half_track,
                             p->model_wheel_friction);
    c->tau_max = p->limit_tau_max;
    c->step_bound = largest_sample_period(p, c->step_bound_label);
    c->divergence = divergence_scale(p);
    c->lost_distance = p->monitor_lost_distance;
    c->converge_time = p->monitor_converge_time;
    nominal_acceleration(&c->model, c->tau_max, c->tau_max, &c->speed_change_limits[0], &unused);
    nominal_acceleration(&c->model, c->tau_max, -c->tau_max, &unused, &c->speed_change_limits[1]);
}

void sampled_speeds(const ModelConstants *c, ModelState *s, double dt, double x, double y, double theta, double *v,
                    double *w)
{
    (void)c;
    (void)s;
    (void)dt;
    (void)x;
    (void)y;
    (void)theta;
    (void)v;
    (void)w;
}

void sampled_start(const ModelConstants *c, ModelState *s, double t, double x, double y, double theta, double v,
                   double w, Problem *problem)
{
    (void)c;
    (void)s;
    (void)t;
    (void)x;
    (void)y;
    (void)theta;
    (void)v;
    (void)w;
    (void)problem;
}

void sampled_tracked(const ModelConstants *c, const ModelState *s, double t, double t_read, int has_held,
                     double held, const Reference *on_path, Reference *ref, Problem *problem)
{
    (void)c;
    (void)s;
    (void)t;
    (void)t_read;
    (void)has_held;
    (void)held;
    (void)problem;
    *ref = *on_path;
}

double sampled_due(const ModelConstants *c, const ModelState *s)
{
    (void)c;
    return s->t_start;
}

int sampled_check_reference(const ModelConstants *c, ModelState *s, double t, double vd, double wd, double vd_dot,
                            double wd_dot, char *why, size_t n)
{
    (void)c;
    (void)s;
    (void)t;
    (void)vd;
    (void)wd;
    (void)vd_dot;
    (void)wd_dot;
    (void)why;
    (void)n;
    return 0;
}

/* SampledController._reference_input: the reference inputs, v_d >= 0 (finite: the glue refuses others), checked
   by the law's check_reference; 0 with MODEL_ERROR in problem for a refusal, MODEL_WARNING for an excursion */
static int reference_input(const ModelConstants *c, ModelState *s, double t, const Inputs *u, Reference *ref,
                           Problem *problem)
{
    if (u->v_d < 0.0) {
        REFUSE(problem, MODEL_ERROR, "controller input desired.v = %.17g m/s at t = %.17g%s: the reference speed "
               "must be >= 0 (the law tracks forward motion; reverse the path's heading instead)", u->v_d, t,
               u->v_d == NOT_SET_SPEED ? " (its start value: are the desired.* inputs connected, and set before "
                                         "fmi2ExitInitializationMode?)" : "");
        return 0;
    }
    if (c->law->check_reference(c, s, t, u->v_d, u->w_d, u->v_d_dot, u->w_d_dot, problem->why, problem->n))
        problem->status = MODEL_WARNING;
    ref->xd = u->x_d;
    ref->yd = u->y_d;
    ref->thd = u->theta_d;
    ref->vd = u->v_d;
    ref->wd = u->w_d;
    ref->vd_dot = u->v_d_dot;
    ref->wd_dot = u->w_d_dot;
    return 1;
}

/* SampledController._check_divergence: MODEL_DISCARD with the reason where the speeds the law uses or the command
   leave the limits of divergence_limits */
static ModelStatus check_divergence(const ModelState *s, double t, double v, double w, double dt, char *why, size_t n)
{
    double tau = py_max(fabs(s->out.tau_r), fabs(s->out.tau_l));
    if (fabs(v) <= s->v_div && fabs(w) <= s->w_div && tau <= s->tau_div) /* NaN fails too */
        return MODEL_OK;
    if (!(fabs(v) <= s->v_div))
        divergence_reason(t, "|velocity.v| (m/s)", fabs(v), s->v_div, s->has_prev, dt, s->out.step_max, why, n);
    else if (!(fabs(w) <= s->w_div))
        divergence_reason(t, "|velocity.w| (rad/s)", fabs(w), s->w_div, s->has_prev, dt, s->out.step_max, why, n);
    else
        divergence_reason(t, "commanded |tau| (N.m)", tau, s->tau_div, s->has_prev, dt, s->out.step_max, why, n);
    return MODEL_DISCARD;
}

/* why[n], which holds the reference check's message, as snprintf(why, n, "%s; %s", step_message, that message) */
static void before_reference_message(const char *step_message, char *why, size_t n)
{
    size_t step_length = strlen(step_message), reference_length = strlen(why);
    size_t shift = step_length + 2 < n ? step_length + 2 : n - 1; /* where the reference's message goes */
    size_t kept = shift + reference_length < n ? reference_length : n - 1 - shift;
    memmove(why + shift, why, kept);
    why[shift + kept] = '\0';
    memcpy(why, step_message, shift < step_length ? shift : step_length);
    if (shift > step_length)
        why[step_length] = ';';
    if (shift > step_length + 1)
        why[step_length + 1] = ' ';
}

ModelStatus sampled_sample(const ModelConstants *c, ModelState *s, double t, const Inputs *u, char *why, size_t n)
{
    Problem problem = {MODEL_OK, NULL, 0};
    Reference ref, path;
    double xe, ye, theta_e, dt = 0.0, v = u->v, w = u->w, tau[2], tau_last[2], previous[2], speed_change;
    char step_message[512]; /* the step-bound warning, reported with the reference's if both */
    char monitor_message[1024]; /* the tracking monitor's warning, reported after them */
    step_message[0] = '\0';
    monitor_message[0] = '\0';
    problem.why = why;
    problem.n = n;
    if (s->has_prev) {
        dt = t - s->t_prev;
        if (!(dt > 0.0)) {
            snprintf(why, n, "controller samples must advance in time: t = %.17g after %.17g", t, s->t_prev);
            return MODEL_DISCARD;
        }
        if (dt > s->out.step_max && !s->step_warned) {
            s->step_warned = 1;
            step_warning(dt, s->out.step_max, c->step_bound_label, step_message, sizeof step_message);
        }
    }
    previous[0] = s->measured_last[0];
    previous[1] = s->measured_last[1];
    s->measured_last[0] = u->v;
    s->measured_last[1] = u->w;
    c->law->speeds(c, s, dt, u->x, u->y, u->theta, &v, &w);
    s->out.v_used = v;
    s->out.w_used = w;
    if (s->has_prev) {
        c->law->advance(c, s, dt, u->tau_applied_r, u->tau_applied_l);
    } else {
        divergence_limits(&c->divergence, &c->model, c->tau_max, v, w, &s->v_div, &s->w_div, &s->tau_div);
        s->t_start = t;
        c->law->start(c, s, t, u->x, u->y, u->theta, v, w, &problem);
        if (problem.status != MODEL_OK)
            return problem.status;
    }
    if (c->trajectory.kind == KIND_INPUT) {
        if (!reference_input(c, s, t, u, &ref, &problem))
            return problem.status;
        path = ref;
    } else {
        /* a reference that stands still keeps the heading it had (trajectories.py): the previous theta_d */
        double t_read = sample_time(&c->trajectory, t, s->has_prev, s->t_prev);
        Reference on_path;
        trajectory_sample(&c->trajectory, t_read, s->has_prev, s->out.thd, &on_path, &problem);
        if (problem.status != MODEL_OK)
            return problem.status;
        path = on_path;
        c->law->tracked(c, s, t, t_read, s->has_prev, s->out.thd, &on_path, &ref, &problem);
        if (problem.status != MODEL_OK)
            return problem.status;
    }
    tracking_error(ref.xd, ref.yd, ref.thd, u->x, u->y, u->theta, &xe, &ye, &theta_e);
    s->out.xd = ref.xd;
    s->out.yd = ref.yd;
    s->out.thd = ref.thd;
    s->out.vd = ref.vd;
    s->out.wd = ref.wd;
    s->out.path_x = path.xd;
    s->out.path_y = path.yd;
    s->out.path_error = sqrt((u->x - path.xd) * (u->x - path.xd) + (u->y - path.yd) * (u->y - path.yd));
    s->out.xe = xe;
    s->out.ye = ye;
    s->out.theta_e = theta_e;
    s->out.saturated = 0; /* the law may set it from the command before it reshapes it (damped law) */
    tau_last[0] = s->out.tau_r;
    tau_last[1] = s->out.tau_l;
    c->law->law(c, s, xe, ye, theta_e, v, w, ref.vd, ref.wd, ref.vd_dot, ref.wd_dot);
    s->out.saturated = s->out.saturated || fabs(s->out.tau_r) > c->tau_max || fabs(s->out.tau_l) > c->tau_max;
    if (check_divergence(s, t, v, w, dt, why, n) != MODEL_OK)
        return MODEL_DISCARD;
    if (s->has_prev) {
        speed_change = py_max(fabs(s->measured_last[0] - previous[0]) / (c->speed_change_limits[0] * dt),
                              fabs(s->measured_last[1] - previous[1]) / (c->speed_change_limits[1] * dt));
        tau[0] = s->out.tau_r;
        tau[1] = s->out.tau_l;
        monitor_sample(&s->monitor, t, dt, s->out.path_error, tau, tau_last, s->out.saturated, speed_change,
                       c->law->due(c, s), s->out.step_max, c->lost_distance, c->converge_time, c->tau_max,
                       monitor_message, sizeof monitor_message);
        s->out.lost = s->monitor.status == LOST;
        s->out.chatter = s->monitor.chatter;
    }
    s->t_prev = t;
    s->has_prev = 1;
    /* Python logs them as warnings in this order: the step bound's, the reference check's, the monitor's */
    if (step_message[0] != '\0') {
        if (problem.status == MODEL_WARNING)
            before_reference_message(step_message, why, n);
        else
            snprintf(why, n, "%s", step_message);
        problem.status = MODEL_WARNING;
    }
    if (monitor_message[0] != '\0') {
        size_t used = problem.status == MODEL_WARNING ? strlen(why) : 0;
        snprintf(why + used, n - used, "%s%s", problem.status == MODEL_WARNING ? "; " : "", monitor_message);
        problem.status = MODEL_WARNING;
    }
    return problem.status; /* MODEL_OK, or MODEL_WARNING with what the host must hear */
}
