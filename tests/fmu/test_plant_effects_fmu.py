"""The real-robot effects in the plant FMUs of both runtimes and both FMI versions.

Each effect alone and all of them together: the native FMI 2.0 and 3.0 plants and the pythonfmu plant give
the library's outputs bit for bit, also across a saved and restored state; all of them off, the plant
reproduces the one before the effects (a golden file it wrote); the whole-number parameters are Integer
(Int32) variables with their bounds; Model Exchange refuses what only a sampled step can carry.
"""

import csv
import ctypes
import math
from pathlib import Path

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2Integer, fmi2ValueReference
from fmpy.fmi3 import FMU3Slave

from raw_fmi import ERROR, OK, RawFmu
from wmr_ismc.plant import OUTPUTS, Robot

pytestmark = pytest.mark.fmu
HERE = Path(__file__).resolve().parent
NAMES = [s.name for s in OUTPUTS]
ALL = {"sensor.counts_per_rev": 1024, "sensor.wheel_radius": 0.052, "sensor.half_track": 0.145,
       "noise.x": 0.001, "noise.y": 0.002, "noise.theta": 0.005, "noise.v": 0.01, "noise.w": 0.05, "noise.seed": 11,
       "delay.steps": 2, "actuator.time_constant": 0.02, "robot.coulomb_friction": 0.1, "robot.wheel_friction": 0.01,
       "robot.mass": 15.0}
EFFECTS = {
    "encoders": {"sensor.counts_per_rev": 1024},
    "geometry": {"robot.wheel_radius": 0.0525, "robot.half_track": 0.1425},
    "noise": {"noise.x": 0.001, "noise.y": 0.001, "noise.theta": 0.005, "noise.v": 0.01, "noise.w": 0.05},
    "delay": {"delay.steps": 3},
    "lag": {"actuator.time_constant": 0.02},
    "coulomb": {"robot.coulomb_friction": 0.1},
    "all": ALL,
}


def torque(t):
    """Crosses the saturation, then falls below the Coulomb level (the robot stops, then is held)."""
    return 0.9 * math.sin(3 * t), 0.5 * math.cos(2 * t) if t < 1.5 else 0.05


class Plant:
    """One plant FMU of either FMI version, open loop through fmpy."""

    def __init__(self, path, unzipped, params, name="plant"):
        md = read_model_description(str(path))
        self.fmi3 = md.fmiVersion == "3.0"
        self.variables = {v.name: v for v in md.modelVariables}
        self.fmu = (FMU3Slave if self.fmi3 else FMU2Slave)(guid=md.guid, unzipDirectory=str(unzipped),
                                                           modelIdentifier=md.coSimulation.modelIdentifier,
                                                           instanceName=name)
        self.fmu.instantiate()
        if self.fmi3:
            self.fmu.enterInitializationMode(startTime=0.0)
        else:
            self.fmu.setupExperiment(startTime=0.0)
        for name, value in params.items():
            self.set(name, value)
        if not self.fmi3:
            self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.outputs = [self.variables[n].valueReference for n in NAMES]

    def set(self, name, value):
        kind = {"Real": "Real", "Float64": "Float64", "Integer": "Integer", "Int32": "Int32"}[self.variables[name].type]
        getattr(self.fmu, f"set{kind}")([self.variables[name].valueReference], [value])

    def get(self):
        return tuple((self.fmu.getFloat64 if self.fmi3 else self.fmu.getReal)(self.outputs))

    def run(self, steps, h=0.001, start=0):
        rows = []
        for k in range(start, start + steps):
            for side, value in zip(("right", "left"), torque(k * h)):
                self.set(f"tau.{side}", value)
            self.fmu.doStep(k * h, h)
            rows.append(self.get())
        return rows

    def free(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def library(params, steps, h=0.001, start=0, robot=None):
    robot = robot or Robot(params)
    rows = []
    for k in range(start, start + steps):
        robot.step(k * h, h, *torque(k * h))
        rows.append(robot.outputs())
    return rows


@pytest.fixture(scope="module")
def plants(native_fmu_paths, native_fmi3_paths, fmu_paths, tmp_path_factory):
    """{runtime: (plant FMU, its folder)} of the native FMI 2.0 and 3.0 plants and the pythonfmu one."""
    paths = {"native": native_fmu_paths["plant"], "native-fmi3": native_fmi3_paths["plant"],
             "python": fmu_paths["plant"]}
    return {key: (path, extract(str(path), unzipdir=str(tmp_path_factory.mktemp(key)))) for key, path in paths.items()}


@pytest.mark.parametrize("effect", EFFECTS)
def test_each_effect_is_the_library_bit_for_bit_in_every_runtime(effect, plants):
    params = EFFECTS[effect]
    expected = [Robot(params).outputs()] + library(params, 2500)
    for runtime, (path, unzipped) in plants.items():
        plant = Plant(path, unzipped, params, runtime)
        rows = [plant.get()] + plant.run(2500)
        plant.free()
        assert rows == expected, (effect, runtime)
    true, measured = [row[9:14] for row in expected], [row[:5] for row in expected]
    # the sensors' effects change the measurement, the lag and friction only the motion
    assert (true != measured) == (effect not in ("lag", "coulomb"))


@pytest.mark.parametrize("runtime", ["native", "native-fmi3", "python"])
def test_a_restored_state_continues_every_effect_bit_for_bit(runtime, plants):
    path, unzipped = plants[runtime]
    plant = Plant(path, unzipped, ALL, runtime)
    plant.run(700)
    state = plant.fmu.getFMUState()  # fmpy spells both versions' calls so
    blob = plant.fmu.serializeFMUState(state)
    ahead = plant.run(300, start=700)
    plant.fmu.setFMUState(state)
    assert plant.run(300, start=700) == ahead
    fresh = Plant(path, unzipped, {}, runtime + "-fresh")  # other parameters: the state brings its own
    fresh.fmu.setFMUState(fresh.fmu.deserializeFMUState(blob))
    assert fresh.run(300, start=700) == ahead
    robot = Robot(ALL)
    library(ALL, 700, robot=robot)
    assert library(ALL, 300, start=700, robot=robot) == ahead
    plant.free(), fresh.free()


def _golden():
    """The plant before the real-robot effects, recorded by it: (parameters, rows of time and its nine outputs).

    Written by that plant (plant/robot.py before sensors.py existed) stepping 3 s of 1 ms steps under
    (0.9 sin 3t, 0.5 cos 2t), every 50th step recorded, then a 50 ms and a 13 ms step under (0.2, -0.1)."""
    sets = ({}, {"robot.wheel_friction": 0.01, "robot.mass": 13.0, "initial.v": 0.3, "initial.w": -0.2,
                 "solver.max_step": 0.0007})
    with open(HERE / "plant_ideal_golden.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["set", "time"] + NAMES[:9]
    return [(params, [tuple(float(x) for x in row[1:]) for row in rows[1:] if int(row[0]) == index])
            for index, params in enumerate(sets)]


def _ideal(step):
    """(time, the nine outputs of the ideal plant) after each recorded step of the golden run, for ``step(t, h,
    tau_r, tau_l)`` returning (time, outputs)."""
    rows, t = [], 0.0
    for k in range(3000):
        t = k * 0.001
        record = step(t, 0.001, 0.9 * math.sin(3 * t), 0.5 * math.cos(2 * t))
        if (k + 1) % 50 == 0:
            rows.append(record)
    time = rows[-1][0]
    for h in (0.05, 0.013):
        rows.append(step(time, h, 0.2, -0.1))
        time = rows[-1][0]
    return rows


def test_all_effects_off_reproduce_the_plant_before_them_in_every_runtime(plants):
    for params, golden in _golden():
        robot = Robot(params)

        def library_step(t, h, tau_r, tau_l):
            robot.step(t, h, tau_r, tau_l)
            assert robot.outputs()[:5] == robot.outputs()[9:14]  # measured = true, exactly
            return (robot.time,) + robot.outputs()[:9]

        assert _ideal(library_step) == golden
        for runtime, (path, unzipped) in plants.items():
            plant = Plant(path, unzipped, params, runtime)
            time = [0.0]

            def fmu_step(t, h, tau_r, tau_l):
                plant.set("tau.right", tau_r)
                plant.set("tau.left", tau_l)
                plant.fmu.doStep(t, h)
                time[0] = t + h
                return (time[0],) + plant.get()[:9]

            assert _ideal(fmu_step) == golden, runtime
            plant.free()


# -- Integer variables ------------------------------------------------------------------------------

def test_whole_number_parameters_are_integer_variables_with_their_bounds(plants):
    for runtime in ("native", "native-fmi3"):
        md = read_model_description(str(plants[runtime][0]))
        integers = {v.name: (v.type, v.start, v.min, v.max) for v in md.modelVariables if v.type in ("Integer", "Int32")}
        kind = "Int32" if runtime == "native-fmi3" else "Integer"
        # the table's rows: 0 (ideal) to 2^24 counts, seed 1 of 0 to 2^31 - 1, 0 to 50 steps of delay
        assert integers == {"sensor.counts_per_rev": (kind, "0", "0", "16777216"),
                            "noise.seed": (kind, "1", "0", "2147483647"), "delay.steps": (kind, "0", "0", "50")}
    path, unzipped = plants["python"]
    assert {v.name for v in read_model_description(str(path)).modelVariables if v.type == "Integer"} == set(integers)


@pytest.mark.parametrize("runtime", ["native", "python"])
def test_an_integer_out_of_its_bounds_or_of_the_wrong_type_is_refused_naming_it(runtime, plants):
    path, unzipped = plants[runtime]
    for values, reasons in (({"delay.steps": 51}, ("delay.steps", "= 51 must be a whole number from 0 to 50")),
                            ({"sensor.counts_per_rev": -1}, ("sensor.counts_per_rev", "= -1 must be a whole number")),
                            ({"noise.seed": 2.0}, ("noise.seed", "Real")), ({"noise.x": 1}, ("noise.x", "Integer"))):
        raw = RawFmu(path, unzipped)
        status = raw.set(values)
        errors = raw.logged(ERROR)
        assert any(all(reason in m for reason in reasons) for m in errors), (values, raw.messages)
        # pythonfmu can only return fmi2OK: the error is logged and latches the instance (docs/fmu.md)
        assert status == (ERROR if runtime == "native" else OK)
        raw.free()
    raw = RawFmu(path, unzipped)
    assert raw.set({"delay.steps": 7, "noise.seed": 123}) == OK
    refs = (fmi2ValueReference * 2)(raw.vr["delay.steps"], raw.vr["noise.seed"])
    values = (fmi2Integer * 2)()
    raw.setup()
    assert raw("fmi2EnterInitializationMode") == OK
    assert raw("fmi2GetInteger", refs, ctypes.c_size_t(2), values) == OK and list(values) == [7, 123]
    raw.free()


def test_fmi3_int32_parameters_set_read_and_refuse_out_of_bounds(plants):
    path, unzipped = plants["native-fmi3"]
    plant = Plant(path, unzipped, {"delay.steps": 4, "sensor.counts_per_rev": 4096})
    vr = [plant.variables[n].valueReference for n in ("delay.steps", "sensor.counts_per_rev")]
    assert plant.fmu.getInt32(vr) == [4, 4096]
    plant.free()
    md = read_model_description(str(path))
    fresh = FMU3Slave(guid=md.guid, unzipDirectory=str(unzipped), modelIdentifier="WMRPlant", instanceName="bad")
    messages = []
    fresh.instantiate(loggingOn=True, logMessage=lambda env, status, category, text: messages.append(text.decode()))
    with pytest.raises(Exception):
        fresh.setInt32([vr[0]], [51])
    assert any("delay.steps = 51 must be a whole number from 0 to 50" in m for m in messages), messages
    fresh.freeInstance()


# -- Model Exchange -----------------------------------------------------------------------------------

@pytest.mark.parametrize("effect", ["encoders", "noise", "delay", "lag", "coulomb"])
def test_model_exchange_refuses_what_only_a_sampled_step_carries(effect, plants):
    path, unzipped = plants["native"]
    raw = RawFmu(path, unzipped, model_exchange=True)
    assert raw.set(EFFECTS[effect]) == OK
    assert raw.init() == ERROR
    said = {"encoders": "sensor.counts_per_rev > 0", "noise": "noise.* > 0", "delay": "delay.steps > 0",
            "lag": "actuator.time_constant > 0", "coulomb": "robot.coulomb_friction > 0"}[effect]
    assert any(f"Model Exchange cannot carry {said}" in m for m in raw.logged(ERROR)), raw.messages
    raw.free()


def test_model_exchange_reads_the_true_state_with_the_encoders_geometry(plants):
    # the states are the truth and the wheel angles: velocity.v = (r_a / r) v, velocity.w = (r_a b)/(r b_a) w, and
    # the wheel angles' derivatives (v +- b w)/r, with r = 0.0525, b = 0.1425 against r_a = 0.05, b_a = 0.15
    path, unzipped = plants["native"]
    raw = RawFmu(path, unzipped, model_exchange=True)
    assert raw.set(EFFECTS["geometry"]) == OK and raw.init() == OK
    assert raw("fmi2EnterContinuousTimeMode") == OK
    states = (ctypes.c_double * 7)(1.0, 2.0, 0.3, 0.4, -0.2, 5.0, 6.0)
    assert raw("fmi2SetContinuousStates", states, ctypes.c_size_t(7)) == OK
    x, v_m, w_m, v, right, left = raw.get(["pose.x", "velocity.v", "velocity.w", "true_velocity.v", "encoder.right",
                                           "encoder.left"])
    assert (x, v, right, left) == (1.0, 0.4, 5.0, 6.0)
    assert v_m == pytest.approx(0.05 / 0.0525 * 0.4, rel=1e-15)
    assert w_m == pytest.approx(0.05 * 0.1425 / (0.0525 * 0.15) * -0.2, rel=1e-15)
    derivatives = (ctypes.c_double * 7)()
    assert raw("fmi2GetDerivatives", derivatives, ctypes.c_size_t(7)) == OK
    assert list(derivatives)[5:] == pytest.approx([(0.4 - 0.1425 * 0.2) / 0.0525, (0.4 + 0.1425 * 0.2) / 0.0525],
                                                  rel=1e-15)
    raw.free()
