"""Linear analysis of the velocity loop: analytic poles, cross-checks, margins, nonlinear agreement, report."""

import json
import logging
import math
import re

import control as ct
import numpy as np
import pytest
from scipy import optimize

from cli_runner import markdown_tables, run_cli
from wmr_ismc.controller.kinematic import filter_sigmas
from wmr_ismc.controller.parameters import kinematic_gains
from wmr_ismc.cosim import linear
from wmr_ismc.cosim.config import scenario
from wmr_ismc.cosim.linear import kinematic_modes, merit, two_wheel, whole_loop
from wmr_ismc.cosim.linear import loop as linear_loop
from wmr_ismc.cosim.linear.figures import crossover_branch
from wmr_ismc.cosim.linear.report import fmt
from wmr_ismc.cosim.linear.sampled import sampled
from wmr_ismc.fmu_src import native_build


@pytest.fixture(scope="module")
def lm():
    return linear.loop_model("paper-circle")


def _off(name):
    return linear.loop_model("paper-circle", controller={"switch.observer": False, "switch.aux": False})


def test_analytic_poles_observer_and_aux_off():
    m = _off("paper-circle")
    for j in range(2):
        c = m.c[j]
        K = m.lambda1 * m.k_tanh + m.lambda2  # tanh(k s) ~ k s at s = 0: 0.5 * 20 + 20 = 30
        expected = np.sort(np.array([-K, -c]))  # -30 and -7
        hand = np.sort(np.linalg.eigvals(linear.channel_closed_loop(m, j).A).real)
        np.testing.assert_allclose(hand, expected, rtol=0, atol=1e-9)
    mimo = np.sort(linear.closed_loop_poles(m).real)
    np.testing.assert_allclose(mimo, np.sort([-30.0, -30.0, -7.0, -7.0]), rtol=0, atol=1e-9)
    assert np.abs(linear.closed_loop_poles(m).imag).max() < 1e-9


def test_analytic_poles_with_observer_and_aux(lm):
    # (p + c)(p^2 + K p + L)(p + K_eps): -7, -15 +- j sqrt(1000 - 225), -5
    expected = np.sort_complex(np.array([-7.0, -15 + 1j * math.sqrt(775.0), -15 - 1j * math.sqrt(775.0), -5.0]))
    for j in range(2):
        np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(linear.channel_closed_loop(lm, j).A)), expected,
                                   atol=1e-9)


def test_handbuilt_interconnect_and_linearize_agree(lm):
    omega = np.logspace(-1, 3, 9)
    cont = linear.mimo_closed_loop(lm)
    lin = linear.linearized_loop(lm)
    ref = cont(1j * omega)
    # linearize differentiates numerically (step 1e-6): agreement to ~1e-9 relative
    assert np.abs(lin(1j * omega) - ref).max() <= 1e-7 * np.abs(ref).max()
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(lin.A)), np.sort_complex(np.linalg.eigvals(cont.A)),
                               atol=1e-6)
    for j in range(2):
        hand = linear.channel_closed_loop(lm, j)
        for i_in, name_in in enumerate(("r", "rdot")):
            col = linear.LOOP_INPUTS.index(f"{name_in}_{linear.CHANNELS[j]}")
            np.testing.assert_allclose(np.squeeze(hand(1j * omega)[0, i_in]), np.squeeze(ref[j, col]), rtol=1e-9)  # interconnect builds its matrices by finite differences
        # loop gain: hand-built channel vs interconnect cut at both wheels, in channel coordinates
        for aux_path in (True, False):
            mimo = linear.channel_transform(linear.mimo_loop_gain(lm, aux_path=aux_path), lm)(1j * omega)
            chan = np.squeeze(linear.channel_loop_gain(lm, j, aux_path=aux_path)(1j * omega))
            np.testing.assert_allclose(np.squeeze(mimo[j, j]), chan, rtol=1e-9)
            assert np.abs(mimo[j, 1 - j]).max() < 1e-9 * np.abs(chan).max()  # the channels decouple


def test_discrete_models_agree_and_match_euler_limit(lm):
    z = np.exp(1j * np.logspace(-1, 3, 9) * lm.h)
    disc = linear.mimo_closed_loop(lm, dt=True)
    for j in range(2):
        hand = linear.channel_closed_loop(lm, j, dt=True)
        np.testing.assert_allclose(np.squeeze(hand(z)[0, 0]), np.squeeze(disc(z)[j, j]), rtol=1e-9)  # interconnect builds its matrices by finite differences
    # nominal frictionless plant: ZOH of 1/s is Euler, so the discrete poles are 1 + h p (and e^{-K_eps h})
    p = np.array([-15 + 1j * math.sqrt(775.0), -15 - 1j * math.sqrt(775.0), -7.0])
    expected = np.sort_complex(np.concatenate([1 + lm.h * p, [math.exp(-5.0 * lm.h)]]))
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(hand.A)), expected, atol=1e-12)
    # |1 + h p| = 1 for the complex pair: h = 2 * 15 / 1000
    assert linear.largest_stable_step(lm) == pytest.approx(0.03, rel=1e-9)


def _discretised(actuator, plant, controller, decays, h):
    """The components at step h for control.interconnect: the plant by control.c2d (ZOH), the controller by its
    update rules (their own checks: the hand-built channel above, the FMUs below)."""
    Ad, Bd = sampled(np.array(controller.A), np.array(controller.B), h, decays)
    ctrl = ct.ss(Ad, Bd, controller.C, controller.D, dt=h, inputs=controller.input_labels,
                 outputs=controller.output_labels, states=controller.state_labels, name="controller")
    return [ct.c2d(actuator, h, name="actuator"), ct.c2d(plant, h, method="zoh", name="plant"), ctrl]


# the damped law places each velocity channel's three poles at one point: a triple eigenvalue moves by about the cube
# root of the matrices' round-off (1e-16 -> 1e-8 relative here), so the two loops' matrices are compared to round-off
# and their spectral radii, computed from those matrices, to the triple root's sensitivity
RADIUS_RTOL = 1e-6


def _same_matrix(fast, ref):
    assert fast.state_labels == ref.state_labels
    np.testing.assert_allclose(fast.A, ref.A, rtol=0, atol=1e-13 * np.abs(ref.A).max())


@pytest.mark.parametrize("law", ["paper", "damped"])
def test_the_loops_sampled_with_numpy_equal_interconnect_of_the_discretised_components(law):
    # the scans over h close the wiring of one continuous interconnect over the components discretised with numpy;
    # the reference rebuilds the loop at each h with control.interconnect over control.c2d, as the analysis did
    m = linear.loop_model("paper-circle", controller={"law": law})
    velocity = [two_wheel.actuator_ss(), two_wheel.plant_ss(m), two_wheel.controller_ss(m)]
    whole = list(whole_loop.full_components(m))
    full_in = ["inj_right", "inj_left", "dist_right", "dist_left"]
    full_out = list(whole_loop.ERROR_STATES) + ["tau_c_right", "tau_c_left", "tau_right", "tau_left"]
    cut = [[f"controller.{y}", f"plant.{y}"] for y in ("v", "w")] + [
        ["plant.tau_right", "actuator.tau_right"], ["plant.tau_left", "actuator.tau_left"],
        ["controller.tau_applied_right", "actuator.tau_applied_right"],
        ["controller.tau_applied_left", "actuator.tau_applied_left"], ["actuator.tau_c_left", "controller.tau_c_left"]]
    fast_velocity, fast_whole = two_wheel.velocity_loop(m), whole_loop.full_loop(m)
    for h in (1e-3, 0.01, 0.0299, 0.05):
        ref = ct.interconnect(_discretised(*velocity, two_wheel.controller_decays(m), h), inplist=list(linear.LOOP_INPUTS),
                              outlist=list(linear.LOOP_OUTPUTS))
        fast = fast_velocity.system(h)
        _same_matrix(fast, ref)
        assert fast_velocity.spectral_radius(h) == pytest.approx(np.abs(np.linalg.eigvals(ref.A)).max(), rel=RADIUS_RTOL)
        z = np.exp(1j * np.logspace(-1, 2.5, 9) * h)
        np.testing.assert_allclose(merit.response(fast, z), ref(z), rtol=1e-9, atol=1e-9 * np.abs(ref(z)).max())
        ref = ct.interconnect(_discretised(*whole, whole_loop.full_controller_decays(m), h), inplist=full_in,
                              outlist=full_out)
        _same_matrix(fast_whole.system(h), ref)
        assert fast_whole.spectral_radius(h) == pytest.approx(np.abs(np.linalg.eigvals(ref.A)).max(), rel=RADIUS_RTOL)
        if h < 0.02:  # the margins of the right wheel's loop gain (the left wheel closed), where the loop is stable
            ref = ct.interconnect(_discretised(*velocity, two_wheel.controller_decays(m), h), connections=cut,
                                  inplist=["actuator.inj_right"], outlist=["-controller.tau_c_right"], check_unused=False)
            fast = linear.mimo_loop_gain(m.replace(h=h), dt=True, broken=("right",))
            want, got = merit.direct_margins(ref), merit.direct_margins(fast)
            for key in ("pm_deg", "w_gc", "gm_upper", "gm_lower"):
                assert got[key] == pytest.approx(want[key], rel=1e-9), (h, key)


def test_the_vectorised_frequency_response_and_disk_margins_equal_python_controls(lm):
    for dt in (0, True):
        L = linear.channel_loop_gain(lm, 0, dt=dt)
        omega = merit.frequency_grid(dt, lm.h)
        x = np.exp(1j * omega * lm.h) if dt else 1j * omega
        np.testing.assert_allclose(merit.freqresp(L, omega), np.squeeze(L(x)), rtol=1e-12)
        want = ct.disk_margins(L, omega)  # python-control evaluates S point by point
        got = linear.siso_merits(L, omega)
        for key, value in zip(("disk_margin", "disk_gm", "disk_pm_deg"), want):
            assert got[key] == pytest.approx(value, rel=1e-12), key
    both = linear.mimo_loop_gain(lm)
    omega = np.logspace(-1, 3, 7)
    np.testing.assert_allclose(merit.response(both, 1j * omega), both(1j * omega), rtol=1e-12)


def _direct_margins(L):
    """Crossovers by root finding on the frequency response, independent of python-control's margins."""
    f = lambda w: np.squeeze(L(1j * w))  # noqa: E731
    wgc = optimize.brentq(lambda lw: abs(f(10 ** lw)) - 1.0, 0.0, 3.0)  # one gain crossover on [1, 1000] rad/s
    pm = 180.0 + math.degrees(np.angle(f(10 ** wgc)))
    ws = np.logspace(-1, 3, 4000)
    im = np.imag(f(ws))
    gms = []
    for i in np.flatnonzero(np.sign(im[:-1]) != np.sign(im[1:])):
        w = optimize.brentq(lambda w: np.imag(f(w)), ws[i], ws[i + 1])
        if np.real(f(w)) < 0:
            gms.append(1.0 / abs(f(w)))
    return 10 ** wgc, pm, gms


@pytest.mark.parametrize("aux_path", [True, False])
def test_margins_within_one_percent_of_direct_computation(lm, aux_path):
    L = linear.channel_loop_gain(lm, 0, aux_path=aux_path)
    m = linear.siso_merits(L)
    wgc, pm, gms = _direct_margins(L)
    assert m["w_gc"] == pytest.approx(wgc, rel=0.01)
    assert m["pm_deg"] == pytest.approx(pm, rel=0.01)
    lower = max(g for g in gms if g < 1)
    assert m["gm_lower"] == pytest.approx(lower, rel=0.01)
    upper = [g for g in gms if g > 1]
    assert m["gm_upper"] == (pytest.approx(min(upper), rel=0.01) if upper else math.inf)
    ms = np.abs(1.0 / (1.0 + np.squeeze(L(1j * np.logspace(0, 3, 20000))))).max()
    assert m["ms"] == pytest.approx(ms, rel=0.01)


def test_small_torque_step_linear_vs_inprocess():
    for ch in linear.CHANNELS:
        r = linear.step_check("paper-circle", channel=ch, amplitude=0.02, stop_time=0.5)
        assert not r["saturated"]
        assert r["max_error_ratio"] < 0.05  # within 5 % of the step size at every sample


def test_frequency_response_inprocess_matches_bode_below_bandwidth():
    rows = linear.frequency_check("paper-circle", channel="v", frequencies=(5.0, 20.0), periods=2)
    for r in rows:
        assert abs(r["gain_error_db"]) < 1.0
        assert abs(r["phase_error_deg"]) < 5.0


def test_predicted_step_limit_confirmed_inprocess(lm):
    rows = linear.stability_check("paper-circle", h_star=0.03, factors=(0.9, 1.1), stop_time=1.5)
    below, above = rows
    assert below["growth"] < 0.2 and not below["saturated"]
    assert above["growth"] > 1.0


# ---------------------------------------------------------------------------------------------
# The whole loop (kinematic law closed) and the checks through the co-simulated FMUs


def test_whole_loop_poles_are_velocity_loop_and_kinematic_poles(lm):
    # The law cancels nu_r', so s, e and the observer keep the velocity-loop poles; the rest are the
    # kinematic loop with nu = nu_r, linearised by hand at x_e = y_e = theta_e = 0, phi = 0:
    #   x_e' = w_d y_e - phi1,  y_e' = -w_d x_e + v_d theta_e,  theta_e' = -(phi2 + sigma3 v_d y_e)
    #   phi1' = -phi1 + sigma1 x_e,  phi2' = -phi2 + sigma2 theta_e / 2
    p = lm.controller_params
    s1, s2, s3 = 1 / (2 * p["paper.k2"]), p["paper.k1"] / (4 * p["paper.k3"]), 4 / p["paper.k1"]
    vd, wd = lm.nu_op
    kin = np.array([[0, wd, 0, -1, 0], [-wd, 0, vd, 0, 0], [0, -s3 * vd, 0, 0, -1], [s1, 0, 0, -1, 0],
                    [0, 0, s2 / 2, 0, -1]])
    velocity = np.concatenate([np.linalg.eigvals(linear.channel_closed_loop(lm, j).A) for j in range(2)])
    expected = np.concatenate([velocity, np.linalg.eigvals(kin)])
    whole = list(np.linalg.eigvals(linear.full_closed_loop(lm).A))
    assert len(whole) == len(expected) == 13
    for p in expected:  # match one by one: repeated poles make sorted orders unstable
        k = int(np.argmin(np.abs(np.array(whole) - p)))
        assert abs(whole.pop(k) - p) < 1e-6, p  # linearize differentiates numerically


def test_an_operating_point_that_saturates_is_refused_with_the_torque_it_needs_and_the_remedy():
    # viscous friction 0.3 N.m.s/rad at wheel speeds (v +- b w) / r: the steady state needs more than 0.7 N.m
    with pytest.raises(ValueError, match=r"saturates the actuator.*against the limit 0\.7 N\.m.*raise limit\.tau_max"):
        linear.loop_model("paper-circle", plant={"robot.wheel_friction": 0.3})


def test_whole_loop_raises_for_a_time_varying_reference():
    with pytest.raises(ValueError, match="constant"):
        linear.full_closed_loop(linear.loop_model("figure-eight"))


def test_fmu_backend_equals_inprocess_backend_with_an_injection(fmu_paths):
    sc = linear.check_scenario("paper-circle")
    injection = lambda t: (0.01 * math.sin(7.0 * t), -0.02 * math.cos(3.0 * t))  # noqa: E731
    fmu = linear.fmu_backend(fmu_paths)(sc, 0.001, 0.5, injection)
    lib = linear.inprocess_backend(sc, 0.001, 0.5, injection)
    for key in ("time", "tau_c", "tau_applied", "nu"):
        np.testing.assert_allclose(fmu[key], lib[key], rtol=0, atol=1e-12)


def test_small_torque_step_linear_vs_fmus(fmu_paths):
    backend = linear.fmu_backend(fmu_paths)
    for ch in linear.CHANNELS:
        r = linear.step_check("paper-circle", channel=ch, amplitude=0.02, stop_time=0.5, backend=backend)
        assert not r["saturated"] and r["whole_loop"]
        assert r["max_error_ratio"] < 0.05  # within 5 % of the step size at every sample
        assert r["nu_error_ratio"] < 0.05


def test_frequency_response_fmus_matches_whole_loop_bode_below_bandwidth(fmu_paths, lm):
    backend = linear.fmu_backend(fmu_paths)
    bandwidth = min(linear.siso_merits(linear.full_loop_gain(lm, j, dt=True))["bandwidth"] for j in range(2))
    frequencies = (2.0, 5.0, 10.0, 20.0, 40.0)
    assert max(frequencies) < bandwidth  # about 51 rad/s
    for ch in linear.CHANNELS:
        rows = linear.frequency_check("paper-circle", channel=ch, frequencies=frequencies, periods=2, backend=backend)
        for r in rows:  # the tolerances of the damped law's analysis, met through the same window (measured: 1.3e-4 dB, 1.1e-3 deg)
            assert abs(r["gain_error_db"]) < 0.011, (ch, r)
            assert abs(r["phase_error_deg"]) < 0.28, (ch, r)
    # two periods at 2 rad/s hold the transient of the lightly damped kinematic mode (1.32 rad/s, 58 s): that
    # window is 0.49 dB below the steady-state L, in the linear model as through the FMUs
    assert rows[0]["window_bias_db"] < -0.3
    # the velocity loop alone misses w at 2 rad/s by about 4.8 dB: the kinematic path matters there
    assert rows[0]["gain_db_measured"] - rows[0]["gain_db_velocity_loop"] < -4.0


def test_predicted_step_limit_confirmed_by_fmus(fmu_paths, lm, caplog):
    h_star = linear.full_largest_stable_step(lm)
    assert h_star == pytest.approx(0.03, rel=0.01)  # the velocity loop's K/L, nudged by the kinematic loop
    with caplog.at_level(logging.DEBUG, logger="wmr_ismc"):
        rows = linear.stability_check("paper-circle", h_star=h_star, factors=(0.9, 1.1), stop_time=1.5,
                                      backend=linear.fmu_backend(fmu_paths))
    # both steps are past the bound under the torque limit (0.0197 s): the controller says so,
    # and the check, which chose them, keeps that at debug level
    probed = [r for r in caplog.records if "the largest sample period these gains tolerate" in r.getMessage()]
    assert len(probed) >= 2 and {r.levelno for r in probed} == {logging.DEBUG}, probed
    below, above = rows
    assert below["spectral_radius_whole_loop"] < 1.0 < above["spectral_radius_whole_loop"]
    assert below["growth"] < 0.2 and not below["saturated"]
    assert above["growth"] > 1.0


NUMBER = re.compile(r"(?<![\w.])-?\d+(?:\.\d+)?(?:e[+-]?\d+)?(?![\w.])")


def _leaves(x):
    if isinstance(x, dict):
        for v in x.values():
            yield from _leaves(v)
    elif isinstance(x, list):
        for v in x:
            yield from _leaves(v)
    elif isinstance(x, (int, float)) and not isinstance(x, bool):
        yield x


def test_analyze_writes_a_folder_per_scenario_with_each_laws_verdict_first_and_numbers_of_its_json(tmp_path,
                                                                                                  fmu_root, request):
    # the paper's experiment (its law and the damped law it sets gains for, side by side), and the paper's
    # law at a 40 ms step: past the largest stable step of about 30 ms
    (tmp_path / "coarse.toml").write_text('stop_time = 40.0\nstep = 0.04\nrecord_interval = 0.04\n[controller]\n'
                                          'law = "paper"\n[controller.paper]\nk1 = 0.9\nk2 = 1.6666666666666667\n'
                                          'k3 = 1.4\n')
    # the native FMUs where a C compiler is found (the command's default; tests/native/test_native.py: bit-identical to
    # the pythonfmu ones, which step slower), built by the session's fixture before the command looks for them
    runtime = "native" if native_build.available() else "python"
    request.getfixturevalue("native_fmu_paths" if runtime == "native" else "fmu_paths")
    done = run_cli("analyze", "--scenario", "paper-circle", "coarse.toml", "--quick", "--out", "out", "--fmu-dir",
                   str(fmu_root), "--runtime", runtime, cwd=tmp_path, timeout=900)
    assert done.returncode == 0, done.stderr
    verdicts = {}
    for name, laws in (("paper-circle", ["paper", "damped"]), ("coarse", ["paper"])):
        out = tmp_path / "out" / name
        data = json.loads((out / "linear.json").read_text())
        assert data["scenario"] == name and list(data["laws"]) == laws  # its own law, then those it sets gains for
        report = (out / "report.md").read_text()
        markdown_tables(report)  # every table parses: no cell count broken by a stray pipe
        allowed = {fmt(v) for v in _leaves(data)}
        numbers = NUMBER.findall(report)
        assert len(numbers) > 100 * len(laws)
        missing = sorted(set(n for n in numbers if n not in allowed))
        assert not missing, f"numbers in {name}/report.md not in linear.json: {missing[:20]}"
        lines = report.splitlines()
        assert lines[0] == f"# Linear analysis: {name}" and lines[1] == ""
        for law in laws:
            for figure in ("bode.png", "sensitivity.png", "nyquist.png", "pzmap.png", "steps.png", "step_size.png",
                           "gain_sweeps.png"):
                assert (out / law / figure).stat().st_size > 0, (name, law, figure)
            d = data["laws"][law]
            assert d["backend"] == "fmu_backend" and d["law"] == law
            at = lines.index(f"## The {law} law")
            assert lines[at + 1] == ""
            verdicts[name, law] = (lines[at + 2], d["verdict"])
    assert "| | paper law | damped law |" in (tmp_path / "out" / "paper-circle" / "report.md").read_text()
    for law in ("paper", "damped"):
        text, v = verdicts["paper-circle", law]
        assert text.startswith("**Verdict: stable** at the scenario's step h = 0.001 s") and v["stable"], law
        assert v["model"] == "whole loop" and v["spectral_radius"] < 1.0  # what the FMUs run: the kinematic law closed
    text, v = verdicts["coarse", "paper"]
    assert text.startswith("**Verdict: UNSTABLE** at the scenario's step h = 0.04 s") and not v["stable"]
    assert v["h_stable"] < 0.04 and v["spectral_radius"] > 1.0
    report = (tmp_path / "out" / "coarse" / "report.md").read_text()
    assert f"set a step below {fmt(v['h_stable'])} s" in report and "--scenario coarse.toml" in report
    assert "coarse, paper law: UNSTABLE at h = 0.04 s" in done.stdout
    assert "paper-circle, paper law: stable at h = 0.001 s" in done.stdout
    assert "paper-circle, damped law: stable at h = 0.001 s" in done.stdout


# ---------------------------------------------------------------------------------------------
# The damped law (the default): its filter rates in the whole loop, a reference whose (v_d, w_d) vary


def test_the_damped_laws_whole_loop_poles_are_the_velocity_loop_and_its_kinematic_modes():
    # the velocity loop of gain.*, whose poles are apart: the placed one's triple pole (below) moves by the cube root
    # of linearize's finite differences
    lm = linear.loop_model("paper-circle", controller={"law": "damped", "damped.velocity_rate": 0.0})
    k1, k2, k3, b1, b2 = kinematic_gains(lm.controller_params)
    s1, s2, s3 = filter_sigmas(k1, k2, k3, b1, b2)
    vd, wd = lm.nu_op
    # (14) with rates: phi1' = beta1 (sigma1 x_e - phi1), phi2' = beta2 (sigma2 theta_e / 2 - phi2), by hand
    kin = np.array([[0, wd, 0, -1, 0], [-wd, 0, vd, 0, 0], [0, -s3 * vd, 0, 0, -1], [b1 * s1, 0, 0, -b1, 0],
                    [0, 0, b2 * s2 / 2, 0, -b2]])
    velocity = np.concatenate([np.linalg.eigvals(linear.channel_closed_loop(lm, j).A) for j in range(2)])
    whole = list(np.linalg.eigvals(linear.full_closed_loop(lm).A))
    for p in np.concatenate([velocity, np.linalg.eigvals(kin)]):
        k = int(np.argmin(np.abs(np.array(whole) - p)))
        # linearize differentiates numerically (step 1e-6): a few 1e-6 on these poles (measured 1.007e-6 on the
        # slowest kinematic pair), where a pole of the wrong model would be off by its own size
        assert abs(whole.pop(k) - p) < 3e-6, p
    assert not whole
    # the discrete whole loop at the sample time: the exact exponential of the filters at their rates
    assert linear.full_largest_stable_step(lm) == pytest.approx(0.03, rel=0.01)
    # placed at damped.velocity_rate p = 8: each channel's characteristic polynomial is (s + p)^3 (s + K_eps), and on
    # the nominal frictionless plant (ZOH of 1/s is Euler) the discrete triple pole 1 - p h reaches -1 at h = 2 / p
    placed = linear.loop_model("paper-circle", controller={"law": "damped"})
    for j in range(2):
        np.testing.assert_allclose(np.poly(linear.channel_closed_loop(placed, j).A),
                                   np.polymul([1.0, 24.0, 192.0, 512.0], [1.0, 5.0]), rtol=1e-9)
    assert linear.largest_stable_step(placed) == pytest.approx(2.0 / 8.0, rel=1e-4)
    assert linear.full_largest_stable_step(placed) < linear.largest_stable_step(placed)


def test_a_varying_reference_is_analysed_at_its_frozen_point_on_the_equivalent_circle():
    sc, frozen = linear_loop.frozen_reference(scenario.load("figure-eight"))
    modes = kinematic_modes.modes_of(scenario.load("figure-eight").controller, 60.0)
    assert frozen["kind"] == "circle" and (frozen["v_d"], frozen["w_d"]) == (modes["v_d"], modes["w_d"])
    ref = sc.controller
    assert ref["trajectory.radius"] * abs(ref["trajectory.rate"]) == pytest.approx(frozen["v_d"])
    assert ref["damped.k1"] == scenario.load("figure-eight").controller["damped.k1"]  # the gains it runs, kept
    lm = linear.loop_model(sc)
    assert linear.has_whole_loop(lm) and lm.nu_op == pytest.approx((frozen["v_d"], frozen["w_d"]))


def test_the_damped_laws_frequency_response_through_the_fmus_matches_the_whole_loop(fmu_paths):
    backend = linear.fmu_backend(fmu_paths)
    # the whole loop measures the speeds exactly: the damped law's speed estimate off (its loop: test_real_loop.py)
    sc = scenario.load("paper-circle").replace(controller={"law": "damped", "speed_estimate.bandwidth": 0.0})
    for ch in linear.CHANNELS:
        for r in linear.frequency_check(sc, channel=ch, frequencies=(2.0, 5.0, 20.0), periods=2, backend=backend):
            assert abs(r["gain_error_db"]) < 0.011 and abs(r["phase_error_deg"]) < 0.28, (ch, r)

def test_the_phase_is_shown_on_the_branch_of_its_crossover():
    # L(s) = 1000 / (s^2 (s + 1)): phase -180 - atan(w), crossover where w^2 sqrt(1 + w^2) = 1000
    omega = np.logspace(-2, 3, 4000)
    s = 1j * omega
    gain, phase = crossover_branch(omega, 1000.0 / (s ** 2 * (s + 1)))
    w_c = optimize.brentq(lambda w: w ** 2 * math.sqrt(1 + w ** 2) - 1000.0, 1.0, 100.0)
    at = np.interp(w_c, omega, phase)
    assert at == pytest.approx(-180.0 - math.degrees(math.atan(w_c)), abs=0.05)  # -264.3 deg, not +95.7
    np.testing.assert_allclose(phase, -180.0 - np.degrees(np.arctan(omega)), atol=1e-9)
