"""Every (state, call) pair of the FMI 3.0 co-simulation table (tests/helpers/fmi3_states.py) on one FMU.

The FMI 3.0 half of tests/helpers/state_table.py, which hands FMI 3.0 FMUs here: the same rows (state,
call, allowed, status, errors logged), from raw calls through fmpy's FMU3Slave.
"""

import ctypes
import tempfile

from fmpy import extract, read_model_description
from fmpy.fmi3 import (FMU3Slave, fmi3Boolean, fmi3Float64, fmi3IntermediateUpdateCallback, fmi3LogMessageCallback,
                       fmi3ValueReference)

from fmi3_states import ALLOWED_IN, ERROR_STATE, INITIALIZATION, INSTANTIATED, REACHABLE, STEP_MODE, TERMINATED

STATUS_NAMES = ("ok", "warning", "discard", "error", "fatal")
OUT = ctypes.byref


class Host:
    """The FMU's library loaded once; raw FMI 3.0 calls, the log of the instance being tried."""

    def __init__(self, fmu_path, unzip_dir):
        self.md = read_model_description(str(fmu_path))
        self.slave = FMU3Slave(guid=self.md.guid, unzipDirectory=unzip_dir,
                               modelIdentifier=self.md.coSimulation.modelIdentifier)
        self.fn = self.slave._functions
        self.messages = []
        self.logger = fmi3LogMessageCallback(lambda env, status, category, text:
                                             self.messages.append((status, text.decode(errors="replace"))))
        self.no_update = fmi3IntermediateUpdateCallback()
        # an input to set (and to set to NaN for the error state); a model without inputs (the reference)
        # gets an empty fmi3SetFloat64 and a NaN parameter instead
        self.input = next((v.valueReference for v in self.md.modelVariables if v.causality == "input"), None)
        self.bad = self.input if self.input is not None else next(
            v.valueReference for v in self.md.modelVariables if v.causality == "parameter" and v.type == "Float64")
        self.output = next(v.valueReference for v in self.md.modelVariables
                           if v.causality == "output" and v.type == "Float64")

    def instantiate(self):
        c = self.fn["fmi3InstantiateCoSimulation"](b"table", self.md.guid.encode(), b"", False, True, False, False,
                                                   None, 0, None, self.logger, self.no_update)
        assert c, self.messages[-2:]
        return c

    def call(self, c, function, *args):
        # fmpy's FMU3Slave loads the co-simulation functions; the others are taken from the library
        return (self.fn.get(function) or self.slave.dll[function])(c, *args)

    def serialize(self, c, state):
        size = ctypes.c_size_t()
        self.call(c, "fmi3SerializedFMUStateSize", state, OUT(size))
        data = (ctypes.c_uint8 * size.value)()
        self.call(c, "fmi3SerializeFMUState", state, data, size)
        return bytes(data)


def _floats(vr, value=0.5):
    n = ctypes.c_size_t(0 if vr is None else 1)
    return (fmi3ValueReference * 1)(vr or 0), n, (fmi3Float64 * 1)(value), n


def _step(host, c, t):
    return host.call(c, "fmi3DoStep", fmi3Float64(t), fmi3Float64(1e-3), fmi3Boolean(True),
                     *(OUT(fmi3Boolean()) for _ in range(3)), OUT(fmi3Float64()))


def _into(host, state):
    """A new instance in ``state`` and the FMU's time there (None before initialisation)."""
    c = host.instantiate()
    if state == ERROR_STATE:  # a NaN input: fmi3Error, and the instance is Terminated
        host.call(c, "fmi3SetFloat64", *_floats(host.bad, float("nan")))
        return c, None
    if state == INSTANTIATED:
        return c, None
    host.call(c, "fmi3EnterInitializationMode", fmi3Boolean(False), fmi3Float64(0.0), fmi3Float64(0.0),
              fmi3Boolean(False), fmi3Float64(0.0))
    if state == INITIALIZATION:
        return c, None
    host.call(c, "fmi3ExitInitializationMode")
    _step(host, c, 0.0)
    if state == STEP_MODE:
        return c, 1e-3
    if state == TERMINATED:
        host.call(c, "fmi3Terminate")
        return c, 1e-3
    raise ValueError(state)


def _arguments(host, c, call, time):
    """Valid arguments of ``call`` for instance ``c`` (no value references for types the FMU lacks)."""
    empty = ((fmi3ValueReference * 1)(), ctypes.c_size_t(0))
    if call == "fmi3EnterInitializationMode":
        return fmi3Boolean(False), fmi3Float64(0.0), fmi3Float64(0.0), fmi3Boolean(False), fmi3Float64(0.0)
    if call == "fmi3DoStep":
        return (fmi3Float64(time or 0.0), fmi3Float64(1e-3), fmi3Boolean(True), *(OUT(fmi3Boolean()) for _ in range(3)),
                OUT(fmi3Float64()))
    if call in ("fmi3GetFloat64", "fmi3SetFloat64"):
        return _floats(host.output if call == "fmi3GetFloat64" else host.input)
    if call[4:7] in ("Get", "Set") and call[7:] in ("Int32", "Boolean", "String"):
        ctype = {"Int32": ctypes.c_int32, "Boolean": fmi3Boolean, "String": ctypes.c_char_p}[call[7:]]
        return (*empty, (ctype * 1)(), ctypes.c_size_t(0))
    if call == "fmi3SetDebugLogging":
        return fmi3Boolean(True), ctypes.c_size_t(0), None
    if call in ("fmi3GetDirectionalDerivative", "fmi3GetAdjointDerivative"):
        vr, x = (fmi3ValueReference * 1)(host.output), (fmi3Float64 * 1)(1.0)
        one = ctypes.c_size_t(1)
        return vr, one, (fmi3ValueReference * 1)(host.bad), one, x, one, (fmi3Float64 * 1)(), one
    if call == "fmi3GetOutputDerivatives":
        one = ctypes.c_size_t(1)
        return (fmi3ValueReference * 1)(host.output), one, (ctypes.c_int32 * 1)(1), (fmi3Float64 * 1)(), one
    if call == "fmi3GetClock":
        return (fmi3ValueReference * 1)(host.output), ctypes.c_size_t(1), (fmi3Boolean * 1)()
    if call == "fmi3UpdateDiscreteStates":
        return (*(OUT(fmi3Boolean()) for _ in range(5)), OUT(fmi3Float64()))
    if call == "fmi3GetContinuousStateDerivatives":
        return (fmi3Float64 * 5)(), ctypes.c_size_t(5)
    if call == "fmi3GetNumberOfContinuousStates":
        return (OUT(ctypes.c_size_t()),)
    if call.startswith("fmi3") and "FMUState" in call:
        state = ctypes.c_void_p()
        if call == "fmi3GetFMUState":
            return (OUT(state),)
        host.call(c, "fmi3GetFMUState", OUT(state))
        if call == "fmi3SetFMUState":
            return (state,)
        if call == "fmi3FreeFMUState":
            return (OUT(state),)
        if call == "fmi3SerializedFMUStateSize":
            return state, OUT(ctypes.c_size_t())
        data = host.serialize(c, state)
        if call == "fmi3SerializeFMUState":
            return state, (ctypes.c_uint8 * len(data))(), ctypes.c_size_t(len(data))
        return (ctypes.c_uint8 * len(data)).from_buffer_copy(data), ctypes.c_size_t(len(data)), OUT(state)
    return ()  # the life-cycle calls


def state_table(fmu_path):
    """Rows (state, call, allowed, status, errors logged by the call) for every pair."""
    rows = []
    with tempfile.TemporaryDirectory(prefix="wmr-table3-") as tmp:
        host = Host(fmu_path, extract(str(fmu_path), unzipdir=tmp))
        for state in REACHABLE:
            for call in ALLOWED_IN:
                c, time = _into(host, state)
                args = _arguments(host, c, call, time)
                mark = len(host.messages)
                status = host.call(c, call, *args)
                errors = [text for level, text in host.messages[mark:] if level >= 3]
                rows.append({"state": state, "call": call, "allowed": state in ALLOWED_IN[call],
                             "status": STATUS_NAMES[status], "errors": errors})
                host.call(c, "fmi3FreeInstance")
        host.slave.freeLibrary()
    return {"fmu": host.md.modelName, "runtime": "native", "fmi": 3, "rows": rows}
