"""The real loop of the linear analysis (cosim/linear/real_loop.py): the speed estimate, delay, lag and noise in the
sampled velocity loop, against hand-derived cases, the ideal loop's own model and runs of the pythonfmu FMUs."""

import math

import control as ct
import numpy as np
import pytest

from wmr_ismc.cosim import linear
from wmr_ismc.cosim.config import scenario
from wmr_ismc.cosim.linear import real_checks, real_loop, summary
from wmr_ismc.cosim.linear.merit import freqresp


def test_the_noise_gains_of_a_first_order_loop_are_its_h2_norm_by_hand():
    # x+ = a x + b n, y = c x: E y^2 = c^2 b^2 / (1 - a^2); E y_k+1 y_k = a E y^2, so the jitter's square is
    # 2 (1 - a) E y^2
    a, b, c, h = 0.9, 0.5, 2.0, 0.01
    sys = ct.ss([[a]], [[b]], [[c]], [[0.0]], dt=h, inputs=["noise"], outputs=["tau"])
    rms, jitter = real_loop.noise_gains(sys)
    assert rms == pytest.approx(c * b / math.sqrt(1.0 - a * a), rel=1e-12)
    assert jitter == pytest.approx(math.sqrt(2.0 * (1.0 - a)) * c * b / math.sqrt(1.0 - a * a), rel=1e-12)
    # a feedthrough adds D^2 and the cross term C B D to the lag-one covariance: y = n (a = 0 state unused) is white,
    # its difference of two independent samples has variance 2
    white = ct.ss([[0.0]], [[0.0]], [[0.0]], [[1.0]], dt=h, inputs=["noise"], outputs=["tau"])
    assert real_loop.noise_gains(white) == pytest.approx((1.0, math.sqrt(2.0)), rel=1e-12)


def test_the_delay_margin_of_a_sampled_integrator_is_its_phase_margin_over_its_crossover():
    # L(z) = k h / (z - 1): |L| = 1 where 2 sin(w h / 2) = k h; angle L = -(pi/2 + w h/2), so the delay that takes
    # it to -1 is (pi/2 - w_c h/2) / w_c
    k, h = 20.0, 0.001
    L = ct.tf([k * h], [1.0, -1.0], dt=h)
    w_c = 2.0 / h * math.asin(k * h / 2.0)
    assert real_loop.delay_margin_s(ct.ss(L)) == pytest.approx((math.pi / 2 - w_c * h / 2) / w_c, rel=1e-9)


@pytest.mark.parametrize("law", ["paper", "damped"])
def test_the_real_loop_of_an_ideal_robot_without_estimate_is_the_velocity_loop(law):
    # paper-circle's plant measures exactly, at once, and applies the command unlagged: without the damped law's
    # speed estimate the real loop's gain is the hand-built discrete channel's (cosim/linear/channel.py), as wired
    sc = summary.analysed(scenario.load("paper-circle").replace(controller={"speed_estimate.bandwidth": 0.0}),
                          law)[0]
    lm = linear.loop_model(sc)
    omega = np.logspace(-1, math.log10(0.9 * math.pi / lm.h), 50)
    for j in range(2):
        want = freqresp(linear.channel_loop_gain(lm, j, dt=True, aux_path=True), omega)
        np.testing.assert_allclose(freqresp(real_loop.real_loop_gain(lm, j), omega), want, rtol=1e-9)


def test_the_whole_samples_of_delay_margin_agree_with_the_delay_margin_in_seconds():
    # two computations: the first whole number of extra samples at which the closed loop's spectral radius reaches 1,
    # and the frequency response's delay margin (the loop's delay enters no other way)
    lm = linear.loop_model(summary.analysed("real-robot", "damped")[0])
    merits = real_loop.real_merits(lm)
    for ch in linear.CHANNELS:
        m = merits[ch]
        assert m["delay_margin_whole_samples"] == math.ceil(m["delay_margin_samples"]) - 1
        # the real robot's 1 ms delay, 20 ms lag and encoders cost the damped law's loop margin against its ideal form
        assert m["pm_deg"] < 30.0 and m["delay_margin_s"] > 0.03
    assert merits["parameters"]["w"]["calibration"] == pytest.approx(1.0 / merits["parameters"]["w"]["sensor_scale"])


def test_the_paper_law_without_an_estimate_turns_speed_noise_into_torque_jitter_two_hundred_times_the_damped_laws():
    gains = {law: real_loop.real_merits(linear.loop_model(summary.analysed("paper-circle", law)[0]))
             for law in ("paper", "damped")}
    for ch in linear.CHANNELS:
        # the paper's law feeds the measured speed through -(c + K) = -(7 + 30) 1/s into the command at once: the
        # jitter of white noise is at least sqrt(2) (c + K) times the wheel's torque per unit q
        wheel = gains["paper"]["parameters"][ch]["wheel_torque_per_q"]
        assert gains["paper"][ch]["torque_jitter_per_noise"] > 0.99 * math.sqrt(2.0) * 37.0 * wheel
        assert gains["paper"][ch]["torque_jitter_per_noise"] > 200.0 * gains["damped"][ch]["torque_jitter_per_noise"]


@pytest.fixture(scope="module")
def python_backend(fmu_paths):
    return linear.fmu_backend(fmu_paths)


@pytest.mark.parametrize("name, law", [("real-robot", "damped"), ("paper-circle", "paper")])
def test_the_torque_jitter_of_speed_noise_through_the_fmus_is_the_predicted_one(python_backend, name, law):
    rows = real_checks.noise_check(summary.analysed(name, law)[0], python_backend, stop_time=1.5)
    for ch, r in rows.items():
        # a thousand samples of jitter: its RMS is known to a few per cent (measured 0.92 to 1.02)
        assert 0.88 < r["jitter_ratio"] < 1.12, (ch, r)
        assert r["torque_rms_measured"] < 0.2 * 0.7  # the noise was chosen for a tenth of tau_max: unsaturated


@pytest.mark.parametrize("name, law", [("paper-circle", "damped"), ("real-robot", "paper")])
def test_delay_and_lag_just_inside_the_margins_decay_and_just_outside_grow_through_the_fmus(python_backend, name,
                                                                                             law):
    rows = real_checks.margin_check(summary.analysed(name, law)[0], python_backend, stop_time=2.0)
    assert {r["parameter"] for r in rows} == {"delay.steps", "actuator.time_constant"} and len(rows) == 4
    for r in rows:
        assert (r["growth_measured"] < 1.0) == r["inside"], r
        assert r["growth_measured"] == pytest.approx(r["growth_predicted"], rel=0.05), r
