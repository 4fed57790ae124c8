"""The largest sample period under the torque limit (controller/step_bound.py and its C twin):
the criterion against independent computations, the bound safe on every built-in, and what the
host sees through fmpy in both runtimes (fmi2Warning once, fmi2Discard on divergence)."""

import csv
import math

import numpy as np
import pytest
from fmpy import extract

from cli_runner import run_cli
from raw_fmi import DISCARD, ERROR, OK, WARNING, RawFmu
from wmr_ismc.controller import make_controller
from wmr_ismc.controller.step_bound import (Diverged, auxiliary_bound, circle_criterion, largest_sample_period,
                                            rounded_down)
from wmr_ismc.cosim.commands.run import run
from wmr_ismc.cosim.config import scenario as scenarios
from wmr_ismc.cosim.engine import inprocess
from wmr_ismc.cosim.engine.errors import FmuError, RunError
from wmr_ismc.cosim.linear import loop_model
from wmr_ismc.cosim.linear.merit import torque_limit_step
from wmr_ismc.cosim.tune.step import SAFETY, for_step, slowed

RUNTIMES = ("native", "python")


# -- the criterion ------------------------------------------------------------------------------

def _circle_by_frequency_sweep(h, lambda2, kappa, gain):
    """The circle criterion evaluated on G(e^{jw}) directly: poles by numpy, Re G on a dense grid."""
    den = [1.0, -(2.0 - h * lambda2), 1.0 - h * lambda2 + h * h * gain]
    if np.abs(np.roots(den)).max() >= 1.0:
        return False
    z = np.exp(1j * np.linspace(1e-7, math.pi, 100001))
    g = h * (z - 1.0) / np.polyval(den, z)
    return bool((1.0 + kappa * g.real).min() > 0.0)


def test_circle_criterion_equals_a_frequency_sweep_of_the_loop():
    rng = np.random.default_rng(17)
    for _ in range(400):
        lambda2, kappa, gain = 10 ** rng.uniform(0, 2), 10 ** rng.uniform(-1, 2), 10 ** rng.uniform(1, 4)
        h = 10 ** rng.uniform(-3.5, -0.5)
        assert circle_criterion(h, lambda2, kappa, gain) == _circle_by_frequency_sweep(h, lambda2, kappa, gain)


def test_bound_of_the_paper_gains_is_below_the_reaching_terms_own_euler_limit():
    """Where tanh is flat the reaching gain is lambda2 alone, and p^2 + lambda2 p + L sampled by forward
    Euler is stable only for h < lambda2/L = 20 ms: no bound that holds under the nonlinearity can be larger.
    The small-signal limit (lambda1 k + lambda2)/L = 30 ms of docs/linear-analysis.md is larger."""
    p = scenarios.load("paper-circle").controller
    bound, label = largest_sample_period(p)
    euler_flat = p["gain.lambda2"] / p["observer.gain_v"]
    assert 0.95 * euler_flat < bound < euler_flat
    assert "circle criterion" in label
    assert bound < (p["gain.lambda1"] * p["gain.k_tanh"] + p["gain.lambda2"]) / p["observer.gain_v"]


def test_auxiliary_bound_is_where_the_back_calculation_pole_reaches_minus_one():
    k_eps, k_s = 5.0, 45.0
    h = auxiliary_bound(k_eps, k_s)
    alpha = math.exp(-k_eps * h)
    assert alpha - (1.0 - alpha) / k_eps * k_s == pytest.approx(-1.0, abs=1e-12)
    assert auxiliary_bound(5.0, 4.0) == math.inf


def test_hold_mode_is_stable_at_the_bound_for_every_saturation_and_tanh_slope():
    """The coupled command loop while the integrators hold, (e, eps) with the saturation's slope theta
    and the tanh's slope fraction: its eigenvalues (numpy) inside the unit circle at the bound, on a fine
    grid (the bound checks only its corners); for the paper's gains and for the gains tune --step 0.05 makes."""
    paper = scenarios.load("paper-circle").controller
    for p in (paper, {**paper, **slowed(paper, 2.8)}):
        h, _ = largest_sample_period(p)
        alpha = math.exp(-p["aux.k_eps"] * h)
        beta = (1.0 - alpha) / p["aux.k_eps"]
        for tanh_slope in np.linspace(0.0, 1.0, 11):
            k_e = p["gain.c_v"] + p["gain.lambda2"] + tanh_slope * p["gain.lambda1"] * p["gain.k_tanh"]
            for theta in np.linspace(0.01, 1.0, 100):
                m = [[1 - h * theta * k_e, h * theta * p["aux.k_s"]],
                     [beta * (1 - theta) * k_e, alpha - beta * (1 - theta) * p["aux.k_s"]]]
                assert np.abs(np.linalg.eigvals(m)).max() < 1.0, (theta, tanh_slope)


def test_slowing_the_velocity_loop_scales_the_bound_exactly():
    p = scenarios.load("paper-circle").controller
    bound, _ = largest_sample_period(p)
    for rho in (1.5, 2.8, 10.0):
        assert largest_sample_period({**p, **slowed(p, rho)})[0] == pytest.approx(rho * bound, rel=1e-12)
    sc, rho = for_step(scenarios.load("paper-circle"), 0.05)
    assert rho > 1.0 and sc.step == 0.05 and sc.record_interval == 0.05 and sc.steps * 0.05 == sc.stop_time
    assert 0.05 <= SAFETY * largest_sample_period(sc.controller)[0] < 0.0501


def test_analyze_reports_the_controllers_own_bound():
    for name in ("paper-circle", "unit-circle", "model-mismatch"):
        sc = scenarios.load(name)
        assert torque_limit_step(loop_model(sc)) == largest_sample_period(sc.controller)


# -- safe on every built-in, in process (bit-identical to the FMUs: tests/native/test_native.py) ---------

def _at(sc, h, stop=None):
    stop = sc.stop_time if stop is None else stop
    return sc.replace(step=h, stop_time=math.floor(stop / h + 1e-9) * h, record_interval=h)


# the bound is the controller's for the plant it models: on real-robot's plant (encoder speeds, a wrong geometry,
# noise, delay, lag, friction: docs/derivation.md section 1) the default law is lost at any step
IDEAL_PLANT = [name for name in scenarios.builtin_names() if name != "real-robot"]


@pytest.mark.parametrize("name", IDEAL_PLANT)
def test_runs_at_nine_tenths_of_the_bound_settle_without_a_warning(name):
    sc = scenarios.load(name)
    bound, _ = largest_sample_period(sc.controller)
    short = _at(sc, 0.9 * bound)
    rows = []
    inprocess.run(short, on_row=lambda t, v: rows.append((t, *v)))
    names = ("time", *inprocess.RECORDED)
    data = np.array(rows)
    error = np.hypot(data[:, names.index("error.x")], data[:, names.index("error.y")])
    assert error[data[:, 0] >= 0.75 * short.stop_time].max() < 0.01
    assert np.all(data[:, names.index("step.max")] == bound)
    ctrl = make_controller(short.controller)  # the same samples: no warning below the bound
    ctrl.sample(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    ctrl.sample(0.9 * bound, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert ctrl.warnings == []


def test_a_step_beyond_the_bound_is_reported_once_and_divergence_is_refused_in_process():
    ctrl = make_controller(scenarios.load("paper-circle").controller)
    bound = ctrl.step_max
    ctrl.sample(0.0, 1.5, -0.5, 0.0, 0.0, 0.0)
    ctrl.sample(1.3 * bound, 1.5, -0.5, 0.0, 0.0, 0.0)
    ctrl.sample(2.6 * bound, 1.5, -0.5, 0.0, 0.0, 0.0)
    assert len(ctrl.warnings) == 1 and f"h = {1.3 * bound:.4g} s exceeds {rounded_down(bound)} s" in ctrl.warnings[0]
    with pytest.raises(Diverged, match="velocity.v"):
        ctrl.sample(2.7 * bound, 1.5, -0.5, 0.0, 2.5 * ctrl.v_div, 0.0)
    with pytest.raises(RunError, match=r"diverged at t = 0\.56 s: commanded \|tau\|.*exceeds the largest sample"):
        inprocess.run(_at(scenarios.load("paper-circle"), 0.08, 2.0))


# -- through fmpy, both runtimes ------------------------------------------------------------------

@pytest.fixture(scope="module")
def fmus(native_fmu_paths, fmu_paths, tmp_path_factory):
    paths = {"native": native_fmu_paths, "python": fmu_paths}
    return {rt: (paths[rt], extract(str(paths[rt]["controller"]), unzipdir=str(tmp_path_factory.mktemp(rt))))
            for rt in RUNTIMES}


def Controller(fmus, runtime, params):
    """One controller instance through the raw FMI functions, initialised at a pose off the reference."""
    paths, unzipped = fmus[runtime]
    ctrl = RawFmu(paths["controller"], unzipped, name=f"ctrl-{runtime}")
    ctrl.setup()
    assert ctrl.set(params) == OK and ctrl("fmi2EnterInitializationMode") == OK
    assert ctrl.set({"pose.x": 1.5, "pose.y": -0.5}) == OK and ctrl("fmi2ExitInitializationMode") == OK
    return ctrl


@pytest.mark.fmu
@pytest.mark.parametrize("runtime", RUNTIMES)
def test_the_fmus_bound_is_the_librarys_for_every_builtin(fmus, runtime):
    for name in scenarios.builtin_names():
        p = scenarios.load(name).controller
        ctrl = Controller(fmus, runtime, p)
        assert ctrl.get(["step.max"])[0] == largest_sample_period(p)[0], name
        ctrl.free()


@pytest.mark.fmu
@pytest.mark.parametrize("runtime", RUNTIMES)
def test_the_fmu_warns_once_beyond_the_bound_and_never_below_it(fmus, runtime):
    p = scenarios.load("paper-circle").controller
    bound = largest_sample_period(p)[0]
    below = Controller(fmus, runtime, p)
    assert [below.step(k * 0.9 * bound, 0.9 * bound) for k in range(20)] == [OK] * 20 and below.logged(WARNING) == []
    below.free()
    beyond = Controller(fmus, runtime, {**p, "fmi.warning_status": "warning"})  # the default 'ok' returns fmi2OK
    h = 1.3 * bound
    statuses = [beyond.step(k * h, h) for k in range(20)]
    # pythonfmu 0.7 cannot return fmi2Warning: its strongest is the logged warning with fmi2OK
    assert statuses == [WARNING if runtime == "native" else OK] + [OK] * 19
    (message,) = beyond.logged(WARNING)
    assert f"h = {h:.4g} s exceeds {rounded_down(bound)} s" in message and "wmr-cosim tune --step" in message
    beyond.free()


@pytest.mark.fmu
@pytest.mark.parametrize("runtime", RUNTIMES)
def test_bad_steps_are_refused_and_a_huge_one_is_a_warning(fmus, runtime):
    p = scenarios.load("paper-circle").controller
    for h in (0.0, -1e-3, math.nan):
        ctrl = Controller(fmus, runtime, p)
        # native: fmi2Error; pythonfmu can only refuse a step with fmi2Discard
        assert ctrl.step(0.0, h) == (ERROR if runtime == "native" else DISCARD)
        assert any("communicationStepSize" in m and "positive and finite" in m for _, _, m in ctrl.messages)
        ctrl.free()
    ctrl = Controller(fmus, runtime, {**p, "fmi.warning_status": "warning"})  # 1e9 s: the integrators hold
    assert ctrl.step(0.0, 1e9) == (WARNING if runtime == "native" else OK)
    # the step warning once, and the tracking monitor's (the robot has not converged 1e9 s on), blaming the step
    said = " ".join(ctrl.logged(WARNING))
    assert said.count("the largest sample period these gains tolerate") == 1
    assert said.count("has not come within") == 1 and "take smaller steps" in said
    ctrl.free()


@pytest.mark.fmu
@pytest.mark.parametrize("runtime", RUNTIMES)
def test_a_diverging_run_is_discarded_with_its_reason_and_keeps_its_rows(runtime, fmu_root, tmp_path, fmus):
    out = tmp_path / "r80"
    with pytest.raises(FmuError) as failure:
        run("paper-circle", step=0.08, stop=2.0, out=out, plot=False, fmu_dir=fmu_root, runtime=runtime)
    text = str(failure.value)
    assert "returned discard at t = 0.48 s" in text
    assert "the loop has diverged at t = 0.56 s: commanded |tau|" in text and "exceeds the largest sample" in text
    with open(out / "results.csv") as f:
        times = [float(row[0]) for row in list(csv.reader(f))[1:]]
    assert times == pytest.approx([0.08 * k for k in range(7)])


def test_run_with_a_step_alone_records_every_step_and_warns_beyond_the_bound(tmp_path):
    done = run_cli("run", "--step", "0.02", "--stop", "1", "--engine", "inprocess", "--no-plot", "--out", "a",
                   cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "recording every step (0.02 s)" in done.stderr
    with open(tmp_path / "a" / "results.csv") as f:
        assert len(list(csv.reader(f))) == 1 + 51
    done = run_cli("run", "--step", "0.03", "--stop", "1", "--engine", "inprocess", "--no-plot", "--out", "b",
                   cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stderr.count("communication step h = 0.03 s exceeds") == 1  # the controller's own warning, once
    assert "stopping at 0.99 s" in done.stderr
