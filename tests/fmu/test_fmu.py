"""The FMUs: validation, model structure, state, isolation, bad input, and two engines.

Every test here uses the FMUs built once per session (conftest.fmu_paths). Closed-loop runs
are compared with the library driven in-process by the loop in :func:`library_loop`.
"""

import json
import math
import re
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest
from fmpy import extract, read_model_description
from fmpy.validation import validate_fmu

from ctypes_host import HOST, run_host
from fmu_loops import H_NS, STATE_NAMES, Slave, fmpy_loop, library_loop, start_loop, times
from locations import ROOT
from wmr_ismc import controller
from wmr_ismc import plant
from wmr_ismc.fmu_src import build as fmu_build
from wmr_ismc.fmu_src import description, docs

pytestmark = pytest.mark.fmu



def _unzip(paths, tmp_path_factory):
    return {key: extract(str(paths[key]), unzipdir=str(tmp_path_factory.mktemp(key))) for key in ("controller", "plant")}


@pytest.fixture(scope="module")
def unzipped(fmu_paths, tmp_path_factory):
    """The pythonfmu FMUs, unzipped once for this module."""
    return _unzip(fmu_paths, tmp_path_factory)


@pytest.fixture(scope="module", params=("python", "native"))
def fmus(request):
    """The FMUs of each runtime in turn: what holds for any FMU is tested on both (native: skipped without a
    C compiler)."""
    return request.getfixturevalue("fmu_paths" if request.param == "python" else "native_fmu_paths")


@pytest.fixture(scope="module")
def fmus_unzipped(fmus, tmp_path_factory):
    return _unzip(fmus, tmp_path_factory)


# -- the model descriptions ---------------------------------------------------------------------

def test_validate_fmu_reports_no_problem(fmus):
    assert validate_fmu(str(fmus["controller"])) == []
    assert validate_fmu(str(fmus["plant"])) == []


def test_model_description_units_capabilities_and_structure(fmus):
    md = read_model_description(str(fmus["controller"]))
    cs = md.coSimulation
    assert (cs.canHandleVariableCommunicationStepSize, cs.canGetAndSetFMUstate, cs.canSerializeFMUstate,
            cs.needsExecutionTool) == (True, True, True, False)
    assert (md.defaultExperiment.startTime, md.defaultExperiment.stopTime,
            md.defaultExperiment.stepSize) == ("0.0", "40.0", "0.001")
    by_name = {v.name: v for v in md.modelVariables}
    k2 = controller.parameters.DEFAULTS["paper.k2"]  # 5/3: the shortest text that reads back exactly
    assert by_name["paper.k2"].start == repr(k2) and float(by_name["paper.k2"].start) == k2
    assert by_name["paper.k2"].unit == "s2/m2" and by_name["paper.k2"].min == "0.0"
    assert by_name["saturated"].type == "Boolean" and by_name["switch.aux"].start == "true"
    assert all(v.variability for v in md.modelVariables) and all(v.description for v in md.modelVariables)
    assert all(u.dependencies == [] for u in md.outputs)  # no direct feedthrough: no algebraic loop
    assert {u.variable.name for u in md.initialUnknowns} == {s.name for s in controller.OUTPUTS}
    assert description.base_unit("N.m.s/rad") == {"kg": "1", "m": "2", "s": "-1", "rad": "-1"}


def test_bundle_names_are_unique_per_content(fmu_paths):
    names = {}
    for key, library, model in (("controller", "controller", "WMRController"), ("plant", "plant", "WMRPlant")):
        with zipfile.ZipFile(fmu_paths[key]) as archive:
            script = archive.read("resources/slavemodule.txt").decode()
            digest = fmu_build.content_hash(model)
            assert script == f"wmr_{library}_fmu_{digest}"
            assert f"resources/wmr_{library}_{digest}/fmu_slave.py" in archive.namelist()
            assert not any(n.startswith(f"resources/{library}/") for n in archive.namelist())
        names[key] = script
    assert names["controller"] != names["plant"]


def test_build_is_reproducible(fmu_paths, tmp_path):
    again = fmu_build.build(tmp_path)
    for key in ("controller", "plant", "ssp"):
        assert Path(again[key]).read_bytes() == Path(fmu_paths[key]).read_bytes(), key


def test_docs_variables_tables_match_the_parameter_tables():
    text = (ROOT / "docs" / "fmu.md").read_text()
    for name, table in docs.blocks().items():
        match = re.search(rf"<!-- variables:{name} -->\n(.*?)\n<!-- end -->", text, re.S)
        assert match, f"docs/fmu.md has no variables:{name} block"
        assert match.group(1) == table, f"docs/fmu.md variables:{name} is stale: run python -m wmr_ismc.fmu_src.docs"


# -- dependencies, checked by perturbation --------------------------------------------------------

BASE_INPUTS = {"pose.x": 1.2, "pose.y": -0.4, "pose.theta": 0.3, "velocity.v": 0.2, "velocity.w": -0.1,
               "tau_applied.right": 0.1, "tau_applied.left": -0.2}


def _controller_initial_outputs(fmus, fmus_unzipped, law, inputs):
    s = Slave(fmus["controller"], fmus_unzipped["controller"], "dep")
    s.init(law=law)
    s.set(**inputs)
    s.fmu.exitInitializationMode()
    values = dict(zip(s.outputs, s.get(*s.outputs)))
    s.free()
    return values


@pytest.mark.parametrize("law", controller.parameters.LAWS)
@pytest.mark.parametrize("start", ("near", "far"))  # far: 3.5 m from the path point, the damped law plans a join
def test_controller_initial_unknowns_depend_only_on_the_declared_inputs(fmus, fmus_unzipped, law, start):
    inputs = BASE_INPUTS if start == "near" else dict(BASE_INPUTS, **{"pose.x": -1.5, "pose.y": 0.0})
    base = _controller_initial_outputs(fmus, fmus_unzipped, law, inputs)
    for name in inputs:
        moved = _controller_initial_outputs(fmus, fmus_unzipped, law, dict(inputs, **{name: inputs[name] + 0.05}))
        for output, value in moved.items():
            if value != base[output]:
                assert name in description.CONTROLLER_INITIAL_INPUTS[output], (output, name)


def test_outputs_do_not_depend_directly_on_inputs(fmus, fmus_unzipped):
    ctrl, robot = start_loop(fmus, fmus_unzipped, "-direct")
    for s, inputs in ((ctrl, {n: v + 0.3 for n, v in BASE_INPUTS.items()}), (robot, {"tau.right": 0.5, "tau.left": -0.5})):
        before = s.get(*s.outputs)
        s.set(**inputs)
        assert s.get(*s.outputs) == before  # changes only in the next doStep
        s.free()


def test_plant_initial_unknowns_depend_only_on_the_declared_parameters(fmus, fmus_unzipped):
    def initial(**params):
        s = Slave(fmus["plant"], fmus_unzipped["plant"], "dep")
        s.init(**params)
        s.set(**{"tau.right": 0.3, "tau.left": -0.3})
        s.fmu.exitInitializationMode()
        values = dict(zip(s.outputs, s.get(*s.outputs)))
        s.free()
        return values

    # from the defaults, and from a noisy robot (where the seed and the noise levels act at once)
    for start in ({}, {f"noise.{name}": 0.01 for name in ("x", "y", "theta", "v", "w")}):
        base = initial(**start)
        for p in plant.PARAMETERS:
            moved = initial(**{**start, p.name: p.default + 1 if isinstance(p.default, int)
                               else start.get(p.name, p.default) * 1.5 + 0.1})
            for output, value in moved.items():
                if value != base[output]:
                    assert p.name in description.PLANT_INITIAL_PARAMETERS[output], (output, p.name)


# -- closed loop, state, instances ------------------------------------------------------------------

def test_fmpy_gauss_seidel_loop_matches_the_library_bit_for_bit(fmus, fmus_unzipped):
    n = 2000
    ctrl, robot = start_loop(fmus, fmus_unzipped, "-gs")
    started = time.perf_counter()
    rows = fmpy_loop(ctrl, robot, times(n))
    per_step = (time.perf_counter() - started) / n
    ctrl.free(), robot.free()
    print(f"fmpy doStep pair with set/get through fmpy's wrappers: {per_step * 1e6:.0f} us per step")
    assert rows == library_loop(n, jacobi=False)


def test_state_round_trip_is_bit_identical(fmus, fmus_unzipped):
    steps = times(600)
    params = {"damped.k1": 1.1, "trajectory.radius": 2.5}  # not the defaults: deserializing must rebuild
    ctrl, robot = start_loop(fmus, fmus_unzipped, "-state", controller_params=params)
    fmpy_loop(ctrl, robot, steps[:300])  # into saturation and observer transients
    saved = [ctrl.fmu.getFMUstate(), robot.fmu.getFMUstate()]
    blobs = [s.fmu.serializeFMUstate(st) for s, st in zip((ctrl, robot), saved)]
    reference = fmpy_loop(ctrl, robot, steps, start=300)
    for s, st in zip((ctrl, robot), saved):
        s.fmu.setFMUstate(st)
    assert fmpy_loop(ctrl, robot, steps, start=300) == reference
    for s, st in zip((ctrl, robot), saved):  # a state can be restored more than once
        s.fmu.setFMUstate(st)
        s.fmu.freeFMUstate(st)
    assert fmpy_loop(ctrl, robot, steps, start=300) == reference
    ctrl.free(), robot.free()

    fresh_ctrl, fresh_robot = start_loop(fmus, fmus_unzipped, "-fresh")  # defaults, then the blob
    for s, blob in zip((fresh_ctrl, fresh_robot), blobs):
        s.fmu.setFMUstate(s.fmu.deSerializeFMUstate(blob))
    assert fmpy_loop(fresh_ctrl, fresh_robot, steps, start=300) == reference
    fresh_ctrl.free(), fresh_robot.free()


def test_two_instances_side_by_side_are_independent(fmus, fmus_unzipped):
    n = 400
    other = {"trajectory.kind": "figure-eight", "gain.c_v": 5.0}
    a_ctrl, a_robot = start_loop(fmus, fmus_unzipped, "-a")
    b_ctrl, b_robot = start_loop(fmus, fmus_unzipped, "-b", controller_params=other,
                                 plant_params={"initial.x": 0.5, "robot.mass": 12.0})
    rows_a, rows_b = [], []
    for k in range(n):  # interleaved step by step
        rows_a += fmpy_loop(a_ctrl, a_robot, times(n)[k:k + 1])
        rows_b += fmpy_loop(b_ctrl, b_robot, times(n)[k:k + 1])
    for s in (a_ctrl, a_robot, b_ctrl, b_robot):
        s.free()
    assert rows_a == library_loop(n, jacobi=False)
    assert rows_b == library_loop(n, jacobi=False, controller_params=other,
                                  plant_params={"initial.x": 0.5, "robot.mass": 12.0})


# -- libcosim -------------------------------------------------------------------------------------------

LIBCOSIM_SECONDS = 3.0


def test_libcosim_runs_the_ssp_like_the_in_process_jacobi_loop(fmus):
    libcosim = pytest.importorskip("libcosimpy.CosimExecution")
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    n = int(LIBCOSIM_SECONDS * 1e9) // H_NS
    execution = libcosim.CosimExecution.from_ssp_file(str(fmus["ssp"]))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    index = {s.name.decode(): s.index for s in execution.slave_infos()}
    refs = {key: {v.name.decode(): v.reference for v in execution.slave_variables(index[key])}
            for key in ("plant", "controller")}
    plant_refs = [refs["plant"][name] for name in STATE_NAMES]
    ctrl_refs = [refs["controller"]["tau.right"], refs["controller"]["tau.left"]]
    rows = []
    for _ in range(n):
        assert execution.step()
        rows.append(tuple(observer.last_real_values(index["plant"], plant_refs))
                    + tuple(observer.last_real_values(index["controller"], ctrl_refs)))
    assert execution.status().current_time == n * H_NS

    jacobi = library_loop(n, jacobi=True)
    gauss_seidel = library_loop(n, jacobi=False)
    worst = lambda a, b, cols: max(abs(p[i] - q[i]) for p, q in zip(a, b) for i in cols)
    pose, torque = range(5), (5, 6)
    print(f"libcosim vs in-process Jacobi loop over {LIBCOSIM_SECONDS} s: max |diff| state "
          f"{worst(rows, jacobi, pose):.3g}, torque {worst(rows, jacobi, torque):.3g}; vs Gauss-Seidel loop: "
          f"state {worst(rows, gauss_seidel, pose):.3g}, torque {worst(rows, gauss_seidel, torque):.3g}")
    # the same one-step-delayed loop, the same time points, the same code: identical
    assert worst(rows, jacobi, range(7)) == 0.0
    # against the zero-delay loop: the 1 ms delay in the measurement path changes the
    # saturated start-up transient (default law: torques by up to ~0.3 N.m, state by ~1.5e-2; the
    # paper's law, whose start-up command is smaller, ~0.07 N.m and ~1e-3)
    assert worst(rows, gauss_seidel, pose) < 3e-2 and worst(rows, gauss_seidel, torque) < 0.6


# -- fmpy's own SSP runner and docs/fmu.md's snippet ---------------------------------------------------

def test_fmpy_simulate_ssp_runs_but_ignores_parameter_bindings(fmu_paths):
    from fmpy.ssp.simulation import simulate_ssp

    result = simulate_ssp(str(fmu_paths["ssp"]), stop_time=0.005, step_size=0.001)
    assert len(result) == 5 and result["time"][0] == 0.0
    # parameter connectors are never set from the bindings (the FMUs run on their start values)
    assert all(result["controller.damped.k1"] == 0.0)
    # a row holds the values after the step but is stamped with the step's start time
    assert result["plant.pose.x"][0] != plant.DEFAULTS["initial.x"]
    # no exchange in initialisation: the controller's first samples see its inputs at 0.0
    assert result["controller.pose.x"][0] == result["plant.pose.x"][0]


def test_the_fmu_docs_snippet_simulates_the_controller(fmus, tmp_path):
    snippet = ("from fmpy import simulate_fmu\n"
               f"result = simulate_fmu({str(fmus['controller'])!r}, stop_time=1.0)\n"
               "print(result['tau.right'][-1])\n")
    out = subprocess.run([sys.executable, "-c", snippet], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert math.isfinite(float(out.stdout.split()[-1]))


# -- a bare C-style host: isolated environment and bad input ------------------------------------------------

ISOLATED_RUN = HOST + r'''
args = json.loads(sys.argv[1])
ctrl, robot = FMU(args["controller"], "controller"), FMU(args["plant"], "plant")
link = ["pose.x", "pose.y", "pose.theta", "velocity.v", "velocity.w", "tau_applied.right", "tau_applied.left"]
assert robot.init() == 0 and ctrl.init() == 0
assert robot.call("fmi2ExitInitializationMode") == 0
for name, value in zip(link, robot.get(*link)):
    ctrl.set(name, value)
assert ctrl.call("fmi2ExitInitializationMode") == 0
rows = []
for k in range(args["steps"]):
    t, h = (k * 1000000) / 1e9, ((k + 1) * 1000000) / 1e9 - (k * 1000000) / 1e9  # as tests/test_fmu.times
    for name, value in zip(["tau.right", "tau.left"], ctrl.get("tau.right", "tau.left")):
        robot.set(name, value)
    assert robot.step(t, h) == 0, robot.messages
    for name, value in zip(link, robot.get(*link)):
        ctrl.set(name, value)
    assert ctrl.step(t, h) == 0, ctrl.messages
    rows.append(robot.get(*link[:5]) + ctrl.get("tau.right", "tau.left"))
bundled = sorted(m for m in sys.modules if m.startswith("wmr_"))
forbidden = sorted(m for m in sys.modules if m.split(".")[0] in ("controller", "plant", "cosim", "fmu_src", "numpy", "fmpy"))
files = {m: sys.modules[m].__file__ for m in bundled}
print(json.dumps({"rows": rows, "bundled": bundled, "forbidden": forbidden, "files": files,
                  "pythonfmu": sys.modules["pythonfmu"].__file__, "path": sys.path}))
'''


def test_fmus_run_in_an_isolated_interpreter_with_only_the_standard_library(fmu_paths, tmp_path):
    n = 300
    rc, stdout, stderr = run_host(ISOLATED_RUN, {"controller": str(fmu_paths["controller"]),
                                                 "plant": str(fmu_paths["plant"]), "steps": n}, tmp_path)
    assert rc == 0, stderr
    result = json.loads(stdout)
    assert result["forbidden"] == []
    assert not any("site-packages" in p or p.startswith(str(ROOT)) for p in result["path"] if "resources" not in p)
    assert {m.split(".")[0] for m in result["bundled"]} == {
        f"wmr_controller_{fmu_build.content_hash('WMRController')}", f"wmr_plant_{fmu_build.content_hash('WMRPlant')}",
        f"wmr_controller_fmu_{fmu_build.content_hash('WMRController')}", f"wmr_plant_fmu_{fmu_build.content_hash('WMRPlant')}"}
    assert all("/resources/" in f for f in result["files"].values())
    assert "/resources/pythonfmu/" in result["pythonfmu"]  # the FMU's own copy
    expected = library_loop(n, jacobi=False)
    assert [tuple(r) for r in result["rows"]] == expected


BAD_INPUT = HOST + r'''
args = json.loads(sys.argv[1])
DISCARD = 2
results = {}


def case(name, fmu):
    def run(body):
        s = FMU(args[fmu], name)
        status = body(s)
        results[name] = {"status": status, "errors": s.errors()}
        return s
    return run


def after_init(s, **params):
    s.init(**params)
    s.call("fmi2ExitInitializationMode")

@case("input_nan", "controller")
def _(s):
    after_init(s)
    return [s.set("pose.x", math.nan), s.step(0.0, 1e-3)]

@case("input_inf", "plant")
def _(s):
    after_init(s)
    return [s.set("tau.right", math.inf), s.step(0.0, 1e-3)]

@case("parameter_nan", "controller")
def _(s):
    return [s.init(**{"damped.k1": math.nan}), s.call("fmi2ExitInitializationMode"), s.step(0.0, 1e-3)]

@case("parameter_out_of_bounds", "plant")
def _(s):
    return [s.init(**{"robot.mass": -1.0}), s.call("fmi2ExitInitializationMode"), s.step(0.0, 1e-3)]

@case("parameter_bad_choice", "controller")
def _(s):
    return [s.init(law="pid"), s.call("fmi2ExitInitializationMode"), s.step(0.0, 1e-3)]

@case("step_zero", "plant")
def _(s):
    after_init(s)
    return [s.step(0.0, 0.0)]

@case("step_negative", "controller")
def _(s):
    after_init(s)
    return [s.step(0.0, -1e-3)]

@case("step_before_init", "controller")
def _(s):
    return [s.step(0.0, 1e-3)]

@case("wrong_time", "plant")
def _(s):
    after_init(s)
    return [s.step(0.0, 1e-3), s.step(0.5, 1e-3)]

@case("fixed_parameter_after_init", "controller")
def _(s):
    after_init(s)
    return [s.set("damped.k1", 2.0), s.step(0.0, 1e-3)]

@case("set_an_output", "controller")
def _(s):
    after_init(s)
    return [s.set("tau.right", 1.0), s.step(0.0, 1e-3)]

@case("csv_file_missing_with_percent", "controller")
def _(s):
    # the wrapper uses the message as a printf format: an unescaped % would crash the host
    return [s.init(**{"trajectory.kind": "csv", "trajectory.file": "no/such/100%d%s%n.csv"}),
            s.call("fmi2ExitInitializationMode"), s.step(0.0, 1e-3)]

@case("reset_after_error", "controller")
def _(s):
    after_init(s)
    statuses = [s.set("pose.x", math.nan), s.step(0.0, 1e-3), s.call("fmi2Reset")]
    statuses += [s.init(), s.call("fmi2ExitInitializationMode"), s.step(0.0, 1e-3)]
    fresh = FMU(args["controller"], "fresh")
    after_init(fresh)
    fresh.step(0.0, 1e-3)
    names = ["tau.right", "tau.left", "sliding.v", "reference.x"]
    results["reset_matches_fresh"] = s.get(*names) == fresh.get(*names)
    return statuses

print(json.dumps(results))
'''

# the status of each call in each case, and a word the logged error must contain
EXPECTED = {
    "input_nan": ([0, 2], "pose.x"),
    "input_inf": ([0, 2], "tau.right"),
    "parameter_nan": ([0, 0, 2], "damped.k1"),
    "parameter_out_of_bounds": ([0, 0, 2], "robot.mass"),
    "parameter_bad_choice": ([0, 0, 2], "law"),
    "step_zero": ([2], "communicationStepSize"),
    "step_negative": ([2], "communicationStepSize"),
    "step_before_init": ([2], "fmi2DoStep is not allowed in state instantiated"),
    "wrong_time": ([0, 2], "currentCommunicationPoint = 0.5"),
    "fixed_parameter_after_init": ([0, 2], "damped.k1"),
    "set_an_output": ([0, 2], "tau.right"),
    "csv_file_missing_with_percent": ([0, 0, 2], "trajectory.file = 'no/such/100%%d%%s%%n.csv'"),
    "reset_after_error": ([0, 2, 0, 0, 0, 0], "pose.x"),
}


def test_bad_input_is_refused_with_a_logged_error_and_no_crash(fmu_paths, tmp_path):
    rc, stdout, stderr = run_host(BAD_INPUT, {"controller": str(fmu_paths["controller"]),
                                              "plant": str(fmu_paths["plant"])}, tmp_path)
    assert rc == 0, f"the host crashed (rc {rc}): {stderr}"
    results = json.loads(stdout)
    for name, (statuses, word) in EXPECTED.items():
        assert results[name]["status"] == statuses, (name, results[name])
        assert any(word in message for message in results[name]["errors"]), (name, results[name]["errors"])
    assert results["reset_matches_fresh"]


def test_instantiating_many_times_keeps_the_entry_script_alive(fmu_paths, unzipped):
    # pythonfmu 0.7.0 releases one reference to the script's globals per instantiation; the
    # slave gives it back (fmu_src/python/_slave_base.repay_pythonfmu_reference)
    Slave(fmu_paths["plant"], unzipped["plant"], "first").free()
    with zipfile.ZipFile(fmu_paths["plant"]) as archive:
        script = archive.read("resources/slavemodule.txt").decode()
    before = sys.getrefcount(vars(sys.modules[script]))
    for k in range(50):
        Slave(fmu_paths["plant"], unzipped["plant"], f"many{k}").free()
    # a decrease would free the dict after enough instances; +1 is a transient reference
    assert before <= sys.getrefcount(vars(sys.modules[script])) <= before + 1
