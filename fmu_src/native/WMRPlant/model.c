/* WMRPlant: the C twin of plant/, function for function and in the same order of operations,
   so that both compute bit-identical results (compiled with -ffp-contract=off, the same libm).
   The sections follow the Python modules: dynamics.py (the equations are at its top), robot.py,
   the step limit of the adapter, and the Model Exchange interface (the states and dynamics.py's
   derivatives). No FMI call here: src/instance.c and the fmiNFunctions.c entry points are the glue. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"

/* ------------------------------------------------------------------- dynamics.py */

#define PAPER_TORQUE_AMPLITUDE 0.1 /* N.m, tau_d = [0.1 cos t, 0.1 sin t] */
#define PAPER_FORCE_AMPLITUDE 0.1  /* N and N.m, tau_d' = [0.1 cos t, 0.1, 0.1 sin t] */

static double saturate(double tau, double tau_max)
{
    return tau > tau_max ? tau_max : (tau < -tau_max ? -tau_max : tau);
}

struct ModelConstants { /* Coefficients, and what Robot keeps of its parameters */
    double inv_rm, b_over_ri, f_over_r, b, half_r, inv_b, torque_scale, force_scale;
    double tau_max, max_step;
    double initial[5];
};

static void coefficients(ModelConstants *c, const Parameters *p)
{
    double m = p->robot_mass, inertia = p->robot_inertia;
    double r = p->robot_wheel_radius, b = p->robot_half_track;
    c->inv_rm = 1.0 / (r * m);
    c->b_over_ri = b / (r * inertia);
    c->f_over_r = p->robot_wheel_friction / r;
    c->b = b;
    c->half_r = 0.5 * r;
    c->inv_b = 1.0 / b;
    c->torque_scale = p->disturbance_torque_scale * PAPER_TORQUE_AMPLITUDE;
    c->force_scale = p->disturbance_force_scale * PAPER_FORCE_AMPLITUDE;
}

static void disturbance_of(double ct, double st, double cos_theta, double sin_theta, const ModelConstants *c,
                           double *d_r, double *d_l)
{
    double force = c->force_scale * (ct * cos_theta + sin_theta);
    double yaw = c->force_scale * st * c->inv_b;
    *d_r = c->torque_scale * ct + c->half_r * (force + yaw);
    *d_l = c->torque_scale * st + c->half_r * (force - yaw);
}

/* cos and sin of angle: the cached ones if the cache holds this angle bit for bit (a signed zero included) */
static void cos_sin(const Angle *cache, double angle, double *cos_angle, double *sin_angle)
{
    if (memcmp(&cache->angle, &angle, sizeof angle) == 0) {
        *cos_angle = cache->cos;
        *sin_angle = cache->sin;
    } else {
        *cos_angle = cos(angle);
        *sin_angle = sin(angle);
    }
}

static Angle angle_of(double angle)
{
    Angle a;
    a.angle = angle;
    a.cos = cos(angle);
    a.sin = sin(angle);
    return a;
}

typedef struct {
    double dx, dy, dv, dw;
} Rates;

/* given cos and sin of t and theta: the integrator's stages share the time trigonometry */
static Rates rates(double cos_t, double sin_t, double cos_theta, double sin_theta, double v, double w, double tau_r,
                   double tau_l, const ModelConstants *c)
{
    Rates r;
    double d_r, d_l, bw, net_r, net_l;
    disturbance_of(cos_t, sin_t, cos_theta, sin_theta, c, &d_r, &d_l);
    bw = c->b * w;
    net_r = tau_r - c->f_over_r * (v + bw) - d_r;
    net_l = tau_l - c->f_over_r * (v - bw) - d_l;
    r.dx = v * cos_theta;
    r.dy = v * sin_theta;
    r.dv = (net_r + net_l) * c->inv_rm;
    r.dw = (net_r - net_l) * c->b_over_ri;
    return r;
}

/* derivatives: (x', y', theta', v', w') for the applied torques held over the step */
static void derivatives(double t, double theta, double v, double w, double tau_r, double tau_l,
                        const ModelConstants *c, double dx[5])
{
    Rates r = rates(cos(t), sin(t), cos(theta), sin(theta), v, w, tau_r, tau_l, c);
    dx[0] = r.dx;
    dx[1] = r.dy;
    dx[2] = w;
    dx[3] = r.dv;
    dx[4] = r.dw;
}

/* ----------------------------------------------------------------------- robot.py */

ModelStatus model_build(const Parameters *p, ModelConstants **constants, char *why, size_t n)
{
    ModelConstants *c = calloc(1, sizeof *c);
    if (c == NULL) {
        snprintf(why, n, "out of memory");
        return MODEL_ERROR;
    }
    coefficients(c, p);
    c->tau_max = p->limit_tau_max;
    c->max_step = p->solver_max_step;
    c->initial[0] = p->initial_x;
    c->initial[1] = p->initial_y;
    c->initial[2] = p->initial_theta;
    c->initial[3] = p->initial_v;
    c->initial[4] = p->initial_w;
    *constants = c;
    return MODEL_OK;
}

void model_free(ModelConstants *c) { free(c); }

void model_reset(const ModelConstants *c, ModelState *s, double time)
{
    s->time = time;
    s->x = c->initial[0];
    s->y = c->initial[1];
    s->theta = c->initial[2];
    s->v = c->initial[3];
    s->w = c->initial[4];
    s->tau_applied_r = 0.0;
    s->tau_applied_l = 0.0;
    s->end_time = angle_of(time);
    s->end_theta = angle_of(s->theta);
}

void model_outputs(const ModelConstants *c, const ModelState *s, Outputs *out)
{
    out->pose_x = s->x;
    out->pose_y = s->y;
    out->pose_theta = s->theta;
    out->velocity_v = s->v;
    out->velocity_w = s->w;
    out->tau_applied_right = s->tau_applied_r;
    out->tau_applied_left = s->tau_applied_l;
    /* dynamics.disturbance(time, theta) */
    double cos_t, sin_t, cos_theta, sin_theta;
    cos_sin(&s->end_time, s->time, &cos_t, &sin_t);
    cos_sin(&s->end_theta, s->theta, &cos_theta, &sin_theta);
    disturbance_of(cos_t, sin_t, cos_theta, sin_theta, c, &out->disturbance_right, &out->disturbance_left);
}

/* Robot.step: the saturated torques over [t, t + h] (h > 0 and finite, inputs finite), in
   n = ceil(h / max_step) RK4 substeps; the caller owns the clock (t = t0 + k h). */
static void step(const ModelConstants *c, ModelState *s, double t, double h, double tau_commanded_r,
                 double tau_commanded_l, long n)
{
    double tau_r = saturate(tau_commanded_r, c->tau_max);
    double tau_l = saturate(tau_commanded_l, c->tau_max);
    double dt = h / (double)n;
    double half = 0.5 * dt;
    double x = s->x, y = s->y, th = s->theta, v = s->v, w = s->w;
    double t0 = t;
    Angle end_time = s->end_time, end_theta = s->end_theta; /* of the last step, then of each substep */
    long i;
    for (i = 0; i < n; i++) {
        /* classical RK4 on (x, y, theta, v, w); theta' = w, so the heading stages are the w
           stages, and the two middle stages share the time trigonometry. The first stage's cos
           and sin are those the last (sub)step ended at when its time is the same double (it
           mostly is: t_k + h against t0 + (k + 1) h) and its heading always. */
        double cos_t, sin_t, cos_th, sin_th, cos_mid, sin_mid, w2, w3, w4, th2, th3, th4, sixth;
        Rates k1, k2, k3, k4;
        t = t0 + (double)i * dt;
        cos_mid = cos(t + half);
        sin_mid = sin(t + half);
        cos_sin(&end_time, t, &cos_t, &sin_t);
        cos_sin(&end_theta, th, &cos_th, &sin_th);
        k1 = rates(cos_t, sin_t, cos_th, sin_th, v, w, tau_r, tau_l, c);
        w2 = w + half * k1.dw;
        th2 = th + half * w;
        k2 = rates(cos_mid, sin_mid, cos(th2), sin(th2), v + half * k1.dv, w2, tau_r, tau_l, c);
        w3 = w + half * k2.dw;
        th3 = th + half * w2;
        k3 = rates(cos_mid, sin_mid, cos(th3), sin(th3), v + half * k2.dv, w3, tau_r, tau_l, c);
        w4 = w + dt * k3.dw;
        th4 = th + dt * w3;
        end_time = angle_of(t + dt);
        k4 = rates(end_time.cos, end_time.sin, cos(th4), sin(th4), v + dt * k3.dv, w4, tau_r, tau_l, c);
        sixth = dt / 6.0;
        x += sixth * (k1.dx + 2.0 * (k2.dx + k3.dx) + k4.dx);
        y += sixth * (k1.dy + 2.0 * (k2.dy + k3.dy) + k4.dy);
        th += sixth * (w + 2.0 * (w2 + w3) + w4);
        v += sixth * (k1.dv + 2.0 * (k2.dv + k3.dv) + k4.dv);
        w += sixth * (k1.dw + 2.0 * (k2.dw + k3.dw) + k4.dw);
        end_theta = angle_of(th);
    }
    s->end_time = end_time;
    s->end_theta = end_theta;
    s->time = t0 + h;
    s->x = x;
    s->y = y;
    s->theta = th;
    s->v = v;
    s->w = w;
    s->tau_applied_r = tau_r;
    s->tau_applied_l = tau_l;
}

/* ------------------------------------------------------- fmu_src/python/plant_fmu.py */

/* RK4 substeps one DoStep may take (about 0.1 s of work here, as many as in Python) */
#define MAX_SUBSTEPS 1000000L

ModelStatus model_start(const ModelConstants *c, ModelState *s, double start_time, const Inputs *u, char *why,
                        size_t n)
{
    (void)u;
    (void)why;
    (void)n;
    model_reset(c, s, start_time);
    return MODEL_OK;
}

ModelStatus model_step(const ModelConstants *c, ModelState *s, double t, double h, const Inputs *u, char *why,
                       size_t n)
{
    double substeps = ceil(h / c->max_step - 1e-9);
    if (h > (double)MAX_SUBSTEPS * c->max_step && ceil(h / c->max_step) > (double)MAX_SUBSTEPS) {
        snprintf(why, n, "communicationStepSize = %.17g s needs more than %ld RK4 substeps of solver.max_step = "
                 "%.17g s: take smaller steps", h, MAX_SUBSTEPS, c->max_step);
        return MODEL_DISCARD;
    }
    step(c, s, t, h, u->tau_right, u->tau_left, substeps < 1.0 ? 1L : (long)substeps);
    return MODEL_OK;
}

/* --------------------------------------------------- Model Exchange: the host integrates */

/* the states in STATE_NAMES order (x, y, theta, v, w), as the derivative variables list them */
void model_get_states(const ModelState *s, double x[N_STATES])
{
    x[0] = s->x;
    x[1] = s->y;
    x[2] = s->theta;
    x[3] = s->v;
    x[4] = s->w;
}

/* the torque acts at once, saturated (34): in Model Exchange tau_applied is the torque now */
void model_set_states(const ModelConstants *c, ModelState *s, double time, const double x[N_STATES], const Inputs *u)
{
    s->time = time;
    s->x = x[0];
    s->y = x[1];
    s->theta = x[2];
    s->v = x[3];
    s->w = x[4];
    s->tau_applied_r = saturate(u->tau_right, c->tau_max);
    s->tau_applied_l = saturate(u->tau_left, c->tau_max);
}

void model_derivatives(const ModelConstants *c, const ModelState *s, double dx[N_STATES])
{
    derivatives(s->time, s->theta, s->v, s->w, s->tau_applied_r, s->tau_applied_l, c, dx);
}
