"""Generic FMI 2.0 co-simulation glue shared by the controller and plant slaves.

This module is copied into each FMU's bundled package (``resources/wmr_<lib>_<hash>/``) by
:mod:`fmu_src.build`, so every FMU carries its own copy under its own name. It imports only
the standard library and pythonfmu.

What pythonfmu 0.7.0's C wrapper can report decides the error handling here: a Python
exception in any callback becomes fmi2Fatal and destroys the instance; ``do_step`` returning
False becomes fmi2Discard; every other callback can only return fmi2OK. So no callback lets
an exception escape. A bad call logs a message with status fmi2Error that names the variable
and latches the instance into an error state (FMI 2.0: after fmi2Error only reset, restoring
an earlier state or freeing is allowed); every later ``doStep`` then returns fmi2Discard, until
fmi2Reset or fmi2SetFMUstate with a state saved before the error.
"""

import atexit
import ctypes
import json
import math
import os
import sys
import threading

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Real, String
from pythonfmu.enums import Fmi2Status

TIME_TOLERANCE = 1e-9  # relative (absolute below 1 s): doStep must start where the last one ended
STATE_FORMAT = 1  # bump when the layout of the saved FMU state changes
MAX_READERS = 64  # cached fmi2GetReal value-reference sets per instance


def repay_pythonfmu_reference(resources):
    """Give back the reference to the entry script's globals that fmi2Instantiate released.

    pythonfmu 0.7.0's findClass calls Py_DECREF on the borrowed result of PyModule_GetDict
    once per instantiation; without this the dict is freed after a few instances and the
    host crashes. Called from ``__init__``, which the wrapper runs right after findClass.
    The builder and fmi2Reset also run ``__init__`` without that decref: their extra
    reference is a harmless leak of one count.
    """
    try:
        with open(os.path.join(resources or "", "slavemodule.txt")) as f:
            name = f.readline().strip()
    except OSError:
        return  # not instantiated by the wrapper (pythonfmu's builder has no slavemodule.txt yet)
    module = sys.modules.get(name)
    if module is not None:
        ctypes.pythonapi.Py_IncRef(ctypes.py_object(vars(module)))


_DEFUSED = set()  # wrapper binaries whose exit-time use-after-free is taken care of


def defuse_wrapper_exit(resources, model_identifier):
    """Release pythonfmu's interpreter holder while Python exits, before the C exit handlers.

    pythonfmu 0.7.0's wrapper keeps a static ``std::shared_ptr<PyState>``, and also resets it
    from an ``__attribute__((destructor))`` function. The library cannot be unloaded (its
    STB_GNU_UNIQUE symbols make it NODELETE, so fmi2FreeInstance + dlclose changes nothing) and
    at process exit the C++ static destructor frees the control block first; the destructor
    function then decrements the use count inside the freed 128-byte block (valgrind: invalid
    read in finalizePythonInterpreter, 8 bytes inside a block freed by __run_exit_handlers).
    That write lands in glibc's free-list pointers or in a reused chunk: mostly harmless, now
    and then "corrupted double-linked list" and an abort at exit. Calling the library's own
    exported ``finalizePythonInterpreter`` from a Python atexit handler empties the pointer
    while it is still valid, so both C exit steps find it empty.

    Only when the interpreter is finalised on the process's main thread: a native host whose
    interpreter the wrapper started finalises it from the wrapper's own thread, inside the
    shared_ptr's destructor, where resetting it again would re-enter that destructor.
    """
    if not sys.platform.startswith("linux") or not resources:
        return
    binary = os.path.join(resources, os.pardir, "binaries", "linux64", f"{model_identifier}.so")
    key = os.path.realpath(binary)
    if key in _DEFUSED:
        return
    try:
        # the handle is taken now, while the file certainly exists: hosts often delete the
        # extracted FMU before they exit, and the library stays loaded (NODELETE) anyway
        release = ctypes.CDLL(binary, mode=os.RTLD_NOLOAD).finalizePythonInterpreter
    except (OSError, AttributeError):
        return  # not pythonfmu's wrapper loaded from this FMU's binaries/ (e.g. pythonfmu's builder)
    _DEFUSED.add(key)
    atexit.register(_release_at_exit, release)


def _release_at_exit(release):
    if threading.get_native_id() == os.getpid():
        release()


class AdapterSlave(Fmi2Slave):
    """A slave whose variables come from a library's parameter and signal tables.

    Subclasses set the class attributes and implement :meth:`_build`, :meth:`_start`,
    :meth:`_step`, :meth:`_model_state` and :meth:`_restore_model`.

    Attributes
    ----------
    parameter_table : tuple of Parameter
        The library's table; every entry becomes a fixed parameter.
    input_table : tuple of (name, description)
        Real continuous inputs, in the order the library takes them.
    """

    parameter_table = ()
    input_table = ()

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        repay_pythonfmu_reference(self.resources)
        defuse_wrapper_exit(self.resources, self.modelName)
        self._params = {p.name: p.default for p in self.parameter_table}
        # inputs as a list in the order of input_table, which is the order the library takes them
        self._input_names = tuple(name for name, _ in self.input_table)
        self._inputs = [0.0] * len(self._input_names)
        self._start_time = 0.0
        self._time = None  # None until exitInitializationMode succeeds: the "initialised" flag
        self._error = None  # first error message; set = the instance refuses to step
        # a model built from the defaults, so that outputs read as the library's reset values
        # before exitInitializationMode; it is rebuilt from the actual parameters there
        self._model_params = dict(self._params)
        self._model = self._build(self._model_params)
        self._getters = {}
        self._setters = {}
        self._input_slots = {}  # valueReference -> index in self._inputs, for the fast fmi2SetReal
        self._readers = {}  # tuple of valueReferences -> function returning their values, for fmi2GetReal
        for index, (name, description) in enumerate(self.input_table):
            vr = self._add(Real, name, description, Fmi2Causality.input, Fmi2Variability.continuous,
                           (lambda i=index: self._inputs[i]), (lambda value, i=index: self._set_input(i, value)))
            self._input_slots[vr] = index
        self._register_outputs()
        for spec in self.parameter_table:
            kind = Boolean if isinstance(spec.default, bool) else String if isinstance(spec.default, str) else Real
            self._add(kind, spec.name, spec.description, Fmi2Causality.parameter, Fmi2Variability.fixed,
                      (lambda n=spec.name: self._params[n]), (lambda value, n=spec.name: self._set_parameter(n, value)))

    # -- hooks for the subclasses ------------------------------------------------------------

    def _register_outputs(self):
        raise NotImplementedError

    def _build(self, params):
        """The library object for ``params`` (a dict of checked values)."""
        raise NotImplementedError

    def _start(self, model, start_time):
        """Bring a freshly built ``model`` to the start time (exitInitializationMode)."""
        raise NotImplementedError

    def _step(self, t, h):
        """Advance the model over [t, t + h] with the current inputs."""
        raise NotImplementedError

    def _model_state(self):
        return self._model.get_state()

    def _restore_model(self, state):
        self._model.set_state(state)

    # -- variables -----------------------------------------------------------------------------

    def _add(self, kind, name, description, causality, variability, getter, setter=None):
        """Register a variable with explicit getter/setter (no attribute lookup by name); returns its valueReference."""
        var = kind(name, causality=causality, variability=variability, description=description,
                   getter=getter, setter=setter)
        self.register_variable(var, nested=False)
        self._getters[var.value_reference] = (kind, getter)
        if setter is not None:
            self._setters[var.value_reference] = (kind, setter)
        return var.value_reference

    def _set_input(self, index, value):
        value = float(value)
        if not math.isfinite(value):
            raise ValueError(f"input {self._input_names[index]} = {value!r} rejected: inputs must be finite")
        self._inputs[index] = value

    def _set_parameter(self, name, value):
        if self._time is not None:
            raise ValueError(f"parameter {name} is fixed: it cannot be set after exitInitializationMode "
                             "(use fmi2Reset, then set it before initialisation)")
        self._params[name] = self.check_parameter(name, value)

    @staticmethod
    def check_parameter(name, value):
        raise NotImplementedError

    def _describe(self, vr):
        var = self.vars.get(vr)
        return f"{var.name} (valueReference {vr})" if var is not None else f"valueReference {vr}"

    def _set(self, kind, vrs, values):
        for vr, value in zip(vrs, values):
            try:
                entry = self._setters.get(vr)
                if entry is None or entry[0] is not kind:
                    raise ValueError(f"{self._describe(vr)} cannot be set with fmi2Set{kind.__name__}: "
                                     "it is not a settable variable of that type")
                entry[1](value)
            except Exception as error:  # every failure becomes a logged, latched error
                self._fail(f"fmi2Set{kind.__name__}: {error}")

    def _get(self, kind, vrs, fallback):
        values = []
        for vr in vrs:
            try:
                entry = self._getters.get(vr)
                if entry is None or entry[0] is not kind:
                    raise ValueError(f"{self._describe(vr)} is not a {kind.__name__} variable of this FMU")
                values.append(entry[1]())
            except Exception as error:
                self._fail(f"fmi2Get{kind.__name__}: {error}")
                values.append(fallback)
        return values

    def set_real(self, vrs, values):
        # fast path for what a master does every step: finite values into inputs. Anything else
        # (or the first bad value) falls back to the checked path, which logs and latches;
        # values set before the fallback are set again there, with the same result.
        slots, inputs = self._input_slots, self._inputs
        try:
            for vr, value in zip(vrs, values):
                if value - value != 0.0:  # NaN or infinite
                    raise ValueError
                inputs[slots[vr]] = value
        except (KeyError, TypeError, ValueError):
            self._set(Real, vrs, values)

    def set_boolean(self, vrs, values):
        self._set(Boolean, vrs, values)

    def set_string(self, vrs, values):
        self._set(String, vrs, values)

    def set_integer(self, vrs, values):
        for vr in vrs:
            self._fail(f"fmi2SetInteger: {self._describe(vr)} is not an Integer variable (this FMU has none)")

    def get_real(self, vrs):
        key = tuple(vrs)
        reader = self._readers.get(key)
        if reader is None:
            reader = self._output_reader(key) or (lambda: self._get(Real, key, math.nan))
            if len(self._readers) < MAX_READERS:  # a host asking random sets must not grow memory
                self._readers[key] = reader
        return reader()

    def _output_reader(self, vrs):
        """A function returning the values of the Real outputs ``vrs`` without per-value checks,
        or None if ``vrs`` is not a set of Real outputs (then the checked path serves it).

        Subclasses fill ``self._output_keys`` (valueReference -> attribute name or index), set
        ``output_getter`` (operator.attrgetter or itemgetter) and give ``_output_source``."""
        try:
            keys = [self._output_keys[vr] for vr in vrs]
        except KeyError:
            return None
        read, source = self.output_getter(*keys), self._output_source(keys)
        if len(keys) == 1:
            return lambda: [read(source())]
        return lambda: list(read(source()))

    def _output_source(self, keys):
        """A function returning the object that ``output_getter(*keys)`` reads."""
        raise NotImplementedError

    def get_boolean(self, vrs):
        return self._get(Boolean, vrs, False)

    def get_string(self, vrs):
        return self._get(String, vrs, "")

    def get_integer(self, vrs):
        for vr in vrs:
            self._fail(f"fmi2GetInteger: {self._describe(vr)} is not an Integer variable (this FMU has none)")
        return [0] * len(vrs)

    # -- errors --------------------------------------------------------------------------------

    def _log(self, message, status):
        # the wrapper passes the text to the host logger as a printf format string
        self.log(str(message).replace("%", "%%"), status)

    def _fail(self, message):
        """Log ``message`` as an error and latch it; returns False for do_step."""
        self._log(message, Fmi2Status.error)
        if self._error is None:
            self._error = str(message)
        return False

    # -- life cycle ----------------------------------------------------------------------------

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        try:
            if self._time is not None:
                raise ValueError("fmi2SetupExperiment after exitInitializationMode is not allowed")
            if not math.isfinite(start_time):
                raise ValueError(f"fmi2SetupExperiment: startTime = {start_time!r} must be finite")
            self._start_time = float(start_time)
        except Exception as error:
            self._fail(str(error))

    def enter_initialization_mode(self):
        if self._time is not None:
            self._fail("fmi2EnterInitializationMode: the instance is already initialised")

    def exit_initialization_mode(self):
        try:
            if self._error is not None:
                raise ValueError(f"not initialised because of an earlier error: {self._error}")
            if self._time is not None:
                # FMI 2.0 allows it only in initialisation mode; rebuilding here would silently
                # restart the model at the start time in the middle of a run
                raise ValueError("the instance is already initialised (use fmi2Reset to start again)")
            params = dict(self._params)
            model = self._build(params)
            self._start(model, self._start_time)
            self._model, self._model_params = model, params
            self._time = self._start_time
        except Exception as error:
            self._fail(f"fmi2ExitInitializationMode: {error}")

    def do_step(self, current_time, step_size):
        try:
            now = self._time
            # the common case in one test: no error, initialised, a positive finite step that starts
            # where the last one ended (NaN fails every comparison); anything else is diagnosed below
            if (self._error is None and now is not None and 0.0 < step_size < math.inf
                    and abs(current_time - now) <= TIME_TOLERANCE * max(1.0, abs(now))):
                self._step(current_time, step_size)
                self._time = current_time + step_size  # the master's clock, not a running sum
                return True
            if self._error is not None:
                self._log(f"fmi2DoStep refused: the instance is in error since: {self._error}", Fmi2Status.error)
                return False
            if self._time is None:
                return self._fail("fmi2DoStep before fmi2ExitInitializationMode")
            if not (math.isfinite(step_size) and step_size > 0.0):
                return self._fail(f"fmi2DoStep: communicationStepSize = {step_size!r} s must be positive and finite")
            # what the common case leaves: a start that is not where the last step ended
            return self._fail(f"fmi2DoStep: currentCommunicationPoint = {current_time!r} s does not match "
                              f"the time of this FMU, {self._time!r} s")
        except Exception as error:
            return self._fail(f"fmi2DoStep at t = {current_time!r} s, h = {step_size!r} s: {error}")

    # -- FMU state -----------------------------------------------------------------------------

    def _get_fmu_state(self):
        # plain values only (tuples, floats, strings, bools, None), so a state can be restored
        # any number of times and serialises through JSON without loss
        try:
            return {"fmu": self.modelName, "format": STATE_FORMAT, "time": self._time,
                    "start_time": self._start_time, "error": self._error, "parameters": dict(self._params),
                    "model_parameters": dict(self._model_params),
                    "inputs": dict(zip(self._input_names, self._inputs)),
                    "model": self._model_state()}
        except Exception as error:
            self._fail(f"fmi2GetFMUstate: {error}")
            return {"invalid": str(error)}

    def _set_fmu_state(self, state):
        try:
            if state.get("fmu") != self.modelName or state.get("format") != STATE_FORMAT:
                raise ValueError(f"not a saved state of {self.modelName} (format {STATE_FORMAT}): "
                                 f"{state.get('invalid', 'foreign or corrupt state')}")
            model_params = dict(state["model_parameters"])
            if model_params != self._model_params:
                # a state from another parameter set (e.g. deserialized into a fresh instance):
                # the library precomputes constants from its parameters, so rebuild it
                self._model = self._build(model_params)
                self._model_params = model_params
            # if this fails the error is latched below, so a half-restored model never steps
            self._restore_model(state["model"])
            self._params = dict(state["parameters"])
            self._inputs = [float(state["inputs"][name]) for name in self._input_names]
            self._time, self._start_time, self._error = state["time"], state["start_time"], state["error"]
        except Exception as error:
            self._fail(f"fmi2SetFMUstate: {error}")

    @staticmethod
    def _fmu_state_to_bytes(state):
        return json.dumps(state, sort_keys=True).encode("utf-8")

    @staticmethod
    def _fmu_state_from_bytes(data):
        # no instance to log to here: a bad blob becomes a marker that _set_fmu_state reports
        try:
            state = json.loads(bytes(data).decode("utf-8"))
            return state if isinstance(state, dict) else {"invalid": "serialized state is not an object"}
        except Exception as error:
            return {"invalid": f"cannot deserialize the FMU state: {error}"}
