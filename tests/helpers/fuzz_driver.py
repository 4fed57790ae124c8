"""FMI interface fuzzer: random FMI call sequences against one FMU, checked against a model.

Run it as a separate process, so that a crash of the FMU (a segfault in the C wrapper, an
abort) is a non-zero exit code of this process and not the death of the test runner::

    python tests/helpers/fuzz_driver.py build/fmus/WMRPlant.fmu --seed 1 --examples 200 --report out.json

The sequences and the model speak FMI 2.0 co-simulation; an FMI 3.0 FMU is fuzzed with the same
sequences through :mod:`fmi3_dialect`, which turns each call into its FMI 3.0 counterpart and checks
it against the FMI 3.0 table of :mod:`fmi3_states` (fmi2SetupExperiment's start time goes to
fmi3EnterInitializationMode; a discarded step keeps the FMU as it was).

It lives in ``tests/`` and not in the ``cosim`` package because it depends on hypothesis,
a test-only dependency, and is not part of what the wheel offers; the tests and
``benchmarks/bench_reliability.py`` run it by path. It is the FMI host itself: the FMU's
library is loaded into this process through fmpy, and the raw ctypes functions are called,
so every status comes back as the integer the FMU returned (fmpy's wrappers would raise).

Each hypothesis example instantiates the FMU, runs a sequence of calls drawn from
:data:`OPERATIONS` with random value references, values (NaN, +-inf, huge, tiny, subnormal,
strings that are not UTF-8), step sizes (0, negative, NaN, huge, tiny) and serialized states
(empty, garbage, oversized), then frees it. Most sequences initialise and run a batch of
100-400 good steps first, so that saving, restoring, resetting and failing happen deep in a
run. A model of the FMU (its FMI state, time, inputs, parameters and saved states) predicts
what each call must do:

- every call is checked against the FMI 2.0 co-simulation calling sequence
  (:mod:`fmi2_states`): a call the standard forbids in the current state must be refused:
  it returns the runtime's refusal status (:class:`fmi2_states.StatusPolicy`: fmi2Error for
  native FMUs; for pythonfmu fmi2Discard from fmi2DoStep, fmi2OK from the rest), logs an
  error, and leaves the instance in ``error``; there every fmi2DoStep is refused until
  fmi2Reset or fmi2SetFMUstate with a state saved before;
- a bad call (non-finite input, bad or late parameter, output or unknown variable, wrong
  type) does the same; a refused step (bad size, wrong communication point) leaves the
  instance in stepFailed (fmi2Discard) and logs why;
- a healthy instance (stepComplete, the right communication point, 0 < h <= 1 s) steps with
  fmi2OK, and with default parameters, finite inputs in range (:data:`IN_RANGE`) and such
  steps every output is finite;
- get/set FMU state and serialize/deserialize round trips are bit-identical: replaying the
  same calls after restoring gives the same outputs, and a restored state serializes to the
  same bytes; restoring brings back the FMI state it was saved in;
- after fmi2Reset the instance serializes to the same bytes as a fresh instance;
- a call that loses the instance (pythonfmu: fmi2Fatal for a non-UTF-8 string) does not
  crash the process nor harm another instance, which then runs normally.

With ``--keep-going`` a failing sequence is counted and the run continues (no shrinking),
which gives the failure count of the benchmark; without it the first failure is shrunk by
hypothesis to a minimal sequence and reported. The JSON report holds the examples run, the
failures (with their call sequences), the count of every (call, status) pair seen and the
depth statistics (successful steps per sequence, restores and resets after >= 100 steps).
"""

import argparse
import copy
import ctypes
import json
import math
import random
import statistics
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
from hypothesis import HealthCheck, example, given, seed as hypothesis_seed, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fmi2_states import (ALLOWED_IN, DISCARD, ERROR, ERROR_STATE, INSTANTIATED,  # noqa: E402
                         NEXT_STATE, OK, POLICIES, STATUS_NAMES, STEP_COMPLETE, STEP_FAILED, WARNING)

CO_SIMULATION = 1

# "in range" for the no-NaN property: physically plausible measurements and commands
IN_RANGE = {"pose.x": 100.0, "pose.y": 100.0, "pose.theta": 100.0, "velocity.v": 10.0, "velocity.w": 100.0,
            "tau_applied.right": 10.0, "tau_applied.left": 10.0, "tau.right": 1e6, "tau.left": 1e6}
MAX_GOOD_STEP = 1.0  # s; a larger step may be refused (fmi2Discard), a smaller one must succeed
MIN_GOOD_STEP = 1e-6  # s; the no-NaN property is claimed for steps in [MIN_GOOD_STEP, MAX_GOOD_STEP]
TIME_TOLERANCE = 1e-9  # the FMU's (fmu_src/python/_slave_base.py): relative, absolute below 1 s
DEEP = 100  # successful steps after which a restore or reset counts as "deep in a run"
RUN_STEP = 1e-3  # s, the step of the batched runs

SPECIAL_FLOATS = (math.nan, -math.nan, math.inf, -math.inf, 0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308,
                  1e-300, 1e300, -1e300, 1.7976931348623157e308, -1.7976931348623157e308, 1.0, -1.0)
# mostly ordinary values, so that instances live long enough to be stepped
reals = st.one_of(st.sampled_from(SPECIAL_FLOATS), st.floats(-10.0, 10.0), st.floats(-10.0, 10.0),
                  st.floats(allow_nan=True, allow_infinity=True))
steps = st.one_of(st.sampled_from((1e-3, 1e-3, 1e-3, 0.01, 0.0, -0.0, -1e-3, math.nan, math.inf, -math.inf,
                                   5e-324, 1e-12, 0.5, 1.0, 50.0, 1e300, 1.7976931348623157e308)),
                  st.floats(1e-6, 0.05), st.floats(allow_nan=True, allow_infinity=True))
# byte strings that are not UTF-8: a lone continuation byte, an overlong encoding, an encoded
# surrogate, a truncated sequence, bytes that never occur (C strings: no NUL inside)
NOT_UTF8 = st.one_of(st.sampled_from((b"\xff", b"\x80", b"\xc0\xaf", b"\xed\xa0\x80", b"\xe2\x82", b"paper\xfe",
                                      b"\xf8\x88\x80\x80\x80")),
                     st.binary(min_size=1, max_size=12).map(lambda b: b.replace(b"\0", b"\x80") + b"\xff"))
# serialized states that are not one, each kind as often: empty, random bytes, JSON that is
# not a saved state, and oversized blobs of 1-4 MB
GARBAGE_STATES = st.sampled_from(("empty", "bytes", "json", "huge")).flatmap(lambda kind: {
    "empty": st.just(b""), "bytes": st.binary(min_size=1, max_size=40),
    "json": st.sampled_from((b"{}", b"[]", b"null", b'{"fmu": 1}', b"\0" * 64)),
    "huge": st.integers(1, 4).map(lambda mb: b"{" + b"\x01" * (mb << 20))}[kind])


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


def runtime_of(unzip_dir):
    """'pythonfmu' if the extracted FMU is a pythonfmu one (its wrapper reads slavemodule.txt), else 'native'."""
    return "pythonfmu" if (Path(unzip_dir) / "resources" / "slavemodule.txt").is_file() else "native"


class Host:
    """The FMU's library loaded once; instances are made and freed with the raw FMI calls (an
    FMI 3.0 FMU's through :class:`fmi3_dialect.Dialect`)."""

    def __init__(self, fmu_path, unzip_dir, runtime=None):
        self.md = read_model_description(str(fmu_path))
        self.unzip_dir = unzip_dir
        self.dialect = None
        if self.md.fmiVersion.startswith("3"):
            from fmi3_dialect import INQUIRIES as FMI3_INQUIRIES, NATIVE3, Dialect
            self.dialect, self.policy, self.inquiries = Dialect(self.md, unzip_dir, self._on_message), NATIVE3, \
                FMI3_INQUIRIES
            self.slave = self.dialect.slave
            for v in self.md.modelVariables:  # the model's type names are FMI 2.0's
                v.type = {"Float64": "Real", "Int32": "Integer"}.get(v.type, v.type)
        else:
            self.policy, self.inquiries = POLICIES[runtime or runtime_of(unzip_dir)], INQUIRIES
            self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=unzip_dir, instanceName="fuzz",
                                   modelIdentifier=self.md.coSimulation.modelIdentifier)
        self.fn = self.slave._functions
        self.variables = {v.valueReference: v for v in self.md.modelVariables}
        self.by_name = {v.name: v for v in self.md.modelVariables}
        self.outputs = [v for v in self.md.modelVariables if v.causality == "output" and v.type == "Real"]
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
        self._on_message(status, message.decode(errors="replace") if message else "")

    def _on_message(self, status, text):
        self.messages.append((status, text))

    def instantiate(self, name="fuzz"):
        if self.dialect is not None:
            component = self.dialect.instantiate(name)
        else:
            component = self.fn["fmi2Instantiate"](name.encode(), CO_SIMULATION, self.md.guid.encode(), self.resources,
                                                   ctypes.byref(self.callbacks), fmi2Boolean(0), fmi2Boolean(1))
        if not component:
            raise Failure(f"instantiation returned NULL: {self.messages[-3:]}")
        return component

    def call(self, component, function, *args):
        """Call ``function`` (an FMI 2.0 name; for an FMI 3.0 FMU its counterpart) and count its status."""
        if self.dialect is not None:
            function, status = self.dialect.call(component, function, *args)
        else:
            status = self.fn[function](component, *args)
        self.counts[function, STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status)] += 1
        return status

    def allowed(self, call, state):
        """Whether the standard allows ``call`` in ``state`` (:mod:`fmi2_states`, or FMI 3.0's table)."""
        if self.dialect is not None:
            return self.dialect.allowed(call, state)
        return state in ALLOWED_IN[call]

    def free(self, component):
        if self.dialect is not None:
            self.dialect.function("fmi3FreeInstance")(ctypes.c_void_p(component))
        else:
            self.fn["fmi2FreeInstance"](component)

    def serialize(self, component, state):
        size = ctypes.c_size_t()
        statuses = [self.call(component, "fmi2SerializedFMUstateSize", state, ctypes.byref(size))]
        buffer = (ctypes.c_char * size.value)()
        statuses.append(self.call(component, "fmi2SerializeFMUstate", state, buffer, size))
        if statuses != [OK, OK]:
            raise Failure(f"serializing a saved state returned {[STATUS_NAMES[s] for s in statuses]}")
        return bytes(buffer)

    def snapshot(self, component):
        """The serialized current state of ``component`` (its state handle is freed again)."""
        state = ctypes.c_void_p()
        self.call(component, "fmi2GetFMUstate", ctypes.byref(state))
        data = self.serialize(component, state)
        self.call(component, "fmi2FreeFMUstate", ctypes.byref(state))
        return data

    def errors_since(self, mark, worst=ERROR):
        return [text for status, text in self.messages[mark:] if status >= worst]


class Model:
    """What the FMU should be doing: the expected state of one instance.

    ``state`` is the FMI 2.0 co-simulation state (:mod:`fmi2_states`); ``clean`` says whether
    the no-NaN property is claimed (default parameters, in-range inputs and steps only);
    ``defaults``, whether every parameter is at its start value (then a good step must succeed).
    """

    def __init__(self, host):
        self.host = host
        self.state, self.clean, self.defaults = INSTANTIATED, True, True
        self.start_time, self.time = 0.0, None
        self.params = {v.name: v.start for v in host.md.modelVariables if v.causality == "parameter"}
        self.typed_params = {}  # name -> value as the library takes it, for the exitInit prediction
        self.inputs = {v.name: float(v.start) for v in host.md.modelVariables if v.causality == "input"}

    def copy(self):
        other = copy.copy(self)
        other.params, other.typed_params, other.inputs = dict(self.params), dict(self.typed_params), dict(self.inputs)
        return other

    @property
    def healthy(self):
        return self.state == STEP_COMPLETE

    def expect_setting(self, v, value):
        """Whether setting variable ``v`` to ``value`` (allowed in this state) must fail."""
        if v is None or v.causality not in ("input", "parameter"):
            return True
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


class Sequence:
    """One call sequence in progress: the instance, its model, saved states and depth counters."""

    def __init__(self, host):
        self.host, self.component, self.model = host, host.instantiate(), Model(host)
        self.states = []  # (handle, model copy) of the saved states, at most 4
        self.steps_ok = 0  # successful doSteps of this sequence
        self.deep_restores = self.deep_resets = 0
        self.lost = False  # the runtime ended the instance (fmi2Fatal): no call is allowed any more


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


def _in_range_inputs(host):
    names = [v.name for v in host.md.modelVariables if v.causality == "input"]
    return st.dictionaries(st.sampled_from(names), st.floats(-1.0, 1.0), max_size=len(names))


INQUIRIES = ("fmi2GetStatus", "fmi2GetRealStatus", "fmi2GetIntegerStatus", "fmi2GetBooleanStatus",
             "fmi2GetStringStatus", "fmi2CancelStep", "fmi2SetDebugLogging", "fmi2GetDirectionalDerivative",
             "fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives")

OPERATIONS = {
    "setupExperiment": lambda host: st.tuples(st.just("setupExperiment"), st.one_of(st.just(0.0), reals)),
    "enterInit": lambda host: st.just(("enterInit",)),
    "exitInit": lambda host: st.just(("exitInit",)),
    "setReal": _set("Real"), "setBoolean": _set("Boolean"), "setInteger": _set("Integer"),
    "setString": _set("String"),
    "setNotUtf8": lambda host: st.tuples(st.just("setNotUtf8"), _vr_strategy(host), NOT_UTF8),
    "getReal": _get("Real"), "getBoolean": _get("Boolean"), "getInteger": _get("Integer"), "getString": _get("String"),
    # mostly at the right communication point, sometimes anywhere
    "doStep": lambda host: st.tuples(st.just("doStep"), st.one_of(st.none(), st.none(), st.none(), reals), steps),
    # good steps in a batch (new in-range inputs first): cheap depth
    "run": lambda host: st.tuples(st.just("run"), st.integers(1, 300), _in_range_inputs(host)),
    "getState": lambda host: st.just(("getState",)),
    "setState": lambda host: st.tuples(st.just("setState"), st.integers(0, 3)),
    "freeState": lambda host: st.tuples(st.just("freeState"), st.integers(0, 3)),
    "serializeRoundTrip": lambda host: st.tuples(st.just("serializeRoundTrip"), st.integers(0, 3)),
    "deserializeGarbage": lambda host: st.tuples(st.just("deserializeGarbage"), GARBAGE_STATES),
    # a saved state with up to 2 MB of trailing bytes: whitespace keeps it valid JSON, other bytes do not
    "deserializeOversized": lambda host: st.tuples(st.just("deserializeOversized"), st.integers(0, 3),
                                                   st.sampled_from((b" ", b"\n", b"\0", b"x")),
                                                   st.integers(1, 2 << 20)),
    "replay": lambda host: st.tuples(st.just("replay"), st.integers(1, 5)),
    "inquire": lambda host: st.tuples(st.just("inquire"), st.sampled_from(host.inquiries)),
    "reset": lambda host: st.just(("reset",)),
    "terminate": lambda host: st.just(("terminate",)),
}
# the legal life cycle and good steps are drawn more often than the rest, so that sequences
# stay healthy long enough to save, restore and reset deep in a run
WEIGHTS = {"setupExperiment": 2, "enterInit": 3, "exitInit": 3, "setReal": 6, "getReal": 3, "doStep": 8, "run": 6,
           "getState": 4, "setState": 4, "serializeRoundTrip": 2, "replay": 3, "reset": 2, "terminate": 2,
           "deserializeGarbage": 2, "deserializeOversized": 2, "setNotUtf8": 2}
START = [("setupExperiment", 0.0), ("enterInit",), ("exitInit",)]


def fixed_sequences(host):
    """Sequences every run starts with, so that each run covers the edge cases for sure: an empty,
    an oversized and a 4 MB serialized state, and a string that is not UTF-8, deep in a run."""
    deep = START + [("run", 150, {})]
    string = min(v.valueReference for v in host.md.modelVariables)
    return [deep + [("getState",), ("deserializeGarbage", b""), ("setState", 0), ("run", 10, {}), ("reset",)],
            deep + [("getState",), ("deserializeOversized", 0, b" ", 3 << 20), ("run", 5, {}),
                    ("deserializeOversized", 0, b"x", 3 << 20), ("setState", 0), ("run", 5, {})],
            deep + [("deserializeGarbage", b"{" + b"\x01" * (4 << 20)), ("reset",)],
            deep + [("setNotUtf8", string, b"\xff")]]


DEEP_CORPUS = 24  # sequences of deep_sequences() per run, beside hypothesis's
DEEP_TAIL = ("getState", "getState", "run", "run", "doStep", "getReal", "setState", "setState", "serializeRoundTrip",
             "replay", "reset", "freeState")
DEEP_ENDS = ("setState", "serializeRoundTrip", "replay", "reset")


def deep_sequences(host, seed, count=DEEP_CORPUS):
    """``count`` sequences that save, restore and reset deep in a run, from our own generator.

    Which sequences hypothesis draws for a seed changes between its releases, and with it how
    many restores and resets happen after 100 steps. These come from :class:`random.Random`
    seeded with ``seed``, so the depth the tests require does not depend on the hypothesis
    version: each initialises, runs 100-300 good steps with in-range inputs, saves a state, takes
    3-8 random operations of the restore and replay kind and ends with a restore, a replay or a
    reset.
    """
    rng = random.Random(seed)
    inputs = [v.name for v in host.md.modelVariables if v.causality == "input"]
    outputs = sorted(v.valueReference for v in host.outputs)

    def operation(name):
        if name == "run":
            return ("run", rng.randint(1, 50), {n: rng.uniform(-1.0, 1.0) for n in rng.sample(inputs, 2)})
        if name == "doStep":
            return ("doStep", None, rng.choice((1e-3, 1e-3, 0.01, 1e-4)))
        if name == "getReal":
            return ("getReal", rng.sample(outputs, min(3, len(outputs))))
        if name in ("setState", "serializeRoundTrip", "freeState"):
            return (name, rng.randint(0, 3))
        if name == "replay":
            return ("replay", rng.randint(1, 5))
        return (name,)

    corpus = []
    for _ in range(count):
        first = ("run", rng.randint(DEEP, 300), {n: rng.uniform(-1.0, 1.0) for n in inputs})
        tail = [operation(rng.choice(DEEP_TAIL)) for _ in range(rng.randint(3, 8))]
        corpus.append(START + [first, ("getState",)] + tail + [operation(rng.choice(DEEP_ENDS))])
    return corpus


def sequences(host, max_size):
    ops = [OPERATIONS[name](host) for name in OPERATIONS for _ in range(WEIGHTS.get(name, 1))]
    # seven in nine sequences start with a healthy initialisation and a batch of 100-400 good
    # steps before anything random happens; one in nine only initialises, one in nine not even
    deep = st.tuples(st.integers(DEEP, 400), _in_range_inputs(host)).map(lambda a: START + [("run", *a)])
    prefix = st.sampled_from(("deep",) * 7 + ("start", "none")).flatmap(
        lambda kind: deep if kind == "deep" else st.just(list(START) if kind == "start" else []))
    return st.builds(lambda p, rest: p + rest, prefix, st.lists(st.one_of(ops), max_size=max_size))


# ------------------------------------------------------------------------------------ running

def run_sequence(host, sequence):
    """Run one call sequence on a fresh instance, checking every call; raises :class:`Failure`.

    Returns the :class:`Sequence` (its depth counters)."""
    del host.messages[:]
    seq = Sequence(host)
    try:
        for index, op in enumerate(sequence):
            try:
                _apply(seq, op)
            except Failure as failure:
                raise Failure(f"call {index} {op!r} (state {seq.model.state}): {failure}") from None
            if seq.lost:
                _check_another_instance_runs(host)
                break
    finally:
        if not seq.lost:  # after fmi2Fatal FMI allows no call at all, not even the frees
            for handle, _ in seq.states:
                host.call(seq.component, "fmi2FreeFMUstate", ctypes.byref(handle))
            host.free(seq.component)
    return seq


def _forbidden(model, call):
    return not model.host.allowed(call, model.state)


def _outcome(seq, call, status, mark, failed):
    """Check a call's status and log against the prediction ``failed`` and update the state.

    ``failed`` is True (the call must fail: refused, or bad arguments), False (it must
    succeed) or None (either: the model does not predict it); the runtime's policy gives the
    status of a failure, and a failure must log an error.
    """
    policy, model = seq.host.policy, seq.model
    errors = seq.host.errors_since(mark)
    error_status = policy.error_status(call)
    if failed is None:
        failed = bool(errors) or status >= ERROR
    if failed:
        if status != error_status:
            raise Failure(f"{call} failed (state {model.state}) and returned {STATUS_NAMES[status]}, "
                          f"expected {STATUS_NAMES[error_status]} ({policy.name}); logged: {errors[-2:]}")
        if not errors:
            raise Failure(f"{call} failed (state {model.state}) without logging an error")
        model.state = ERROR_STATE
    else:
        if status != OK:
            raise Failure(f"{call} returned {STATUS_NAMES[status]} where it must succeed; logged: {errors[-2:]}")
        if errors:
            raise Failure(f"{call} succeeded but logged an error: {errors[-2:]}")
        model.state = NEXT_STATE.get(call, model.state)


def _apply(seq, op):
    host, component, model = seq.host, seq.component, seq.model
    name, args = op[0], op[1:]
    mark = len(host.messages)
    if name == "setupExperiment" and host.dialect is not None:
        if model.state == INSTANTIATED:  # FMI 3.0: the start time waits for fmi3EnterInitializationMode
            model.start_time = args[0]
    elif name == "setupExperiment":
        t0 = args[0]
        status = host.call(component, "fmi2SetupExperiment", fmi2Boolean(0), fmi2Real(0.0), fmi2Real(t0),
                           fmi2Boolean(0), fmi2Real(0.0))
        failed = _forbidden(model, "fmi2SetupExperiment") or not math.isfinite(t0)
        if not failed:
            model.start_time = t0
            model.clean = model.clean and abs(t0) <= 1e6
        _outcome(seq, "fmi2SetupExperiment", status, mark, failed)
    elif name in ("enterInit", "exitInit", "terminate"):
        call = {"enterInit": "fmi2EnterInitializationMode", "exitInit": "fmi2ExitInitializationMode",
                "terminate": "fmi2Terminate"}[name]
        if host.dialect is not None:
            host.dialect.setup(component, model.start_time)
        status = host.call(component, call)
        failed = _forbidden(model, call) or (name == "exitInit" and not _starts(model))
        if host.dialect is not None and name == "enterInit" and not failed:
            failed = not math.isfinite(model.start_time)  # what fmi2SetupExperiment refuses in FMI 2.0
            model.clean = model.clean and abs(model.start_time) <= 1e6
        _outcome(seq, call, status, mark, failed)
        if name == "exitInit" and not failed:
            model.time = model.start_time
    elif name.startswith("set") and name[3:] in ("Real", "Boolean", "Integer", "String"):
        _set_call(seq, name[3:], *args, mark=mark)
    elif name == "setNotUtf8":
        _set_not_utf8(seq, *args, mark=mark)
    elif name.startswith("get") and name[3:] in ("Real", "Boolean", "Integer", "String"):
        _get_call(seq, name[3:], args[0], mark)
    elif name == "doStep":
        _do_step(seq, *args, mark=mark)
    elif name == "run":
        _run(seq, *args)
    elif name == "getState":
        if len(seq.states) < 4:
            handle = ctypes.c_void_p()
            _outcome(seq, "fmi2GetFMUstate", host.call(component, "fmi2GetFMUstate", ctypes.byref(handle)), mark,
                     False)
            seq.states.append((handle, model.copy()))
    elif name == "setState":
        if seq.states:
            handle, saved = seq.states[args[0] % len(seq.states)]
            before = host.serialize(component, handle)
            _restore(seq, handle, saved, mark)
            if host.snapshot(component) != before:
                raise Failure("the restored state does not serialize to the bytes of the saved one")
    elif name == "freeState":
        if seq.states:
            handle, _ = seq.states.pop(args[0] % len(seq.states))
            if host.call(component, "fmi2FreeFMUstate", ctypes.byref(handle)) != OK:
                raise Failure("fmi2FreeFMUstate of a saved state failed")
    elif name == "serializeRoundTrip":
        if seq.states:
            handle, saved = seq.states[args[0] % len(seq.states)]
            data = host.serialize(component, handle)
            copy_handle = _deserialize(host, component, data)
            again = host.serialize(component, copy_handle)
            _restore(seq, copy_handle, saved, mark)
            host.call(component, "fmi2FreeFMUstate", ctypes.byref(copy_handle))
            if again != data or host.snapshot(component) != data:
                raise Failure("serialize -> deserialize -> serialize is not bit-identical")
    elif name == "deserializeGarbage":
        _restore_garbage(seq, args[0], mark)
    elif name == "deserializeOversized":
        _deserialize_oversized(seq, *args, mark=mark)
    elif name == "replay":
        _replay(seq, args[0])
    elif name == "inquire":
        _inquire(seq, args[0], mark)
    elif name == "reset":
        if seq.steps_ok >= DEEP:
            seq.deep_resets += 1
        _outcome(seq, "fmi2Reset", host.call(component, "fmi2Reset"), mark, False)
        _check_reset(host, component)
        model.__init__(host)
    else:
        raise ValueError(f"unknown operation {name!r}")


def _starts(model):
    """Whether fmi2ExitInitializationMode must succeed: the library accepts the parameters."""
    try:
        model.host.start_model(dict(model.typed_params), model.start_time, list(model.inputs.values()))
    except (ValueError, KeyError, OSError, ZeroDivisionError, OverflowError):
        return False
    return True


def _restore(seq, handle, saved, mark):
    """fmi2SetFMUstate with a state saved with model ``saved``: everything comes back, the FMI state too."""
    status = seq.host.call(seq.component, "fmi2SetFMUstate", handle)
    if seq.steps_ok >= DEEP:
        seq.deep_restores += 1
    _outcome(seq, "fmi2SetFMUstate", status, mark, False)
    seq.model.__dict__.update(saved.copy().__dict__)


def _deserialize(host, component, data):
    buffer = (ctypes.c_char * max(1, len(data))).from_buffer_copy(data or b"\0")
    handle = ctypes.c_void_p()
    status = host.call(component, "fmi2DeSerializeFMUstate", buffer, ctypes.c_size_t(len(data)), ctypes.byref(handle))
    if status != OK or not handle:
        raise Failure(f"fmi2DeSerializeFMUstate of {len(data)} bytes returned {STATUS_NAMES[status]}, no handle")
    return handle


def _refused_deserialization(seq, data, mark, kind):
    """Bytes that are no saved state, to a runtime whose fmi2DeSerializeFMUstate checks them."""
    host = seq.host
    handle = ctypes.c_void_p()
    buffer = (ctypes.c_char * max(1, len(data))).from_buffer_copy(data or b"\0")
    status = host.call(seq.component, "fmi2DeSerializeFMUstate", buffer, ctypes.c_size_t(len(data)),
                       ctypes.byref(handle))
    host.counts["deserialized states", kind] += 1
    if handle:
        raise Failure(f"fmi2DeSerializeFMUstate of {len(data)} bytes that are no saved state gave a handle")
    _outcome(seq, "fmi2DeSerializeFMUstate", status, mark, True)


def _restore_garbage(seq, data, mark):
    """Deserialize bytes that are no saved state and restore them: fmi2SetFMUstate must fail."""
    host, component = seq.host, seq.component
    if host.policy.deserialize_validates:
        return _refused_deserialization(seq, data, mark, "empty" if not data else "garbage")
    handle = _deserialize(host, component, data)  # the check happens when the state is used
    status = host.call(component, "fmi2SetFMUstate", handle)
    host.call(component, "fmi2FreeFMUstate", ctypes.byref(handle))
    host.counts["deserialized states", "empty" if not data else "over 1 MB" if len(data) > 1 << 20 else "garbage"] += 1
    _outcome(seq, "fmi2SetFMUstate", status, mark, True)


def _deserialize_oversized(seq, index, filler, size, mark):
    """A saved state followed by ``size`` filler bytes: valid JSON (whitespace) restores, else fails."""
    if not seq.states:
        return _restore_garbage(seq, filler * size, mark)
    host, component = seq.host, seq.component
    handle, saved = seq.states[index % len(seq.states)]
    data = host.serialize(component, handle)
    if host.policy.deserialize_validates:
        return _refused_deserialization(seq, data + filler * size, mark, f"oversized with {filler!r}")
    handle = _deserialize(host, component, data + filler * size)
    host.counts["deserialized states", f"oversized with {filler!r}"] += 1
    if filler.isspace():
        _restore(seq, handle, saved, mark)
        if host.snapshot(component) != data:
            raise Failure("a saved state with trailing whitespace does not restore to the same bytes")
    else:
        status = host.call(component, "fmi2SetFMUstate", handle)
        _outcome(seq, "fmi2SetFMUstate", status, mark, True)
    host.call(component, "fmi2FreeFMUstate", ctypes.byref(handle))


def _set_call(seq, kind, vr, value, mark):
    host, model = seq.host, seq.model
    v = host.variables.get(vr)
    ctype = {"Real": fmi2Real, "Boolean": fmi2Boolean, "Integer": fmi2Integer}.get(kind)
    if kind == "String":
        encoded = value.encode("utf-8", errors="surrogatepass").replace(b"\0", b"")
        status = host.call(seq.component, "fmi2SetString", (fmi2ValueReference * 1)(vr), ctypes.c_size_t(1),
                           (fmi2String * 1)(encoded))
        if not _is_utf8(encoded):  # st.text may draw a lone surrogate
            return _not_utf8_outcome(seq, status, mark)
        value = encoded.decode()
    else:
        status = host.call(seq.component, f"fmi2Set{kind}", (fmi2ValueReference * 1)(vr), ctypes.c_size_t(1),
                           (ctype * 1)(value))
    call = f"fmi2Set{kind}"
    if _forbidden(model, call):
        return _outcome(seq, call, status, mark, True)
    if v is None or v.type != kind:
        return _outcome(seq, call, status, mark, True)
    if kind == "Boolean":
        value = value != 0  # fmi2Boolean: any non-zero int is true
    _outcome(seq, call, status, mark, model.expect_setting(v, value))


def _is_utf8(data):
    try:
        data.decode("utf-8")
    except UnicodeDecodeError:
        return False
    return True


def _set_not_utf8(seq, vr, data, mark):
    status = seq.host.call(seq.component, "fmi2SetString", (fmi2ValueReference * 1)(vr), ctypes.c_size_t(1),
                           (fmi2String * 1)(data))
    _not_utf8_outcome(seq, status, mark)


def _not_utf8_outcome(seq, status, mark):
    policy = seq.host.policy
    seq.host.counts["fmi2SetString", "not UTF-8"] += 1
    if status != policy.invalid_utf8:
        raise Failure(f"fmi2SetString with bytes that are not UTF-8 returned {STATUS_NAMES[status]}, "
                      f"expected {STATUS_NAMES[policy.invalid_utf8]} ({policy.name})")
    if not any(s >= ERROR for s, _ in seq.host.messages[mark:]):
        raise Failure("fmi2SetString with bytes that are not UTF-8 logged nothing")
    if policy.lost_after_invalid_utf8:
        seq.lost = True
    else:
        seq.model.state = ERROR_STATE


def _get_call(seq, kind, vrs, mark):
    host, model = seq.host, seq.model
    n = len(vrs)
    ctype = {"Real": fmi2Real, "Boolean": fmi2Boolean, "Integer": fmi2Integer, "String": fmi2String}[kind]
    values = (ctype * n)()
    call = f"fmi2Get{kind}"
    status = host.call(seq.component, call, (fmi2ValueReference * n)(*vrs), ctypes.c_size_t(n), values)
    bad = any(host.variables.get(vr) is None or host.variables[vr].type != kind for vr in vrs)
    forbidden = _forbidden(model, call)
    if not bad and not forbidden and kind == "Real":
        for vr, value in zip(vrs, values):
            v = host.variables[vr]
            if v.causality == "input" and value != model.inputs[v.name]:
                raise Failure(f"input {v.name} reads {value!r}, last accepted value {model.inputs[v.name]!r}")
            if v.causality == "output" and model.clean and model.healthy and not math.isfinite(value):
                raise Failure(f"output {v.name} = {value!r} after finite in-range inputs and steps")
    _outcome(seq, call, status, mark, bad or forbidden)


def _right_time(model, t):
    return (model.time is not None and math.isfinite(t)
            and abs(t - model.time) <= TIME_TOLERANCE * max(1.0, abs(model.time)))


def _do_step(seq, t, h, mark, check_outputs=True):
    """One fmi2DoStep at ``t`` (None: the model's time) with size ``h``; True if it succeeded."""
    host, model = seq.host, seq.model
    t = model.time if t is None and model.time is not None else (0.0 if t is None else t)
    status = host.call(seq.component, "fmi2DoStep", fmi2Real(t), fmi2Real(h), fmi2Boolean(1))
    if _forbidden(model, "fmi2DoStep"):
        _outcome(seq, "fmi2DoStep", status, mark, True)
        return False
    if not (math.isfinite(h) and h > 0.0 and _right_time(model, t)):
        return _step_refused(seq, t, h, status, mark)
    # a healthy instance must take a step of at most MAX_GOOD_STEP from a moderate time, with
    # default parameters (others, e.g. a tiny solver.max_step, may make any step too costly);
    # a step that does not end after the FMU's time may be refused (t + h == t in double
    # precision, or h below the 1e-9 s tolerance on the communication point)
    must_succeed = model.defaults and h <= MAX_GOOD_STEP and abs(model.time) <= 1e9 and t + h > model.time
    if status == WARNING and not host.errors_since(mark, worst=WARNING):
        raise Failure(f"fmi2DoStep(t={t!r}, h={h!r}) returned warning and logged no reason")
    if status not in (OK, WARNING):  # warning: done, with a reason (a step beyond the controller's step.max)
        # the controller refuses a sample as diverged (fmi2Discard) when the speeds or the command
        # leave its divergence limits: the fuzzer's inputs and long steps may do that legitimately
        if must_succeed and not _diverged(host, mark):
            raise Failure(f"fmi2DoStep(t={t!r}, h={h!r}) of a healthy instance returned {STATUS_NAMES[status]}: "
                          f"{host.errors_since(0)[-2:]}")
        return _step_refused(seq, t, h, status, mark)
    if host.errors_since(mark):
        raise Failure(f"a successful fmi2DoStep logged an error: {host.errors_since(mark)}")
    seq.steps_ok += 1
    model.time = t + h
    model.clean = model.clean and MIN_GOOD_STEP <= h <= MAX_GOOD_STEP and abs(model.time) <= 1e9
    if check_outputs:
        _check_outputs(seq)
    return True


def _diverged(host, mark):
    return any("the loop has diverged" in text for text in host.errors_since(mark, worst=DISCARD))


def _step_refused(seq, t, h, status, mark):
    """A step refused in stepComplete (its arguments, or the model): stepFailed after fmi2Discard."""
    policy = seq.host.policy
    if status not in policy.step_refused:
        raise Failure(f"fmi2DoStep(t={t!r}, h={h!r}) returned {STATUS_NAMES[status]}, expected one of "
                      f"{sorted(STATUS_NAMES[s] for s in policy.step_refused)} (time {seq.model.time!r})")
    if not seq.host.errors_since(mark, worst=DISCARD if status == DISCARD else ERROR):
        raise Failure(f"the refused fmi2DoStep(t={t!r}, h={h!r}) logged no reason")
    if status == ERROR:
        seq.model.state = ERROR_STATE
    elif not policy.discard_keeps_state:
        seq.model.state = STEP_FAILED
    return False


def _check_outputs(seq):
    """Outputs finite where the model claims it; counts the other non-finite ones."""
    host, model = seq.host, seq.model
    values = (fmi2Real * len(host.outputs))()
    host.call(seq.component, "fmi2GetReal", (fmi2ValueReference * len(host.outputs))(
        *(v.valueReference for v in host.outputs)), ctypes.c_size_t(len(host.outputs)), values)
    bad = [f"{v.name}={x!r}" for v, x in zip(host.outputs, values) if not math.isfinite(x)]
    if bad and model.clean:
        raise Failure(f"non-finite outputs after finite in-range inputs and steps: {', '.join(bad)}")
    if bad:
        host.counts["fmi2DoStep", "ok with non-finite outputs (inputs, steps or parameters out of range)"] += 1


def _run(seq, n, inputs):
    """Set in-range inputs, then ``n`` steps of :data:`RUN_STEP`; outputs are checked after the last."""
    host, model = seq.host, seq.model
    if inputs:
        names = list(inputs)
        mark = len(host.messages)
        vrs = (fmi2ValueReference * len(names))(*(host.by_name[name].valueReference for name in names))
        status = host.call(seq.component, "fmi2SetReal", vrs, ctypes.c_size_t(len(names)),
                           (fmi2Real * len(names))(*(inputs[name] for name in names)))
        forbidden = _forbidden(model, "fmi2SetReal")
        if not forbidden:
            model.inputs.update(inputs)
        _outcome(seq, "fmi2SetReal", status, mark, forbidden)
    for k in range(n):
        if not _do_step(seq, None, RUN_STEP, len(host.messages), check_outputs=k == n - 1):
            return


def _replay(seq, n):
    """Save, take ``n`` good steps, restore, take them again: the outputs must be identical."""
    host, component, model = seq.host, seq.component, seq.model
    if not model.healthy or not model.defaults or not abs(model.time) <= 1e9:
        return
    outputs = [v.valueReference for v in host.outputs]
    vrs, values = (fmi2ValueReference * len(outputs))(*outputs), (fmi2Real * len(outputs))()
    handle = ctypes.c_void_p()
    host.call(component, "fmi2GetFMUstate", ctypes.byref(handle))
    runs = []
    for _ in range(2):
        t, rows = model.time, []
        for _ in range(n):
            mark = len(host.messages)
            if host.call(component, "fmi2DoStep", fmi2Real(t), fmi2Real(RUN_STEP), fmi2Boolean(1)) != OK:
                if _diverged(host, mark):  # refused with its reason: nothing to replay from here
                    host.call(component, "fmi2SetFMUstate", handle)
                    host.call(component, "fmi2FreeFMUstate", ctypes.byref(handle))
                    return
                raise Failure(f"a 1 ms step at t = {t!r} of a healthy instance was refused during the replay")
            seq.steps_ok += 1
            t += RUN_STEP
            host.call(component, "fmi2GetReal", vrs, ctypes.c_size_t(len(outputs)), values)
            rows.append(bytes(values))  # the bytes, so NaN == NaN and -0.0 != 0.0
        runs.append(rows)
        if seq.steps_ok >= DEEP:
            seq.deep_restores += 1
        host.call(component, "fmi2SetFMUstate", handle)
    host.call(component, "fmi2FreeFMUstate", ctypes.byref(handle))
    if runs[0] != runs[1]:
        raise Failure(f"replaying {n} steps after fmi2SetFMUstate gives other outputs")


def inquiry_args(call):
    """Valid arguments (after the instance) for one of :data:`INQUIRIES`."""
    vr, order, value = (fmi2ValueReference * 1)(0), (fmi2Integer * 1)(1), (fmi2Real * 1)(1.0)
    return {
        "fmi2GetStatus": (0, ctypes.byref(ctypes.c_int())),  # fmi2DoStepStatus
        "fmi2GetRealStatus": (2, ctypes.byref(fmi2Real())),  # fmi2LastSuccessfulTime
        "fmi2GetIntegerStatus": (0, ctypes.byref(fmi2Integer())),
        "fmi2GetBooleanStatus": (3, ctypes.byref(fmi2Integer())),  # fmi2Terminated
        "fmi2GetStringStatus": (1, ctypes.byref(ctypes.c_char_p())),  # fmi2PendingStatus
        "fmi2CancelStep": (),
        "fmi2SetDebugLogging": (fmi2Boolean(1), ctypes.c_size_t(0), None),
        "fmi2GetDirectionalDerivative": (vr, ctypes.c_size_t(1), vr, ctypes.c_size_t(1), value, (fmi2Real * 1)()),
        "fmi2SetRealInputDerivatives": (vr, ctypes.c_size_t(1), order, value),
        "fmi2GetRealOutputDerivatives": (vr, ctypes.c_size_t(1), order, (fmi2Real * 1)()),
    }[call]


def _inquire(seq, call, mark):
    """One of the calls the FMI table lists that these FMUs do not implement themselves."""
    host = seq.host
    args = host.dialect.inquiry_args(call, host.outputs[0].valueReference) if host.dialect else inquiry_args(call)
    status = host.call(seq.component, call, *args)
    fixed = seq.host.policy.answered_by_runtime.get(call)
    if fixed is not None:
        if status != fixed:
            raise Failure(f"{call} returned {STATUS_NAMES[status]}, the runtime answers {STATUS_NAMES[fixed]}")
        return
    if _forbidden(seq.model, call) or status >= ERROR:  # a native FMU: refused, or not provided
        _outcome(seq, call, status, mark, True)


def _check_reset(host, component):
    fresh = host.instantiate("fresh")
    try:
        expected = host.snapshot(fresh)
    finally:
        host.free(fresh)
    if host.snapshot(component) != expected:
        raise Failure("after fmi2Reset the state differs from a fresh instance's")


def _check_another_instance_runs(host):
    """After an instance was lost, a new one initialises and steps normally."""
    seq = Sequence(host)
    try:
        for op in START + [("run", 10, {})]:
            _apply(seq, op)
        if seq.steps_ok != 10:
            raise Failure(f"a new instance after a lost one took {seq.steps_ok} of 10 steps")
    finally:
        host.free(seq.component)


# ------------------------------------------------------------------------------------- driver

def _distribution(values):
    ordered = sorted(values)
    if not ordered:
        return {}
    at = lambda q: ordered[min(len(ordered) - 1, int(q * len(ordered)))]  # noqa: E731
    return {"min": ordered[0], "p10": at(0.1), "p25": at(0.25), "median": statistics.median(ordered),
            "p75": at(0.75), "p90": at(0.9), "max": ordered[-1], "mean": statistics.fmean(ordered)}


def fuzz(fmu_path, seed, examples, max_calls=40, keep_going=False, journal=None, runtime=None):
    """Run ``examples`` random call sequences against the FMU; returns the report dict.

    Parameters
    ----------
    fmu_path : path of the FMU
    seed : int
        Hypothesis seed: the same seed gives the same sequences.
    examples : int
        Number of random sequences (:func:`fixed_sequences` run first, in addition).
    max_calls : int
        Longest random tail of a sequence.
    keep_going : bool
        Count failing sequences and go on (no shrinking), instead of stopping at the first.
    journal : path, optional
        Each sequence is written here before it runs, so a crash leaves the culprit behind.
    runtime : {'pythonfmu', 'native'}, optional
        The status policy (:mod:`fmi2_states`); by default recognised from the FMU.
    """
    with tempfile.TemporaryDirectory(prefix="wmr-fuzz-") as tmp:
        host = Host(fmu_path, extract(str(fmu_path), unzipdir=tmp), runtime)
        failures, ran, last_failing = [], [0], [None]
        depth = {"steps": [], "deep_restores": 0, "deep_resets": 0, "corpus_restores": 0, "corpus_resets": 0}
        corpus = deep_sequences(host, seed)

        @settings(max_examples=examples, database=None, deadline=None, derandomize=False,
                  suppress_health_check=list(HealthCheck), print_blob=False)
        @given(sequences(host, max_calls))
        def property_(sequence):
            ran[0] += 1
            if journal is not None:
                Path(journal).write_text(json.dumps(_jsonable(sequence)))
            try:
                seq = run_sequence(host, sequence)
            except Failure as failure:
                if not keep_going:
                    last_failing[0] = _jsonable(sequence)  # hypothesis re-runs the shrunk one last
                    raise
                failures.append({"error": str(failure), "sequence": _jsonable(sequence)})
                return
            depth["steps"].append(seq.steps_ok)
            depth["deep_restores"] += seq.deep_restores
            depth["deep_resets"] += seq.deep_resets
            if sequence in corpus:
                depth["corpus_restores"] += seq.deep_restores
                depth["corpus_resets"] += seq.deep_resets

        for sequence in fixed_sequences(host) + corpus:
            property_ = example(sequence)(property_)
        started = time.perf_counter()
        try:
            hypothesis_seed(seed)(property_)()
        except Failure as failure:
            failures.append({"error": str(failure), "sequence": last_failing[0]})
        host.slave.freeLibrary()
        steps_per_sequence = depth["steps"]
        return {"fmu": host.md.modelName, "runtime": host.policy.name, "seed": seed, "examples": ran[0],
                "failures": len(failures), "first_failures": failures[:5], "seconds": time.perf_counter() - started,
                "successful_steps": _distribution(steps_per_sequence),
                "share_with_100_steps": (sum(n >= DEEP for n in steps_per_sequence) / len(steps_per_sequence)
                                         if steps_per_sequence else 0.0),
                "restores_after_100_steps": depth["deep_restores"], "resets_after_100_steps": depth["deep_resets"],
                "of_them_from_deep_sequences": {"restores": depth["corpus_restores"],
                                                "resets": depth["corpus_resets"]},
                "statuses": {f"{call} {status}": n for (call, status), n in sorted(host.counts.items())}}


def _jsonable(sequence):
    def plain(x):
        if isinstance(x, bytes):
            return x.hex() if len(x) <= 64 else f"{len(x)} bytes, starting {x[:16].hex()}"
        if isinstance(x, float):
            return repr(x)
        if isinstance(x, dict):
            return {k: repr(v) for k, v in x.items()}
        return x
    return [[plain(x) for x in op] for op in sequence]


def main(argv=None):
    parser = argparse.ArgumentParser(description="Fuzz an FMU's FMI 2.0 or 3.0 interface with random call sequences.")
    parser.add_argument("fmu", help="path of the .fmu")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--examples", type=int, default=100)
    parser.add_argument("--max-calls", type=int, default=40)
    parser.add_argument("--keep-going", action="store_true", help="count failures instead of stopping at the first")
    parser.add_argument("--runtime", choices=sorted(POLICIES), help="status policy (default: from the FMU)")
    parser.add_argument("--report", help="write the JSON report here (default: stdout)")
    parser.add_argument("--journal", help="write each sequence here before it runs")
    args = parser.parse_args(argv)
    report = fuzz(args.fmu, args.seed, args.examples, args.max_calls, args.keep_going, args.journal, args.runtime)
    text = json.dumps(report, indent=1)
    if args.report:
        Path(args.report).write_text(text)
    else:
        print(text)
    return 1 if report["failures"] else 0


if __name__ == "__main__":
    sys.exit(main())
