"""Generic FMI 2.0 co-simulation glue shared by the controller and plant slaves.

This module is copied into each FMU's bundled package (``resources/wmr_<lib>_<hash>/``) by
:mod:`fmu_src.build`, so every FMU carries its own copy under its own name. It imports only
the standard library and pythonfmu.

What pythonfmu 0.7.0's C wrapper can report decides the error handling here: a Python
exception in any callback becomes fmi2Fatal and destroys the instance; ``do_step`` returning
False becomes fmi2Discard; every other callback can only return fmi2OK. So no callback lets
an exception escape. A bad call logs a message with status fmi2Error that names the variable
and puts the instance into FMI's ``error`` state, as if it had returned fmi2Error.

The instance follows the FMI 2.0 co-simulation calling sequence (FMI 2.0.4, section 4.2.4):
a call the standard forbids in the current state (:data:`ALLOWED_IN`) is not carried out; it
logs an error naming the call and the state and moves the instance to ``error``. There every
later ``doStep`` returns fmi2Discard and logs why, until fmi2Reset or fmi2SetFMUstate with a
state saved before the error. A step refused for its arguments or by the model returns
fmi2Discard and leaves the instance in ``stepFailed`` (fmi2Terminate is still allowed there).
"""

import atexit
import ctypes
import json
import math
import os
import sys
import threading

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

TIME_TOLERANCE = 1e-9  # relative (absolute below 1 s): doStep must start where the last one ended
STATE_FORMAT = 8  # bump when the layout of the saved FMU state changes (8: each controller law its own state)
MAX_READERS = 64  # cached fmi2GetReal value-reference sets per instance

# FMI 2.0 co-simulation states; stepInProgress and stepCanceled are never entered (no
# asynchronous steps). Interned strings: the per-step checks compare them by identity.
INSTANTIATED, INITIALIZATION, STEP_COMPLETE, STEP_FAILED, TERMINATED, ERROR = (
    "instantiated", "initializationMode", "stepComplete", "stepFailed", "terminated", "error")
_ANY = frozenset((INSTANTIATED, INITIALIZATION, STEP_COMPLETE, STEP_FAILED, TERMINATED, ERROR))
_GETTABLE = _ANY - {INSTANTIATED}
_SETTABLE = frozenset((INSTANTIATED, INITIALIZATION, STEP_COMPLETE))
# the states in which FMI 2.0 allows each call the slave is asked about that some state forbids
# (fmi2Reset and the FMU-state functions are allowed in every state reached here;
# fmi2SetDebugLogging and the serialisation are answered by the wrapper); which variables a
# setter may set in each state (footnotes of the standard's table) is checked per variable
ALLOWED_IN = {
    "fmi2SetupExperiment": frozenset((INSTANTIATED,)),
    "fmi2EnterInitializationMode": frozenset((INSTANTIATED,)),
    "fmi2ExitInitializationMode": frozenset((INITIALIZATION,)),
    "fmi2DoStep": frozenset((STEP_COMPLETE,)),
    "fmi2Terminate": frozenset((STEP_COMPLETE, STEP_FAILED)),
    **{f"fmi2Get{kind}": _GETTABLE for kind in ("Real", "Integer", "Boolean", "String")},
    **{f"fmi2Set{kind}": _SETTABLE for kind in ("Real", "Integer", "Boolean", "String")},
}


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


class WarningRefused(ValueError):
    """A call that completed with a warning, refused as fmi.warning_status = 'discard' asks."""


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
    input_starts : tuple of float
        Their start values (modelDescription.xml), what they hold until a host sets them; default 0.
    """

    parameter_table = ()
    input_table = ()
    input_starts = ()
    discards = ()  # what the library raises for a step it cannot take that is no error: logged as a discard

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        repay_pythonfmu_reference(self.resources)
        defuse_wrapper_exit(self.resources, self.modelName)
        self._params = {p.name: p.default for p in self.parameter_table}
        # inputs as a list in the order of input_table, which is the order the library takes them
        self._input_names = tuple(name for name, _ in self.input_table)
        self._inputs = list(self.input_starts or (0.0,) * len(self._input_names))
        self._start_time = 0.0
        self._time = None  # the FMU's time, None until exitInitializationMode succeeds
        self._state = INSTANTIATED  # FMI 2.0 co-simulation state
        self._error = None  # the first error or refused step: why the instance is in error or stepFailed
        # a model built from the defaults, so that outputs read as the library's reset values
        # before exitInitializationMode; it is rebuilt from the actual parameters there
        self._model_params = dict(self._params)
        self._model = self._build(self._model_params)
        self._previewed = None  # (parameters, start time) of the model last built for outputs_in_initialization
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
            kind = (Boolean if isinstance(spec.default, bool) else String if isinstance(spec.default, str)
                    else Integer if isinstance(spec.default, int) else Real)
            self._add(kind, spec.name, spec.description, Fmi2Causality.parameter, Fmi2Variability.fixed,
                      (lambda n=spec.name: self._params[n]), (lambda value, n=spec.name: self._set_parameter(n, value)))

    def to_xml(self, model_options=None):
        # pythonfmu's builder reads the start values through the getters of a just instantiated
        # slave, which FMI forbids a host; the builder is not a host, so it may
        state, self._state = self._state, INITIALIZATION
        try:
            return super().to_xml(model_options or {})
        finally:
            self._state = state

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

    def _refused(self, call):
        """Whether FMI 2.0 forbids ``call`` in the current state; if so it is logged as an error
        and the instance goes to ``error`` (what fmi2Error would mean, had pythonfmu let us return it)."""
        if self._state in ALLOWED_IN[call]:
            return False
        since = f" (since: {self._error})" if self._error is not None else ""
        self._fail(f"{call} is not allowed in state {self._state}{since}: refused (FMI 2.0 co-simulation "
                   "calling sequence; fmi2Reset or fmi2SetFMUstate leave it)")
        return True

    def _set(self, kind, vrs, values):
        if self._refused(f"fmi2Set{kind.__name__}"):
            return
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
        if self._refused(f"fmi2Get{kind.__name__}"):
            return [fallback] * len(vrs)
        values = []
        for vr in vrs:
            try:
                entry = self._getters.get(vr)
                if entry is None or entry[0] is not kind:
                    raise ValueError(f"{self._describe(vr)} is not a variable of type {kind.__name__} of this FMU")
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
            if self._state not in _SETTABLE:
                raise ValueError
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
        self._set(Integer, vrs, values)

    # True for a model whose outputs need no inputs (the plant, the reference): in initialisation mode they read
    # as the model's for the parameters set so far at the start time (_preview), for hosts that pass values
    # before exitInitializationMode (a Jacobi master such as libcosim's, ecos); a refusal leaves them as they
    # were, exitInitializationMode reports it
    outputs_in_initialization = False

    def _preview(self, model, start_time):
        """Bring a model freshly built from the parameters set so far to the start time (outputs_in_initialization)."""

    def get_real(self, vrs):
        if self._state is INSTANTIATED:
            return self._get(Real, vrs, math.nan)  # refused, logged
        if (self._state is INITIALIZATION and self.outputs_in_initialization
                and self._previewed != (self._params, self._start_time)):
            # built once per set of parameters, not at every read (a CSV reference is fitted when built)
            self._previewed = (dict(self._params), self._start_time)
            try:
                model = self._build(dict(self._params))
                self._preview(model, self._start_time)
            except Exception:
                model = None
            if model is not None:
                self._model, self._model_params = model, dict(self._params)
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
        return self._get(Integer, vrs, 0)

    # -- errors --------------------------------------------------------------------------------

    def _log(self, message, status):
        # the wrapper passes the text to the host logger as a printf format string
        self.log(str(message).replace("%", "%%"), status)

    def _warn(self, messages, refuse=False):
        """Log each of the library's ``messages`` as a warning (the call is done: pythonfmu can only return
        fmi2OK, so the log line is what the host gets) and empty the list; with ``refuse``
        (fmi.warning_status = 'discard') raise instead: the step is fmi2Discard, the start an error."""
        said, messages[:] = list(messages), []
        if refuse:
            raise WarningRefused(f"{'; '.join(said)} (refused: fmi.warning_status = 'discard')")
        for message in said:
            self._log(message, Fmi2Status.warning)

    def _fail(self, message, state=ERROR, status=Fmi2Status.error):
        """Log ``message`` as an error (or ``status``) and move to ``state`` (error, or stepFailed for a
        refused step); the first such message is kept as the reason. Returns False for do_step."""
        self._log(message, status)
        if self._error is None:
            self._error = str(message)
        self._state = state
        return False

    # -- life cycle ----------------------------------------------------------------------------

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        if self._refused("fmi2SetupExperiment"):
            return
        try:
            if not math.isfinite(start_time):
                raise ValueError(f"fmi2SetupExperiment: startTime = {start_time!r} must be finite")
            self._start_time = float(start_time)
        except Exception as error:
            self._fail(str(error))

    def enter_initialization_mode(self):
        if not self._refused("fmi2EnterInitializationMode"):
            self._state = INITIALIZATION

    def exit_initialization_mode(self):
        # refused outside initialisation mode: a second call would otherwise rebuild the model
        # and silently restart it at the start time in the middle of a run
        if self._refused("fmi2ExitInitializationMode"):
            return
        try:
            params = dict(self._params)
            model = self._build(params)
            self._start(model, self._start_time)
            self._model, self._model_params = model, params
            self._time = self._start_time
            self._state = STEP_COMPLETE
        except Exception as error:
            self._fail(f"fmi2ExitInitializationMode: {error}")

    def terminate(self):
        if not self._refused("fmi2Terminate"):
            self._state = TERMINATED

    def do_step(self, current_time, step_size):
        try:
            now = self._time
            # the common case in one test: stepComplete, a positive finite step that starts where
            # the last one ended (NaN fails every comparison); anything else is diagnosed below
            if (self._state is STEP_COMPLETE and 0.0 < step_size < math.inf
                    and abs(current_time - now) <= TIME_TOLERANCE * max(1.0, abs(now))):
                self._step(current_time, step_size)
                self._time = current_time + step_size  # the master's clock, not a running sum
                return True
            if self._refused("fmi2DoStep"):
                return False
            if not (math.isfinite(step_size) and step_size > 0.0):
                return self._fail(f"fmi2DoStep: communicationStepSize = {step_size!r} s must be positive and finite",
                                  STEP_FAILED)
            # what the common case leaves: a start that is not where the last step ended
            return self._fail(f"fmi2DoStep: currentCommunicationPoint = {current_time!r} s does not match "
                              f"the time of this FMU, {self._time!r} s", STEP_FAILED)
        except Exception as error:
            return self._fail(f"fmi2DoStep at t = {current_time!r} s, h = {step_size!r} s: {error}", STEP_FAILED,
                              Fmi2Status.discard if isinstance(error, self.discards) else Fmi2Status.error)

    # -- FMU state -----------------------------------------------------------------------------

    def _get_fmu_state(self):
        # plain values only (tuples, floats, strings, bools, None), so a state can be restored
        # any number of times and serialises through JSON without loss
        try:
            return {"fmu": self.modelName, "format": STATE_FORMAT, "time": self._time, "state": self._state,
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
            self._previewed = None  # the model is the saved one now: an initialisation-mode read builds anew
            self._params = dict(state["parameters"])
            self._inputs = [float(state["inputs"][name]) for name in self._input_names]
            fmi_state = sys.intern(state["state"])
            if fmi_state not in _ANY:
                raise ValueError(f"unknown FMI state {fmi_state!r} in the saved state")
            self._time, self._start_time, self._error = state["time"], state["start_time"], state["error"]
            self._state = fmi_state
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
