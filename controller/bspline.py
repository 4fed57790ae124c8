"""Least-squares quintic B-spline of samples (t_i, y_i), with knots set by a time scale.

Inputs   samples (t_i, y_i), i = 0..N-1, t strictly increasing; a time scale T (s)
Output   y(t) and its derivatives up to the third, for t in [t_0, t_{N-1}]

The fit (docs/derivation.md, section "Sampled references")::

    n = max(1, round((t_{N-1} - t_0) / T)),   h = (t_{N-1} - t_0) / n      knot spacing, not the samples'
    U = (t_0 x 6, t_0 + h, ..., t_0 + (n-1) h, t_{N-1} x 6)                clamped knots, degree p = 5
    y(t) = sum_k c_k N_k(t),   k = 0..n+4                                  B-splines N_k of U
    c = argmin sum_i (y(t_i) - y_i)^2,   i.e.   (B^T B) c = B^T y,   B_ik = N_k(t_i)

B^T B is symmetric positive definite with bandwidth p when the samples determine the spline
(Schoenberg-Whitney), and is solved by a banded Cholesky factorisation. An end may be held at
rest at a given value P (a part of a path between two stops, trajectories.Sampled): its three
outer coefficients are P, so y = P and y' = y'' = 0 there (at a clamped end y = c_0, y' is
proportional to c_1 - c_0 and y'' to a combination of c_0, c_1, c_2 that vanishes when they are
equal), and the least squares run over the other coefficients::

    (B_F^T B_F) c_F = B_F^T y - B_F^T B_R P      F: the free coefficients, R: the three held at rest The ends are free: the
fit imposes no end condition (a natural spline forces y'' = 0 there), so near the ends it is the
least-squares polynomial piece of the samples it has. After the fit each knot interval j is
stored as its Taylor polynomial at its left end (de Boor's derivative recurrence evaluated there)::

    y(t) = sum_{d=0..5} a_{j,d} u^d,   u = t - (t_0 + j h),   j = min(floor((t - t_0)/h), n - 1)

so an evaluation is one index computation and a Horner scheme. Plain functions over plain lists,
standard library only (it runs in the controller FMU), written so that the C twin of the native
runtime can give each function the same name and order of operations.
"""

from math import sqrt

DEGREE = 5  # quintic: the third derivative (w_d' needs the jerk) is continuously differentiable
PIVOT_TOLERANCE = 1e-10  # a Cholesky pivot below this fraction of its diagonal entry: singular
AT_REST = 3  # coefficients an end at rest holds: c_0 = c_1 = c_2 = P gives y = P, y' = y'' = 0 there


def clamped_knots(t_start, t_end, intervals, degree=DEGREE):
    """Knot vector: ``degree + 1`` copies of each end, ``intervals - 1`` uniform interior knots."""
    h = (t_end - t_start) / intervals
    interior = [t_start + j * h for j in range(1, intervals)]
    return [t_start] * (degree + 1) + interior + [t_end] * (degree + 1)


def basis_values(knots, span, t, degree):
    """[N_{span-degree}(t), ..., N_span(t)]: de Boor's recurrence, knots[span] <= t < knots[span+1]."""
    values = [1.0] + [0.0] * degree
    left, right = [0.0] * (degree + 1), [0.0] * (degree + 1)
    for j in range(1, degree + 1):
        left[j] = t - knots[span + 1 - j]
        right[j] = knots[span + j] - t
        saved = 0.0
        for r in range(j):
            temp = values[r] / (right[r + 1] + left[j - r])
            values[r] = saved + right[r + 1] * temp
            saved = left[j - r] * temp
        values[j] = saved
    return values


def basis_derivatives(knots, span, t, degree, order):
    """ders[k][r] = k-th derivative of N_{span-degree+r} at t, k = 0..order, r = 0..degree.

    ``span`` is the knot interval with knots[span] <= t < knots[span+1] (de Boor's recurrence
    for the values, then the derivative formula of the B-spline differences).
    """
    p = degree
    ndu = [[0.0] * (p + 1) for _ in range(p + 1)]  # upper: basis values, lower: knot differences
    left, right = [0.0] * (p + 1), [0.0] * (p + 1)
    ndu[0][0] = 1.0
    for j in range(1, p + 1):
        left[j] = t - knots[span + 1 - j]
        right[j] = knots[span + j] - t
        saved = 0.0
        for r in range(j):
            ndu[j][r] = right[r + 1] + left[j - r]
            temp = ndu[r][j - 1] / ndu[j][r]
            ndu[r][j] = saved + right[r + 1] * temp
            saved = left[j - r] * temp
        ndu[j][j] = saved
    ders = [[0.0] * (p + 1) for _ in range(order + 1)]
    for r in range(p + 1):
        ders[0][r] = ndu[r][p]
    a = [[0.0] * (p + 1), [0.0] * (p + 1)]
    for r in range(p + 1):
        s1, s2 = 0, 1
        a[0][0] = 1.0
        for k in range(1, order + 1):
            d = 0.0
            rk, pk = r - k, p - k
            if r >= k:
                a[s2][0] = a[s1][0] / ndu[pk + 1][rk]
                d = a[s2][0] * ndu[rk][pk]
            j1 = 1 if rk >= -1 else -rk
            j2 = k - 1 if r - 1 <= pk else p - r
            for j in range(j1, j2 + 1):
                a[s2][j] = (a[s1][j] - a[s1][j - 1]) / ndu[pk + 1][rk + j]
                d += a[s2][j] * ndu[rk + j][pk]
            if r <= pk:
                a[s2][k] = -a[s1][k - 1] / ndu[pk + 1][r]
                d += a[s2][k] * ndu[r][pk]
            ders[k][r] = d
            s1, s2 = s2, s1
    factor = float(p)
    for k in range(1, order + 1):
        for r in range(p + 1):
            ders[k][r] *= factor
        factor *= p - k
    return ders


def interval_of(t, t_start, h, intervals):
    """Index j of the knot interval [t_start + j h, t_start + (j+1) h) holding t (the last is closed)."""
    j = int((t - t_start) / h)
    return min(max(j, 0), intervals - 1)


def normal_equations(ts, columns, t_start, h, intervals, knots, degree=DEGREE):
    """Band of B^T B (band[k][d] = (B^T B)[k][k+d], d = 0..degree) and B^T y for each column."""
    size = intervals + degree
    band = [[0.0] * (degree + 1) for _ in range(size)]
    rhs = [[0.0] * size for _ in columns]
    for i, t in enumerate(ts):
        j = interval_of(t, t_start, h, intervals)
        values = basis_values(knots, j + degree, t, degree)
        for r in range(degree + 1):
            row, nr = band[j + r], values[r]
            for q in range(r, degree + 1):
                row[q - r] += nr * values[q]
            for column, ys in zip(rhs, columns):
                column[j + r] += nr * ys[i]
    return band, rhs


def banded_cholesky(band, bandwidth):
    """Lower factor L of the SPD band matrix (factor[i][d] = L[i][i-d]); raises if not positive definite."""
    size = len(band)
    factor = [[0.0] * (bandwidth + 1) for _ in range(size)]
    for i in range(size):
        for j in range(max(0, i - bandwidth), i + 1):
            s = band[j][i - j]
            for k in range(max(0, i - bandwidth), j):
                s -= factor[i][i - k] * factor[j][j - k]
            if i == j:
                if not s > PIVOT_TOLERANCE * band[i][0]:
                    raise ValueError(f"the normal equations are singular at coefficient {i}")
                factor[i][0] = sqrt(s)
            else:
                factor[i][i - j] = s / factor[j][0]
    return factor


def banded_solve(factor, bandwidth, rhs):
    """x with L L^T x = rhs, for the factor of :func:`banded_cholesky`."""
    size = len(factor)
    z = [0.0] * size
    for i in range(size):
        s = rhs[i]
        for k in range(max(0, i - bandwidth), i):
            s -= factor[i][i - k] * z[k]
        z[i] = s / factor[i][0]
    x = [0.0] * size
    for i in range(size - 1, -1, -1):
        s = z[i]
        for k in range(i + 1, min(size, i + bandwidth + 1)):
            s -= factor[k][k - i] * x[k]
        x[i] = s / factor[i][0]
    return x


def taylor_pieces(coefficients, knots, t_start, h, intervals, degree=DEGREE):
    """pieces[j][d] = d-th derivative / d! of the spline at the left end of interval j."""
    pieces = []
    for j in range(intervals):
        ders = basis_derivatives(knots, j + degree, t_start + j * h, degree, degree)
        factorial, piece = 1.0, []
        for d in range(degree + 1):
            if d > 0:
                factorial *= d
            total = 0.0  # left to right, as the C twin: sum() of floats is compensated from Python 3.12 on
            for r in range(degree + 1):
                total += ders[d][r] * coefficients[j + r]
            piece.append(total / factorial)
        pieces.append(piece)
    return pieces


def held_at_rest(band, rhs, start, end, degree=DEGREE):
    """The normal equations of the free coefficients when an end is held at rest.

    ``start`` (``end``): None, or the value of each column at which the first (last) :data:`AT_REST`
    coefficients are held; their columns of B^T B move to the right-hand side. Returns the band
    and right-hand sides of the free coefficients.
    """
    size = len(band)
    low = 0 if start is None else AT_REST
    high = size if end is None else size - AT_REST
    free_rhs = []
    for c, column in enumerate(rhs):
        free = []
        for i in range(low, high):
            s = column[i]
            for j in range(max(0, i - degree), low):
                s -= band[j][i - j] * start[c]
            for j in range(high, min(size, i + degree + 1)):
                s -= band[i][j - i] * end[c]
            free.append(s)
        free_rhs.append(free)
    return band[low:high], free_rhs


def fit(ts, columns, time_scale, degree=DEGREE, start=None, end=None):
    """Least-squares splines of every column of samples over ``ts``; returns (t_start, h, pieces per column).

    ``start`` and ``end`` hold an end at rest (:func:`held_at_rest`): None, or one value per column.
    Raises ValueError naming the remedy when the samples do not determine the spline.
    """
    t_start, t_end = ts[0], ts[-1]
    intervals = max(1, round((t_end - t_start) / time_scale))
    size = intervals + degree - (0 if start is None else AT_REST) - (0 if end is None else AT_REST)
    if len(ts) < size:
        raise ValueError(f"{len(ts)} samples cannot determine a spline of {size} coefficients "
                         f"(time scale {time_scale} s over {t_end - t_start} s): give more samples "
                         f"or a longer trajectory.fit_time_scale")
    h = (t_end - t_start) / intervals
    counts = [0] * intervals
    for t in ts:
        counts[interval_of(t, t_start, h, intervals)] += 1
    if 0 in counts:
        j = counts.index(0)
        raise ValueError(f"the knot interval [{t_start + j * h:.6g}, {t_start + (j + 1) * h:.6g}] s holds no sample: "
                         f"use a trajectory.fit_time_scale longer than the gap (now {time_scale} s)")
    knots = clamped_knots(t_start, t_end, intervals, degree)
    band, rhs = normal_equations(ts, columns, t_start, h, intervals, knots, degree)
    if start is not None or end is not None:
        band, rhs = held_at_rest(band, rhs, start, end, degree)
    try:
        factor = banded_cholesky(band, degree)
    except ValueError as error:
        raise ValueError(f"{error}: some knot intervals of {h:.3g} s hold too few samples; "
                         f"use a longer trajectory.fit_time_scale than {time_scale} s") from None
    pieces = []
    for c, b in enumerate(rhs):
        coefficients = banded_solve(factor, degree, b)
        if start is not None:
            coefficients = [start[c]] * AT_REST + coefficients
        if end is not None:
            coefficients = coefficients + [end[c]] * AT_REST
        pieces.append(taylor_pieces(coefficients, knots, t_start, h, intervals, degree))
    return t_start, h, pieces


def evaluate(pieces, t_start, h, t):
    """(y, y', y'', y''') of the fitted quintic at t (Horner on the piece's Taylor polynomial)."""
    j = interval_of(t, t_start, h, len(pieces))
    a0, a1, a2, a3, a4, a5 = pieces[j]
    u = t - (t_start + j * h)
    y = a0 + u * (a1 + u * (a2 + u * (a3 + u * (a4 + u * a5))))
    dy = a1 + u * (2.0 * a2 + u * (3.0 * a3 + u * (4.0 * a4 + u * 5.0 * a5)))
    ddy = 2.0 * a2 + u * (6.0 * a3 + u * (12.0 * a4 + u * 20.0 * a5))
    dddy = 6.0 * a3 + u * (24.0 * a4 + u * 60.0 * a5)
    return y, dy, ddy, dddy
