"""The plant's C model (WMRPlant/model.c) against its Python twin (plant.Robot), step for step and bit for bit
through the model entry, on hypothesis-generated robots, starts, steps (one RK4 substep or many), torque commands at
and beyond the saturation limit and a real robot's effects (Coulomb friction, actuator lag, encoders and the geometry
they assume, noise, delay). The plant's functions are compared as the model they make up: its C functions stay its
own (static).
"""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from twin_library import MODEL_OK, TORQUE_EDGES, plant_library, same
from wmr_ismc.fmu_src import native_build
from wmr_ismc.plant import Robot
from wmr_ismc.plant.robot import OUTPUTS


@pytest.fixture(scope="module")
def plant(tmp_path_factory):
    if not native_build.available():
        pytest.skip(f"no C compiler: {native_build.INSTALL_HINT}")
    return plant_library(tmp_path_factory.mktemp("plant-twins"))


@st.composite
def runs(draw):
    """(plant parameters, step, [(tau_right, tau_left) of each step]) of one run."""
    params = {"robot.mass": draw(st.floats(1.0, 50.0)), "robot.inertia": draw(st.floats(0.5, 20.0)),
              "robot.wheel_radius": draw(st.floats(0.02, 0.2)), "robot.half_track": draw(st.floats(0.05, 0.5)),
              "robot.wheel_friction": draw(st.sampled_from((0.0, 0.01)) | st.floats(0.0, 0.1)),
              "limit.tau_max": draw(st.sampled_from((0.7,)) | st.floats(0.1, 5.0)),
              "disturbance.torque_scale": draw(st.sampled_from((1.0, 0.0)) | st.floats(0.0, 3.0)),
              "disturbance.force_scale": draw(st.sampled_from((1.0, 0.0)) | st.floats(0.0, 3.0)),
              "solver.max_step": draw(st.sampled_from((0.001, 0.0004, 0.02))),
              "initial.x": draw(st.floats(-5.0, 5.0)), "initial.y": draw(st.floats(-5.0, 5.0)),
              "initial.theta": draw(st.floats(-7.0, 7.0)), "initial.v": draw(st.floats(-1.0, 1.0)),
              "initial.w": draw(st.floats(-3.0, 3.0)),
              # a real robot's effects, each off in most runs
              "robot.coulomb_friction": draw(st.sampled_from((0.0, 0.0, 0.05)) | st.floats(0.0, 0.3)),
              "actuator.time_constant": draw(st.sampled_from((0.0, 0.0, 0.02)) | st.floats(1e-3, 0.2)),
              "sensor.counts_per_rev": draw(st.sampled_from((0, 0, 1024, 4096)) | st.integers(1, 1 << 16)),
              "sensor.wheel_radius": draw(st.sampled_from((0.05, 0.0525)) | st.floats(0.02, 0.2)),
              "sensor.half_track": draw(st.sampled_from((0.15, 0.1575)) | st.floats(0.05, 0.5)),
              **{f"noise.{name}": draw(st.sampled_from((0.0, 0.0, 0.01)) | st.floats(0.0, 0.1))
                 for name in ("x", "y", "theta", "v", "w")},
              "noise.seed": draw(st.integers(0, 2 ** 31 - 1)), "delay.steps": draw(st.sampled_from((0, 0, 1, 3)))}
    torques = st.floats(-3.0, 3.0) | st.sampled_from(TORQUE_EDGES)
    commands = draw(st.lists(st.tuples(torques, torques), min_size=1, max_size=20))
    return params, draw(st.sampled_from((0.001, 0.0025, 0.01, 0.05))), commands


@settings(max_examples=100, deadline=None)
@given(runs())
def test_the_plant_step_for_step(plant, run):
    params, h, commands = run
    robot, model = Robot(params), plant.model(params)
    try:
        assert model.status == MODEL_OK, model.why.value
        assert model.start(0.0, plant.inputs({})) == MODEL_OK
        robot.reset(0.0)
        names = [signal.name for signal in OUTPUTS]
        for k, (tau_r, tau_l) in enumerate(commands):
            t = k * h  # the host's clock, t0 + k h
            assert model.step(t, h, plant.inputs({"tau.right": tau_r, "tau.left": tau_l})) == MODEL_OK
            robot.step(t, h, tau_r, tau_l)
            c_outputs = model.outputs()
            by_name = {variable: getattr(c_outputs, field) for field, variable in type(c_outputs).variables}
            assert same(tuple(by_name[name] for name in names), robot.outputs()), k
    finally:
        model.free()
