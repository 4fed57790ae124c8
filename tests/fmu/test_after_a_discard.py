"""What an importer asks after a step: the FMI 2.0 status inquiries and fmi3DoStep's outputs, and the
status a step above the controller's bound returns (fmi.warning_status), in both runtimes.

FMI 2.0.4, section 4.2.3: fmi2LastSuccessfulTime (fmi2GetRealStatus) and fmi2Terminated
(fmi2GetBooleanStatus) are asked after fmi2Discard; fmi2DoStepStatus (fmi2GetStatus) and
fmi2PendingStatus (fmi2GetStringStatus) only after fmi2Pending, which a synchronous FMU never returns;
a status the FMU cannot give is fmi2Discard. pythonfmu 0.7's wrapper answers these itself, without the
adapter: after a discard fmi2Terminated is true and fmi2LastSuccessfulTime the refused step's start.
"""

import ctypes

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave, fmi3IntermediateUpdateCallback, fmi3LogMessageCallback

from wmr_ismc.controller import DEFAULTS
from wmr_ismc.controller.step_bound import largest_sample_period, rounded_down

from raw_fmi import DISCARD, ERROR, OK, WARNING, RawFmu

KINDS = {"fmi2DoStepStatus": 0, "fmi2PendingStatus": 1, "fmi2LastSuccessfulTime": 2, "fmi2Terminated": 3}
VALUE = {"fmi2GetStatus": ctypes.c_int, "fmi2GetRealStatus": ctypes.c_double, "fmi2GetIntegerStatus": ctypes.c_int,
         "fmi2GetBooleanStatus": ctypes.c_int, "fmi2GetStringStatus": ctypes.c_char_p}
# the one (function, kind) pairs the standard lets a synchronous FMU answer; every other pair is fmi2Discard
ANSWERED = {("fmi2GetRealStatus", "fmi2LastSuccessfulTime"), ("fmi2GetBooleanStatus", "fmi2Terminated")}
BOUND = largest_sample_period(DEFAULTS)[0]
H = 0.08  # the Compliance Checker's default step for a 40 s experiment: the lone controller diverges at 0.96 s


def _ask(fmu, function, kind):
    value = VALUE[function]()
    return fmu(function, KINDS[kind] if isinstance(kind, str) else kind, ctypes.byref(value)), value.value


@pytest.fixture(scope="module")
def controllers(native_fmu_paths, fmu_paths, tmp_path_factory):
    return {runtime: (paths["controller"], extract(str(paths["controller"]), unzipdir=str(tmp_path_factory.mktemp(runtime))))
            for runtime, paths in (("native", native_fmu_paths), ("python", fmu_paths))}


def _diverge(fmu):
    """Steps of H until one is discarded; the time it started at."""
    t = 0.0
    while (status := fmu.step(t, H)) == OK:
        t += H
        assert t < 5.0
    assert status == DISCARD
    return t


def test_the_native_fmu_answers_every_status_kind_before_and_after_a_discard(controllers):
    fmu = RawFmu(*controllers["native"])
    assert fmu.init() == OK and fmu.step(0.0, 0.01) == OK
    for function in VALUE:
        for kind in KINDS:
            status, value = _ask(fmu, function, kind)
            if (function, kind) in ANSWERED:
                assert status == OK and value == (0.01 if kind == "fmi2LastSuccessfulTime" else 0), (function, kind)
            else:
                assert status == DISCARD, (function, kind)
                said = fmu.logged(DISCARD)[-1]
                assert kind in said and ("fmi2Pending" in said or "is answered by" in said), said
    assert _ask(fmu, "fmi2GetBooleanStatus", 7)[0] == ERROR and "status kind 7" in fmu.logged(ERROR)[-1]
    fmu.free()
    fmu = RawFmu(*controllers["native"])
    assert fmu.init() == OK
    start = _diverge(fmu)
    assert start == pytest.approx(0.96)
    assert _ask(fmu, "fmi2GetRealStatus", "fmi2LastSuccessfulTime") == (OK, pytest.approx(start))
    assert _ask(fmu, "fmi2GetBooleanStatus", "fmi2Terminated") == (OK, 1)  # stepFailed: it asks to stop
    assert fmu("fmi2Terminate") == OK and _ask(fmu, "fmi2GetBooleanStatus", "fmi2Terminated") == (OK, 1)
    fmu.free()
    fmu = RawFmu(*controllers["native"])  # before initialisation FMI 2.0 allows no inquiry
    assert _ask(fmu, "fmi2GetBooleanStatus", "fmi2Terminated")[0] == ERROR
    fmu.free()


def test_pythonfmus_wrapper_answers_what_an_importer_asks_after_a_discard(controllers):
    fmu = RawFmu(*controllers["python"])
    assert fmu.init() == OK
    start = _diverge(fmu)
    assert _ask(fmu, "fmi2GetRealStatus", "fmi2LastSuccessfulTime") == (OK, pytest.approx(start))
    assert _ask(fmu, "fmi2GetBooleanStatus", "fmi2Terminated") == (OK, 1)
    assert _ask(fmu, "fmi2GetStatus", "fmi2DoStepStatus")[0] == ERROR  # "not supported", the wrapper's own
    fmu.free()


def test_fmi3_do_step_asks_to_terminate_after_a_discard_at_the_time_the_fmu_kept(native_fmi3_paths, tmp_path):
    path = native_fmi3_paths["controller"]
    md = read_model_description(str(path))
    slave = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(path), unzipdir=str(tmp_path)),
                      modelIdentifier="WMRController")
    fn = slave._functions
    c = fn["fmi3InstantiateCoSimulation"](b"c", md.guid.encode(), b"", False, False, False, False, None, 0, None,
                                          fmi3LogMessageCallback(), fmi3IntermediateUpdateCallback())
    assert fn["fmi3EnterInitializationMode"](c, False, 0.0, 0.0, False, 0.0) == 0 and fn["fmi3ExitInitializationMode"](c) == 0
    event, terminate, early, reached = ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool(), ctypes.c_double()
    outputs = [ctypes.byref(x) for x in (event, terminate, early, reached)]
    t, seen = 0.0, []
    while (status := fn["fmi3DoStep"](c, t, H, True, *outputs)) == 0:
        seen.append((terminate.value, reached.value))
        t += H
    assert status == DISCARD and all(not stop and at == pytest.approx(k * H + H) for k, (stop, at) in enumerate(seen))
    assert terminate.value and reached.value == t == pytest.approx(0.96)  # as before the call: at its start
    fn["fmi3FreeInstance"](c)
    slave.freeLibrary()


@pytest.mark.parametrize("runtime", ("native", "python"))
@pytest.mark.parametrize("choice", ("ok", "warning", "discard"))
def test_a_step_above_the_bound_returns_what_fmi_warning_status_says(runtime, choice, controllers):
    """'ok': the warning logged, fmi2OK; 'warning': fmi2Warning (pythonfmu 0.7 cannot: fmi2OK and the log);
    'discard': the step refused, fmi2Discard, the warning's text in the refusal. Steps below the bound never warn."""
    h = 1.3 * BOUND
    fmu = RawFmu(*controllers[runtime])
    assert fmu.set({"fmi.warning_status": choice}) == OK and fmu.init() == OK
    assert fmu.step(0.0, 0.9 * BOUND) == OK and not fmu.logged(WARNING)
    status = fmu.step(0.9 * BOUND, h)
    expected = {"ok": OK, "warning": WARNING if runtime == "native" else OK, "discard": DISCARD}[choice]
    assert status == expected
    said = [m for _, _, m in fmu.messages if f"exceeds {rounded_down(BOUND)} s" in m]
    assert len(said) == 1 and ("fmi.warning_status = 'discard'" in said[0]) == (choice == "discard"), fmu.messages
    if choice != "discard":  # the warning is said once: the next steps above the bound are silent
        assert fmu.step(0.9 * BOUND + h, h) == OK and len([m for _, _, m in fmu.messages if "exceeds" in m]) == 1
    fmu.free()
