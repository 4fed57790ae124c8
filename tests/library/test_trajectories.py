"""Reference trajectories: closed forms, finite differences, the CSV reader's header rule and errors."""

import math
import os

import numpy as np
import pytest

from wmr_ismc.controller import trajectories
from wmr_ismc.controller.kinematic import wrap_angle
from wmr_ismc.controller.lead import LEAD_MERGE, lead_merge_time, read_ahead, start_lead


def test_paper_circle_has_the_texts_speeds():
    circle = trajectories.Circle(0.0, 0.0, 2.0, 0.3, 0.0)
    for t in (0.0, 3.0, 17.0):
        x, y, th, vd, wd, vd_dot, wd_dot = circle.sample(t)
        assert (x, y) == pytest.approx((2 * math.cos(0.3 * t), 2 * math.sin(0.3 * t)))
        assert wrap_angle(th - (0.3 * t + math.pi / 2)) == pytest.approx(0.0, abs=1e-12)
        assert (vd, wd, vd_dot, wd_dot) == pytest.approx((0.6, 0.3, 0.0, 0.0), abs=1e-12)


@pytest.mark.parametrize("trajectory", [trajectories.FigureEight(0.5, -0.2, 2.0, 0.2, 0.3),
                                        trajectories.Circle(1.0, 1.0, 1.0, -0.5, 1.0)])
def test_unicycle_reference_matches_finite_differences(trajectory):
    dt = 1e-6
    for t in np.linspace(0.0, 30.0, 13):
        x0, y0, th0, v0, w0, a_v, a_w = trajectory.sample(t)
        x1, y1, th1, v1, w1, _, _ = trajectory.sample(t + dt)
        assert (x1 - x0) / dt == pytest.approx(v0 * math.cos(th0), abs=1e-5)
        assert (y1 - y0) / dt == pytest.approx(v0 * math.sin(th0), abs=1e-5)
        assert wrap_angle(th1 - th0) / dt == pytest.approx(w0, abs=1e-5)
        assert (v1 - v0) / dt == pytest.approx(a_v, abs=1e-5)
        assert (w1 - w0) / dt == pytest.approx(a_w, abs=1e-5)


def test_line_is_straight():
    line = trajectories.Line(1.0, 2.0, math.pi / 6, 0.5)
    x, y, th, vd, wd, a_v, a_w = line.sample(4.0)
    assert (x, y) == pytest.approx((1.0 + 2.0 * math.cos(math.pi / 6), 2.0 + 2.0 * math.sin(math.pi / 6)))
    assert (th, vd, wd, a_v, a_w) == pytest.approx((math.pi / 6, 0.5, 0.0, 0.0, 0.0))


def test_csv_trajectory_of_a_circle_reproduces_its_speeds(tmp_path):
    path = tmp_path / "circle.csv"
    ts = np.linspace(0.0, 20.0, 401)
    rows = ["t,x,y"] + [f"{t},{2 * math.cos(0.3 * t)},{2 * math.sin(0.3 * t)}" for t in ts]
    path.write_text("\n".join(rows) + "\n")
    sampled = trajectories.read_csv(path, time_scale=2.0)
    for t in (5.0, 10.3, 15.0):
        _, _, _, vd, wd, _, _ = sampled.sample(t)
        # a quintic with knots 2 s apart approximates cos(0.3 t) to about (0.3 * 2)^6 / 6! ~ 6e-5
        assert vd == pytest.approx(0.6, rel=1e-4)
        assert wd == pytest.approx(0.3, rel=1e-3)
    with pytest.raises(ValueError, match="outside the trajectory samples"):
        sampled.sample(20.5)


@pytest.mark.parametrize("text, time_scale, message", [
    ("", 2.0, "at least 4 samples"),
    ("t,x,y\n0,0,0\n1,1,0\n", 2.0, "at least 4 samples"),
    ("0,0,0\n1,1,0\n0.5,2,0\n3,3,0\n", 2.0, "time must increase"),
    ("".join(f"{t / 10},1.0,2.0\n" for t in range(101)), 1.0, "never moves"),
    ("".join(f"{t / 10},{t / 10},0\n" for t in range(31)), 0.1, "31 samples cannot determine a spline of 35"),
    ("".join(f"{t / 10},{t / 10},0\n" for t in [*range(40), *range(120, 160)]), 1.0, r"\[3.975, 4.96875\] s holds no sample"),  # 16 intervals of 15.9/16 s
    ("0,0,0\n1,1,0\nfoo,2,0\n3,3,0\n", 2.0, r"bad.csv:3: expected a finite number in column 1 \(t\), got 'foo'"),
    ("0,0,0\n1,1\n", 2.0, r"bad.csv:2: the row ends before column 3 \(y\)"),
    ("0,0,0\n1,1,1_0\n", 2.0, r"column 3 \(y\), got '1_0'"),  # float() reads 1_0, the C reader does not
])
def test_bad_trajectory_files_are_clear_errors(tmp_path, text, time_scale, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=message):
        trajectories.read_csv(path, time_scale)


def test_missing_trajectory_file():
    with pytest.raises(ValueError, match="cannot read trajectory file") as refused:
        trajectories.read_csv("/nonexistent/trajectory.csv", time_scale=2.0)
    assert "No such file" in str(refused.value) and "give its absolute path" in str(refused.value)
    with pytest.raises(ValueError, match="cannot read trajectory file") as refused:
        trajectories.read_csv("nowhere.csv", time_scale=2.0)  # relative: the folder it was looked for in
    assert f"({os.path.abspath('nowhere.csv')})" in str(refused.value)


CIRCLE = [(t / 10, 2 * math.cos(0.03 * t), 2 * math.sin(0.03 * t)) for t in range(201)]  # 20 s, 0.6 m/s


def table(header, names):
    """CSV text: ``header`` (None: no header row), then the columns ``names`` of the circle's samples."""
    lines = [] if header is None else [header]
    for k, (t, x, y) in enumerate(CIRCLE):
        cells = {"t": repr(t), "x": repr(x), "y": repr(y), "id": str(k), "label": f"note {k}"}
        lines.append(",".join(cells[name] for name in names))
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("header, names", [
    (None, "txy"),                                   # no header: t, x, y
    ("t,x,y", "txy"),
    ("time,y,x", "tyx"),                              # the file: tracked as its header names it
    ("Y, X , Time", "yxt"),                           # any case, spaces around the names
    ('"x [m]","time (s)","y[m]"', "xty"),             # units in brackets, quoted cells
    ("\ufeffid,x,label,y,t", ("id", "x", "label", "y", "t")),  # a byte order mark; other columns ignored by name
])
def test_a_header_names_the_columns_in_any_order(tmp_path, header, names):
    path = tmp_path / "path.csv"
    path.write_text("# logged by a planner\n\n" + table(header, names), encoding="utf-8")
    fitted = trajectories.read_csv(path, time_scale=2.0)
    for t in (5.0, 12.5):
        x, y, _, vd, *_ = fitted.sample(t)
        assert (x, y) == pytest.approx((2 * math.cos(0.03 * 10 * t), 2 * math.sin(0.03 * 10 * t)), abs=1e-4)
        assert vd == pytest.approx(0.6, rel=1e-3)


@pytest.mark.parametrize("header, message", [
    ("a,b,c", "does not name t (or time), x or y"),
    ("t,x,z", "does not name y"),
    ("x,label", "does not name t (or time) or y"),
    ("time,x,y,t", "names t twice (columns 1 and 4)"),
    ("t,x,X", "names x twice (columns 2 and 3)"),
    ("t [ms],x,y", "gives t in 'ms' (column 1)"),
    ("t,x (mm),y", "gives x in 'mm' (column 2)"),
])
def test_a_header_that_does_not_name_the_columns_is_refused_naming_the_file_and_the_header(tmp_path, header, message):
    path = tmp_path / "bad.csv"
    path.write_text(header + "\n" + table(None, "txy"))
    with pytest.raises(ValueError) as refused:
        trajectories.read_csv(path, time_scale=2.0)
    assert str(refused.value).startswith(f"{path}:1: the header '{header}' {message}")


# -- the start-up lead ----------------------------------------------------------------------------

def test_the_start_up_lead_is_the_time_until_the_path_point_has_passed_the_robot():
    """By hand. Paper circle (radius 2, 0.3 rad/s, u = 0.3 t), robot at (3, 3) facing -pi/2, against the path:
    the point has passed it where (p_d - p) . (-sin u, cos u) = 3 (sin u - cos u) >= 0, u >= pi/4, t >= 2.618 s:
    the lead is 2.65 s (53 steps). Line from the origin along x at 0.6 m/s, robot at (1.2, 0.5) facing back:
    passed at t = 1.2 / 0.6 = 2 s. Facing along the path, behind the point, or with the lead off: no lead."""
    circle, line = trajectories.Circle(0.0, 0.0, 2.0, 0.3, 0.0), trajectories.Line(0.0, 0.0, 0.0, 0.6)
    assert start_lead(circle, 0.0, 3.0, 3.0, -math.pi / 2, 4.0) == pytest.approx(53 * 0.05)
    assert start_lead(circle, 0.0, 3.0, 3.0, -math.pi / 2, 2.0) == 2.0  # at most lead_max
    assert start_lead(line, 0.0, 1.2, 0.5, math.pi, 4.0) == pytest.approx(2.0)
    assert start_lead(line, 0.0, 1.2, 0.5, 0.3, 4.0) == 0.0  # facing along the path
    assert start_lead(line, 0.0, -1.0, 0.5, math.pi, 4.0) == 0.0  # behind the point
    assert start_lead(circle, 0.0, 1.5, -0.5, 0.0, 4.0) == 0.0  # the paper's start: |theta_e| = pi/2
    assert start_lead(line, 0.0, 1.2, 0.5, math.pi, 0.0) == 0.0


@pytest.mark.parametrize("lead", (0.5, 2.65))
def test_the_read_ahead_path_starts_at_rest_has_its_own_rates_and_merges_with_the_path(lead):
    """q_d(t + T(t)): at rest at the first sample when 3 lead >= 3 s, the speeds the derivatives of the
    positions (finite differences), and the path itself from the merge on."""
    circle = trajectories.Circle(0.0, 0.0, 2.0, 0.3, 0.0)
    merge = lead_merge_time(lead)
    start = read_ahead(circle, 0.0, 0.0, lead)
    assert start[:2] == pytest.approx(circle.sample(lead)[:2])
    if 3 * lead >= LEAD_MERGE:
        assert start[3] == pytest.approx(0.0, abs=1e-15) and start[4] == pytest.approx(0.0, abs=1e-15)
    h = 1e-6
    for t in np.linspace(0.1, merge - 0.1, 9):
        x0, y0, th0, v0, w0, vdot0, wdot0 = read_ahead(circle, t, t, lead)
        x1, y1, th1, v1, w1 = read_ahead(circle, t + h, t + h, lead)[:5]
        assert math.hypot(x1 - x0, y1 - y0) / h == pytest.approx(v0, abs=1e-5)
        assert wrap_angle(th1 - th0) / h == pytest.approx(w0, abs=1e-5)
        assert (v1 - v0) / h == pytest.approx(vdot0, abs=1e-4)
        assert (w1 - w0) / h == pytest.approx(wdot0, abs=1e-4)
    for t in (merge, merge + 1.0):
        assert read_ahead(circle, t, t, lead) == circle.sample(t)
    just_before = read_ahead(circle, merge - 1e-4, merge - 1e-4, lead)
    assert just_before == pytest.approx(circle.sample(merge - 1e-4), abs=1e-5)  # C2: T, T', T'' -> 0
