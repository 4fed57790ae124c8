"""The damped law's speed estimate (controller/speed_estimate.py) against hand-derived values: the tracker's
poles and steady states, the calibration's closed form, the pose increments of an arc; in the closed loop, the
calibration of a wrong encoder geometry and the measured speeds passed through when it is off."""

import math

import numpy as np
import pytest

from wmr_ismc.controller.speed_estimate import (
    KAPPA_LIMIT,
    calibration_factor,
    calibration_step,
    pose_increments,
    tracker_gains,
    tracker_step,
)
from wmr_ismc.cosim.config import scenario
from wmr_ismc.cosim.engine import inprocess


def tracker_matrix(omega, h):
    """The tracker's linear map of (e, nu, b) with no input, column by column from unit states."""
    gains = tracker_gains(omega, h)
    return np.array([tracker_step(*unit, 0.0, 0.0, h, gains) for unit in np.eye(3)]).T


@pytest.mark.parametrize("omega, h", [(40.0, 1e-3), (40.0, 0.01), (5.0, 0.02), (200.0, 1e-3)])
def test_the_tracker_has_a_triple_pole_at_exp_minus_omega_h(omega, h):
    """The gains place all three poles of the error dynamics at z = exp(-omega h): the characteristic
    polynomial of the map is (z - exp(-omega h))^3."""
    z = math.exp(-omega * h)
    assert np.poly(tracker_matrix(omega, h)) == pytest.approx(np.poly([z, z, z]), abs=1e-12)


def run_tracker(measured, acceleration, steps, omega=40.0, h=1e-3):
    gains, state = tracker_gains(omega, h), (0.0, 0.0, 0.0)
    for k in range(steps):
        state = tracker_step(*state, measured(k * h), acceleration, h, gains)
    return state


def test_a_constant_speed_is_tracked_without_error():
    """Measured 0.6 m/s, no model acceleration: after 1 s (40 time constants) nu = 0.6, the bias and the
    innovation are zero."""
    e, nu, b = run_tracker(lambda t: 0.6, 0.0, 1000)
    assert (e, nu, b) == pytest.approx((0.0, 0.6, 0.0), abs=1e-9)


def test_the_bias_absorbs_a_wrong_model_acceleration():
    """The model expects 2 m/s2 while the speed stays at 0.3 m/s: the bias converges to -2, the speed to 0.3
    (a model error costs no steady speed error)."""
    e, nu, b = run_tracker(lambda t: 0.3, 2.0, 2000)
    assert (e, nu, b) == pytest.approx((0.0, 0.3, -2.0), abs=1e-8)


def test_a_ramp_is_tracked_without_lag():
    """A speed ramp 0.5 t with no model acceleration is followed without lag, the bias at the slope. A sample's
    measured speed is the mean over its interval [t, t + h] (what differenced encoders give), 0.5 (t + h/2);
    nu is the speed at the interval's end."""
    h = 1e-3
    e, nu, b = run_tracker(lambda t: 0.5 * (t + 0.5 * h), 0.0, 2000, h=h)
    assert b == pytest.approx(0.5, abs=1e-7)
    assert nu == pytest.approx(0.5 * 2000 * h, abs=1e-9)


def test_the_calibration_factor_is_the_closed_form_of_its_sums():
    """Constant motion: d per sample along the pose while the speeds report d / 1.1. With forgetting a over n
    samples D = d (1 - a^n) / (1 - a), U = D / 1.1, and kappa = (D + D0) / (U + D0), which tends to 1.1."""
    d, a, n, weight = 6e-4, math.exp(-1e-3 / 5.0), 20000, 0.05
    sums = (0.0, 0.0)
    for _ in range(n):
        sums = calibration_step(*sums, d, d / 1.1, 1.0, a)
    expected_d = d * (1.0 - a ** n) / (1.0 - a)
    assert sums == pytest.approx((expected_d, expected_d / 1.1), rel=1e-9)
    kappa = calibration_factor(*sums, weight)
    assert kappa == pytest.approx((expected_d + weight) / (expected_d / 1.1 + weight), rel=1e-12)
    assert 1.09 < kappa < 1.1


def test_the_calibration_is_signed_by_the_direction_and_bounded():
    """Backwards motion (negative increments, direction -1) calibrates as forwards; a factor beyond the limit
    is cut; speeds that moved against the pose (U + D0 <= 0) give 1."""
    forwards = calibration_step(0.0, 0.0, 0.01, 0.008, 1.0, 1.0)
    backwards = calibration_step(0.0, 0.0, -0.01, -0.008, -1.0, 1.0)
    assert forwards == backwards == (0.01, 0.008)
    assert calibration_factor(10.0, 1.0, 0.05) == KAPPA_LIMIT
    assert calibration_factor(1.0, 10.0, 0.05) == 1.0 / KAPPA_LIMIT
    assert calibration_factor(1.0, -0.05, 0.05) == 1.0


@pytest.mark.parametrize("turn", [0.0, 0.01, -0.3, 1.0])
def test_the_pose_increments_of_an_arc_are_its_chord_and_its_turn(turn):
    """A robot on an arc of radius 2 m through the angle phi moves the chord 2 R sin(phi/2) along the mid
    heading, exactly; the heading turned is phi, also across +-pi."""
    radius, theta0 = 2.0, math.pi - 0.1
    if turn:
        centre = (-radius * math.sin(theta0), radius * math.cos(theta0))
        x1 = centre[0] + radius * math.sin(theta0 + turn)
        y1 = centre[1] - radius * math.cos(theta0 + turn)
        chord = 2.0 * radius * math.sin(turn / 2.0)
    else:
        x1, y1, chord = 0.3 * math.cos(theta0), 0.3 * math.sin(theta0), 0.3
    theta1 = math.remainder(theta0 + turn, 2.0 * math.pi)
    d_v, d_w = pose_increments(x1, y1, theta1, 0.0, 0.0, theta0)
    assert d_v == pytest.approx(chord, abs=1e-12)
    assert d_w == pytest.approx(turn, abs=1e-12)


def closed_loop(plant, controller=None, stop_time=20.0):
    sc = scenario.load("paper-circle").replace(stop_time=stop_time, controller={"law": "damped", **(controller or {})},
                                               plant=plant)
    rows = []
    inprocess.run(sc, on_row=lambda t, values: rows.append((t, *values)))
    return np.rec.fromrecords(rows, names=("time",) + inprocess.RECORDED)


def test_the_calibration_finds_the_encoders_geometry_error():
    """True wheel radius 5 % above and half track 5 % below what the encoders assume: the true v is 1.05 times
    the measured, the true w 1.05 / 0.95 times. After 20 s on the circle (the forgetting time 5 s) the factors
    are those within 0.5 %, and the speeds the law uses are the true ones within 1 %."""
    run = closed_loop({"robot.wheel_radius": 0.0525, "robot.half_track": 0.1425, "sensor.counts_per_rev": 65536})
    late = run["time"] >= 15.0
    assert run["calibration.v"][late] == pytest.approx(1.05, rel=5e-3)
    assert run["calibration.w"][late] == pytest.approx(1.05 / 0.95, rel=5e-3)
    assert run["speed.v"][late] == pytest.approx(run["true_velocity.v"][late], rel=1e-2)
    assert run["speed.w"][late] == pytest.approx(run["true_velocity.w"][late], rel=1e-2)


def test_with_its_three_rates_zero_the_law_uses_the_measured_speeds_as_they_are():
    """damped.velocity_rate, speed_estimate.bandwidth and speed_estimate.calibration_time 0: the speeds the law
    uses are the measured ones bit for bit (here noisy encoder speeds), the calibration stays 1."""
    off = {"damped.velocity_rate": 0.0, "speed_estimate.bandwidth": 0.0, "speed_estimate.calibration_time": 0.0}
    run = closed_loop({"sensor.counts_per_rev": 1024, "noise.v": 0.01}, off, stop_time=2.0)
    assert np.array_equal(run["speed.v"], run["velocity.v"]) and np.array_equal(run["speed.w"], run["velocity.w"])
    assert (run["calibration.v"] == 1.0).all() and (run["calibration.w"] == 1.0).all()
