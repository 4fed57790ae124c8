/* WMRController: the C twin of controller/, function for function and in the same order of
   operations, so that both compute bit-identical results (compiled with -ffp-contract=off, the
   same libm). The sections follow the Python modules: kinematic.py, dynamic.py,
   nominal_model.py, hybrid_heading.py, trajectories.py, sampled.py (bspline.py's twin is src/bspline.c); the
   equations are at the top of each of them.
   Python's ``a % b``, ``math.hypot``, ``min`` and ``max`` are spelled out (py_mod, py_hypot, py_min, py_max):
   CPython computes them itself, not by the libm call of the same name. No FMI call here: fmi2Functions.c is the glue. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bspline.h"
#include "model.h"

typedef struct {
    ModelStatus status;
    char *why;
    size_t n;
} Problem;

#define REFUSE(problem, code, ...) \
    (snprintf((problem)->why, (problem)->n, __VA_ARGS__), (problem)->status = (code))

/* ------------------------------------------------------------------ kinematic.py */

#define PI 3.141592653589793
#define TWO_PI (2.0 * PI)

/* Python's float modulo: the sign of the divisor */
static double py_mod(double a, double b)
{
    double mod = fmod(a, b);
    if (mod != 0.0) {
        if ((b < 0.0) != (mod < 0.0))
            mod += b;
    } else {
        mod = copysign(0.0, b);
    }
    return mod;
}

static double wrap_angle(double angle)
{
    angle = py_mod(angle, TWO_PI);
    return angle > PI ? angle - TWO_PI : angle;
}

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

static double bounded(double x, double limit)
{
    return py_max(-limit, py_min(limit, x));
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

/* --------------------------------------------------------------- trajectories.py */

#define STOPPED_SPEED 1e-3 /* m/s: slower than this, theta_d is undefined */
#define MAX_SAMPLES 1000000 /* of a CSV trajectory; Python has no limit */
#define MAX_LINE 4096       /* characters of a CSV line; Python's csv module allows 131072 per field */

typedef struct {
    double xd, yd, thd, vd, wd, vd_dot, wd_dot;
} Reference;

/* math.hypot(x, y) of CPython 3.11 (Modules/mathmodule.c, vector_norm for two finite values):
   exact squares by Veltkamp splitting, compensated sums, one correction step; correctly
   rounded, which libm's hypot is not. */
static double py_hypot(double x, double y)
{
    const double T27 = 134217729.0; /* 2**27 + 1 */
    double values[2], max, scale, csum = 1.0, frac1 = 0.0, frac2 = 0.0, frac3 = 0.0, h, oldcsum, t, hi, lo, v;
    int max_e, i;
    values[0] = fabs(x);
    values[1] = fabs(y);
    max = values[1] > values[0] ? values[1] : values[0];
    if (isinf(max))
        return max;
    if (isnan(values[0]) || isnan(values[1]))
        return NAN;
    if (max == 0.0)
        return max;
    frexp(max, &max_e);
    if (max_e < -1023) { /* subnormal: ldexp(1.0, -max_e) would overflow */
        for (i = 0; i < 2; i++) {
            v = values[i] / max;
            v = v * v;
            oldcsum = csum;
            csum += v;
            frac1 += (oldcsum - csum) + v;
        }
        return max * sqrt(csum - 1.0 + frac1);
    }
    scale = ldexp(1.0, -max_e);
    for (i = 0; i < 2; i++) {
        v = values[i] * scale;
        t = v * T27;
        hi = t - (t - v);
        lo = v - hi;
        v = hi * hi;
        oldcsum = csum;
        csum += v;
        frac1 += (oldcsum - csum) + v;
        v = 2.0 * hi * lo;
        oldcsum = csum;
        csum += v;
        frac2 += (oldcsum - csum) + v;
        frac3 += lo * lo;
    }
    h = sqrt(csum - 1.0 + (frac1 + frac2 + frac3));
    t = h * T27;
    hi = t - (t - h);
    lo = h - hi;
    v = -hi * hi;
    oldcsum = csum;
    csum += v;
    frac1 += (oldcsum - csum) + v;
    v = -2.0 * hi * lo;
    oldcsum = csum;
    csum += v;
    frac2 += (oldcsum - csum) + v;
    v = -lo * lo;
    oldcsum = csum;
    csum += v;
    frac3 += (oldcsum - csum) + v;
    v = csum - 1.0 + (frac1 + frac2 + frac3);
    return (h + v / (2.0 * h)) / scale;
}

static void unicycle_reference(double x, double y, double dx, double dy, double ddx, double ddy, double dddx,
                               double dddy, Reference *r, Problem *problem)
{
    double vd = py_hypot(dx, dy);
    if (vd < STOPPED_SPEED) {
        REFUSE(problem, MODEL_DISCARD, "the reference trajectory stops (speed %.3g m/s): theta_d is undefined", vd);
        return;
    }
    r->wd = (dx * ddy - dy * ddx) / (vd * vd);
    r->vd_dot = (dx * ddx + dy * ddy) / vd;
    r->wd_dot = (dx * dddy - dy * dddx) / (vd * vd) - 2.0 * r->wd * r->vd_dot / vd;
    r->xd = x;
    r->yd = y;
    r->thd = atan2(dy, dx);
    r->vd = vd;
}

typedef enum { KIND_CIRCLE, KIND_FIGURE_EIGHT, KIND_LINE, KIND_CSV } TrajectoryKind;

#define STOP_CHECKS_PER_INTERVAL 16 /* speed checked this often per knot interval of a fitted trajectory */

typedef struct {
    TrajectoryKind kind;
    double x0, y0, radius, rate, phase; /* Circle, FigureEight */
    double dx, dy;                      /* Line */
    double t_start, t_end, t0, h;       /* Sampled */
    size_t intervals;
    double *x, *y;                      /* Sampled: the fit's pieces (bspline.h) */
} Trajectory;

static void circle_sample(const Trajectory *c, double t, Reference *ref, Problem *problem)
{
    double u = c->rate * t + c->phase;
    double cu = cos(u), s = sin(u);
    double r = c->radius, w = c->rate;
    double r1 = r * w, r2 = r * w * w, r3 = r * w * w * w;
    unicycle_reference(c->x0 + r * cu, c->y0 + r * s, -r1 * s, r1 * cu, -r2 * cu, -r2 * s, r3 * s, -r3 * cu, ref,
                       problem);
}

static void figure_eight_sample(const Trajectory *c, double t, Reference *ref, Problem *problem)
{
    double u = c->rate * t + c->phase;
    double r = c->radius, w = c->rate;
    double s1 = sin(u), c1 = cos(u), s2 = sin(2.0 * u), c2 = cos(2.0 * u);
    unicycle_reference(c->x0 + r * s1, c->y0 + 0.5 * r * s2,
                       r * w * c1, r * w * c2,
                       -r * w * w * s1, -2.0 * r * w * w * s2,
                       -r * w * w * w * c1, -4.0 * r * w * w * w * c2, ref, problem);
}

static void line_sample(const Trajectory *l, double t, Reference *ref, Problem *problem)
{
    unicycle_reference(l->x0 + l->dx * t, l->y0 + l->dy * t, l->dx, l->dy, 0.0, 0.0, 0.0, 0.0, ref, problem);
}

/* Sampled.__init__: at least 4 samples, strictly increasing t, the fit, and no stop of the fit */
static void sampled_trajectory(Trajectory *tr, const double *ts, const double *xs, const double *ys, size_t count,
                               double time_scale, const char *source, Problem *problem)
{
    size_t i, checks, k;
    char reason[512]; /* the glue's message buffer is as long */
    const double *columns[2];
    double *pieces[2];
    tr->kind = KIND_CSV;
    if (count < 4) {
        REFUSE(problem, MODEL_ERROR, "%s: a trajectory needs at least 4 samples of (t, x, y), got %lu", source,
               (unsigned long)count);
        return;
    }
    for (i = 1; i < count; i++) {
        if (!(ts[i] > ts[i - 1])) {
            REFUSE(problem, MODEL_ERROR, "%s: time must increase strictly, but sample %lu has t = %.17g after "
                   "t = %.17g", source, (unsigned long)i, ts[i], ts[i - 1]);
            return;
        }
    }
    tr->t_start = ts[0];
    tr->t_end = ts[count - 1];
    columns[0] = xs;
    columns[1] = ys;
    if (!bspline_fit(ts, count, columns, 2, time_scale, &tr->t0, &tr->h, &tr->intervals, pieces, reason,
                     sizeof reason)) {
        REFUSE(problem, MODEL_ERROR, "%s: %s", source, reason);
        return;
    }
    tr->x = pieces[0]; /* owned by the trajectory from here on */
    tr->y = pieces[1];
    checks = STOP_CHECKS_PER_INTERVAL * tr->intervals;
    for (k = 0; k <= checks; k++) {
        double t = tr->t_start + (tr->t_end - tr->t_start) * (double)k / (double)checks, dx[4], dy[4], speed;
        bspline_evaluate(tr->x, tr->intervals, tr->t0, tr->h, t, dx);
        bspline_evaluate(tr->y, tr->intervals, tr->t0, tr->h, t, dy);
        speed = py_hypot(dx[1], dy[1]);
        if (speed < STOPPED_SPEED) {
            REFUSE(problem, MODEL_ERROR, "%s: the fitted trajectory stops near t = %.6g s (speed %.3g m/s): theta_d "
                   "is undefined where the speed is zero", source, t, speed);
            return;
        }
    }
}

static void sampled_sample(const Trajectory *tr, double t, Reference *ref, Problem *problem)
{
    double x[4], y[4];
    if (!(tr->t_start <= t && t <= tr->t_end)) {
        REFUSE(problem, MODEL_DISCARD, "t = %.17g s is outside the trajectory samples [%.17g, %.17g] s", t,
               tr->t_start, tr->t_end);
        return;
    }
    bspline_evaluate(tr->x, tr->intervals, tr->t0, tr->h, t, x);
    bspline_evaluate(tr->y, tr->intervals, tr->t0, tr->h, t, y);
    unicycle_reference(x[0], y[0], x[1], y[1], x[2], y[2], x[3], y[3], ref, problem);
}

/* One number of a CSV cell as Python's float() reads it, finite (Python also takes nan and inf;
   a trajectory cannot use them). 0 if the cell is not such a number. */
static int parse_number(const char *cell, size_t len, double *value)
{
    char text[MAX_LINE + 1], *end;
    while (len > 0 && (*cell == ' ' || *cell == '\t' || *cell == '\v' || *cell == '\f' || *cell == '\r')) {
        cell++;
        len--;
    }
    while (len > 0 && (cell[len - 1] == ' ' || cell[len - 1] == '\t' || cell[len - 1] == '\v'
                       || cell[len - 1] == '\f' || cell[len - 1] == '\r'))
        len--;
    if (len == 0 || len > MAX_LINE || memchr(cell, 'x', len) != NULL || memchr(cell, 'X', len) != NULL)
        return 0; /* strtod reads hexadecimal, Python's float() does not */
    memcpy(text, cell, len);
    text[len] = '\0';
    *value = strtod(text, &end);
    return *end == '\0' && isfinite(*value);
}

/* Append a sample, growing the arrays; 0 if out of memory. */
static int append(double **ts, double **xs, double **ys, size_t *count, size_t *capacity, const double row[3])
{
    if (*count == *capacity) {
        size_t grown = *capacity ? 2 * *capacity : 64;
        double *t2 = realloc(*ts, grown * sizeof(double));
        if (t2 != NULL)
            *ts = t2;
        {
            double *x2 = t2 ? realloc(*xs, grown * sizeof(double)) : NULL;
            if (x2 != NULL)
                *xs = x2;
            {
                double *y2 = x2 ? realloc(*ys, grown * sizeof(double)) : NULL;
                if (y2 == NULL)
                    return 0;
                *ys = y2;
            }
        }
        *capacity = grown;
    }
    (*ts)[*count] = row[0];
    (*xs)[*count] = row[1];
    (*ys)[*count] = row[2];
    (*count)++;
    return 1;
}

/* Read one line (without its newline) into line[MAX_LINE + 1]; returns its length, -1 at end of
   file, -2 if it is longer than MAX_LINE, -3 if it holds a NUL byte. */
static long read_line(FILE *f, char *line)
{
    long len = 0;
    int c, nul = 0;
    while ((c = getc(f)) != EOF && c != '\n') {
        if (c == '\0')
            nul = 1;
        if (len < MAX_LINE)
            line[len] = (char)c;
        len++;
    }
    if (c == EOF && len == 0)
        return -1;
    if (nul)
        return -3;
    if (len > MAX_LINE)
        return -2;
    line[len] = '\0';
    return len;
}

static void read_csv(Trajectory *tr, const char *path, double time_scale, Problem *problem)
{
    double *ts = NULL, *xs = NULL, *ys = NULL;
    size_t count = 0, capacity = 0;
    unsigned long row_number = 0;
    char line[MAX_LINE + 1];
    long len;
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        REFUSE(problem, MODEL_ERROR, "trajectory.file = '%s' cannot be read (a relative path is relative to the "
               "host's working directory)", path);
        return;
    }
    while (problem->status == MODEL_OK && (len = read_line(f, line)) != -1) {
        const char *cell = line, *comma;
        double row[3];
        int k, numbers = 1;
        row_number++;
        if (len == -2 || len == -3) {
            REFUSE(problem, MODEL_ERROR, "%s:%lu: %s", path, row_number,
                   len == -2 ? "line longer than 4096 characters" : "NUL byte: not a text file");
            break;
        }
        if (len > 0 && line[len - 1] == '\r')
            line[--len] = '\0';
        if (len == 0)
            continue; /* an empty row */
        {
            const char *p = line;
            while (*p == ' ' || *p == '\t' || *p == '\v' || *p == '\f' || *p == '\r')
                p++;
            if (*p == '#')
                continue; /* a comment */
        }
        for (k = 0; k < 3 && numbers; k++) {
            if (cell == NULL) {
                numbers = 0;
                break;
            }
            comma = strchr(cell, ',');
            numbers = parse_number(cell, comma ? (size_t)(comma - cell) : strlen(cell), &row[k]);
            cell = comma ? comma + 1 : NULL;
        }
        if (!numbers) {
            if (row_number == 1)
                continue; /* header */
            REFUSE(problem, MODEL_ERROR, "%s:%lu: expected three finite numbers t, x, y, got '%.80s'", path,
                   row_number, line);
        } else if (count >= MAX_SAMPLES) {
            REFUSE(problem, MODEL_ERROR, "%s:%lu: more than %d samples", path, row_number, MAX_SAMPLES);
        } else if (!append(&ts, &xs, &ys, &count, &capacity, row)) {
            REFUSE(problem, MODEL_ERROR, "%s:%lu: out of memory", path, row_number);
        }
    }
    if (problem->status == MODEL_OK && ferror(f))
        REFUSE(problem, MODEL_ERROR, "cannot read trajectory file '%s'", path);
    fclose(f);
    if (problem->status == MODEL_OK)
        sampled_trajectory(tr, ts, xs, ys, count, time_scale, path, problem);
    free(ts);
    free(xs);
    free(ys);
}

static void free_trajectory(Trajectory *tr)
{
    free(tr->x);
    free(tr->y);
}

static void from_parameters(Trajectory *tr, const Parameters *p, Problem *problem)
{
    const char *kind = p->trajectory_kind;
    memset(tr, 0, sizeof *tr);
    if (strcmp(kind, "circle") == 0 || strcmp(kind, "figure-eight") == 0) {
        tr->kind = strcmp(kind, "circle") == 0 ? KIND_CIRCLE : KIND_FIGURE_EIGHT;
        if (p->trajectory_rate == 0.0) {
            REFUSE(problem, MODEL_ERROR, "trajectory.rate must be non-zero for a %s: the reference would stand still",
                   tr->kind == KIND_CIRCLE ? "Circle" : "FigureEight");
            return;
        }
        tr->x0 = p->trajectory_x0;
        tr->y0 = p->trajectory_y0;
        tr->radius = p->trajectory_radius;
        tr->rate = p->trajectory_rate;
        tr->phase = p->trajectory_phase;
    } else if (strcmp(kind, "line") == 0) {
        tr->kind = KIND_LINE;
        tr->x0 = p->trajectory_x0;
        tr->y0 = p->trajectory_y0;
        tr->dx = p->trajectory_speed * cos(p->trajectory_heading);
        tr->dy = p->trajectory_speed * sin(p->trajectory_heading);
    } else if (strcmp(kind, "csv") == 0) {
        if (p->trajectory_file[0] == '\0') {
            REFUSE(problem, MODEL_ERROR, "trajectory.kind = 'csv' needs trajectory.file, the path of a CSV of t, x, y");
            return;
        }
        read_csv(tr, p->trajectory_file, p->trajectory_fit_time_scale, problem);
    } else {
        REFUSE(problem, MODEL_ERROR, "unknown trajectory.kind '%.64s'", kind);
    }
}

static void trajectory_sample(const Trajectory *tr, double t, Reference *ref, Problem *problem)
{
    switch (tr->kind) {
    case KIND_CIRCLE: circle_sample(tr, t, ref, problem); break;
    case KIND_FIGURE_EIGHT: figure_eight_sample(tr, t, ref, problem); break;
    case KIND_LINE: line_sample(tr, t, ref, problem); break;
    case KIND_CSV: sampled_sample(tr, t, ref, problem); break;
    }
}

/* -------------------------------------------------------------------- sampled.py */

struct ModelConstants {
    int paper;  /* law: ISMCController (1: 'damped' or 'paper') or KanayamaController (0) */
    int hybrid; /* law = 'damped': filter rates, hysteresis heading, speed limiter */
    Trajectory trajectory;
    NominalModel model;
    double tau_max;
    /* ISMCController */
    double k1, k2, k3, beta1, beta2, hysteresis, bumpless_rate, v_max, speed_rate, speed_band;
    double sigma1, sigma2, sigma3, c_v, c_w, lambda1, lambda2, k_tanh, gain_v, gain_w, estimate_limit, k_eps, k_s;
    int use_observer, use_aux, anti_windup;
    /* KanayamaController */
    double k_x, k_y, k_theta, k_p;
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
    c->anti_windup = p->switch_anti_windup;
    c->k_x = p->baseline_k_x;
    c->k_y = p->baseline_k_y;
    c->k_theta = p->baseline_k_theta;
    c->k_p = p->baseline_k_p;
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
    (void)c;
    (void)time;
    memset(s, 0, sizeof *s); /* t_prev = None, every output 0.0, saturated False, the ISMC states 0 */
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
                s->out.tauhat_r = bounded(s->out.tauhat_r, c->estimate_limit);
                s->out.tauhat_l = bounded(s->out.tauhat_l, c->estimate_limit);
            }
        }
    }
    if (c->use_aux)
        auxiliary_step(&s->out.eps_v, &s->out.eps_w, tau_applied_r, tau_applied_l, s->out.tau_r, s->out.tau_l,
                       c->k_eps, s->aux_decay, &c->model);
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
        /* blended in over the speed band so that the command stays continuous in v */
        double weight = py_min(1.0, py_max(0.0, (fabs(v) - c->v_max + c->speed_band) / c->speed_band));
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

/* SampledController.sample: advance over [t_prev, t] with the held signals, then the law at t.
   The inputs are finite (the glue refuses others). */
static ModelStatus sample(const ModelConstants *c, ModelState *s, double t, const Inputs *u, char *why, size_t n)
{
    Problem problem = {MODEL_OK, NULL, 0};
    Reference ref;
    double xe, ye, the;
    problem.why = why;
    problem.n = n;
    if (s->has_prev) {
        double dt = t - s->t_prev;
        if (!(dt > 0.0)) {
            snprintf(why, n, "controller samples must advance in time: t = %.17g after %.17g", t, s->t_prev);
            return MODEL_DISCARD;
        }
        if (c->paper)
            ismc_advance(c, s, dt, u->tau_applied_r, u->tau_applied_l);
    }
    trajectory_sample(&c->trajectory, t, &ref, &problem);
    if (problem.status != MODEL_OK)
        return problem.status;
    tracking_error(ref.xd, ref.yd, ref.thd, u->x, u->y, u->theta, &xe, &ye, &the);
    s->out.xd = ref.xd;
    s->out.yd = ref.yd;
    s->out.thd = ref.thd;
    s->out.vd = ref.vd;
    s->out.wd = ref.wd;
    s->out.xe = xe;
    s->out.ye = ye;
    s->out.the = the;
    s->out.saturated = 0; /* the law may set it from the command before it reshapes it (damped law) */
    if (c->paper)
        ismc_law(c, s, xe, ye, the, u->v, u->w, ref.vd, ref.wd, ref.vd_dot, ref.wd_dot);
    else
        kanayama_law(c, s, xe, ye, the, u->v, u->w, ref.vd, ref.wd, ref.vd_dot, ref.wd_dot);
    s->out.saturated = s->out.saturated || fabs(s->out.tau_r) > c->tau_max || fabs(s->out.tau_l) > c->tau_max;
    s->t_prev = t;
    s->has_prev = 1;
    return MODEL_OK;
}

/* ------------------------------------------------------ fmu_src/python/controller_fmu.py */

ModelStatus model_start(const ModelConstants *c, ModelState *s, double start_time, const Inputs *u, char *why,
                        size_t n)
{
    /* a failure of the first sample is a bad parameter set: fmi2Error, not a discarded step */
    return sample(c, s, start_time, u, why, n) == MODEL_OK ? MODEL_OK : MODEL_ERROR;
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
