/* Reference trajectories: the C twin of controller/trajectories.py, function for function and in the
   same order of operations (see trajectories.h). Python's ``math.hypot`` is spelled out (py_hypot):
   CPython computes it itself, not by the libm call of the same name. No FMI call here. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bspline.h"
#include "model.h"
#include "trajectories.h"

#define STOPPED_SPEED 1e-3 /* m/s: slower than this, theta_d is undefined */
#define MAX_SAMPLES 1000000 /* of a CSV trajectory; Python has no limit */
#define MAX_LINE 4096       /* characters of a CSV line; Python's csv module allows 131072 per field */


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


#define STOP_CHECKS_PER_INTERVAL 16 /* speed checked this often per knot interval of a fitted trajectory */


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

void free_trajectory(Trajectory *tr)
{
    free(tr->x);
    free(tr->y);
}

void from_parameters(Trajectory *tr, const Parameters *p, Problem *problem)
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
    } else if (strcmp(kind, "input") == 0) {
        REFUSE(problem, MODEL_ERROR, "trajectory.kind = 'input' has no trajectory to generate: the reference is the "
               "controller's desired.* inputs (connect WMRReference.fmu or a planner to them)");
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

void trajectory_sample(const Trajectory *tr, double t, Reference *ref, Problem *problem)
{
    switch (tr->kind) {
    case KIND_CIRCLE: circle_sample(tr, t, ref, problem); break;
    case KIND_FIGURE_EIGHT: figure_eight_sample(tr, t, ref, problem); break;
    case KIND_LINE: line_sample(tr, t, ref, problem); break;
    case KIND_CSV: sampled_sample(tr, t, ref, problem); break;
    case KIND_INPUT: REFUSE(problem, MODEL_ERROR, "trajectory.kind = 'input' has no trajectory to sample"); break;
    }
}
