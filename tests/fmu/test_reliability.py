"""Reliability: random FMI call sequences, faults in the master, hostile files, determinism.

Everything that can crash the process (an FMU's C wrapper, a deliberately broken FMU) runs
in a subprocess, so that a crash is a failed assertion on its exit code and not a dead
test runner. The fuzzer is tests/helpers/fuzz_driver.py (its docstring has the table of allowed
statuses); benchmarks/bench_reliability.py runs it at 10,000 sequences per FMU.
"""

import json
import logging
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import platform, platform_tuple, sharedLibraryExtension

from cli_runner import run_cli
from ctypes_host import HOST, run_host
from locations import HELPERS, ROOT
from state_table import run_in_subprocess as state_table
from wmr_ismc.cosim.engine import instances, master
from wmr_ismc.cosim.engine.errors import RunError
from wmr_ismc.cosim.records import csv_file as results

pytestmark = pytest.mark.fmu



def _host(script, fmu_paths, tmp_path, timeout=60):
    """Run ``script`` after the ctypes host of tests/helpers/ctypes_host.py; returns its JSON output."""
    rc, stdout, stderr = run_host(HOST + script, {"controller": str(fmu_paths["controller"]),
                                                  "plant": str(fmu_paths["plant"])}, tmp_path, timeout=timeout)
    assert rc == 0, f"the host crashed (rc {rc}): {stderr}"
    return json.loads(stdout)


# -- regressions found by the fuzzer -------------------------------------------------------------

HUGE_STEP = r'''
args = json.loads(sys.argv[1])
s = FMU(args["plant"], "plant")
s.init()
s.call("fmi2ExitInitializationMode")
print(json.dumps({"statuses": [s.step(0.0, 1.6e167), s.step(0.0, 1e-3)], "errors": s.errors()}))
'''


def test_a_huge_plant_step_is_refused_instead_of_hanging(fmu_paths, tmp_path):
    # h / solver.max_step RK4 substeps: 1.6e170 of them hung the host before the limit
    result = _host(HUGE_STEP, fmu_paths, tmp_path, timeout=30)
    assert result["statuses"] == [2, 2]  # discard, then latched
    assert any("more than 1000000 RK4 substeps" in e for e in result["errors"]), result["errors"]


EXIT_TWICE = r'''
args = json.loads(sys.argv[1])
s = FMU(args["controller"], "controller")
s.init()
s.call("fmi2ExitInitializationMode")
statuses = [s.step(0.0, 1e-3), s.call("fmi2ExitInitializationMode"), s.step(1e-3, 1e-3)]
print(json.dumps({"statuses": statuses, "errors": s.errors()}))
'''


def test_a_second_exit_initialization_mode_is_an_error_not_a_silent_restart(fmu_paths, tmp_path):
    # before the fix it rebuilt the controller and moved its time back to the start
    result = _host(EXIT_TWICE, fmu_paths, tmp_path)
    assert result["statuses"] == [0, 0, 2]
    assert any("fmi2ExitInitializationMode is not allowed in state stepComplete" in e for e in result["errors"]), \
        result["errors"]


# -- the exit of a host process ----------------------------------------------------------------

# Every C++ operator new gets pages of its own; operator delete makes them inaccessible and never
# reuses them. A later access to freed C++ memory (here: pythonfmu's wrapper at process exit)
# faults on the spot, instead of corrupting glibc's free lists now and then.
HEAP_GUARD_C = r"""
#include <stdint.h>
#include <stdlib.h>
#include <sys/mman.h>
#define PAGE 4096UL
#define REGION (1UL << 30)
#define HEADER 16UL
static char *region;
static uintptr_t next_offset;
__attribute__((constructor)) static void reserve(void) {
    void *p = mmap(NULL, REGION, PROT_NONE, MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE, -1, 0);
    region = p == MAP_FAILED ? NULL : p;
}
static void *allocate(size_t n) {
    size_t length = (n + HEADER + PAGE - 1) / PAGE * PAGE;
    uintptr_t offset = region ? __atomic_fetch_add(&next_offset, length, __ATOMIC_RELAXED) : REGION;
    if (offset + length > REGION) return malloc(n ? n : 1);
    char *base = region + offset;
    if (mprotect(base, length, PROT_READ | PROT_WRITE) != 0) abort();
    *(size_t *)base = length;
    return base + HEADER;
}
static void release(void *p) {
    char *c = p;
    if (region && c >= region && c < region + REGION) mprotect(c - HEADER, *(size_t *)(c - HEADER), PROT_NONE);
    else free(p);
}
void *_Znwm(size_t n) { return allocate(n); }
void *_Znam(size_t n) { return allocate(n); }
void _ZdlPv(void *p) { release(p); }
void _ZdaPv(void *p) { release(p); }
void _ZdlPvm(void *p, size_t n) { (void)n; release(p); }
void _ZdaPvm(void *p, size_t n) { (void)n; release(p); }
"""

# the sequence that aborted at exit before the workaround: a refused step after a non-finite input, then exit (with or
# without fmi2Terminate + fmi2FreeInstance, which in fmpy also dlcloses the library)
EXIT_AFTER_REFUSED_STEP = r"""
import ctypes, json, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
args = json.loads(sys.argv[1])
md = read_model_description(args["fmu"])
vr = {v.name: v.valueReference for v in md.modelVariables}
outputs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(args["fmu"], unzipdir=args["dir"]),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="exit")
slave.instantiate()
slave.setupExperiment(startTime=0.0)
slave.enterInitializationMode()
slave.exitInitializationMode()
slave.setReal([vr[args["input"]]], [float(args["value"])])
status = slave.dll.fmi2DoStep(slave.component, ctypes.c_double(0.0), ctypes.c_double(1e-3), 1)  # no raise
values = slave.getReal(outputs)
if args["free"]:
    slave.terminate()
    slave.freeInstance()
print(json.dumps({"status": status, "finite": sum(v == v for v in values)}))
"""


def _shared_library(folder, name, source):
    """``folder/name.so`` compiled by gcc from the C text ``source``."""
    (folder / f"{name}.c").write_text(source)
    subprocess.run(["gcc", "-shared", "-fPIC", "-O1", "-o", str(folder / f"{name}.so"), str(folder / f"{name}.c")],
                   check=True, capture_output=True, timeout=60)
    return folder / f"{name}.so"


@pytest.fixture(scope="module")
def heap_guard(tmp_path_factory):
    if shutil.which("gcc") is None:
        pytest.skip("needs gcc to build the C++ heap guard")
    return _shared_library(tmp_path_factory.mktemp("guard"), "guard", HEAP_GUARD_C)


@pytest.mark.parametrize("key, name, value, free", [("plant", "tau.left", "nan", False),
                                                    ("plant", "tau.right", "inf", True),
                                                    ("controller", "pose.x", "nan", False)])
def test_a_host_exits_cleanly_with_freed_cpp_memory_guarded(fmu_paths, heap_guard, tmp_path, key, name, value, free):
    # pythonfmu's wrapper used freed memory at every process exit (the static shared_ptr freed
    # by its destructor, then reset by the library's destructor function); the guard turns
    # that into a certain SIGSEGV. Fixed by fmu_src/_slave_base.py, defuse_wrapper_exit.
    args = {"fmu": str(fmu_paths[key]), "dir": str(tmp_path / "fmu"), "input": name, "value": value, "free": free}
    out = subprocess.run([sys.executable, "-c", EXIT_AFTER_REFUSED_STEP, json.dumps(args)], cwd=tmp_path,
                         capture_output=True, text=True, timeout=60,
                         env=dict(os.environ, LD_PRELOAD=str(heap_guard)))
    assert out.returncode == 0, f"the host died at exit (rc {out.returncode}): {out.stderr[-2000:]}"
    result = json.loads(out.stdout)
    assert result["status"] == 2  # the step was refused: the input was not finite
    assert result["finite"] > 0


# -- the FMI 2.0 calling sequence -----------------------------------------------------------------

def test_every_call_the_fmi_state_machine_forbids_is_refused_and_logged(fmu_paths, tmp_path):
    from fmi2_states import ALLOWED_IN, POLICIES, REACHABLE, STATUS_NAMES
    from state_table import markdown

    tables = {key: state_table(fmu_paths[key], tmp_path) for key in ("controller", "plant")}
    for key, table in tables.items():
        policy = POLICIES[table["runtime"]]
        assert policy.name == "pythonfmu"
        rows = {(r["state"], r["call"]): r for r in table["rows"]}
        assert set(rows) == {(state, call) for state in REACHABLE for call in ALLOWED_IN}
        for (state, call), row in rows.items():
            fixed = policy.answered_by_runtime.get(call)
            if fixed is not None:  # pythonfmu's wrapper answers it without asking the slave
                assert row["status"] == STATUS_NAMES[fixed], row
            elif row["allowed"]:
                assert (row["status"], row["errors"]) == ("ok", []), (key, row)
            else:
                assert row["status"] == STATUS_NAMES[policy.error_status(call)], (key, row)
                said = row["errors"][0] if row["errors"] else ""
                assert said.startswith(f"{call} is not allowed in state {state}") and "refused" in said, (key, row)
    # both FMUs answer the same way, and docs/fmu.md shows that table
    assert markdown(tables["controller"]) == markdown(tables["plant"])
    assert markdown(tables["plant"]) in (ROOT / "docs" / "fmu.md").read_text(), markdown(tables["plant"])


# -- interface fuzzing -----------------------------------------------------------------------------

FUZZ_EXAMPLES = 250  # per FMU in CI, about 6 s each; the benchmark runs 10,000


@pytest.mark.parametrize("key", ["controller", "plant"])
def test_random_fmi_call_sequences_are_answered_as_fmi_and_pythonfmu_allow(fmu_paths, tmp_path, key):
    report = tmp_path / "report.json"
    command = [sys.executable, str(HELPERS / "fuzz_driver.py"), str(fmu_paths[key]), "--seed", "20240613",
               "--examples", str(FUZZ_EXAMPLES), "--report", str(report), "--journal", str(tmp_path / "last.json")]
    out = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert out.returncode in (0, 1), f"the fuzzed host crashed (rc {out.returncode}) on the sequence in " \
                                     f"{tmp_path / 'last.json'}: {out.stderr[-2000:]}"
    result = json.loads(report.read_text())
    assert result["failures"] == 0, json.dumps(result["first_failures"], indent=1)
    assert result["examples"] >= FUZZ_EXAMPLES  # and the fixed sequences of fuzz_driver.fixed_sequences
    # deep: at least half of the sequences take 100 good steps, and states are restored and
    # instances reset after that many. Most deep restores and resets come from the driver's own
    # seeded generator (fuzz_driver.deep_sequences), so these floors do not depend on which
    # sequences a hypothesis release draws. Measured (seed 20240613, 250 examples) with
    # hypothesis 6.80.0 and 6.173.3: restores 91-122, resets 22-43, share 0.745-0.799.
    assert result["share_with_100_steps"] >= 0.5, result["successful_steps"]
    assert result["of_them_from_deep_sequences"]["restores"] > 40, result["of_them_from_deep_sequences"]
    assert result["restores_after_100_steps"] > 60 and result["resets_after_100_steps"] > 10, result
    statuses = result["statuses"]
    assert statuses["fmi2DoStep ok"] > 100 * FUZZ_EXAMPLES / 2 and statuses["fmi2DoStep discard"] > 50
    assert statuses["fmi2SetFMUstate ok"] > 10 and statuses["fmi2Reset ok"] > 5
    # strings that are not UTF-8, empty and oversized serialized states were tried
    assert statuses["fmi2SetString not UTF-8"] > 0
    assert statuses["deserialized states empty"] > 0 and statuses["deserialized states over 1 MB"] > 0
    assert statuses["deserialized states oversized with b' '"] > 0 and statuses["deserialized states oversized with b'x'"] > 0
    # fmi2Fatal only from pythonfmu's UTF-8 decoding; fmi2Error only from the calls its wrapper answers itself
    assert {k for k in statuses if k.endswith(" fatal")} <= {"fmi2SetString fatal"}
    from fmi2_states import PYTHONFMU
    assert {k.split()[0] for k in statuses if k.endswith(" error")} <= set(PYTHONFMU.answered_by_runtime)


# -- master faults: a small C FMU that fails on purpose ------------------------------------------------

# FMI 2.0 co-simulation in C, because a pythonfmu FMU cannot return fmi2Error. y = u + t;
# from t >= fail_at, doStep returns fmi2Error (mode 1) or fmi2Discard (mode 2), or y becomes
# NaN with status OK (mode 3). Functions the master does not call return fmi2OK.
FAULTY_C = r'''
#include <math.h>
#include <stdlib.h>
#include <string.h>
typedef void (*logger_t)(void *, const char *, int, const char *, const char *, ...);
typedef struct { logger_t logger; void *allocate; void *release; void *step_finished; void *env; } callbacks_t;
typedef struct { double u, y, fail_at, t; int mode; const callbacks_t *cb; char name[64]; } instance_t;

const char *fmi2GetTypesPlatform(void) { return "default"; }
const char *fmi2GetVersion(void) { return "2.0"; }
void *fmi2Instantiate(const char *name, int type, const char *guid, const char *resources,
                      const callbacks_t *cb, int visible, int logging) {
    instance_t *c = calloc(1, sizeof *c);
    c->fail_at = 0.5; c->mode = 1; c->cb = cb;
    strncpy(c->name, name, sizeof c->name - 1);
    return c;
}
void fmi2FreeInstance(void *c) { free(c); }
int fmi2SetupExperiment(instance_t *c, int tol_defined, double tol, double start, int stop_defined, double stop) {
    c->t = start; return 0;
}
int fmi2SetReal(instance_t *c, const unsigned *vr, size_t n, const double *v) {
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 0) c->u = v[i]; else if (vr[i] == 2) c->fail_at = v[i]; else return 3;
    }
    return 0;
}
int fmi2SetInteger(instance_t *c, const unsigned *vr, size_t n, const int *v) {
    for (size_t i = 0; i < n; i++) { if (vr[i] == 3) c->mode = v[i]; else return 3; }
    return 0;
}
int fmi2GetReal(instance_t *c, const unsigned *vr, size_t n, double *v) {
    for (size_t i = 0; i < n; i++) v[i] = vr[i] == 0 ? c->u : vr[i] == 1 ? c->y : c->fail_at;
    return 0;
}
int fmi2GetInteger(instance_t *c, const unsigned *vr, size_t n, int *v) {
    for (size_t i = 0; i < n; i++) v[i] = c->mode;
    return 0;
}
int fmi2DoStep(instance_t *c, double t, double h, int no_prior) {
    if (t >= c->fail_at - 1e-12) {
        if (c->mode == 1 || c->mode == 2) {
            c->cb->logger(c->cb->env, c->name, c->mode == 1 ? 3 : 2, "logStatusError", "failing on purpose at t = %g", t);
            return c->mode == 1 ? 3 : 2;
        }
        c->y = NAN;
    } else {
        c->y = c->u + t + h;
    }
    c->t = t + h;
    return 0;
}
#define OK_STUB(name) int name(void) { return 0; }
OK_STUB(fmi2SetDebugLogging) OK_STUB(fmi2EnterInitializationMode) OK_STUB(fmi2ExitInitializationMode)
OK_STUB(fmi2Terminate) OK_STUB(fmi2Reset) OK_STUB(fmi2GetBoolean) OK_STUB(fmi2GetString) OK_STUB(fmi2SetBoolean)
OK_STUB(fmi2SetString) OK_STUB(fmi2GetFMUstate) OK_STUB(fmi2SetFMUstate) OK_STUB(fmi2FreeFMUstate)
OK_STUB(fmi2SerializedFMUstateSize) OK_STUB(fmi2SerializeFMUstate) OK_STUB(fmi2DeSerializeFMUstate)
OK_STUB(fmi2GetDirectionalDerivative) OK_STUB(fmi2SetRealInputDerivatives) OK_STUB(fmi2GetRealOutputDerivatives)
OK_STUB(fmi2CancelStep) OK_STUB(fmi2GetStatus) OK_STUB(fmi2GetRealStatus) OK_STUB(fmi2GetIntegerStatus)
OK_STUB(fmi2GetBooleanStatus) OK_STUB(fmi2GetStringStatus)
'''

FAULTY_XML = '''<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Faulty" guid="{6f6b0c1e-0000-4000-8000-000000000001}">
  <CoSimulation modelIdentifier="Faulty" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous"><Real/></ScalarVariable>
    <ScalarVariable name="fail_at" valueReference="2" causality="parameter" variability="fixed"><Real start="0.5"/></ScalarVariable>
    <ScalarVariable name="mode" valueReference="3" causality="parameter" variability="fixed"><Integer start="1"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="2" dependencies=""/></Outputs></ModelStructure>
</fmiModelDescription>
'''


# the same FMU in FMI 3.0 (modes: 1 fmi3Error, 2 fmi3Discard, 3 NaN, 4 terminateSimulation with fmi3OK, from
# fail_at on); fmi3Terminate logs the time the FMU reached
FAULTY3_C = r"""
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
typedef void (*log_t)(void *env, int status, const char *category, const char *message);
typedef struct { double u, y, fail_at, t; int mode; log_t log; void *env; } instance_t;

const char *fmi3GetVersion(void) { return "3.0"; }
void *fmi3InstantiateCoSimulation(const char *name, const char *token, const char *resources, bool visible,
                                  bool logging, bool event_mode, bool early_return, const unsigned *required,
                                  size_t n_required, void *env, log_t log, void *intermediate) {
    instance_t *c = calloc(1, sizeof *c);
    c->fail_at = 0.5; c->mode = 1; c->log = log; c->env = env;
    return c;
}
void fmi3FreeInstance(void *c) { free(c); }
int fmi3Terminate(instance_t *c) {
    char text[64];
    snprintf(text, sizeof text, "fmi3Terminate at t = %g", c->t);
    c->log(c->env, 0, "logAll", text);
    return 0;
}
int fmi3SetFloat64(instance_t *c, const unsigned *vr, size_t n, const double *v, size_t nv) {
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 0) c->u = v[i]; else if (vr[i] == 2) c->fail_at = v[i]; else return 3;
    }
    return 0;
}
int fmi3SetInt32(instance_t *c, const unsigned *vr, size_t n, const int *v, size_t nv) {
    for (size_t i = 0; i < n; i++) { if (vr[i] == 3) c->mode = v[i]; else return 3; }
    return 0;
}
int fmi3GetFloat64(instance_t *c, const unsigned *vr, size_t n, double *v, size_t nv) {
    for (size_t i = 0; i < n; i++) v[i] = vr[i] == 0 ? c->u : vr[i] == 1 ? c->y : c->fail_at;
    return 0;
}
int fmi3GetInt32(instance_t *c, const unsigned *vr, size_t n, int *v, size_t nv) {
    for (size_t i = 0; i < n; i++) v[i] = c->mode;
    return 0;
}
int fmi3DoStep(instance_t *c, double t, double h, bool no_prior, bool *event, bool *terminate, bool *early,
               double *last) {
    *event = *terminate = *early = false;
    *last = c->t = t + h;
    if (t >= c->fail_at - 1e-12 && c->mode != 4) {
        if (c->mode == 1 || c->mode == 2) {
            char text[64];
            snprintf(text, sizeof text, "failing on purpose at t = %g", t);
            c->log(c->env, c->mode == 1 ? 3 : 2, "logStatusError", text);
            *last = t;
            return c->mode == 1 ? 3 : 2;
        }
        c->y = NAN;
    } else {
        *terminate = t >= c->fail_at - 1e-12;  /* mode 4 */
        c->y = c->u + t + h;
    }
    return 0;
}
#define OK_STUB(name) int name(void) { return 0; }
"""

FAULTY3_XML = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Faulty" instantiationToken="{6f6b0c1e-0000-4000-8000-000000000003}">
  <CoSimulation modelIdentifier="Faulty" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
    <Float64 name="time" valueReference="4" causality="independent" variability="continuous"/>
    <Float64 name="u" valueReference="0" causality="input" variability="continuous" start="0"/>
    <Float64 name="y" valueReference="1" causality="output" variability="continuous"/>
    <Float64 name="fail_at" valueReference="2" causality="parameter" variability="fixed" start="0.5"/>
    <Int32 name="mode" valueReference="3" causality="parameter" variability="fixed" start="1"/>
  </ModelVariables>
  <ModelStructure><Output valueReference="1"/></ModelStructure>
</fmiModelDescription>
"""


def _faulty3_source():
    """FAULTY3_C with a do-nothing stub for every other FMI 3.0 function (fmpy binds them all at load)."""
    from fmpy.fmi3 import FMU3Slave

    defined = {line.split("(")[0].split()[-1].lstrip("*") for line in FAULTY3_C.splitlines() if "fmi3" in line
               and "(" in line and not line.startswith(" ")}
    others = sorted(n for n in dir(FMU3Slave) if n.startswith("fmi3") and n not in defined)
    return FAULTY3_C + "\n".join(f"OK_STUB({name})" for name in others) + "\n"


def _zip(path, members):
    with zipfile.ZipFile(path, "w") as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return path


@pytest.fixture(scope="module")
def faulty_fmu(tmp_path_factory):
    if shutil.which("gcc") is None:
        pytest.skip("needs gcc to build the failing C FMU")
    tmp = tmp_path_factory.mktemp("faulty")
    _shared_library(tmp, "Faulty", FAULTY_C)
    return _zip(tmp / "Faulty.fmu", {"modelDescription.xml": FAULTY_XML,
                                     f"binaries/{platform}/Faulty{sharedLibraryExtension}":
                                         (tmp / "Faulty.so").read_bytes()})


@pytest.fixture(scope="module")
def faulty3_fmu(tmp_path_factory):
    if shutil.which("gcc") is None:
        pytest.skip("needs gcc to build the failing C FMU")
    tmp = tmp_path_factory.mktemp("faulty3")
    _shared_library(tmp, "Faulty", _faulty3_source())
    return _zip(tmp / "Faulty.fmu", {"modelDescription.xml": FAULTY3_XML,
                                     f"binaries/{platform_tuple}/Faulty{sharedLibraryExtension}":
                                         (tmp / "Faulty.so").read_bytes()})


def _simulate_into_csv(fmus, csv_path, loop="auto", **kwargs):
    """As ``wmr-cosim run`` writes results.csv: blocks of rows from the kernel, rows from the Python loop."""
    names = kwargs.get("record", ())
    with results.CsvWriter(csv_path, names) as out:
        rows = {"on_rows": out.write_rows} if loop == "kernel" else {"on_row": out.write}
        master.simulate(fmus, kwargs.pop("stop_time", 1.0), kwargs.pop("step", 0.01), loop=loop, **rows, **kwargs)


@pytest.mark.parametrize("loop", ["kernel", "python"])
@pytest.mark.parametrize("mode, said", [(1, "fmi2DoStep returned error at t = 0.5 s"),
                                        (2, "fmi2DoStep returned discard at t = 0.5 s"),
                                        (3, "at t = 0.51 s: fmi2GetReal returned a non-finite value: y = nan")])
def test_an_fmu_that_fails_mid_run_stops_it_naming_the_fmu_and_time_and_keeps_the_rows(faulty_fmu, tmp_path,
                                                                                       mode, said, loop):
    before = set(Path(tempfile.gettempdir()).glob("wmr-fmus-*"))
    with pytest.raises(master.FmuError) as caught:
        _simulate_into_csv({"faulty": faulty_fmu}, tmp_path / "results.csv",
                           parameters={"faulty": {"u": 1.0, "mode": mode}}, record=["y"], loop=loop)
    assert caught.value.component == "faulty"
    assert str(caught.value).startswith("FMU 'faulty'") and said in str(caught.value), str(caught.value)
    if mode == 1:
        assert "failing on purpose at t = 0.5" in str(caught.value)  # what the FMU logged
    rows = np.loadtxt(tmp_path / "results.csv", delimiter=",", skiprows=1)
    assert rows[0, 0] == 0.0 and rows[-1, 0] == pytest.approx(0.5)  # everything before the failure
    assert np.isfinite(rows).all()
    instances.release()  # the extracted FMUs, kept for the next run of the same FMU, are removed then
    assert set(Path(tempfile.gettempdir()).glob("wmr-fmus-*")) <= before


@pytest.mark.parametrize("loop", ["kernel", "python"])
def test_an_fmi3_fmu_that_asks_to_terminate_ends_the_run_there_and_is_terminated(faulty3_fmu, tmp_path, loop, caplog):
    """terminateSimulation from fmi3DoStep (status OK): the run ends at that step's start with the rows up to it,
    the master raises saying so and calls fmi3Terminate (which the FMU logs with the time it reached)."""
    with caplog.at_level(logging.DEBUG, logger=master.log.name), \
            pytest.raises(master.TerminationRequested, match="asked to end the simulation") as stopped:
        _simulate_into_csv({"faulty": faulty3_fmu}, tmp_path / "results.csv",
                           parameters={"faulty": {"u": 1.0, "mode": 4}}, record=["y"], loop=loop)
    assert stopped.value.component == "faulty" and stopped.value.time == pytest.approx(0.5, abs=1e-12)
    rows = np.loadtxt(tmp_path / "results.csv", delimiter=",", skiprows=1)
    # the step from 0.5 (>= fail_at) asked: the points 0 .. 0.5 were recorded, y = u + t after each step
    assert rows.shape == (51, 2) and rows[-1, 0] == pytest.approx(0.5)
    assert rows[1:, 1] == pytest.approx(1.0 + rows[1:, 0], abs=1e-12)
    assert "fmi3Terminate at t = 0.51" in caplog.text


@pytest.mark.parametrize("loop", ["kernel", "python"])
def test_a_nan_on_a_connection_is_blamed_on_the_fmu_that_produced_it(faulty_fmu, tmp_path, loop):
    # without the check the NaN reaches b, and b (or nobody) would be blamed
    with pytest.raises(master.FmuError) as caught:
        master.simulate({"a": faulty_fmu, "b": faulty_fmu}, 1.0, 0.01,
                        connections=[master.Connection("a", "y", "b", "u")],
                        parameters={"a": {"u": 1.0, "mode": 3}, "b": {"mode": 1, "fail_at": 10.0}}, loop=loop)
    assert caught.value.component == "a"
    assert "returned a non-finite output: y = nan" in str(caught.value)
    assert caught.value.time == pytest.approx(0.5)


def _twin(fmu, path):
    """The failing FMU ``fmu`` with its variables renamed (v, z, fail_at_b, mode_b), so both can be recorded."""
    names = {'"u"': '"v"', '"y"': '"z"', '"fail_at"': '"fail_at_b"', '"mode"': '"mode_b"'}

    def rename(members):
        xml = members["modelDescription.xml"].decode()
        for old, new in names.items():
            xml = xml.replace(f"name={old}", f"name={new}")
        return dict(members, **{"modelDescription.xml": xml.encode()})

    return _variant(fmu, path, rename)


@pytest.fixture(scope="module")
def faulty_pairs(faulty_fmu, faulty3_fmu, tmp_path_factory):
    """{FMI version: (the failing FMU, its twin)}."""
    return {fmi: (fmu, _twin(fmu, tmp_path_factory.mktemp(f"twin{fmi}") / "Faulty.fmu"))
            for fmi, fmu in ((2, faulty_fmu), (3, faulty3_fmu))}


# parameters of a (the failing FMU) and b (its twin, fed by a's y)
FAILURES = {"error": ({"mode": 1}, {}), "discard": ({"mode": 2}, {}),
            "NaN on the connection": ({"mode": 3, "fail_at": 0.5046}, {}),
            "error of the second": ({"fail_at": 10.0}, {"mode_b": 1, "fail_at_b": 0.7331}),
            "NaN recorded only": ({"fail_at": 10.0}, {"mode_b": 3, "fail_at_b": 1.2222})}


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("case", sorted(FAILURES))
def test_the_kernel_fails_with_the_error_time_and_rows_of_the_python_loop(faulty_pairs, tmp_path, case, algorithm,
                                                                         fmi):
    a, b = FAILURES[case]
    fmu, twin = faulty_pairs[fmi]
    outcome = {}
    for loop in ("kernel", "python"):
        csv = tmp_path / f"{loop}.csv"
        with pytest.raises(master.FmuError) as caught:
            # recorded every 7th of 3000 steps: failures between record points and inside the kernel's chunks
            _simulate_into_csv({"a": fmu, "b": twin}, csv, stop_time=3.0, step=0.001,
                               connections=[master.Connection("a", "y", "b", "v")],
                               parameters={"a": {"u": 1.0, **a}, "b": {"fail_at_b": 10.0, **b}},
                               record=["y", "z", "mode_b"], record_every=7,
                               algorithm=algorithm, loop=loop)
        outcome[loop] = (str(caught.value), caught.value.time, caught.value.component, csv.read_bytes())
    print(f"{case}, {algorithm}, FMI {fmi}.0: {outcome['kernel'][0].splitlines()[0]}")
    assert outcome["kernel"] == outcome["python"]
    assert f"fmi{fmi}" in outcome["kernel"][0].splitlines()[0]  # the version's own function names
    if case in ("error", "discard"):  # a's log, not b's (FMI 2.0: fmpy's logger proxy is one for all FMUs)
        assert "failing on purpose at t = 0.5" in outcome["kernel"][0]  # what the FMU logged
    assert outcome["kernel"][3].count(b"\n") > 50  # rows were kept


# -- hostile and broken files --------------------------------------------------------------------------

def _variant(fmu, path, change):
    """A copy of the FMU ``fmu`` whose members are ``change(dict of name -> bytes)``."""
    with zipfile.ZipFile(fmu) as zf:
        members = {name: zf.read(name) for name in zf.namelist()}
    return _zip(path, change(members))


def _with_dtd(members, dtd, reference):
    xml = members["modelDescription.xml"].decode()
    head, rest = xml.split("?>", 1)
    rest = rest.replace('description="', f'description="{reference} ', 1)
    return dict(members, **{"modelDescription.xml": f"{head}?>\n{dtd}{rest}".encode()})


BOMB = ('<!DOCTYPE fmiModelDescription [<!ENTITY a "aaaaaaaaaa">'
        + "".join(f'<!ENTITY {chr(98 + i)} "{("&" + chr(97 + i) + ";") * 10}">' for i in range(8)) + "]>")

# an absolute member name; where it would land if a reader obeyed it (unique to this process)
ABSOLUTE_MEMBER = str(Path(tempfile.gettempdir()) / f"wmr-evil-absolute-{os.getpid()}.txt")

HOSTILE_FMUS = {
    "traversal": (lambda m: dict(m, **{"../../evil-traversal.txt": b"x"}),
                  "has the zip member '../../evil-traversal.txt': absolute paths and '..' are not allowed"),
    "absolute": (lambda m: dict(m, **{ABSOLUTE_MEMBER: b"x"}), "absolute paths and '..' are not allowed"),
    "external entity": (lambda m: _with_dtd(m, '<!DOCTYPE fmiModelDescription [<!ENTITY x SYSTEM '
                                               '"file:///etc/passwd">]>', "&x;"), "DOCTYPE or ENTITY"),
    "entity bomb": (lambda m: _with_dtd(m, BOMB, "&i;"), "DOCTYPE or ENTITY"),
    "missing binary": (lambda m: {k: v for k, v in m.items() if not k.startswith(f"binaries/{platform}/")},
                       f"has no binary for this platform: binaries/{platform}/WMRPlant{sharedLibraryExtension}"),
    "truncated": (None, "is not a zip archive: truncated, or not an FMU"),
    "not a zip": (None, "is not a zip archive"),
}


@pytest.mark.parametrize("case", sorted(HOSTILE_FMUS))
def test_hostile_or_broken_fmus_are_refused_before_t0_naming_the_fmu(fmu_paths, tmp_path, monkeypatch, case):
    change, said = HOSTILE_FMUS[case]
    work = tmp_path / "work" / "deep"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    bad = work / "WMRPlant.fmu"
    if case == "truncated":
        data = Path(fmu_paths["plant"]).read_bytes()
        bad.write_bytes(data[: len(data) // 2])
    elif case == "not a zip":
        bad.write_text("this is not an FMU\n")
    else:
        _variant(fmu_paths["plant"], bad, change)
    rows = []
    with pytest.raises(master.FmuError) as caught:
        master.simulate({"controller": fmu_paths["controller"], "plant": bad}, 1.0, 0.001,
                        order=["plant", "controller"], record=["pose.x"], on_row=lambda t, v: rows.append(t))
    assert caught.value.component == "plant" and caught.value.time == 0.0
    assert str(caught.value).startswith(f"FMU 'plant' at t = 0 s: {bad} ") and said in str(caught.value)
    assert rows == []
    assert not list(tmp_path.glob("evil*")) and not list((tmp_path / "work").glob("evil*"))
    assert not Path(ABSOLUTE_MEMBER).exists()


def _ssp(path, ssd, extra=None):
    return _zip(path, dict({"SystemStructure.ssd": ssd}, **(extra or {})))


def test_hostile_ssps_are_refused_and_nothing_is_written_outside(fmu_paths, tmp_path):
    good = zipfile.ZipFile(fmu_paths["ssp"]).read("SystemStructure.ssd").decode()
    cases = {
        "member": (_ssp(tmp_path / "m.ssp", good, {"resources/../../evil-member.txt": "x"}),
                   master.SspError, "refusing zip member"),
        "source": (_variant(fmu_paths["ssp"], tmp_path / "s.ssp", lambda m: dict(m, **{
            "SystemStructure.ssd": good.replace("resources/WMRPlant.fmu", "../WMRPlant.fmu").encode()})),
                   master.SspError, "points outside the archive"),
        "external entity": (_ssp(tmp_path / "x.ssp", '<?xml version="1.0"?><!DOCTYPE x [<!ENTITY e SYSTEM '
                                                     '"file:///etc/passwd">]><x>&e;</x>'),
                            master.SspError, "DOCTYPE or ENTITY"),
        "bomb": (_ssp(tmp_path / "b.ssp", f'<?xml version="1.0"?>{BOMB.replace("fmiModelDescription", "x")}<x>&i;</x>'),
                 master.SspError, "DOCTYPE or ENTITY"),
        # a well-formed SSP whose plant FMU has a DTD in its model description
        "fmu inside": (_variant(fmu_paths["ssp"], tmp_path / "f.ssp", lambda m: dict(m, **{
            "resources/WMRPlant.fmu": _variant(fmu_paths["plant"], tmp_path / "p.fmu",
                                               lambda n: _with_dtd(n, BOMB, "&i;")).read_bytes()})),
                       master.FmuError, "FMU 'plant' at t = 0 s"),
    }
    for name, (ssp, error, said) in cases.items():
        with pytest.raises(error, match=said):
            master.simulate(ssp, 1.0, 0.001)
    assert not list(tmp_path.parent.glob("evil*")) and not list(tmp_path.glob("**/evil*"))


# -- the command line: failures exit non-zero, results are deterministic --------------------------------



def test_cli_run_with_a_broken_fmu_or_a_failing_controller_exits_non_zero(fmu_paths, tmp_path):
    fmu_dir = tmp_path / "fmus" / "python"
    fmu_dir.mkdir(parents=True)
    for path in fmu_paths.values():  # every file of the build: a missing one would make run rebuild them all
        shutil.copy(path, fmu_dir)
    data = (fmu_dir / "WMRPlant.fmu").read_bytes()
    (fmu_dir / "WMRPlant.fmu").write_bytes(data[:1000])  # truncated
    out = run_cli("run", "--stop", "0.1", "--no-plot", "--runtime", "python", "--fmu-dir", str(fmu_dir.parent), "--out",
                  "broken", cwd=tmp_path, timeout=120)
    assert out.returncode == 1, out.stderr
    assert "FMU 'plant' at t = 0 s" in out.stderr and "not a zip archive" in out.stderr

    # a CSV reference that ends at 1 s: the controller FMU discards the step that samples past it
    t = np.arange(0.0, 1.0 + 1e-9, 0.01)
    np.savetxt(tmp_path / "short.csv", np.column_stack([t, 2 * np.cos(0.3 * t), 2 * np.sin(0.3 * t)]), delimiter=",")
    (tmp_path / "short.toml").write_text('stop_time = 3.0\n[controller.trajectory]\nkind = "csv"\n'
                                         'file = "short.csv"\n[plant.initial]\nx = 2.0\ny = 0.0\ntheta = 1.5707963\n')
    shutil.copy(fmu_paths["plant"], fmu_dir)
    # run refuses it before t = 0 (no override runs a path past its end), naming the remedy
    out = run_cli("run", "--scenario", "short.toml", "--override-constraints", "--no-plot", "--runtime", "python",
                  "--fmu-dir", str(fmu_dir.parent), "--out", "failing", cwd=tmp_path, timeout=120)
    assert out.returncode == 1 and "shorten the run (`--stop 1`" in out.stderr, out.stderr
    assert not (tmp_path / "failing" / "results.csv").exists()
    # a host that runs it anyway: the controller FMU discards the step that samples past the end
    from wmr_ismc.cosim.config import scenario as scenarios
    rows = []
    with pytest.raises(RunError, match="FMU 'controller': fmi2DoStep returned discard at t = 1 s"):
        master.run(scenarios.load(tmp_path / "short.toml"), fmus={k: fmu_dir / f"WMR{k.title()}.fmu"
                                                                   for k in ("controller", "plant")},
                   on_row=lambda t, values: rows.append(t))
    assert rows[-1] == pytest.approx(1.0)


def test_the_same_scenario_twice_gives_byte_identical_results(fmu_paths, tmp_path):
    from wmr_ismc.cosim.commands import run as run_command

    fmu_dir = Path(fmu_paths["controller"]).parent.parent
    for out in ("first", "second"):
        run_command.run("paper-circle", stop=2.0, out=tmp_path / out, fmu_dir=fmu_dir, plot=False)
    first, second = ((tmp_path / out / "results.csv").read_bytes() for out in ("first", "second"))
    assert len(first) > 10_000 and first == second


# -- sweeps that cannot hang ------------------------------------------------------------------------

# plant.solver.max_step decides the RK4 substeps of a 1 ms step: 1e-5 s makes a case slow
# (100 substeps, about 1 ms per step: 2 s for the 2 s run), 1e-9 s makes it run for hours
# (10^6 substeps per step, the most the plant accepts). Real FMUs, real parameter values.
# SLOW: 200 RK4 substeps per 1 ms step, about 1 s on an idle machine, 4-5 s loaded; HANGS: 10^6
SLOW, HANGS = 2e-5, 1e-9
SWEEP_WITH_A_HANG = f"""
[parameters.max_step]
targets = ["plant.solver.max_step"]
values = [0.001, 0.0005, {SLOW!r}, 0.00025, {HANGS!r}]
"""
CASE_TIMEOUT = 15.0  # s: several times the slow case (1-2 s idle) on a loaded 2-core machine


def _sweep_files_on(client):
    import tempfile as worker_tempfile

    folders = set(client.run(worker_tempfile.gettempdir).values())
    return {p for folder in folders for p in Path(folder).glob("wmr-sweep-*")}


def test_a_sweep_with_a_hanging_case_and_a_killed_worker_completes_like_a_clean_run(fmu_paths, tmp_path):
    import signal
    import threading
    import time

    from distributed import Client, LocalCluster

    from wmr_ismc.cosim import sweep
    from wmr_ismc.cosim.config import scenario
    from wmr_ismc.cosim.sweep.worker import CASE_STARTED

    base = scenario.load("paper-circle").replace(stop_time=2.0)
    faulty = sweep.parse_spec(SWEEP_WITH_A_HANG, name="hang")
    clean = sweep.parse_spec(SWEEP_WITH_A_HANG.replace(f", {HANGS!r}", ""), name="clean")
    # the pythonfmu FMUs: the slow case is slow enough to be killed in the middle only with them
    fmu_dir, runtime = Path(fmu_paths["controller"]).parent.parent, "python"
    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=":0") as cluster, Client(cluster) as client:
        before = _sweep_files_on(client)
        result = {}
        runner = threading.Thread(target=lambda: result.update(sweep.run(
            base, faulty, out=tmp_path / "faulty", fmu_dir=fmu_dir, client=client, progress=False, report=False,
            case_timeout=CASE_TIMEOUT, runtime=runtime)))
        runner.start()
        # kill -9 the worker process of the slow case while it runs
        slow_index = [float(v) for v in faulty.parameters[0].values].index(SLOW)
        deadline, victim = time.monotonic() + 120, None
        while victim is None and time.monotonic() < deadline:
            for _, event in client.get_events(CASE_STARTED):
                if event["key"].startswith(f"wmr-case-{slow_index}-"):
                    victim = event
            time.sleep(0.05)
        assert victim is not None, "the slow case never started"
        time.sleep(0.2)  # into the case, well before it can finish even on an idle machine
        os.kill(victim["pid"], signal.SIGKILL)
        runner.join(timeout=240)
        assert not runner.is_alive(), "the sweep hung"
        starts = [e for _, e in client.get_events(CASE_STARTED) if e["key"] == victim["key"]]
        clean_summary = sweep.run(base, clean, out=tmp_path / "clean", fmu_dir=fmu_dir, client=client,
                                  progress=False, report=False, case_timeout=CASE_TIMEOUT, runtime=runtime)
        after = _sweep_files_on(client)
    rows, _ = sweep.read_rows(tmp_path / "faulty" / "sweep.csv")
    reference, _ = sweep.read_rows(tmp_path / "clean" / "sweep.csv")
    by_id = {r["case_id"]: r for r in rows}
    hung = [r for r in rows if float(r["max_step"]) == HANGS]
    # the hanging case: an error with the reason; its worker was replaced
    assert len(hung) == 1 and hung[0]["status"] == "error", hung
    assert hung[0]["error"].startswith(f"time-out: still running after {CASE_TIMEOUT:g} s"), hung[0]["error"]
    # the killed case ran twice, in two processes, and its row is the clean run's
    assert len(starts) == 2 and starts[0]["pid"] == victim["pid"] != starts[1]["pid"], starts
    # the rest of the sweep is complete and identical to a clean run
    assert result["cases"] == 5 and result["counts"]["error"] == 1 and clean_summary["counts"]["error"] == 0
    assert len(reference) == 4 and all(r["pos_err_late_max_m"] != "" for r in reference)  # finished runs
    for expected in reference:
        got = dict(by_id[expected["case_id"]])
        assert {k: v for k, v in got.items() if k != "index"} == {k: v for k, v in expected.items() if k != "index"}
    # the workers' FMU copies (and the killed worker's extracted FMUs) are gone
    assert after <= before, after - before
