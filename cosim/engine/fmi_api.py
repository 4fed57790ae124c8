"""What differs between FMI 2.0 and FMI 3.0 co-simulation for the master, in one place.

The master (:mod:`.master`) drives both versions with the same loop: it calls the raw FMI
functions that fmpy loaded, with arguments prepared once. What a version changes is named
here: fmpy's slave class, the instantiation and its logger, the names and ctypes of the
getters and setters (FMI 3.0's take the number of values too, and its Boolean is a C bool),
how initialisation is entered (FMI 3.0 passes the start and stop time to
fmi3EnterInitializationMode; FMI 2.0 has fmi2SetupExperiment), and fmi3DoStep's four output
arguments.
"""

import ctypes
import logging
import weakref
from dataclasses import dataclass, field

from fmpy.fmi2 import (FMU2Slave, calloc, fmi2Boolean, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Integer, fmi2Real, free)
from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64, fmi3Int32, fmi3LogMessageCallback
from fmpy.logging import addLoggerProxy

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Api:
    """One FMI version as the master sees it.

    Attributes
    ----------
    version : str
        ``fmiVersion`` of the model description ('2.0', '3.0').
    types : dict
        Variable type -> (ctypes element type, getter, setter) for the types that can be
        connected and recorded (String only through :attr:`set_string`).
    sized : bool
        Whether getters and setters take the number of values after the array (FMI 3.0).
    """

    version: str
    slave_class: type
    types: dict
    sized: bool
    set_string: str
    do_step: str
    terminate: str
    free_instance: str
    prefix: str = field(default="")

    def enter_initialization(self, instance, start_time, stop_time):
        """Set up the experiment and enter initialisation mode (stop time not enforced by the host)."""
        if self.version == "2.0":
            instance.call("fmi2SetupExperiment", 0, 0.0, start_time, 0, 0.0, time=start_time)
            instance.call("fmi2EnterInitializationMode", time=start_time)
        else:
            instance.call("fmi3EnterInitializationMode", fmi3Boolean(False), fmi3Float64(0.0),
                          fmi3Float64(start_time), fmi3Boolean(True), fmi3Float64(stop_time), time=start_time)

    def step_outputs(self):
        """The arguments fmi3DoStep writes after the three inputs (none for FMI 2.0)."""
        if self.version == "2.0":
            return ()
        values = (fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), fmi3Float64())
        return tuple(ctypes.byref(v) for v in values) + (values,)  # the last keeps them alive

    def array_args(self, vrs, values):
        """(value references, n[, n values]) after the instance, for a getter or setter."""
        n = ctypes.c_size_t(len(vrs))
        return (vrs, n, values, n) if self.sized else (vrs, n, values)

    def instantiate(self, slave, name, on_message):
        """Instantiate ``slave`` with logging on; ``on_message(status, text)`` gets its messages.

        Returns the objects that must stay alive while the instance does."""
        if self.version == "2.0":
            route = _Fmi2Route(on_message)
            callbacks = route.callbacks = fmi2CallbackFunctions()
            callbacks.logger = _FMI2_LOGGER
            callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            callbacks.componentEnvironment = id(route)
            _FMI2_ROUTES[id(route)] = route
            addLoggerProxy(ctypes.byref(callbacks))  # formats the variadic FMI message in C before Python sees it
            slave.instantiate(loggingOn=True, callbacks=callbacks)
            return route

        def log_message(env, status, category, message):
            on_message(status, message.decode(errors="replace") if message else "")

        slave.instantiate(loggingOn=True, logMessage=log_message)
        return slave.logMessage

    def claim_logger(self):
        """Point fmpy's FMI 2.0 logging proxy at this module's logger again, before an instance made
        earlier runs (another instantiation through fmpy may have pointed it elsewhere since)."""
        if self.version == "2.0":
            callbacks = fmi2CallbackFunctions()
            callbacks.logger = _FMI2_LOGGER
            addLoggerProxy(ctypes.byref(callbacks))


class _Fmi2Route:
    """Whose log an FMI 2.0 message is (:data:`_FMI2_ROUTES`), with the callbacks it must outlive."""

    def __init__(self, on_message):
        self.on_message = on_message


# componentEnvironment -> _Fmi2Route, for as long as the instance keeps its route
_FMI2_ROUTES = weakref.WeakValueDictionary()


def _route_fmi2_message(env, instance_name, status, category, message):
    text = message.decode(errors="replace") if message else ""
    target = _FMI2_ROUTES.get(env)
    if target is not None:
        target.on_message(status, text)
    else:  # an instance this module did not make, or one already freed
        log.debug("%s [%s] %s", instance_name.decode(errors="replace") if instance_name else "?", status, text)


# fmpy's logging proxy calls one Python logger for the whole process, the last one given to it, for every
# FMI 2.0 instance: the logger lives as long as the process (an instance kept for the next run may log after
# the instance made after it is freed) and the FMU's componentEnvironment says whose message it is
_FMI2_LOGGER = fmi2CallbackLoggerTYPE(_route_fmi2_message)


FMI2 = Api("2.0", FMU2Slave,
           {"Real": (fmi2Real, "fmi2GetReal", "fmi2SetReal"), "Integer": (fmi2Integer, "fmi2GetInteger", "fmi2SetInteger"),
            "Boolean": (fmi2Boolean, "fmi2GetBoolean", "fmi2SetBoolean")},
           sized=False, set_string="fmi2SetString", do_step="fmi2DoStep", terminate="fmi2Terminate",
           free_instance="fmi2FreeInstance", prefix="fmi2")
FMI3 = Api("3.0", FMU3Slave,
           {"Float64": (fmi3Float64, "fmi3GetFloat64", "fmi3SetFloat64"),
            "Int32": (fmi3Int32, "fmi3GetInt32", "fmi3SetInt32"),
            "Boolean": (fmi3Boolean, "fmi3GetBoolean", "fmi3SetBoolean")},
           sized=True, set_string="fmi3SetString", do_step="fmi3DoStep", terminate="fmi3Terminate",
           free_instance="fmi3FreeInstance", prefix="fmi3")
APIS = {api.version: api for api in (FMI2, FMI3)}
REAL_TYPES = ("Real", "Float64")  # the types the finiteness checks look at
# the Python values a parameter or input of each type may be given
PYTHON_TYPES = {"Real": (float, int), "Float64": (float, int), "Integer": (int,), "Int32": (int,), "Boolean": (bool,),
                "String": (str,)}


def api_of(md):
    """The :class:`Api` of an fmpy model description."""
    try:
        return APIS[md.fmiVersion]
    except KeyError:
        raise ValueError(f"FMI {md.fmiVersion} FMUs are not supported; the master runs FMI "
                         f"{' and '.join(APIS)} co-simulation FMUs") from None
