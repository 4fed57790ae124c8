"""The co-simulation master: FMI 2.0 and 3.0 co-simulation FMUs run by fmpy at a fixed communication step.

What it does, in order:

1. Load the FMUs, from paths (``{"plant": "WMRPlant.fmu", ...}``) or from an SSP file, whose
   ``SystemStructure.ssd`` gives the components, the connections and the parameter bindings.
2. Check the wiring before t = 0: every connection joins an existing output to an existing
   input of the same type, every input is connected or given a value, every parameter and
   recorded variable exists. Each problem is a :class:`WiringError` naming the variable.
3. Initialise: parameters are set after instantiation, then every component enters
   initialisation mode; in the stepping order each component receives its sources' current
   outputs and leaves initialisation mode, so that a component that samples its inputs in
   ``exitInitializationMode`` (the controller) sees the initial outputs of the ones before it.
4. Step with t_k = t_0 + k h (never a running sum). Gauss-Seidel (default): each component in
   ``order`` takes its inputs from the latest outputs, steps, and publishes its outputs before
   the next one steps. Jacobi: every component steps on the outputs of t_k, then all outputs
   are exchanged (libcosim's fixed-step algorithm; a one-step delay in every connection), except that
   a component without connected inputs (a source: the reference generator) steps and publishes first,
   its outputs exact since it depends on nothing.
5. Record chosen variables every ``record_every`` steps and at the stop time.

With the plant first and the controller second, Gauss-Seidel is the ordering of the
in-process reference :mod:`cosim.engine.inprocess`: the controller's doStep(t, h) samples the plant at
t + h, which the plant has just reached.

Speed: the FMI calls go straight to the ctypes functions that fmpy loaded (``_functions``),
with value references and values in preallocated ctypes arrays. A connection group (all
variables from one component to another, of one type) shares a single array: the source's
getter writes into it and the target's setter reads from it, so no value passes
through Python between the two calls. What differs between FMI 2.0 and 3.0 (names, types,
initialisation, fmi3DoStep's outputs) is in :mod:`.fmi_api`; an FMU's version is its model
description's, and every FMU of a system must have the same.
"""


import collections
import contextlib
import ctypes
import logging
import math
import tempfile
import time
from pathlib import Path

from fmpy.fmi2 import fmi2ValueReference

from wmr_ismc.fmu_src.ssp import with_reference

from .errors import STATUS, FmuError, SspError, WiringError
from .files import Connection, keep_pythonfmu_globals, read_description, read_ssp, safe_extract
from .fmi_api import REAL_TYPES, api_of
from .inprocess import RECORDED
from .wiring import check_wiring, connect_by_name, controller_values

# what callers of simulate() and run() pass in and catch
__all__ = ["Connection", "FmuError", "SspError", "WiringError", "controller_values", "simulate", "run", "wmr_roles"]

log = logging.getLogger(__name__)

ALGORITHMS = ("gauss-seidel", "jacobi")
LOG_LINES_KEPT = 20  # per instance; the tail goes into the error of a failed run
NON_FINITE = 1000  # pseudo status of the finiteness check of the values an FMU returned


class _Instance:
    """One instantiated FMU with its raw FMI functions and a tail of its log."""

    def __init__(self, name, path, md, unzip_dir):
        self.name, self.path, self.md = name, path, md
        self.api = api_of(md)
        self.slave = self.api.slave_class(guid=md.guid, unzipDirectory=str(unzip_dir), instanceName=name,
                                          modelIdentifier=md.coSimulation.modelIdentifier)
        self.fn = self.slave._functions  # raw ctypes functions: return the status, never raise
        self.messages = collections.deque(maxlen=LOG_LINES_KEPT)
        self.alive = False
        keep_pythonfmu_globals(unzip_dir)
        try:
            self._callbacks = self.api.instantiate(self.slave, name, self._log)
        except Exception:  # fmpy raises a bare Exception when the instantiation returns NULL
            raise FmuError(name, f"{self.api.prefix}Instantiate", None, 0.0, self.messages) from None
        self.alive = True
        self.component = self.slave.component
        self.handle = ctypes.c_void_p(self.component)
        self.step_outputs = self.api.step_outputs()  # fmi3DoStep's output arguments, kept alive here

    def _log(self, status, text):
        """The instance's log: the tail kept for errors, everything forwarded to logging."""
        label = STATUS[status] if 0 <= status < len(STATUS) else str(status)
        self.messages.append(f"[{label}] {text}")
        log.log(logging.DEBUG if status == 0 else logging.WARNING, "%s [%s] %s", self.name, label, text)

    def call(self, function, *args, time=0.0):
        """Call a raw FMI function, raising :class:`FmuError` on error, discard or fatal."""
        status = self.fn[function](self.component, *args)
        if status > 1:
            self.fail(function, status, time)
        return status

    def fail(self, function, status, time):
        if status == NON_FINITE:  # ``function`` is the _Group whose values came back non-finite
            bad = ", ".join(f"{n} = {v!r}" for n, v in zip(function.names, function.values) if not math.isfinite(v))
            raise FmuError(self.name, function.getter, None, time, self.messages,
                           detail=f"{function.getter} returned a non-finite output: {bad}")
        if status >= 3:  # after error or fatal only the FreeInstance call is allowed
            self.alive = False
        raise FmuError(self.name, function, status, time, self.messages)

    def close(self, terminate):
        if terminate and self.alive:
            self.fn[self.api.terminate](self.component)
        self.fn[self.api.free_instance](self.component)
        self.slave.freeLibrary()


class _Group:
    """Variables of one type flowing from one component to another, through one shared array.

    ``get``/``set`` are unprototyped pointers to the FMI functions, called with arguments
    that are already ctypes objects: that skips ctypes' per-argument conversion, which
    measured 0.2 us per call, a tenth of the cost of an FMI call into a pythonfmu FMU.
    """

    def __init__(self, source, target, kind, outputs, inputs, names):
        ctype, getter, _ = source.api.types[kind]
        setter = target.api.types[kind][2]
        n = len(outputs)
        self.source, self.target, self.getter, self.setter = source, target, getter, setter
        self.names, self.is_real = tuple(names), kind in REAL_TYPES
        self.values = (ctype * n)()
        # the same memory as doubles without ctypes' per-element conversion: iterating the view
        # costs a fifth of iterating the array, and the finiteness check runs every step
        self._doubles = memoryview(self.values).cast("B").cast("d") if self.is_real else None
        self.get_args = (source.handle, *source.api.array_args((fmi2ValueReference * n)(*outputs), self.values))
        self.set_args = (target.handle, *target.api.array_args((fmi2ValueReference * n)(*inputs), self.values))
        self.get = source.slave.dll[getter]
        self.set = target.slave.dll[setter]

    def check_finite(self):
        """0, or :data:`NON_FINITE` if a Real the source returned is NaN or infinite.

        A NaN passed on would make the target fail instead and hide the FMU that produced it.
        One sum is the fast test; it can overflow to inf for huge finite values, so then
        every value is looked at.
        """
        if math.isfinite(sum(self._doubles)) or all(map(math.isfinite, self._doubles)):
            return 0
        return NON_FINITE


def _groups(instances, connections):
    grouped = collections.defaultdict(lambda: ([], [], []))
    for c in connections:
        source, target = instances[c.source], instances[c.target]
        out = {v.name: v for v in source.md.modelVariables}[c.output]
        inp = {v.name: v for v in target.md.modelVariables}[c.input]
        outputs, inputs, names = grouped[c.source, c.target, out.type]
        outputs.append(out.valueReference)
        inputs.append(inp.valueReference)
        names.append(out.name)
    return [_Group(instances[s], instances[t], kind, o, i, n) for (s, t, kind), (o, i, n) in grouped.items()]


def _recorder(instances, recorded):
    """A function returning the recorded values in order, one getter call per component and type."""
    calls, positions = [], []
    by_call = collections.defaultdict(list)
    for index, (component, v) in enumerate(recorded):
        by_call[component, v.type].append((index, v.valueReference))
    for (component, kind), items in by_call.items():
        instance = instances[component]
        ctype, getter, _ = instance.api.types[kind]
        n = len(items)
        values = (ctype * n)()
        calls.append((instance, getter, instance.api.array_args((fmi2ValueReference * n)(*(vr for _, vr in items)),
                                                                values)))
        positions.append(([i for i, _ in items], values, kind in REAL_TYPES))
    row = [0.0] * len(recorded)

    def read(t):
        for instance, getter, args in calls:
            instance.call(getter, *args, time=t)
        for indices, values, is_real in positions:
            for i, value in zip(indices, values):
                row[i] = value if is_real else float(value)
        if not math.isfinite(sum(row)) and not all(map(math.isfinite, row)):
            index = next(i for i, x in enumerate(row) if not math.isfinite(x))
            component, v = recorded[index]
            getter = instances[component].api.types[v.type][1]
            raise FmuError(component, getter, None, t, instances[component].messages,
                           detail=f"{getter} returned a non-finite value: {v.name} = {row[index]!r}")
        return row

    return read


def _set_values(instance, md, values, time):
    """Set parameters or input values by name (initialisation only, so fmpy's list calls are fine)."""
    table = {v.name: v for v in md.modelVariables}
    api = instance.api
    for name, value in values.items():
        v = table[name]
        vr = (fmi2ValueReference * 1)(v.valueReference)
        if v.type == "String":
            instance.call(api.set_string, *api.array_args(vr, (ctypes.c_char_p * 1)(value.encode("utf-8"))), time=time)
        else:
            ctype, _, setter = api.types[v.type]
            instance.call(setter, *api.array_args(vr, (ctype * 1)(value)), time=time)


def simulate(fmus, stop_time, step=None, connections=None, parameters=None, order=None, algorithm="gauss-seidel",
             record=(), record_every=1, on_row=None, progress=None, start_time=0.0, inject=None):
    """Co-simulate FMUs at a fixed communication step.

    Parameters
    ----------
    fmus : dict of str to path, or path of a ``.ssp`` file
        Component names and their FMU files, or an SSP that gives components, connections,
        parameter values and (optionally) the step.
    stop_time : float
        End of the run (s); must be a whole number of steps after ``start_time``.
    step : float, optional
        Communication step (s); required unless the SSP gives one.
    connections : sequence of Connection, optional
        Default: the SSP's connections, or outputs to inputs of the same name.
    parameters : dict of str to dict of str to value, optional
        Values per component for parameters or unconnected inputs; they update the SSP's.
    order : sequence of str, optional
        Gauss-Seidel stepping order of the components (default: the order of ``fmus``).
    algorithm : {'gauss-seidel', 'jacobi'}
    record : sequence of str
        Variable names to record, each unique among the components.
    record_every : int
        Record every n-th communication point; the stop time is always recorded.
    on_row : callable(time, values), optional
        Receives each recorded row, ``values`` in the order of ``record``. The list is reused.
    progress : callable(steps_done), optional
        Called about a hundred times.
    inject : dict of (component, input) to callable(t) -> float, optional
        Test signals (Gauss-Seidel only): at each communication point t, ``inject[c, name](t)``
        is added to the value that the connection into input ``name`` of component ``c``
        carries, just before ``c`` receives it. Recorded outputs are the sources' own values.

    Returns
    -------
    float
        Wall-clock time of the stepping loop (s), initialisation excluded.

    Raises
    ------
    WiringError
        Before anything is instantiated, for a system that cannot run as wired.
    FmuError
        When an FMU call fails; rows up to the failure have been passed to ``on_row``.
    """
    if algorithm not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {algorithm!r}; choose one of {', '.join(ALGORITHMS)}")
    if inject and algorithm != "gauss-seidel":
        # under Jacobi a value set after the steps feeds the next step, so the time would be off by one
        raise ValueError("inject needs algorithm='gauss-seidel'")
    with contextlib.ExitStack() as stack:
        workdir = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="wmr-master-")))
        if isinstance(fmus, dict):
            paths, defaults, ssp_connections, ssp_step = dict(fmus), {}, None, None
        else:
            system = read_ssp(fmus, workdir / "ssp")
            paths, defaults, ssp_connections, ssp_step = (system.components, system.parameters,
                                                          system.connections, system.step)
        step = ssp_step if step is None else step
        if step is None or not step > 0:
            raise ValueError(f"the communication step must be a positive number of seconds, got {step!r}")
        steps = round((stop_time - start_time) / step)
        if steps < 1 or abs(start_time + steps * step - stop_time) > 1e-9 * max(1.0, abs(stop_time)):
            raise ValueError(f"stop time {stop_time} s is not a whole, positive number of steps of {step} s "
                             f"after {start_time} s")
        descriptions = {}
        for name, path in paths.items():
            descriptions[name] = read_description(name, path, start_time)
        if connections is None:
            connections = ssp_connections if ssp_connections is not None else connect_by_name(descriptions)
        values = {c: dict(defaults.get(c, {})) for c in paths}
        for component, table in (parameters or {}).items():
            if component not in paths:
                raise WiringError(f"parameters given for unknown component {component!r}; "
                                  f"components: {', '.join(paths)}")
            values[component].update(table)
        order = list(paths) if order is None else list(order)
        if sorted(order) != sorted(paths):
            raise WiringError(f"order {order} must name each component once: {', '.join(paths)}")
        recorded = check_wiring(descriptions, connections, values, record)
        driven = {(c.target, c.input) for c in connections}
        for key in inject or {}:
            if key not in driven or {v.name: v for v in descriptions[key[0]].modelVariables}[key[1]].type != "Real":
                raise WiringError(f"inject: {key[0]}.{key[1]} is not a connected Real input")

        instances = {}
        failed = []
        try:
            for name in order:
                unzip_dir = safe_extract(paths[name], workdir / name)
                instances[name] = _Instance(name, paths[name], descriptions[name], unzip_dir)
            wall = _run(instances, order, connections, values, algorithm, recorded, start_time, step, steps,
                        record_every, on_row, progress, inject or {})
        except FmuError as error:
            failed.append(error.component)
            raise
        finally:
            for name, instance in instances.items():
                instance.close(terminate=name not in failed)
    return wall


def _injector(group, connections, inject, t_c):
    """An op that adds the test signals of ``inject`` to a group's shared array in place.

    It is called with the communication point (the loop's c_double), like every op with its
    prepared arguments; the source's getter rewrites the array every step, so the addition never
    accumulates.
    """
    inputs = [c.input for c in connections if (c.source, c.target) == (group.source.name, group.target.name)
              and {v.name: v for v in group.target.md.modelVariables}[c.input].type == "Real"]
    target = group.target.name
    terms = [(i, inject[target, name]) for i, name in enumerate(inputs) if (target, name) in inject]
    values = group.values

    def add(t):
        for i, signal in terms:
            values[i] += signal(t.value)
        return 0

    return (add, (t_c,), group.target, "inject") if terms and group.is_real else None


def _run(instances, order, connections, values, algorithm, recorded, t0, h, steps, every, on_row, progress,
         inject=None):
    groups = _groups(instances, connections)
    read_row = _recorder(instances, recorded)
    # parameters before setupExperiment, input values in initialisation mode (as libcosim does)
    for name in order:
        inst = instances[name]
        table = {v.name: v for v in inst.md.modelVariables}
        _set_values(inst, inst.md, {n: x for n, x in values[name].items() if table[n].causality != "input"}, t0)
        inst.api.enter_initialization(inst, t0, t0 + steps * h)
        _set_values(inst, inst.md, {n: x for n, x in values[name].items() if table[n].causality == "input"}, t0)

    def transfer(into=None):
        for g in groups:
            if into is None or g.target is into:
                g.source.call(g.getter, *g.get_args[1:], time=t0)
                if g.is_real and g.check_finite():
                    g.source.fail(g, NON_FINITE, t0)
                g.target.call(g.setter, *g.set_args[1:], time=t0)

    def exit_initialization(name):
        instances[name].call(f"{instances[name].api.prefix}ExitInitializationMode", time=t0)

    sources = [n for n in order if all(g.target is not instances[n] for g in groups)]  # Jacobi: ahead of the loop
    if algorithm == "gauss-seidel":
        for name in order:
            transfer(into=instances[name])
            exit_initialization(name)
        transfer()
    else:
        for name in sources:
            exit_initialization(name)
        transfer()
        for name in order:
            if name not in sources:
                exit_initialization(name)
        transfer()

    # the stepping plan: (function, arguments, instance, FMI function name); every doStep's
    # arguments hold the one c_double of the communication point, set once per step
    t_c, h_c = ctypes.c_double(t0), ctypes.c_double(h)
    plan = []
    for name in order:
        inst = instances[name]
        sets = [(g.set, g.set_args, inst, g.setter) for g in groups if g.target is inst]
        if inject:
            adders = [_injector(g, connections, inject, t_c) for g in groups if g.target is inst]
            sets = [op for op in adders if op is not None] + sets
        gets = [op for g in groups if g.source is inst
                for op in ((g.get, g.get_args, inst, g.getter),) + (((g.check_finite, (), inst, g),) if g.is_real else ())]
        flag = inst.api.types["Boolean"][0](1)  # noSetFMUStatePriorToCurrentPoint
        step_args = (inst.handle, t_c, h_c, flag, *inst.step_outputs[:-1])
        plan.append((sets, (inst.slave.dll[inst.api.do_step], step_args, inst, inst.api.do_step), gets))
    if algorithm == "gauss-seidel":
        ops = [op for sets, do_step, gets in plan for op in (*sets, do_step, *gets)]
    else:
        ahead = {instances[name] for name in sources}
        ops = []
        for first in (True, False):  # the sources, then the loop
            ops += [do_step for name, (_, do_step, _) in zip(order, plan) if (instances[name] in ahead) == first]
            ops += [op for name, (_, _, gets) in zip(order, plan) if (instances[name] in ahead) == first
                    for op in gets]
            ops += [(g.set, g.set_args, g.target, g.setter) for g in groups if (g.source in ahead) == first]
    ops = tuple(ops)

    report_every = max(1, steps // 100)
    start = time.perf_counter()
    t = t0
    for k in range(steps + 1):
        t = t0 + k * h
        if on_row is not None and (k % every == 0 or k == steps):
            on_row(t, read_row(t))
        if k == steps:
            break
        t_c.value = t
        for fn, args, inst, what in ops:
            status = fn(*args)
            if status > 1:
                inst.fail(what, status, t)
        if progress is not None and k % report_every == 0:
            progress(k)
    return time.perf_counter() - start


# ----------------------------------------------------------------------------- the WMR scenarios

def wmr_roles(descriptions):
    """Which component is the plant, the controller and (if there is one) the reference, by their signals.

    The plant is the component with the input ``tau.right``; the controller the one with the
    input ``pose.x``; the reference the one with the output ``desired.x``.
    """
    roles = {}
    for component, md in descriptions.items():
        signals = {(v.causality, v.name) for v in md.modelVariables}
        for role, signal in (("plant", ("input", "tau.right")), ("controller", ("input", "pose.x")),
                             ("reference", ("output", "desired.x"))):
            if signal in signals:
                if role in roles:
                    raise WiringError(f"both {roles[role]} and {component} look like the {role} "
                                      f"({signal[0]} {signal[1]})")
                roles[role] = component
    for role in ("plant", "controller"):  # the reference is optional
        if role not in roles:
            raise WiringError(f"no component looks like the {role}; components: {', '.join(descriptions)}")
    return roles


def run(scenario, fmus=None, ssp=None, algorithm="gauss-seidel", on_row=None, progress=None, record=RECORDED):
    """Co-simulate a scenario through the controller and plant FMUs.

    The same contract as :func:`cosim.engine.inprocess.run`, so the two are interchangeable engines.

    Parameters
    ----------
    scenario : cosim.config.scenario.Scenario
    fmus : dict with keys 'controller', 'plant' and optionally 'reference', optional
        Paths of the FMUs, wired by equal names. With a reference FMU (WMRReference.fmu) it generates
        the scenario's trajectory and the controller reads it from its inputs (trajectory.kind = 'input').
    ssp : path, optional
        The system as an SSP instead (its connections and parameter bindings; the scenario's
        parameter values override the bindings).
    algorithm : {'gauss-seidel', 'jacobi'}
        Gauss-Seidel steps the reference (if any), the plant, then the controller.
    on_row, progress, record
        As for :func:`simulate`; ``record`` defaults to :data:`cosim.engine.inprocess.RECORDED`.

    Returns the wall-clock time of the stepping loop (s).
    """
    if (fmus is None) == (ssp is None):
        raise ValueError("give either fmus (controller and plant paths) or ssp")
    if fmus is not None:
        source = dict(fmus)
        descriptions = {name: read_description(name, path) for name, path in source.items()}
    else:
        source = ssp
        with tempfile.TemporaryDirectory(prefix="wmr-ssp-") as tmp:
            system = read_ssp(ssp, tmp)
            descriptions = {name: read_description(name, path) for name, path in system.components.items()}
    roles = wmr_roles(descriptions)
    parameters = {roles["plant"]: dict(scenario.plant)}
    order = [roles["plant"], roles["controller"]]
    if "reference" in roles:
        parameters[roles["controller"]], parameters[roles["reference"]] = with_reference(scenario.controller)
        order.insert(0, roles["reference"])
    else:
        parameters[roles["controller"]] = controller_values(scenario.controller)
    return simulate(source, scenario.stop_time, scenario.step, parameters=parameters,
                    order=order, algorithm=algorithm, record=record,
                    record_every=scenario.record_every, on_row=on_row, progress=progress)
