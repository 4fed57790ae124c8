"""Reference trajectories q_d(t) = (x_d, y_d, theta_d) with v_d, w_d and their rates (7).

Every trajectory is a plane curve (x(t), y(t)) with derivatives up to the third; the
unicycle reference follows from them where the curve moves::

    v_d = |(x', y')|            theta_d = atan2(y', x')
    w_d = (x' y'' - y' x'') / v_d^2
    v_d' = (x' x'' + y' y'') / v_d
    w_d' = (x' y''' - y' x''') / v_d^2 - 2 w_d v_d' / v_d

Where the curve is slower than STOPPED_SPEED it stands still (docs/derivation.md, "References
that stop"): theta_d, w_d and w_d' are undefined at v_d = 0 (the formulas divide by v_d^2), so
the reference keeps a heading, the one it had when it last moved (a memory of one angle, the
previous theta_d), turns no more and moves, if at all, only forward along it::

    theta_d = theta_held,   u = (cos theta_held, sin theta_held),   w_d = w_d' = 0
    v_d = (x', y') . u,   v_d' = (x'', y'') . u      where (x', y') . u > 0, else v_d = v_d' = 0

(v_d and v_d' are then the motion along the held heading, the exact rates of each other, and
v_d is continuous where the reference comes to rest.) ``sample(t, heading)`` returns
(x_d, y_d, theta_d, v_d, w_d, v_d', w_d'); ``heading`` is the previous theta_d, or None at the
first sample. A sampled (CSV) path also finds where its samples stand still and holds those
stops exactly (:class:`Sampled`). The same seven values are the ``desired.*`` signals
(:data:`SIGNALS`): the outputs of WMRReference.fmu (:class:`Generator`, which keeps its own
previous theta_d) and the controller's inputs for ``trajectory.kind = 'input'``, where a host's
planner supplies them sample by sample (the heading given, at rest too). Standard library only:
this runs in the FMU step.
"""

import os
from bisect import bisect_right
from math import atan2, cos, hypot, isfinite, sin

from . import bspline
from .kinematic import wrap_angle
from .parameters import DEFAULTS

STOPPED_SPEED = 0.01  # m/s: slower than this the reference stands still (its heading is held)
STOP_CHECKS_PER_INTERVAL = 16  # speed checked this often per knot interval when looking for a heading
HEADING_BISECTIONS = 40  # halvings of the check interval that holds the time where a fitted path starts to move
STOP_DURATION = 0.5  # s: samples that stay within trajectory.stop_radius this long are a stop
STOP_TRIM = 0.25  # a stop holds the samples within this fraction of trajectory.stop_radius of its point
END_TOLERANCE = 1e-3  # of the sample period: how far past its last sample a sampled path reads as that sample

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


def unicycle_reference(x, y, dx, dy, ddx, ddy, dddx, dddy, heading=None):
    """(x_d, y_d, theta_d, v_d, w_d, v_d', w_d') of a curve from its derivatives.

    ``heading`` is the heading a stopped reference keeps (the previous theta_d): where the speed is
    below STOPPED_SPEED it is theta_d, and the reference moves only forward along it. The stop
    handling of any reference derived from a path sampled in time (a fitted path here and in
    WMRReference.fmu, a planner of your own that gives positions and their derivatives).
    """
    vd = hypot(dx, dy)
    if vd < STOPPED_SPEED:
        if heading is None:
            raise ValueError(f"the reference trajectory stands still at its first sample (speed {vd:.3g} m/s): "
                             "it has no heading yet")
        c, s = cos(heading), sin(heading)
        along = dx * c + dy * s
        if along > 0.0:
            return x, y, heading, along, 0.0, ddx * c + ddy * s, 0.0
        return x, y, heading, 0.0, 0.0, 0.0, 0.0
    wd = (dx * ddy - dy * ddx) / (vd * vd)
    vd_dot = (dx * ddx + dy * ddy) / vd
    wd_dot = (dx * dddy - dy * dddx) / (vd * vd) - 2.0 * wd * vd_dot / vd
    return x, y, atan2(dy, dx), vd, wd, vd_dot, wd_dot


def cruising(speeds):
    """Which of a reference's speeds, sampled in time order, cruise: neither stopped (below STOPPED_SPEED)
    nor on the ramp from or to a stop (the rise after a stop up to its first peak, the fall from the
    last peak before the next). A stop needs its ramps, and no positive v_min bounds them: condition
    (25.2) and the kinematic modes are taken over the cruising samples (docs/derivation.md)."""
    n = len(speeds)
    flags = [v >= STOPPED_SPEED for v in speeds]
    i = 0
    while i < n:
        if not flags[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and flags[j + 1]:
            j += 1
        first, last = i, j
        if i > 0:
            while first < last and speeds[first + 1] >= speeds[first]:
                first += 1
        if j < n - 1:
            while last > first and speeds[last - 1] >= speeds[last]:
                last -= 1
        for k in range(i, j + 1):
            flags[k] = first <= k <= last
        i = j + 1
    return flags


def sample_run(trajectory, t_start, t_end, samples):
    """``trajectory.sample`` at ``samples`` times in [t_start, t_end], each given the heading of the one before."""
    span, rows, heading = t_end - t_start, [], None
    for i in range(samples):
        row = trajectory.sample(t_start + span * i / (samples - 1), heading)
        heading = row[2]
        rows.append(row)
    return rows


class Circle:
    """x = x0 + R cos(rate t + phase), y = y0 + R sin(rate t + phase); v_d = R |rate|."""

    def __init__(self, x0, y0, radius, rate, phase):
        if rate == 0.0:
            raise ValueError(f"trajectory.rate must be non-zero for a {type(self).__name__}: "
                             "the reference would stand still")
        self.x0, self.y0, self.radius, self.rate, self.phase = x0, y0, radius, rate, phase
        self.key = (type(self).__name__, x0, y0, radius, rate, phase)  # what the path is: equal keys, equal paths

    def sample(self, t, heading=None):
        u = self.rate * t + self.phase
        c, s = cos(u), sin(u)
        r, w = self.radius, self.rate
        r1, r2, r3 = r * w, r * w * w, r * w * w * w
        return unicycle_reference(self.x0 + r * c, self.y0 + r * s, -r1 * s, r1 * c, -r2 * c, -r2 * s, r3 * s, -r3 * c,
                                  heading)


class FigureEight(Circle):
    """Lemniscate of Gerono: x = x0 + R sin u, y = y0 + (R/2) sin 2u, u = rate t + phase."""

    def sample(self, t, heading=None):
        u = self.rate * t + self.phase
        r, w = self.radius, self.rate
        s1, c1, s2, c2 = sin(u), cos(u), sin(2.0 * u), cos(2.0 * u)
        return unicycle_reference(
            self.x0 + r * s1, self.y0 + 0.5 * r * s2,
            r * w * c1, r * w * c2,
            -r * w * w * s1, -2.0 * r * w * w * s2,
            -r * w * w * w * c1, -4.0 * r * w * w * w * c2, heading)


class Line:
    """Straight line from (x0, y0) along ``heading`` at constant ``speed``."""

    def __init__(self, x0, y0, heading, speed):
        self.x0, self.y0 = x0, y0
        self.dx, self.dy = speed * cos(heading), speed * sin(heading)
        self.key = ("Line", x0, y0, heading, speed)

    def sample(self, t, heading=None):
        return unicycle_reference(self.x0 + self.dx * t, self.y0 + self.dy * t, self.dx, self.dy, 0.0, 0.0, 0.0, 0.0,
                                  heading)


def mean(values):
    total = 0.0  # left to right, as the C twin: sum() of floats is compensated from Python 3.12 on
    for v in values:
        total += v
    return total / len(values)


def rest_spans(ts, xs, ys, radius):
    """Index pairs (i, j) of the runs of samples that stand still.

    A run: samples i..j lie within ``radius`` of sample i and span at least STOP_DURATION (a
    planner's stop repeats its point; a crawl slower than radius / STOP_DURATION counts as one). A
    run that starts less than STOP_DURATION after the last one ended continues it: noise took a few
    samples beyond the radius, the path did not move. Each run is then trimmed to the samples within
    radius * STOP_TRIM of its mean point, so that a stop begins where the path stops, not where it
    came within the radius (not at the ends of the file, and not to less than STOP_DURATION).
    """
    spans, i, n = [], 0, len(ts)
    while i < n - 1:
        j = i
        while j + 1 < n and hypot(xs[j + 1] - xs[i], ys[j + 1] - ys[i]) <= radius:
            j += 1
        if ts[j] - ts[i] >= STOP_DURATION:
            if spans and ts[i] - ts[spans[-1][1]] < STOP_DURATION:
                i = spans.pop()[0]
            spans.append((i, j))
            i = j + 1
        else:
            i += 1
    trimmed = []
    for i, j in spans:
        x, y, first, last = mean(xs[i:j + 1]), mean(ys[i:j + 1]), i, j
        while 0 < first < last and hypot(xs[first] - x, ys[first] - y) > radius * STOP_TRIM:
            first += 1
        while first < last < n - 1 and hypot(xs[last] - x, ys[last] - y) > radius * STOP_TRIM:
            last -= 1
        trimmed.append((first, last) if ts[last] - ts[first] >= STOP_DURATION else (i, j))
    return trimmed


def turn_at_rest(heading, turn, duration, t):
    """(theta_d, w_d, w_d') of a reference at rest that turns by ``turn`` from ``heading`` over ``duration``
    from t = 0: theta_d = heading + turn s(t / duration), s the quintic smoothstep 10 u^3 - 15 u^4 + 6 u^5
    (w_d and w_d' are zero at both ends, where the path stops and leaves)."""
    u = t / duration
    s = u * u * u * (10.0 + u * (-15.0 + u * 6.0))
    ds = 30.0 * u * u * (1.0 + u * (-2.0 + u))
    dds = 60.0 * u * (1.0 + u * (-3.0 + 2.0 * u))
    return wrap_angle(heading + turn * s), turn * ds / duration, turn * dds / (duration * duration)


class _Part:
    """A part of a sampled trajectory: at rest at ``point``, or moving along ``fit`` (t_start, h, (px, py)).

    ``leaves`` and ``arrives``: (t, heading) where a fit's speed first and last reaches STOPPED_SPEED,
    or None; ``heading``: the heading it keeps while stopped, from which a rest turns by ``turn``.
    """

    __slots__ = ("t_from", "t_to", "fit", "point", "leaves", "arrives", "heading", "turn")

    def __init__(self, t_from, t_to, fit=None, point=None):
        self.t_from, self.t_to, self.fit, self.point = t_from, t_to, fit, point
        self.leaves = self.arrives = self.heading = None
        self.turn = 0.0

    def held(self, t, heading):
        """The heading of the fit where it is slower than STOPPED_SPEED: where it leaves before it
        leaves, where it arrives after it arrives (so a stop joins without a jump), else ``heading``."""
        if self.leaves is not None:
            if t < self.leaves[0]:
                return self.leaves[1]
            if t > self.arrives[0]:
                return self.arrives[1]
        return self.heading if heading is None else heading


class Sampled:
    """A user trajectory: least-squares quintic B-splines of (t, x, y) samples (controller/bspline.py).

    The knots are ``time_scale`` apart whatever the sample rate, so 10 Hz and 1 kHz samples of
    one path, rounded or noisy, give the same reference to within the samples' own error.

    Where the samples stand still (:func:`rest_spans`) the reference rests exactly at their mean
    point, and the parts between the stops are fitted each on its own, the ends next to a stop
    held at rest there (bspline.fit: the stop's position, speed and acceleration zero), so that no
    fit rings through a stop and the reference joins it smoothly. The heading at a stop: where the
    path arrives (its tangent as its fitted speed falls to STOPPED_SPEED) and where it leaves (as
    the speed rises to it); a stop between two moving parts turns from the one to the other over
    its duration (:func:`turn_at_rest`), the first stop of a path holds where it leaves, the last
    where it arrives.
    """

    def __init__(self, ts, xs, ys, time_scale, stop_radius=DEFAULTS["trajectory.stop_radius"], source="samples"):
        if len(ts) < 4:
            raise ValueError(f"{source}: a trajectory needs at least 4 samples of (t, x, y), got {len(ts)}")
        for i in range(1, len(ts)):
            if not ts[i] > ts[i - 1]:
                raise ValueError(f"{source}: time must increase strictly, but sample {i} has t = {ts[i]!r} "
                                 f"after t = {ts[i - 1]!r}")
        self.t_start, self.t_end = ts[0], ts[-1]
        self.key = ("Sampled", tuple(ts), tuple(xs), tuple(ys), time_scale, stop_radius)
        spans = rest_spans(ts, xs, ys, stop_radius)
        stops = [(mean(xs[i:j + 1]), mean(ys[i:j + 1])) for i, j in spans]
        self._parts, first = [], 0
        for k in range(len(spans) + 1):
            last = spans[k][0] if k < len(spans) else len(ts) - 1
            if last > first:
                start, end = (stops[k - 1] if k > 0 else None), (stops[k] if k < len(spans) else None)
                try:
                    fitted = bspline.fit(ts[first:last + 1], [xs[first:last + 1], ys[first:last + 1]], time_scale,
                                         start=start, end=end)
                except ValueError as error:
                    where = f" (the part from {ts[first]:.6g} s to {ts[last]:.6g} s between stops)" if spans else ""
                    raise ValueError(f"{source}{where}: {error}") from None
                self._parts.append(_Part(ts[first], ts[last], fit=fitted))
            if k < len(spans):
                i, first = spans[k]
                self._parts.append(_Part(ts[i], ts[first], point=stops[k]))
        self._starts = [part.t_from for part in self._parts]
        self._hold_headings(source)

    def _hold_headings(self, source):
        for part in self._parts:
            if part.fit is not None:
                part.leaves, part.arrives = self._moving_heading(part, True), self._moving_heading(part, False)
        for k, part in enumerate(self._parts):
            leaves = next((p.leaves[1] for p in self._parts[k:] if p.leaves is not None), None)
            arrives = next((p.arrives[1] for p in reversed(self._parts[:k]) if p.arrives is not None), None)
            if leaves is None and arrives is None:
                raise ValueError(f"{source}: the fitted trajectory never moves (its speed stays below "
                                 f"{STOPPED_SPEED} m/s): there is no path to follow")
            if part.fit is not None or arrives is None:  # a moving part, or the first stop
                part.heading = leaves if leaves is not None else arrives
            else:
                part.heading = arrives
                if leaves is not None:
                    part.turn = wrap_angle(leaves - arrives)

    @staticmethod
    def _derivatives(fitted, t):
        t0, h, (px, py) = fitted
        return bspline.evaluate(px, t0, h, t), bspline.evaluate(py, t0, h, t)

    def _speed(self, fitted, t):
        (_, dx, _, _), (_, dy, _, _) = self._derivatives(fitted, t)
        return hypot(dx, dy)

    def _moving_heading(self, part, forward):
        """(t, heading) where a fitted part's speed first (``forward``) or last reaches STOPPED_SPEED, or None."""
        fitted, t_from, t_to = part.fit, part.t_from, part.t_to
        if not forward:
            t_from, t_to = t_to, t_from
        checks = STOP_CHECKS_PER_INTERVAL * len(fitted[2][0])
        below = t_from
        for i in range(checks + 1):
            t = t_from + (t_to - t_from) * i / checks
            if self._speed(fitted, t) >= STOPPED_SPEED:
                for _ in range(HEADING_BISECTIONS if i > 0 else 0):  # to where it starts to move
                    middle = 0.5 * (below + t)
                    if self._speed(fitted, middle) >= STOPPED_SPEED:
                        t = middle
                    else:
                        below = middle
                (_, dx, _, _), (_, dy, _, _) = self._derivatives(fitted, t)
                return t, atan2(dy, dx)
            below = t
        return None

    def sample(self, t, heading=None):
        if not self.t_start <= t <= self.t_end:
            raise ValueError(f"t = {t!r} s is outside the trajectory samples [{self.t_start}, {self.t_end}] s")
        part = self._parts[max(0, bisect_right(self._starts, t) - 1)]
        if part.fit is None:
            thd, wd, wd_dot = turn_at_rest(part.heading, part.turn, part.t_to - part.t_from, t - part.t_from)
            return part.point[0], part.point[1], thd, 0.0, wd, 0.0, wd_dot
        (x, dx, ddx, dddx), (y, dy, ddy, dddy) = self._derivatives(part.fit, t)
        return unicycle_reference(x, y, dx, dy, ddx, ddy, dddx, dddy, part.held(t, heading))


def sample_time(trajectory, t, t_prev):
    """The time to read ``trajectory`` at for a sample at t after one at t_prev (None at the first sample).

    A host's communication points carry rounding: 29999 * 0.001 + 0.001 = 30.000000000000004 s, past
    a path whose last sample is at 30 s, at the very step that ends the run there. A sample less than
    END_TOLERANCE of its sample period past the last sample of a :class:`Sampled` path reads that
    sample; later ones stay outside the path (Sampled.sample refuses them).
    """
    if isinstance(trajectory, Sampled) and t_prev is not None and trajectory.t_end < t <= (
            trajectory.t_end + END_TOLERANCE * (t - t_prev)):
        return trajectory.t_end
    return t


# -- the CSV file -----------------------------------------------------------------------------------

SPACE = " \t\v\f\r"  # what a cell is stripped of (the C reader's isspace without the newline)
NAMES = {"t": "t", "time": "t", "x": "x", "y": "y"}  # header spellings, compared in lower case
UNITS = {"t": "s", "x": "m", "y": "m"}  # the one unit a header may give each column: values are read as they are
SHOWN = 80  # characters of a header or cell quoted in a message


def shown(text):
    """``text`` for a message: quoted, cut after SHOWN characters."""
    return f"'{text[:SHOWN]}...'" if len(text) > SHOWN else f"'{text}'"


def csv_cells(line):
    """The cells of a CSV line: split at every comma, each stripped of SPACE and of one pair of double quotes."""
    cells = []
    for cell in line.split(","):
        cell = cell.strip(SPACE)
        if len(cell) >= 2 and cell[0] == '"' and cell[-1] == '"':
            cell = cell[1:-1].strip(SPACE)
        cells.append(cell)
    return cells


def csv_number(cell):
    """The finite number a cell holds, read as the C reader's strtod reads it, or None."""
    if not cell.isascii() or "_" in cell:  # float() also reads '1_000' and other scripts' digits, strtod does not
        return None
    try:
        value = float(cell)
    except ValueError:
        return None
    return value if isfinite(value) else None


def column_name(cell):
    """(column, unit) that a header cell names: 't' (also 'time'), 'x' or 'y' in any case, with the text of a
    unit in brackets after it ('x [m]', 'Time (s)') or None; (None, None) for a cell that names none of them."""
    unit = None
    if cell.endswith("]") or cell.endswith(")"):
        opening = cell.rfind("[" if cell[-1] == "]" else "(")
        if opening >= 0:
            cell, unit = cell[:opening].rstrip(SPACE), cell[opening + 1:-1].strip(SPACE)
    name = NAMES.get(cell.lower()) if cell.isascii() else None
    return (name, unit) if name else (None, None)


def header_columns(cells, line, where):
    """The columns (0-based) of t, x and y that a header row names; raises naming the header."""
    found = {}
    for k, cell in enumerate(cells):
        name, unit = column_name(cell)
        if name is None:
            continue  # a column the trajectory does not use
        if name in found:
            raise ValueError(f"{where}: the header {shown(line)} names {name} twice (columns {found[name] + 1} and "
                             f"{k + 1}): name each of t (or time), x and y once")
        if unit is not None and unit != UNITS[name]:
            raise ValueError(f"{where}: the header {shown(line)} gives {name} in {shown(unit)} (column {k + 1}), but "
                             f"the values are read as they are, t in s and x, y in m: convert the column")
        found[name] = k
    missing = [("t (or time)" if name == "t" else name) for name in ("t", "x", "y") if name not in found]
    if missing:
        named = missing[0] if len(missing) == 1 else ", ".join(missing[:-1]) + " or " + missing[-1]
        raise ValueError(f"{where}: the header {shown(line)} does not name {named}: a header names the columns "
                         f"t (or time), x and y, in any order and case, with [s] or [m] after them or not; a file "
                         f"without a header is read as t, x, y")
    return found["t"], found["x"], found["y"]


def read_csv(path, time_scale, stop_radius=DEFAULTS["trajectory.stop_radius"]):
    """A :class:`Sampled` trajectory from a CSV file of t, x, y samples.

    The first row that is neither empty nor a ``#`` comment is a header if one of its first three
    cells is not a number: its cells name the columns t (or time), x and y in any order and case
    (:func:`header_columns`), and other columns are ignored; without a header the first three
    columns are t, x, y. ``time_scale`` (s) is the knot spacing of the fit (``trajectory.fit_time_scale``),
    ``stop_radius`` (m) how still samples must stay to be a stop (``trajectory.stop_radius``).
    """
    ts, xs, ys = [], [], []
    columns = None
    try:
        with open(path, "rb") as f:
            for row_number, raw in enumerate(f, start=1):
                where = f"{path}:{row_number}"
                line = raw.rstrip(b"\n").decode("utf-8", errors="replace")
                if row_number == 1 and line.startswith("\ufeff"):
                    line = line[1:]  # the byte order mark some spreadsheets write
                line = line[:-1] if line.endswith("\r") else line
                if "\0" in line:
                    raise ValueError(f"{where}: NUL byte: not a text file")
                stripped = line.lstrip(SPACE)
                if not stripped or stripped[0] == "#":
                    continue
                cells = csv_cells(line)
                if columns is None:
                    if all(csv_number(cell) is not None for cell in cells[:3]):
                        columns = (0, 1, 2)
                    else:
                        columns = header_columns(cells, line, where)
                        continue
                row = []
                for name, k in zip(("t", "x", "y"), columns):
                    if k >= len(cells):
                        raise ValueError(f"{where}: the row ends before column {k + 1} ({name})")
                    value = csv_number(cells[k])
                    if value is None:
                        raise ValueError(f"{where}: expected a finite number in column {k + 1} ({name}), "
                                         f"got {shown(cells[k])}")
                    row.append(value)
                ts.append(row[0])
                xs.append(row[1])
                ys.append(row[2])
    except OSError as error:
        where = os.path.abspath(path)
        raise ValueError(f"cannot read trajectory file {path!r}{'' if where == path else f' ({where})'}: "
                         f"{error.strerror}; a relative trajectory.file of a scenario file is read from that file's "
                         "folder: put the CSV there or give its absolute path") from None
    return Sampled(ts, xs, ys, time_scale, stop_radius, source=str(path))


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
        return read_csv(p["trajectory.file"], p["trajectory.fit_time_scale"], p["trajectory.stop_radius"])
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
        held = None if self.t is None else self.theta_d  # a reference that stands still keeps its heading
        (self.x_d, self.y_d, self.theta_d, self.v_d, self.w_d, self.v_d_dot,
         self.w_d_dot) = self.trajectory.sample(sample_time(self.trajectory, t, self.t), held)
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
