"""What a join planned in time would give: a prototype of the planner the controller lacks, tracked by the law.

Run: nice -n 10 python benchmarks/planned_join.py [--scenario paper-circle] [--start X Y THETA ...]

The controller's join (controller/join.py) is a turn at rest and a quintic in position: it cannot reverse, and
from the paper's start it needs 12.75 s. This prototype plans in time instead, in the standard library only (as
the controller's would have to be, with a C twin): the accelerations (v', w') piecewise linear on KNOTS
intervals from the robot at rest, ending on the path's pose, v, w, v', w' at T, each knot within
|v'|/A_v + |w'|/A_w <= BUDGET (exact for piecewise-linear accelerations), |v| <= 0.9 v_max and |w| <= W_TOP at
every check; Levenberg-Marquardt on the end errors and the violations (penalised, with their exact
derivatives: v, w and theta are linear in the knots) from a few fixed initial guesses for each T, bisection on
T. The first sample is at t = 0. For each start it prints the plan's duration and planning time, then the
settle time within 1 cm (in process, the scenario's damped gains, disturbances and torque limit) of the law
tracking that plan as its join (swapped in for join.plan: the point of the measurement) against the controller
as built. A prototype and a measurement, not part of the controller (docs/derivation.md section 11, point 4).
"""

import argparse
import bisect
import math
import time
from math import cos, sin

from wmr_ismc.controller import join
from wmr_ismc.controller.bspline import banded_cholesky, banded_solve
from wmr_ismc.controller.sampled import make_controller
from wmr_ismc.cosim.config import scenario
from wmr_ismc.cosim.tune import search

KNOTS = 10  # intervals of the accelerations
CHECKS = 6  # Simpson steps per interval (speed and turn rate checked at each step's middle and end)
BUDGET = 0.7  # of the accelerations the torque limit gives, as the controller's join
W_TOP = 1.5  # rad/s, as the controller's join
SPEED = 0.9  # of limit.v_max, as the controller's join
WEIGHT = 10.0  # of every residual: end errors and violations alike
MET = 1e-12  # the sum of squared residuals at which a plan counts as found
TABLE_STEP = 0.001  # s: the plan as the law reads it


def interval(x, y, th, v, w, a0, a1, b0, b1, h, steps, out):
    """The unicycle over one interval of accelerations linear from (a0, b0) to (a1, b1): v, w, theta exact,
    x, y by Simpson's rule; ``out`` gets (t, x, y, theta, v, w, v', w') at each step's start."""
    da, db = (a1 - a0) / h, (b1 - b0) / h

    def at(t):
        return (v + a0 * t + 0.5 * da * t * t, w + b0 * t + 0.5 * db * t * t,
                th + w * t + 0.5 * b0 * t * t + db * t ** 3 / 6.0)

    s = h / steps
    for j in range(steps):
        t = j * s
        (v1, w1, th1), (v2, _, th2), (v3, _, th3) = at(t), at(t + 0.5 * s), at(t + s)
        out.append((t, x, y, th1, v1, w1, a0 + da * t, b0 + db * t))
        x += s / 6.0 * (v1 * cos(th1) + 4.0 * v2 * cos(th2) + v3 * cos(th3))
        y += s / 6.0 * (v1 * sin(th1) + 4.0 * v2 * sin(th2) + v3 * sin(th3))
    v_end, w_end, th_end = at(h)
    return x, y, th_end, v_end, w_end


def table(duration, start, av, aw, steps):
    """(t, x, y, theta, v, w, v', w') of the plan at ``steps`` points per interval: what the law reads."""
    h = duration / KNOTS
    x, y, th = start
    v = w = 0.0
    out = []
    for k in range(KNOTS):
        rows = []
        x, y, th, v, w = interval(x, y, th, v, w, av[k], av[k + 1], aw[k], aw[k + 1], h, steps, rows)
        out += [(k * h + r[0], *r[1:]) for r in rows]
    return out


def hat_integrals(k, t, h):
    """(first, second) integral from 0 to t of the hat function of knot k (knots h apart): v and theta
    are these times the knots of v' and w', so they give the plan's derivatives in closed form."""
    peak = k * h
    if k >= 1:
        if t <= peak - h:
            return 0.0, 0.0
        if t <= peak:
            u = t - peak + h
            return u * u / (2.0 * h), u ** 3 / (6.0 * h)
        first, second = 0.5 * h, h * h / 6.0
    else:
        first = second = 0.0
    if t <= peak + h:
        u = t - peak
        return first + u - u * u / (2.0 * h), second + first * u + 0.5 * u * u - u ** 3 / (6.0 * h)
    first, second = first + 0.5 * h, second + first * h + h * h / 3.0
    return first, second + first * (t - peak - h)


def nodes(duration):
    """(t, Simpson weight, checked, hat integrals of every knot at t) of the plan's integration points."""
    h = duration / KNOTS
    s = h / CHECKS
    out = []
    for j in range(KNOTS):
        for i in range(CHECKS):
            for fraction, weight, checked in ((0.0, 1.0, False), (0.5, 4.0, True), (1.0, 1.0, True)):
                t = j * h + (i + fraction) * s
                out.append((t, s * weight / 6.0, checked, [hat_integrals(k, t, h) for k in range(KNOTS + 1)]))
    return out


def residuals(z, duration, start, goal, limits, points):
    """[(residual, {variable: derivative})]: the end errors and the violated bounds, weighted. The variables are
    the knots of v' and w' but the last (the path's), so v, w and theta are linear in them and x, y sums over
    ``points``: the derivatives are exact."""
    accel_v, accel_w, v_top = limits
    av, aw = list(z[:KNOTS]) + [goal[5]], list(z[KNOTS:]) + [goal[6]]
    n = KNOTS + 1
    x, y = start[0], start[1]
    dx, dy = [0.0] * (2 * KNOTS), [0.0] * (2 * KNOTS)
    out = []
    for _, weight, checked, hats in points:
        v = sum(av[k] * hats[k][0] for k in range(n))
        w = sum(aw[k] * hats[k][0] for k in range(n))
        th = start[2] + sum(aw[k] * hats[k][1] for k in range(n))
        c, s = cos(th), sin(th)
        x += weight * v * c
        y += weight * v * s
        for k in range(KNOTS):
            dx[k] += weight * hats[k][0] * c
            dy[k] += weight * hats[k][0] * s
            dx[KNOTS + k] -= weight * v * s * hats[k][1]
            dy[KNOTS + k] += weight * v * c * hats[k][1]
        if checked and abs(v) > v_top:
            out.append((abs(v) - v_top, {k: math.copysign(hats[k][0], v) for k in range(KNOTS)}))
        if checked and abs(w) > W_TOP:
            out.append((abs(w) - W_TOP, {KNOTS + k: math.copysign(hats[k][0], w) for k in range(KNOTS)}))
    hats = points[-1][3]  # at T
    out += [(x - goal[0], dict(enumerate(dx))), (y - goal[1], dict(enumerate(dy))),
            (math.remainder(start[2] + sum(aw[k] * hats[k][1] for k in range(n)) - goal[2], math.tau),
             {KNOTS + k: hats[k][1] for k in range(KNOTS)}),
            (sum(av[k] * hats[k][0] for k in range(n)) - goal[3], {k: hats[k][0] for k in range(KNOTS)}),
            (sum(aw[k] * hats[k][0] for k in range(n)) - goal[4], {KNOTS + k: hats[k][0] for k in range(KNOTS)})]
    for k in range(KNOTS):  # the last knot is the path's: no variable
        for sa in (1.0, -1.0):
            for sb in (1.0, -1.0):
                excess = sa * av[k] / accel_v + sb * aw[k] / accel_w - BUDGET
                if excess > 0.0:
                    out.append((excess, {k: sa / accel_v, KNOTS + k: sb / accel_w}))
    return [(WEIGHT * r, {i: WEIGHT * g for i, g in grad.items()}) for r, grad in out]


def solve(a, b):
    """x of a x = b for the symmetric positive definite a: the Cholesky factor the B-spline fit uses
    (controller/bspline.py, full bandwidth); raises ValueError if a is not positive definite."""
    n = len(b)
    return banded_solve(banded_cholesky([row[i:] for i, row in enumerate(a)], n - 1), n - 1, b)


def levenberg_marquardt(z, fun, iterations=60):
    """z minimising the sum of squares of ``fun(z)`` (rows as :func:`residuals` gives them), and that sum."""
    rows = fun(z)
    cost, mu, n = sum(r * r for r, _ in rows), 1e-2, len(z)
    for _ in range(iterations):
        if cost < MET:
            break
        jtj, jtr = [[0.0] * n for _ in range(n)], [0.0] * n
        for r, grad in rows:
            for i, gi in grad.items():
                jtr[i] += gi * r
                for j, gj in grad.items():
                    jtj[i][j] += gi * gj
        for _ in range(10):
            try:
                step = solve([[jtj[i][j] + (mu * (jtj[i][i] + 1e-9) if i == j else 0.0) for j in range(n)]
                              for i in range(n)], [-g for g in jtr])
            except ValueError:  # numerically singular at this damping: damp more
                mu *= 4.0
                continue
            trial = [a + b for a, b in zip(z, step)]
            rows_trial = fun(trial)
            cost_trial = sum(r * r for r, _ in rows_trial)
            if cost_trial < cost:
                z, rows, cost, mu = trial, rows_trial, cost_trial, max(mu / 3.0, 1e-9)
                break
            mu *= 4.0
        else:
            break
    return z, cost


def guesses(accel_v, accel_w):
    """Initial knots: at rest; for each turn direction, forward, and back then forward."""
    yield [0.0] * (2 * KNOTS)
    for sign in (1.0, -1.0):
        turn = [sign * 0.5 * accel_w] * 3 + [0.0] * (KNOTS - 3)
        yield [0.2 * accel_v] * 2 + [0.0] * (KNOTS - 2) + turn
        yield [-0.2 * accel_v] * 2 + [0.2 * accel_v] * 2 + [0.0] * (KNOTS - 4) + turn


def plan(trajectory, start, limits, longest=20.0, bisections=7):
    """(T, knots) of the shortest plan found within ``longest``, or None."""
    def attempt(duration, warm):
        goal, points = trajectory.sample(duration), nodes(duration)
        best = None
        for z0 in ([warm] if warm else []) + list(guesses(*limits[:2])):
            z, cost = levenberg_marquardt(list(z0), lambda z: residuals(z, duration, start, goal, limits, points))
            if best is None or cost < best[1]:
                best = (z, cost)
            if cost < MET:
                break
        return best

    z, cost = attempt(longest, None)
    if cost >= MET:
        return None
    low, found = 0.5, (longest, z)
    for _ in range(bisections):
        duration = 0.5 * (low + found[0])
        z, cost = attempt(duration, found[1])
        if cost < MET:
            found = (duration, z)
        else:
            low = duration
    return found


def tracked(sc, trajectory, start, found):
    """The metrics of a run in which the law tracks the plan ``found`` as its join (swapped in for the
    controller's)."""
    duration, z = found
    goal = trajectory.sample(duration)
    rows = table(duration, start, list(z[:KNOTS]) + [goal[5]], list(z[KNOTS:]) + [goal[6]],
                 round(duration / KNOTS / TABLE_STEP))
    times = [row[0] for row in rows]

    def sample(_, since_start):
        _, x, y, th, v, w, a, b = rows[max(0, bisect.bisect_right(times, since_start + 1e-12) - 1)]
        return x, y, math.remainder(th, math.tau), v, w, a, b

    built = join.plan, join.duration, join.sample
    join.plan, join.duration, join.sample = (lambda *_: (duration,)), (lambda j: j[0] if j else 0.0), sample
    try:
        return search.simulate(sc)
    finally:
        join.plan, join.duration, join.sample = built


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scenario", default="paper-circle")
    parser.add_argument("--start", type=float, nargs=3, action="append", metavar=("X", "Y", "THETA"),
                        help="a start pose (repeat for several); default: the scenario's")
    parser.add_argument("--stop", type=float, default=25.0, help="s: each run's length")
    args = parser.parse_args()
    base = scenario.load(args.scenario).replace(controller={"law": "damped"}, stop_time=args.stop)
    if base.controller["trajectory.kind"] not in ("circle", "figure-eight", "line"):
        parser.error(f"the prototype plans on a circle, figure-eight or line, not on trajectory.kind = "
                     f"{base.controller['trajectory.kind']!r}")
    controller = make_controller(base.controller)
    limits = (controller.tau_max / controller.model.m_half_r, controller.tau_max / controller.model.ib_half_r,
              SPEED * controller.v_max)
    starts = args.start or [(base.plant["initial.x"], base.plant["initial.y"], base.plant["initial.theta"])]
    for start in map(tuple, starts):
        sc = base.replace(plant={"initial.x": start[0], "initial.y": start[1], "initial.theta": start[2]})
        began = time.time()
        found = plan(controller.trajectory, start, limits)
        planning = time.time() - began
        as_built = search.simulate(sc)["settle_time_1cm_s"]
        if found is None:
            print(f"{start}: no plan within 20 s ({planning:.0f} s); as built {as_built:.2f} s", flush=True)
            continue
        run = tracked(sc, controller.trajectory, start, found)
        print(f"{start}: plan {found[0]:.2f} s (planned in {planning:.0f} s, standard-library Python); tracking it: "
              f"settled {run['settle_time_1cm_s']:.2f} s, late error {1e3 * run['pos_err_late_max_m']:.3f} mm, "
              f"|tau applied| <= {run['tau_applied_abs_max_Nm']:.3f} N m; the controller as built: {as_built:.2f} s",
              flush=True)


if __name__ == "__main__":
    main()
