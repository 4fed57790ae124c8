"""FMI interface fuzzer: random FMI 2.0 call sequences against one FMU, checked against a model.

Run it as a separate process, so that a crash of the FMU (a segfault in the C wrapper, an
abort) is a non-zero exit code of this process and not the death of the test runner::

    python tests/fuzz_driver.py build/fmus/WMRPlant.fmu --seed 1 --examples 200 --report out.json

It lives in ``tests/`` and not in the ``cosim`` package because it depends on hypothesis,
a test-only dependency, and is not part of what the wheel offers; the tests and
``benchmarks/bench_reliability.py`` run it by path. It is the FMI host itself: the FMU's
library is loaded into this process through fmpy, and the raw ctypes functions are called,
so every status comes back as the integer the FMU returned (fmpy's wrappers would raise).

Each hypothesis example instantiates the FMU, runs a sequence of calls drawn from
:data:`OPERATIONS` with random value references, values (NaN, +-inf, huge, tiny, subnormal)
and step sizes (0, negative, NaN, huge, tiny), then frees it. A small model of the FMU (its
mode, time, error latch, inputs, parameters and saved states) predicts what each call must
return; :data:`ALLOWED` is the table of statuses per call. The checks:

- every call returns a status in :data:`ALLOWED` (pythonfmu 0.7.0 can only return fmi2OK
  from calls other than fmi2DoStep, and OK or fmi2Discard from fmi2DoStep; fmi2Error is
  impossible, fmi2Fatal means a Python exception escaped, which the adapters never allow);
- a bad call (non-finite input, bad or late parameter, output or unknown variable, wrong
  type, bad step) logs an error, and every later fmi2DoStep returns fmi2Discard until
  fmi2Reset or fmi2SetFMUstate with a state saved before the error;
- a healthy instance (initialised, no error, the right communication point, 0 < h <= 1 s)
  steps with fmi2OK, and with default parameters, finite inputs in range (:data:`IN_RANGE`)
  and such steps every output is finite;
- get/set FMU state and serialize/deserialize round trips are bit-identical: replaying the
  same calls after restoring gives the same outputs, and a restored state serializes to the
  same bytes;
- after fmi2Reset the instance serializes to the same bytes as a fresh instance.

With ``--keep-going`` a failing sequence is counted and the run continues (no shrinking),
which gives the failure count of the benchmark; without it the first failure is shrunk by
hypothesis to a minimal sequence and reported. The JSON report holds the examples run, the
failures (with their call sequences), and the count of every (call, status) pair seen.
"""

import argparse
import copy
import ctypes
import json
import math
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import (FMU2Slave, calloc, fmi2Boolean, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Integer, fmi2Real, fmi2String,
                       fmi2ValueReference, free)
from fmpy.logging import addLoggerProxy
from hypothesis import HealthCheck, given, seed as hypothesis_seed, settings
from hypothesis import strategies as st

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
STATUS_NAMES = ("ok", "warning", "discard", "error", "fatal", "pending")
CO_SIMULATION = 1

# Statuses each call may return, whatever the state of the instance, given pythonfmu 0.7.0:
# its wrapper turns a Python exception into fmi2Fatal (forbidden: the adapters catch
# everything) and a False from do_step into fmi2Discard; other callbacks only return OK.
# Which of the allowed statuses a call must return in a given state is decided by the model.
ALLOWED = {
    "fmi2SetupExperiment": {OK}, "fmi2EnterInitializationMode": {OK}, "fmi2ExitInitializationMode": {OK},
    "fmi2SetReal": {OK}, "fmi2GetReal": {OK}, "fmi2SetBoolean": {OK}, "fmi2GetBoolean": {OK},
    "fmi2SetInteger": {OK}, "fmi2GetInteger": {OK}, "fmi2SetString": {OK}, "fmi2GetString": {OK},
    "fmi2DoStep": {OK, DISCARD}, "fmi2GetFMUstate": {OK}, "fmi2SetFMUstate": {OK}, "fmi2FreeFMUstate": {OK},
    "fmi2SerializedFMUstateSize": {OK}, "fmi2SerializeFMUstate": {OK}, "fmi2DeSerializeFMUstate": {OK},
    "fmi2Reset": {OK}, "fmi2Terminate": {OK},
}

# "in range" for the no-NaN property: physically plausible measurements and commands
IN_RANGE = {"pose.x": 100.0, "pose.y": 100.0, "pose.theta": 100.0, "velocity.v": 10.0, "velocity.w": 100.0,
            "tau_applied.right": 10.0, "tau_applied.left": 10.0, "tau.right": 1e6, "tau.left": 1e6}
MAX_GOOD_STEP = 1.0  # s; a larger step may be refused (fmi2Discard), a smaller one must succeed
MIN_GOOD_STEP = 1e-6  # s; the no-NaN property is claimed for steps in [MIN_GOOD_STEP, MAX_GOOD_STEP]
TIME_TOLERANCE = 1e-9  # the FMU's (fmu_src/python/_slave_base.py): relative, absolute below 1 s

SPECIAL_FLOATS = (math.nan, -math.nan, math.inf, -math.inf, 0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308,
                  1e-300, 1e300, -1e300, 1.7976931348623157e308, -1.7976931348623157e308, 1.0, -1.0)
# mostly ordinary values, so that instances live long enough to be stepped
reals = st.one_of(st.sampled_from(SPECIAL_FLOATS), st.floats(-10.0, 10.0), st.floats(-10.0, 10.0),
                  st.floats(allow_nan=True, allow_infinity=True))
steps = st.one_of(st.sampled_from((1e-3, 1e-3, 1e-3, 0.01, 0.0, -0.0, -1e-3, math.nan, math.inf, -math.inf,
                                   5e-324, 1e-12, 0.5, 1.0, 50.0, 1e300, 1.7976931348623157e308)),
                  st.floats(1e-6, 0.05), st.floats(allow_nan=True, allow_infinity=True))


class Failure(AssertionError):
    """A property of the FMU that did not hold; the message says which call and why."""


def library_checks(model_name):
    """The parameter check and the start of the library the FMU wraps.

    The host-side library is the specification of which parameter values are valid (the
    FMU bundles a copy of the same table), so the model predicts refusals without guessing.
    The start function does what fmi2ExitInitializationMode does: build the library object
    and bring it to the start time (the controller takes its first sample from the inputs).
    """
    if model_name == "WMRController":
        from wmr_ismc.controller import make_controller
        from wmr_ismc.controller.parameters import check_value
        return check_value, lambda params, t0, inputs: make_controller(params).sample(t0, *inputs)
    if model_name == "WMRPlant":
        from wmr_ismc.plant import Robot
        from wmr_ismc.plant.parameters import check_value
        return check_value, lambda params, t0, inputs: Robot(params).reset(time=t0)
    raise ValueError(f"no library model for the FMU {model_name!r}")


class Host:
    """The FMU's library loaded once; instances are made and freed with the raw FMI calls."""

    def __init__(self, fmu_path, unzip_dir):
        self.md = read_model_description(str(fmu_path))
        self.unzip_dir = unzip_dir
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=unzip_dir, instanceName="fuzz",
                               modelIdentifier=self.md.coSimulation.modelIdentifier)
        self.fn = self.slave._functions
        self.variables = {v.valueReference: v for v in self.md.modelVariables}
        self.by_name = {v.name: v for v in self.md.modelVariables}
        self.check_value, self.start_model = library_checks(self.md.modelName)
        self.messages = []  # (status, text) logged by the instance being fuzzed
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(self._logger)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(ctypes.byref(self.callbacks))
        self.resources = (Path(unzip_dir) / "resources").as_uri().encode()
        self.counts = Counter()

    def _logger(self, env, name, status, category, message):
        self.messages.append((status, message.decode(errors="replace") if message else ""))

    def instantiate(self, name="fuzz"):
        component = self.fn["fmi2Instantiate"](name.encode(), CO_SIMULATION, self.md.guid.encode(), self.resources,
                                               ctypes.byref(self.callbacks), fmi2Boolean(0), fmi2Boolean(1))
        if not component:
            raise Failure(f"fmi2Instantiate returned NULL: {self.messages[-3:]}")
        return component

    def call(self, component, function, *args):
        status = self.fn[function](component, *args)
        self.counts[function, STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status)] += 1
        if status not in ALLOWED[function]:
            raise Failure(f"{function} returned {status} ({STATUS_NAMES[status] if 0 <= status < 6 else '?'}), "
                          f"allowed: {sorted(ALLOWED[function])}; logged: {self.messages[-3:]}")
        return status

    def serialize(self, component, state):
        size = ctypes.c_size_t()
        self.call(component, "fmi2SerializedFMUstateSize", state, ctypes.byref(size))
        buffer = (ctypes.c_char * size.value)()
        self.call(component, "fmi2SerializeFMUstate", state, buffer, size)
        return bytes(buffer)

    def snapshot(self, component):
        """The serialized current state of ``component`` (its state handle is freed again)."""
        state = ctypes.c_void_p()
        self.call(component, "fmi2GetFMUstate", ctypes.byref(state))
        data = self.serialize(component, state)
        self.call(component, "fmi2FreeFMUstate", ctypes.byref(state))
        return data


class Model:
    """What the FMU should be doing: the expected state of one instance.

    ``mode`` is 'instantiated', 'init' (initialisation mode), 'stepping' or 'terminated';
    ``error`` is the latch; ``clean`` says whether the no-NaN property is claimed (default
    parameters, in-range inputs and steps only); ``undefined`` is set after a call FMI does
    not allow in the current mode whose effect the FMU does not promise (then statuses and
    crashes are still checked, values and exact outcomes are not).
    """

    def __init__(self, host):
        self.host = host
        self.mode, self.error, self.clean, self.undefined = "instantiated", False, True, False
        self.defaults = True  # every parameter at its start value
        self.start_time, self.time = 0.0, None
        self.params = {v.name: v.start for v in host.md.modelVariables if v.causality == "parameter"}
        self.typed_params = {}  # name -> value as the library takes it, for the exitInit prediction
        self.inputs = {v.name: float(v.start) for v in host.md.modelVariables if v.causality == "input"}

    def copy(self):
        other = copy.copy(self)
        other.params, other.typed_params, other.inputs = dict(self.params), dict(self.typed_params), dict(self.inputs)
        return other

    def expect_setting(self, v, value):
        """Whether setting variable ``v`` to ``value`` must log an error (None: not predicted)."""
        if v is None or v.causality not in ("input", "parameter"):
            return True
        if self.mode == "terminated":
            self.undefined = True  # FMI allows no fmi2Set* after fmi2Terminate
            return None
        if v.causality == "input":
            if not math.isfinite(value):
                return True
            if abs(value) > IN_RANGE.get(v.name, math.inf):
                self.clean = False
            self.inputs[v.name] = float(value)
            return False
        if self.time is not None:
            return True  # every parameter is fixed
        try:
            self.typed_params[v.name] = self.host.check_value(v.name, value)
        except (KeyError, ValueError, TypeError):
            return True
        at_start = self.typed_params[v.name] == _typed_start(v)
        self.defaults = self.defaults and at_start
        self.clean = self.clean and at_start
        return False


def _typed_start(v):
    if v.type == "Boolean":
        return v.start in ("true", "1", True)
    return float(v.start) if v.type == "Real" else v.start


# --------------------------------------------------------------------------------- operations

def _set(kind):
    def strategy(host):
        vrs = _vr_strategy(host)
        if kind == "Real":
            values = reals
        elif kind == "Boolean":
            values = st.sampled_from((0, 1, 1, 0, 2, -1))
        elif kind == "Integer":
            values = st.integers(-2**31, 2**31 - 1)
        else:
            names = ("paper", "baseline", "circle", "figure-eight", "line", "csv", "", "%s%n%d")
            values = st.one_of(st.sampled_from(names), st.text(max_size=12))
        return st.tuples(st.just(f"set{kind}"), vrs, values)
    return strategy


def _vr_strategy(host):
    known = sorted(host.variables)
    return st.one_of(st.sampled_from(known), st.sampled_from(known), st.integers(0, len(known) + 5),
                     st.just(2**32 - 1))


def _get(kind):
    return lambda host: st.tuples(st.just(f"get{kind}"), st.lists(_vr_strategy(host), min_size=1, max_size=4))


OPERATIONS = {
    "setupExperiment": lambda host: st.tuples(st.just("setupExperiment"), st.one_of(st.just(0.0), reals)),
    "enterInit": lambda host: st.just(("enterInit",)),
    "exitInit": lambda host: st.just(("exitInit",)),
    "setReal": _set("Real"), "setBoolean": _set("Boolean"), "setInteger": _set("Integer"),
    "setString": _set("String"),
    "getReal": _get("Real"), "getBoolean": _get("Boolean"), "getInteger": _get("Integer"), "getString": _get("String"),
    # mostly at the right communication point, sometimes anywhere
    "doStep": lambda host: st.tuples(st.just("doStep"), st.one_of(st.none(), st.none(), st.none(), reals), steps),
    "getState": lambda host: st.just(("getState",)),
    "setState": lambda host: st.tuples(st.just("setState"), st.integers(0, 3)),
    "freeState": lambda host: st.tuples(st.just("freeState"), st.integers(0, 3)),
    "serializeRoundTrip": lambda host: st.tuples(st.just("serializeRoundTrip"), st.integers(0, 3)),
    "deserializeGarbage": lambda host: st.tuples(st.just("deserializeGarbage"), st.binary(max_size=40)),
    "replay": lambda host: st.tuples(st.just("replay"), st.integers(1, 5)),
    "reset": lambda host: st.just(("reset",)),
    "terminate": lambda host: st.just(("terminate",)),
}
# the legal life cycle is drawn more often than the rest, so sequences get deep into stepping
WEIGHTS = {"setupExperiment": 2, "enterInit": 3, "exitInit": 3, "setReal": 6, "getReal": 3, "doStep": 10,
           "getState": 2, "setState": 2, "serializeRoundTrip": 1, "replay": 1}


def sequences(host, max_size):
    ops = [OPERATIONS[name](host) for name in OPERATIONS for _ in range(WEIGHTS.get(name, 1))]
    # a prefix that reaches stepping mode half of the time, so that the deep states are covered
    prefix = st.sampled_from(([], [("setupExperiment", 0.0), ("enterInit",), ("exitInit",)]))
    return st.builds(lambda p, rest: p + rest, prefix, st.lists(st.one_of(ops), max_size=max_size))


# ------------------------------------------------------------------------------------ running

def run_sequence(host, sequence):
    """Run one call sequence on a fresh instance, checking every call; raises :class:`Failure`."""
    del host.messages[:]
    component = host.instantiate()
    model = Model(host)
    states = []  # (handle, model copy) of the saved states, at most 4
    try:
        for index, op in enumerate(sequence):
            try:
                _apply(host, component, model, states, op)
            except Failure as failure:
                raise Failure(f"call {index} {op!r}: {failure}") from None
    finally:
        for handle, _ in states:
            host.fn["fmi2FreeFMUstate"](component, ctypes.byref(handle))
        host.fn["fmi2FreeInstance"](component)


def _errors_since(host, mark):
    return [text for status, text in host.messages[mark:] if status >= ERROR]


def _apply(host, component, model, states, op):
    name, args = op[0], op[1:]
    mark = len(host.messages)
    expect_error = False  # must this call log an error (None: not predicted)
    if name == "setupExperiment":
        t0 = args[0]
        host.call(component, "fmi2SetupExperiment", fmi2Boolean(0), fmi2Real(0.0), fmi2Real(t0), fmi2Boolean(0),
                  fmi2Real(0.0))
        if model.mode == "terminated":
            model.undefined, expect_error = True, None
        elif model.time is not None or not math.isfinite(t0):
            expect_error = True
        else:
            model.start_time = t0
            model.clean = model.clean and abs(t0) <= 1e6
    elif name == "enterInit":
        host.call(component, "fmi2EnterInitializationMode")
        if model.time is not None:
            expect_error = True
        elif model.mode == "terminated":
            model.undefined, expect_error = True, None
        else:
            model.mode = "init"
    elif name == "exitInit":
        host.call(component, "fmi2ExitInitializationMode")
        expect_error = _exit_init(model)
    elif name.startswith("set") and name[3:] in ("Real", "Boolean", "Integer", "String"):
        expect_error = _set_call(host, component, model, name[3:], *args)
    elif name.startswith("get") and name[3:] in ("Real", "Boolean", "Integer", "String"):
        expect_error = _get_call(host, component, model, name[3:], args[0])
    elif name == "doStep":
        expect_error = _do_step(host, component, model, *args)
    elif name == "getState":
        if len(states) < 4:
            handle = ctypes.c_void_p()
            host.call(component, "fmi2GetFMUstate", ctypes.byref(handle))
            states.append((handle, model.copy()))
    elif name == "setState":
        if states:
            handle, saved = states[args[0] % len(states)]
            before = host.serialize(component, handle)
            host.call(component, "fmi2SetFMUstate", handle)
            if host.snapshot(component) != before:
                raise Failure("the restored state does not serialize to the bytes of the saved one")
            _restore(model, saved)
    elif name == "freeState":
        if states:
            handle, _ = states.pop(args[0] % len(states))
            host.call(component, "fmi2FreeFMUstate", ctypes.byref(handle))
    elif name == "serializeRoundTrip":
        if states:
            handle, saved = states[args[0] % len(states)]
            data = host.serialize(component, handle)
            buffer = (ctypes.c_char * len(data)).from_buffer_copy(data)
            copy_handle = ctypes.c_void_p()
            host.call(component, "fmi2DeSerializeFMUstate", buffer, ctypes.c_size_t(len(data)),
                      ctypes.byref(copy_handle))
            again = host.serialize(component, copy_handle)
            host.call(component, "fmi2SetFMUstate", copy_handle)
            host.call(component, "fmi2FreeFMUstate", ctypes.byref(copy_handle))
            if again != data or host.snapshot(component) != data:
                raise Failure("serialize -> deserialize -> serialize is not bit-identical")
            _restore(model, saved)
    elif name == "deserializeGarbage":
        expect_error = _deserialize_garbage(host, component, model, args[0])
    elif name == "replay":
        _replay(host, component, model, args[0])
    elif name == "reset":
        host.call(component, "fmi2Reset")
        _check_reset(host, component)
        model.__init__(host)
    elif name == "terminate":
        host.call(component, "fmi2Terminate")
        model.mode = "terminated"
    else:
        raise ValueError(f"unknown operation {name!r}")
    errors = _errors_since(host, mark)
    if expect_error and not errors:
        raise Failure("a bad call logged no error")
    if expect_error is False and errors and not model.undefined and name != "doStep":
        raise Failure(f"a good call logged an error: {errors}")
    if errors:
        model.error = True


def _restore(model, saved):
    # the FMU state holds everything but the FMI mode: after fmi2Terminate that stays unknown
    terminated = model.mode == "terminated"
    model.__dict__.update(saved.copy().__dict__)
    model.undefined = model.undefined or terminated


def _exit_init(model):
    if model.mode == "terminated":
        model.undefined = True
        return None
    if model.time is not None:
        return True  # FMI allows fmi2ExitInitializationMode only in initialisation mode
    if model.error:
        return None  # refused: the error is latched already
    try:
        model.host.start_model(dict(model.typed_params), model.start_time, list(model.inputs.values()))
    except (ValueError, KeyError, OSError, ZeroDivisionError, OverflowError):
        return True
    model.mode, model.time = "stepping", model.start_time
    return False


def _set_call(host, component, model, kind, vr, value):
    v = host.variables.get(vr)
    ctype = {"Real": fmi2Real, "Boolean": fmi2Boolean, "Integer": fmi2Integer}.get(kind)
    if kind == "String":
        encoded = value.encode("utf-8")
        host.call(component, "fmi2SetString", (fmi2ValueReference * 1)(vr), ctypes.c_size_t(1),
                  (fmi2String * 1)(encoded))
    else:
        host.call(component, f"fmi2Set{kind}", (fmi2ValueReference * 1)(vr), ctypes.c_size_t(1),
                  (ctype * 1)(value))
    if v is None or v.type != kind:
        return True
    if kind == "Boolean":
        value = value != 0  # fmi2Boolean: any non-zero int is true
    return model.expect_setting(v, value)


def _get_call(host, component, model, kind, vrs):
    n = len(vrs)
    ctype = {"Real": fmi2Real, "Boolean": fmi2Boolean, "Integer": fmi2Integer, "String": fmi2String}[kind]
    values = (ctype * n)()
    host.call(component, f"fmi2Get{kind}", (fmi2ValueReference * n)(*vrs), ctypes.c_size_t(n), values)
    bad = any(host.variables.get(vr) is None or host.variables[vr].type != kind for vr in vrs)
    if not bad and kind == "Real" and not model.undefined:
        for vr, value in zip(vrs, values):
            v = host.variables[vr]
            if v.causality == "input" and value != model.inputs[v.name]:
                raise Failure(f"input {v.name} reads {value!r}, last accepted value {model.inputs[v.name]!r}")
            if v.causality == "output" and model.clean and not model.error and not math.isfinite(value):
                raise Failure(f"output {v.name} = {value!r} after finite in-range inputs and steps")
    return bad


def _do_step(host, component, model, t, h):
    t = model.time if t is None and model.time is not None else (0.0 if t is None else t)
    status = host.call(component, "fmi2DoStep", fmi2Real(t), fmi2Real(h), fmi2Boolean(1))
    if model.undefined:
        return None
    right_time = (model.time is not None and math.isfinite(t)
                  and abs(t - model.time) <= TIME_TOLERANCE * max(1.0, abs(model.time)))
    good_step = math.isfinite(h) and h > 0.0
    if model.error or model.mode == "terminated" or model.time is None or not good_step or not right_time:
        if model.mode == "terminated" and not model.error and model.time is not None and good_step and right_time:
            model.undefined = True  # FMI does not allow fmi2DoStep after fmi2Terminate
            return None
        if status != DISCARD:
            raise Failure(f"fmi2DoStep(t={t!r}, h={h!r}) returned {status}, expected discard "
                          f"(error latched: {model.error}, time {model.time!r})")
        return not model.error  # the refusal itself must log why (a latched one logs again)
    # a healthy instance must take a step of at most MAX_GOOD_STEP from a moderate time, with
    # default parameters (others, e.g. a tiny solver.max_step, may make any step too costly);
    # a step that does not end after the FMU's time may be refused (t + h == t in double
    # precision, or h below the 1e-9 s tolerance on the communication point)
    must_succeed = model.defaults and h <= MAX_GOOD_STEP and abs(model.time) <= 1e9 and t + h > model.time
    if status == DISCARD:
        if must_succeed:
            raise Failure(f"fmi2DoStep(t={t!r}, h={h!r}) of a healthy instance was refused: "
                          f"{_errors_since(host, 0)[-2:]}")
        return True  # refused, and it must say why
    model.time = t + h
    model.clean = model.clean and MIN_GOOD_STEP <= h <= MAX_GOOD_STEP and abs(model.time) <= 1e9
    if model.clean:
        _check_outputs_finite(host, component)
    elif not _outputs_finite(host, component):
        host.counts["fmi2DoStep", "ok with non-finite outputs (inputs, steps or parameters out of range)"] += 1
    return False


def _real_outputs(host, component):
    outputs = [v for v in host.md.modelVariables if v.causality == "output" and v.type == "Real"]
    values = (fmi2Real * len(outputs))()
    host.call(component, "fmi2GetReal", (fmi2ValueReference * len(outputs))(*(v.valueReference for v in outputs)),
              ctypes.c_size_t(len(outputs)), values)
    return [(v.name, x) for v, x in zip(outputs, values)]


def _outputs_finite(host, component):
    return all(math.isfinite(x) for _, x in _real_outputs(host, component))


def _check_outputs_finite(host, component):
    bad = [f"{name}={x!r}" for name, x in _real_outputs(host, component) if not math.isfinite(x)]
    if bad:
        raise Failure(f"non-finite outputs after finite in-range inputs and steps: {', '.join(bad)}")


def _deserialize_garbage(host, component, model, data):
    buffer = (ctypes.c_char * max(1, len(data))).from_buffer_copy(data or b"\0")
    handle = ctypes.c_void_p()
    host.call(component, "fmi2DeSerializeFMUstate", buffer, ctypes.c_size_t(len(data)), ctypes.byref(handle))
    host.call(component, "fmi2SetFMUstate", handle)
    host.call(component, "fmi2FreeFMUstate", ctypes.byref(handle))
    if model.mode == "terminated":
        model.undefined = True
        return None
    return True  # random bytes are never a saved state of this FMU


def _replay(host, component, model, n):
    """Save, take ``n`` good steps, restore, take them again: the outputs must be identical."""
    if (model.error or model.undefined or model.time is None or model.mode == "terminated"
            or not model.defaults or not abs(model.time) <= 1e9):
        return
    outputs = [v.valueReference for v in host.md.modelVariables if v.causality == "output" and v.type == "Real"]
    vrs, values = (fmi2ValueReference * len(outputs))(*outputs), (fmi2Real * len(outputs))()
    handle = ctypes.c_void_p()
    host.call(component, "fmi2GetFMUstate", ctypes.byref(handle))
    runs = []
    for _ in range(2):
        t, rows = model.time, []
        for _ in range(n):
            if host.call(component, "fmi2DoStep", fmi2Real(t), fmi2Real(1e-3), fmi2Boolean(1)) != OK:
                raise Failure(f"a 1 ms step at t = {t!r} of a healthy instance was refused during the replay")
            t += 1e-3
            host.call(component, "fmi2GetReal", vrs, ctypes.c_size_t(len(outputs)), values)
            rows.append(bytes(values))  # the bytes, so NaN == NaN and -0.0 != 0.0
        runs.append(rows)
        host.call(component, "fmi2SetFMUstate", handle)
    host.call(component, "fmi2FreeFMUstate", ctypes.byref(handle))
    if runs[0] != runs[1]:
        raise Failure(f"replaying {n} steps after fmi2SetFMUstate gives other outputs")


def _check_reset(host, component):
    fresh = host.instantiate("fresh")
    try:
        expected = host.snapshot(fresh)
    finally:
        host.fn["fmi2FreeInstance"](fresh)
    if host.snapshot(component) != expected:
        raise Failure("after fmi2Reset the state differs from a fresh instance's")


# ------------------------------------------------------------------------------------- driver

def fuzz(fmu_path, seed, examples, max_calls=40, keep_going=False, journal=None):
    """Run ``examples`` random call sequences against the FMU; returns the report dict.

    Parameters
    ----------
    fmu_path : path of the FMU
    seed : int
        Hypothesis seed: the same seed gives the same sequences.
    examples : int
        Number of sequences.
    max_calls : int
        Longest random tail of a sequence.
    keep_going : bool
        Count failing sequences and go on (no shrinking), instead of stopping at the first.
    journal : path, optional
        Each sequence is written here before it runs, so a crash leaves the culprit behind.
    """
    with tempfile.TemporaryDirectory(prefix="wmr-fuzz-") as tmp:
        host = Host(fmu_path, extract(str(fmu_path), unzipdir=tmp))
        failures, ran, last_failing = [], [0], [None]

        @settings(max_examples=examples, database=None, deadline=None, derandomize=False,
                  suppress_health_check=list(HealthCheck), print_blob=False)
        @given(sequences(host, max_calls))
        def property_(sequence):
            ran[0] += 1
            if journal is not None:
                Path(journal).write_text(json.dumps(_jsonable(sequence)))
            try:
                run_sequence(host, sequence)
            except Failure as failure:
                if not keep_going:
                    last_failing[0] = _jsonable(sequence)  # hypothesis re-runs the shrunk one last
                    raise
                failures.append({"error": str(failure), "sequence": _jsonable(sequence)})

        started = time.perf_counter()
        try:
            hypothesis_seed(seed)(property_)()
        except Failure as failure:
            failures.append({"error": str(failure), "sequence": last_failing[0]})
        host.slave.freeLibrary()
        return {"fmu": host.md.modelName, "seed": seed, "examples": ran[0], "failures": len(failures),
                "first_failures": failures[:5], "seconds": time.perf_counter() - started,
                "statuses": {f"{call} {status}": n for (call, status), n in sorted(host.counts.items())}}


def _jsonable(sequence):
    return [[x.hex() if isinstance(x, bytes) else (repr(x) if isinstance(x, float) else x) for x in op]
            for op in sequence]


def main(argv=None):
    parser = argparse.ArgumentParser(description="Fuzz an FMU's FMI 2.0 interface with random call sequences.")
    parser.add_argument("fmu", help="path of the .fmu")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--examples", type=int, default=100)
    parser.add_argument("--max-calls", type=int, default=40)
    parser.add_argument("--keep-going", action="store_true", help="count failures instead of stopping at the first")
    parser.add_argument("--report", help="write the JSON report here (default: stdout)")
    parser.add_argument("--journal", help="write each sequence here before it runs")
    args = parser.parse_args(argv)
    report = fuzz(args.fmu, args.seed, args.examples, args.max_calls, args.keep_going, args.journal)
    text = json.dumps(report, indent=1)
    if args.report:
        Path(args.report).write_text(text)
    else:
        print(text)
    return 1 if report["failures"] else 0


if __name__ == "__main__":
    sys.exit(main())
