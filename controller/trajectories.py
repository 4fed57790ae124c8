"""Reference trajectories q_d(t) = (x_d, y_d, theta_d) with v_d, w_d and their rates (7).

Every trajectory is a plane curve (x(t), y(t)) with derivatives up to the third; the
unicycle reference follows from them for any curve that does not stop::

    v_d = |(x', y')|            theta_d = atan2(y', x')
    w_d = (x' y'' - y' x'') / v_d^2
    v_d' = (x' x'' + y' y'') / v_d
    w_d' = (x' y''' - y' x''') / v_d^2 - 2 w_d v_d' / v_d

``sample(t)`` returns (x_d, y_d, theta_d, v_d, w_d, v_d', w_d'). The same seven values are the
``desired.*`` signals (:data:`SIGNALS`): the outputs of WMRReference.fmu (:class:`Generator`) and the
controller's inputs for ``trajectory.kind = 'input'``, where a host's planner supplies them sample by
sample. Standard library only: this runs in the FMU step.
"""

import csv
from math import atan2, cos, hypot, sin

from . import bspline

STOPPED_SPEED = 1e-3  # m/s: slower than this, theta_d is undefined
STOP_CHECKS_PER_INTERVAL = 16  # speed checked this often per knot interval of a fitted trajectory

# The seven values of sample(t) as signals (name, attribute, unit, description, start). The start of
# desired.v, -1 m/s, is no reference (the law tracks forward motion, v_d >= 0): a controller with
# trajectory.kind = 'input' whose inputs were never set refuses to start instead of driving to (0, 0).
NOT_SET_SPEED = -1.0
SIGNALS = (
    ("desired.x", "x_d", "m", "reference x position x_d", 0.0),
    ("desired.y", "y_d", "m", "reference y position y_d", 0.0),
    ("desired.theta", "theta_d", "rad", "reference heading theta_d", 0.0),
    ("desired.v", "v_d", "m/s", "reference linear velocity v_d >= 0 (start -1: not set)", NOT_SET_SPEED),
    ("desired.w", "w_d", "rad/s", "reference angular velocity w_d", 0.0),
    ("desired.v_dot", "v_d_dot", "m/s2", "reference linear acceleration v_d'", 0.0),
    ("desired.w_dot", "w_d_dot", "rad/s2", "reference angular acceleration w_d'", 0.0),
)


def unicycle_reference(x, y, dx, dy, ddx, ddy, dddx, dddy):
    """(x_d, y_d, theta_d, v_d, w_d, v_d', w_d') of a curve from its derivatives."""
    vd = hypot(dx, dy)
    if vd < STOPPED_SPEED:
        raise ValueError(f"the reference trajectory stops (speed {vd:.3g} m/s): theta_d is undefined")
    wd = (dx * ddy - dy * ddx) / (vd * vd)
    vd_dot = (dx * ddx + dy * ddy) / vd
    wd_dot = (dx * dddy - dy * dddx) / (vd * vd) - 2.0 * wd * vd_dot / vd
    return x, y, atan2(dy, dx), vd, wd, vd_dot, wd_dot


class Circle:
    """x = x0 + R cos(rate t + phase), y = y0 + R sin(rate t + phase); v_d = R |rate|."""

    def __init__(self, x0, y0, radius, rate, phase):
        if rate == 0.0:
            raise ValueError(f"trajectory.rate must be non-zero for a {type(self).__name__}: "
                             "the reference would stand still")
        self.x0, self.y0, self.radius, self.rate, self.phase = x0, y0, radius, rate, phase

    def sample(self, t):
        u = self.rate * t + self.phase
        c, s = cos(u), sin(u)
        r, w = self.radius, self.rate
        r1, r2, r3 = r * w, r * w * w, r * w * w * w
        return unicycle_reference(self.x0 + r * c, self.y0 + r * s, -r1 * s, r1 * c, -r2 * c, -r2 * s, r3 * s, -r3 * c)


class FigureEight(Circle):
    """Lemniscate of Gerono: x = x0 + R sin u, y = y0 + (R/2) sin 2u, u = rate t + phase."""

    def sample(self, t):
        u = self.rate * t + self.phase
        r, w = self.radius, self.rate
        s1, c1, s2, c2 = sin(u), cos(u), sin(2.0 * u), cos(2.0 * u)
        return unicycle_reference(
            self.x0 + r * s1, self.y0 + 0.5 * r * s2,
            r * w * c1, r * w * c2,
            -r * w * w * s1, -2.0 * r * w * w * s2,
            -r * w * w * w * c1, -4.0 * r * w * w * w * c2)


class Line:
    """Straight line from (x0, y0) along ``heading`` at constant ``speed``."""

    def __init__(self, x0, y0, heading, speed):
        self.x0, self.y0 = x0, y0
        self.dx, self.dy = speed * cos(heading), speed * sin(heading)

    def sample(self, t):
        return unicycle_reference(self.x0 + self.dx * t, self.y0 + self.dy * t, self.dx, self.dy, 0.0, 0.0, 0.0, 0.0)


class Sampled:
    """A user trajectory: least-squares quintic B-splines of (t, x, y) samples (controller/bspline.py).

    The knots are ``time_scale`` apart whatever the sample rate, so 10 Hz and 1 kHz samples of
    one path, rounded or noisy, give the same reference to within the samples' own error.
    """

    def __init__(self, ts, xs, ys, time_scale, source="samples"):
        if len(ts) < 4:
            raise ValueError(f"{source}: a trajectory needs at least 4 samples of (t, x, y), got {len(ts)}")
        for i in range(1, len(ts)):
            if not ts[i] > ts[i - 1]:
                raise ValueError(f"{source}: time must increase strictly, but sample {i} has t = {ts[i]!r} "
                                 f"after t = {ts[i - 1]!r}")
        self.t_start, self.t_end = ts[0], ts[-1]
        try:
            self._t0, self._h, (self._x, self._y) = bspline.fit(ts, [xs, ys], time_scale)
        except ValueError as error:
            raise ValueError(f"{source}: {error}") from None
        checks = STOP_CHECKS_PER_INTERVAL * len(self._x)
        for i in range(checks + 1):
            t = self.t_start + (self.t_end - self.t_start) * i / checks
            speed = hypot(bspline.evaluate(self._x, self._t0, self._h, t)[1],
                          bspline.evaluate(self._y, self._t0, self._h, t)[1])
            if speed < STOPPED_SPEED:
                raise ValueError(f"{source}: the fitted trajectory stops near t = {t:.6g} s (speed {speed:.3g} m/s): "
                                 "theta_d is undefined where the speed is zero")

    def sample(self, t):
        if not self.t_start <= t <= self.t_end:
            raise ValueError(f"t = {t!r} s is outside the trajectory samples [{self.t_start}, {self.t_end}] s")
        x, dx, ddx, dddx = bspline.evaluate(self._x, self._t0, self._h, t)
        y, dy, ddy, dddy = bspline.evaluate(self._y, self._t0, self._h, t)
        return unicycle_reference(x, y, dx, dy, ddx, ddy, dddx, dddy)


def read_csv(path, time_scale):
    """A :class:`Sampled` trajectory from a CSV file with columns t, x, y (a header row is allowed).

    ``time_scale`` (s) is the knot spacing of the fit (``trajectory.fit_time_scale``).
    """
    ts, xs, ys = [], [], []
    try:
        with open(path, newline="") as f:
            for row_number, row in enumerate(csv.reader(f), start=1):
                if not row or row[0].strip().startswith("#"):
                    continue
                try:
                    t, x, y = (float(v) for v in row[:3])
                except ValueError:
                    if row_number == 1:
                        continue  # header
                    raise ValueError(f"{path}:{row_number}: expected three numbers t, x, y, got {row!r}") from None
                ts.append(t)
                xs.append(x)
                ys.append(y)
    except OSError as error:
        raise ValueError(f"cannot read trajectory file {path!r}: {error.strerror}") from None
    return Sampled(ts, xs, ys, time_scale, source=str(path))


def from_parameters(p):
    """The trajectory that the controller parameters ``p`` describe."""
    kind = p["trajectory.kind"]
    if kind == "circle":
        return Circle(p["trajectory.x0"], p["trajectory.y0"], p["trajectory.radius"], p["trajectory.rate"],
                      p["trajectory.phase"])
    if kind == "figure-eight":
        return FigureEight(p["trajectory.x0"], p["trajectory.y0"], p["trajectory.radius"], p["trajectory.rate"],
                           p["trajectory.phase"])
    if kind == "line":
        return Line(p["trajectory.x0"], p["trajectory.y0"], p["trajectory.heading"], p["trajectory.speed"])
    if kind == "csv":
        if not p["trajectory.file"]:
            raise ValueError("trajectory.kind = 'csv' needs trajectory.file, the path of a CSV of t, x, y")
        return read_csv(p["trajectory.file"], p["trajectory.fit_time_scale"])
    if kind == "input":
        raise ValueError("trajectory.kind = 'input' has no trajectory to generate: the reference is the "
                         "controller's desired.* inputs (connect WMRReference.fmu or a planner to them)")
    raise ValueError(f"unknown trajectory.kind {kind!r}")


class Generator:
    """A trajectory as a signal source (WMRReference.fmu): the seven values of its last sample.

    ``sample(t)`` evaluates the trajectory that the ``trajectory.*`` parameters ``p`` describe at t;
    the attributes of :data:`SIGNALS` hold the result.
    """

    STATE = ("t",) + tuple(signal[1] for signal in SIGNALS)

    def __init__(self, p_or_trajectory):
        is_trajectory = hasattr(p_or_trajectory, "sample")
        self.trajectory = p_or_trajectory if is_trajectory else from_parameters(p_or_trajectory)
        self.t = None
        for _, attribute, _, _, start in SIGNALS:
            setattr(self, attribute, start)

    def sample(self, t):
        (self.x_d, self.y_d, self.theta_d, self.v_d, self.w_d, self.v_d_dot,
         self.w_d_dot) = self.trajectory.sample(t)
        self.t = t

    def reset(self, t):
        """The sample at t, or the start values where the trajectory is not defined at t."""
        try:
            self.sample(t)
        except ValueError:
            self.__init__(self.trajectory)

    def get_state(self):
        return tuple(getattr(self, name) for name in self.STATE)

    def set_state(self, state):
        if len(state) != len(self.STATE):
            raise ValueError(f"reference state has {len(self.STATE)} values, got {len(state)}")
        for name, value in zip(self.STATE, state):
            setattr(self, name, value)
