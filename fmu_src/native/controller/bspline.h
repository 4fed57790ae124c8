/* Least-squares quintic B-spline of samples, knots a time scale apart: the C twin of
   controller/bspline.py (the equations are at the top of that module), function for function. */
#ifndef BSPLINE_H
#define BSPLINE_H

#include <stddef.h>

#define BSPLINE_DEGREE 5 /* quintic: the third derivative (w_d' needs the jerk) is continuously differentiable */

/* pieces[j * BSPLINE_PIECE + d]: Taylor coefficient d of knot interval j at its left end,
   y = sum_d pieces[j * BSPLINE_PIECE + d] u^d */
#define BSPLINE_PIECE (BSPLINE_DEGREE + 1)

/* bspline.fit: the least-squares splines of columns[c][0..count-1] over ts (strictly increasing),
   c = 0..n_columns-1; start (end), if not NULL, holds the first (last) end of column c at rest at
   start[c] (end[c]): y = start[c], y' = 0 there. On success returns 1 with *t_start, *h, *intervals and pieces[c] (each an
   array of *intervals * BSPLINE_PIECE doubles, malloc'ed: the caller frees them); on a refusal (the samples do not
   determine the spline) or out of memory returns 0, pieces[c] NULL, and writes the reason to why[n]. */
int bspline_fit(const double *ts, size_t count, const double *const *columns, size_t n_columns, double time_scale,
                const double *start, const double *end, double *t_start, double *h, size_t *intervals,
                double **pieces, char *why, size_t n);

/* bspline.evaluate: y[0..3] = (y, y', y'', y''') of the fitted quintic at t */
void bspline_evaluate(const double *pieces, size_t intervals, double t_start, double h, double t, double y[4]);

#endif
