"""FMI 3.0 native FMUs and the Model Exchange plant.

FMI 3.0 co-simulation against FMI 2.0 (the same model code behind another glue: bit for bit),
the standard's checks (fmpy's validation, the calling sequence, own sources), a plain C host
without Python, and the Model Exchange plant integrated by fmpy's CVode and by a C host against
the co-simulation plant's RK4.
"""

import ctypes
import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import (FMU3Slave, fmi3ClockUpdateCallback, fmi3IntermediateUpdateCallback, fmi3LockPreemptionCallback,
                        fmi3LogMessageCallback, fmi3UnlockPreemptionCallback)
from fmpy.validation import validate_fmu

from wmr_ismc.cosim.config import scenario as scenarios
from wmr_ismc.cosim.engine import inprocess, master
from wmr_ismc.cosim.records import csv_file, metrics
from wmr_ismc.fmu_src import native_build

from c_hosts import host_arguments
from locations import HELPERS, ROOT

pytestmark = pytest.mark.fmu
KEYS = ("controller", "plant")  # the pair of the built-in scenarios
MODELS = {"controller": "WMRController", "plant": "WMRPlant", "reference": "WMRReference"}  # every native FMU


def _rows(fmus, scenario):
    rows = []
    master.run(scenario, fmus={k: fmus[k] for k in KEYS}, on_row=lambda t, v: rows.append((t, *map(float, v))))
    return np.array(rows)


@pytest.fixture(scope="module")
def unzipped3(native_fmi3_paths, tmp_path_factory):
    return {key: extract(str(native_fmi3_paths[key]), unzipdir=str(tmp_path_factory.mktemp("u3" + key)))
            for key in MODELS}


# -- co-simulation: FMI 3.0 equals FMI 2.0 --------------------------------------------------------

@pytest.mark.parametrize("name", scenarios.builtin_names())
def test_fmi3_cosimulation_equals_fmi2_bit_for_bit(name, native_fmu_paths, native_fmi3_paths):
    """Every recorded column, every row of every built-in scenario, through the master."""
    scenario = scenarios.load(name)
    fmi2, fmi3 = _rows(native_fmu_paths, scenario), _rows(native_fmi3_paths, scenario)
    assert fmi3.shape == (scenario.steps // scenario.record_every + 1, 1 + len(inprocess.RECORDED))
    assert np.array_equal(fmi2, fmi3)


def test_three_fmi3_fmus_equal_three_fmi2_fmus(native_fmu_paths, native_fmi3_paths):
    """The reference FMU feeding the controller (wmr-cosim run --reference fmu): FMI 3.0 == FMI 2.0."""
    scenario = scenarios.load("figure-eight").replace(stop_time=10.0)
    runs = []
    for paths in (native_fmu_paths, native_fmi3_paths):
        rows = []
        master.run(scenario, fmus={k: paths[k] for k in MODELS}, on_row=lambda t, v: rows.append((t, *map(float, v))))
        runs.append(np.array(rows))
    assert runs[0].shape == (scenario.steps // scenario.record_every + 1, 1 + len(inprocess.RECORDED))
    assert np.array_equal(*runs)


def test_every_fmi3_fmu_validates_and_is_what_it_says(native_fmi3_paths, native_fmu_paths):
    for key in MODELS:
        assert validate_fmu(str(native_fmi3_paths[key])) == [], key
        md3, md2 = (read_model_description(str(p[key])) for p in (native_fmi3_paths, native_fmu_paths))
        assert md3.fmiVersion == "3.0" and (md3.modelExchange is not None) == (key == "plant")
        # the same names, value references, units, bounds and starts as FMI 2.0; time is FMI 3.0's own
        same = [(v.name, v.valueReference, v.causality, v.unit, v.min, v.max, v.start) for v in md2.modelVariables]
        assert [(v.name, v.valueReference, v.causality, v.unit, v.min, v.max, v.start)
                for v in md3.modelVariables if v.causality != "independent"] == same
        # each variable of FMI 3.0's type for FMI 2.0's: Real as Float64, Integer as Int32
        assert [v.type for v in md3.modelVariables if v.causality != "independent"] == \
            [{"Real": "Float64", "Integer": "Int32"}.get(v.type, v.type) for v in md2.modelVariables]
    assert validate_fmu(str(native_fmu_paths["plant"])) == []  # FMI 2.0, now Model Exchange too


class Fmi3:
    """One FMI 3.0 instance through fmpy, with its log."""

    def __init__(self, path, unzipped, name="i"):
        md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.outputs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Float64"]
        self.messages = []
        self.fmu = FMU3Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate(loggingOn=True, logMessage=lambda env, status, category, text:
                             self.messages.append((status, text.decode())))

    def init(self, **parameters):
        for name, value in parameters.items():
            self.fmu.setFloat64([self.vr[name]], [value])
        self.fmu.enterInitializationMode(startTime=0.0)
        self.fmu.exitInitializationMode()

    def run(self, n, h=1e-3, start=0):
        rows = []
        for k in range(start, start + n):
            self.fmu.doStep(k * h, h)
            rows.append(tuple(self.fmu.getFloat64(self.outputs)))
        return rows


def test_fmi3_state_get_set_and_serialize_are_bit_identical(native_fmi3_paths, unzipped3):
    for key, parameters in (("controller", {"damped.k1": 1.1}), ("plant", {"robot.mass": 12.0})):
        a = Fmi3(native_fmi3_paths[key], unzipped3[key])
        a.init(**parameters)
        if key == "plant":
            a.fmu.setFloat64([a.vr["tau.right"], a.vr["tau.left"]], [0.9, -0.3])  # saturated
        a.run(300)
        state = a.fmu.getFMUState()
        blob = a.fmu.serializeFMUState(state)
        reference = a.run(200, start=300)
        a.fmu.setFMUState(state)
        assert a.run(200, start=300) == reference
        fresh = Fmi3(native_fmi3_paths[key], unzipped3[key], "fresh")  # default parameters: rebuilt on restore
        restored = fresh.fmu.deserializeFMUState(blob)
        fresh.fmu.setFMUState(restored)
        assert bytes(fresh.fmu.serializeFMUState(fresh.fmu.getFMUState())) == bytes(blob)
        assert fresh.run(200, start=300) == reference
        for s in (a, fresh):
            s.fmu.freeInstance()


def test_a_discarded_fmi3_step_leaves_the_fmu_as_before(native_fmi3_paths, unzipped3):
    """FMI 3.0 has no stepFailed: after fmi3Discard the FMU is in Step Mode as before the call."""
    a = Fmi3(native_fmi3_paths["plant"], unzipped3["plant"])
    a.init()
    a.run(10)
    before = a.fmu.serializeFMUState(a.fmu.getFMUState())
    status = a.fmu._functions["fmi3DoStep"](a.fmu.component, 0.01, 2e3, True, *(ctypes.byref(ctypes.c_bool()),) * 3,
                                            ctypes.byref(ctypes.c_double()))
    assert status == 2 and any("substeps" in m and "as before the call" in m for s, m in a.messages if s == 2)
    assert bytes(a.fmu.serializeFMUState(a.fmu.getFMUState())) == bytes(before)
    assert a.run(5, start=10)  # and it steps on


def test_instantiation_refused_with_a_logged_reason(native_fmi3_paths, unzipped3):
    """The controller has no Model Exchange, neither FMU Scheduled Execution or Event Mode: NULL and why."""
    md = read_model_description(str(native_fmi3_paths["controller"]))
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=unzipped3["controller"], modelIdentifier="WMRController")
    said = []
    logger = fmi3LogMessageCallback(lambda env, status, category, text: said.append((status, text.decode())))
    args = (b"x", md.guid.encode(), b"", False, True)
    assert not fmu._functions["fmi3InstantiateModelExchange"](*args, None, logger)
    assert not fmu._functions["fmi3InstantiateScheduledExecution"](
        *args, None, logger, fmi3ClockUpdateCallback(), fmi3LockPreemptionCallback(), fmi3UnlockPreemptionCallback())
    no_update = fmi3IntermediateUpdateCallback()
    assert not fmu._functions["fmi3InstantiateCoSimulation"](*args, True, False, None, 0, None, logger, no_update)
    assert not fmu._functions["fmi3InstantiateCoSimulation"](b"x", b"{wrong}", b"", False, True, False, False, None, 0,
                                                             None, logger, no_update)
    assert [s for s, _ in said] == [3, 3, 3, 3]
    for reason in ("co-simulation FMU only", "ScheduledExecution", "hasEventMode is false", "instantiationToken"):
        assert any(reason in text for _, text in said), (reason, said)
    fmu.freeLibrary()


# -- portability ----------------------------------------------------------------------------------

@pytest.mark.parametrize("key", sorted(MODELS))
def test_fmi3_fmu_compiles_from_its_own_sources(key, native_fmi3_paths, unzipped3, tmp_path):
    """The files of sources/buildDescription.xml, nothing else: the rebuilt binary steps like the shipped one."""
    sources = tmp_path / "sources"
    with zipfile.ZipFile(native_fmi3_paths[key]) as archive:
        sources.mkdir()
        for name in archive.namelist():
            if name.startswith("sources/"):
                (sources / Path(name).name).write_bytes(archive.read(name))
    build = ET.parse(sources / "buildDescription.xml").getroot()
    units = [f.get("name") for f in build.iter("SourceFile")]
    assert units == list(native_build.source_files(MODELS[key], 3))
    rebuilt = tmp_path / "rebuilt"
    shutil.copytree(unzipped3[key], rebuilt)
    binary = rebuilt / "binaries" / "x86_64-linux" / f"{MODELS[key]}.so"
    binary.unlink()
    subprocess.run([native_build.c_compiler(), "-std=c99", "-shared", "-fPIC", "-ffp-contract=off", "-O2", *units,
                    "-o", str(binary), "-lm"], cwd=sources, check=True)
    runs = []
    for directory in (unzipped3[key], str(rebuilt)):
        s = Fmi3(native_fmi3_paths[key], directory)
        s.init()
        runs.append(s.run(100))
        s.fmu.freeInstance()
    assert runs[0] == runs[1] and runs[0][0] != runs[0][-1]


def test_win64_dlls_export_every_fmi3_function(native_fmi3_paths, tmp_path):
    if shutil.which(native_build.MINGW) is None or shutil.which("x86_64-w64-mingw32-objdump") is None:
        pytest.skip("no MinGW-w64 cross compiler (apt-get install gcc-mingw-w64-x86-64)")
    header = (native_build.NATIVE / "include" / "fmi3Functions.h").read_text()
    functions = [line.split()[-1].rstrip(";") for line in header.splitlines() if line.startswith("FMI3_Export fmi3")]
    assert len(functions) == 75
    for key in MODELS:
        dll = tmp_path / f"{MODELS[key]}.dll"
        with zipfile.ZipFile(native_fmi3_paths[key]) as archive:
            dll.write_bytes(archive.read(f"binaries/x86_64-windows/{MODELS[key]}.dll"))
        table = subprocess.run(["x86_64-w64-mingw32-objdump", "-p", str(dll)], capture_output=True, text=True,
                               check=True).stdout
        exported = set(table.split("[Ordinal/Name Pointer] Table")[1].split())
        assert not [f for f in functions if f not in exported], key


def _host(tmp_path):
    host = tmp_path / "native_host3"
    subprocess.run([native_build.c_compiler(), "-std=c99", "-O2", f"-I{native_build.NATIVE / 'include'}",
                    str(HELPERS / "native_host3.c"), "-o", str(host), "-ldl", "-lm"], check=True)
    return host


def _run_host(host, unzipped3, scenario, *options):
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "LD_PRELOAD"))}
    result = subprocess.run([str(host), unzipped3["controller"], unzipped3["plant"], repr(scenario.stop_time),
                             repr(scenario.step), *host_arguments(scenario), *options],
                            capture_output=True, text=True, env=env, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    return np.array([float(x) for x in result.stdout.split()]), result.stderr


def test_plain_c_host_cosimulates_the_fmi3_fmus_as_the_master(native_fmi3_paths, unzipped3, tmp_path):
    """paper-circle, 40 s: no Python in the process (ldd), final pose equal to the master's to 1e-12."""
    for key in KEYS:
        ldd = subprocess.run(["ldd", f"{unzipped3[key]}/binaries/x86_64-linux/{MODELS[key]}.so"], capture_output=True,
                             text=True, check=True).stdout
        assert "python" not in ldd.lower(), ldd
    scenario = scenarios.load("paper-circle")
    pose, _ = _run_host(_host(tmp_path), unzipped3, scenario)
    reference = _rows(native_fmi3_paths, scenario)[-1, 1:4]
    print(f"C host (FMI 3.0) final pose {pose.tolist()}, master {reference.tolist()}")
    assert np.abs(pose - reference).max() <= 1e-12


# -- Model Exchange -------------------------------------------------------------------------------

# (t, tau.right, tau.left): steps and ramps that cross the limit 0.7 N.m, linear between the points
# (a repeated time is a step), sent as a sampled controller sends them: held over 0.1 s stairs.
# fmpy's Model Exchange loop holds an input over each output interval anyway (it sets inputs
# only between solver calls), so the stairs are explicit here: every stair is an input event.
PROFILE = np.array([(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (1.0, 0.0, 0.9), (2.0, 0.0, 0.9), (6.0, 1.4, 0.9),
                    (8.0, 1.4, 0.9), (10.0, 1.4, 0.7), (10.0, -1.0, 0.7), (15.0, -1.0, 0.1), (24.0, 0.35, -0.8),
                    (26.0, 0.35, -1.0), (30.0, 0.35, -1.0), (30.0, 0.2, 0.0), (40.0, 0.2, 0.0)])
STAIR = 0.1  # s


def _stairs():
    """(start time, tau.right, tau.left) of each stair: the profile at the stair's start (after a step there)."""
    values = []
    for t in np.arange(round(40.0 / STAIR)) * STAIR:
        i = max(j for j in range(len(PROFILE) - 1) if PROFILE[j, 0] <= t)  # the segment from the last knot at or before t
        (t0, r0, l0), (t1, r1, l1) = PROFILE[i], PROFILE[i + 1]
        w = 0.0 if t1 == t0 else (t - t0) / (t1 - t0)
        values.append((t, r0 + w * (r1 - r0), l0 + w * (l1 - l0)))
    return np.array(values)


def _input_table():
    """The stairs as fmpy's input: each stair's start twice (the value before and after), and the stop time."""
    stairs = _stairs()
    rows = [tuple(stairs[0])]
    for previous, stair in zip(stairs[:-1], stairs[1:]):
        rows += [(stair[0], previous[1], previous[2]), tuple(stair)]
    rows.append((40.0, stairs[-1][1], stairs[-1][2]))
    return np.array(rows, dtype=[("time", float), ("tau.right", float), ("tau.left", float)])


def _cs_plant(path, unzipped, h=1e-3, stop=40.0, every=100):
    """The co-simulation plant (FMI 2.0) under the stairs: its poses every ``every`` steps."""
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier="WMRPlant")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    n = round(stop / h)
    stairs = _stairs()
    per_stair = round(STAIR / h)
    pose = [vr["pose.x"], vr["pose.y"], vr["pose.theta"]]
    rows = [fmu.getReal(pose)]
    for k in range(n):
        fmu.setReal([vr["tau.right"], vr["tau.left"]], [float(x) for x in stairs[k // per_stair, 1:]])
        fmu.doStep(k * h, h)
        if (k + 1) % every == 0:
            rows.append(fmu.getReal(pose))
    fmu.terminate()
    fmu.freeInstance()
    return np.array(rows)


@pytest.mark.parametrize("fmi", (2, 3))
def test_model_exchange_plant_under_cvode_equals_the_rk4_plant(fmi, native_fmu_paths, native_fmi3_paths, tmp_path):
    """fmpy's CVode on the Model Exchange plant, open loop for 40 s with a torque profile that crosses
    the saturation, against the co-simulation plant's RK4 (1 ms substeps; 0.25 ms changes it by 2e-11 m).
    Measured max |pose difference|: 2.3e-5 at relative tolerance 1e-9, 1.1e-6 at 1e-10, 7.4e-7 at
    1e-11 (fmpy's absolute tolerance is the relative one times the nominal, 1): 1e-6 holds from 1e-11."""
    signals = _input_table()
    path = (native_fmu_paths if fmi == 2 else native_fmi3_paths)["plant"]
    result = simulate_fmu(str(path), fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-11,
                          stop_time=40.0, output_interval=0.1, input=signals,
                          output=["pose.x", "pose.y", "pose.theta", "tau_applied.right"])
    result = result[np.r_[np.diff(result["time"]) > 0, True]]  # at an input event fmpy records before and after
    me = np.column_stack([result[n] for n in ("pose.x", "pose.y", "pose.theta")])
    assert np.allclose(result["time"], np.arange(401) * 0.1)
    assert result["tau_applied.right"].max() == 0.7 and result["tau_applied.right"].min() == -0.7  # saturated
    cs = _cs_plant(native_fmu_paths["plant"], extract(str(native_fmu_paths["plant"]), unzipdir=str(tmp_path)))
    error = np.abs(me - cs).max()
    print(f"FMI {fmi}.0 Model Exchange (CVode, rtol 1e-11) vs co-simulation RK4: max |pose difference| {error:.3g}")
    assert error <= 1e-6


def test_model_exchange_plant_in_closed_loop_reproduces_paper_circle(native_fmi3_paths, unzipped3, tmp_path):
    """The C host integrates the FMI 3.0 Model Exchange plant between communication points
    (Dormand-Prince 5(4), 1e-10 per step) with the co-simulation controller: paper-circle's metrics."""
    scenario = scenarios.load("paper-circle")
    csv = tmp_path / "results.csv"
    record = [a for name in inprocess.RECORDED for a in ("record", name)]
    pose, said = _run_host(_host(tmp_path), unzipped3, scenario, "me", "1e-10", "csv", str(csv), "every",
                           str(scenario.record_every), *record)
    me = metrics.summarize(csv_file.read(csv), scenario.plant["limit.tau_max"])
    cs_rows = _rows(native_fmi3_paths, scenario)
    cs_csv = tmp_path / "cs.csv"
    with csv_file.CsvWriter(cs_csv, inprocess.RECORDED) as writer:
        for row in cs_rows:
            writer.write(row[0], row[1:])
    cs = metrics.summarize(csv_file.read(cs_csv), scenario.plant["limit.tau_max"])
    print(f"Model Exchange in closed loop ({said.strip()}): final pose {pose.tolist()}, co-simulation "
          f"{cs_rows[-1, 1:4].tolist()}; late error {me['pos_err_late_max_m']:.6g} m vs {cs['pos_err_late_max_m']:.6g}")
    assert np.abs(pose - cs_rows[-1, 1:4]).max() <= 1e-6
    for key in ("pos_err_late_max_m", "heading_err_late_max_rad", "v_abs_max_mps", "tau_applied_abs_max_Nm",
                "observer_err_late_max_Nm"):
        assert me[key] == pytest.approx(cs[key], rel=1e-6, abs=1e-9), key
    assert me["settle_time_1cm_s"] == pytest.approx(cs["settle_time_1cm_s"], abs=scenario.record_interval)
    assert me["tau_excess_integral_Nms"] == pytest.approx(cs["tau_excess_integral_Nms"], rel=1e-3)


# -- the FMI 3.0 calling sequence ---------------------------------------------------------------------

def test_every_call_the_fmi3_state_machine_forbids_is_refused_and_logged(native_fmi3_paths, tmp_path):
    """tests/helpers/fmi3_table.py tries every (state, call) pair of tests/helpers/fmi3_states.py: what FMI 3.0 forbids
    is fmi3Error with a logged reason, what it allows is fmi3OK without one, what these FMUs do not
    provide is fmi3Error with the reason; docs/fmu.md shows the table."""
    from fmi3_states import ALLOWED_IN, NOT_PROVIDED, REACHABLE
    from state_table import markdown
    from state_table import run_in_subprocess as state_table

    tables = {key: state_table(native_fmi3_paths[key], tmp_path) for key in MODELS}
    for key, table in tables.items():
        rows = {(r["state"], r["call"]): r for r in table["rows"]}
        assert set(rows) == {(state, call) for state in REACHABLE for call in ALLOWED_IN}
        for (state, call), row in rows.items():
            if not row["allowed"] or call in NOT_PROVIDED:
                assert row["status"] == "error" and row["errors"], (key, row)
            else:
                assert row["status"] == "ok" and not row["errors"], (key, row)
    assert markdown(tables["controller"]) == markdown(tables["plant"]) == markdown(tables["reference"])
    assert markdown(tables["plant"]) in (ROOT / "docs" / "fmu.md").read_text(), markdown(tables["plant"])


@pytest.fixture(scope="module")
def sanitized_fmi3(tmp_path_factory):
    """Both FMI 3.0 FMUs built with AddressSanitizer and UndefinedBehaviorSanitizer (x86_64-linux)."""
    if native_build.sanitizer_environment() is None:
        pytest.skip("the compiler has no AddressSanitizer runtime")
    out = tmp_path_factory.mktemp("asan3")
    return {model: native_build.build_fmu(model, out, extra_cflags=native_build.SANITIZER_FLAGS, fmi=3)
            for model in FUZZED}


def _sanitized_run(command, cwd):
    result = subprocess.run([sys.executable, *map(str, command)], capture_output=True, text=True,
                            env=native_build.sanitizer_environment(), timeout=600, cwd=cwd)
    found = [line for line in result.stderr.splitlines() if any(s in line for s in native_build.SANITIZER_REPORTS)]
    assert not found and result.returncode == 0, (found[:20], result.stdout[-2000:], result.stderr[-2000:])
    return result


FUZZED = ("WMRController", "WMRPlant")  # the fuzzer's model knows these libraries (tests/helpers/fuzz_driver.py)


@pytest.mark.parametrize("model", FUZZED)
def test_fmi3_fuzzer_and_state_table_under_sanitizers_find_nothing(model, sanitized_fmi3, tmp_path):
    """tests/helpers/fuzz_driver.py's random call sequences through the FMI 3.0 entry points (tests/helpers/fmi3_dialect.py:
    checked against the FMI 3.0 table), and every (state, call) pair, under ASan+UBSan: no report."""
    import json

    report = tmp_path / "report.json"
    _sanitized_run([HELPERS / "fuzz_driver.py", sanitized_fmi3[model], "--seed", "3", "--examples", "100", "--report",
                    report], tmp_path)
    fuzzed = json.loads(report.read_text())
    assert fuzzed["runtime"] == "native-fmi3" and fuzzed["failures"] == 0 and fuzzed["share_with_100_steps"] > 0.5
    assert any(key.startswith("fmi3DoStep error") for key in fuzzed["statuses"])  # it reached refusals
    table = _sanitized_run([HELPERS / "state_table.py", sanitized_fmi3[model]], tmp_path)
    assert table.stdout.count("stepMode") >= 30  # it went through the table


WARNING_MODEL = """/* the controller's variables around a model that warns at start and at every step */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "model.h"
struct ModelConstants { char unused; };
ModelStatus model_build(const Parameters *p, ModelConstants **c, char *why, size_t n)
{ (void)p; (void)why; (void)n; *c = calloc(1, sizeof **c); return *c ? MODEL_OK : MODEL_ERROR; }
void model_free(ModelConstants *c) { free(c); }
void model_reset(const ModelConstants *c, ModelState *s, double t) { (void)c; (void)t; memset(s, 0, sizeof *s); }
ModelStatus model_start(const ModelConstants *c, ModelState *s, double t, const Inputs *u, char *why, size_t n)
{ (void)c; (void)s; (void)t; (void)u; snprintf(why, n, "careful from the start"); return MODEL_WARNING; }
ModelStatus model_step(const ModelConstants *c, ModelState *s, double t, double h, const Inputs *u, char *why,
                       size_t n)
{ (void)c; (void)u; s->out.tau_r = t + h; snprintf(why, n, "careful at %g", t); return MODEL_WARNING; }
void model_outputs(const ModelConstants *c, const ModelState *s, Outputs *y) { (void)c; *y = s->out; }
"""


@pytest.mark.parametrize("fmi", (2, 3))
def test_a_model_warning_completes_the_call_and_is_logged(fmi, tmp_path):
    """MODEL_WARNING (model.h) through either glue: the call is done, returns fmi2Warning / fmi3Warning and logs
    the reason as logStatusWarning (nothing in the models warns yet: a test model does)."""
    model_dir = tmp_path / "warning"
    model_dir.mkdir()
    (model_dir / "model.c").write_text(WARNING_MODEL)
    shutil.copy(native_build.NATIVE / "WMRController" / "model_state.h", model_dir)
    fmu = native_build.build_fmu("WMRController", tmp_path / "out", model_dir=model_dir, fmi=fmi)
    unzipped = extract(str(fmu), unzipdir=str(tmp_path / "x"))
    md = read_model_description(str(fmu))
    # fmi2Warning / fmi3Warning where fmi.warning_status asks for it (its default 'ok' returns OK)
    warning_status = next(v.valueReference for v in md.modelVariables if v.name == "fmi.warning_status")
    said = []
    if fmi == 2:
        from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
        from fmpy.logging import addLoggerProxy
        slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier="WMRController")
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(lambda env, name, status, category, text:
                                                  said.append((status, category.decode(), text.decode())))
        addLoggerProxy(ctypes.byref(callbacks))
        c = slave._functions["fmi2Instantiate"](b"w", 1, md.guid.encode(), b"", ctypes.byref(callbacks), 0, 1)
        fn = slave._functions
        assert fn["fmi2SetString"](c, (ctypes.c_uint * 1)(warning_status), 1, (ctypes.c_char_p * 1)(b"warning")) == 0
        assert fn["fmi2SetupExperiment"](c, 0, 0.0, 0.0, 0, 0.0) == 0 and fn["fmi2EnterInitializationMode"](c) == 0
        statuses = [fn["fmi2ExitInitializationMode"](c), fn["fmi2DoStep"](c, 0.0, 1e-3, 1)]
        fn["fmi2FreeInstance"](c)
    else:
        slave = FMU3Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier="WMRController")
        logger = fmi3LogMessageCallback(lambda env, status, category, text:
                                        said.append((status, category.decode(), text.decode())))
        fn = slave._functions
        c = fn["fmi3InstantiateCoSimulation"](b"w", md.guid.encode(), b"", False, True, False, False, None, 0, None,
                                              logger, fmi3IntermediateUpdateCallback())
        assert fn["fmi3SetString"](c, (ctypes.c_uint * 1)(warning_status), 1, (ctypes.c_char_p * 1)(b"warning"), 1) == 0
        assert fn["fmi3EnterInitializationMode"](c, False, 0.0, 0.0, False, 0.0) == 0
        statuses = [fn["fmi3ExitInitializationMode"](c),
                    fn["fmi3DoStep"](c, 0.0, 1e-3, True, *(ctypes.byref(ctypes.c_bool()),) * 3,
                                     ctypes.byref(ctypes.c_double()))]
        fn["fmi3FreeInstance"](c)
    slave.freeLibrary()
    assert statuses == [1, 1]
    assert [(status, category) for status, category, _ in said] == [(1, "logStatusWarning")] * 2
    assert "careful from the start" in said[0][2] and "careful at 0" in said[1][2]
