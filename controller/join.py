"""A planned start: the damped law tracks a joining reference from the robot's first pose to the path.

Far from the reference the kinematic law steers to the reference's heading mirrored about the line of
sight and spins where the reference comes towards the robot (docs/derivation.md section 11); from its
near field it is fast and well damped. At the first sample, if the robot is more than JOIN_DISTANCE
from the path point or faces against the path (|theta_e| > pi/2), :func:`plan` looks for the shortest
join: the robot turns at rest through ``turn`` (bang-bang in angle over ``turn_time``), then drives
along a quintic in position that starts at rest along its heading and ends on the path at
``t_start + duration`` with the path's velocity and acceleration. Every candidate is checked at
JOIN_CHECKS points: speed and turn rate bounded, the accelerations within JOIN_TORQUE of what the
torque limit gives (|v'|/A_v + |w'|/A_w), no stall. The law then starts on its reference (zero
error) and tracks the join in its near field; from ``duration`` on it tracks the path itself
(position, velocity and acceleration continuous there: pose, v, w and v'; w' steps with the jerk).

The plan is a tuple of plain floats, :data:`FIELDS`, so that it is part of the saved controller state;
() is no plan. Standard library only; ``fmu_src/native/src/join.c`` is its C twin, in the same order
of operations.
"""

from math import atan2, cos, pi, sin, sqrt

from .kinematic import wrap_angle
from .trajectories import STOPPED_SPEED, Sampled, faces_against

JOIN_DISTANCE = 1.0  # m: the length scale of the law's error (Gamma = sqrt(1 + rho^2)); nearer facing along, no join
JOIN_STEP = 0.25  # s: the join's duration is the first multiple of this that has a feasible candidate
JOIN_TORQUE = 0.7  # of the accelerations the torque limit gives: the rest is for the disturbance and the law
JOIN_SPEED = 0.9  # of limit.v_max: the law's catch-up term phi1 rides on the join's speed
JOIN_TURN_RATE = 1.5  # rad/s: the most the drive turns
JOIN_START_TURN = 0.3  # rad/s: the turn rate the drive starts with (a step for the velocity loop)
JOIN_STALL = 0.3  # the drive's speed stays above this fraction of min(a0 tau, 0.3 m/s): a heading at all times
JOIN_TURNS = 4  # the turns at rest tried: j pi / JOIN_TURNS for j = 0, 1, -1, ..., JOIN_TURNS, -JOIN_TURNS
JOIN_ACCELERATIONS = (0.2, 0.35, 0.5, 0.7, 1.0, 1.4)  # m/s^2: the drive's initial accelerations tried
JOIN_CHECKS = 60  # intervals of the drive at whose ends a candidate is checked
JOIN_SHORTEST_DRIVE = 0.5  # s

# the join of a start at (x, y, theta); its times count from the first sample (SampledController.t_start)
FIELDS = ("x", "y", "theta", "turn", "turn_time", "heading", "duration",
          "cx0", "cx1", "cx2", "cx3", "cx4", "cx5", "cy0", "cy1", "cy2", "cy3", "cy4", "cy5")


def quintic(p0, v0, a0, p1, v1, a1, h):
    """Coefficients c0..c5 of the quintic with p, p', p'' = (p0, v0, a0) at 0 and (p1, v1, a1) at h."""
    d = p1 - (p0 + v0 * h + 0.5 * a0 * h * h)
    dv = v1 - (v0 + a0 * h)
    da = a1 - a0
    h2 = h * h
    h3 = h2 * h
    return (p0, v0, 0.5 * a0, (10.0 * d - 4.0 * dv * h + 0.5 * da * h2) / h3,
            (-15.0 * d + 7.0 * dv * h - da * h2) / (h3 * h), (6.0 * d - 3.0 * dv * h + 0.5 * da * h2) / (h3 * h2))


def derivatives(c, t):
    """(p, p', p'', p''') of the quintic with coefficients c at t."""
    return (c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * (c[4] + t * c[5])))),
            c[1] + t * (2.0 * c[2] + t * (3.0 * c[3] + t * (4.0 * c[4] + t * 5.0 * c[5]))),
            2.0 * c[2] + t * (6.0 * c[3] + t * (12.0 * c[4] + t * 20.0 * c[5])),
            6.0 * c[3] + t * (24.0 * c[4] + t * 60.0 * c[5]))


def drive(cx, cy, t):
    """(x, y, heading, v, w, v', w') of the drive at t, in the frame of its start; at t = 0 (rest, the
    acceleration along x) the limits of heading, w and w' as t -> 0."""
    x, dx, ddx, dddx = derivatives(cx, t)
    y, dy, ddy, dddy = derivatives(cy, t)
    if t == 0.0:
        a0 = 2.0 * cx[2]
        return x, y, 0.0, 0.0, 3.0 * cy[3] / a0, a0, 8.0 * cy[4] / a0 - 18.0 * cx[3] * cy[3] / (a0 * a0)
    v = sqrt(dx * dx + dy * dy)
    w = (dx * ddy - dy * ddx) / (v * v)
    v_dot = (dx * ddx + dy * ddy) / v
    return x, y, atan2(dy, dx), v, w, v_dot, (dx * dddy - dy * dddx) / (v * v) - 2.0 * w * v_dot / v


def feasible(cx, cy, h, a0, accel_v, accel_w, v_top):
    """Whether the drive of duration h keeps within the bounds of the module docstring."""
    if not abs(3.0 * cy[3] / a0) <= JOIN_START_TURN:
        return False
    for k in range(JOIN_CHECKS + 1):
        t = h * k / JOIN_CHECKS
        v, w, v_dot, w_dot = drive(cx, cy, t)[3:]
        if not (v <= v_top and abs(w) <= JOIN_TURN_RATE and abs(v_dot) / accel_v + abs(w_dot) / accel_w <= JOIN_TORQUE):
            return False
        if k and not v >= JOIN_STALL * min(a0 * t, 0.3):
            return False
    return True


def turn_time(turn, accel_w):
    """The duration of a turn at rest through ``turn`` at JOIN_TORQUE of the angular acceleration."""
    return 2.0 * sqrt(abs(turn) / (JOIN_TORQUE * accel_w))


def turns():
    """The turns at rest tried, smallest first."""
    yield 0.0
    for j in range(1, JOIN_TURNS + 1):
        yield j * pi / JOIN_TURNS
        yield -j * pi / JOIN_TURNS


def plan(trajectory, t, x, y, theta, join_max, model, tau_max, v_max):
    """The join of a run whose first sample at t finds the robot at (x, y, theta), or () (module docstring).

    ``join_max`` bounds its duration (0: no join), ``model`` (NominalModel) and ``tau_max`` give the
    accelerations the actuators allow, ``v_max`` the speed bound.
    """
    if not join_max > 0.0:
        return ()
    xd, yd, thd = trajectory.sample(t)[:3]
    if not (sqrt((xd - x) * (xd - x) + (yd - y) * (yd - y)) > JOIN_DISTANCE or faces_against(thd, theta)):
        return ()
    accel_v, accel_w = tau_max / model.m_half_r, tau_max / model.ib_half_r
    v_top = JOIN_SPEED * v_max
    k = 1
    while k * JOIN_STEP <= join_max:
        duration = k * JOIN_STEP
        k += 1
        if isinstance(trajectory, Sampled) and t + duration > trajectory.t_end:
            break
        xd, yd, thd, vd, wd, vd_dot = trajectory.sample(t + duration, theta)[:6]
        if vd < STOPPED_SPEED:
            continue  # a path at rest there: no velocity to join along
        cd, sd = cos(thd), sin(thd)
        px, py = xd - x, yd - y
        vx, vy = vd * cd, vd * sd
        ax, ay = vd_dot * cd - vd * wd * sd, vd_dot * sd + vd * wd * cd
        for turn in turns():
            rest = turn_time(turn, accel_w)
            h = duration - rest
            if h < JOIN_SHORTEST_DRIVE:
                continue
            heading = theta + turn
            c, s = cos(heading), sin(heading)
            for a0 in JOIN_ACCELERATIONS:
                cx = quintic(0.0, 0.0, a0, c * px + s * py, c * vx + s * vy, c * ax + s * ay, h)
                cy = quintic(0.0, 0.0, 0.0, c * py - s * px, c * vy - s * vx, c * ay - s * ax, h)
                if feasible(cx, cy, h, a0, accel_v, accel_w, v_top):
                    return (x, y, theta, turn, rest, heading, duration) + cx + cy
    return ()


def sample(join, tau):
    """(x_d, y_d, theta_d, v_d, w_d, v_d', w_d') of the join ``tau`` < duration after the first sample."""
    x0, y0, theta, turn, rest, heading = join[:6]
    if tau < rest:
        a = 4.0 * turn / (rest * rest)
        if tau < 0.5 * rest:
            return x0, y0, wrap_angle(theta + 0.5 * a * tau * tau), 0.0, a * tau, 0.0, a
        r = rest - tau
        return x0, y0, wrap_angle(theta + turn - 0.5 * a * r * r), 0.0, a * r, 0.0, -a
    x, y, along, v, w, v_dot, w_dot = drive(join[7:13], join[13:19], tau - rest)
    c, s = cos(heading), sin(heading)
    return x0 + c * x - s * y, y0 + s * x + c * y, wrap_angle(heading + along), v, w, v_dot, w_dot


def duration(join):
    """How long after its first sample the join is tracked (0 without a join)."""
    return join[6] if join else 0.0
