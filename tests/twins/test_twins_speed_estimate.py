"""The damped law's speed estimate (speed_estimate.c) against controller/speed_estimate.py, bit for bit, on
hypothesis-generated inputs with the edges where its arithmetic turns: the calibration factor at its clamps and at a
denominator of zero, headings across +-pi, the tracker at a bandwidth of zero (its poles at z = 1) and at rest.
"""

import ctypes
import math

from hypothesis import example, given, settings
from hypothesis import strategies as st

from twin_library import ANGLE_EDGES, NUMBER_EDGES, PI, SPEED_EDGES, compares, same
from wmr_ismc.controller import speed_estimate

numbers = st.floats(-1e3, 1e3) | st.sampled_from(NUMBER_EDGES)
sums = st.floats(-10.0, 10.0) | st.sampled_from(NUMBER_EDGES + (-0.05, math.nextafter(-0.05, 0.0), 0.5, 0.75))
angles = st.floats(-4 * PI, 4 * PI) | st.sampled_from(ANGLE_EDGES)
speeds = st.floats(-3.0, 3.0) | st.sampled_from(SPEED_EDGES)
bandwidths = st.floats(0.0, 1e3) | st.sampled_from((0.0, 40.0, 1000.0))
steps = st.floats(1e-6, 1.0) | st.sampled_from((1e-3, 0.01, 0.05))
SETTINGS = settings(max_examples=200, deadline=None)
DOUBLE_OUT = ctypes.POINTER(ctypes.c_double)
GAINS = ctypes.c_double * 3


@compares("calibration_step", "calibration_factor")
@SETTINGS
@given(sums, sums, numbers, numbers, st.sampled_from((1.0, -1.0)), st.floats(0.0, 1.0),
       st.sampled_from((0.05,)) | st.floats(0.0, 1.0))
@example(0.1, 0.0, 0.0, 0.0, 1.0, 1.0, 0.05)  # (0.1 + 0.05) / 0.05 = 3: clamped to 1.5
@example(-0.05, 0.1, 0.0, 0.0, 1.0, 1.0, 0.05)  # 0 / 0.15: clamped to 1/1.5
@example(0.5, 0.75, 0.0, 0.0, 1.0, 1.0, 0.25)  # 0.75 / 1 within the clamps
@example(0.3, -0.05, 0.0, 0.0, -1.0, 0.5, 0.05)  # a denominator of zero: no information, kappa = 1
@example(math.nan, 0.0, 0.0, 0.0, 1.0, 0.5, 0.05)  # Python's max(1/1.5, nan) is 1/1.5: py_max keeps it
def test_the_calibration(twins, d_sum, u_sum, pose_increment, speed_increment, direction, decay, weight):
    state = [ctypes.c_double(d_sum), ctypes.c_double(u_sum)]
    twins.call("calibration_step", None, [DOUBLE_OUT] * 2 + [ctypes.c_double] * 4, *(ctypes.byref(x) for x in state),
               pose_increment, speed_increment, direction, decay)
    assert same(tuple(x.value for x in state),
                speed_estimate.calibration_step(d_sum, u_sum, pose_increment, speed_increment, direction, decay))
    assert same(twins.call("calibration_factor", ctypes.c_double, [ctypes.c_double] * 3, d_sum, u_sum, weight),
                speed_estimate.calibration_factor(d_sum, u_sum, weight))


def test_the_calibration_factor_by_hand():
    """(D + D_0) / (U + D_0) within [1/1.5, 1.5], and 1 where the measured speeds moved against the pose."""
    assert speed_estimate.calibration_factor(0.5, 0.75, 0.25) == 0.75
    assert speed_estimate.calibration_factor(0.1, 0.0, 0.05) == 1.5
    assert speed_estimate.calibration_factor(-0.05, 0.1, 0.05) == 1.0 / 1.5
    assert speed_estimate.calibration_factor(0.3, -0.05, 0.05) == 1.0


@compares("pose_increments")
@SETTINGS
@given(numbers, numbers, angles, numbers, numbers, angles)
@example(1.0, 0.0, -PI + 0.1, 0.0, 0.0, PI - 0.1)  # the heading turned 0.2 rad across +-pi
def test_the_pose_increments(twins, x, y, theta, x_prev, y_prev, theta_prev):
    assert same(twins.outputs("pose_increments", (x, y, theta, x_prev, y_prev, theta_prev), 2),
                speed_estimate.pose_increments(x, y, theta, x_prev, y_prev, theta_prev))


@compares("tracker_gains", "tracker_step")
@SETTINGS
@given(bandwidths, steps, numbers, speeds, numbers, speeds, numbers)
@example(0.0, 1e-3, 0.0, 0.5, 0.0, 0.5, 0.0)  # z = 1: gains (0, 0, 0), the model's acceleration alone
def test_the_tracker(twins, omega, h, innovation, speed, bias, measured, acceleration):
    gains = GAINS()
    twins.call("tracker_gains", None, [ctypes.c_double] * 2 + [GAINS], omega, h, gains)
    python_gains = speed_estimate.tracker_gains(omega, h)
    assert same(tuple(gains), python_gains)
    state = [ctypes.c_double(innovation), ctypes.c_double(speed), ctypes.c_double(bias)]
    twins.call("tracker_step", None, [DOUBLE_OUT] * 3 + [ctypes.c_double] * 3 + [GAINS],
               *(ctypes.byref(x) for x in state), measured, acceleration, h, gains)
    assert same(tuple(x.value for x in state),
                speed_estimate.tracker_step(innovation, speed, bias, measured, acceleration, h, python_gains))
