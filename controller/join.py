"""A planned start: the damped law tracks a joining reference from the robot's first pose to the path.

Far from the reference the kinematic law steers to the reference's heading mirrored about the line of
sight and spins where the reference comes towards the robot (docs/derivation.md section 11); from its
near field it is fast and well damped, but from rest it falls behind a moving reference before it catches
up (from the path point itself 11.7 s on paper-circle). So at the first sample, wherever the robot is,
:func:`plan` looks for the shortest join it can find: a unicycle motion whose
accelerations (v', w') are piecewise linear on JOIN_KNOTS equal intervals, starting at the robot's pose
and speeds and ending at ``t_start + duration`` on the path's pose, v, w, v' and w'. Within it every knot
keeps |v'|/A_v + |w'|/A_w <= JOIN_TORQUE (A_v, A_w: the accelerations the torque limit gives; exact
between knots, the accelerations being linear there), and |v| <= JOIN_SPEED v_max, |w| <= JOIN_TURN_RATE
at the middle and end of each of the JOIN_STEPS Simpson steps per interval (which also integrate x, y).
It may reverse: nothing keeps v > 0.

For a given duration, Levenberg-Marquardt minimises the squares of the end errors and of the violated
bounds over the 2 JOIN_KNOTS free knots (the last pair is the path's v', w') from fixed initial guesses;
v, w and theta are linear in the knots, so the derivatives are exact (x, y are sums over the Simpson
nodes). The longest duration allowed is tried first, then JOIN_BISECTIONS halvings of the interval between
JOIN_SHORTEST (or the longest that failed) and the shortest met; a duration at which the path itself is beyond
the join's bounds (a turn on the spot faster than JOIN_TURN_RATE) sends the search sooner. Nothing is random,
so the plan is a function of its inputs. The law then starts on its reference
(zero error) and tracks the join; from ``duration`` on it tracks the path itself (pose, velocities and
accelerations continuous there).

The plan is a tuple of plain floats, :data:`FIELDS`, so that it is part of the saved controller state;
() is no plan. Standard library only; ``fmu_src/native/controller/join.c`` is its C twin, in the same order
of operations.
"""

from math import copysign, cos, remainder, sin

from .bspline import banded_cholesky, banded_solve
from .kinematic import wrap_angle
from .trajectories import Sampled

JOIN_KNOTS = 10  # equal intervals of the piecewise-linear accelerations
JOIN_STEPS = 6  # Simpson steps per interval: x, y integrated, |v| and |w| checked at each step's middle and end
JOIN_TORQUE = 0.7  # of the accelerations the torque limit gives: the rest is for the disturbance and the law
JOIN_SPEED = 0.9  # of limit.v_max: the law's catch-up term phi1 rides on the join's speed
JOIN_TURN_RATE = 1.5  # rad/s: the most the join turns
JOIN_SHORTEST = 0.5  # s: the bisection's lower end
JOIN_BISECTIONS = 7  # halvings of the duration between JOIN_SHORTEST and the longest allowed
JOIN_ITERATIONS = 60  # Levenberg-Marquardt iterations per initial guess
JOIN_DAMPINGS = 10  # damping increases tried per iteration before giving up on a guess
JOIN_MET = 1e-14  # the sum of squared residuals (m^2, rad^2, (m/s)^2, ...) at which a duration is met
JOIN_PIVOT = 1e-9  # added to each diagonal before it is damped: a variable the residuals do not see stays put

# the knot states (pose and speeds) at the interval ends, then the knots of the accelerations; times count
# from the first sample (DampedLaw.t_start)
STATE_NAMES = ("x", "y", "theta", "v", "w")
FIELDS = (("duration",) + tuple(f"{name}{k}" for k in range(JOIN_KNOTS + 1) for name in STATE_NAMES)
          + tuple(f"v_dot{k}" for k in range(JOIN_KNOTS + 1)) + tuple(f"w_dot{k}" for k in range(JOIN_KNOTS + 1)))
_STATES = 1  # position of x0 in FIELDS
_V_DOT = _STATES + 5 * (JOIN_KNOTS + 1)
_W_DOT = _V_DOT + JOIN_KNOTS + 1


def hat_integrals(k, t, h):
    """(first, second) integral from 0 to t of the hat function of knot k (knots h apart, the first at 0):
    v - v0 and theta - theta0 - w0 t are these times the knots of v' and w'."""
    peak = k * h
    if k >= 1:
        if t <= peak - h:
            return 0.0, 0.0
        if t <= peak:
            u = t - peak + h
            return u * u / (2.0 * h), u * u * u / (6.0 * h)
        first, second = 0.5 * h, h * h / 6.0
    else:
        first = second = 0.0
    if t <= peak + h:
        u = t - peak
        return first + u - u * u / (2.0 * h), second + first * u + 0.5 * u * u - u * u * u / (6.0 * h)
    second = second + first * h + h * h / 3.0
    first = first + 0.5 * h
    return first, second + first * (t - peak - h)


def motion(theta, v, w, a0, a1, b0, b1, h, u):
    """(theta, v, w, v', w') at u into an interval of length h that starts with (theta, v, w) and whose
    accelerations go linearly from (a0, b0) to (a1, b1)."""
    da, db = (a1 - a0) / h, (b1 - b0) / h
    return (theta + u * (w + u * (0.5 * b0 + u * db / 6.0)), v + u * (a0 + 0.5 * u * da),
            w + u * (b0 + 0.5 * u * db), a0 + u * da, b0 + u * db)


def velocity(theta, v, w, a0, a1, b0, b1, h, u):
    """(x', y') = (v cos theta, v sin theta) at u into the interval of :func:`motion`."""
    th, v_u = motion(theta, v, w, a0, a1, b0, b1, h, u)[:2]
    return v_u * cos(th), v_u * sin(th)


def simpson_step(x, y, start, theta, v, w, a0, a1, b0, b1, h, u0, u1):
    """(x, y, (x', y') at u1) after Simpson's rule from u0 to u1 into the interval of :func:`motion`, from
    (x, y) and ``start`` = (x', y') at u0: consecutive steps share their end points."""
    th1, v1 = motion(theta, v, w, a0, a1, b0, b1, h, 0.5 * (u0 + u1))[:2]
    end = velocity(theta, v, w, a0, a1, b0, b1, h, u1)
    s = (u1 - u0) / 6.0
    return (x + s * (start[0] + 4.0 * v1 * cos(th1) + end[0]), y + s * (start[1] + 4.0 * v1 * sin(th1) + end[1]),
            end)


def knot_states(x, y, theta, v, w, av, aw, duration):
    """The tuple of FIELDS of the join from (x, y, theta, v, w) with the knots av, aw of v', w'."""
    h = duration / JOIN_KNOTS
    s = h / JOIN_STEPS
    states = [x, y, theta, v, w]
    for k in range(JOIN_KNOTS):
        rate = velocity(theta, v, w, av[k], av[k + 1], aw[k], aw[k + 1], h, 0.0)
        for i in range(JOIN_STEPS):
            x, y, rate = simpson_step(x, y, rate, theta, v, w, av[k], av[k + 1], aw[k], aw[k + 1], h, i * s,
                                      (i + 1) * s)
        theta, v, w = motion(theta, v, w, av[k], av[k + 1], aw[k], aw[k + 1], h, h)[:3]
        states += [x, y, theta, v, w]
    return (duration,) + tuple(states) + tuple(av) + tuple(aw)


def sample(join, tau):
    """(x_d, y_d, theta_d, v_d, w_d, v_d', w_d') of the join ``tau`` (0 <= tau < duration) after the first
    sample: from the state at the knot before tau, by the plan's own Simpson steps."""
    duration = join[0]
    h = duration / JOIN_KNOTS
    s = h / JOIN_STEPS
    k = min(int(tau / h), JOIN_KNOTS - 1)
    x, y, theta, v, w = join[_STATES + 5 * k:_STATES + 5 * k + 5]
    a0, a1, b0, b1 = join[_V_DOT + k], join[_V_DOT + k + 1], join[_W_DOT + k], join[_W_DOT + k + 1]
    u = tau - k * h
    steps = min(int(u / s), JOIN_STEPS - 1)
    rate = velocity(theta, v, w, a0, a1, b0, b1, h, 0.0)
    for i in range(steps):
        x, y, rate = simpson_step(x, y, rate, theta, v, w, a0, a1, b0, b1, h, i * s, (i + 1) * s)
    x, y, _ = simpson_step(x, y, rate, theta, v, w, a0, a1, b0, b1, h, steps * s, u)
    th, v_u, w_u, v_dot, w_dot = motion(theta, v, w, a0, a1, b0, b1, h, u)
    return x, y, wrap_angle(th), v_u, w_u, v_dot, w_dot


def duration(join):
    """How long after its first sample the join is tracked (0 without a join)."""
    return join[0] if join else 0.0


class Problem:
    """A join of fixed duration: the start, the goal (the path at its end), the limits, and the Simpson nodes
    with the hat integrals of every knot there (what the residuals' derivatives are made of)."""

    def __init__(self, start, goal, limits, duration):
        self.start, self.goal, self.limits = start, goal, limits
        h = duration / JOIN_KNOTS
        self.h = h
        half = h / (2 * JOIN_STEPS)
        nodes = 2 * JOIN_STEPS * JOIN_KNOTS + 1
        self.weights = [(1.0 if n in (0, nodes - 1) else 4.0 if n % 2 else 2.0) * half / 3.0 for n in range(nodes)]
        # the knots a node's rates depend on: those whose hat has begun, 0 .. (its interval + 1)
        self.reach = [min(n // (2 * JOIN_STEPS) + 2, JOIN_KNOTS) for n in range(nodes)]
        self.first, self.second = [], []
        for n in range(nodes):
            pairs = [hat_integrals(k, n * half, h) for k in range(JOIN_KNOTS)]
            self.first.append([p[0] for p in pairs])
            self.second.append([p[1] for p in pairs])


def residuals(z, problem, jacobian):
    """(sum of squares, [(residual, [(variable, derivative)])]) of the knots z (v' then w' at knots 0 ..
    JOIN_KNOTS - 1): the violated bounds along the join, then the end errors, then the violated acceleration
    budgets. Without ``jacobian`` the rows are not built."""
    x0, y0, theta0, v0, w0 = problem.start
    accel_v, accel_w, v_top = problem.limits
    n_knots, h = JOIN_KNOTS, problem.h
    av, aw = z[:n_knots] + [problem.goal[5]], z[n_knots:] + [problem.goal[6]]
    x, y = x0, y0
    gx, gy = [0.0] * (2 * n_knots), [0.0] * (2 * n_knots)
    rows = []
    cost = 0.0
    theta, v, w = theta0, v0, w0
    node = 0
    for k in range(n_knots):
        for j in range(2 * JOIN_STEPS + (k == n_knots - 1)):
            u = j * h / (2 * JOIN_STEPS)
            th, v_n, w_n = motion(theta, v, w, av[k], av[k + 1], aw[k], aw[k + 1], h, u)[:3]
            c, s = cos(th), sin(th)
            weight = problem.weights[node]
            x += weight * v_n * c
            y += weight * v_n * s
            if jacobian:
                first, second, reach = problem.first[node], problem.second[node], problem.reach[node]
                wc, ws, wvs, wvc = weight * c, weight * s, weight * v_n * s, weight * v_n * c
                for i in range(reach):
                    gx[i] += wc * first[i]
                    gy[i] += ws * first[i]
                    gx[n_knots + i] -= wvs * second[i]
                    gy[n_knots + i] += wvc * second[i]
            if node:  # the start is the robot's: nothing to check there
                excess = abs(v_n) - v_top
                if excess > 0.0:
                    cost += excess * excess
                    if jacobian:
                        rows.append((excess, [(i, copysign(first[i], v_n)) for i in range(reach)]))
                excess = abs(w_n) - JOIN_TURN_RATE
                if excess > 0.0:
                    cost += excess * excess
                    if jacobian:
                        rows.append((excess, [(n_knots + i, copysign(first[i], w_n)) for i in range(reach)]))
            node += 1
        theta, v, w = motion(theta, v, w, av[k], av[k + 1], aw[k], aw[k + 1], h, h)[:3]
    xg, yg, thg, vg, wg = problem.goal[:5]
    end = (x - xg, y - yg, remainder(theta - thg, 6.283185307179586), v - vg, w - wg)
    for r in end:
        cost += r * r
    if jacobian:
        first, second = problem.first[node - 1], problem.second[node - 1]
        rows.append((end[0], list(enumerate(gx))))
        rows.append((end[1], list(enumerate(gy))))
        rows.append((end[2], [(n_knots + i, second[i]) for i in range(n_knots)]))
        rows.append((end[3], [(i, first[i]) for i in range(n_knots)]))
        rows.append((end[4], [(n_knots + i, first[i]) for i in range(n_knots)]))
    for k in range(n_knots):  # the last knot is the path's: no variable
        for sa in (1.0, -1.0):
            for sb in (1.0, -1.0):
                excess = sa * av[k] / accel_v + sb * aw[k] / accel_w - JOIN_TORQUE
                if excess > 0.0:
                    cost += excess * excess
                    if jacobian:
                        rows.append((excess, [(k, sa / accel_v), (n_knots + k, sb / accel_w)]))
    return cost, rows


def levenberg_marquardt(z, problem):
    """The knots from z that the damped Gauss-Newton steps reach, and their sum of squares."""
    n = 2 * JOIN_KNOTS
    cost, rows = residuals(z, problem, True)
    mu = 1e-2
    for _ in range(JOIN_ITERATIONS):
        if cost < JOIN_MET:
            break
        jtj, jtr = [[0.0] * n for _ in range(n)], [0.0] * n
        for r, grad in rows:  # the upper triangle: the variables of a row come in increasing order
            for a, (i, gi) in enumerate(grad):
                jtr[i] -= gi * r
                row = jtj[i]
                for j, gj in grad[a:]:
                    row[j] += gi * gj
        for _ in range(JOIN_DAMPINGS):
            band = [[jtj[i][i] + mu * (jtj[i][i] + JOIN_PIVOT)] + jtj[i][i + 1:] for i in range(n)]
            try:
                step = banded_solve(banded_cholesky(band, n - 1), n - 1, jtr)
            except ValueError:  # numerically singular at this damping: damp more
                mu *= 4.0
                continue
            trial = [a + b for a, b in zip(z, step)]
            cost_trial = residuals(trial, problem, False)[0]
            if cost_trial < cost:
                z, mu = trial, max(mu / 3.0, 1e-9)
                cost, rows = residuals(z, problem, True)
                break
            mu *= 4.0
        else:
            break
    return z, cost


def guesses(accel_v, accel_w):
    """Initial knots: at rest; for each turn direction, forward, and back then forward."""
    n = JOIN_KNOTS
    yield [0.0] * (2 * n)
    for sign in (1.0, -1.0):
        turn = [sign * 0.5 * accel_w] * 3 + [0.0] * (n - 3)
        yield [0.2 * accel_v] * 2 + [0.0] * (n - 2) + turn
        yield [-0.2 * accel_v] * 2 + [0.2 * accel_v] * 2 + [0.0] * (n - 4) + turn


def attempt(start, goal, limits, duration, warm):
    """(knots, sum of squares) of the best join of this duration to ``goal`` from the guesses (``warm`` first, if
    any)."""
    problem = Problem(start, goal, limits, duration)
    best = None
    for z0 in ([warm] if warm else []) + list(guesses(limits[0], limits[1])):
        z, cost = levenberg_marquardt(list(z0), problem)
        if best is None or cost < best[1]:
            best = (z, cost)
        if cost < JOIN_MET:
            break
    return best


def within(goal, limits):
    """Whether the path's state ``goal`` keeps the join's bounds (else no join ends there)."""
    accel_v, accel_w, v_top = limits
    return (abs(goal[3]) <= v_top and abs(goal[4]) <= JOIN_TURN_RATE
            and abs(goal[5]) / accel_v + abs(goal[6]) / accel_w <= JOIN_TORQUE)


def plan(trajectory, t, x, y, theta, v, w, join_max, model, tau_max, v_max):
    """The join of a run whose first sample at t finds the robot at (x, y, theta) with speeds (v, w), or ()
    (module docstring).

    ``join_max`` bounds its duration (0: no join), ``model`` (NominalModel) and ``tau_max`` give the
    accelerations the actuators allow, ``v_max`` the speed bound. A plan is a function of these alone, so the
    last PLANS_KEPT are kept: runs that differ only in their gains (a tuning, a sweep) plan once per start.
    """
    if not join_max > 0.0:
        return ()
    key = (trajectory.key, t, x, y, theta, v, w, join_max, model.m_half_r, model.ib_half_r, tau_max, v_max)
    if key not in _plans:
        if len(_plans) >= PLANS_KEPT:
            del _plans[next(iter(_plans))]  # the oldest
        _plans[key] = _plan(trajectory, t, x, y, theta, v, w, join_max, model, tau_max, v_max)
    return _plans[key]


PLANS_KEPT = 64  # a tuning plans a few starts many times; a key holds a CSV path's samples, so not many more
_plans = {}


def _plan(trajectory, t, x, y, theta, v, w, join_max, model, tau_max, v_max):
    longest = min(join_max, trajectory.t_end - t) if isinstance(trajectory, Sampled) else join_max
    if not longest > JOIN_SHORTEST:
        return ()
    start = (x, y, theta, v, w)
    limits = (tau_max / model.m_half_r, tau_max / model.ib_half_r, JOIN_SPEED * v_max)
    # the longest first, then bisection between the longest that failed and the shortest met; where the path
    # itself is beyond the join's bounds (a turn on the spot faster than it) sooner ones are looked for
    low, high, middle = JOIN_SHORTEST, longest, longest
    found = None
    for probe in range(JOIN_BISECTIONS + 1):
        goal = trajectory.sample(t + middle, theta)
        if not within(goal, limits):
            high = middle
        else:
            z, cost = attempt(start, goal, limits, middle, found[1] if found else None)
            if cost < JOIN_MET:
                found, high = (middle, z, goal), middle
            elif probe == 0:
                return ()  # not even the longest: the path moves away faster than a join can catch it
            else:
                low = middle
        middle = 0.5 * (low + high)
    if found is None:
        return ()
    middle, z, goal = found
    n = JOIN_KNOTS
    return knot_states(x, y, theta, v, w, z[:n] + [goal[5]], z[n:] + [goal[6]], middle)
