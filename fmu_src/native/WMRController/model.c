/* WMRController: the C twin of controller/, function for function and in the same order of
   operations, so that both compute bit-identical results (compiled with -ffp-contract=off, the
   same libm). The sections follow the Python modules: kinematic.py, dynamic.py,
   nominal_model.py, hybrid_heading.py, check.py (the sample check), sampled.py (trajectories.py's twin is
   src/trajectories.c, bspline.py's src/bspline.c); the equations are at the top of each of them.
   Python's ``min`` and ``max`` are spelled out (py_min, py_max): CPython computes them itself, not by the
   libm call of the same name; wrap_angle, with Python's ``%``, is src/trajectories.c's (the trajectories turn
   at their stops with it). No FMI call here: src/instance.c and the fmiNFunctions.c entry points are the glue. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"
#include "trajectories.h"
#include "join.h"

/* ------------------------------------------------------------------ kinematic.py */

#define PI 3.141592653589793
#define TWO_PI (2.0 * PI)

static void filter_sigmas(double k1, double k2, double k3, double beta1, double beta2, double *sigma1,
                          double *sigma2, double *sigma3)
{
    *sigma1 = 1.0 / (2.0 * k2 * beta1);
    *sigma2 = k1 / (4.0 * k3 * beta2);
    *sigma3 = 4.0 / k1;
}

static void tracking_error(double xd, double yd, double thd, double x, double y, double th, double *xe,
                           double *ye, double *the)
{
    double c = cos(th), s = sin(th);
    double dx = xd - x, dy = yd - y;
    *xe = c * dx + s * dy;
    *ye = -s * dx + c * dy;
    *the = wrap_angle(thd - th);
}

static void error_rates(double xe, double ye, double the, double v, double w, double vd, double wd, double *dxe,
                        double *dye, double *dthe)
{
    *dxe = w * ye - v + vd * cos(the);
    *dye = -w * xe + vd * sin(the);
    *dthe = wd - w;
}

typedef struct {
    double vr, wr, vr_dot, wr_dot, u1, u2;
} KinematicLaw;

static KinematicLaw kinematic_law_rates(double xe, double ye, double the, double v, double w, double vd, double wd,
                                        double vd_dot, double wd_dot, double phi1, double phi2, double sigma1,
                                        double sigma2, double sigma3, double beta1, double beta2)
{
    KinematicLaw r;
    double sh = sin(0.5 * the), ch = cos(0.5 * the);
    double gamma2 = 1.0 + xe * xe + ye * ye;
    double gamma = sqrt(gamma2);
    double g = (ye * ch - xe * sh) / gamma;
    double dxe, dye, dthe, g_dot;
    r.u1 = sigma1 * xe / gamma;
    r.u2 = sigma2 * sh;
    error_rates(xe, ye, the, v, w, vd, wd, &dxe, &dye, &dthe);
    g_dot = ((dye * ch - 0.5 * dthe * ye * sh - dxe * sh - 0.5 * dthe * xe * ch) / gamma
             - g * (xe * dxe + ye * dye) / gamma2);
    r.vr = vd + phi1;
    r.wr = wd + phi2 + sigma3 * vd * g;
    r.vr_dot = vd_dot + beta1 * (r.u1 - phi1);
    r.wr_dot = wd_dot + beta2 * (r.u2 - phi2) + sigma3 * (vd_dot * g + vd * g_dot);
    return r;
}

static double lyapunov(double xe, double ye, double the, double phi1, double phi2, double k1, double k2, double k3)
{
    return sqrt(1.0 + xe * xe + ye * ye) - 1.0 + k1 * (1.0 - cos(0.5 * the)) + k2 * phi1 * phi1
           + k3 * phi2 * phi2;
}

/* -------------------------------------------------------------- nominal_model.py */

typedef struct {
    double m_half_r, ib_half_r, inv_rm, b_over_ri, f_over_r, b;
} NominalModel;

static NominalModel nominal_model(double mass, double inertia, double wheel_radius, double half_track,
                                  double wheel_friction)
{
    NominalModel m;
    double half_r = 0.5 * wheel_radius;
    m.m_half_r = half_r * mass;
    m.ib_half_r = half_r * inertia / half_track;
    m.inv_rm = 1.0 / (wheel_radius * mass);
    m.b_over_ri = half_track / (wheel_radius * inertia);
    m.f_over_r = wheel_friction / wheel_radius;
    m.b = half_track;
    return m;
}

static void torque(const NominalModel *m, double a_v, double a_w, double *tau_r, double *tau_l)
{
    *tau_r = m->m_half_r * a_v + m->ib_half_r * a_w;
    *tau_l = m->m_half_r * a_v - m->ib_half_r * a_w;
}

static void acceleration(const NominalModel *m, double tau_r, double tau_l, double *a_v, double *a_w)
{
    *a_v = (tau_r + tau_l) * m->inv_rm;
    *a_w = (tau_r - tau_l) * m->b_over_ri;
}

static void friction(const NominalModel *m, double v, double w, double *f_r, double *f_l)
{
    double bw = m->b * w;
    *f_r = m->f_over_r * (v + bw);
    *f_l = m->f_over_r * (v - bw);
}

/* -------------------------------------------------------------------- dynamic.py */

static double sliding_variable(double e, double e0, double integral, double c) { return e - e0 + c * integral; }

static double reaching_acceleration(double e, double s, double c, double lambda1, double lambda2, double k_tanh)
{
    return -c * e - lambda1 * tanh(k_tanh * s) - lambda2 * s;
}

static void commanded_acceleration(double e_v, double e_w, double s_v, double s_w, double vr_dot, double wr_dot,
                                   double aux_v, double aux_w, double c_v, double c_w, double lambda1,
                                   double lambda2, double k_tanh, double *a_v, double *a_w)
{
    *a_v = vr_dot + reaching_acceleration(e_v, s_v, c_v, lambda1, lambda2, k_tanh) + aux_v;
    *a_w = wr_dot + reaching_acceleration(e_w, s_w, c_w, lambda1, lambda2, k_tanh) + aux_w;
}

static void torque_for_acceleration(double a_v, double a_w, double v, double w, double tauhat_r, double tauhat_l,
                                    const NominalModel *model, double *tau_c_r, double *tau_c_l)
{
    double tau_r, tau_l, f_r, f_l;
    torque(model, a_v, a_w, &tau_r, &tau_l);
    friction(model, v, w, &f_r, &f_l);
    *tau_c_r = tau_r + f_r + tauhat_r;
    *tau_c_l = tau_l + f_l + tauhat_l;
}

/* Python's min(a, b) and max(a, b): the first unless the second is smaller (larger) */
static double py_min(double a, double b) { return b < a ? b : a; }

static double py_max(double a, double b) { return b > a ? b : a; }

static void linear_first(double tau_r, double tau_l, double tau_max, double *first_r, double *first_l)
{
    double common = 0.5 * (tau_r + tau_l), differential = 0.5 * (tau_r - tau_l), room;
    common = py_max(-tau_max, py_min(tau_max, common));
    room = tau_max - fabs(common);
    differential = py_max(-room, py_min(room, differential));
    *first_r = common + differential;
    *first_l = common - differential;
}

static double speed_limited(double a_v, double v, double v_max, double rate)
{
    return py_max(-rate * (v_max + v), py_min(rate * (v_max - v), a_v));
}

static void observer_rate(double s_v, double s_w, double gain_v, double gain_w, const NominalModel *model,
                          double *rate_r, double *rate_l)
{
    torque(model, gain_v * s_v, gain_w * s_w, rate_r, rate_l);
    *rate_r = -*rate_r;
    *rate_l = -*rate_l;
}

/* dynamic.saturate: the model of the wheel-torque saturation, and the damped law's bound of the estimate */
static double saturate(double tau, double tau_max)
{
    return tau > tau_max ? tau_max : (tau < -tau_max ? -tau_max : tau);
}

static double filter_step(double state, double target, double decay)
{
    return decay * state + (1.0 - decay) * target;
}

static double flush(double x)
{
    /* unsaturated, eps decays towards 0 for ever; stop it before it turns subnormal */
    return fabs(x) > 1e-300 ? x : 0.0;
}

static void auxiliary_step(double *eps_v, double *eps_w, double tau_applied_r, double tau_applied_l,
                           double tau_cmd_r, double tau_cmd_l, double k_eps, double decay, const NominalModel *model)
{
    double deficit_v, deficit_w;
    acceleration(model, tau_applied_r - tau_cmd_r, tau_applied_l - tau_cmd_l, &deficit_v, &deficit_w);
    *eps_v = flush(filter_step(*eps_v, deficit_v / k_eps, decay));
    *eps_w = flush(filter_step(*eps_w, deficit_w / k_eps, decay));
}

/* ------------------------------------------------------------- hybrid_heading.py */

static double continued_heading(double theta_e, double theta_h_prev)
{
    return theta_h_prev + wrap_angle(theta_e - theta_h_prev);
}

static double hysteresis_jump(double theta_c, double delta)
{
    if (theta_c > PI + delta)
        return theta_c - TWO_PI;
    if (theta_c < -PI - delta)
        return theta_c + TWO_PI;
    return theta_c;
}

static void offset_step(double *offset, double *offset_dot, double rate, double dt)
{
    double decay = exp(-rate * dt);
    double slope = *offset_dot + rate * *offset;
    double next = (*offset + slope * dt) * decay;
    *offset_dot = (*offset_dot - rate * slope * dt) * decay;
    *offset = next;
}

/* ---------------------------------------------------------------------- check.py */

#define N_REFERENCE_CONDITIONS 5

/* REFERENCE_CONDITIONS: (25.1)-(25.5), their kind (1: value <= bound, 0: value >= bound) and what the
   law does when a reference sample breaks them */
static const char *const CONDITION_LABELS[N_REFERENCE_CONDITIONS] = {"(25.1)", "(25.2)", "(25.3)", "(25.4)",
                                                                      "(25.5)"};
static const char *const CONDITION_EXPRESSIONS[N_REFERENCE_CONDITIONS] = {
    "v_d_max + sigma1 <= v_max", "v_d_min - sigma1 >= v_min", "w_d_max + sigma2 + sigma3 v_d_max <= w_max",
    "a_vd_max + 2 beta1 sigma1 <= a_v",
    "a_wd_max + 7 v_d_max + 3 sigma1 + (2 beta2 + 3) sigma2 + 3 sigma3 v_d_max + w_d_max <= a_w"};
static const int CONDITION_AT_MOST[N_REFERENCE_CONDITIONS] = {1, 0, 1, 1, 1};
static const char *const CONDITION_CONSEQUENCES[N_REFERENCE_CONDITIONS] = {
    "the virtual speed v_r = v_d + phi1 may pass v_max",
    "v_r may fall below v_min, and the lateral correction, proportional to v_d, weakens (none at v_d = 0)",
    "w_r may pass w_max",
    "v_r' may pass a_v, so the torque command saturates sooner (anti-windup and the auxiliary system act)",
    "w_r' may pass a_w, so the torque command saturates sooner (anti-windup and the auxiliary system act)"};

/* condition_values with v_d_max = v_d_min = vd, w_d_max = w, a_vd_max = a_v, a_wd_max = a_w */
static void condition_values(double vd, double w, double a_v, double a_w, double s1, double s2, double s3,
                             double beta1, double beta2, double values[N_REFERENCE_CONDITIONS])
{
    values[0] = vd + s1;
    values[1] = vd - s1;
    values[2] = w + s2 + s3 * vd;
    values[3] = a_v + 2.0 * beta1 * s1;
    values[4] = a_w + 7.0 * vd + 3.0 * s1 + (2.0 * beta2 + 3.0) * s2 + 3.0 * s3 * vd + w;
}

/* SampleCheck.__call__: the bit set of the conditions the sample breaks; the message for those that begin
   here (not in *excursions) is written to why[n] and 1 returned, else 0 */
static int check_sample(const double bounds[N_REFERENCE_CONDITIONS], double s1, double s2, double s3, double beta1,
                        double beta2, double t, double vd, double wd, double vd_dot, double wd_dot, int *excursions,
                        char *why, size_t n)
{
    double values[N_REFERENCE_CONDITIONS];
    int broken = 0, begun = 0, i;
    size_t used;
    condition_values(vd, fabs(wd), fabs(vd_dot), fabs(wd_dot), s1, s2, s3, beta1, beta2, values);
    used = (size_t)snprintf(why, n, "the reference input at t = %.6g s leaves the bounds the gains are certified for: ",
                            t);
    for (i = 0; i < N_REFERENCE_CONDITIONS; i++) {
        double excess = CONDITION_AT_MOST[i] ? values[i] - bounds[i] : bounds[i] - values[i];
        if (!(excess > 0.0))
            continue;
        broken |= 1 << i;
        if (*excursions & (1 << i))
            continue;
        if (used < n)
            used += (size_t)snprintf(why + used, n - used, "%s%s %s broken by %.3g (%.6g %s %.6g fails): %s",
                                     begun ? "; " : "", CONDITION_LABELS[i], CONDITION_EXPRESSIONS[i], excess,
                                     values[i], CONDITION_AT_MOST[i] ? "<=" : ">=", bounds[i],
                                     CONDITION_CONSEQUENCES[i]);
        begun = 1;
    }
    *excursions = broken;
    if (begun && used < n)
        snprintf(why + used, n - used, ". The law tracks the reference as given; reported once until the reference "
                 "is back within the bound");
    return begun;
}

/* ---------------------------------------------------------------- step_bound.py */

#define SCAN_LOW 1e-6
#define SCAN_HIGH 10.0
#define SCAN_POINTS 200
#define BISECTIONS 60
#define SPEED_FACTOR 2.0
#define LABEL_SIZE 160

static int circle_criterion(double h, double lambda2, double kappa, double gain)
{
    double p = h * lambda2, r = h * h * gain, q = h * kappa, a, m;
    if (!(r < p && 4.0 - 2.0 * p + r > 0.0))
        return 0;
    if (!(4.0 - 2.0 * p + r - 2.0 * q > 0.0))
        return 0;
    a = 4.0 * (1.0 - p + r) - 2.0 * q;
    m = r * (4.0 + 2.0 * p + q) - 2.0 * p * (p + q);
    if (a > 0.0 && 0.0 < m && m < 4.0 * a && !(4.0 * a * r * r > m * m))
        return 0;
    return 1;
}

/* largest_passing(lambda h: circle_criterion(h, lambda2, kappa, gain)) */
static double largest_circle(double lambda2, double kappa, double gain)
{
    double ratio = exp(log(SCAN_HIGH / SCAN_LOW) / (SCAN_POINTS - 1));
    double low = 0.0, high = SCAN_LOW, mid;
    int i, found = 0;
    for (i = 0; i < SCAN_POINTS; i++) {
        if (!circle_criterion(high, lambda2, kappa, gain)) {
            found = 1;
            break;
        }
        low = high;
        high = high * ratio;
    }
    if (!found)
        return INFINITY;
    for (i = 0; i < BISECTIONS; i++) {
        mid = 0.5 * (low + high);
        if (circle_criterion(mid, lambda2, kappa, gain))
            low = mid;
        else
            high = mid;
    }
    return low;
}

static double reaching_bound(double lambda2, double kappa, double gain, int use_observer)
{
    if (!use_observer)
        return 2.0 / (lambda2 + kappa);
    return largest_circle(lambda2, kappa, gain);
}

static double auxiliary_bound(double k_eps, double k_s)
{
    if (k_s <= k_eps)
        return INFINITY;
    return log((k_s + k_eps) / (k_s - k_eps)) / k_eps;
}

/* sample_period_terms + largest_sample_period: the smallest term and its label */
static void take_term(double h, const char *label, double *best, char *best_label)
{
    if (h < *best) {
        *best = h;
        snprintf(best_label, LABEL_SIZE, "%s", label);
    }
}

static double largest_sample_period(const Parameters *p, char *label)
{
    double best = INFINITY, kappa = p->gain_lambda1 * p->gain_k_tanh;
    const char *channels[2] = {"v", "w"};
    double cs[2], gains[2];
    char text[LABEL_SIZE];
    int j;
    snprintf(label, LABEL_SIZE, "none");
    if (strcmp(p->law, "baseline") == 0) {
        take_term(2.0 / p->baseline_k_p, "computed-torque velocity loop, 2/k_p", &best, label);
        return best;
    }
    cs[0] = p->gain_c_v;
    cs[1] = p->gain_c_w;
    gains[0] = p->observer_gain_v;
    gains[1] = p->observer_gain_w;
    for (j = 0; j < 2; j++) {
        snprintf(text, sizeof text, "reaching term and observer, channel %s (circle criterion)", channels[j]);
        take_term(reaching_bound(p->gain_lambda2, kappa, gains[j], p->switch_observer), text, &best, label);
        snprintf(text, sizeof text, "integral weight c_%s, 2/c", channels[j]);
        take_term(2.0 / cs[j], text, &best, label);
        snprintf(text, sizeof text, "integrators held under saturation, channel %s, 2/(c + lambda2 + lambda1 k)",
                 channels[j]);
        take_term(2.0 / (cs[j] + p->gain_lambda2 + kappa), text, &best, label);
    }
    if (p->switch_aux)
        take_term(auxiliary_bound(p->aux_k_eps, p->aux_k_s),
                  "auxiliary system in saturation, ln((K_s + K_eps)/(K_s - K_eps))/K_eps", &best, label);
    if (strcmp(p->law, "damped") == 0)
        take_term(1.0 / p->limit_speed_rate, "speed limiter, 1/limit.speed_rate", &best, label);
    return best;
}

typedef struct {
    double v_max, w_max, a_v, a_w, g_v, g_w;
} DivergenceScale;

static void divergence_limits(const DivergenceScale *d, const NominalModel *model, double tau_max, double v0,
                              double w0, double *v_lim, double *w_lim, double *tau)
{
    double a_v, a_w;
    *v_lim = SPEED_FACTOR * py_max(d->v_max, fabs(v0));
    *w_lim = SPEED_FACTOR * py_max(d->w_max, fabs(w0));
    a_v = d->a_v + d->g_v * (*v_lim + d->v_max);
    a_w = d->a_w + d->g_w * (*w_lim + d->w_max);
    *tau = model->m_half_r * a_v + model->ib_half_r * a_w + model->f_over_r * (*v_lim + model->b * *w_lim) + tau_max;
}

static void step_warning(double h, double bound, const char *label, char *why, size_t n)
{
    snprintf(why, n, "communication step h = %.6g s exceeds %.6g s, the largest sample period these gains "
             "tolerate under the torque limit (set by the %s; docs/derivation.md, 'The largest sample "
             "period'): the loop may diverge. Use a step <= %.6g s, or gains made for this step: "
             "`wmr-cosim tune --step %.6g`", h, bound, label, bound, h);
}

static void divergence_reason(double t, const char *what, double value, double limit, int has_h, double h,
                              double bound, char *why, size_t n)
{
    char cause[320];
    if (has_h && h > bound)
        snprintf(cause, sizeof cause, "the communication step h = %.6g s exceeds the largest sample period %.6g s "
                 "(use a smaller step, or `wmr-cosim tune --step %.6g`)", h, bound, h);
    else
        snprintf(cause, sizeof cause, "the plant does not follow the command (wiring, units, tau_applied, or a "
                 "robot far from the controller's model), or gains outside the checked conditions");
    snprintf(why, n, "the loop has diverged at t = %.6g s: %s = %.6g beyond %.6g; likely cause: %s", t, what,
             value, limit, cause);
}

/* -------------------------------------------------------------------- sampled.py */

struct ModelConstants {
    int paper;  /* law: ISMCController (1: 'damped' or 'paper') or KanayamaController (0) */
    int hybrid; /* law = 'damped': filter rates, hysteresis heading, speed limiter */
    Trajectory trajectory; /* kind KIND_INPUT: the reference comes from the inputs */
    double join_max;       /* the join's and the start-up lead's bounds: the damped law's, on a trajectory it */
    double lead_max;       /* reads itself; else 0 */
    double reference_bounds[N_REFERENCE_CONDITIONS]; /* SampleCheck.bounds */
    NominalModel model;
    double tau_max;
    /* ISMCController */
    double k1, k2, k3, beta1, beta2, hysteresis, bumpless_rate, v_max, speed_rate, speed_band;
    double sigma1, sigma2, sigma3, c_v, c_w, lambda1, lambda2, k_tanh, gain_v, gain_w, estimate_limit, k_eps, k_s;
    int use_observer, use_aux, anti_windup, applied_from_model;
    /* KanayamaController */
    double k_x, k_y, k_theta, k_p;
    /* step_bound.py */
    double step_max;
    char step_label[LABEL_SIZE];
    DivergenceScale divergence;
};

ModelStatus model_build(const Parameters *p, ModelConstants **constants, char *why, size_t n)
{
    Problem problem = {MODEL_OK, NULL, 0};
    ModelConstants *c = calloc(1, sizeof *c);
    problem.why = why;
    problem.n = n;
    if (c == NULL) {
        snprintf(why, n, "out of memory");
        return MODEL_ERROR;
    }
    if (strcmp(p->trajectory_kind, "input") == 0)
        c->trajectory.kind = KIND_INPUT;
    else
        from_parameters(&c->trajectory, p, &problem);
    if (problem.status != MODEL_OK) {
        model_free(c);
        return MODEL_ERROR;
    }
    c->model = nominal_model(p->model_mass, p->model_inertia, p->model_wheel_radius, p->model_half_track,
                             p->model_wheel_friction);
    c->tau_max = p->limit_tau_max;
    c->paper = strcmp(p->law, "baseline") != 0;
    c->hybrid = strcmp(p->law, "damped") == 0;
    c->join_max = c->hybrid && c->trajectory.kind != KIND_INPUT ? p->start_join_max : 0.0;
    c->lead_max = c->hybrid && c->trajectory.kind != KIND_INPUT ? p->start_lead_max : 0.0;
    /* parameters.kinematic_gains: each law its own gains, the paper's law with unit filter rates */
    c->k1 = c->hybrid ? p->damped_k1 : p->paper_k1;
    c->k2 = c->hybrid ? p->damped_k2 : p->paper_k2;
    c->k3 = c->hybrid ? p->damped_k3 : p->paper_k3;
    c->beta1 = c->hybrid ? p->damped_beta1 : 1.0;
    c->beta2 = c->hybrid ? p->damped_beta2 : 1.0;
    c->hysteresis = p->heading_hysteresis;
    c->bumpless_rate = p->heading_bumpless_rate;
    c->v_max = p->limit_v_max;
    c->speed_rate = p->limit_speed_rate;
    c->speed_band = p->limit_speed_band;
    filter_sigmas(c->k1, c->k2, c->k3, c->beta1, c->beta2, &c->sigma1, &c->sigma2, &c->sigma3);
    c->c_v = p->gain_c_v;
    c->c_w = p->gain_c_w;
    c->lambda1 = p->gain_lambda1;
    c->lambda2 = p->gain_lambda2;
    c->k_tanh = p->gain_k_tanh;
    c->gain_v = p->observer_gain_v;
    c->gain_w = p->observer_gain_w;
    c->estimate_limit = p->observer_limit;
    c->k_eps = p->aux_k_eps;
    c->k_s = p->aux_k_s;
    c->use_observer = p->switch_observer;
    c->use_aux = p->switch_aux;
    c->applied_from_model = strcmp(p->aux_applied_torque, "model") == 0;
    c->reference_bounds[0] = p->limit_v_max;
    c->reference_bounds[1] = p->limit_v_min;
    c->reference_bounds[2] = p->limit_w_max;
    c->reference_bounds[3] = p->limit_a_v;
    c->reference_bounds[4] = p->limit_a_w;
    c->anti_windup = p->switch_anti_windup;
    c->k_x = p->baseline_k_x;
    c->k_y = p->baseline_k_y;
    c->k_theta = p->baseline_k_theta;
    c->k_p = p->baseline_k_p;
    c->step_max = largest_sample_period(p, c->step_label);
    c->divergence.v_max = p->limit_v_max;
    c->divergence.w_max = p->limit_w_max;
    c->divergence.a_v = p->limit_a_v;
    c->divergence.a_w = p->limit_a_w;
    if (c->paper) {
        double kappa = p->gain_lambda1 * p->gain_k_tanh;
        c->divergence.g_v = p->gain_c_v + p->gain_lambda2 + kappa;
        c->divergence.g_w = p->gain_c_w + p->gain_lambda2 + kappa;
    } else {
        c->divergence.g_v = c->divergence.g_w = p->baseline_k_p;
    }
    *constants = c;
    return MODEL_OK;
}

void model_free(ModelConstants *c)
{
    if (c == NULL)
        return;
    free_trajectory(&c->trajectory);
    free(c);
}

void model_reset(const ModelConstants *c, ModelState *s, double time)
{
    (void)time;
    memset(s, 0, sizeof *s); /* t_prev = None, every output 0.0, saturated False, the ISMC states 0 */
    s->out.step_max = c->step_max;
}

static void ismc_advance(const ModelConstants *c, ModelState *s, double dt, double tau_applied_r,
                         double tau_applied_l)
{
    double u1 = s->held_u1, u2 = s->held_u2;
    if (dt != s->dt) {
        s->dt = dt;
        s->aux_decay = exp(-c->k_eps * dt);
        s->decay1 = exp(-c->beta1 * dt);
        s->decay2 = exp(-c->beta2 * dt);
    }
    s->phi1 = filter_step(s->phi1, u1, s->decay1);
    s->phi2 = filter_step(s->phi2, u2, s->decay2);
    if (c->hybrid)
        offset_step(&s->out.off_w, &s->off_w_dot, c->bumpless_rate, dt);
    if (!(c->anti_windup && s->out.saturated)) {
        s->int_v += dt * s->out.ev;
        s->int_w += dt * s->out.ew;
        if (c->use_observer) {
            double rate_r, rate_l;
            observer_rate(s->out.s_v, s->out.s_w, c->gain_v, c->gain_w, &c->model, &rate_r, &rate_l);
            s->out.tauhat_r += dt * rate_r;
            s->out.tauhat_l += dt * rate_l;
            if (c->hybrid) {
                s->out.tauhat_r = saturate(s->out.tauhat_r, c->estimate_limit);
                s->out.tauhat_l = saturate(s->out.tauhat_l, c->estimate_limit);
            }
        }
    }
    if (c->use_aux) {
        if (c->applied_from_model) { /* what the actuators applied, if they saturate at limit.tau_max */
            tau_applied_r = saturate(s->out.tau_r, c->tau_max);
            tau_applied_l = saturate(s->out.tau_l, c->tau_max);
        }
        auxiliary_step(&s->out.eps_v, &s->out.eps_w, tau_applied_r, tau_applied_l, s->out.tau_r, s->out.tau_l,
                       c->k_eps, s->aux_decay, &c->model);
    }
}

static KinematicLaw ismc_kinematic(const ModelConstants *c, const ModelState *s, double xe, double ye, double th_h,
                                   double v, double w, double vd, double wd, double vd_dot, double wd_dot)
{
    return kinematic_law_rates(xe, ye, th_h, v, w, vd, wd, vd_dot, wd_dot, s->phi1, s->phi2, c->sigma1, c->sigma2,
                               c->sigma3, c->beta1, c->beta2);
}

static void ismc_law(const ModelConstants *c, ModelState *s, double xe, double ye, double the, double v, double w,
                     double vd, double wd, double vd_dot, double wd_dot)
{
    double th_c = (!s->has_prev || !c->hybrid) ? the : continued_heading(the, s->out.th_h);
    double th_h = c->hybrid ? hysteresis_jump(th_c, c->hysteresis) : th_c;
    KinematicLaw k = ismc_kinematic(c, s, xe, ye, th_h, v, w, vd, wd, vd_dot, wd_dot);
    double ev, ew, s_v, s_w, aux_v, aux_w, a_v, a_w, tau_r, tau_l;
    if (th_h != th_c) {
        /* bumpless transfer: the offset takes up the jump of w_r and w_r', so the command stays continuous */
        KinematicLaw before = ismc_kinematic(c, s, xe, ye, th_c, v, w, vd, wd, vd_dot, wd_dot);
        s->out.off_w += before.wr - k.wr;
        s->off_w_dot += before.wr_dot - k.wr_dot;
    }
    k.wr_dot += s->off_w_dot;
    ev = v - k.vr;
    ew = w - (k.wr + s->out.off_w);
    if (!s->has_prev) {
        s->e0_v = ev;
        s->e0_w = ew;
    }
    s_v = sliding_variable(ev, s->e0_v, s->int_v, c->c_v);
    s_w = sliding_variable(ew, s->e0_w, s->int_w, c->c_w);
    aux_v = c->use_aux ? c->k_s * s->out.eps_v : 0.0;
    aux_w = c->use_aux ? c->k_s * s->out.eps_w : 0.0;
    commanded_acceleration(ev, ew, s_v, s_w, k.vr_dot, k.wr_dot, aux_v, aux_w, c->c_v, c->c_w, c->lambda1,
                           c->lambda2, c->k_tanh, &a_v, &a_w);
    if (c->hybrid)
        a_v = speed_limited(a_v, v, c->v_max, c->speed_rate);
    torque_for_acceleration(a_v, a_w, v, w, s->out.tauhat_r, s->out.tauhat_l, &c->model, &tau_r, &tau_l);
    s->out.saturated = fabs(tau_r) > c->tau_max || fabs(tau_l) > c->tau_max;
    if (c->hybrid && s->out.saturated) {
        /* blended in over the speed band so that the command stays continuous in v, and as the reference
           comes to rest (|v_d| < STOPPED_SPEED): at a stop holding the place comes before turning */
        double weight = py_min(1.0, py_max(py_max(0.0, (fabs(v) - c->v_max + c->speed_band) / c->speed_band),
                                           1.0 - fabs(vd) / STOPPED_SPEED));
        double first_r, first_l;
        linear_first(tau_r, tau_l, c->tau_max, &first_r, &first_l);
        tau_r = tau_r + weight * (first_r - tau_r);
        tau_l = tau_l + weight * (first_l - tau_l);
    }
    s->out.tau_r = tau_r;
    s->out.tau_l = tau_l;
    s->out.vr = k.vr;
    s->out.wr = k.wr;
    s->out.ev = ev;
    s->out.ew = ew;
    s->out.s_v = s_v;
    s->out.s_w = s_w;
    s->out.th_h = th_h;
    s->out.lyapunov = lyapunov(xe, ye, th_h, s->phi1, s->phi2, c->k1, c->k2, c->k3);
    s->held_u1 = k.u1;
    s->held_u2 = k.u2;
}

static void kanayama_law(const ModelConstants *c, ModelState *s, double xe, double ye, double the, double v,
                         double w, double vd, double wd, double vd_dot, double wd_dot)
{
    double dxe, dye, dthe, cs, sn, lateral, vr, wr, vr_dot, wr_dot, ev, ew, tau_r, tau_l, f_r, f_l;
    error_rates(xe, ye, the, v, w, vd, wd, &dxe, &dye, &dthe);
    cs = cos(the);
    sn = sin(the);
    lateral = c->k_y * ye + c->k_theta * sn;
    vr = vd * cs + c->k_x * xe;
    wr = wd + vd * lateral;
    vr_dot = vd_dot * cs - vd * sn * dthe + c->k_x * dxe;
    wr_dot = wd_dot + vd_dot * lateral + vd * (c->k_y * dye + c->k_theta * cs * dthe);
    ev = v - vr;
    ew = w - wr;
    torque(&c->model, vr_dot - c->k_p * ev, wr_dot - c->k_p * ew, &tau_r, &tau_l);
    friction(&c->model, v, w, &f_r, &f_l);
    s->out.tau_r = tau_r + f_r;
    s->out.tau_l = tau_l + f_l;
    s->out.vr = vr;
    s->out.wr = wr;
    s->out.ev = ev;
    s->out.ew = ew;
}

/* SampledController._reference_input: the reference inputs, v_d >= 0 (finite: the glue refuses others),
   checked against (25) of the law's gains (the baseline has none); 0 with MODEL_ERROR in problem for a
   refusal, MODEL_WARNING for an excursion */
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
    if (c->paper && check_sample(c->reference_bounds, c->sigma1, c->sigma2, c->sigma3, c->beta1, c->beta2, t,
                                 u->v_d, u->w_d, u->v_d_dot, u->w_d_dot, &s->excursions, problem->why, problem->n))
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

/* SampledController.sample: advance over [t_prev, t] with the held signals, then the law at t.
   The inputs are finite (the glue refuses others). */
static ModelStatus sample(const ModelConstants *c, ModelState *s, double t, const Inputs *u, char *why, size_t n)
{
    Problem problem = {MODEL_OK, NULL, 0};
    Reference ref, path;
    double xe, ye, the, dt = 0.0, tau;
    char step_message[512]; /* the step-bound warning, reported with the reference's if both */
    step_message[0] = '\0';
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
            step_warning(dt, s->out.step_max, c->step_label, step_message, sizeof step_message);
        }
        if (c->paper)
            ismc_advance(c, s, dt, u->tau_applied_r, u->tau_applied_l);
    } else {
        divergence_limits(&c->divergence, &c->model, c->tau_max, u->v, u->w, &s->v_div, &s->w_div, &s->tau_div);
        s->t_start = t;
        if (c->join_max != 0.0) {
            join_plan(&c->trajectory, t, u->x, u->y, u->theta, u->v, u->w, c->join_max, c->model.m_half_r,
                      c->model.ib_half_r, c->tau_max, c->v_max, s->join, &problem);
            if (problem.status != MODEL_OK)
                return problem.status;
        }
        if (c->lead_max != 0.0 && s->join[JOIN_DURATION] == 0.0) {
            s->lead = start_lead(&c->trajectory, t, u->x, u->y, u->theta, c->lead_max, &problem);
            if (problem.status != MODEL_OK)
                return problem.status;
        }
    }
    if (c->trajectory.kind == KIND_INPUT) {
        if (!reference_input(c, s, t, u, &ref, &problem))
            return problem.status;
        path = ref;
    } else {
        /* a reference that stands still keeps the heading it had (trajectories.py): the previous theta_d */
        double t_read = sample_time(&c->trajectory, t, s->has_prev, s->t_prev), since_start = t - s->t_start;
        /* the law tracks the path, or at the start a planned join or the path read ahead */
        trajectory_sample(&c->trajectory, t_read, s->has_prev, s->out.thd, &path, &problem);
        ref = path;
        if (problem.status == MODEL_OK && since_start < s->join[JOIN_DURATION])
            join_sample(s->join, since_start, &ref);
        else if (problem.status == MODEL_OK && s->lead != 0.0 && since_start < lead_merge_time(s->lead))
            read_ahead(&c->trajectory, t_read, since_start, s->lead, s->has_prev, s->out.thd, &ref, &problem);
        if (problem.status != MODEL_OK)
            return problem.status;
    }
    tracking_error(ref.xd, ref.yd, ref.thd, u->x, u->y, u->theta, &xe, &ye, &the);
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
    s->out.the = the;
    s->out.saturated = 0; /* the law may set it from the command before it reshapes it (damped law) */
    if (c->paper)
        ismc_law(c, s, xe, ye, the, u->v, u->w, ref.vd, ref.wd, ref.vd_dot, ref.wd_dot);
    else
        kanayama_law(c, s, xe, ye, the, u->v, u->w, ref.vd, ref.wd, ref.vd_dot, ref.wd_dot);
    s->out.saturated = s->out.saturated || fabs(s->out.tau_r) > c->tau_max || fabs(s->out.tau_l) > c->tau_max;
    /* SampledController._check_divergence */
    tau = py_max(fabs(s->out.tau_r), fabs(s->out.tau_l));
    if (!(fabs(u->v) <= s->v_div && fabs(u->w) <= s->w_div && tau <= s->tau_div)) {
        if (!(fabs(u->v) <= s->v_div))
            divergence_reason(t, "|velocity.v| (m/s)", fabs(u->v), s->v_div, s->has_prev, dt, s->out.step_max, why, n);
        else if (!(fabs(u->w) <= s->w_div))
            divergence_reason(t, "|velocity.w| (rad/s)", fabs(u->w), s->w_div, s->has_prev, dt, s->out.step_max, why,
                              n);
        else
            divergence_reason(t, "commanded |tau| (N.m)", tau, s->tau_div, s->has_prev, dt, s->out.step_max, why, n);
        return MODEL_DISCARD;
    }
    s->t_prev = t;
    s->has_prev = 1;
    if (step_message[0] != '\0') { /* Python logs the two as two warnings, in this order */
        if (problem.status == MODEL_WARNING) {
            char reference_message[512];
            snprintf(reference_message, sizeof reference_message, "%s", why);
            snprintf(why, n, "%s; %s", step_message, reference_message);
        } else {
            snprintf(why, n, "%s", step_message);
        }
        return MODEL_WARNING;
    }
    return problem.status; /* MODEL_OK, or MODEL_WARNING from the reference check */
}

/* ------------------------------------------------------ fmu_src/python/controller_fmu.py */

ModelStatus model_start(const ModelConstants *c, ModelState *s, double start_time, const Inputs *u, char *why,
                        size_t n)
{
    /* a failure of the first sample is a bad parameter set or input: fmi2Error, not a discarded step */
    ModelStatus status = sample(c, s, start_time, u, why, n);
    return status == MODEL_OK || status == MODEL_WARNING ? status : MODEL_ERROR;
}

ModelStatus model_step(const ModelConstants *c, ModelState *s, double t, double h, const Inputs *u, char *why,
                       size_t n)
{
    return sample(c, s, t + h, u, why, n);
}

void model_outputs(const ModelConstants *c, const ModelState *s, Outputs *y)
{
    (void)c;
    *y = s->out;
}
