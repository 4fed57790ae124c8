"""Checks of the real loop's figures (cosim/linear/real_loop.py) against the nonlinear loop, in process or through
the co-simulated FMUs, with the backends of cosim/linear/checks.py.

- :func:`noise_check`: the torque's RMS and its sample-to-sample jitter in a run with speed noise only, against
  the noise gains times the noise's RMS;
- :func:`margin_check`: runs with measurement delay or actuator lag just inside and just outside the margins, a
  torque pulse at the start: the pulse's response decays inside and grows outside.

Each run starts on the reference at steady state without the paper's disturbances (checks.check_scenario) and is
compared with the same run without the noise or the pulse, so that what is left is the response the linear
model predicts.
"""

import math

import numpy as np

from wmr_ismc.plant.parameters import MAX_DELAY_STEPS

from .checks import _channel_torque, check_scenario
from .loop import CHANNELS, loop_model
from .real_loop import delay_margin_samples, largest_stable_lag, noise_gains, real_closed_loop, spectral_radius

NOISE_TORQUE_SHARE = 0.1  # the noise of the check makes a torque RMS of this share of tau_max: linear, unsaturated
LAG_FACTORS = (0.95, 1.05)  # of the largest stable lag, run just inside and just outside


def speed_noise_scenario(scenario):
    """The scenario started on its reference with its delay and lag, but ideal encoders on the true geometry, no
    noise and no calibration: the plant whose only measurement error a check adds is noise on the speeds.

    The calibration's factor is 1 on the true geometry, as the real loop takes it; it is switched off because a
    plant started in motion reports its first delay.steps measurements from the start, a robot at rest, which the
    calibration takes for a scale error (kappa_v = 0.69 after 38 samples, recovering over calibration_time).
    """
    sc = check_scenario(scenario)
    q = sc.plant
    return sc.replace(controller={"speed_estimate.calibration_time": 0.0},
                      plant={"sensor.counts_per_rev": 0, "sensor.wheel_radius": q["robot.wheel_radius"],
                             "sensor.half_track": q["robot.half_track"],
                             **{f"noise.{name}": 0.0 for name in ("x", "y", "theta", "v", "w")}})


def _channel_torques(tau, lm):
    """Each channel's wheel torque (n, 2) from the wheels' (n, 2): (tau_r + tau_l)/2 for v, (tau_r - tau_l)/2 for w
    (tau = Mbar_n q, Mbar_n = [[M_v, M_w], [M_v, -M_w]])."""
    return np.column_stack([0.5 * (tau[:, 0] + tau[:, 1]), 0.5 * (tau[:, 0] - tau[:, 1])])


def noise_check(scenario, backend, settle=0.5, stop_time=2.5, seed=7):
    """The torque noise of a run with white noise on the measured speeds, per channel, against the real loop.

    The noise's RMS on channel j is NOISE_TORQUE_SHARE tau_max over the predicted torque RMS gain; after ``settle``
    seconds, the command minus that of the noise-free run gives the measured RMS and the RMS of its
    sample-to-sample differences (the jitter), each against the noise RMS times its gain.
    """
    sc = speed_noise_scenario(scenario)
    lm = loop_model(sc)
    gains = [noise_gains(real_closed_loop(lm, j)) if spectral_radius(real_closed_loop(lm, j)) < 1.0 else None
             for j in range(2)]
    if None in gains:
        return {ch: {"stable": gain is not None} for ch, gain in zip(CHANNELS, gains)}
    sigma = [NOISE_TORQUE_SHARE * lm.tau_max / rms for rms, _ in gains]
    noisy = sc.replace(plant={"noise.v": sigma[0], "noise.w": sigma[1], "noise.seed": seed})
    base, run = backend(sc, lm.h, stop_time, None), backend(noisy, lm.h, stop_time, None)
    keep = base["time"] >= settle
    response = _channel_torques(run["tau_c"] - base["tau_c"], lm)[keep]
    out = {}
    for j, ch in enumerate(CHANNELS):
        rms_gain, jitter_gain = gains[j]
        measured_rms = float(np.sqrt(np.mean(response[:, j] ** 2)))
        measured_jitter = float(np.sqrt(np.mean(np.diff(response[:, j]) ** 2)))
        out[ch] = {"stable": True, "noise_rms": sigma[j], "samples": int(keep.sum()),
                   "torque_rms_predicted": sigma[j] * rms_gain, "torque_rms_measured": measured_rms,
                   "torque_jitter_predicted": sigma[j] * jitter_gain, "torque_jitter_measured": measured_jitter,
                   "rms_ratio": measured_rms / (sigma[j] * rms_gain),
                   "jitter_ratio": measured_jitter / (sigma[j] * jitter_gain)}
    return out


def _pulse_growth(sc, lm, backend, stop_time, channel):
    """max |deviation| of channel ``channel``'s speed over the last third of a run after a torque pulse over the
    first step, over its peak in the middle third (< 1: decaying), against the run without the pulse. The first
    third is left to the faster modes (the damped law's triple pole at -velocity_rate peaks after 2 / rate)."""
    pulse = _channel_torque(lm, channel, 0.05)
    base = backend(sc, lm.h, stop_time, None)
    run = backend(sc, lm.h, stop_time, lambda t: pulse if t < 0.5 * lm.h else (0.0, 0.0))
    dev = np.abs(run["nu"] - base["nu"])[:, CHANNELS.index(channel)]
    third = max(1, len(dev) // 3)
    return float(dev[-third:].max() / dev[third:2 * third].max())


def margin_check(scenario, backend, stop_time=3.0):
    """The delay margin and the largest stable lag of the real loop against runs just inside and outside them.

    The runs are of :func:`speed_noise_scenario` without noise (quantisation and noise would differ between a run
    and its pulsed twin), the margins those of its loop. The channel with the smaller margin is the one that goes
    unstable; it is run with the scenario's delay.steps
    plus the whole samples of its delay margin (inside) and one more (outside), and with its actuator lag at
    LAG_FACTORS of the largest stable one. Each row: the parameter, the linear loop's spectral radius there, the
    growth the radius predicts from the middle to the last third of the run (radius^(its samples / 3)) and the
    growth measured.
    """
    sc = speed_noise_scenario(scenario)
    lm = loop_model(sc)
    n = int(round(stop_time / lm.h))
    delays = [delay_margin_samples(lm, j) for j in range(2)]
    lags = [largest_stable_lag(lm, j) for j in range(2)]
    rows = []
    j = int(np.argmin(delays))
    d0 = sc.plant["delay.steps"]
    for extra in (delays[j], delays[j] + 1):
        if extra < 0 or d0 + extra > MAX_DELAY_STEPS:
            continue
        radius = spectral_radius(real_closed_loop(lm, j, extra))
        run = sc.replace(plant={"delay.steps": d0 + extra})
        rows.append({"parameter": "delay.steps", "value": d0 + extra, "channel": CHANNELS[j], "inside": extra
                     == delays[j], "spectral_radius": radius, "growth_predicted": radius ** (n / 3),
                     "growth_measured": _pulse_growth(run, lm, backend, stop_time, CHANNELS[j])})
    j = int(np.argmin(lags))
    if math.isfinite(lags[j]) and lags[j] > 0.0:
        for factor in LAG_FACTORS:
            lag = factor * lags[j]
            radius = spectral_radius(real_closed_loop(lm, j, 0, lag))
            run = sc.replace(plant={"actuator.time_constant": lag})
            rows.append({"parameter": "actuator.time_constant", "value": lag, "channel": CHANNELS[j],
                         "inside": factor < 1.0, "spectral_radius": radius, "growth_predicted": radius ** (n / 3),
                         "growth_measured": _pulse_growth(run, lm, backend, stop_time, CHANNELS[j])})
    return rows
