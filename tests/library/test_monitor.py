"""The tracking monitor (controller/monitor.py): each episode said once, at the sample the rules give, with
the likely cause; in a closed loop, silence on the ideal plant and a warning when the robot is hopeless."""

import logging
import math

import numpy as np
import pytest

from wmr_ismc.controller.monitor import (
    BAND,
    CONVERGING,
    HOLD,
    LOST,
    START,
    TRACKING,
    WINDOW,
    likely_cause,
    monitor_sample,
)
from wmr_ismc.cosim.config import scenario
from wmr_ismc.cosim.engine import inprocess
from wmr_ismc.cosim.records import metrics

H = 1e-3
TAU_MAX = 0.7


def drive(distances, taus=None, saturated=False, due=0.0, lost_distance=0.05, converge_time=20.0, t0=0.0,
          speed_change=0.5):
    """The monitor over samples at H apart: (the states, {sample index: message})."""
    state, states, messages = START, [], {}
    tau_last = (0.1, 0.1)
    for k, distance in enumerate(distances):
        tau = taus[k] if taus is not None else (0.1, 0.1)
        state, message = monitor_sample(state, t0 + (k + 1) * H, H, distance, tau, tau_last, saturated,
                                        speed_change, due, 0.0197,
                                        lost_distance, converge_time, TAU_MAX)
        tau_last = tau
        states.append(state)
        if message is not None:
            messages[k] = message
    return states, messages


def test_tracking_then_lost_is_said_once_per_episode():
    """In the band for 1 s (tracking from HOLD = 0.5 s on), then 6 cm off for 1 s (lost at its first sample,
    one message), back for 1 s (tracking again, silently), 6 cm off again (a second message). 3 cm off (outside
    the band, inside lost_distance) while tracking says nothing."""
    n = 1000
    distances = [0.005] * n + [0.03] * n + [0.06] * n + [0.005] * n + [0.06] * n
    states, messages = drive(distances)
    assert states[int(HOLD / H) - 1][0] == CONVERGING and states[int(HOLD / H) + 1][0] == TRACKING
    assert states[2 * n - 1][0] == TRACKING
    assert sorted(messages) == [2 * n, 4 * n]
    assert messages[2 * n].startswith("t = 2.00 s: the robot is 0.06 m from the path after it tracked it within "
                                      f"{BAND:g} m")
    assert states[4 * n - 1][0] == TRACKING and states[-1][0] == LOST


def test_a_robot_that_never_converges_is_said_lost_once_after_converge_time():
    """Never within the band, due at 2 s, converge_time 3 s: one message at the first sample with t - 2 > 3."""
    states, messages = drive([0.5] * 8000, due=2.0, converge_time=3.0)
    (k, message), = messages.items()
    first = next(i for i in range(8000) if (i + 1) * H - 2.0 > 3.0)
    assert k == first and message.startswith("t = 5.00 s: the robot has not come within 0.01 m of the path 3 s after "
                                             "it was due to (0.5 m away)")
    assert states[k - 1][0] == CONVERGING and states[k][0] == LOST


def test_a_command_that_changes_sign_at_every_saturated_sample_chatters():
    """+-1 N m alternating, saturated: both window averages are 1 - exp(-n H / WINDOW) after n samples, above 1/2
    from n = ceil(WINDOW ln 2 / H) = 694 on; the mean square change is 4 (1 - exp(-n H / WINDOW)), an RMS far
    above 0.25 tau_max: the cause is noise. The chatter ends once the sign changes at fewer than 10 % of the
    samples: m samples after the last change of sign, the fraction f exp(-m H / WINDOW) with f its value then."""
    n_on = math.ceil(WINDOW * math.log(2.0) / H)
    taus = [(1.0, -1.0) if k % 2 == 0 else (-1.0, 1.0) for k in range(2000)] + [(1.0, -1.0)] * 3000
    states, messages = drive([0.005] * 5000, taus=taus, saturated=True)
    assert list(messages) == [n_on - 1]
    assert f"changing sign at {100 * (1 - math.exp(-n_on * H / WINDOW)):.0f} % of the samples" in messages[n_on - 1]
    assert "likely cause: measurement noise" in messages[n_on - 1]
    assert not states[n_on - 2][5] and states[n_on - 1][5]
    # the speed change's window mean square from 0 towards 0.5^2 over the 5000 samples
    assert states[-1][6] == pytest.approx(0.25 * (1.0 - math.exp(-5000 * H / WINDOW)), rel=1e-9)
    off = next(k for k in range(2000, 5000) if not states[k][5])
    last_flip = states[2000][3]  # sample 2000 flips the last time
    expected = 2000 + next(m for m in range(1, 3000) if last_flip * math.exp(-m * H / WINDOW) < 0.1)
    assert off == expected


def test_the_likely_cause_names_the_step_then_noise_then_saturation():
    """In the order the rules take them: a step above the bound, a jittering command (over 0.25 tau_max RMS) or
    measured speeds changing over 5 times as fast as the torque allows, saturation over 30 % of the samples."""
    assert "take smaller steps" in likely_cause(0.05, 0.0197, 0.9, 10.0, 50.0, TAU_MAX)
    assert "the command by 0.2 N.m RMS" in likely_cause(1e-3, 0.0197, 0.9, 0.2, 1.0, TAU_MAX)
    assert "change from one sample to the next 6 times" in likely_cause(1e-3, 0.0197, 0.9, 0.1, 6.0, TAU_MAX)
    assert "saturation: the command exceeded limit.tau_max at 40 %" in likely_cause(1e-3, 0.0197, 0.4, 0.1, 4.0,
                                                                                    TAU_MAX)
    assert likely_cause(1e-3, 0.0197, 0.2, 0.1, 4.0, TAU_MAX).startswith("a disturbance or a model error")


def closed_loop(plant, stop_time=12.0):
    """paper-circle with the default law, the monitor's converge time 3 s: the recorded rows and the warnings the
    in-process engine logged."""
    sc = scenario.load("paper-circle").replace(stop_time=stop_time, controller={"law": "damped",
                                                                                 "monitor.converge_time": 3.0},
                                               plant=plant)
    rows, said = [], []
    keep = logging.Handler(logging.WARNING)
    keep.emit = lambda record: said.append(record.getMessage().removeprefix("controller: "))
    inprocess.log.addHandler(keep)
    try:
        inprocess.run(sc, on_row=lambda t, values: rows.append((t, *values)))
    finally:
        inprocess.log.removeHandler(keep)
    return np.rec.fromrecords(rows, names=("time",) + inprocess.RECORDED), said


def test_the_ideal_loop_is_silent_and_a_hopeless_gyro_is_said():
    """The ideal plant: settled, no warning, tracking.lost never set. Gyro noise of 1 rad/s per sample: the robot
    never converges, one warning (3 s after its join ends, at about 7 s) blaming noise, and the summary counts the
    episode from the row at which tracking.lost turned on."""
    ideal, said = closed_loop({})
    assert said == [] and not ideal["tracking.lost"].any() and not ideal["command.chatter"].any()
    noisy, said = closed_loop({"noise.w": 1.0})
    (message,) = said
    assert "has not come within 0.01 m of the path 3 s after it was due to" in message
    assert "likely cause: measurement noise" in message
    summary = metrics.summarize(noisy, TAU_MAX)
    first = noisy["time"][np.argmax(noisy["tracking.lost"] > 0.5)]
    assert summary["tracking_lost_episodes"] == 1 and summary["tracking_lost_first_s"] == first
    assert float(message.split(" s:")[0].removeprefix("t = ")) == pytest.approx(first, abs=0.011)
