"""The FMI 3.0 calls behind the fuzzer's FMI 2.0 vocabulary (tests/helpers/fuzz_driver.py).

The fuzzer and its model speak FMI 2.0 co-simulation: operations, call names and states of
:mod:`fmi2_states`. For an FMI 3.0 FMU, :class:`Dialect` turns each such call into its FMI 3.0
counterpart (the arguments FMI 3.0 adds: the number of values, fmi3DoStep's outputs, C bools for
Booleans) and answers the model's question "is this call allowed in this state" from the FMI 3.0
table written from the standard (:mod:`fmi3_states`), with the model's states mapped to FMI 3.0's.
What behaves differently is said by the policy :data:`NATIVE3`: a discarded step leaves the FMU
as before the call, in Step Mode (FMI 3.0 has no stepFailed); fmi3Error leads to Terminated,
which allows what FMI 2.0's state "error" allows.
"""

import ctypes

from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64, fmi3IntermediateUpdateCallback, fmi3LogMessageCallback

import fmi2_states
import fmi3_states
from fmi2_states import StatusPolicy

NATIVE3 = StatusPolicy(name="native-fmi3", deserialize_validates=True, discard_keeps_state=True)

# the model's states (fmi2_states) as FMI 3.0 names them; stepFailed is never entered
STATES = {fmi2_states.INSTANTIATED: fmi3_states.INSTANTIATED, fmi2_states.INITIALIZATION: fmi3_states.INITIALIZATION,
          fmi2_states.STEP_COMPLETE: fmi3_states.STEP_MODE, fmi2_states.TERMINATED: fmi3_states.TERMINATED,
          fmi2_states.ERROR_STATE: fmi3_states.ERROR_STATE}

_SIZED = {"fmi2GetReal": "fmi3GetFloat64", "fmi2SetReal": "fmi3SetFloat64", "fmi2GetInteger": "fmi3GetInt32",
          "fmi2SetInteger": "fmi3SetInt32", "fmi2GetString": "fmi3GetString", "fmi2SetString": "fmi3SetString"}
_RENAMED = {"fmi2ExitInitializationMode": "fmi3ExitInitializationMode", "fmi2Terminate": "fmi3Terminate",
            "fmi2Reset": "fmi3Reset", "fmi2FreeInstance": "fmi3FreeInstance", "fmi2SetDebugLogging": "fmi3SetDebugLogging",
            "fmi2GetFMUstate": "fmi3GetFMUState", "fmi2SetFMUstate": "fmi3SetFMUState",
            "fmi2FreeFMUstate": "fmi3FreeFMUState", "fmi2SerializedFMUstateSize": "fmi3SerializedFMUStateSize",
            "fmi2SerializeFMUstate": "fmi3SerializeFMUState", "fmi2DeSerializeFMUstate": "fmi3DeserializeFMUState",
            "fmi2EnterInitializationMode": "fmi3EnterInitializationMode", "fmi2DoStep": "fmi3DoStep",
            "fmi2GetBoolean": "fmi3GetBoolean", "fmi2SetBoolean": "fmi3SetBoolean", **_SIZED}

# the calls of the FMI 3.0 table the fuzzer's "inquire" operation tries (none changes the state)
INQUIRIES = ("fmi3SetDebugLogging", "fmi3GetDirectionalDerivative", "fmi3GetAdjointDerivative",
             "fmi3GetOutputDerivatives", "fmi3EnterEventMode", "fmi3EnterStepMode", "fmi3UpdateDiscreteStates",
             "fmi3EnterConfigurationMode", "fmi3ExitConfigurationMode", "fmi3GetClock")


class Dialect:
    """FMI 3.0 for the fuzzer's Host: instantiation, translated calls, the allowed states."""

    name = "fmi3"

    def __init__(self, md, unzip_dir, on_message):
        self.md = md
        self.slave = FMU3Slave(guid=md.guid, unzipDirectory=unzip_dir, modelIdentifier=md.coSimulation.modelIdentifier)
        self.logger = fmi3LogMessageCallback(lambda env, status, category, text:
                                             on_message(status, text.decode(errors="replace") if text else ""))
        self.no_update = fmi3IntermediateUpdateCallback()
        self.start_time = {}  # fmi3EnterInitializationMode takes what FMI 2.0's fmi2SetupExperiment set
        self._functions = {}

    def function(self, name):
        """The raw function, unprototyped (fmpy's prototypes refuse some valid ctypes arrays): every
        argument must be a ctypes object, the instance a c_void_p."""
        if name not in self._functions:
            self._functions[name] = self.slave.dll[name]
        return self._functions[name]

    def instantiate(self, name):
        return self.slave._functions["fmi3InstantiateCoSimulation"](
            name.encode(), self.md.guid.encode(), b"", False, True, False, False, None, 0, None, self.logger,
            self.no_update)

    def setup(self, component, start_time):
        """What fmi2SetupExperiment does: the start time, for fmi3EnterInitializationMode to pass."""
        self.start_time[component] = start_time

    def call(self, component, function, *args):
        """(FMI 3.0 name, status) of the FMI 2.0 ``function`` called with FMI 2.0 ``args``."""
        start = self.start_time.get(component, 0.0)
        component = ctypes.c_void_p(component)
        if function.startswith("fmi3"):  # an FMI 3.0 call of the table (the inquiries)
            return function, self.function(function)(component, *args)
        name = _RENAMED[function]
        if function in _SIZED:
            return name, self.function(name)(component, *args, args[1])
        if function in ("fmi2GetBoolean", "fmi2SetBoolean"):
            vr, n, values = args
            flags = (fmi3Boolean * max(1, n.value))(*(bool(v) for v in values[:n.value]))
            status = self.function(name)(component, vr, n, flags, n)
            if function == "fmi2GetBoolean":
                for i in range(n.value):
                    values[i] = int(flags[i])
            return name, status
        if function == "fmi2EnterInitializationMode":
            return name, self.function(name)(component, fmi3Boolean(False), fmi3Float64(0.0), fmi3Float64(start),
                                             fmi3Boolean(False), fmi3Float64(0.0))
        if function == "fmi2DoStep":
            outputs = (fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), fmi3Float64())
            return name, self.function(name)(component, *args[:2], fmi3Boolean(True),
                                             *(ctypes.byref(x) for x in outputs))
        return name, self.function(name)(component, *args)

    def allowed(self, call, state):
        """Whether FMI 3.0 allows the counterpart of FMI 2.0 ``call`` (or an FMI 3.0 call) in the model's ``state``."""
        if call == "fmi2SetupExperiment":  # no FMI 3.0 call: the start time waits for the initialisation
            return state == fmi2_states.INSTANTIATED
        name = call if call.startswith("fmi3") else _RENAMED[call]
        return STATES[state] in fmi3_states.ALLOWED_IN[name] and name not in fmi3_states.NOT_PROVIDED

    @staticmethod
    def inquiry_args(call, vr):
        """Valid arguments (after the instance) for one of :data:`INQUIRIES`; ``vr`` a Float64 output."""
        one, ref, value = ctypes.c_size_t(1), (ctypes.c_uint * 1)(vr), (fmi3Float64 * 1)(1.0)
        return {
            "fmi3SetDebugLogging": (fmi3Boolean(True), ctypes.c_size_t(0), None),
            "fmi3GetDirectionalDerivative": (ref, one, ref, one, value, one, (fmi3Float64 * 1)(), one),
            "fmi3GetAdjointDerivative": (ref, one, ref, one, value, one, (fmi3Float64 * 1)(), one),
            "fmi3GetOutputDerivatives": (ref, one, (ctypes.c_int32 * 1)(1), (fmi3Float64 * 1)(), one),
            "fmi3UpdateDiscreteStates": (*(ctypes.byref(fmi3Boolean()) for _ in range(5)),
                                         ctypes.byref(fmi3Float64())),
            "fmi3GetClock": (ref, one, (fmi3Boolean * 1)()),
        }.get(call, ())
