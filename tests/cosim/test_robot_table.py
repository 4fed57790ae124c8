"""A scenario's [robot] table: one robot in the plant and in the controller's model, [plant.*] and [controller.*]
overriding it for a deliberate mismatch, which a run reports; through the FMUs as a user runs it."""

import json
import re
from pathlib import Path

import pytest

import cli_runner
from locations import ROOT
from wmr_ismc.controller import gains
from wmr_ismc.controller import parameters as controller_parameters
from wmr_ismc.cosim.config import reference, robot, scenario
from wmr_ismc.plant import parameters as plant_parameters

PAPER_CIRCLE = (Path(scenario.__file__).parent.parent / "scenarios" / "paper-circle.toml").read_text()
YOUR_ROBOT = {"mass": 20.0, "wheel_radius": 0.08, "tau_max": 1.5}


def with_robot(text, table):
    """paper-circle's text with its [robot] table's values replaced by those of ``table``."""
    for key, value in table.items():
        text, found = re.subn(rf"(?m)^({key} = ).*$", rf"\g<1>{value!r}", text, count=1)
        assert found, key
    return text


def load(tmp_path, text, name="mine.toml"):
    path = tmp_path / name
    path.write_text(text)
    return scenario.load(path)


# the same robot set table by table: the plant, the geometry its encoders assume, the controller's model
EVERY_TABLE = ("[plant.robot]\nmass = 20.0\nwheel_radius = 0.08\n\n[plant.sensor]\nwheel_radius = 0.08\n\n"
               "[plant.limit]\ntau_max = 1.5\n\n[controller.model]\nmass = 20.0\nwheel_radius = 0.08\n\n"
               "[controller.limit]\ntau_max = 1.5\n\n")


def test_the_robot_table_sets_the_plant_and_the_controllers_model_as_every_table_would(tmp_path):
    mine = load(tmp_path, with_robot(PAPER_CIRCLE, YOUR_ROBOT))
    every = load(tmp_path, PAPER_CIRCLE + "\n" + EVERY_TABLE, "every.toml")
    assert (mine.plant["robot.mass"], mine.plant["robot.wheel_radius"], mine.plant["limit.tau_max"]) == (20.0, 0.08, 1.5)
    assert (mine.controller["model.mass"], mine.controller["model.wheel_radius"],
            mine.controller["limit.tau_max"]) == (20.0, 0.08, 1.5)
    assert mine.plant["sensor.wheel_radius"] == 0.08  # the encoders' speeds assume the robot's own wheels
    assert (mine.controller, mine.plant) == (every.controller, every.plant)
    assert mine.mismatches == [] and scenario.load("paper-circle").mismatches == []


def test_plant_and_controller_tables_override_the_robot_table_and_the_difference_is_reported(tmp_path):
    sc = load(tmp_path, "[robot]\nmass = 20.0\ntau_max = 1.5\n[plant.robot]\nmass = 26.0\n[controller.limit]\ntau_max = 1.2\n")
    assert (sc.plant["robot.mass"], sc.controller["model.mass"]) == (26.0, 20.0)
    assert (sc.plant["limit.tau_max"], sc.controller["limit.tau_max"]) == (1.5, 1.2)
    found = sc.mismatches
    assert [(d["parameter"], d["value"], d["robot"]) for d in found] == [("controller.model.mass", 20.0, 26.0),
                                                                       ("controller.limit.tau_max", 1.2, 1.5)]
    assert [d["relative"] for d in found] == pytest.approx([26 / 20 - 1, 1.5 / 1.2 - 1])  # +30 %, +25 %
    assert robot.mismatch_text(found) == ("controller.model.mass = 20 kg (the robot: 26, +30 %), "
                                          "controller.limit.tau_max = 1.2 N.m (the robot: 1.5, +25 %)")
    # the built-in that keeps the nominal model while the robot is 30 % heavier
    assert {d["parameter"] for d in scenario.load("model-mismatch").mismatches} == {"controller.model.mass",
                                                                                    "controller.model.inertia"}


def test_encoders_that_assume_other_wheels_than_the_robots_are_reported_too(tmp_path):
    """The robot set in [plant.robot] and [controller.model] alone: its encoders still convert with the nominal
    0.05 m wheels, 0.08 / 0.05 - 1 = +60 %."""
    sc = load(tmp_path, "[plant.robot]\nwheel_radius = 0.08\n[controller.model]\nwheel_radius = 0.08\n")
    assert robot.mismatch_text(sc.mismatches) == "plant.sensor.wheel_radius = 0.05 m (the robot: 0.08, +60 %)"


def test_every_robot_key_sets_parameters_of_one_unit_that_exist_in_the_tables(tmp_path):
    units = {p.name: p.unit for p in plant_parameters.PARAMETERS}, {p.name: p.unit for p in
                                                                    controller_parameters.PARAMETERS}
    for row in robot.ROWS:
        assert row.plant or row.controller, row
        assert {units[0][n] for n in row.plant} | {units[1][n] for n in row.controller} == {robot.parameter(row.key).unit}, row
    # a value in bounds of every row (twice its default, or 1 where that is 0) lands in each of its parameters,
    # and in nothing else
    table = {row.key: robot.parameter(row.key).default * 2 or 1 for row in robot.ROWS}
    sc = load(tmp_path, "[robot]\n" + "".join(f"{key} = {value!r}\n" for key, value in table.items()))
    for row in robot.ROWS:
        value = table[row.key]
        assert all(sc.plant[n] == value for n in row.plant) and all(sc.controller[n] == value for n in row.controller)
    set_by_robot = {n for row in robot.ROWS for n in row.plant + row.controller}
    assert all(v == plant_parameters.DEFAULTS[n] for n, v in sc.plant.items() if n not in set_by_robot | set(
        scenario.START_POSE))


@pytest.mark.parametrize("text, said", [
    ("[robot]\nmass = 'ten'\n", "[robot] mass: plant parameter 'robot.mass' = 'ten' must be a finite number > 0 (kg)"),
    ("[robot]\ntau_max = -1.0\n", "[robot] tau_max: plant parameter 'limit.tau_max' = -1.0 must be a finite number > 0"),
    ("[robot]\nweight = 20.0\n", "unknown [robot] key 'weight'; known: mass, inertia, wheel_radius"),
    ("[robot.wheel]\nradius = 0.1\n", "[robot] holds values, not tables"),
])
def test_a_bad_robot_value_names_its_key(tmp_path, text, said):
    with pytest.raises(scenario.ScenarioError) as error:
        load(tmp_path, text)
    assert said in str(error.value)


def test_the_closed_form_gains_follow_the_robots_speed_limits(tmp_path):
    sc = load(tmp_path, "[robot]\nv_max = 1.5\nw_max = 5.0\n")
    assert (sc.controller["limit.v_max"], sc.controller["limit.w_max"]) == (1.5, 5.0)
    _, bounds = reference.reference(sc.controller, sc.stop_time)
    expected = gains.closed_form("damped", bounds, sc.controller)
    assert {name: sc.controller[name] for name in expected} == expected
    # the catch-up speed sigma1 = 1/(2 k2 beta1) (gains.py, 2 % margin): under v_max = 1 (25.1) bounds it by
    # 0.98 - 0.6 = 0.38 m/s; under 1.5 (25.4) does, with beta1 = 6 sigma1: 12 sigma1^2 <= 0.98 a_v = 1.96, 0.404 m/s
    nominal = load(tmp_path, "[robot]\nmass = 10.0\n", "nominal.toml")
    sigma1 = [1 / (2 * c["damped.k2"] * c["damped.beta1"]) for c in (nominal.controller, sc.controller)]
    assert sigma1 == pytest.approx([0.38, (1.96 / 12) ** 0.5], rel=0.005)  # less by the rounding of the gains


def test_a_written_scenario_keeps_its_robot_table(tmp_path):
    sc = load(tmp_path, "[robot]\nmass = 20.0\n[controller.model]\nmass = 10.0\n")
    text = scenario.dumps(sc, base_dir=tmp_path)
    assert "[robot]\nmass = 20.0\n" in text and "[controller.model]\nmass = 10.0\n" in text
    back = load(tmp_path, text, "back.toml")
    assert (back.robot, back.controller, back.plant) == (sc.robot, sc.controller, sc.plant)


def run_cli(tmp_path, fmu_dir, text, name, *args):
    (tmp_path / f"{name}.toml").write_text(text)
    done = cli_runner.run_cli("run", "--scenario", f"{name}.toml", "--controller", "damped", "--no-plot", "--fmu-dir",
                              str(fmu_dir), "--out", name, *args, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    return done, json.loads((tmp_path / name / "summary.json").read_text()), (tmp_path / name / "results.csv")


@pytest.mark.fmu
def test_your_robot_through_the_fmus_settles_as_with_every_table_and_a_plant_only_change_says_so(native_fmu_paths,
                                                                                                 tmp_path):
    fmu_dir = Path(native_fmu_paths["controller"]).parent.parent
    _, mine, mine_rows = run_cli(tmp_path, fmu_dir, with_robot(PAPER_CIRCLE, YOUR_ROBOT), "mine")
    _, every, every_rows = run_cli(tmp_path, fmu_dir, PAPER_CIRCLE.replace("[plant.disturbance]", EVERY_TABLE +
                                                                           "[plant.disturbance]"), "every")
    assert mine_rows.read_bytes() == every_rows.read_bytes()  # the same run, bit for bit
    assert mine["settle_time_1cm_s"] <= 7.2 and mine["model_mismatch"] == []
    assert mine["tau_applied_abs_max_Nm"] > 0.7  # the plant's limit is 1.5 N m: the robot uses more than 0.7
    plant_text = PAPER_CIRCLE.replace("[plant.disturbance]", "[plant.robot]\nmass = 20.0\nwheel_radius = 0.08\n\n"
                                      "[plant.limit]\ntau_max = 1.5\n\n[plant.disturbance]")
    done, plant_only, _ = run_cli(tmp_path, fmu_dir, plant_text, "plant-only")
    # 20/10 - 1 = +100 %, 0.08/0.05 - 1 = +60 % (the encoders' conversion and the model), 1.5/0.7 - 1 = +114 %
    assert ("assumed other than the robot: controller.model.mass = 10 kg (the robot: 20, +100 %), "
            "plant.sensor.wheel_radius = 0.05 m (the robot: 0.08, +60 %), controller.model.wheel_radius = 0.05 m (the "
            "robot: 0.08, +60 %), controller.limit.tau_max = 0.7 N.m (the robot: 1.5, +114 %)") in done.stderr
    assert [(d["key"], d["parameter"], d["value"], d["robot"]) for d in plant_only["model_mismatch"]] == [
        ("mass", "controller.model.mass", 10.0, 20.0), ("wheel_radius", "plant.sensor.wheel_radius", 0.05, 0.08),
        ("wheel_radius", "controller.model.wheel_radius", 0.05, 0.08),
        ("tau_max", "controller.limit.tau_max", 0.7, 1.5)]
    assert [d["relative"] for d in plant_only["model_mismatch"]] == pytest.approx([1.0, 0.6, 0.6, 1.5 / 0.7 - 1])
    assert plant_only["pos_err_late_max_m"] > 0.1  # encoders, model and limits for another robot: lost


def test_the_robot_keys_in_the_docs_are_the_tables():
    text = (ROOT / "docs" / "scenarios.md").read_text()
    block = re.search(r"<!-- robot-table -->\n(.*?)\n<!-- end -->", text, re.S)
    assert block and block.group(1) == robot.markdown_table(), "docs/scenarios.md is stale: python -m " \
                                                               "wmr_ismc.cosim.config.robot prints the table"
