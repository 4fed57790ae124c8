"""What the tool does with a real robot's plant: scenarios and sweeps set every effect, and every error,
settle time and speed of a summary is the robot's true one, not the controller's measured view."""

import json
import math

import numpy as np
import pytest

from cli_runner import run_cli
from wmr_ismc.cosim import sweep
from wmr_ismc.cosim.config import scenario as scenarios
from wmr_ismc.cosim.engine import inprocess
from wmr_ismc.cosim.records import csv_file, metrics
from wmr_ismc.plant.parameters import DEFAULTS, PARAMETERS, MAX_DELAY_STEPS

EFFECT_PARAMETERS = ("robot.coulomb_friction", "actuator.time_constant", "sensor.counts_per_rev", "sensor.wheel_radius",
                     "sensor.half_track", "noise.x", "noise.y", "noise.theta", "noise.v", "noise.w", "noise.seed",
                     "delay.steps")
NOISY = {"noise.x": 0.002, "noise.y": 0.002, "noise.theta": 0.01, "noise.v": 0.01, "noise.w": 0.05, "delay.steps": 2}


def _rows(sc):
    rows = []
    inprocess.run(sc, on_row=lambda t, values: rows.append((t, *values)))
    return np.rec.fromarrays(np.array(rows, dtype=float).T, names=("time",) + inprocess.RECORDED)


def _without_truth(data):
    names = [n for n in data.dtype.names if not n.startswith(("true_pose.", "true_velocity."))]
    return np.rec.fromarrays([data[n] for n in names], names=names)


# -- scenarios --------------------------------------------------------------------------------------

def test_the_real_robot_scenario_is_paper_circle_with_the_moderate_effects():
    sc = scenarios.load("real-robot")
    paper = scenarios.load("paper-circle")
    # the brief's robot: 20 ms of lag, one step of delay, 1 mm / 0.005 rad of pose noise, 0.1 N.m Coulomb and
    # 0.01 viscous, mass and inertia +50 %, wheels +5 % and track -5 % against what the encoders assume, 1024 cpr
    assert {k: v for k, v in sc.plant.items() if v != DEFAULTS[k]} == {
        "actuator.time_constant": 0.02, "delay.steps": 1, "noise.x": 0.001, "noise.y": 0.001, "noise.theta": 0.005,
        "robot.coulomb_friction": 0.1, "robot.wheel_friction": 0.01, "robot.mass": 1.5 * 10.0,
        "robot.inertia": pytest.approx(1.5 * 7.884, rel=1e-15), "robot.wheel_radius": pytest.approx(1.05 * 0.05),
        "robot.half_track": pytest.approx(0.95 * 0.15), "sensor.counts_per_rev": 1024}
    assert isinstance(sc.plant["sensor.counts_per_rev"], int) and isinstance(sc.plant["delay.steps"], int)
    assert (sc.stop_time, sc.step) == (40.0, 0.001) and sc.controller["law"] == "damped"
    assert sc.controller["trajectory.radius"] == paper.controller["trajectory.radius"] == 2.0
    assert [sc.plant[f"initial.{n}"] for n in ("x", "y", "theta")] == [1.5, -0.5, 0.0]  # the paper's start
    again = scenarios.parse(scenarios.dumps(sc), name="again")  # written and read back the same
    assert (again.plant, again.controller) == (sc.plant, sc.controller)


@pytest.mark.parametrize("name, value, said", [("sensor.counts_per_rev", 1024.5, "whole number"),
                                               ("delay.steps", MAX_DELAY_STEPS + 1, "from 0 to 50"),
                                               ("noise.seed", True, "whole number"), ("noise.x", -0.1, r">= 0 \(m\)")])
def test_a_scenario_with_a_bad_effect_is_an_error_naming_it(name, value, said):
    table, _, key = name.rpartition(".")
    text = f"[plant.{table}]\n{key} = {str(value).lower() if isinstance(value, bool) else value}\n"
    with pytest.raises(scenarios.ScenarioError, match=rf"{name}.*{said}"):
        scenarios.parse(text)


# -- sweeps ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", EFFECT_PARAMETERS)
def test_a_sweep_varies_every_effect(name):
    whole = isinstance(DEFAULTS[name], int)
    values = [1, 2] if whole else [0.0, 0.06] if name.startswith(("noise", "actuator", "robot")) else [0.05, 0.06]
    spec = sweep.parse_spec(f'[parameters."plant.{name}"]\nvalues = {values}\n')
    cases = sweep.cases(spec, scenarios.load("paper-circle"))
    assert [case.scenario.plant[name] for case in cases] == values
    assert all(isinstance(case.scenario.plant[name], int) == whole for case in cases)


@pytest.mark.parametrize("entry, said", [
    ('values = [1, 2.5]', "takes whole numbers"),
    ('scale = true\nvalues = [1, 2]', "real-valued targets"),
    ('distribution = "uniform"\nlow = 0\nhigh = 4', "real-valued targets"),
])
def test_a_whole_number_parameter_takes_whole_values_only(entry, said):
    with pytest.raises(sweep.SweepError, match=said):
        sweep.parse_spec(f'seed = 1\nsamples = 2\n[parameters."plant.delay.steps"]\n{entry}\n'
                         if "distribution" in entry else f'[parameters."plant.delay.steps"]\n{entry}\n')


def test_every_plant_parameter_is_a_sweep_target():
    for p in PARAMETERS:
        value = p.default if isinstance(p.default, int) else p.default or 0.01
        spec = sweep.parse_spec(f'[parameters."plant.{p.name}"]\nvalues = [{value!r}]\n')
        assert sweep.cases(spec, scenarios.load("paper-circle"))[0].scenario.plant[p.name] == value


# -- the truth in the summaries ---------------------------------------------------------------------

def test_with_an_exact_measurement_the_truth_gives_the_controllers_errors_bit_for_bit():
    data = _rows(scenarios.load("paper-circle").replace(stop_time=6.0))
    assert metrics.has_truth(data) and not metrics.has_truth(_without_truth(data))
    for column in ("path.error", "error.x", "error.y", "error.theta", "velocity.v", "pose.x"):
        truth = metrics.truth(data, column)
        if column in ("error.x", "error.y"):  # numpy's cos and sin may round otherwise than libm's
            assert np.abs(truth - data[column]).max() <= 1e-15, column
        else:
            assert np.array_equal(truth, data[column]), column
    # every value bit for bit (as text: a settle time that is NaN is equal there)
    assert json.dumps(metrics.summarize(data, 0.7)) == json.dumps(metrics.summarize(_without_truth(data), 0.7))


def test_with_noise_and_delay_the_summary_is_the_robots_not_the_controllers():
    data = _rows(scenarios.load("paper-circle").replace(stop_time=6.0, plant=NOISY))
    # the robot's distance to the path point, by hand from the true position
    by_hand = np.hypot(data["true_pose.x"] - data["path.x"], data["true_pose.y"] - data["path.y"])
    assert np.allclose(metrics.path_error(data), by_hand, rtol=0.0, atol=1e-15)
    assert not np.allclose(data["path.error"], by_hand, rtol=0.0, atol=1e-4)  # the controller's view: noisy, late
    heading = np.abs(np.remainder(data["reference.theta"] - data["true_pose.theta"] + math.pi, 2 * math.pi) - math.pi)
    summary, measured = metrics.summarize(data, 0.7), metrics.summarize(_without_truth(data), 0.7)
    t = data["time"]
    late = t >= t[0] + 0.75 * (t[-1] - t[0])  # the last quarter
    assert summary["pos_err_late_max_m"] == pytest.approx(by_hand[late].max(), rel=1e-15)
    assert summary["pos_err_final_m"] == pytest.approx(by_hand[-1], rel=1e-15)
    assert summary["heading_err_late_max_rad"] == pytest.approx(heading[late].max(), abs=1e-15)
    assert summary["v_abs_max_mps"] == np.abs(data["true_velocity.v"]).max()
    assert summary["pos_err_late_max_m"] != measured["pos_err_late_max_m"]
    assert summary["v_abs_max_mps"] != measured["v_abs_max_mps"]


def test_the_divergence_checks_measure_the_robot():
    data = _rows(scenarios.load("paper-circle").replace(stop_time=2.0, plant=NOISY))
    block = np.column_stack([data[n] for n in data.dtype.names])
    by_hand = np.hypot(data["reference.x"] - data["true_pose.x"], data["reference.y"] - data["true_pose.y"])
    assert np.array_equal(metrics.reference_distance(data.dtype.names)(block), by_hand)
    without = _without_truth(data)
    assert np.array_equal(metrics.reference_distance(without.dtype.names)(
        np.column_stack([without[n] for n in without.dtype.names])), np.hypot(data["error.x"], data["error.y"]))


def test_run_records_the_truth_and_summarises_from_it(tmp_path):
    out = tmp_path / "rr"
    result = run_cli("run", "--scenario", "real-robot", "--engine", "inprocess", "--stop", "3", "--no-plot",
                     "--out", str(out), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    data = csv_file.read(out / "results.csv")
    for name in ("true_pose.x", "true_pose.y", "true_pose.theta", "true_velocity.v", "true_velocity.w",
                 "encoder.right", "encoder.left"):
        assert name in data.dtype.names
    summary = json.loads((out / "summary.json").read_text())
    by_hand = np.hypot(data["true_pose.x"] - data["path.x"], data["true_pose.y"] - data["path.y"])
    assert summary["pos_err_final_m"] == pytest.approx(by_hand[-1], rel=1e-15)
    # the encoders report whole counts of 2 pi / 1024
    counts = data["encoder.right"] / (2 * math.pi / 1024)
    assert np.allclose(counts, np.round(counts), rtol=0.0, atol=1e-6) and np.abs(counts).max() > 100


def test_the_figures_draw_the_robots_true_path_and_speed_beside_the_measured_one(monkeypatch, tmp_path):
    from wmr_ismc.cosim.records import drawing, run_figures

    saved = {}
    monkeypatch.setattr(drawing, "save", lambda fig, path: saved.setdefault(path.name, fig) and path)
    data = _rows(scenarios.load("paper-circle").replace(stop_time=2.0, plant=NOISY))
    run_figures.plot_run(data, tmp_path, tau_max=0.7)
    robot = next(line for line in saved["fig05_trajectory.png"].axes[0].lines if line.get_label() == "robot")
    assert np.array_equal(robot.get_xdata(), data["true_pose.x"]) and np.array_equal(robot.get_ydata(),
                                                                                      data["true_pose.y"])
    lines = {line.get_label(): line.get_ydata() for line in saved["fig07_linear_velocity.png"].axes[0].lines}
    assert np.array_equal(lines["v (actual)"], data["true_velocity.v"])
    assert np.array_equal(lines["v (measured: what the controller saw)"], data["velocity.v"])
