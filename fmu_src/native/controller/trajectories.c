/* Reference trajectories: the C twin of controller/trajectories.py, function for function and in the
   same order of operations (see trajectories.h). Python's ``math.hypot`` is pyfloat.c's py_hypot: CPython
   computes it itself, not by the libm call of the same name. No FMI call here. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"
#include "bspline.h"
#include "kinematic.h"
#include "pyfloat.h"
#include "trajectories.h"

#define STOP_CHECKS_PER_INTERVAL 16 /* speed checked this often per knot interval when looking for a heading */
#define HEADING_BISECTIONS 40       /* halvings of the check interval where a fitted path starts to move */
#define STOP_DURATION 0.5           /* s: samples that stay within trajectory.stop_radius this long are a stop */
#define STOP_TRIM 0.25              /* a stop holds the samples within this fraction of the radius of its point */
#define MAX_SAMPLES 1000000         /* of a CSV trajectory; Python has no limit */
#define MAX_LINE 4096               /* characters of a CSV line; Python has no limit */
#define SHOWN 80                    /* characters of a header or cell quoted in a message */

/* has_heading, heading: the previous theta_d, which a reference slower than STOPPED_SPEED keeps
   (Python's heading is not None); it then moves only forward along it */
static void unicycle_reference(double x, double y, double dx, double dy, double ddx, double ddy, double dddx,
                               double dddy, int has_heading, double heading, Reference *r, Problem *problem)
{
    double vd = py_hypot(dx, dy);
    if (vd < STOPPED_SPEED) {
        double c, s, along;
        if (!has_heading) {
            REFUSE(problem, MODEL_DISCARD, "the reference trajectory stands still at its first sample (speed %.3g "
                   "m/s): it has no heading yet", vd);
            return;
        }
        c = cos(heading);
        s = sin(heading);
        along = dx * c + dy * s;
        r->xd = x;
        r->yd = y;
        r->thd = heading;
        r->vd = along > 0.0 ? along : 0.0; /* forward along the held heading, or it stands */
        r->wd = 0.0;
        r->vd_dot = along > 0.0 ? ddx * c + ddy * s : 0.0;
        r->wd_dot = 0.0;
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

static void circle_sample(const Trajectory *c, double t, int has_heading, double heading, Reference *ref,
                          Problem *problem)
{
    double u = c->rate * t + c->phase;
    double cu = cos(u), s = sin(u);
    double r = c->radius, w = c->rate;
    double r1 = r * w, r2 = r * w * w, r3 = r * w * w * w;
    unicycle_reference(c->x0 + r * cu, c->y0 + r * s, -r1 * s, r1 * cu, -r2 * cu, -r2 * s, r3 * s, -r3 * cu,
                       has_heading, heading, ref, problem);
}

static void figure_eight_sample(const Trajectory *c, double t, int has_heading, double heading, Reference *ref,
                                Problem *problem)
{
    double u = c->rate * t + c->phase;
    double r = c->radius, w = c->rate;
    double s1 = sin(u), c1 = cos(u), s2 = sin(2.0 * u), c2 = cos(2.0 * u);
    unicycle_reference(c->x0 + r * s1, c->y0 + 0.5 * r * s2,
                       r * w * c1, r * w * c2,
                       -r * w * w * s1, -2.0 * r * w * w * s2,
                       -r * w * w * w * c1, -4.0 * r * w * w * w * c2, has_heading, heading, ref, problem);
}

static void line_sample(const Trajectory *l, double t, int has_heading, double heading, Reference *ref,
                        Problem *problem)
{
    unicycle_reference(l->x0 + l->dx * t, l->y0 + l->dy * t, l->dx, l->dy, 0.0, 0.0, 0.0, 0.0, has_heading, heading,
                       ref, problem);
}

static double mean(const double *values, size_t count)
{
    double total = 0.0;
    size_t i;
    for (i = 0; i < count; i++)
        total += values[i];
    return total / (double)count;
}

/* rest_spans: the runs (i, j) of samples that stand still, as spans[2 k], spans[2 k + 1] (spans holds
   count entries: every run has two samples or more), each trimmed to the samples near its point;
   returns their number */
static size_t rest_spans(const double *ts, const double *xs, const double *ys, size_t count, double radius,
                         size_t *spans)
{
    size_t n_spans = 0, i = 0, j, k;
    while (i + 1 < count) {
        j = i;
        while (j + 1 < count && py_hypot(xs[j + 1] - xs[i], ys[j + 1] - ys[i]) <= radius)
            j++;
        if (ts[j] - ts[i] >= STOP_DURATION) {
            if (n_spans > 0 && ts[i] - ts[spans[2 * n_spans - 1]] < STOP_DURATION)
                i = spans[2 * --n_spans];
            spans[2 * n_spans] = i;
            spans[2 * n_spans + 1] = j;
            n_spans++;
            i = j + 1;
        } else {
            i++;
        }
    }
    for (k = 0; k < n_spans; k++) {
        size_t first = spans[2 * k], last = spans[2 * k + 1];
        double x = mean(xs + first, last - first + 1), y = mean(ys + first, last - first + 1);
        while (0 < first && first < last && py_hypot(xs[first] - x, ys[first] - y) > radius * STOP_TRIM)
            first++;
        while (first < last && last + 1 < count && py_hypot(xs[last] - x, ys[last] - y) > radius * STOP_TRIM)
            last--;
        if (ts[last] - ts[first] >= STOP_DURATION) {
            spans[2 * k] = first;
            spans[2 * k + 1] = last;
        }
    }
    return n_spans;
}

static void turn_at_rest(double heading, double turn, double duration, double t, double *thd, double *wd,
                         double *wd_dot)
{
    double u = t / duration;
    double s = u * u * u * (10.0 + u * (-15.0 + u * 6.0));
    double ds = 30.0 * u * u * (1.0 + u * (-2.0 + u));
    double dds = 60.0 * u * (1.0 + u * (-3.0 + 2.0 * u));
    *thd = wrap_angle(heading + turn * s);
    *wd = turn * ds / duration;
    *wd_dot = turn * dds / (duration * duration);
}

static void part_derivatives(const Part *part, double t, double x[4], double y[4])
{
    bspline_evaluate(part->px, part->intervals, part->t0, part->h, t, x);
    bspline_evaluate(part->py, part->intervals, part->t0, part->h, t, y);
}

static double part_speed(const Part *part, double t)
{
    double x[4], y[4];
    part_derivatives(part, t, x, y);
    return py_hypot(x[1], y[1]);
}

/* Sampled._moving_heading: 1 with *when and *heading where a fitted part's speed first (forward) or last
   reaches STOPPED_SPEED, 0 if it never does or the part is at rest */
static int moving_heading(const Part *part, int forward, double *when, double *heading)
{
    double t_from = forward ? part->t_from : part->t_to, t_to = forward ? part->t_to : part->t_from;
    double below = t_from, x[4], y[4];
    size_t checks = STOP_CHECKS_PER_INTERVAL * part->intervals, i;
    int k;
    if (part->at_rest)
        return 0;
    for (i = 0; i <= checks; i++) {
        double t = t_from + (t_to - t_from) * (double)i / (double)checks;
        if (part_speed(part, t) >= STOPPED_SPEED) {
            for (k = 0; k < (i > 0 ? HEADING_BISECTIONS : 0); k++) { /* to where it starts to move */
                double middle = 0.5 * (below + t);
                if (part_speed(part, middle) >= STOPPED_SPEED)
                    t = middle;
                else
                    below = middle;
            }
            part_derivatives(part, t, x, y);
            *when = t;
            *heading = atan2(y[1], x[1]);
            return 1;
        }
        below = t;
    }
    return 0;
}

/* Sampled._hold_headings: the heading each part keeps while stopped, and the turn of a stop between moves */
static void hold_headings(Trajectory *tr, const char *source, Problem *problem)
{
    size_t k, m;
    for (k = 0; k < tr->n_parts; k++) {
        Part *part = &tr->parts[k];
        part->leaves = moving_heading(part, 1, &part->t_leaves, &part->leaving);
        part->arrives = moving_heading(part, 0, &part->t_arrives, &part->arriving);
    }
    for (k = 0; k < tr->n_parts; k++) {
        Part *part = &tr->parts[k];
        double leaves = 0.0, arrives = 0.0;
        int has_leaves = 0, has_arrives = 0;
        for (m = k; m < tr->n_parts && !has_leaves; m++)
            if (tr->parts[m].leaves) {
                leaves = tr->parts[m].leaving;
                has_leaves = 1;
            }
        for (m = k; m > 0 && !has_arrives; m--)
            if (tr->parts[m - 1].arrives) {
                arrives = tr->parts[m - 1].arriving;
                has_arrives = 1;
            }
        if (!has_leaves && !has_arrives) {
            REFUSE(problem, MODEL_ERROR, "%s: the fitted trajectory never moves (its speed stays below 0.01 m/s): "
                   "there is no path to follow", source);
            return;
        }
        if (!part->at_rest || !has_arrives) { /* a moving part, or the first stop */
            part->heading = has_leaves ? leaves : arrives;
        } else {
            part->heading = arrives;
            if (has_leaves)
                part->turn = wrap_angle(leaves - arrives);
        }
    }
}

/* Sampled.__init__: at least 4 samples, strictly increasing t, the stops, a fit of each part between them */
static void sampled_trajectory(Trajectory *tr, const double *ts, const double *xs, const double *ys, size_t count,
                               double time_scale, double stop_radius, const char *source, Problem *problem)
{
    size_t i, k, n_spans, first = 0, *spans = NULL;
    double *stops = NULL; /* (x, y) of each stop */
    char reason[512];     /* the glue's message buffer is as long */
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
    spans = malloc(count * sizeof *spans);
    if (spans == NULL)
        goto out_of_memory;
    n_spans = rest_spans(ts, xs, ys, count, stop_radius, spans);
    stops = malloc((2 * n_spans + 1) * sizeof *stops);
    tr->parts = calloc(2 * n_spans + 1, sizeof *tr->parts);
    if (stops == NULL || tr->parts == NULL)
        goto out_of_memory;
    for (k = 0; k < n_spans; k++) {
        stops[2 * k] = mean(xs + spans[2 * k], spans[2 * k + 1] - spans[2 * k] + 1);
        stops[2 * k + 1] = mean(ys + spans[2 * k], spans[2 * k + 1] - spans[2 * k] + 1);
    }
    for (k = 0; k <= n_spans; k++) {
        size_t last = k < n_spans ? spans[2 * k] : count - 1;
        if (last > first) {
            Part *part = &tr->parts[tr->n_parts];
            const double *columns[2];
            double *pieces[2];
            columns[0] = xs + first;
            columns[1] = ys + first;
            if (!bspline_fit(ts + first, last - first + 1, columns, 2, time_scale, k > 0 ? stops + 2 * (k - 1) : NULL,
                             k < n_spans ? stops + 2 * k : NULL, &part->t0, &part->h, &part->intervals, pieces, reason,
                             sizeof reason)) {
                if (n_spans > 0)
                    REFUSE(problem, MODEL_ERROR, "%s (the part from %.6g s to %.6g s between stops): %s", source,
                           ts[first], ts[last], reason);
                else
                    REFUSE(problem, MODEL_ERROR, "%s: %s", source, reason);
                goto done;
            }
            part->t_from = ts[first];
            part->t_to = ts[last];
            part->px = pieces[0]; /* owned by the trajectory from here on */
            part->py = pieces[1];
            tr->n_parts++;
        }
        if (k < n_spans) {
            Part *part = &tr->parts[tr->n_parts++];
            part->at_rest = 1;
            part->t_from = ts[spans[2 * k]];
            part->t_to = ts[spans[2 * k + 1]];
            part->x = stops[2 * k];
            part->y = stops[2 * k + 1];
            first = spans[2 * k + 1];
        }
    }
    hold_headings(tr, source, problem);
    goto done;
out_of_memory:
    REFUSE(problem, MODEL_ERROR, "%s: out of memory for %lu samples", source, (unsigned long)count);
done:
    free(spans);
    free(stops);
}

/* _Part.held: the heading of a fit slower than STOPPED_SPEED: where it leaves before it leaves, where it
   arrives after it arrives (a stop joins without a jump), else the previous theta_d */
static double held_heading(const Part *part, double t, int has_heading, double heading)
{
    if (part->leaves) {
        if (t < part->t_leaves)
            return part->leaving;
        if (t > part->t_arrives)
            return part->arriving;
    }
    return has_heading ? heading : part->heading;
}

/* the part that holds t: Python's max(0, bisect_right(starts, t) - 1) */
static const Part *part_of(const Trajectory *tr, double t)
{
    size_t low = 0, high = tr->n_parts;
    while (low < high) {
        size_t middle = low + (high - low) / 2;
        if (t < tr->parts[middle].t_from)
            high = middle;
        else
            low = middle + 1;
    }
    return &tr->parts[low > 0 ? low - 1 : 0];
}

double sample_time(const Trajectory *tr, double t, int has_prev, double t_prev)
{
    if (tr->kind == KIND_CSV && has_prev && tr->t_end < t && t <= tr->t_end + END_TOLERANCE * (t - t_prev))
        return tr->t_end;
    return t;
}

static void sampled_sample(const Trajectory *tr, double t, int has_heading, double heading, Reference *ref,
                           Problem *problem)
{
    double x[4], y[4];
    const Part *part;
    if (!(tr->t_start <= t && t <= tr->t_end)) {
        REFUSE(problem, MODEL_DISCARD, "t = %.17g s is outside the trajectory samples [%.17g, %.17g] s", t,
               tr->t_start, tr->t_end);
        return;
    }
    part = part_of(tr, t);
    if (part->at_rest) {
        turn_at_rest(part->heading, part->turn, part->t_to - part->t_from, t - part->t_from, &ref->thd, &ref->wd,
                     &ref->wd_dot);
        ref->xd = part->x;
        ref->yd = part->y;
        ref->vd = 0.0;
        ref->vd_dot = 0.0;
        return;
    }
    part_derivatives(part, t, x, y);
    unicycle_reference(x[0], y[0], x[1], y[1], x[2], y[2], x[3], y[3], 1, held_heading(part, t, has_heading, heading),
                       ref, problem);
}

/* ------------------------------------------------------------------ the CSV file */

static int is_space(char c) { return c == ' ' || c == '\t' || c == '\v' || c == '\f' || c == '\r'; }

static void strip(const char **text, size_t *len)
{
    while (*len > 0 && is_space(**text)) {
        (*text)++;
        (*len)--;
    }
    while (*len > 0 && is_space((*text)[*len - 1]))
        (*len)--;
}

/* shown(): text[len] quoted for a message, cut after SHOWN characters (UTF-8 code points) */
static const char *shown(const char *text, size_t len, char *out, size_t size)
{
    size_t end = 0, characters = 0;
    while (end < len && characters < SHOWN) {
        end++;
        while (end < len && ((unsigned char)text[end] & 0xC0) == 0x80)
            end++;
        characters++;
    }
    snprintf(out, size, end < len ? "'%.*s...'" : "'%.*s'", (int)end, text);
    return out;
}

/* csv_cells, one at a time: the next cell from *cursor (NULL after the last), split at a comma, stripped
   of spaces and of one pair of double quotes; 0 when there is none */
static int next_cell(const char **cursor, const char **cell, size_t *len)
{
    const char *comma;
    if (*cursor == NULL)
        return 0;
    comma = strchr(*cursor, ',');
    *cell = *cursor;
    *len = comma != NULL ? (size_t)(comma - *cursor) : strlen(*cursor);
    *cursor = comma != NULL ? comma + 1 : NULL;
    strip(cell, len);
    if (*len >= 2 && (*cell)[0] == '"' && (*cell)[*len - 1] == '"') {
        (*cell)++;
        *len -= 2;
        strip(cell, len);
    }
    return 1;
}

/* csv_number: the finite number a cell holds, as Python's float() reads it (Python also takes nan and inf;
   a trajectory cannot use them). 0 if the cell is not such a number. */
static int parse_number(const char *cell, size_t len, double *value)
{
    char text[MAX_LINE + 1], *end;
    if (len == 0 || len > MAX_LINE || memchr(cell, 'x', len) != NULL || memchr(cell, 'X', len) != NULL)
        return 0; /* strtod reads hexadecimal, Python's float() does not */
    memcpy(text, cell, len);
    text[len] = '\0';
    *value = strtod(text, &end);
    return *end == '\0' && isfinite(*value);
}

/* column_name: 't' (also "time"), 'x' or 'y' in any case that a header cell names, or 0; *unit the
   text in brackets after the name (unit_len bytes), or NULL */
static char column_name(const char *cell, size_t len, const char **unit, size_t *unit_len)
{
    char name[5];
    size_t i;
    *unit = NULL;
    *unit_len = 0;
    if (len > 0 && (cell[len - 1] == ']' || cell[len - 1] == ')')) {
        char opening = cell[len - 1] == ']' ? '[' : '(';
        for (i = len - 1; i > 0 && cell[i - 1] != opening; i--)
            ;
        if (i > 0) { /* the opening bracket is cell[i - 1] */
            *unit = cell + i;
            *unit_len = len - 1 - i;
            strip(unit, unit_len);
            for (len = i - 1; len > 0 && is_space(cell[len - 1]); len--)
                ;
        }
    }
    if (len == 0 || len > 4)
        return 0;
    for (i = 0; i < len; i++) {
        unsigned char b = (unsigned char)cell[i];
        if (b >= 0x80)
            return 0;
        name[i] = (char)(b >= 'A' && b <= 'Z' ? b + ('a' - 'A') : b);
    }
    name[len] = '\0';
    if (strcmp(name, "t") == 0 || strcmp(name, "time") == 0)
        return 't';
    return strcmp(name, "x") == 0 ? 'x' : strcmp(name, "y") == 0 ? 'y' : 0;
}

/* header_columns: columns[0..2] (0-based) of t, x, y that a header row names; 0 with a refusal naming it */
static int header_columns(const char *line, const char *path, unsigned long row, int columns[3], Problem *problem)
{
    static const char NAMES[] = "txy", UNITS[] = "smm";
    const char *cursor = line, *cell, *unit;
    size_t len, unit_len;
    int k = 0, r;
    char header[4 * SHOWN + 8], quoted[4 * SHOWN + 8], missing[32] = "";
    shown(line, strlen(line), header, sizeof header);
    columns[0] = columns[1] = columns[2] = -1;
    while (next_cell(&cursor, &cell, &len)) {
        char name = column_name(cell, len, &unit, &unit_len);
        if (name != 0) {
            r = (int)(strchr(NAMES, name) - NAMES);
            if (columns[r] >= 0) {
                REFUSE(problem, MODEL_ERROR, "%s:%lu: the header %s names %c twice (columns %d and %d): name each "
                       "of t (or time), x and y once", path, row, header, name, columns[r] + 1, k + 1);
                return 0;
            }
            if (unit != NULL && !(unit_len == 1 && unit[0] == UNITS[r])) {
                REFUSE(problem, MODEL_ERROR, "%s:%lu: the header %s gives %c in %s (column %d), but the values are "
                       "read as they are, t in s and x, y in m: convert the column", path, row, header, name,
                       shown(unit, unit_len, quoted, sizeof quoted), k + 1);
                return 0;
            }
            columns[r] = k;
        }
        k++;
    }
    for (r = 0, k = 0; r < 3; r++) { /* "t (or time), x or y" of the names not found */
        if (columns[r] >= 0)
            continue;
        k++;
        if (missing[0] != '\0')
            strcat(missing, columns[2] >= 0 || r == 2 ? " or " : ", ");
        strcat(missing, r == 0 ? "t (or time)" : r == 1 ? "x" : "y");
    }
    if (k > 0) {
        REFUSE(problem, MODEL_ERROR, "%s:%lu: the header %s does not name %s: a header names the columns t (or time), "
               "x and y, in any order and case, with [s] or [m] after them or not; a file without a header is read "
               "as t, x, y", path, row, header, missing);
        return 0;
    }
    return 1;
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

/* read_csv: the first row that is neither empty nor a # comment is a header if one of its first three
   cells is not a number (header_columns); without one the first three columns are t, x, y */
static void read_csv(Trajectory *tr, const char *path, double time_scale, double stop_radius, Problem *problem)
{
    static const char NAMES[] = "txy";
    double *ts = NULL, *xs = NULL, *ys = NULL;
    size_t count = 0, capacity = 0;
    unsigned long row_number = 0;
    char line[MAX_LINE + 1], quoted[4 * SHOWN + 8];
    int columns[3], have_columns = 0;
    long len;
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        REFUSE(problem, MODEL_ERROR, "trajectory.file = '%s' cannot be read (a relative path is relative to the "
               "host's working directory)", path);
        return;
    }
    while (problem->status == MODEL_OK && (len = read_line(f, line)) != -1) {
        const char *text = line, *p, *cursor, *cell, *cells[3] = {NULL, NULL, NULL};
        size_t cell_len, lens[3] = {0, 0, 0};
        double row[3];
        int k, r;
        row_number++;
        if (len == -2 || len == -3) {
            REFUSE(problem, MODEL_ERROR, "%s:%lu: %s", path, row_number,
                   len == -2 ? "line longer than 4096 characters" : "NUL byte: not a text file");
            break;
        }
        if (row_number == 1 && len >= 3 && memcmp(line, "\xef\xbb\xbf", 3) == 0)
            text = line + 3; /* the byte order mark some spreadsheets write */
        if (len > 0 && line[len - 1] == '\r')
            line[--len] = '\0';
        for (p = text; is_space(*p); p++)
            ;
        if (*p == '\0' || *p == '#')
            continue; /* an empty row or a comment */
        if (!have_columns) {
            int numbers = 1;
            for (cursor = text, k = 0; k < 3 && numbers && next_cell(&cursor, &cell, &cell_len); k++)
                numbers = parse_number(cell, cell_len, &row[0]);
            have_columns = 1;
            if (numbers) {
                columns[0] = 0;
                columns[1] = 1;
                columns[2] = 2;
            } else {
                header_columns(text, path, row_number, columns, problem);
                continue;
            }
        }
        for (cursor = text, k = 0; next_cell(&cursor, &cell, &cell_len); k++)
            for (r = 0; r < 3; r++)
                if (columns[r] == k) {
                    cells[r] = cell;
                    lens[r] = cell_len;
                }
        for (r = 0; r < 3 && problem->status == MODEL_OK; r++) {
            if (cells[r] == NULL)
                REFUSE(problem, MODEL_ERROR, "%s:%lu: the row ends before column %d (%c)", path, row_number,
                       columns[r] + 1, NAMES[r]);
            else if (!parse_number(cells[r], lens[r], &row[r]))
                REFUSE(problem, MODEL_ERROR, "%s:%lu: expected a finite number in column %d (%c), got %s", path,
                       row_number, columns[r] + 1, NAMES[r], shown(cells[r], lens[r], quoted, sizeof quoted));
        }
        if (problem->status != MODEL_OK)
            break;
        if (count >= MAX_SAMPLES)
            REFUSE(problem, MODEL_ERROR, "%s:%lu: more than %d samples", path, row_number, MAX_SAMPLES);
        else if (!append(&ts, &xs, &ys, &count, &capacity, row))
            REFUSE(problem, MODEL_ERROR, "%s:%lu: out of memory", path, row_number);
    }
    if (problem->status == MODEL_OK && ferror(f))
        REFUSE(problem, MODEL_ERROR, "cannot read trajectory file '%s'", path);
    fclose(f);
    if (problem->status == MODEL_OK)
        sampled_trajectory(tr, ts, xs, ys, count, time_scale, stop_radius, path, problem);
    free(ts);
    free(xs);
    free(ys);
}

void free_trajectory(Trajectory *tr)
{
    size_t k;
    for (k = 0; k < tr->n_parts; k++) {
        free(tr->parts[k].px);
        free(tr->parts[k].py);
    }
    free(tr->parts);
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
        read_csv(tr, p->trajectory_file, p->trajectory_fit_time_scale, p->trajectory_stop_radius, problem);
    } else {
        REFUSE(problem, MODEL_ERROR, "unknown trajectory.kind '%.64s'", kind);
    }
}

void trajectory_sample(const Trajectory *tr, double t, int has_heading, double heading, Reference *ref,
                       Problem *problem)
{
    switch (tr->kind) {
    case KIND_CIRCLE: circle_sample(tr, t, has_heading, heading, ref, problem); break;
    case KIND_FIGURE_EIGHT: figure_eight_sample(tr, t, has_heading, heading, ref, problem); break;
    case KIND_LINE: line_sample(tr, t, has_heading, heading, ref, problem); break;
    case KIND_CSV: sampled_sample(tr, t, has_heading, heading, ref, problem); break;
    case KIND_INPUT: REFUSE(problem, MODEL_ERROR, "trajectory.kind = 'input' has no trajectory to sample"); break;
    }
}
