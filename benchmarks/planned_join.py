"""What a join planned in time would give: a prototype of the planner the controller lacks, tracked by the law.

Run: nice -n 10 python benchmarks/planned_join.py [--scenario paper-circle] [--start X Y THETA ...]

The controller's join (controller/join.py) is a turn at rest and a quintic in position: it cannot reverse, and
from the paper's start it needs 12.75 s. This prototype plans in time instead, in the standard library only (as
the controller's would have to be, with a C twin): the accelerations (v', w') piecewise linear on KNOTS
intervals from the robot at rest, ending on the path's pose, v, w, v', w' at T, each knot within
|v'|/A_v + |w'|/A_w <= BUDGET (exact for piecewise-linear accelerations), |v| <= 0.9 v_max and |w| <= W_TOP at
every check; Levenberg-Marquardt on the end errors and the violations (penalised) from a few fixed initial
guesses for each T, bisection on T. For each start it prints the plan's duration and planning time, then the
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
from wmr_ismc.controller.sampled import make_controller
from wmr_ismc.cosim.config import scenario
from wmr_ismc.cosim.tune import search

KNOTS = 10  # intervals of the accelerations
CHECKS = 6  # Simpson steps per interval (speed and turn-rate checks at each)
BUDGET = 0.7  # of the accelerations the torque limit gives, as the controller's join
W_TOP = 1.5  # rad/s, as the controller's join
SPEED = 0.9  # of limit.v_max, as the controller's join
WEIGHT = 10.0  # of every residual: end errors and violations alike
MET = 1e-12  # the sum of squared residuals at which a plan counts as found
TABLE_STEP = 0.001  # s: the plan as the law reads it


def interval(x, y, th, v, w, a0, a1, b0, b1, h, steps, out=None):
    """The unicycle over one interval of accelerations linear from (a0, b0) to (a1, b1): v, w, theta exact,
    x, y by Simpson's rule; ``out`` gets (t, x, y, theta, v, w, v', w') at each step's start."""
    da, db = (a1 - a0) / h, (b1 - b0) / h

    def at(t):
        return (v + a0 * t + 0.5 * da * t * t, w + b0 * t + 0.5 * db * t * t,
                th + w * t + 0.5 * b0 * t * t + db * t ** 3 / 6.0)

    s = h / steps
    checks = []
    for j in range(steps):
        t = j * s
        (v1, w1, th1), (v2, w2, th2), (v3, w3, th3) = at(t), at(t + 0.5 * s), at(t + s)
        if out is not None:
            out.append((t, x, y, th1, v1, w1, a0 + da * t, b0 + db * t))
        x += s / 6.0 * (v1 * cos(th1) + 4.0 * v2 * cos(th2) + v3 * cos(th3))
        y += s / 6.0 * (v1 * sin(th1) + 4.0 * v2 * sin(th2) + v3 * sin(th3))
        checks += [(v2, w2), (v3, w3)]
    v_end, w_end, th_end = at(h)
    return (x, y, th_end, v_end, w_end), checks


def rollout(duration, start, av, aw, steps=CHECKS, out=None):
    """End state (x, y, theta, v, w) and the (v, w) checks of the knots av, aw from ``start`` at rest."""
    h = duration / KNOTS
    x, y, th = start
    v = w = 0.0
    checks = []
    for k in range(KNOTS):
        rows = [] if out is not None else None
        (x, y, th, v, w), c = interval(x, y, th, v, w, av[k], av[k + 1], aw[k], aw[k + 1], h, steps, rows)
        checks += c
        if out is not None:
            out += [(k * h + r[0], *r[1:]) for r in rows]
    return (x, y, th, v, w), checks


def residuals(z, duration, start, goal, limits):
    accel_v, accel_w, v_top = limits
    av, aw = list(z[:KNOTS]) + [goal[5]], list(z[KNOTS:]) + [goal[6]]
    (x, y, th, v, w), checks = rollout(duration, start, av, aw)
    r = [x - goal[0], y - goal[1], math.remainder(th - goal[2], math.tau), v - goal[3], w - goal[4]]
    for a, b in zip(av, aw):
        r += [max(0.0, sa * a / accel_v + sb * b / accel_w - BUDGET) for sa in (1, -1) for sb in (1, -1)]
    for v, w in checks:
        r += [max(0.0, abs(v) - v_top), max(0.0, abs(w) - W_TOP)]
    return [WEIGHT * e for e in r]


def solve(a, b):
    """x of a x = b, Gaussian elimination with partial pivoting."""
    n = len(b)
    m = [row[:] + [b[i]] for i, row in enumerate(a)]
    for c in range(n):
        p = max(range(c, n), key=lambda i: abs(m[i][c]))
        m[c], m[p] = m[p], m[c]
        for i in range(c + 1, n):
            f = m[i][c] / m[c][c]
            for j in range(c, n + 1):
                m[i][j] -= f * m[c][j]
    x = [0.0] * n
    for i in reversed(range(n)):
        x[i] = (m[i][n] - sum(m[i][j] * x[j] for j in range(i + 1, n))) / m[i][i]
    return x


def levenberg_marquardt(z, fun, iterations=60):
    r = fun(z)
    cost, mu = sum(e * e for e in r), 1e-2
    for _ in range(iterations):
        if cost < MET:
            break
        columns = []
        for i in range(len(z)):
            dz = 1e-7 * max(1.0, abs(z[i]))
            zp = z[:]
            zp[i] += dz
            columns.append([(a - b) / dz for a, b in zip(fun(zp), r)])
        jtj = [[sum(a * b for a, b in zip(ci, cj)) for cj in columns] for ci in columns]
        jtr = [sum(a * b for a, b in zip(ci, r)) for ci in columns]
        for _ in range(10):
            step = solve([[jtj[i][j] + (mu * (jtj[i][i] + 1e-9) if i == j else 0.0) for j in range(len(z))]
                          for i in range(len(z))], [-g for g in jtr])
            trial = [a + b for a, b in zip(z, step)]
            r_trial = fun(trial)
            c_trial = sum(e * e for e in r_trial)
            if c_trial < cost:
                z, r, cost, mu = trial, r_trial, c_trial, max(mu / 3.0, 1e-9)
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
        goal = trajectory.sample(duration)
        best = None
        for z0 in ([warm] if warm else []) + list(guesses(*limits[:2])):
            z, cost = levenberg_marquardt(list(z0), lambda z: residuals(z, duration, start, goal, limits))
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
    """Settle time of the law tracking the plan ``found`` as its join (swapped in for the controller's)."""
    duration, z = found
    goal = trajectory.sample(duration)
    rows = []
    rollout(duration, start, list(z[:KNOTS]) + [goal[5]], list(z[KNOTS:]) + [goal[6]],
            steps=round(duration / KNOTS / TABLE_STEP), out=rows)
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
