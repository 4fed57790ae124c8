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

Speed: steps 4 and 5 run in the compiled stepping kernel (:mod:`.kernel`, C) on the plan of
:mod:`.plan`, a chunk of communication points per call, FMI 2.0 and 3.0 alike; where no C compiler
is found, in the Python loop of :mod:`.plan`. Both call
the FMI functions that fmpy loaded, with value references and values in preallocated ctypes
arrays shared by the two ends of each connection group, and give bit-identical results
(docs/master.md). What differs between FMI 2.0 and 3.0 (names, types, initialisation,
fmi3DoStep's outputs) is in :mod:`.fmi_api`; an FMU's version is its model description's, and
every FMU of a system must have the same.
"""


import contextlib
import ctypes
import logging
import os
import tempfile
from pathlib import Path

from fmpy.fmi2 import fmi2ValueReference

from wmr_ismc.fmu_src.ssp import with_reference

from . import instances as fmu_instances
from . import kernel, plan
from .errors import FmuError, SspError, TerminationRequested, WiringError
from .files import Connection, read_description, read_ssp
from .inprocess import RECORDED
from .wiring import check_wiring, connect_by_name, controller_values

# what callers of simulate() and run() pass in and catch
__all__ = ["Connection", "FmuError", "SspError", "TerminationRequested", "WiringError", "controller_values", "simulate",
           "run", "wmr_roles"]

log = logging.getLogger(__name__)

ALGORITHMS = ("gauss-seidel", "jacobi")
LOOPS = ("auto", "kernel", "python")
LOOP_VARIABLE = "WMR_MASTER_LOOP"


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
             record=(), record_every=1, on_row=None, progress=None, start_time=0.0, inject=None, on_rows=None,
             loop="auto"):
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
        Receives each recorded row, ``values`` in the order of ``record``. The list may be reused.
    on_rows : callable(block), optional
        Receives the recorded rows about a hundred times a run, as a float array of one row per
        record point, time first (cheaper than ``on_row`` per row).
    progress : callable(steps_done), optional
        Called about a hundred times.
    inject : dict of (component, input) to callable(t) -> float, optional
        Test signals (Gauss-Seidel only): at each communication point t, ``inject[c, name](t)``
        is added to the value that the connection into input ``name`` of component ``c``
        carries, just before ``c`` receives it. Recorded outputs are the sources' own values.
    loop : {'auto', 'kernel', 'python'}
        The stepping loop (:func:`stepping_loop`): 'auto' is the compiled kernel where a C
        compiler is found, else the Python loop.

    Returns
    -------
    float
        Wall-clock time of the stepping loop (s), initialisation excluded.

    Raises
    ------
    WiringError
        Before anything is instantiated, for a system that cannot run as wired.
    FmuError
        When an FMU call fails; rows up to the failure have been passed to ``on_row`` and ``on_rows``.
    TerminationRequested
        When an FMI 3.0 FMU sets ``terminateSimulation`` in a step: the run ends at that step's start, whose
        rows have been passed on, and every instance gets ``fmi3Terminate``.
    """
    if algorithm not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {algorithm!r}; choose one of {', '.join(ALGORITHMS)}")
    if inject and algorithm != "gauss-seidel":
        # under Jacobi a value set after the steps feeds the next step, so the time would be off by one
        raise ValueError("inject needs algorithm='gauss-seidel'")
    with contextlib.ExitStack() as stack:
        if isinstance(fmus, dict):
            paths, defaults, ssp_connections, ssp_step = dict(fmus), {}, None, None
        else:
            workdir = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="wmr-master-")))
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
            for name in order:  # idle instances of earlier runs, reset, where there are (.instances)
                instances[name] = fmu_instances.take(name, paths[name], descriptions[name])
            wall = _run(instances, order, connections, values, algorithm, recorded, start_time, step, steps,
                        record_every, on_row, on_rows, progress, inject or {}, loop)
        except FmuError as error:
            failed.append(error.component)
            raise
        finally:
            for name, instance in instances.items():
                fmu_instances.give_back(instance, paths[name], failed=name in failed)
    return wall


def stepping_loop(loop="auto", fmi_version="2.0"):
    """Which loop :func:`simulate` runs for ``loop``: 'kernel' (the compiled one, :mod:`.kernel`) or
    'python' (:func:`.plan.python_loop`); 'auto' is ``$WMR_MASTER_LOOP`` if set (so that every
    process of a sweep or a benchmark can be switched), else the kernel where it can be built.
    The kernel steps the FMI versions of :data:`.kernel.FMI_VERSIONS` (2.0 and 3.0); a system of
    another (or of mixed versions) steps in the Python loop."""
    if loop == "auto":
        loop = os.environ.get(LOOP_VARIABLE) or "auto"
    if loop not in LOOPS:
        raise ValueError(f"unknown loop {loop!r} (${LOOP_VARIABLE} or loop=); choose one of {', '.join(LOOPS)}")
    if loop == "python" or fmi_version not in kernel.FMI_VERSIONS:
        return "python"
    if kernel.library() is None:
        if loop == "kernel":
            raise RuntimeError("the stepping kernel cannot be built here (see the warning above); use loop='auto'")
        return "python"
    return "kernel"


def _run(instances, order, connections, values, algorithm, recorded, t0, h, steps, every, on_row, on_rows,
         progress, inject, loop):
    groups = plan.groups(instances, connections)
    recorder = plan.Recorder(instances, recorded)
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
                    raise g.non_finite_error(t0)
                g.target.call(g.setter, *g.set_args[1:], time=t0)

    def exit_initialization(name):
        instances[name].call(f"{instances[name].api.prefix}ExitInitializationMode", time=t0)

    sources = plan.sources(instances, order, groups)  # Jacobi: ahead of the loop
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

    ops = plan.stepping_plan(instances, order, groups, algorithm, connections, inject)
    versions = {inst.api.version for inst in instances.values()}
    if stepping_loop(loop, versions.pop() if len(versions) == 1 else None) == "kernel":
        return kernel.kernel_loop(kernel.library(), ops, t0, h, steps, every, recorder, on_row, on_rows, progress)
    return plan.python_loop(ops, t0, h, steps, every, recorder, on_row, on_rows, progress)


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


def run(scenario, fmus=None, ssp=None, algorithm="gauss-seidel", on_row=None, progress=None, record=RECORDED,
        on_rows=None, loop="auto"):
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
    on_row, progress, record, on_rows, loop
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
                    record_every=scenario.record_every, on_row=on_row, progress=progress, on_rows=on_rows,
                    loop=loop)
