"""The native (C) runtime: equivalence with pythonfmu and the library, portability, statuses.

The FMU-level checks that hold for any runtime are tests/fmu/test_fmu.py's, run there on both runtimes;
what is native only (a C host without Python, building from sources/, the win64 exports,
fmi2Error statuses, sanitizers, memory) follows.
"""

import ctypes
import math
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description

from c_hosts import compile_host, host_arguments
from fmu_loops import Slave, fmpy_loop, library_loop, start_loop, times
from hostile_files import HOSTILE_CSV, STOPPING
from locations import HELPERS
from raw_fmi import DISCARD, ERROR, OK, RawFmu
from wmr_ismc import controller
from wmr_ismc.controller.parameters import LAW_GAINS
from wmr_ismc.cosim.config import scenario as scenarios
from wmr_ismc.cosim.engine import inprocess, master
from wmr_ismc.fmu_src import native_build

pytestmark = pytest.mark.fmu
FMI2_FUNCTIONS = [line.split()[-1].rstrip(";") for line in
                  (native_build.NATIVE / "include" / "fmi2Functions.h").read_text().splitlines()
                  if line.strip().startswith("FMI2_Export fmi2")]


@pytest.fixture(scope="module")
def native_unzipped(native_fmu_paths, tmp_path_factory):
    return {key: extract(str(native_fmu_paths[key]), unzipdir=str(tmp_path_factory.mktemp("n" + key)))
            for key in ("controller", "plant")}


def source_files(fmu):
    """The files of CoSimulation/SourceFiles in the FMU's modelDescription.xml."""
    import xml.etree.ElementTree as ET
    with zipfile.ZipFile(fmu) as archive:
        root = ET.fromstring(archive.read("modelDescription.xml"))
    return [f.get("name") for f in root.findall("CoSimulation/SourceFiles/File")]


def _rows(run):
    rows = []
    run(lambda t, values: rows.append((t,) + tuple(float(v) for v in values)))
    return np.array(rows)


# -- equivalence ----------------------------------------------------------------------------------

@pytest.mark.parametrize("name", scenarios.builtin_names())
def test_native_cosimulation_equals_pythonfmu_and_the_library(name, native_fmu_paths, fmu_paths):
    """Every recorded column, every row: native == pythonfmu bit for bit (same operations, same
    libm, and CPython's own hypot, % and ** spelled out in C); both differ from the in-process
    loop by rounding only, because the master's time t_k + h is not the loop's (k + 1) h."""
    full = scenarios.load(name)
    # the python FMUs cost 60 us a step; the short run keeps the full run's gains (the closed-form choice of a
    # scenario without gains follows the reference's bounds up to the stop time, which differ on a CSV path)
    short = full.replace(stop_time=min(full.stop_time, 8.0),
                         controller={name: full.controller[name] for name in LAW_GAINS[full.controller["law"]]})
    native = {k: native_fmu_paths[k] for k in ("controller", "plant")}
    python = {k: fmu_paths[k] for k in ("controller", "plant")}
    a = _rows(lambda cb: master.run(full, fmus=native, on_row=cb))
    c = _rows(lambda cb: inprocess.run(full, on_row=cb))
    b = _rows(lambda cb: master.run(short, fmus=python, on_row=cb))
    print(f"{name}: native vs in-process over {full.stop_time} s: max |diff| {np.abs(a - c).max():.3g}; "
          f"native vs pythonfmu over {short.stop_time} s: max |diff| {np.abs(a[:len(b)] - b).max():.3g}")
    assert a.shape == c.shape and np.abs(a - c).max() <= 1e-9
    assert np.array_equal(a[:len(b)], b)


# -- beside the checks that hold for any runtime (tests/fmu/test_fmu.py) ---------------------------------

def test_model_description_is_the_pythonfmu_one_and_lists_the_sources(native_fmu_paths, fmu_paths):
    native, python = (read_model_description(str(p["controller"])) for p in (native_fmu_paths, fmu_paths))
    variables = lambda md: [(v.name, v.valueReference, v.causality, v.variability, v.type, v.unit, v.start, v.min,
                             v.max, v.description) for v in md.modelVariables]
    assert variables(native) == variables(python)  # one generator for both runtimes
    for key, model in (("controller", "WMRController"), ("plant", "WMRPlant")):
        assert source_files(native_fmu_paths[key]) == list(native_build.source_files(model))


def test_instances_in_their_own_threads_are_independent(native_fmu_paths, native_unzipped):
    """No globals: four closed loops stepped at the same time from four threads (ctypes releases
    the GIL in every FMI call) give exactly what each gives alone."""
    import threading

    n, other = 1000, {"trajectory.kind": "figure-eight", "gain.c_v": 5.0}
    results = {}

    def loop(label, params):
        ctrl, robot = start_loop(native_fmu_paths, native_unzipped, "-" + label, controller_params=params)
        results[label] = fmpy_loop(ctrl, robot, times(n))
        ctrl.free(), robot.free()

    threads = [threading.Thread(target=loop, args=(f"t{i}", other if i % 2 else None)) for i in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert results["t0"] == results["t2"] == library_loop(n, jacobi=False)
    assert results["t1"] == results["t3"] == library_loop(n, jacobi=False, controller_params=other)


def test_build_is_reproducible(native_fmu_paths, tmp_path):
    from wmr_ismc.fmu_src.build import build

    again = build(tmp_path, runtime="native")
    for key in ("controller", "plant", "ssp"):
        assert Path(again[key]).read_bytes() == Path(native_fmu_paths[key]).read_bytes(), key


# -- portability --------------------------------------------------------------------------------------

@pytest.mark.parametrize("start", ("paper", "far"))  # far: the damped law from a start that gets a planned join
def test_plain_c_host_reproduces_the_python_master(start, native_fmu_paths, native_unzipped, tmp_path):
    for key, model in (("controller", "WMRController"), ("plant", "WMRPlant")):
        ldd = subprocess.run(["ldd", f"{native_unzipped[key]}/binaries/linux64/{model}.so"], capture_output=True,
                             text=True, check=True).stdout
        assert "python" not in ldd.lower(), ldd
    scenario = scenarios.load("paper-circle")
    if start == "far":
        scenario = scenario.replace(stop_time=20.0, controller={"law": "damped"},
                                    plant={"initial.x": -2.0, "initial.y": -2.5, "initial.theta": 2.5})
    args = host_arguments(scenario)
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "LD_PRELOAD"))}
    result = subprocess.run([str(compile_host(tmp_path)), native_unzipped["controller"], native_unzipped["plant"],
                             repr(scenario.stop_time), repr(scenario.step), *args],
                            capture_output=True, text=True, env=env, timeout=120)
    assert result.returncode == 0, result.stderr
    pose = [float(x) for x in result.stdout.split()[:3]]  # then the last torques
    rows = _rows(lambda cb: master.run(scenario, fmus={k: native_fmu_paths[k] for k in ("controller", "plant")},
                                       on_row=cb))
    python_pose = rows[-1, 1:4]
    print(f"C host final pose {pose}, Python master {list(python_pose)}")
    assert np.abs(np.array(pose) - python_pose).max() <= 1e-9
    if start == "far":  # the reference starts at the robot: the join; the robot ends on the path
        assert rows[0, 1 + inprocess.RECORDED.index("reference.x")] == -2.0
        assert rows[-1, 1 + inprocess.RECORDED.index("path.error")] < 0.01


OWN_PATH = scenarios.load("own-path").controller["trajectory.file"]  # the shipped CSV, an absolute path
# (model, parameters, inputs held over the steps); the controller's through the CSV fit (bspline.c)
REBUILT = {"plant": ("WMRPlant", {}, {"tau.right": 0.4, "tau.left": -0.2}),
           "controller": ("WMRController", {"law": "baseline", "trajectory.kind": "csv", "trajectory.file": OWN_PATH},
                          {"pose.x": 0.1, "pose.y": 0.2})}


@pytest.mark.parametrize("key", sorted(REBUILT))
def test_fmu_compiles_from_its_own_sources(key, native_fmu_paths, native_unzipped, tmp_path):
    model, params, inputs = REBUILT[key]
    sources = tmp_path / "sources"
    with zipfile.ZipFile(native_fmu_paths[key]) as archive:
        for name in archive.namelist():
            if name.startswith("sources/"):
                (sources / Path(name).name).parent.mkdir(exist_ok=True)
                (sources / Path(name).name).write_bytes(archive.read(name))
    unzipped = tmp_path / "rebuilt"
    shutil.copytree(native_unzipped[key], unzipped)
    binary = unzipped / "binaries" / "linux64" / f"{model}.so"
    binary.unlink()
    # only what the model description lists, no flags of ours beyond what C99 and a shared library need
    subprocess.run([native_build.c_compiler(), "-std=c99", "-shared", "-fPIC", "-ffp-contract=off", "-O2",
                    *source_files(native_fmu_paths[key]), "-o", str(binary), "-lm"], cwd=sources, check=True)
    rows = {}
    for label, directory in (("shipped", native_unzipped[key]), ("rebuilt", str(unzipped))):
        s = Slave(native_fmu_paths[key], directory, label)
        s.init(**params)
        s.set(**inputs)
        s.fmu.exitInitializationMode()
        rows["start"] = s.get(*s.outputs)
        for k in range(100):
            s.fmu.doStep(k * 1e-3, 1e-3)
        rows[label] = s.get(*s.outputs)
        s.free()
    assert rows["rebuilt"] == rows["shipped"] and rows["shipped"] != rows["start"]  # and it moved


def test_win64_dll_exports_every_fmi2_function(native_fmu_paths, tmp_path):
    if shutil.which(native_build.MINGW) is None or shutil.which("x86_64-w64-mingw32-objdump") is None:
        pytest.skip("no MinGW-w64 cross compiler (apt-get install gcc-mingw-w64-x86-64)")
    assert len(FMI2_FUNCTIONS) == 44
    for key, model in (("controller", "WMRController"), ("plant", "WMRPlant")):
        with zipfile.ZipFile(native_fmu_paths[key]) as archive:
            dll = tmp_path / f"{model}.dll"
            dll.write_bytes(archive.read(f"binaries/win64/{model}.dll"))
        table = subprocess.run(["x86_64-w64-mingw32-objdump", "-p", str(dll)], capture_output=True, text=True,
                               check=True).stdout
        exported = set(table.split("[Ordinal/Name Pointer] Table")[1].split()) if "Name Pointer" in table else set()
        missing = [f for f in FMI2_FUNCTIONS if f not in exported]
        assert not missing, f"{model}.dll does not export {missing}"
        assert "python" not in table.lower()


# -- statuses -----------------------------------------------------------------------------------------

def Raw(paths, unzipped, key, logging_on=True):
    """One native instance through the raw FMI functions: statuses and logged messages."""
    return RawFmu(paths[key], unzipped[key], logging_on)


def test_bad_calls_are_fmi2_error_naming_the_variable(native_fmu_paths, native_unzipped):
    cases = [
        ("plant", lambda r: r.set_real("tau.right", float("nan")), "tau.right"),
        ("plant", lambda r: r.set_real("solver.max_step", 2.0), "solver.max_step"),
        ("plant", lambda r: r.set_real("pose.x", 1.0), "pose.x is an output"),
        ("controller", lambda r: r.set_string("law", "pid"), "law"),
        ("controller", lambda r: r.set_real("damped.k1", 0.0), "damped.k1"),
        ("plant", lambda r: r.step(0.0, 1e-3), "before fmi2ExitInitializationMode"),
        ("plant", lambda r: (r.init(), r("fmi2Terminate"), r.step(0.0, 1e-3))[-1], "after fmi2Terminate"),
        ("plant", lambda r: (r.init(), r.step(0.5, 1e-3))[-1], "does not match"),
        ("plant", lambda r: (r.init(), r.set_real("robot.mass", 5.0))[-1], "robot.mass is fixed"),
        ("controller", lambda r: (r.set_real("trajectory.rate", 0.0), r.init())[-1], "trajectory.rate"),
    ]
    for key, call, reason in cases:
        r = Raw(native_fmu_paths, native_unzipped, key)
        assert call(r) == ERROR, reason
        errors = [m for status, category, m in r.messages if status == ERROR and category == "logStatusError"]
        assert any(reason in m for m in errors), (reason, r.messages)
        assert r.step(0.0, 1e-3) == ERROR  # latched until fmi2Reset
        assert r("fmi2Reset") == OK and r.init() == OK and r.step(0.0, 1e-3) == OK
        r.free()


def test_a_step_the_model_cannot_take_is_discarded(native_fmu_paths, native_unzipped):
    r = Raw(native_fmu_paths, native_unzipped, "plant")
    assert r.init() == OK and r.step(0.0, 2e3) == DISCARD  # 2e6 RK4 substeps
    assert any(status == DISCARD and "substeps" in m for status, _, m in r.messages)
    # FMI's stepFailed: fmi2Terminate allowed; another step is a call in the wrong state
    assert r("fmi2Terminate") == OK
    assert r("fmi2Reset") == OK and r.init() == OK and r.step(0.0, 2e3) == DISCARD
    assert r.step(0.0, 1e-3) == ERROR and any("after a discarded step" in m for _, _, m in r.messages)
    r.free()


def test_text_that_is_not_utf8_is_refused(native_fmu_paths, native_unzipped):
    from fmpy.fmi2 import fmi2String, fmi2ValueReference
    r = Raw(native_fmu_paths, native_unzipped, "controller")
    bad = (fmi2String * 1)(b"path-\xff\xfe.csv")
    assert r("fmi2SetString", (fmi2ValueReference * 1)(r.vr["trajectory.file"]), ctypes.c_size_t(1), bad) == ERROR
    assert any("trajectory.file" in m and "UTF-8" in m for _, _, m in r.messages)
    r.free()


def test_logging_honours_logging_on_and_the_categories(native_fmu_paths, native_unzipped):
    from fmpy.fmi2 import fmi2String
    quiet = Raw(native_fmu_paths, native_unzipped, "plant", logging_on=False)
    assert quiet.set_real("tau.left", float("inf")) == ERROR and quiet.messages == []
    quiet.free()
    r = Raw(native_fmu_paths, native_unzipped, "plant")
    only = (fmi2String * 1)(b"logStatusDiscard")
    assert r("fmi2SetDebugLogging", 1, ctypes.c_size_t(1), only) == OK
    assert r.set_real("tau.left", float("inf")) == ERROR and r.messages == []  # errors deselected
    assert r("fmi2SetDebugLogging", 1, ctypes.c_size_t(1), (fmi2String * 1)(b"noSuchCategory")) == ERROR
    r.free()


# refused by the reader, Sampled and bspline.fit with the library's message word for word (not the
# reader's limits of the C runtime, and not the times of the library's repr)
SAME_MESSAGE = tuple(sorted(set(HOSTILE_CSV) - {"long line", "non-monotone", "tiny time scale",
                                                "span beyond the largest double"}))


def _library_refusal(path, time_scale):
    from wmr_ismc.controller import trajectories
    with pytest.raises(ValueError) as refused:
        trajectories.read_csv(str(path), time_scale)
    return str(refused.value)


@pytest.mark.parametrize("case", sorted(HOSTILE_CSV))
def test_hostile_trajectory_files_are_an_error_naming_the_line(case, native_fmu_paths, native_unzipped, tmp_path):
    """fmi2Error naming the file and the problem; the trajectory's and the fit's refusals in the library's words."""
    data, reason, time_scale = HOSTILE_CSV[case]
    path = tmp_path / "hostile.csv"
    path.write_bytes(data)
    r = Raw(native_fmu_paths, native_unzipped, "controller")
    assert r.set_string("trajectory.kind", "csv") == OK and r.set_string("trajectory.file", str(path)) == OK
    assert r.set_real("trajectory.fit_time_scale", time_scale) == OK
    assert r.init() == ERROR
    errors = [m for status, _, m in r.messages if status == ERROR]
    assert any(reason in m for m in errors), r.messages
    if case in SAME_MESSAGE:
        library = _library_refusal(path, time_scale)
        assert any(m.endswith(library) for m in errors), (library, errors)
    r.free()
@pytest.mark.parametrize("law", controller.parameters.LAWS)
def test_csv_trajectory_matches_the_library(law, native_fmu_paths, fmu_paths, tmp_path):
    """A CSV path (0.25 s samples, knots 1.3 s apart) in closed loop under each law: native == pythonfmu
    bit for bit, both == the in-process loop to rounding (the master's time is t_k + h)."""
    path = tmp_path / "wiggle.csv"
    ts = np.arange(0.0, 12.01, 0.25)
    path.write_text("t,x,y\n" + "".join(f"{float(t)!r},{float(2 * np.cos(0.3 * t))!r},{float(np.sin(0.3 * t) + 0.1 * np.sin(t))!r}\n"
                                        for t in ts))
    scenario = scenarios.load("paper-circle").replace(stop_time=10.0, controller={
        "law": law, "trajectory.kind": "csv", "trajectory.file": str(path), "trajectory.fit_time_scale": 1.3})
    a = _rows(lambda cb: master.run(scenario, fmus={k: native_fmu_paths[k] for k in ("controller", "plant")},
                                    on_row=cb))
    b = _rows(lambda cb: inprocess.run(scenario, on_row=cb))
    c = _rows(lambda cb: master.run(scenario.replace(stop_time=4.0), on_row=cb,
                                    fmus={k: fmu_paths[k] for k in ("controller", "plant")}))
    print(f"csv trajectory, law {law}: native vs in-process max |diff| {np.abs(a - b).max():.3g}, "
          f"native vs pythonfmu over 4 s {np.abs(a[:len(c)] - c).max():.3g}")
    assert a.shape == b.shape and np.abs(a - b).max() <= 1e-9
    assert np.array_equal(a[:len(c)], c)


def _path(t):
    """The shipped own-path example's curve (cosim/scenarios/own-path.csv) and its velocity."""
    x, y = 0.4 * t + 0.5 * np.sin(0.3 * t), np.sin(0.15 * t) + 0.3 * np.sin(0.4 * t + 1.0)
    dx, dy = 0.4 + 0.15 * np.cos(0.3 * t), 0.15 * np.cos(0.15 * t) + 0.12 * np.cos(0.4 * t + 1.0)
    return x, y, dx, dy


# (sample times, time scale, noise): 10 Hz, 100 Hz, 1 kHz, irregular with 1 mm noise; 25 s / 2 s = 12.5
# knot intervals rounds half to even (12), 25 s / 1.4 s = 17.86 to 18
FIT_CASES = {
    "10 Hz": (np.arange(251) / 10.0, 2.0, 0.0),
    "100 Hz": (np.arange(2501) / 100.0, 1.4, 0.0),
    "1 kHz": (np.arange(25001) / 1000.0, 2.0, 0.0),
    "irregular, noisy": (np.concatenate([[0.0], np.sort(np.random.default_rng(5).uniform(0.0, 25.0, 700)), [25.0]]),
                         2.0, 1e-3),
}


def _open_loop(native_fmu_paths, native_unzipped, params, t_end, name):
    """The controller FMU alone and the library's controller at the same samples, open loop, stepped by a step
    that divides no knot spacing (the samples fall everywhere in the intervals): (native, library, times) of
    reference.* (x_d, y_d; theta_d and v_d from x', y'; w_d from x'', y'') and, with the baseline law, tau.*
    (which hold v_d' and w_d', so the third derivatives)."""
    pose = {"pose.x": 0.1, "pose.y": -0.2, "pose.theta": 0.3, "velocity.v": 0.2, "velocity.w": -0.1}
    names = ("reference.x", "reference.y", "reference.theta", "reference.v", "reference.w", "tau.right", "tau.left")
    fmu = Slave(native_fmu_paths["controller"], native_unzipped["controller"], name)
    fmu.init(**params)
    fmu.set(**pose)
    fmu.fmu.exitInitializationMode()
    library = controller.make_controller(params)
    step, t = 0.0173, 0.0
    native, python, times = [], [], []
    while True:
        native.append(fmu.get(*names))
        library.sample(t, *pose.values())
        python.append([library.xd, library.yd, library.thd, library.vd, library.wd, library.tau_r, library.tau_l])
        times.append(t)
        if t + step > t_end:
            break
        fmu.fmu.doStep(t, step)
        t += step
    fmu.free()
    return np.array(native), np.array(python), np.array(times)


@pytest.mark.parametrize("case", sorted(FIT_CASES))
def test_the_c_fit_gives_the_library_reference_bit_for_bit(case, native_fmu_paths, native_unzipped, tmp_path):
    """The C fit and the library's of one file: the controller FMU's reference equals the library controller's."""
    ts, time_scale, noise = FIT_CASES[case]
    x, y, _, _ = _path(ts)
    rng = np.random.default_rng(11)
    x, y = x + noise * rng.standard_normal(len(ts)), y + noise * rng.standard_normal(len(ts))
    path = tmp_path / "path.csv"
    path.write_text("t,x,y\n" + "".join(f"{float(a)!r},{float(b)!r},{float(c)!r}\n" for a, b, c in zip(ts, x, y)))
    params = {"law": "baseline", "trajectory.kind": "csv", "trajectory.file": str(path),
              "trajectory.fit_time_scale": time_scale}
    native, python, times = _open_loop(native_fmu_paths, native_unzipped, params, ts[-1], "fit-" + case)
    exact = _path(times)
    speed_error = np.abs(native[:, 3] - np.hypot(exact[2], exact[3])).max()
    print(f"{case}: {len(native)} samples, native vs library max |diff| {np.abs(native - python).max():.3g}, "
          f"|v_d - exact| <= {speed_error:.3g} m/s")
    assert np.array_equal(native, python)
    assert speed_error < 5e-3  # and it is the path: a check of what both fitted, independent of the code


@pytest.mark.parametrize("case", sorted(STOPPING))
def test_the_c_twin_stops_as_the_library_does(case, native_fmu_paths, native_unzipped, tmp_path):
    """Stops found in the samples, the parts fitted between them, the headings held and turned, the memory
    of the last heading: the controller FMU's reference through stops equals the library controller's."""
    text, time_scale, radius = STOPPING[case]
    if text is None:
        ts, xs, ys = np.loadtxt(OWN_PATH.replace("own-path", "rest-to-rest"), delimiter=",", skiprows=1).T
        rng = np.random.default_rng(7)
        xs, ys = xs + 1e-3 * rng.standard_normal(len(ts)), ys + 1e-3 * rng.standard_normal(len(ts))
        text = "".join(f"{float(a)!r},{float(b)!r},{float(c)!r}\n" for a, b, c in zip(ts, xs, ys)).encode()
    path = tmp_path / "stops.csv"
    path.write_bytes(text)
    params = {"law": "baseline", "trajectory.kind": "csv", "trajectory.file": str(path),
              "trajectory.fit_time_scale": time_scale, "trajectory.stop_radius": radius}
    t_end = controller.trajectories.from_parameters(controller.parameters.resolve(params)).t_end
    native, python, times = _open_loop(native_fmu_paths, native_unzipped, params, t_end, "stops-" + case)
    stopped = native[:, 3] < controller.trajectories.STOPPED_SPEED
    print(f"{case}: {len(native)} samples, {stopped.sum()} of them stopped, turning at up to "
          f"{np.abs(native[stopped, 4]).max():.3g} rad/s")
    assert stopped.sum() > 100  # the case has stops
    if case == "turns back":  # and it stands where it creeps backwards
        assert np.any((native[:, 3] == 0.0) & (times > 3.0) & (times < 7.0))
    assert np.array_equal(native, python)


def test_a_turn_on_the_spot_under_the_torque_limit_is_the_same_in_both_runtimes(native_fmu_paths, fmu_paths, tmp_path):
    """Half a turn in a 2 s stop saturates the actuators at rest, where the default law keeps the common mode
    (linear-first allocation): closed loop, native == pythonfmu bit for bit, both == the in-process loop."""
    path = tmp_path / "back.csv"
    path.write_bytes(STOPPING["there and back"][0])
    sc = scenarios.load("rest-to-rest").replace(stop_time=9.0, controller={
        "trajectory.file": str(path), "trajectory.fit_time_scale": 0.7}, plant={"initial.y": 0.0})
    runs = {runtime: _rows(lambda cb: master.run(sc, fmus={k: fmus[k] for k in ("controller", "plant")}, on_row=cb))
            for runtime, fmus in (("native", native_fmu_paths), ("python", fmu_paths))}
    in_process = _rows(lambda cb: inprocess.run(sc, on_row=cb))
    data = {n: runs["native"][:, i] for i, n in enumerate(("time",) + inprocess.RECORDED)}
    at_rest = (data["time"] > 5.2) & (data["time"] < 6.8)
    assert data["saturated"][at_rest].any() and np.all(data["reference.v"][at_rest] == 0.0)
    assert np.array_equal(runs["native"], runs["python"])
    assert np.abs(runs["native"] - in_process).max() <= 1e-9


@pytest.mark.parametrize("name", ("paper-circle", "figure-eight", "line", "own-path"))
def test_the_start_up_lead_is_the_same_in_both_runtimes(name, native_fmu_paths, fmu_paths):
    """A start 1.2 m ahead of the path's first point, 0.3 m to its left, facing back (the planned join off: the
    damped law reads the path ahead, merging within 3 lead): native == pythonfmu bit for bit over 8 s, both == the in-process loop to
    rounding; the read-ahead starts at rest at t = 0."""
    full = scenarios.load(name)
    gains = {name: full.controller[name] for name in LAW_GAINS["damped"]}
    sc = full.replace(stop_time=8.0, controller={"law": "damped", "start.join_max": 0.0, **gains})
    path = controller.trajectories.from_parameters(controller.parameters.resolve(sc.controller))
    xd, yd, thd = path.sample(0.0)[:3]
    start = (xd + 1.2 * math.cos(thd) - 0.3 * math.sin(thd), yd + 1.2 * math.sin(thd) + 0.3 * math.cos(thd),
             thd + math.pi)
    sc = sc.replace(plant={"initial.x": start[0], "initial.y": start[1], "initial.theta": start[2]})
    runs = {runtime: _rows(lambda cb: master.run(sc, fmus={k: fmus[k] for k in ("controller", "plant")}, on_row=cb))
            for runtime, fmus in (("native", native_fmu_paths), ("python", fmu_paths))}
    in_process = _rows(lambda cb: inprocess.run(sc, on_row=cb))
    lead = controller.lead.start_lead(path, 0.0, *start, sc.controller["start.lead_max"])
    assert lead >= 1.0
    reference_v = runs["native"][0, 1 + inprocess.RECORDED.index("reference.v")]
    assert reference_v == pytest.approx(0.0, abs=1e-12)  # read ahead by 3 lead >= 3 s: it starts at rest
    assert np.array_equal(runs["native"], runs["python"])
    assert np.abs(runs["native"] - in_process).max() <= 1e-9


@pytest.mark.parametrize("name, ahead, right", [(name, 2.0, 2.0) for name in ("paper-circle", "figure-eight", "line",
                                                                               "own-path")]
                         + [("paper-circle", 0.0, 0.5)])
def test_the_planned_join_is_the_same_in_both_runtimes(name, ahead, right, native_fmu_paths, fmu_paths):
    """A start ahead of the path's first point and to its right, facing against the path (the damped law plans a
    join in time, from far and from near): native == pythonfmu bit for bit over 8 s, both == the in-process loop to
    rounding; the law tracks the join, path.* is the path."""
    full = scenarios.load(name)
    gains = {name: full.controller[name] for name in LAW_GAINS["damped"]}
    sc = full.replace(stop_time=8.0, controller={"law": "damped", **gains})
    p = controller.parameters.resolve(sc.controller)
    path = controller.trajectories.from_parameters(p)
    xd, yd, thd = path.sample(0.0)[:3]
    start = (xd + ahead * math.cos(thd) + right * math.sin(thd), yd + ahead * math.sin(thd) - right * math.cos(thd),
             thd + math.pi)
    sc = sc.replace(plant={"initial.x": start[0], "initial.y": start[1], "initial.theta": start[2]})
    plan = controller.join.plan(path, 0.0, *start, 0.0, 0.0, p["start.join_max"],
                                controller.nominal_model.NominalModel.from_parameters(p), sc.plant["limit.tau_max"],
                                p["limit.v_max"])
    assert controller.join.duration(plan) > 0.0
    runs = {runtime: _rows(lambda cb: master.run(sc, fmus={k: fmus[k] for k in ("controller", "plant")}, on_row=cb))
            for runtime, fmus in (("native", native_fmu_paths), ("python", fmu_paths))}
    in_process = _rows(lambda cb: inprocess.run(sc, on_row=cb))
    column = {n: runs["native"][:, 1 + inprocess.RECORDED.index(n)] for n in ("reference.x", "path.x", "path.error")}
    assert column["reference.x"][0] == pytest.approx(start[0], abs=1e-12) and column["path.x"][0] == xd
    assert column["path.error"][0] == pytest.approx(math.hypot(ahead, right))
    assert np.array_equal(runs["native"], runs["python"])
    assert np.abs(runs["native"] - in_process).max() <= 1e-9


def test_a_header_is_read_by_both_runtimes_and_the_path_tracked_as_it_names_it(native_fmu_paths, fmu_paths, tmp_path):
    """The issue's file: the header 'time,y,x' and x = 0.5 t; through the native and the pythonfmu FMUs, reference.x
    is the x column and the robot follows it."""
    path = tmp_path / "swapped.csv"
    path.write_text("time,y,x\n" + "".join(f"{t / 10},{0.3 * math.sin(t / 40)},{0.5 * t / 10}\n" for t in range(301)))
    sc = scenarios.load("line").replace(stop_time=4.0, controller={  # no join: the reference is the path as read
        "trajectory.kind": "csv", "trajectory.file": str(path), "trajectory.fit_time_scale": 1.0, "start.join_max": 0.0})
    runs = {}
    for runtime, fmus in (("native", native_fmu_paths), ("python", fmu_paths)):
        runs[runtime] = _rows(lambda cb: master.run(sc, fmus={k: fmus[k] for k in ("controller", "plant")}, on_row=cb))
    assert np.array_equal(runs["native"], runs["python"])
    names = ("time",) + inprocess.RECORDED
    data = {n: runs["native"][:, i] for i, n in enumerate(names)}
    assert data["reference.x"] == pytest.approx(0.5 * data["time"], abs=1e-4)
    assert data["reference.y"] == pytest.approx(0.3 * np.sin(data["time"] / 4), abs=1e-4)
    assert data["reference.v"] == pytest.approx(np.hypot(0.5, 0.075 * np.cos(data["time"] / 4)), abs=1e-3)
    assert data["pose.x"][-1] > 1.5  # the robot went along x, as the header says


def test_a_path_that_ends_at_the_stop_time_runs_to_it_in_both_runtimes(native_fmu_paths, fmu_paths, tmp_path):
    """The last row of the file at the stop time, 1 ms steps: the last step samples at
    4001 * 0.001 + 0.001 = 4.002000000000001 s, a rounding past the path that reads its last row (both
    runtimes, the controller's own reference and WMRReference's), where the robot still moves along it."""
    assert 4001 * 0.001 + 0.001 > 4.002  # the rounding this test is about
    path = tmp_path / "ends.csv"
    path.write_text("t,x,y\n" + "".join(f"{t},{0.5 * t},{0.3 * math.sin(t / 4)}\n"
                                        for t in [k / 10 for k in range(41)] + [4.002]))
    sc = scenarios.load("line").replace(stop_time=4.002, step=0.001, controller={  # no join, as with WMRReference
        "trajectory.kind": "csv", "trajectory.file": str(path), "trajectory.fit_time_scale": 1.0, "start.join_max": 0.0})
    runs = {}
    for runtime, fmus in (("native", native_fmu_paths), ("python", fmu_paths)):
        for models in (("controller", "plant"), ("controller", "plant", "reference")):
            runs[runtime, len(models)] = _rows(lambda cb: master.run(sc, fmus={k: fmus[k] for k in models}, on_row=cb))
    first = runs["native", 2]
    for run in runs.values():
        assert np.array_equal(run, first)
    data = {n: first[:, i] for i, n in enumerate(("time",) + inprocess.RECORDED)}
    assert data["time"][-1] == 4.002
    assert data["reference.x"][-1] == pytest.approx(0.5 * 4.002, abs=1e-4)  # the path's last row
    assert data["reference.v"][-1] > 0.4


# -- sanitizers and memory --------------------------------------------------------------------------

@pytest.fixture(scope="module")
def sanitized_fmus(tmp_path_factory):
    """Both native FMUs built with AddressSanitizer and UndefinedBehaviorSanitizer (linux64)."""
    if native_build.sanitizer_environment() is None:
        pytest.skip("the compiler has no AddressSanitizer runtime")
    out = tmp_path_factory.mktemp("asan")
    return {model: native_build.build_fmu(model, out, extra_cflags=native_build.SANITIZER_FLAGS)
            for model in ("WMRController", "WMRPlant")}


SANITIZER_REPORTS = native_build.SANITIZER_REPORTS


def sanitizer_env():
    return native_build.sanitizer_environment()


@pytest.mark.parametrize("model", ("WMRController", "WMRPlant"))
def test_fuzzer_under_sanitizers_finds_nothing(model, sanitized_fmus, tmp_path):
    report = tmp_path / "report.json"
    result = subprocess.run([sys.executable, str(HELPERS / "fuzz_driver.py"), str(sanitized_fmus[model]), "--seed", "3",
                             "--examples", "150", "--report", str(report)], capture_output=True, text=True,
                            env=sanitizer_env(), timeout=600)
    found = [line for line in result.stderr.splitlines() if any(s in line for s in SANITIZER_REPORTS)]
    assert not found, "\n".join(found[:20])
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]


HOSTILE_UNDER_SANITIZERS = r"""
import ctypes, sys
sys.path.insert(0, sys.argv[1])
from hostile_files import HOSTILE_CSV, STOPPING
from raw_fmi import RawFmu
from fmpy import extract
paths = {"controller": sys.argv[2]}
unzipped = {"controller": extract(sys.argv[2])}
for i, (data, reason, time_scale) in enumerate(HOSTILE_CSV.values()):
    path = f"{sys.argv[3]}/{i}.csv"
    open(path, "wb").write(data)
    r = RawFmu(paths["controller"], unzipped["controller"], True)
    r.set_string("trajectory.kind", "csv"); r.set_string("trajectory.file", path)
    r.set_real("trajectory.fit_time_scale", time_scale)
    assert r.init() == 3 and any(reason in m for _, _, m in r.messages), (reason, r.messages[-1:])
    r.free()
for i, (data, time_scale, radius) in enumerate(STOPPING.values()):  # through stops, to the end
    if data is None:
        continue
    path = f"{sys.argv[3]}/stops{i}.csv"
    open(path, "wb").write(data)
    r = RawFmu(paths["controller"], unzipped["controller"], True)
    r.set_string("trajectory.kind", "csv"); r.set_string("trajectory.file", path)
    r.set_real("trajectory.fit_time_scale", time_scale); r.set_real("trajectory.stop_radius", radius)
    assert r.init() == 0 and all(r.step(k * 0.01, 0.01) == 0 for k in range(500)), r.messages[-1:]
    r.free()
big = f"{sys.argv[3]}/big.csv"
with open(big, "w") as f:  # the most samples the reader takes: fitted (500,000 knot intervals) and stepped
    f.write("t,x,y\n")
    for k in range(1_000_000):
        f.write(f"{k},{k},0\n")
r = RawFmu(paths["controller"], unzipped["controller"], True)
r.set_string("law", "baseline"); r.set_string("trajectory.kind", "csv"); r.set_string("trajectory.file", big)
assert r.init() == 0 and all(r.step(k * 0.25, 0.25) == 0 for k in range(100)), r.messages[-1:]  # within step.max
r.free()
with open(big, "a") as f:  # one more than the reader takes
    f.write("1000000,1000000,0\n")
r = RawFmu(paths["controller"], unzipped["controller"], True)
r.set_string("trajectory.kind", "csv"); r.set_string("trajectory.file", big)
assert r.init() == 3 and any("more than 1000000 samples" in m for _, _, m in r.messages), r.messages[-1:]
r.free()
print("ok")
"""


def test_hostile_csv_files_under_sanitizers(sanitized_fmus, tmp_path):
    result = subprocess.run([sys.executable, "-c", HOSTILE_UNDER_SANITIZERS, str(HELPERS),
                             str(sanitized_fmus["WMRController"]), str(tmp_path)], capture_output=True, text=True,
                            env=sanitizer_env(), timeout=300)
    found = [line for line in result.stderr.splitlines() if any(s in line for s in SANITIZER_REPORTS)]
    assert not found and result.stdout.strip() == "ok", result.stderr[-3000:]


def _rss_kib():
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("VmRSS:"))


def test_instantiate_free_cycles_do_not_grow_memory(native_fmu_paths, native_unzipped):
    raws = {key: Raw(native_fmu_paths, native_unzipped, key, logging_on=False) for key in ("controller", "plant")}
    guids = {key: read_model_description(str(native_fmu_paths[key])).guid.encode() for key in raws}

    def cycles(n):
        for _ in range(n):
            for key, r in raws.items():
                r.c = r.fn["fmi2Instantiate"](b"cycle", 1, guids[key], b"", ctypes.byref(r.callbacks), 0, 0)
                assert r.init() == OK and r.step(0.0, 1e-3) == OK
                state = ctypes.c_void_p()
                assert r("fmi2GetFMUstate", ctypes.byref(state)) == OK
                assert r("fmi2FreeFMUstate", ctypes.byref(state)) == OK
                r.free()

    for r in raws.values():
        r.free()
    cycles(50)  # warm up the allocator
    before = _rss_kib()
    cycles(1000)
    grown = (_rss_kib() - before) / 1024
    print(f"1000 instantiate/init/step/state/free cycles per FMU: RSS grew {grown:.2f} MB")
    assert grown < 5.0


def test_every_call_the_fmi_state_machine_forbids_is_refused_and_logged(native_fmu_paths, tmp_path):
    """tests/helpers/state_table.py tries every (state, call) pair: what FMI 2.0 forbids is fmi2Error with
    a logged reason; what it allows and the FMU provides is fmi2OK (status inquiries: fmi2Discard
    for the statuses that do not exist here; derivatives: fmi2Error, not provided)."""
    from fmi2_states import ALLOWED_IN, REACHABLE
    from state_table import run_in_subprocess as state_table

    inquiries = ("fmi2GetStatus", "fmi2GetIntegerStatus", "fmi2GetBooleanStatus", "fmi2GetStringStatus")
    not_provided = ("fmi2GetDirectionalDerivative", "fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives")
    for key in ("controller", "plant"):
        table = state_table(native_fmu_paths[key], tmp_path)
        assert table["runtime"] == "native"
        rows = {(r["state"], r["call"]): r for r in table["rows"]}
        assert set(rows) == {(state, call) for state in REACHABLE for call in ALLOWED_IN}
        for (state, call), row in rows.items():
            if not row["allowed"] or call in not_provided:
                assert row["status"] == "error" and row["errors"], (key, row)
            elif call in inquiries and row["status"] == "discard":
                continue
            elif state == "stepFailed":
                # the table reaches stepFailed by a doStep with bad arguments, which is fmi2Error
                # here (pythonfmu: fmi2Discard): the native instance is in FMI's error state
                assert row["status"] in ("ok", "error"), (key, row)
            else:
                assert row["status"] == "ok" and not row["errors"], (key, row)
