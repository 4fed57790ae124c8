"""One FMU instance driven call by call through its raw FMI 2.0 functions (either runtime).

For tests that check the status of each call and what the FMU logged, which fmpy's FMU2Slave
methods hide (they raise on a bad status and drop the log).
"""
import ctypes
from pathlib import Path

from fmpy import read_model_description
from fmpy.fmi2 import (FMU2Model, FMU2Slave, fmi2Boolean, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Integer, fmi2Real,
                       fmi2String, fmi2ValueReference)
from fmpy.logging import addLoggerProxy

OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3


class RawFmu:
    """``messages`` holds (status, category, message) of every logged line, in order.

    fmpy's logger proxy keeps one logger per process, the last instance's: with several instances
    alive at once, every instance's lines land in the newest one's ``messages``.
    """

    def __init__(self, fmu, unzipped, logging_on=True, name="raw", model_exchange=False):
        md = read_model_description(str(fmu))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        interface = md.modelExchange if model_exchange else md.coSimulation
        self.slave = (FMU2Model if model_exchange else FMU2Slave)(
            guid=md.guid, unzipDirectory=str(unzipped), modelIdentifier=interface.modelIdentifier, instanceName=name)
        self.fn = self.slave._functions
        self.messages = []
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(
            lambda env, _, status, category, message: self.messages.append((status, (category or b"").decode(),
                                                                            message.decode())))
        addLoggerProxy(ctypes.byref(self.callbacks))
        resources = (Path(unzipped) / "resources").as_uri().encode()
        self.c = self.fn["fmi2Instantiate"](name.encode(), 0 if model_exchange else 1, md.guid.encode(), resources,
                                            ctypes.byref(self.callbacks), 0, int(logging_on))
        assert self.c

    def __call__(self, function, *args):
        return self.fn[function](self.c, *args)

    def set(self, values):
        """Set each value by its type (str, bool, int as Integer, else Real); the worst status of the calls."""
        status = OK
        for name, value in values.items():
            vr = (fmi2ValueReference * 1)(self.vr[name])
            if isinstance(value, str):
                status = max(status, self("fmi2SetString", vr, ctypes.c_size_t(1), (fmi2String * 1)(value.encode())))
            elif isinstance(value, bool):
                status = max(status, self("fmi2SetBoolean", vr, ctypes.c_size_t(1), (fmi2Boolean * 1)(value)))
            elif isinstance(value, int):
                status = max(status, self("fmi2SetInteger", vr, ctypes.c_size_t(1), (fmi2Integer * 1)(value)))
            else:
                status = max(status, self("fmi2SetReal", vr, ctypes.c_size_t(1), (fmi2Real * 1)(value)))
        return status

    def set_real(self, name, value):
        return self.set({name: float(value)})

    def set_string(self, name, value):
        return self.set({name: str(value)})

    def get(self, names):
        values = (fmi2Real * len(names))()
        assert self("fmi2GetReal", (fmi2ValueReference * len(names))(*(self.vr[n] for n in names)),
                    ctypes.c_size_t(len(names)), values) == OK
        return list(values)

    def setup(self):
        assert self("fmi2SetupExperiment", 0, ctypes.c_double(0.0), ctypes.c_double(0.0), 0, ctypes.c_double(0.0)) == OK

    def init(self):
        self.setup()
        assert self("fmi2EnterInitializationMode") == OK
        return self("fmi2ExitInitializationMode")

    def step(self, t, h):
        return self("fmi2DoStep", ctypes.c_double(t), ctypes.c_double(h), 1)

    def logged(self, status):
        return [m for s, _, m in self.messages if s == status]

    def free(self):
        self.fn["fmi2FreeInstance"](self.c)
