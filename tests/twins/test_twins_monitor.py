"""The tracking monitor (monitor.c) against controller/monitor.py, bit for bit and letter for letter: the window
averages, the sign changes, the likely cause and the monitor's step from hypothesis-generated states, with the edges
where it turns (the band's edge, the hold and the convergence time reached exactly, the chatter thresholds, a
percentage halfway between two integers, which both round half to even).
"""

import ctypes
import math

from hypothesis import example, given, settings
from hypothesis import strategies as st

from twin_library import NUMBER_EDGES, TAU_MAX, TORQUE_EDGES, MonitorState, compares, same
from wmr_ismc.controller import monitor

numbers = st.floats(-1e3, 1e3) | st.sampled_from(NUMBER_EDGES)
torques = st.floats(-3.0, 3.0) | st.sampled_from(TORQUE_EDGES)
fractions = st.floats(0.0, 1.0) | st.sampled_from((0.0, 1.0, 0.5, math.nextafter(0.5, 1.0), 0.1, 0.3, 0.625, 0.875))
steps = st.floats(1e-6, 1.0) | st.sampled_from((1e-3, 0.02, 0.05))
bounds = steps | st.sampled_from((math.inf, 0.0197))
times = st.floats(0.0, 100.0) | st.sampled_from((0.0, 0.5, 20.0, 20.25))
distances = st.floats(0.0, 0.2) | st.sampled_from((0.0, monitor.BAND, math.nextafter(monitor.BAND, 0.0), 0.05,
                                                   math.nextafter(0.05, 1.0)))
states = st.tuples(st.sampled_from((monitor.CONVERGING, monitor.TRACKING, monitor.LOST)),
                   st.sampled_from((-1.0, 0.0, 19.75)) | st.floats(0.0, 100.0), fractions, fractions,
                   st.floats(0.0, 10.0) | st.just(0.0), st.booleans(), st.floats(0.0, 100.0) | st.just(0.0))
SETTINGS = settings(max_examples=300, deadline=None)
WHY = 4096
PAIR = ctypes.c_double * 2


@compares("window_average")
@SETTINGS
@given(numbers, numbers, st.floats(0.0, 1.0))
def test_the_window_average(twins, average, value, decay):
    assert same(twins.call("window_average", ctypes.c_double, [ctypes.c_double] * 3, average, value, decay),
                monitor.window_average(average, value, decay))


@compares("sign_changed")
@SETTINGS
@given(torques, torques)
@example(0.0, -0.5)  # from zero: no change of sign
@example(-0.0, 0.5)
@example(5e-324, -5e-324)
def test_sign_changed(twins, tau, tau_last):
    assert twins.call("sign_changed", ctypes.c_int, [ctypes.c_double] * 2, tau, tau_last) == \
        monitor.sign_changed(tau, tau_last)


@compares("likely_cause")
@SETTINGS
@given(steps, bounds, fractions, st.floats(0.0, 10.0), st.floats(0.0, 100.0) | st.just(monitor.NOISY_SPEEDS),
       st.sampled_from((TAU_MAX, 0.35)) | st.floats(1e-3, 10.0))
@example(0.05, 0.0197, 0.0, 0.0, 0.0, TAU_MAX)  # the step beyond the bound
@example(1e-3, 0.0197, 0.625, 0.0, 0.0, TAU_MAX)  # 62.5 %: rounded half to even, 62
@example(1e-3, 0.0197, 0.875, 0.0, 0.0, TAU_MAX)  # 87.5 %: 88
@example(1e-3, 0.0197, 0.0, 0.25 * TAU_MAX, 5.0, TAU_MAX)  # both at their thresholds: not noise
@example(1e-3, 0.0197, 0.0, 123456789.0, 0.0, TAU_MAX)  # .3g in exponent form
def test_the_likely_cause(twins, h, step_bound, saturated_fraction, jitter_rms, speed_change_rms, tau_max):
    why = ctypes.create_string_buffer(WHY)
    twins.call("likely_cause", None, [ctypes.c_double] * 6 + [ctypes.c_char_p, ctypes.c_size_t], h, step_bound,
               saturated_fraction, jitter_rms, speed_change_rms, tau_max, why, WHY)
    assert why.value.decode() == monitor.likely_cause(h, step_bound, saturated_fraction, jitter_rms, speed_change_rms,
                                                      tau_max)


def test_the_likely_cause_prints_as_written():
    """The conversions by hand: .4g of the step and bound, .0f of a percentage halfway (62.5 % and 87.5 %: to even),
    .3g of a large RMS in exponent form."""
    assert monitor.likely_cause(0.05, 0.0197, 0.0, 0.0, 0.0, TAU_MAX).startswith(
        "the communication step 0.05 s exceeds the step bound 0.0197 s")
    assert "at 62 % of the samples" in monitor.likely_cause(1e-3, 0.0197, 0.625, 0.0, 0.0, TAU_MAX)
    assert "at 88 % of the samples" in monitor.likely_cause(1e-3, 0.0197, 0.875, 0.0, 0.0, TAU_MAX)
    assert "the command by 1.23e+08 N.m RMS" in monitor.likely_cause(1e-3, 0.0197, 0.0, 123456789.0, 0.0, TAU_MAX)


@compares("monitor_sample")
@SETTINGS
@given(states, times, steps, distances, st.tuples(torques, torques), st.tuples(torques, torques), st.booleans(),
       st.floats(0.0, 100.0), times, bounds, st.sampled_from((0.05, 0.01, math.inf)),
       st.sampled_from((20.0, 1e-3, math.inf)), st.sampled_from((TAU_MAX, 0.35)))
@example((monitor.TRACKING, -1.0, 0.0, 0.0, 0.0, False, 0.0), 3.0, 1e-3, math.nextafter(0.05, 1.0), (0.1, 0.1),
         (0.1, 0.1), False, 0.0, 0.0, 0.0197, 0.05, 20.0, TAU_MAX)  # lost: just beyond monitor.lost_distance
@example((monitor.CONVERGING, 19.75, 0.0, 0.0, 0.0, False, 0.0), 20.25, 1e-3, 0.0, (0.1, 0.1), (0.1, 0.1), False,
         0.0, 0.0, 0.0197, 0.05, 20.0, TAU_MAX)  # in the band for exactly HOLD: tracking
@example((monitor.CONVERGING, -1.0, 0.9, 0.6, 0.0, False, 30.0), 20.25, 1e-3, 0.2, (0.9, -0.9), (-0.9, 0.9), True,
         40.0, 0.0, 0.0197, 0.05, 20.0, TAU_MAX)  # not converged, chatter, noisy speeds: both warnings in one
@example((monitor.LOST, -1.0, 0.9, 0.09, 0.0, True, 0.0), 5.0, 1e-3, 0.2, (0.1, 0.1), (0.1, 0.1), True, 0.0, 0.0,
         0.0197, 0.05, 20.0, TAU_MAX)  # the chatter ends
def test_the_monitor_step(twins, state, t, h, distance, tau, tau_last, saturated, speed_change, due, step_bound,
                          lost_distance, converge_time, tau_max):
    c_state = MonitorState(*state)
    why = ctypes.create_string_buffer(WHY)
    warned = twins.call("monitor_sample", ctypes.c_int, [ctypes.POINTER(MonitorState)] + [ctypes.c_double] * 3
                        + [PAIR, PAIR, ctypes.c_int] + [ctypes.c_double] * 6 + [ctypes.c_char_p, ctypes.c_size_t],
                        ctypes.byref(c_state), t, h, distance, PAIR(*tau), PAIR(*tau_last), saturated, speed_change,
                        due, step_bound, lost_distance, converge_time, tau_max, why, WHY)
    python_state, message = monitor.monitor_sample(state, t, h, distance, tau, tau_last, saturated, speed_change, due,
                                                   step_bound, lost_distance, converge_time, tau_max)
    c_tuple = tuple(getattr(c_state, name) for name, _ in MonitorState._fields_)
    assert c_tuple[0] == python_state[0] and same(c_tuple[1:5] + c_tuple[6:], python_state[1:5] + python_state[6:])
    assert bool(c_tuple[5]) == python_state[5]
    assert bool(warned) == (message is not None)
    assert message is None or why.value.decode() == message
