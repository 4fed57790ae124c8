"""The planned join (controller/join.py): its hat integrals against quadrature, its motion against its own
derivatives, its ends against the robot and the path, its bounds between the points it checks, its duration
against the least time derived by hand, and what it does in the loop."""

import math

import numpy as np
import pytest

from wmr_ismc.controller import join, trajectories
from wmr_ismc.controller.nominal_model import NominalModel
from wmr_ismc.controller.parameters import resolve
from wmr_ismc.controller import make_controller
from wmr_ismc.cosim.config import scenario
from wmr_ismc.cosim.engine import inprocess
from wmr_ismc.cosim.records.metrics import settle_time

CIRCLE = trajectories.Circle(0.0, 0.0, 2.0, 0.3, 0.0)  # paper-circle's reference
MODEL = NominalModel(10.0, 7.884, 0.05, 0.15)  # the default nominal model
TAU_MAX, V_MAX = 0.7, 1.0
ACCEL_V, ACCEL_W = 2 * TAU_MAX / (0.05 * 10.0), 2 * 0.15 * TAU_MAX / (0.05 * 7.884)  # derivation.md section 8
RNG_STARTS = [tuple(p) for p in np.random.default_rng(18).uniform((-3.5, -3.5, -math.pi), (3.5, 3.5, math.pi),
                                                                   (8, 3))]


def plan(start, trajectory=CIRCLE, join_max=20.0, speeds=(0.0, 0.0)):
    return join.plan(trajectory, 0.0, *start, *speeds, join_max, MODEL, TAU_MAX, V_MAX)


def test_the_hat_integrals_are_those_of_the_hat_function():
    """Against the trapezoidal rule on the hat function itself (knot k peaks at k h, zero beyond h either side)."""
    h = 0.7
    t = np.linspace(0.0, 10 * h, 70001)
    for k in (0, 1, 4, 10):
        hat = np.clip(1.0 - np.abs(t - k * h) / h, 0.0, None)
        first = np.concatenate(([0.0], np.cumsum(0.5 * (hat[1:] + hat[:-1]) * np.diff(t))))
        second = np.concatenate(([0.0], np.cumsum(0.5 * (first[1:] + first[:-1]) * np.diff(t))))
        for i in range(0, len(t), 3889):
            assert join.hat_integrals(k, t[i], h) == pytest.approx((first[i], second[i]), abs=1e-7), (k, t[i])


@pytest.mark.parametrize("start", [(-3.0, -3.0, math.pi), (1.5, -0.5, 0.0), (3.0, 3.0, -math.pi / 2)])
def test_the_join_is_a_unicycle_motion_whose_rates_are_its_derivatives(start):
    """Along the whole join: x' = v cos theta, y' = v sin theta, theta' = w, and v', w' the derivatives of v, w,
    by central differences of the sampled join (across knots and Simpson steps too)."""
    j = plan(start)
    assert j, start
    e = 1e-6
    for t in np.linspace(1e-3, join.duration(j) - 1e-3, 211):
        before, now, after = join.sample(j, t - e), join.sample(j, t), join.sample(j, t + e)
        rate = [(b - a) / (2 * e) for a, b in zip(before, after)]
        rate[2] = math.remainder(after[2] - before[2], 2 * math.pi) / (2 * e)
        th, v, w, v_dot, w_dot = now[2:]
        # x and y by Simpson steps of T / 60: their rates within its error's derivative, O(step^4)
        assert rate[0] == pytest.approx(v * math.cos(th), abs=1e-5)
        assert rate[1] == pytest.approx(v * math.sin(th), abs=1e-5)
        assert rate[2] == pytest.approx(w, abs=1e-6)
        assert rate[3] == pytest.approx(v_dot, abs=1e-6)
        assert rate[4] == pytest.approx(w_dot, abs=1e-6)


@pytest.mark.parametrize("start, speeds", [((-3.0, -3.0, math.pi), (0.0, 0.0)), ((0.0, 0.0, -math.pi / 2), (0.0, 0.0)),
                                           ((-1.5, 1.5, 2.0), (0.4, -0.3)), ((2.5, 0.0, -math.pi / 2), (-0.2, 0.5))])
def test_a_join_starts_at_the_robot_and_ends_on_the_path(start, speeds):
    """At t = 0 the join is the robot's pose and speeds; at its end its pose, speeds and accelerations are the
    path's (all continuous where the law goes over to the path)."""
    j = plan(start, speeds=speeds)
    assert j
    first = join.sample(j, 0.0)
    assert first[:5] == pytest.approx((*start[:2], math.remainder(start[2], 2 * math.pi), *speeds), abs=1e-12)
    end = join.duration(j)
    ended, path = join.sample(j, end - 1e-12), CIRCLE.sample(end)
    assert ended[:2] == pytest.approx(path[:2], abs=1e-6)
    assert math.remainder(ended[2] - path[2], 2 * math.pi) == pytest.approx(0.0, abs=1e-6)
    assert ended[3:7] == pytest.approx(path[3:7], abs=1e-6)


def test_a_join_keeps_within_the_actuators_between_the_points_it_checks():
    """The plan checks |v| and |w| at 12 points per interval and the accelerations at the knots; sampled 20 times as
    densely over the joins of eight random starts, each keeps its speed and turn rate within 2 % of the bounds and
    the acceleration budget within rounding (the accelerations are linear between knots)."""
    worst = {"v": 0.0, "w": 0.0, "budget": 0.0}
    for start in RNG_STARTS:
        j = plan(start)
        assert j, start
        for t in np.linspace(0.0, join.duration(j), 240 * join.JOIN_KNOTS + 1)[:-1]:
            v, w, v_dot, w_dot = join.sample(j, t)[3:]
            worst["v"] = max(worst["v"], abs(v) / (join.JOIN_SPEED * V_MAX))
            worst["w"] = max(worst["w"], abs(w) / join.JOIN_TURN_RATE)
            worst["budget"] = max(worst["budget"], (abs(v_dot) / ACCEL_V + abs(w_dot) / ACCEL_W) / join.JOIN_TORQUE)
    assert worst["v"] <= 1.02 and worst["w"] <= 1.02 and worst["budget"] <= 1.0 + 1e-6, worst


@pytest.mark.parametrize("speed, behind", [(0.3, 2.0), (0.5, 0.5), (0.2, 4.0)])
def test_a_catch_up_on_a_line_takes_no_less_than_the_least_time_and_not_much_more(speed, behind):
    """At rest ``behind`` m behind a line's point that moves at ``speed``: no motion with |v'| <= A (the whole
    budget on v) and v <= v_top reaches the point with its speed sooner than bang-coast-bang (derived by hand:
    accelerate at A to v_top or to the peak u = V + sqrt(V^2/2 + A d), coast, brake to V). The plan cannot be
    shorter, its accelerations being continuous it is somewhat longer: within 20 % (bisection included)."""
    a, v_top = join.JOIN_TORQUE * ACCEL_V, join.JOIN_SPEED * V_MAX
    coast = (behind + speed * (2 * v_top - speed) / a - (2 * v_top ** 2 - speed ** 2) / (2 * a)) / (v_top - speed)
    if coast >= 0.0:
        least = v_top / a + coast + (v_top - speed) / a
    else:
        peak = speed + math.sqrt(speed ** 2 / 2 + a * behind)
        least = peak / a + (peak - speed) / a
    j = plan((-behind, 0.0, 0.0), trajectories.Line(0.0, 0.0, 0.0, speed))
    assert least <= join.duration(j) <= 1.2 * least, (least, join.duration(j))


def test_which_starts_get_a_join():
    """A join from every start, on the path point at rest too; none with join_max = 0 or one too short for any join,
    none for the paper's law or a reference read from the inputs; the same inputs give the same plan."""
    assert plan((2.0, 0.0, math.pi / 2))  # on the path point, facing along, at rest: the path moves away
    assert plan((2.0, 0.0, -math.pi / 2))
    assert plan((1.5, -0.5, 0.0))  # the paper's start, 0.71 m away
    assert plan((-1.5, 0.0, 0.0), join_max=0.0) == ()
    assert plan((-1.5, 0.0, 0.0), join_max=2.0) == ()  # 3.5 m behind a point that moves at 0.6 m/s: no join that short
    kept = plan((-1.5, 0.0, 0.0))
    join._plans.clear()
    again = plan((-1.5, 0.0, 0.0))
    assert again == kept and again is not kept  # planned anew: nothing random in it
    assert plan((-1.5, 0.0, 0.0)) is again and plan((-1.5, 0.0, 0.0), speeds=(0.1, 0.0)) != again  # kept per input
    for law, kind in (("damped", "circle"), ("paper", "circle"), ("damped", "input")):
        controller = make_controller(resolve({"law": law, "trajectory.kind": kind}))
        assert bool(getattr(controller, "join_max", 0.0)) == (law == "damped" and kind == "circle"), (law, kind)


def test_a_join_on_a_sampled_path_ends_within_its_samples():
    """join_max is 20 s, the path lasts 12 s: the planner reads the path within its samples only (its longest try
    is 12 s), and the join ends on it."""
    ts = [0.1 * k for k in range(121)]
    path = trajectories.Sampled(ts, [0.5 * t for t in ts], [0.0] * len(ts), 0.7)
    read, fitted = [], path.sample
    path.sample = lambda t, heading=None: read.append(t) or fitted(t, heading)
    join._plans.clear()
    j = plan((3.0, 3.0, 0.0), path)
    assert read and max(read) == path.t_end
    assert j and join.duration(j) <= path.t_end
    assert join.sample(j, join.duration(j) - 1e-12)[:2] == pytest.approx(path.sample(join.duration(j))[:2], abs=1e-6)


def simulate(sc, start, stop_time, **controller):
    sc = sc.replace(stop_time=stop_time, controller=controller,
                    plant={"initial.x": start[0], "initial.y": start[1], "initial.theta": start[2]})
    rows = []
    inprocess.run(sc, on_row=lambda t, values: rows.append((t, *values)))
    return np.rec.fromrecords(rows, names=("time",) + inprocess.RECORDED)


@pytest.mark.parametrize("start", [(1.5, -0.5, 0.0), (-1.5, 0.0, 0.0), (2.0, 0.0, math.pi / 2), RNG_STARTS[0]])
def test_the_loop_tracks_the_join_and_settles_on_the_path_by_8_s(start):
    """paper-circle with its damped gains, the paper's disturbances and the torque limit: from the paper's start
    (the aim: within 1 cm by 8 s), 3.5 m behind the path's first point, on it at rest and a random start, the law
    tracks the join within 2 cm, settles on the path by 8 s and is within 1 mm from 15 s on (the join's last
    millimetre decays slower under the placed velocity loop), with |tau applied| <= 0.7 N m, sooner than with the
    join off. path.error is the distance to the path, not to the join."""
    sc = scenario.load("paper-circle")
    joined = simulate(sc, start, 20.0, law="damped")
    off = simulate(sc, start, 20.0, law="damped", **{"start.join_max": 0.0})
    j = plan(start)
    during = joined["time"] < join.duration(j)
    assert np.hypot(joined["error.x"], joined["error.y"])[during].max() < 0.02
    distance = np.hypot(joined["pose.x"] - 2 * np.cos(0.3 * joined["time"]),
                        joined["pose.y"] - 2 * np.sin(0.3 * joined["time"]))
    assert joined["path.error"] == pytest.approx(distance, abs=1e-3)  # the pose recorded after the sample
    settle = {name: settle_time(run["time"], run["path.error"]) for name, run in (("join", joined), ("off", off))}
    assert settle["join"] <= 8.0 and settle["join"] < settle["off"], settle
    assert joined["path.error"][joined["time"] >= 15.0].max() <= 1e-3
    assert max(np.abs(joined["tau_applied.right"]).max(), np.abs(joined["tau_applied.left"]).max()) <= TAU_MAX + 1e-12
