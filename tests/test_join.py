"""The planned join (controller/join.py): its quintic by hand, its motion against its own derivatives, its
ends against the robot and the path, its bounds between the points it checks, and what it does in the loop."""

import math

import numpy as np
import pytest

from wmr_ismc.controller import join, trajectories
from wmr_ismc.controller.nominal_model import NominalModel
from wmr_ismc.controller.parameters import DEFAULTS, LAW_GAINS, resolve
from wmr_ismc.controller.sampled import ISMCController
from wmr_ismc.cosim.config import scenario
from wmr_ismc.cosim.engine import inprocess
from wmr_ismc.cosim.records.metrics import settle_time

CIRCLE = trajectories.Circle(0.0, 0.0, 2.0, 0.3, 0.0)  # paper-circle's reference
MODEL = NominalModel(10.0, 7.884, 0.05, 0.15)  # the default nominal model
TAU_MAX, V_MAX = 0.7, 1.0
REST = join.FIELDS.index("turn_time")
ACCEL_V, ACCEL_W = 2 * TAU_MAX / (0.05 * 10.0), 2 * 0.15 * TAU_MAX / (0.05 * 7.884)  # derivation.md section 8


def plan(start, trajectory=CIRCLE, join_max=20.0):
    return join.plan(trajectory, 0.0, *start, join_max, MODEL, TAU_MAX, V_MAX)


def test_the_quintic_meets_its_six_boundary_conditions():
    rng = np.random.default_rng(4)
    for _ in range(20):
        p0, v0, a0, p1, v1, a1 = rng.uniform(-2, 2, 6)
        h = rng.uniform(0.5, 10)
        c = join.quintic(p0, v0, a0, p1, v1, a1, h)
        assert join.derivatives(c, 0.0)[:3] == pytest.approx((p0, v0, a0), abs=1e-12)
        assert join.derivatives(c, h)[:3] == pytest.approx((p1, v1, a1), abs=1e-9)
        # the jerk is the derivative of the acceleration (by a central difference)
        t, e = 0.37 * h, 1e-5
        assert join.derivatives(c, t)[3] == pytest.approx(
            (join.derivatives(c, t + e)[2] - join.derivatives(c, t - e)[2]) / (2 * e), rel=1e-6, abs=1e-8)


def test_the_join_is_a_unicycle_motion_whose_rates_are_its_derivatives():
    """Along the whole join (the turn at rest and the drive): x' = v cos theta, y' = v sin theta, theta' = w and
    v', w' the derivatives of v, w, by central differences of the sampled join."""
    for start in ((-3.0, -3.0, math.pi), (-1.5, 0.0, 0.0), (3.0, 3.0, -math.pi / 2)):
        j = plan(start)
        assert j, start
        e = 1e-6
        for t in np.linspace(0.05, join.duration(j) - 0.05, 97):
            before, now, after = join.sample(j, t - e), join.sample(j, t), join.sample(j, t + e)
            rate = [(b - a) / (2 * e) for a, b in zip(before, after)]
            rate[2] = math.remainder(after[2] - before[2], 2 * math.pi) / (2 * e)
            th, v, w, v_dot, w_dot = now[2:]
            assert rate[0] == pytest.approx(v * math.cos(th), abs=1e-6)
            assert rate[1] == pytest.approx(v * math.sin(th), abs=1e-6)
            assert rate[2] == pytest.approx(w, abs=1e-5)
            if abs(t - j[REST]) > 2 * e and abs(t - 0.5 * j[REST]) > 2 * e:  # the turn's acceleration steps there
                assert rate[3] == pytest.approx(v_dot, abs=1e-5)
                assert rate[4] == pytest.approx(w_dot, abs=1e-5)


def test_the_drive_at_rest_is_the_limit_of_its_motion():
    j = plan((-1.5, 0.0, 0.0))
    cx, cy = j[7:13], j[13:19]
    at_rest, soon = join.drive(cx, cy, 0.0), join.drive(cx, cy, 1e-7)
    assert at_rest[3] == 0.0 and at_rest[5] == pytest.approx(2 * cx[2])  # v = 0, v' = a0
    assert at_rest[2] == pytest.approx(soon[2], abs=1e-6)  # heading along the start frame's x
    assert at_rest[4] == pytest.approx(soon[4], abs=1e-5)
    assert at_rest[6] == pytest.approx(soon[6], rel=1e-3, abs=1e-5)


@pytest.mark.parametrize("start", ((-3.0, -3.0, math.pi), (3.0, -3.0, -math.pi / 2), (0.0, 0.0, -math.pi / 2),
                                   (-1.5, 1.5, 2.0)))
def test_a_join_starts_at_the_robot_at_rest_and_ends_on_the_path(start):
    """At t = 0 the join is the robot's pose at rest; at its end its position and its first two derivatives are the
    path's (pose, v, w and v' continuous there); the drive's turn rate starts at most JOIN_START_TURN (a step for
    the velocity loop) and after a turn at rest the pose is continuous."""
    j = plan(start)
    assert j
    first = join.sample(j, 0.0)
    assert first[:4] == pytest.approx((*start[:2], math.remainder(start[2], 2 * math.pi), 0.0), abs=1e-12)
    assert abs(first[4]) <= join.JOIN_START_TURN
    end = join.duration(j)
    ended, path = join.sample(j, end - 1e-9), CIRCLE.sample(end)
    assert ended[:2] == pytest.approx(path[:2], abs=1e-6)
    assert math.remainder(ended[2] - path[2], 2 * math.pi) == pytest.approx(0.0, abs=1e-6)
    assert ended[3:6] == pytest.approx(path[3:6], abs=1e-5)  # v, w, v' (w' is the jerk's: it steps)
    rest = j[REST]
    if rest:
        turned, driving = join.sample(j, rest - 1e-9), join.sample(j, rest)
        assert turned[:3] == pytest.approx(driving[:3], abs=1e-6) and turned[4] == pytest.approx(0.0, abs=1e-6)
        assert abs(driving[4]) <= join.JOIN_START_TURN


def test_a_join_keeps_within_the_actuators_between_the_points_it_checks():
    """The plan checks JOIN_CHECKS + 1 points of the drive; sampled 20 times as densely over the joins of the
    200 start poses of the start-poses sweep, each keeps its speed, turn rate and accelerations within 2 % of
    the bounds, and the turn at rest within JOIN_TORQUE of A_w exactly."""
    worst = 0.0
    planned = 0
    for x0 in (-3.0, -1.5, 0.0, 1.5, 3.0):
        for y0 in (-3.0, -1.5, 0.0, 1.5, 3.0):
            for k in range(8):
                j = plan((x0, y0, k * math.pi / 4))
                if not j:
                    continue
                planned += 1
                rest = j[REST]
                if rest:
                    assert abs(join.sample(j, 0.25 * rest)[6]) / ACCEL_W == pytest.approx(join.JOIN_TORQUE)
                for t in np.linspace(rest, join.duration(j), 20 * join.JOIN_CHECKS + 1)[:-1]:
                    v, w, v_dot, w_dot = join.sample(j, t)[3:]
                    assert v <= 1.02 * join.JOIN_SPEED * V_MAX and abs(w) <= 1.02 * join.JOIN_TURN_RATE
                    worst = max(worst, (abs(v_dot) / ACCEL_V + abs(w_dot) / ACCEL_W) / join.JOIN_TORQUE)
    assert planned >= 150 and worst <= 1.02, (planned, worst)


def test_which_starts_get_a_join():
    """A join where the robot is more than JOIN_DISTANCE from the path point or faces against it; none within
    it facing along (the paper's start: 0.71 m, theta_e = pi/2), none with join_max = 0, none for the paper's
    law or a reference read from the inputs."""
    assert plan((1.5, -0.5, 0.0)) == ()
    assert plan((2.5, 0.0, -math.pi / 2))  # 0.5 m away, facing against the path
    assert plan((2.5, 0.0, math.pi / 2)) == ()  # 0.5 m away, facing along
    assert plan((-1.5, 0.0, 0.0), join_max=0.0) == ()
    assert plan((-1.5, 0.0, 0.0), join_max=3.0) == ()  # no feasible join that short
    assert join.duration(plan((-1.5, 0.0, 0.0))) == 7.0
    for law, kind in (("damped", "circle"), ("paper", "circle"), ("damped", "input")):
        controller = ISMCController(resolve({"law": law, "trajectory.kind": kind}))
        assert bool(controller.join_max) == (law == "damped" and kind == "circle"), (law, kind)


def test_a_join_on_a_sampled_path_ends_within_its_samples():
    """join_max is 20 s, the path lasts 12 s: the join ends on the path within its samples."""
    ts = [0.1 * k for k in range(121)]
    path = trajectories.Sampled(ts, [0.5 * t for t in ts], [0.0] * len(ts), 0.7)
    j = plan((3.0, 3.0, 0.0), path)
    assert j and join.duration(j) <= path.t_end
    assert join.sample(j, join.duration(j) - 1e-9)[:2] == pytest.approx(path.sample(join.duration(j))[:2], abs=1e-6)


def simulate(controller, start, stop_time):
    sc = scenario.load("paper-circle").replace(
        stop_time=stop_time, controller=controller, plant={"initial.x": start[0], "initial.y": start[1],
                                                           "initial.theta": start[2]})
    rows = []
    inprocess.run(sc, on_row=lambda t, values: rows.append((t, *values)))
    return np.rec.fromrecords(rows, names=("time",) + inprocess.RECORDED)


def test_the_loop_tracks_the_join_and_settles_on_the_path_sooner():
    """From (-1.5, 0, 0), 3.5 m behind the paper circle's first point, the law tracks the 7 s join within 5 cm under
    the torque limit and the paper's disturbances, is within 1 cm of the path itself from before the join ends,
    and settles on the path more than 5 s sooner than with the join off (docs/derivation.md section 11: 6.68 s
    against 19.18 s with these default gains). path.error is the distance to the path: during the join it is not
    hypot(x_e, y_e)."""
    damped = {"law": "damped", **{name: DEFAULTS[name] for name in LAW_GAINS["damped"]}}
    start = (-1.5, 0.0, 0.0)
    joined, off = simulate(damped, start, 30.0), simulate({**damped, "start.join_max": 0.0}, start, 30.0)
    during = joined["time"] < 7.0
    assert np.hypot(joined["error.x"], joined["error.y"])[during].max() < 0.05
    distance = np.hypot(joined["pose.x"] - 2 * np.cos(0.3 * joined["time"]),
                        joined["pose.y"] - 2 * np.sin(0.3 * joined["time"]))
    assert joined["path.error"] == pytest.approx(distance, abs=1e-3)  # the pose recorded after the sample
    settle = {name: settle_time(run["time"], run["path.error"]) for name, run in (("join", joined), ("off", off))}
    assert settle["join"] < 7.0 and settle["join"] < settle["off"] - 5.0, settle
