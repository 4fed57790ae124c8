"""The least-time yardstick (cosim/tune/least_time.py) against the time-optimal catch-up derived by hand."""

import math

import pytest

from wmr_ismc.cosim.config import scenario
from wmr_ismc.cosim.tune.least_time import Problem, least_time

V_D, V_MAX, BEHIND = 0.6, 1.0, 0.5  # m/s, m/s, m


def catch_up_time(accel, v_d, v_max, distance):
    """Rest to the speed v_d of a reference ``distance`` ahead, at +-accel and |v| <= v_max (bang-coast-bang):
    accelerate to v_max, cruise for t_c, brake to v_d, meeting the reference."""
    t_up, t_down = v_max / accel, (v_max - v_d) / accel
    covered = v_max ** 2 / (2 * accel) + (v_max ** 2 - v_d ** 2) / (2 * accel)  # while accelerating and braking
    t_cruise = (distance + v_d * (t_up + t_down) - covered) / (v_max - v_d)
    assert t_cruise > 0  # this start needs the cruise: v_max binds
    return t_up + t_cruise + t_down


def line_behind_the_reference():
    # a robot at rest on the line, BEHIND m behind its reference, facing along it; no disturbance
    return scenario.load("line").replace(
        controller={"law": "damped", "trajectory.x0": 0.0, "trajectory.y0": 0.0, "trajectory.heading": 0.0,
                    "trajectory.speed": V_D, "limit.v_max": V_MAX},
        plant={"initial.x": -BEHIND, "initial.y": 0.0, "initial.theta": 0.0, "initial.v": 0.0, "initial.w": 0.0,
               "disturbance.torque_scale": 0.0, "disturbance.force_scale": 0.0})


def test_the_least_time_to_a_reference_ahead_is_the_bang_coast_bang_catch_up():
    sc = line_behind_the_reference()
    p = sc.plant
    accel = 2 * p["limit.tau_max"] / (p["robot.wheel_radius"] * p["robot.mass"])  # both wheels at the limit
    expected = catch_up_time(accel, V_D, V_MAX, BEHIND)  # 1.768 s
    problem = Problem(sc, "state", knots=12, iterations=150)
    bracket = least_time(problem, 0.6 * expected, 1.4 * expected, bisections=5, seeds=2)
    resolution = 0.8 * expected / 2 ** 5
    # nothing faster than the time-optimal control, and the piecewise-constant torques come close to it
    assert expected - resolution <= bracket.high <= expected + 2 * resolution
    assert bracket.low >= expected - 2 * resolution
    assert bracket.low < bracket.high
    # the trajectory found keeps the torque limit and the speed bound and ends on the reference
    assert max(abs(t) for pair in bracket.torques for t in pair) <= p["limit.tau_max"] + 1e-12
    rows = problem.run(bracket.high, [t / p["limit.tau_max"] for pair in bracket.torques for t in pair])
    assert max(abs(row[4]) for row in rows) <= V_MAX + 1e-6
    t, x, y, theta, v, w = rows[-1]
    assert (x, y, v, w) == pytest.approx((V_D * t, 0.0, V_D, 0.0), abs=1e-5)
    assert math.remainder(theta, math.tau) == pytest.approx(0.0, abs=1e-5)


def test_a_band_target_is_reached_no_later_than_the_state_it_contains():
    """Within 1 cm over the hold is weaker than on the reference with its speed: never slower."""
    sc = line_behind_the_reference()
    state = least_time(Problem(sc, "state", knots=8, iterations=100), 1.0, 2.6, bisections=2, seeds=1)
    band = least_time(Problem(sc, "band", knots=8, hold=0.5, iterations=100), 1.0, 2.6, bisections=2, seeds=1)
    assert math.isfinite(state.high)
    assert band.high <= state.high
    with pytest.raises(ValueError, match="'state' or 'band'"):
        Problem(sc, "settled")
    with pytest.raises(ValueError, match="0 < low < high"):
        least_time(Problem(sc, "state"), 3.0, 2.0)
