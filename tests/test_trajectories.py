"""Reference trajectories: closed forms, finite differences, and the CSV reader's errors."""

import math

import numpy as np
import pytest

from wmr_ismc.controller import trajectories
from wmr_ismc.controller.kinematic import wrap_angle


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
    ("".join(f"{t / 10},{min(t, 50) / 10},0\n" for t in range(101)), 1.0, "stops near t"),  # halts at t = 5 s
    ("".join(f"{t / 10},{t / 10},0\n" for t in range(31)), 0.1, "31 samples cannot determine a spline of 35"),
    ("".join(f"{t / 10},{t / 10},0\n" for t in [*range(40), *range(120, 160)]), 1.0, r"\[3.975, 4.96875\] s holds no sample"),  # 16 intervals of 15.9/16 s
    ("0,0,0\n1,1,0\nfoo,2,0\n3,3,0\n", 2.0, "expected three numbers"),
])
def test_bad_trajectory_files_are_clear_errors(tmp_path, text, time_scale, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=message):
        trajectories.read_csv(path, time_scale)


def test_missing_trajectory_file():
    with pytest.raises(ValueError, match="cannot read trajectory file"):
        trajectories.read_csv("/nonexistent/trajectory.csv", time_scale=2.0)
