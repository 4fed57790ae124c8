"""Reference trajectories q_d(t) = (x_d, y_d, theta_d) with v_d, w_d and their rates (7).

Every trajectory is a plane curve (x(t), y(t)) with derivatives up to the third; the
unicycle reference follows from them for any curve that does not stop::

    v_d = |(x', y')|            theta_d = atan2(y', x')
    w_d = (x' y'' - y' x'') / v_d^2
    v_d' = (x' x'' + y' y'') / v_d
    w_d' = (x' y''' - y' x''') / v_d^2 - 2 w_d v_d' / v_d

``sample(t)`` returns (x_d, y_d, theta_d, v_d, w_d, v_d', w_d'). Standard library only:
this runs in the controller FMU step.
"""

import csv
from bisect import bisect_right
from math import atan2, cos, hypot, sin

STOPPED_SPEED = 1e-3  # m/s: slower than this, theta_d is undefined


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


class NaturalCubicSpline:
    """Natural cubic spline through (t_i, y_i), with derivatives up to the third."""

    def __init__(self, ts, ys):
        n = len(ts) - 1
        h = [ts[i + 1] - ts[i] for i in range(n)]
        # Thomas algorithm for the second derivatives m_1..m_{n-1}; m_0 = m_n = 0 (natural ends)
        m = [0.0] * (n + 1)
        diag, rhs = [0.0] * (n + 1), [0.0] * (n + 1)
        for i in range(1, n):
            diag[i] = 2.0 * (h[i - 1] + h[i])
            rhs[i] = 6.0 * ((ys[i + 1] - ys[i]) / h[i] - (ys[i] - ys[i - 1]) / h[i - 1])
        for i in range(2, n):
            f = h[i - 1] / diag[i - 1]
            diag[i] -= f * h[i - 1]
            rhs[i] -= f * rhs[i - 1]
        for i in range(n - 1, 0, -1):
            m[i] = (rhs[i] - h[i] * m[i + 1]) / diag[i]
        self.ts, self.ys, self.h, self.m = list(ts), list(ys), h, m

    def derivatives(self, t):
        """(y, y', y'', y''') at t; t must lie within the sample times."""
        i = min(max(bisect_right(self.ts, t) - 1, 0), len(self.h) - 1)
        h, m0, m1 = self.h[i], self.m[i], self.m[i + 1]
        a, b = self.ts[i + 1] - t, t - self.ts[i]
        y0, y1 = self.ys[i], self.ys[i + 1]
        y = (m0 * a ** 3 + m1 * b ** 3) / (6.0 * h) + (y0 / h - m0 * h / 6.0) * a + (y1 / h - m1 * h / 6.0) * b
        dy = (-m0 * a * a + m1 * b * b) / (2.0 * h) + (y1 - y0) / h - (m1 - m0) * h / 6.0
        ddy = (m0 * a + m1 * b) / h
        return y, dy, ddy, (m1 - m0) / h


class Sampled:
    """A user trajectory: natural cubic splines through (t, x, y) samples."""

    def __init__(self, ts, xs, ys, source="samples"):
        if len(ts) < 4:
            raise ValueError(f"{source}: a trajectory needs at least 4 samples of (t, x, y), got {len(ts)}")
        for i in range(1, len(ts)):
            if not ts[i] > ts[i - 1]:
                raise ValueError(f"{source}: time must increase strictly, but sample {i} has t = {ts[i]!r} "
                                 f"after t = {ts[i - 1]!r}")
        self.t_start, self.t_end = ts[0], ts[-1]
        self.x, self.y = NaturalCubicSpline(ts, xs), NaturalCubicSpline(ts, ys)
        for i in range(len(ts) - 1):
            # a stop shows as two samples in one place, or as a slow spline between or at samples
            mean_speed = hypot(xs[i + 1] - xs[i], ys[i + 1] - ys[i]) / (ts[i + 1] - ts[i])
            speeds = [hypot(self.x.derivatives(t)[1], self.y.derivatives(t)[1])
                      for t in (ts[i], 0.5 * (ts[i] + ts[i + 1]), ts[i + 1])]
            if min(mean_speed, *speeds) < STOPPED_SPEED:
                raise ValueError(f"{source}: the trajectory stops between samples {i} and {i + 1} "
                                 f"(t = {ts[i]!r} to {ts[i + 1]!r}): theta_d is undefined where the speed is zero")

    def sample(self, t):
        if not self.t_start <= t <= self.t_end:
            raise ValueError(f"t = {t!r} s is outside the trajectory samples [{self.t_start}, {self.t_end}] s")
        x, dx, ddx, dddx = self.x.derivatives(t)
        y, dy, ddy, dddy = self.y.derivatives(t)
        return unicycle_reference(x, y, dx, dy, ddx, ddy, dddx, dddy)


def read_csv(path):
    """A :class:`Sampled` trajectory from a CSV file with columns t, x, y (a header row is allowed)."""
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
    return Sampled(ts, xs, ys, source=str(path))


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
        return read_csv(p["trajectory.file"])
    raise ValueError(f"unknown trajectory.kind {kind!r}")
