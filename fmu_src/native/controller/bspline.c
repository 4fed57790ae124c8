/* Least-squares quintic B-spline of samples (t_i, y_i), knots a time scale T apart: the C twin
   of controller/bspline.py, function for function and in the same order of operations, so both
   give bit-identical pieces (compiled with -ffp-contract=off, the same libm):

       n = max(1, round((t_{N-1} - t_0) / T)),   h = (t_{N-1} - t_0) / n
       U = (t_0 x 6, t_0 + h, ..., t_0 + (n-1) h, t_{N-1} x 6)      clamped knots, degree p = 5
       (B^T B) c = B^T y,   B_ik = N_k(t_i)                          banded Cholesky, bandwidth p
       y(t) = sum_{d=0..5} a_{j,d} u^d,   u = t - (t_0 + j h)        Taylor piece of interval j

   An end held at rest at P has its three outer coefficients P (y = P, y' = y'' = 0 there); the others are
   the least squares of the rest, their columns of B^T B moved to the right-hand side.

   Python's round() is round-half-even: nearbyint under the default rounding mode. Sums are written
   as loops from 0.0 on both sides (Python's sum() of floats is compensated from 3.12 on). */
#include "bspline.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define DEGREE BSPLINE_DEGREE
#define PIVOT_TOLERANCE 1e-10 /* a Cholesky pivot below this fraction of its diagonal entry: singular */
#define AT_REST 3              /* coefficients an end at rest holds: c_0 = c_1 = c_2 = P: y = P, y' = y'' = 0 */

/* Python's repr of a float: the fewest significant digits that read back as x, in fixed notation
   with at least one decimal for exponents -4..15, else as %e writes them ('1e-05'); 'inf', 'nan' */
static const char *py_repr(double x, char text[32])
{
    int precision, exponent;
    if (!isfinite(x)) {
        snprintf(text, 32, "%s", isnan(x) ? "nan" : x > 0.0 ? "inf" : "-inf");
        return text;
    }
    for (precision = 1; precision <= 17; precision++) {
        snprintf(text, 32, "%.*e", precision - 1, x);
        if (strtod(text, NULL) == x)
            break;
    }
    exponent = atoi(strchr(text, 'e') + 1);
    if (exponent >= -4 && exponent < 16) {
        int decimals = precision - 1 - exponent > 0 ? precision - 1 - exponent : 0;
        snprintf(text, 32, decimals > 0 ? "%.*f" : "%.*f.0", decimals, x);
    }
    return text;
}

/* knots[intervals + 2 DEGREE + 1]: DEGREE + 1 copies of each end, intervals - 1 uniform interior knots */
static void clamped_knots(double t_start, double t_end, size_t intervals, double *knots)
{
    double h = (t_end - t_start) / (double)intervals;
    size_t j, k = 0;
    for (j = 0; j < DEGREE + 1; j++)
        knots[k++] = t_start;
    for (j = 1; j < intervals; j++)
        knots[k++] = t_start + (double)j * h;
    for (j = 0; j < DEGREE + 1; j++)
        knots[k++] = t_end;
}

/* values = [N_{span-DEGREE}(t), ..., N_span(t)]: de Boor's recurrence, knots[span] <= t < knots[span+1] */
static void basis_values(const double *knots, size_t span, double t, double values[DEGREE + 1])
{
    double left[DEGREE + 1] = {0.0}, right[DEGREE + 1] = {0.0};
    int j, r;
    values[0] = 1.0;
    for (j = 1; j <= DEGREE; j++)
        values[j] = 0.0;
    for (j = 1; j <= DEGREE; j++) {
        double saved = 0.0;
        left[j] = t - knots[span + 1 - j];
        right[j] = knots[span + j] - t;
        for (r = 0; r < j; r++) {
            double temp = values[r] / (right[r + 1] + left[j - r]);
            values[r] = saved + right[r + 1] * temp;
            saved = left[j - r] * temp;
        }
        values[j] = saved;
    }
}

/* ders[k][r] = k-th derivative of N_{span-DEGREE+r} at t, k = 0..order (<= DEGREE), r = 0..DEGREE */
static void basis_derivatives(const double *knots, size_t span, double t, int order,
                              double ders[DEGREE + 1][DEGREE + 1])
{
    const int p = DEGREE;
    double ndu[DEGREE + 1][DEGREE + 1] = {{0.0}}; /* upper: basis values, lower: knot differences */
    double left[DEGREE + 1] = {0.0}, right[DEGREE + 1] = {0.0}, a[2][DEGREE + 1] = {{0.0}};
    double factor;
    int j, r, k;
    ndu[0][0] = 1.0;
    for (j = 1; j <= p; j++) {
        double saved = 0.0;
        left[j] = t - knots[span + 1 - j];
        right[j] = knots[span + j] - t;
        for (r = 0; r < j; r++) {
            double temp;
            ndu[j][r] = right[r + 1] + left[j - r];
            temp = ndu[r][j - 1] / ndu[j][r];
            ndu[r][j] = saved + right[r + 1] * temp;
            saved = left[j - r] * temp;
        }
        ndu[j][j] = saved;
    }
    for (k = 0; k <= order; k++)
        for (r = 0; r <= p; r++)
            ders[k][r] = 0.0;
    for (r = 0; r <= p; r++)
        ders[0][r] = ndu[r][p];
    for (r = 0; r <= p; r++) {
        int s1 = 0, s2 = 1;
        a[0][0] = 1.0;
        for (k = 1; k <= order; k++) {
            double d = 0.0;
            int rk = r - k, pk = p - k, j1, j2, swap;
            if (r >= k) {
                a[s2][0] = a[s1][0] / ndu[pk + 1][rk];
                d = a[s2][0] * ndu[rk][pk];
            }
            j1 = rk >= -1 ? 1 : -rk;
            j2 = r - 1 <= pk ? k - 1 : p - r;
            for (j = j1; j <= j2; j++) {
                a[s2][j] = (a[s1][j] - a[s1][j - 1]) / ndu[pk + 1][rk + j];
                d += a[s2][j] * ndu[rk + j][pk];
            }
            if (r <= pk) {
                a[s2][k] = -a[s1][k - 1] / ndu[pk + 1][r];
                d += a[s2][k] * ndu[r][pk];
            }
            ders[k][r] = d;
            swap = s1;
            s1 = s2;
            s2 = swap;
        }
    }
    factor = (double)p;
    for (k = 1; k <= order; k++) {
        for (r = 0; r <= p; r++)
            ders[k][r] *= factor;
        factor *= (double)(p - k);
    }
}

/* index j of the knot interval [t_start + j h, t_start + (j+1) h) holding t (the last is closed):
   Python's min(max(int((t - t_start) / h), 0), intervals - 1), without casting an out-of-range double */
static size_t interval_of(double t, double t_start, double h, size_t intervals)
{
    double x = (t - t_start) / h;
    if (!(x < (double)intervals))
        return intervals - 1;
    if (x < 0.0)
        return 0; /* int() truncates toward zero: 0 for x in (-1, 0), negative below, clamped to 0 either way */
    return (size_t)x;
}

/* band[k][d] = (B^T B)[k][k+d], d = 0..DEGREE, and rhs[c][k] = (B^T y_c)[k]; both zeroed by the caller */
static void normal_equations(const double *ts, size_t count, const double *const *columns, size_t n_columns,
                             double t_start, double h, size_t intervals, const double *knots,
                             double (*band)[DEGREE + 1], double *const *rhs)
{
    size_t i, c;
    int r, q;
    for (i = 0; i < count; i++) {
        double t = ts[i], values[DEGREE + 1];
        size_t j = interval_of(t, t_start, h, intervals);
        basis_values(knots, j + DEGREE, t, values);
        for (r = 0; r <= DEGREE; r++) {
            double *row = band[j + r], nr = values[r];
            for (q = r; q <= DEGREE; q++)
                row[q - r] += nr * values[q];
            for (c = 0; c < n_columns; c++)
                rhs[c][j + r] += nr * columns[c][i];
        }
    }
}

/* held_at_rest: the right-hand sides of the free coefficients low..high-1, in place, when the first (last)
   AT_REST coefficients of each column c are held at start[c] (end[c]); start or end NULL: that end is free */
static void held_at_rest(const double (*band)[DEGREE + 1], size_t size, double *const *rhs, size_t n_columns,
                         const double *start, const double *end, size_t low, size_t high)
{
    size_t c, i, j;
    for (c = 0; c < n_columns; c++) {
        for (i = low; i < high; i++) {
            double s = rhs[c][i];
            for (j = i > DEGREE ? i - DEGREE : 0; j < low; j++)
                s -= band[j][i - j] * start[c];
            for (j = high; j < (size < i + DEGREE + 1 ? size : i + DEGREE + 1); j++)
                s -= band[i][j - i] * end[c];
            rhs[c][i] = s;
        }
    }
}

/* the lower factor L (factor[i][d] = L[i][i-d]) of the SPD band matrix of ``size`` rows; -1 if it is
   positive definite, else the coefficient whose pivot fails */
static long banded_cholesky(const double (*band)[DEGREE + 1], size_t size, double (*factor)[DEGREE + 1])
{
    size_t i, j, k;
    for (i = 0; i < size; i++) {
        size_t first = i > DEGREE ? i - DEGREE : 0;
        for (j = first; j <= i; j++) {
            double s = band[j][i - j];
            for (k = first; k < j; k++)
                s -= factor[i][i - k] * factor[j][j - k];
            if (i == j) {
                if (!(s > PIVOT_TOLERANCE * band[i][0]))
                    return (long)i;
                factor[i][0] = sqrt(s);
            } else {
                factor[i][i - j] = s / factor[j][0];
            }
        }
    }
    return -1;
}

/* x with L L^T x = rhs (z: scratch of ``size``) */
static void banded_solve(const double (*factor)[DEGREE + 1], size_t size, const double *rhs, double *z, double *x)
{
    size_t i, k;
    for (i = 0; i < size; i++) {
        double s = rhs[i];
        for (k = i > DEGREE ? i - DEGREE : 0; k < i; k++)
            s -= factor[i][i - k] * z[k];
        z[i] = s / factor[i][0];
    }
    for (i = size; i-- > 0;) {
        double s = z[i];
        for (k = i + 1; k < (size < i + DEGREE + 1 ? size : i + DEGREE + 1); k++)
            s -= factor[k][k - i] * x[k];
        x[i] = s / factor[i][0];
    }
}

/* pieces[j][d] = d-th derivative / d! of the spline at the left end of interval j */
static void taylor_pieces(const double *coefficients, const double *knots, double t_start, double h,
                          size_t intervals, double *pieces)
{
    size_t j;
    int d, r;
    for (j = 0; j < intervals; j++) {
        double ders[DEGREE + 1][DEGREE + 1], factorial = 1.0;
        basis_derivatives(knots, j + DEGREE, t_start + (double)j * h, DEGREE, ders);
        for (d = 0; d <= DEGREE; d++) {
            double sum = 0.0;
            if (d > 0)
                factorial *= (double)d;
            for (r = 0; r <= DEGREE; r++)
                sum += ders[d][r] * coefficients[j + r];
            pieces[j * BSPLINE_PIECE + d] = sum / factorial;
        }
    }
}

static void free_columns(double **pieces, size_t n_columns)
{
    size_t c;
    for (c = 0; c < n_columns; c++) {
        free(pieces[c]);
        pieces[c] = NULL;
    }
}

int bspline_fit(const double *ts, size_t count, const double *const *columns, size_t n_columns, double time_scale,
                const double *start, const double *end, double *t_start_out, double *h_out, size_t *intervals_out,
                double **pieces, char *why, size_t n)
{
    double t_start = ts[0], t_end = ts[count - 1], ratio = nearbyint((t_end - t_start) / time_scale), h;
    double *knots = NULL, (*band)[DEGREE + 1] = NULL, (*factor)[DEGREE + 1] = NULL, *scratch = NULL;
    double **rhs = NULL;
    size_t intervals, size, n_free, low = start != NULL ? AT_REST : 0, i, c, *counts = NULL;
    long singular;
    int ok = 0;
    char scale_text[32], span_text[32];
    for (c = 0; c < n_columns; c++)
        pieces[c] = NULL;
    py_repr(time_scale, scale_text);
    if (!(ratio <= (double)count)) { /* more coefficients than samples; also keeps the integer in range */
        snprintf(why, n, "%lu samples cannot determine a spline of %.0f coefficients (time scale %s s over %s s): "
                 "give more samples or a longer trajectory.fit_time_scale", (unsigned long)count,
                 ratio + DEGREE - (double)low - (end != NULL ? AT_REST : 0), scale_text,
                 py_repr(t_end - t_start, span_text));
        return 0;
    }
    intervals = ratio < 1.0 ? 1 : (size_t)ratio;
    size = intervals + DEGREE;
    n_free = size - low - (end != NULL ? AT_REST : 0);
    if (count < n_free) {
        snprintf(why, n, "%lu samples cannot determine a spline of %lu coefficients (time scale %s s over %s s): "
                 "give more samples or a longer trajectory.fit_time_scale", (unsigned long)count,
                 (unsigned long)n_free, scale_text, py_repr(t_end - t_start, span_text));
        return 0;
    }
    h = (t_end - t_start) / (double)intervals;
    counts = calloc(intervals, sizeof *counts);
    if (counts == NULL)
        goto out_of_memory;
    for (i = 0; i < count; i++)
        counts[interval_of(ts[i], t_start, h, intervals)]++;
    for (i = 0; i < intervals; i++) {
        if (counts[i] == 0) {
            snprintf(why, n, "the knot interval [%.6g, %.6g] s holds no sample: use a trajectory.fit_time_scale "
                     "longer than the gap (now %s s)", t_start + (double)i * h, t_start + (double)(i + 1) * h,
                     scale_text);
            goto done;
        }
    }
    knots = malloc((intervals + 2 * DEGREE + 1) * sizeof *knots);
    band = calloc(size, sizeof *band);
    factor = calloc(size, sizeof *factor);
    scratch = malloc(2 * size * sizeof *scratch);
    rhs = calloc(n_columns, sizeof *rhs);
    if (knots == NULL || band == NULL || factor == NULL || scratch == NULL || rhs == NULL)
        goto out_of_memory;
    for (c = 0; c < n_columns; c++) {
        rhs[c] = calloc(size, sizeof **rhs);
        pieces[c] = malloc(intervals * BSPLINE_PIECE * sizeof **pieces);
        if (rhs[c] == NULL || pieces[c] == NULL)
            goto out_of_memory;
    }
    clamped_knots(t_start, t_end, intervals, knots);
    normal_equations(ts, count, columns, n_columns, t_start, h, intervals, knots, band, rhs);
    if (start != NULL || end != NULL)
        held_at_rest((const double (*)[DEGREE + 1])band, size, rhs, n_columns, start, end, low, low + n_free);
    singular = banded_cholesky((const double (*)[DEGREE + 1])(band + low), n_free, factor);
    if (singular >= 0) {
        snprintf(why, n, "the normal equations are singular at coefficient %ld: some knot intervals of %.3g s hold "
                 "too few samples; use a longer trajectory.fit_time_scale than %s s", singular, h, scale_text);
        goto done;
    }
    for (c = 0; c < n_columns; c++) {
        double *coefficients = scratch + size;
        banded_solve((const double (*)[DEGREE + 1])factor, n_free, rhs[c] + low, scratch, coefficients + low);
        for (i = 0; i < low; i++)
            coefficients[i] = start[c];
        for (i = low + n_free; i < size; i++)
            coefficients[i] = end[c];
        taylor_pieces(coefficients, knots, t_start, h, intervals, pieces[c]);
    }
    *t_start_out = t_start;
    *h_out = h;
    *intervals_out = intervals;
    ok = 1;
    goto done;
out_of_memory:
    snprintf(why, n, "out of memory for a spline of %lu samples", (unsigned long)count);
done:
    if (rhs != NULL)
        for (c = 0; c < n_columns; c++)
            free(rhs[c]);
    free(rhs);
    free(scratch);
    free(factor);
    free(band);
    free(knots);
    free(counts);
    if (!ok)
        free_columns(pieces, n_columns);
    return ok;
}

void bspline_evaluate(const double *pieces, size_t intervals, double t_start, double h, double t, double y[4])
{
    size_t j = interval_of(t, t_start, h, intervals);
    const double *a = pieces + j * BSPLINE_PIECE;
    double a0 = a[0], a1 = a[1], a2 = a[2], a3 = a[3], a4 = a[4], a5 = a[5];
    double u = t - (t_start + (double)j * h);
    y[0] = a0 + u * (a1 + u * (a2 + u * (a3 + u * (a4 + u * a5))));
    y[1] = a1 + u * (2.0 * a2 + u * (3.0 * a3 + u * (4.0 * a4 + u * 5.0 * a5)));
    y[2] = 2.0 * a2 + u * (6.0 * a3 + u * (12.0 * a4 + u * 20.0 * a5));
    y[3] = 6.0 * a3 + u * (24.0 * a4 + u * 60.0 * a5);
}
