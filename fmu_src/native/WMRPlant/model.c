/* WMRPlant: the C twin of plant/, function for function and in the same order of operations,
   so that both compute bit-identical results (compiled with -ffp-contract=off, the same libm).
   The sections follow the Python modules: dynamics.py (the equations are at its top), sensors.py,
   robot.py, the step limit of the adapter, and the Model Exchange interface (the states and
   dynamics.py's derivatives). No FMI call here: src/instance.c and the fmiNFunctions.c entry points
   are the glue. */
#include <math.h>
#include <stdint.h>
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

struct ModelConstants { /* Coefficients, Sensors, and what Robot keeps of its parameters */
    double inv_rm, b_over_ri, f_over_r, b, half_r, inv_b, torque_scale, force_scale, coulomb, kappa;
    double count, speed_v, speed_w, half_ra, half_ra_over_ba, sigma[5];
    int noisy, delay;
    double tau_max, max_step, time_constant, inv_r;
    double initial[5];
    uint64_t seed;
};

static void coefficients(ModelConstants *c, const Parameters *p)
{
    double m = p->robot_mass, inertia = p->robot_inertia;
    double r = p->robot_wheel_radius, b = p->robot_half_track;
    double yaw;
    c->inv_rm = 1.0 / (r * m);
    c->b_over_ri = b / (r * inertia);
    c->f_over_r = p->robot_wheel_friction / r;
    c->b = b;
    c->half_r = 0.5 * r;
    c->inv_b = 1.0 / b;
    c->torque_scale = p->disturbance_torque_scale * PAPER_TORQUE_AMPLITUDE;
    c->force_scale = p->disturbance_force_scale * PAPER_FORCE_AMPLITUDE;
    c->coulomb = p->robot_coulomb_friction;
    yaw = b * c->b_over_ri; /* b^2/(r I): a wheel torque's share of the yaw acceleration, per metre of b */
    c->kappa = (yaw - c->inv_rm) / (yaw + c->inv_rm);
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

static double sign_of(double x) /* _sign */
{
    return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : 0.0);
}

/* the wheel torques G after Coulomb friction for the wheels' mode (+-1 turning that way, 0 at rest) */
static void coulomb(double g_r, double g_l, const double mode[2], const ModelConstants *c, double *net_r,
                    double *net_l)
{
    if (mode[0] != 0.0 && mode[1] != 0.0) {
        *net_r = g_r - c->coulomb * mode[0];
        *net_l = g_l - c->coulomb * mode[1];
    } else if (mode[0] != 0.0) {
        *net_r = g_r - c->coulomb * mode[0];
        *net_l = c->kappa * *net_r;
    } else if (mode[1] != 0.0) {
        *net_l = g_l - c->coulomb * mode[1];
        *net_r = c->kappa * *net_l;
    } else {
        *net_r = 0.0;
        *net_l = 0.0;
    }
}

typedef struct {
    double dx, dy, dv, dw;
} Rates;

/* given cos and sin of t and theta: the integrator's stages share the time trigonometry; mode NULL is
   NO_FRICTION */
static Rates rates(double cos_t, double sin_t, double cos_theta, double sin_theta, double v, double w, double tau_r,
                   double tau_l, const ModelConstants *c, const double *mode)
{
    Rates r;
    double d_r, d_l, bw, net_r, net_l;
    disturbance_of(cos_t, sin_t, cos_theta, sin_theta, c, &d_r, &d_l);
    bw = c->b * w;
    net_r = tau_r - c->f_over_r * (v + bw) - d_r;
    net_l = tau_l - c->f_over_r * (v - bw) - d_l;
    if (mode != NULL)
        coulomb(net_r, net_l, mode, c, &net_r, &net_l);
    r.dx = v * cos_theta;
    r.dy = v * sin_theta;
    r.dv = (net_r + net_l) * c->inv_rm;
    r.dw = (net_r - net_l) * c->b_over_ri;
    return r;
}

/* the wheels' Coulomb friction mode at this instant: a wheel at rest is held (0) when it needs at most C,
   else it breaks away the way that friction would have pushed against; two passes decide both */
static void friction_mode(double cos_t, double sin_t, double cos_theta, double sin_theta, double v, double w,
                          double tau_r, double tau_l, const ModelConstants *c, double mode[2])
{
    double bw = c->b * w, d_r, d_l, g_r, g_l, net_r, net_l, held_r, held_l;
    int pass, released;
    mode[0] = sign_of(v + bw);
    mode[1] = sign_of(v - bw);
    if (mode[0] != 0.0 && mode[1] != 0.0)
        return;
    disturbance_of(cos_t, sin_t, cos_theta, sin_theta, c, &d_r, &d_l);
    g_r = tau_r - c->f_over_r * (v + bw) - d_r;
    g_l = tau_l - c->f_over_r * (v - bw) - d_l;
    for (pass = 0; pass < 2; pass++) {
        coulomb(g_r, g_l, mode, c, &net_r, &net_l);
        held_r = g_r - net_r; /* the friction a wheel at rest needs */
        held_l = g_l - net_l;
        released = 0;
        if (mode[0] == 0.0 && fabs(held_r) > c->coulomb) {
            mode[0] = sign_of(held_r);
            released = 1;
        }
        if (mode[1] == 0.0 && fabs(held_l) > c->coulomb) {
            mode[1] = sign_of(held_l);
            released = 1;
        }
        if (!released)
            break;
    }
}

/* derivatives: (x', y', theta', v', w') for the applied torques held over the step */
static void derivatives(double t, double theta, double v, double w, double tau_r, double tau_l,
                        const ModelConstants *c, double dx[5])
{
    Rates r = rates(cos(t), sin(t), cos(theta), sin(theta), v, w, tau_r, tau_l, c, NULL);
    dx[0] = r.dx;
    dx[1] = r.dy;
    dx[2] = w;
    dx[3] = r.dv;
    dx[4] = r.dw;
}

/* ----------------------------------------------------------------------- sensors.py */

#define TWO_PI 6.283185307179586 /* 2 pi: the double of Python's 2.0 * math.pi */
#define GOLDEN_GAMMA UINT64_C(0x9E3779B97F4A7C15) /* splitmix64's increment: 2^64 / the golden ratio, odd */
#define MIX1 UINT64_C(0xBF58476D1CE4E5B9)
#define MIX2 UINT64_C(0x94D049BB133111EB)

/* 64 random bits of splitmix64; advances the state */
static uint64_t splitmix64(uint64_t *state)
{
    uint64_t z;
    *state += GOLDEN_GAMMA;
    z = *state;
    z = (z ^ (z >> 30)) * MIX1;
    z = (z ^ (z >> 27)) * MIX2;
    return z ^ (z >> 31);
}

/* u in [0, 1): the top 53 bits of splitmix64, exactly */
static double uniform(uint64_t *state)
{
    return (double)(splitmix64(state) >> 11) * 0x1p-53;
}

/* z ~ N(0, 1): Box-Muller from two uniforms, its cosine branch */
static double gaussian(uint64_t *state)
{
    double u = uniform(state);
    double u2 = uniform(state);
    return sqrt(-2.0 * log(1.0 - u)) * cos(TWO_PI * u2);
}

/* the encoder's count of a wheel at angle (one count is ``count`` rad); + 0.0 makes floor(-0.0) the 0.0 that
   Python's float(floor(-0.0)) is */
static double counts(double angle, double count)
{
    return floor(angle / count) + 0.0;
}

static void sensors(ModelConstants *c, const Parameters *p)
{
    double r = p->robot_wheel_radius, b = p->robot_half_track;
    double ra = p->sensor_wheel_radius, ba = p->sensor_half_track;
    c->count = p->sensor_counts_per_rev ? TWO_PI / (double)p->sensor_counts_per_rev : 0.0; /* 0: ideal encoders */
    /* the exact speeds read with the assumed geometry: both factors are 1.0 exactly where it is the true one */
    c->speed_v = ra / r;
    c->speed_w = (ra * b) / (r * ba);
    c->half_ra = 0.5 * ra;
    c->half_ra_over_ba = 0.5 * ra / ba;
    c->sigma[0] = p->noise_x;
    c->sigma[1] = p->noise_y;
    c->sigma[2] = p->noise_theta;
    c->sigma[3] = p->noise_v;
    c->sigma[4] = p->noise_w;
    c->noisy = c->sigma[0] != 0.0 || c->sigma[1] != 0.0 || c->sigma[2] != 0.0 || c->sigma[3] != 0.0
               || c->sigma[4] != 0.0;
    c->delay = p->delay_steps;
}

/* one measurement into m[MEASUREMENT]; the counts and the generator of s advance. h is the length of the
   step that ended now, 0 before the first step (no counts to difference) */
static void measure(const ModelConstants *c, ModelState *s, double h, double m[MEASUREMENT])
{
    double q = c->count, v_m, w_m, encoder_r, encoder_l;
    int i;
    if (q != 0.0) {
        double n_r = counts(s->wheel_r, q), n_l = counts(s->wheel_l, q);
        encoder_r = n_r * q;
        encoder_l = n_l * q;
        if (h == 0.0) {
            v_m = c->speed_v * s->v;
            w_m = c->speed_w * s->w;
        } else {
            double omega_r = (n_r - s->count_r) * q / h;
            double omega_l = (n_l - s->count_l) * q / h;
            v_m = c->half_ra * (omega_r + omega_l);
            w_m = c->half_ra_over_ba * (omega_r - omega_l);
        }
        s->count_r = n_r;
        s->count_l = n_l;
    } else {
        encoder_r = s->wheel_r;
        encoder_l = s->wheel_l;
        v_m = c->speed_v * s->v;
        w_m = c->speed_w * s->w;
    }
    m[0] = s->x;
    m[1] = s->y;
    m[2] = s->theta;
    m[3] = v_m;
    m[4] = w_m;
    if (c->noisy)
        for (i = 0; i < 5; i++)
            m[i] += c->sigma[i] * gaussian(&s->rng);
    m[5] = encoder_r;
    m[6] = encoder_l;
}

/* ----------------------------------------------------------------------- robot.py */

#define STOP_ITERATIONS 4 /* regula falsi trials that locate a wheel stopping within a substep */
#define MAX_STOPS 4       /* stops located within one substep */

typedef struct {
    double x, y, theta, v, w;
} State;

typedef struct {
    double r[3], l[3]; /* at the start, middle and end of a substep */
} StageTorques;

/* the lag's torque ``elapsed`` after it was a0, heading to tau */
static double lagged(double a0, double tau, double elapsed, double time_constant)
{
    return time_constant != 0.0 ? tau + (a0 - tau) * exp(-elapsed / time_constant) : tau;
}

static StageTorques stage_torques(const double a0[2], const double tau[2], double dt, double time_constant)
{
    StageTorques tq;
    int k;
    if (time_constant == 0.0) {
        for (k = 0; k < 3; k++) {
            tq.r[k] = tau[0];
            tq.l[k] = tau[1];
        }
        return tq;
    }
    tq.r[0] = a0[0];
    tq.l[0] = a0[1];
    tq.r[1] = lagged(a0[0], tau[0], 0.5 * dt, time_constant);
    tq.l[1] = lagged(a0[1], tau[1], 0.5 * dt, time_constant);
    tq.r[2] = lagged(a0[0], tau[0], dt, time_constant);
    tq.l[2] = lagged(a0[1], tau[1], dt, time_constant);
    return tq;
}

/* Classical RK4 on (x, y, theta, v, w) over [t, t + dt]; *ds and *dth are the increments of the arc length
   and the heading. The first stage's cos and sin are the cached ones of start_time and start_theta when
   they hold the same doubles (mostly: t_k + h against t0 + (k + 1) h, and the heading always); the end's
   go to end_time and end_theta. */
static State rk4(double t, double dt, State s, const StageTorques *tq, const double *mode, const ModelConstants *c,
                 const Angle *start_time, const Angle *start_theta, Angle *end_time, Angle *end_theta, double *ds,
                 double *dth)
{
    double half = 0.5 * dt, cos_t, sin_t, cos_th, sin_th, cos_mid, sin_mid, v2, w2, v3, w3, v4, w4, th2, th3, th4;
    double sixth;
    Rates k1, k2, k3, k4;
    State e;
    cos_mid = cos(t + half);
    sin_mid = sin(t + half);
    cos_sin(start_time, t, &cos_t, &sin_t);
    cos_sin(start_theta, s.theta, &cos_th, &sin_th);
    k1 = rates(cos_t, sin_t, cos_th, sin_th, s.v, s.w, tq->r[0], tq->l[0], c, mode);
    v2 = s.v + half * k1.dv;
    w2 = s.w + half * k1.dw;
    th2 = s.theta + half * s.w;
    k2 = rates(cos_mid, sin_mid, cos(th2), sin(th2), v2, w2, tq->r[1], tq->l[1], c, mode);
    v3 = s.v + half * k2.dv;
    w3 = s.w + half * k2.dw;
    th3 = s.theta + half * w2;
    k3 = rates(cos_mid, sin_mid, cos(th3), sin(th3), v3, w3, tq->r[1], tq->l[1], c, mode);
    v4 = s.v + dt * k3.dv;
    w4 = s.w + dt * k3.dw;
    th4 = s.theta + dt * w3;
    *end_time = angle_of(t + dt);
    k4 = rates(end_time->cos, end_time->sin, cos(th4), sin(th4), v4, w4, tq->r[2], tq->l[2], c, mode);
    sixth = dt / 6.0;
    *ds = sixth * (s.v + 2.0 * (v2 + v3) + v4);
    *dth = sixth * (s.w + 2.0 * (w2 + w3) + w4);
    e.x = s.x + sixth * (k1.dx + 2.0 * (k2.dx + k3.dx) + k4.dx);
    e.y = s.y + sixth * (k1.dy + 2.0 * (k2.dy + k3.dy) + k4.dy);
    e.theta = s.theta + *dth;
    e.v = s.v + sixth * (k1.dv + 2.0 * (k2.dv + k3.dv) + k4.dv);
    e.w = s.w + sixth * (k1.dw + 2.0 * (k2.dw + k3.dw) + k4.dw);
    *end_theta = angle_of(e.theta);
    return e;
}

/* s with the wheels at rest at exactly zero speed (v + b w = 0 for the right, v - b w = 0 for the left) */
static State hold(State s, int held_r, int held_l, double b)
{
    if (held_r && held_l) {
        s.v = 0.0;
        s.w = 0.0;
    } else if (held_r) {
        s.v = -(b * s.w);
    } else if (held_l) {
        s.v = b * s.w;
    }
    return s;
}

/* v + b w (right, wheel 0) or v - b w (left): the wheel's speed times r */
static double wheel_speed(State s, int wheel, double b)
{
    return wheel == 0 ? s.v + b * s.w : s.v - b * s.w;
}

/* _turned: the wheel angles after the arc ds and turn dth; a wheel held at rest over them keeps its angle */
static void turned(const ModelConstants *c, double angles[2], double ds, double dth, const double mode[2])
{
    if (mode[0] != 0.0)
        angles[0] = angles[0] + (ds + c->b * dth) * c->inv_r;
    if (mode[1] != 0.0)
        angles[1] = angles[1] + (ds - c->b * dth) * c->inv_r;
}

/* _stop: where wheel, turning over the substep's start and reversed at its end, stops (regula falsi on its
   speed, each trial an RK4 from the substep's start); returns the time elapsed, *end the state there */
static double stop(const ModelConstants *c, double t, double dt, State s, const double a0[2], const double tau[2],
                   const double mode[2], int wheel, State *end, const Angle *start_time, const Angle *start_theta,
                   Angle *end_time, Angle *end_theta, double *ds, double *dth)
{
    double lo = 0.0, hi = dt, f_lo = wheel_speed(s, wheel, c->b), f_hi = wheel_speed(*end, wheel, c->b), elapsed = 0.0;
    int i;
    for (i = 0; i < STOP_ITERATIONS; i++) {
        StageTorques tq;
        double f;
        elapsed = lo + (hi - lo) * (f_lo / (f_lo - f_hi));
        tq = stage_torques(a0, tau, elapsed, c->time_constant);
        *end = rk4(t, elapsed, s, &tq, mode, c, start_time, start_theta, end_time, end_theta, ds, dth);
        f = wheel_speed(*end, wheel, c->b);
        if (f * mode[wheel] > 0.0) {
            lo = elapsed;
            f_lo = f;
        } else if (f * mode[wheel] < 0.0) {
            hi = elapsed;
            f_hi = f;
        } else {
            break;
        }
    }
    return elapsed;
}

/* _substep: one RK4 substep from the lag's torque a0 (updated to the end's); with Coulomb friction, cut where a
   wheel stops. s, angles and the caches advance to t + dt. */
static void substep(const ModelConstants *c, double t, double dt, State *s, double a0[2], const double tau[2],
                    double angles[2], Angle *end_time, Angle *end_theta)
{
    static const double TURNING[2] = {1.0, 1.0};
    StageTorques tq;
    double ds, dth, mode[2];
    int stops = 0;
    if (c->coulomb == 0.0) {
        tq = stage_torques(a0, tau, dt, c->time_constant);
        *s = rk4(t, dt, *s, &tq, NULL, c, end_time, end_theta, end_time, end_theta, &ds, &dth);
        a0[0] = tq.r[2];
        a0[1] = tq.l[2];
        turned(c, angles, ds, dth, TURNING);
        return;
    }
    for (;;) {
        Angle time_after, theta_after;
        State end;
        int wheel, stopping[2], k;
        double cos_t, sin_t, cos_th, sin_th, elapsed;
        tq = stage_torques(a0, tau, dt, c->time_constant);
        cos_sin(end_time, t, &cos_t, &sin_t);
        cos_sin(end_theta, s->theta, &cos_th, &sin_th);
        friction_mode(cos_t, sin_t, cos_th, sin_th, s->v, s->w, tq.r[0], tq.l[0], c, mode);
        end = rk4(t, dt, *s, &tq, mode, c, end_time, end_theta, &time_after, &theta_after, &ds, &dth);
        /* a wheel that turned at the start and not the same way at the end stopped within the substep */
        for (k = 0; k < 2; k++)
            stopping[k] = wheel_speed(*s, k, c->b) * mode[k] > 0.0 && !(wheel_speed(end, k, c->b) * mode[k] > 0.0);
        if ((!stopping[0] && !stopping[1]) || stops == MAX_STOPS) {
            *s = hold(end, mode[0] == 0.0, mode[1] == 0.0, c->b);
            *end_time = time_after;
            *end_theta = theta_after;
            a0[0] = tq.r[2];
            a0[1] = tq.l[2];
            turned(c, angles, ds, dth, mode);
            return;
        }
        /* the first to stop, by the straight line through its speeds at the start and the end */
        wheel = stopping[0] ? 0 : 1;
        if (stopping[0] && stopping[1]
            && wheel_speed(*s, 1, c->b) / (wheel_speed(*s, 1, c->b) - wheel_speed(end, 1, c->b))
               < wheel_speed(*s, 0, c->b) / (wheel_speed(*s, 0, c->b) - wheel_speed(end, 0, c->b)))
            wheel = 1;
        elapsed = stop(c, t, dt, *s, a0, tau, mode, wheel, &end, end_time, end_theta, &time_after, &theta_after, &ds,
                       &dth);
        turned(c, angles, ds, dth, mode);
        *s = hold(end, mode[0] == 0.0 || wheel == 0, mode[1] == 0.0 || wheel == 1, c->b);
        *end_time = time_after;
        *end_theta = theta_after;
        a0[0] = lagged(a0[0], tau[0], elapsed, c->time_constant);
        a0[1] = lagged(a0[1], tau[1], elapsed, c->time_constant);
        t = t + elapsed;
        dt = dt - elapsed;
        stops = stops + 1;
    }
}

ModelStatus model_build(const Parameters *p, ModelConstants **constants, char *why, size_t n)
{
    ModelConstants *c = calloc(1, sizeof *c);
    if (c == NULL) {
        snprintf(why, n, "out of memory");
        return MODEL_ERROR;
    }
    coefficients(c, p);
    sensors(c, p);
    c->tau_max = p->limit_tau_max;
    c->max_step = p->solver_max_step;
    c->time_constant = p->actuator_time_constant;
    c->inv_r = 1.0 / p->robot_wheel_radius;
    c->initial[0] = p->initial_x;
    c->initial[1] = p->initial_y;
    c->initial[2] = p->initial_theta;
    c->initial[3] = p->initial_v;
    c->initial[4] = p->initial_w;
    c->seed = (uint64_t)p->noise_seed;
    *constants = c;
    return MODEL_OK;
}

void model_free(ModelConstants *c) { free(c); }

void model_reset(const ModelConstants *c, ModelState *s, double time)
{
    double first[MEASUREMENT];
    int k;
    memset(s, 0, sizeof *s); /* the line's unused slots too: a saved state is the same bytes every time */
    s->time = time;
    s->x = c->initial[0];
    s->y = c->initial[1];
    s->theta = c->initial[2];
    s->v = c->initial[3];
    s->w = c->initial[4];
    s->tau_applied_r = 0.0;
    s->tau_applied_l = 0.0;
    s->actuator_r = 0.0;
    s->actuator_l = 0.0;
    s->wheel_r = 0.0;
    s->wheel_l = 0.0;
    s->count_r = 0.0;
    s->count_l = 0.0;
    s->rng = c->seed;
    measure(c, s, 0.0, first);
    /* before the first steps the delayed outputs read as the initial measurement */
    for (k = 0; k <= c->delay; k++)
        memcpy(s->line[k], first, sizeof first);
    s->head = 0;
    s->end_time = angle_of(time);
    s->end_theta = angle_of(s->theta);
}

void model_outputs(const ModelConstants *c, const ModelState *s, Outputs *out)
{
    /* measurement: the oldest of the line, delay.steps old */
    const double *m = s->line[(s->head + 1) % (unsigned)(c->delay + 1)];
    double cos_t, sin_t, cos_theta, sin_theta;
    out->pose_x = m[0];
    out->pose_y = m[1];
    out->pose_theta = m[2];
    out->velocity_v = m[3];
    out->velocity_w = m[4];
    out->tau_applied_right = s->tau_applied_r;
    out->tau_applied_left = s->tau_applied_l;
    /* dynamics.disturbance(time, theta) */
    cos_sin(&s->end_time, s->time, &cos_t, &sin_t);
    cos_sin(&s->end_theta, s->theta, &cos_theta, &sin_theta);
    disturbance_of(cos_t, sin_t, cos_theta, sin_theta, c, &out->disturbance_right, &out->disturbance_left);
    out->true_pose_x = s->x;
    out->true_pose_y = s->y;
    out->true_pose_theta = s->theta;
    out->true_velocity_v = s->v;
    out->true_velocity_w = s->w;
    out->encoder_right = m[5];
    out->encoder_left = m[6];
}

/* Robot.step: the saturated torques over [t, t + h] (h > 0 and finite, inputs finite), in
   n = ceil(h / max_step) RK4 substeps; the caller owns the clock (t = t0 + k h). */
static void step(const ModelConstants *c, ModelState *s, double t, double h, double tau_commanded_r,
                 double tau_commanded_l, long n)
{
    double tau[2], actuator[2], start[2], angles[2], dt = h / (double)n, T = c->time_constant;
    State state;
    long i;
    tau[0] = saturate(tau_commanded_r, c->tau_max);
    tau[1] = saturate(tau_commanded_l, c->tau_max);
    state.x = s->x;
    state.y = s->y;
    state.theta = s->theta;
    state.v = s->v;
    state.w = s->w;
    actuator[0] = T != 0.0 ? s->actuator_r : tau[0];
    actuator[1] = T != 0.0 ? s->actuator_l : tau[1];
    start[0] = actuator[0];
    start[1] = actuator[1];
    angles[0] = s->wheel_r;
    angles[1] = s->wheel_l;
    for (i = 0; i < n; i++)
        substep(c, t + (double)i * dt, dt, &state, actuator, tau, angles, &s->end_time, &s->end_theta);
    s->time = t + h;
    s->x = state.x;
    s->y = state.y;
    s->theta = state.theta;
    s->v = state.v;
    s->w = state.w;
    s->actuator_r = actuator[0];
    s->actuator_l = actuator[1];
    s->wheel_r = angles[0];
    s->wheel_l = angles[1];
    if (T == 0.0) {
        s->tau_applied_r = tau[0];
        s->tau_applied_l = tau[1];
    } else {
        s->tau_applied_r = tau[0] + (start[0] - tau[0]) * (T / h) * -expm1(-h / T);
        s->tau_applied_l = tau[1] + (start[1] - tau[1]) * (T / h) * -expm1(-h / T);
    }
    s->head = (s->head + 1) % (unsigned)(c->delay + 1);
    measure(c, s, h, s->line[s->head]);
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

/* What acts only at communication steps (encoder counts, noise, delay) or is integrated in them (the lag's
   torque, Coulomb friction's stick-slip) has no place in the host's integration: refused. */
ModelStatus model_exchange_refusal(const ModelConstants *c, char *why, size_t n)
{
    char effects[256] = "";
    if (c->count != 0.0)
        strcat(effects, ", sensor.counts_per_rev > 0");
    if (c->noisy)
        strcat(effects, ", noise.* > 0");
    if (c->delay != 0)
        strcat(effects, ", delay.steps > 0");
    if (c->time_constant != 0.0)
        strcat(effects, ", actuator.time_constant > 0");
    if (c->coulomb != 0.0)
        strcat(effects, ", robot.coulomb_friction > 0");
    if (effects[0] == '\0')
        return MODEL_OK;
    snprintf(why, n, "Model Exchange cannot carry %s (they act at or within communication steps): use the "
             "co-simulation interface, or set them to 0", effects + 2);
    return MODEL_ERROR;
}

/* the states in PLANT_STATES order (the true x, y, theta, v, w, the wheel angles), as the derivative variables
   list them */
void model_get_states(const ModelState *s, double x[N_STATES])
{
    x[0] = s->x;
    x[1] = s->y;
    x[2] = s->theta;
    x[3] = s->v;
    x[4] = s->w;
    x[5] = s->wheel_r;
    x[6] = s->wheel_l;
}

/* the torque acts at once, saturated (34): in Model Exchange tau_applied is the torque now, and the measurement
   is the state's, without counts, noise or delay (model_exchange_refusal) */
void model_set_states(const ModelConstants *c, ModelState *s, double time, const double x[N_STATES], const Inputs *u)
{
    s->time = time;
    s->x = x[0];
    s->y = x[1];
    s->theta = x[2];
    s->v = x[3];
    s->w = x[4];
    s->wheel_r = x[5];
    s->wheel_l = x[6];
    s->tau_applied_r = saturate(u->tau_right, c->tau_max);
    s->tau_applied_l = saturate(u->tau_left, c->tau_max);
    s->head = 0;
    measure(c, s, 0.0, s->line[0]);
}

void model_derivatives(const ModelConstants *c, const ModelState *s, double dx[N_STATES])
{
    derivatives(s->time, s->theta, s->v, s->w, s->tau_applied_r, s->tau_applied_l, c, dx);
    /* phi' = (v +- b w)/r */
    dx[5] = (s->v + c->b * s->w) * c->inv_r;
    dx[6] = (s->v - c->b * s->w) * c->inv_r;
}
