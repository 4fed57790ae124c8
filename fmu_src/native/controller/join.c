/* A planned start: the C twin of controller/join.py, function for function and in the same order of
   operations (see join.h), so that both runtimes plan the same join bit for bit (compiled with
   -ffp-contract=off, the same libm). Every expression is written as its Python twin (C and Python group
   * / + - alike, left to right; int * float converts the int), every accumulation runs in the same order.
   No globals, no allocation: the Problem of an attempt (its hat-integral tables, about 19 KB) lives on
   attempt's stack and is passed down by pointer; levenberg_marquardt's frame holds its normal equations and
   their factor (about 7 KB). No FMI call here. */
#include <math.h>
#include <string.h>

#include "model.h"
#include "trajectories.h"
#include "join.h"
#include "kinematic.h"
#include "pyfloat.h"

#define JOIN_STEPS 6
#define JOIN_TORQUE 0.7
#define JOIN_SPEED 0.9
#define JOIN_TURN_RATE 1.5
#define JOIN_SHORTEST 0.5
#define JOIN_BISECTIONS 7
#define JOIN_ITERATIONS 60
#define JOIN_DAMPINGS 10
#define JOIN_MET 1e-14
#define JOIN_PIVOT 1e-9
#define PIVOT_TOLERANCE 1e-10 /* bspline.PIVOT_TOLERANCE (bspline.c's): a Cholesky pivot below this fraction of
                                 its diagonal entry: singular */
#define JOIN_VARIABLES (2 * JOIN_KNOTS) /* the free knots: v' then w' at knots 0 .. JOIN_KNOTS - 1 */
#define JOIN_NODES (2 * JOIN_STEPS * JOIN_KNOTS + 1) /* the Simpson nodes: the ends and middles of the steps */
#define JOIN_GUESSES 5 /* what join.guesses yields */

/* join.FIELDS is what model_state.h's JOIN_FIELDS counts (a negative array size otherwise) */
typedef char join_fields_check[JOIN_END == JOIN_FIELDS ? 1 : -1];

/* (first, second) integral from 0 to t of the hat function of knot k (knots h apart, the first at 0) */
static void hat_integrals(int k, double t, double h, double *first_out, double *second_out)
{
    double peak = (double)k * h, first, second, u;
    if (k >= 1) {
        if (t <= peak - h) {
            *first_out = 0.0;
            *second_out = 0.0;
            return;
        }
        if (t <= peak) {
            u = t - peak + h;
            *first_out = u * u / (2.0 * h);
            *second_out = u * u * u / (6.0 * h);
            return;
        }
        first = 0.5 * h;
        second = h * h / 6.0;
    } else {
        first = second = 0.0;
    }
    if (t <= peak + h) {
        u = t - peak;
        *first_out = first + u - u * u / (2.0 * h);
        *second_out = second + first * u + 0.5 * u * u - u * u * u / (6.0 * h);
        return;
    }
    second = second + first * h + h * h / 3.0;
    first = first + 0.5 * h;
    *first_out = first;
    *second_out = second + first * (t - peak - h);
}

/* (theta, v, w, v', w') at u into an interval of length h that starts with (theta, v, w) and whose
   accelerations go linearly from (a0, b0) to (a1, b1) */
static void motion(double theta, double v, double w, double a0, double a1, double b0, double b1, double h, double u,
                   double out[5])
{
    double da = (a1 - a0) / h, db = (b1 - b0) / h;
    out[0] = theta + u * (w + u * (0.5 * b0 + u * db / 6.0));
    out[1] = v + u * (a0 + 0.5 * u * da);
    out[2] = w + u * (b0 + 0.5 * u * db);
    out[3] = a0 + u * da;
    out[4] = b0 + u * db;
}

/* join.velocity: (x', y') = (v cos theta, v sin theta) at u into the interval of motion */
static void velocity(double theta, double v, double w, double a0, double a1, double b0, double b1, double h, double u,
                     double rate[2])
{
    double m[5];
    motion(theta, v, w, a0, a1, b0, b1, h, u, m);
    rate[0] = m[1] * cos(m[0]);
    rate[1] = m[1] * sin(m[0]);
}

/* join.simpson_step: (x, y) after Simpson's rule from u0 to u1 into the interval of motion, from (x, y) and
   rate = (x', y') at u0; rate becomes (x', y') at u1 (consecutive steps share their end points) */
static void simpson_step(double *x, double *y, double rate[2], double theta, double v, double w, double a0,
                         double a1, double b0, double b1, double h, double u0, double u1)
{
    double m1[5], end[2], s;
    motion(theta, v, w, a0, a1, b0, b1, h, 0.5 * (u0 + u1), m1);
    velocity(theta, v, w, a0, a1, b0, b1, h, u1, end);
    s = (u1 - u0) / 6.0;
    *x = *x + s * (rate[0] + 4.0 * m1[1] * cos(m1[0]) + end[0]);
    *y = *y + s * (rate[1] + 4.0 * m1[1] * sin(m1[0]) + end[1]);
    rate[0] = end[0];
    rate[1] = end[1];
}

/* the FIELDS of the join from (x, y, theta, v, w) with the knots av, aw of v', w' */
static void knot_states(double x, double y, double theta, double v, double w, const double av[JOIN_KNOTS + 1],
                        const double aw[JOIN_KNOTS + 1], double duration, double join[JOIN_FIELDS])
{
    double h = duration / JOIN_KNOTS, s = h / JOIN_STEPS, m[5], rate[2];
    double *state = join + JOIN_STATES;
    int k, i;
    join[JOIN_DURATION] = duration;
    state[0] = x;
    state[1] = y;
    state[2] = theta;
    state[3] = v;
    state[4] = w;
    for (k = 0; k < JOIN_KNOTS; k++) {
        velocity(theta, v, w, av[k], av[k + 1], aw[k], aw[k + 1], h, 0.0, rate);
        for (i = 0; i < JOIN_STEPS; i++)
            simpson_step(&x, &y, rate, theta, v, w, av[k], av[k + 1], aw[k], aw[k + 1], h, (double)i * s,
                         (double)(i + 1) * s);
        motion(theta, v, w, av[k], av[k + 1], aw[k], aw[k + 1], h, h, m);
        theta = m[0];
        v = m[1];
        w = m[2];
        state += 5;
        state[0] = x;
        state[1] = y;
        state[2] = theta;
        state[3] = v;
        state[4] = w;
    }
    for (k = 0; k <= JOIN_KNOTS; k++) {
        join[JOIN_V_DOT + k] = av[k];
        join[JOIN_W_DOT + k] = aw[k];
    }
}

void join_sample(const double join[JOIN_FIELDS], double tau, Reference *ref)
{
    double duration = join[JOIN_DURATION], h = duration / JOIN_KNOTS, s = h / JOIN_STEPS, quotient, x, y, theta, v,
           w, a0, a1, b0, b1, u, m[5], rate[2];
    const double *state;
    int k, steps, i;
    /* min(int(tau / h), JOIN_KNOTS - 1), int() truncating (tau >= 0); the test first keeps the cast defined */
    quotient = tau / h;
    k = quotient < JOIN_KNOTS - 1 ? (int)quotient : JOIN_KNOTS - 1;
    state = join + JOIN_STATES + 5 * k;
    x = state[0];
    y = state[1];
    theta = state[2];
    v = state[3];
    w = state[4];
    a0 = join[JOIN_V_DOT + k];
    a1 = join[JOIN_V_DOT + k + 1];
    b0 = join[JOIN_W_DOT + k];
    b1 = join[JOIN_W_DOT + k + 1];
    u = tau - (double)k * h;
    quotient = u / s;
    steps = quotient < JOIN_STEPS - 1 ? (int)quotient : JOIN_STEPS - 1;
    velocity(theta, v, w, a0, a1, b0, b1, h, 0.0, rate);
    for (i = 0; i < steps; i++)
        simpson_step(&x, &y, rate, theta, v, w, a0, a1, b0, b1, h, (double)i * s, (double)(i + 1) * s);
    simpson_step(&x, &y, rate, theta, v, w, a0, a1, b0, b1, h, (double)steps * s, u);
    motion(theta, v, w, a0, a1, b0, b1, h, u, m);
    ref->xd = x;
    ref->yd = y;
    ref->thd = wrap_angle(m[0]);
    ref->vd = m[1];
    ref->wd = m[2];
    ref->vd_dot = m[3];
    ref->wd_dot = m[4];
}

/* join.duration is join[JOIN_DURATION] (0 without a join): damped_law.c reads the field */

/* join.Problem (the name Problem is trajectories.h's refusal): a join of fixed duration, the start, the goal
   (the path at its end: x_d .. w_d'), the limits (A_v, A_w, v_top), and the Simpson nodes with the hat
   integrals of every knot there */
typedef struct {
    double start[5], goal[7], limits[3], h;
    double weights[JOIN_NODES];
    int reach[JOIN_NODES];
    double first[JOIN_NODES][JOIN_KNOTS], second[JOIN_NODES][JOIN_KNOTS];
} JoinProblem;

/* Problem.__init__ */
static void new_problem(JoinProblem *p, const double start[5], const Reference *goal, const double limits[3],
                        double duration)
{
    double h = duration / JOIN_KNOTS, half;
    int n, k;
    memcpy(p->start, start, sizeof p->start);
    p->goal[0] = goal->xd;
    p->goal[1] = goal->yd;
    p->goal[2] = goal->thd;
    p->goal[3] = goal->vd;
    p->goal[4] = goal->wd;
    p->goal[5] = goal->vd_dot;
    p->goal[6] = goal->wd_dot;
    memcpy(p->limits, limits, sizeof p->limits);
    p->h = h;
    half = h / (2 * JOIN_STEPS);
    for (n = 0; n < JOIN_NODES; n++)
        p->weights[n] = (n == 0 || n == JOIN_NODES - 1 ? 1.0 : n % 2 ? 4.0 : 2.0) * half / 3.0;
    /* the knots a node's rates depend on: those whose hat has begun, 0 .. (its interval + 1) */
    for (n = 0; n < JOIN_NODES; n++)
        p->reach[n] = n / (2 * JOIN_STEPS) + 2 < JOIN_KNOTS ? n / (2 * JOIN_STEPS) + 2 : JOIN_KNOTS;
    for (n = 0; n < JOIN_NODES; n++)
        for (k = 0; k < JOIN_KNOTS; k++)
            hat_integrals(k, (double)n * half, h, &p->first[n][k], &p->second[n][k]);
}

/* one row (residual r, derivatives grad[a] at increasing variables index[a]) into the upper triangle of J^T J
   and into -J^T r, as levenberg_marquardt's loop over a row of Python's list: each entry's contributions arrive
   in row order */
static void add_row(double jtj[][JOIN_VARIABLES], double jtr[JOIN_VARIABLES], double r, const int *index,
                    const double *grad, int count)
{
    int a, b;
    for (a = 0; a < count; a++) {
        int i = index[a];
        double gi = grad[a];
        jtr[i] -= gi * r;
        for (b = a; b < count; b++)
            jtj[i][index[b]] += gi * grad[b];
    }
}

/* join.residuals: the sum of squares of the knots z; with jtj (and jtr) not NULL, also J^T J and -J^T r of
   Python's rows (violated bounds in node order, v before w at a node; the end errors x, y, theta, v, w; the
   violated acceleration budgets in k, sa, sb order), accumulated as the rows are made, not stored */
static double residuals(const double z[JOIN_VARIABLES], const JoinProblem *p, double jtj[][JOIN_VARIABLES],
                        double jtr[JOIN_VARIABLES])
{
    const int n_knots = JOIN_KNOTS;
    const double accel_v = p->limits[0], accel_w = p->limits[1], v_top = p->limits[2], h = p->h;
    double av[JOIN_KNOTS + 1], aw[JOIN_KNOTS + 1], x = p->start[0], y = p->start[1], theta = p->start[2],
           v = p->start[3], w = p->start[4], gx[JOIN_VARIABLES], gy[JOIN_VARIABLES], cost = 0.0, m[5], end[5],
           grad[JOIN_VARIABLES];
    int index[JOIN_VARIABLES], node = 0, k, j, i;
    static const double signs[2] = {1.0, -1.0};
    for (k = 0; k < n_knots; k++) {
        av[k] = z[k];
        aw[k] = z[n_knots + k];
    }
    av[n_knots] = p->goal[5];
    aw[n_knots] = p->goal[6];
    for (i = 0; i < JOIN_VARIABLES; i++) {
        gx[i] = 0.0;
        gy[i] = 0.0;
    }
    if (jtj != NULL) {
        for (i = 0; i < JOIN_VARIABLES; i++) {
            jtr[i] = 0.0;
            for (j = 0; j < JOIN_VARIABLES; j++)
                jtj[i][j] = 0.0;
        }
    }
    for (k = 0; k < n_knots; k++) {
        for (j = 0; j < 2 * JOIN_STEPS + (k == n_knots - 1); j++) {
            double u = (double)j * h / (2 * JOIN_STEPS), th, v_n, w_n, c, s, weight, excess;
            const double *first = p->first[node], *second = p->second[node];
            int reach = p->reach[node];
            motion(theta, v, w, av[k], av[k + 1], aw[k], aw[k + 1], h, u, m);
            th = m[0];
            v_n = m[1];
            w_n = m[2];
            c = cos(th);
            s = sin(th);
            weight = p->weights[node];
            x += weight * v_n * c;
            y += weight * v_n * s;
            if (jtj != NULL) {
                double wc = weight * c, ws = weight * s, wvs = weight * v_n * s, wvc = weight * v_n * c;
                for (i = 0; i < reach; i++) {
                    gx[i] += wc * first[i];
                    gy[i] += ws * first[i];
                    gx[n_knots + i] -= wvs * second[i];
                    gy[n_knots + i] += wvc * second[i];
                }
            }
            if (node) { /* the start is the robot's: nothing to check there */
                excess = fabs(v_n) - v_top;
                if (excess > 0.0) {
                    cost += excess * excess;
                    if (jtj != NULL) {
                        for (i = 0; i < reach; i++) {
                            index[i] = i;
                            grad[i] = copysign(first[i], v_n);
                        }
                        add_row(jtj, jtr, excess, index, grad, reach);
                    }
                }
                excess = fabs(w_n) - JOIN_TURN_RATE;
                if (excess > 0.0) {
                    cost += excess * excess;
                    if (jtj != NULL) {
                        for (i = 0; i < reach; i++) {
                            index[i] = n_knots + i;
                            grad[i] = copysign(first[i], w_n);
                        }
                        add_row(jtj, jtr, excess, index, grad, reach);
                    }
                }
            }
            node++;
        }
        motion(theta, v, w, av[k], av[k + 1], aw[k], aw[k + 1], h, h, m);
        theta = m[0];
        v = m[1];
        w = m[2];
    }
    end[0] = x - p->goal[0];
    end[1] = y - p->goal[1];
    end[2] = remainder(theta - p->goal[2], TWO_PI); /* C99's remainder is IEEE's, as math.remainder: exact */
    end[3] = v - p->goal[3];
    end[4] = w - p->goal[4];
    for (i = 0; i < 5; i++)
        cost += end[i] * end[i];
    if (jtj != NULL) {
        const double *first = p->first[node - 1], *second = p->second[node - 1];
        for (i = 0; i < JOIN_VARIABLES; i++)
            index[i] = i;
        add_row(jtj, jtr, end[0], index, gx, JOIN_VARIABLES);
        add_row(jtj, jtr, end[1], index, gy, JOIN_VARIABLES);
        for (i = 0; i < n_knots; i++)
            index[i] = n_knots + i;
        add_row(jtj, jtr, end[2], index, second, n_knots);
        for (i = 0; i < n_knots; i++)
            index[i] = i;
        add_row(jtj, jtr, end[3], index, first, n_knots);
        for (i = 0; i < n_knots; i++)
            index[i] = n_knots + i;
        add_row(jtj, jtr, end[4], index, first, n_knots);
    }
    for (k = 0; k < n_knots; k++) { /* the last knot is the path's: no variable */
        int a, b;
        for (a = 0; a < 2; a++) {
            for (b = 0; b < 2; b++) {
                double sa = signs[a], sb = signs[b];
                double excess = sa * av[k] / accel_v + sb * aw[k] / accel_w - JOIN_TORQUE;
                if (excess > 0.0) {
                    cost += excess * excess;
                    if (jtj != NULL) {
                        index[0] = k;
                        grad[0] = sa / accel_v;
                        index[1] = n_knots + k;
                        grad[1] = sb / accel_w;
                        add_row(jtj, jtr, excess, index, grad, 2);
                    }
                }
            }
        }
    }
    return cost;
}

/* bspline.banded_cholesky at bandwidth JOIN_VARIABLES - 1 (dense), the loops as there (k ascending in the inner
   sums): the lower factor L[i][k] (Python's factor[i][i - k]) of the matrix whose upper triangle is a's above
   the diagonal and diagonal[] on it (Python's band[j][i - j]); 0 where a pivot fails (Python raises) */
static int dense_cholesky(const double a[][JOIN_VARIABLES], const double diagonal[JOIN_VARIABLES],
                          double factor[][JOIN_VARIABLES])
{
    int i, j, k;
    for (i = 0; i < JOIN_VARIABLES; i++) {
        for (j = 0; j <= i; j++) {
            double s = j == i ? diagonal[i] : a[j][i];
            for (k = 0; k < j; k++)
                s -= factor[i][k] * factor[j][k];
            if (i == j) {
                if (!(s > PIVOT_TOLERANCE * diagonal[i]))
                    return 0;
                factor[i][i] = sqrt(s);
            } else {
                factor[i][j] = s / factor[j][j];
            }
        }
    }
    return 1;
}

/* bspline.banded_solve at bandwidth JOIN_VARIABLES - 1 (dense): x with L L^T x = rhs */
static void dense_solve(const double factor[][JOIN_VARIABLES], const double rhs[JOIN_VARIABLES],
                        double x[JOIN_VARIABLES])
{
    double z[JOIN_VARIABLES];
    int i, k;
    for (i = 0; i < JOIN_VARIABLES; i++) {
        double s = rhs[i];
        for (k = 0; k < i; k++)
            s -= factor[i][k] * z[k];
        z[i] = s / factor[i][i];
    }
    for (i = JOIN_VARIABLES - 1; i >= 0; i--) {
        double s = z[i];
        for (k = i + 1; k < JOIN_VARIABLES; k++)
            s -= factor[k][i] * x[k];
        x[i] = s / factor[i][i];
    }
}

/* join.levenberg_marquardt: the knots z (in place) that the damped Gauss-Newton steps reach; their sum of
   squares. J^T J and -J^T r are those of the last accepted knots, as Python's rows. */
static double levenberg_marquardt(double z[JOIN_VARIABLES], const JoinProblem *p)
{
    double jtj[JOIN_VARIABLES][JOIN_VARIABLES], jtr[JOIN_VARIABLES], diagonal[JOIN_VARIABLES],
           factor[JOIN_VARIABLES][JOIN_VARIABLES], step[JOIN_VARIABLES], trial[JOIN_VARIABLES], cost, mu = 1e-2;
    int iteration, damping, accepted, i;
    cost = residuals(z, p, jtj, jtr);
    for (iteration = 0; iteration < JOIN_ITERATIONS; iteration++) {
        if (cost < JOIN_MET)
            break;
        accepted = 0;
        for (damping = 0; damping < JOIN_DAMPINGS; damping++) {
            for (i = 0; i < JOIN_VARIABLES; i++)
                diagonal[i] = jtj[i][i] + mu * (jtj[i][i] + JOIN_PIVOT);
            if (!dense_cholesky((const double (*)[JOIN_VARIABLES])jtj, diagonal, factor)) {
                mu *= 4.0; /* numerically singular at this damping: damp more */
                continue;
            }
            dense_solve((const double (*)[JOIN_VARIABLES])factor, jtr, step);
            for (i = 0; i < JOIN_VARIABLES; i++)
                trial[i] = z[i] + step[i];
            if (residuals(trial, p, NULL, NULL) < cost) {
                memcpy(z, trial, sizeof trial);
                mu = py_max(mu / 3.0, 1e-9);
                cost = residuals(z, p, jtj, jtr);
                accepted = 1;
                break;
            }
            mu *= 4.0;
        }
        if (!accepted)
            break;
    }
    return cost;
}

/* join.guesses: the initial knots, at rest; for each turn direction, forward, and back then forward */
static void guesses(double accel_v, double accel_w, double out[JOIN_GUESSES][JOIN_VARIABLES])
{
    const int n = JOIN_KNOTS;
    static const double signs[2] = {1.0, -1.0};
    int g, i;
    for (i = 0; i < 2 * n; i++)
        out[0][i] = 0.0;
    for (g = 0; g < 2; g++) {
        double turn = signs[g] * 0.5 * accel_w, *forward = out[1 + 2 * g], *back = out[2 + 2 * g];
        for (i = 0; i < n; i++) {
            forward[i] = i < 2 ? 0.2 * accel_v : 0.0;
            back[i] = i < 2 ? -0.2 * accel_v : i < 4 ? 0.2 * accel_v : 0.0;
            forward[n + i] = back[n + i] = i < 3 ? turn : 0.0;
        }
    }
}

/* join.attempt: the best knots z_best of a join of this duration to goal from the guesses (warm first, if not
   NULL); returns their sum of squares */
static double attempt(const double start[5], const Reference *goal, const double limits[3], double duration,
                      const double *warm, double z_best[JOIN_VARIABLES])
{
    JoinProblem join_problem;
    double starts[JOIN_GUESSES][JOIN_VARIABLES], z[JOIN_VARIABLES], cost, best_cost = 0.0;
    int g, have_best = 0;
    new_problem(&join_problem, start, goal, limits, duration);
    guesses(limits[0], limits[1], starts);
    for (g = warm != NULL ? -1 : 0; g < JOIN_GUESSES; g++) {
        memcpy(z, g < 0 ? warm : starts[g], sizeof z);
        cost = levenberg_marquardt(z, &join_problem);
        if (!have_best || cost < best_cost) {
            memcpy(z_best, z, sizeof z);
            best_cost = cost;
            have_best = 1;
        }
        if (cost < JOIN_MET)
            break;
    }
    return best_cost;
}

/* join.within: the path's state goal keeps the join's bounds (else no join ends there) */
static int within(const Reference *goal, const double limits[3])
{
    return fabs(goal->vd) <= limits[2] && fabs(goal->wd) <= JOIN_TURN_RATE
           && fabs(goal->vd_dot) / limits[0] + fabs(goal->wd_dot) / limits[1] <= JOIN_TORQUE;
}

void join_plan(const Trajectory *tr, double t, double x, double y, double theta, double v, double w,
               double join_max, double m_half_r, double ib_half_r, double tau_max, double v_max,
               double join[JOIN_FIELDS], Problem *problem)
{
    const int n = JOIN_KNOTS;
    Reference goal, found_goal;
    double longest, start[5], limits[3], z[JOIN_VARIABLES], found_z[JOIN_VARIABLES], cost, low, high, middle,
           found = 0.0, av[JOIN_KNOTS + 1], aw[JOIN_KNOTS + 1];
    int probe, k, have_found = 0;
    join[JOIN_DURATION] = 0.0;
    if (!(join_max > 0.0))
        return;
    longest = tr->kind == KIND_CSV ? py_min(join_max, tr->t_end - t) : join_max;
    if (!(longest > JOIN_SHORTEST))
        return;
    start[0] = x;
    start[1] = y;
    start[2] = theta;
    start[3] = v;
    start[4] = w;
    limits[0] = tau_max / m_half_r;
    limits[1] = tau_max / ib_half_r;
    limits[2] = JOIN_SPEED * v_max;
    /* the longest first, then bisection (join.plan) */
    low = JOIN_SHORTEST;
    high = middle = longest;
    for (probe = 0; probe <= JOIN_BISECTIONS; probe++) {
        trajectory_sample(tr, t + middle, 1, theta, &goal, problem);
        if (problem->status != MODEL_OK)
            return;
        if (!within(&goal, limits)) {
            high = middle;
        } else {
            cost = attempt(start, &goal, limits, middle, have_found ? found_z : NULL, z);
            if (cost < JOIN_MET) {
                found = high = middle;
                memcpy(found_z, z, sizeof z);
                found_goal = goal;
                have_found = 1;
            } else if (probe == 0) {
                return; /* not even the longest */
            } else {
                low = middle;
            }
        }
        middle = 0.5 * (low + high);
    }
    if (!have_found)
        return;
    for (k = 0; k < n; k++) {
        av[k] = found_z[k];
        aw[k] = found_z[n + k];
    }
    av[n] = found_goal.vd_dot;
    aw[n] = found_goal.wd_dot;
    knot_states(x, y, theta, v, w, av, aw, found, join);
}
