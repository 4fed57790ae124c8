"""The stepping plan of the master and the Python loop that runs it.

A plan is the list of FMI calls of one communication step in the order of the algorithm, each
an :class:`Op` naming its instance and, for a get or a set, its connection group: all variables
of one type flowing from one component to another, through one shared ctypes array. The
source's ``fmi2Get*`` writes into it and the target's ``fmi2Set*`` reads from it, so no value
passes through Python between the two calls. The compiled kernel (:mod:`.kernel`) runs the
same plan from the same arrays; :func:`python_loop` is the loop it replaces where there is no
C compiler (and the reference it is tested against).
"""

import collections
import ctypes
import math
import time
from typing import NamedTuple

import numpy as np
from fmpy.fmi2 import fmi2ValueReference

from .errors import FmuError, TerminationRequested
from .fmi_api import REAL_TYPES

NON_FINITE = 1000  # pseudo status of the finiteness check of the values an FMU returned
TERMINATION = 1001  # pseudo status: an FMI 3.0 step set terminateSimulation


class Group:
    """Variables of one type flowing from one component to another, through one shared array.

    ``get``/``set`` are unprototyped pointers to the FMI functions, called with arguments
    that are already ctypes objects: that skips ctypes' per-argument conversion, which
    measured 0.2 us per call, a tenth of the cost of an FMI call into a pythonfmu FMU.
    """

    def __init__(self, source, target, kind, outputs, inputs, names):
        ctype, getter, _ = source.api.types[kind]
        setter = target.api.types[kind][2]
        n = len(outputs)
        self.source, self.target, self.kind, self.getter, self.setter = source, target, kind, getter, setter
        self.names, self.is_real = tuple(names), kind in REAL_TYPES
        self.values = (ctype * n)()
        # the same memory as doubles without ctypes' per-element conversion: iterating the view
        # costs a fifth of iterating the array, and the finiteness check runs every step
        self._doubles = memoryview(self.values).cast("B").cast("d") if self.is_real else None
        self.outputs = (fmi2ValueReference * n)(*outputs)
        self.inputs = (fmi2ValueReference * n)(*inputs)
        self.get_args = (source.handle, *source.api.array_args(self.outputs, self.values))
        self.set_args = (target.handle, *target.api.array_args(self.inputs, self.values))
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

    def non_finite_error(self, t):
        bad = ", ".join(f"{n} = {v!r}" for n, v in zip(self.names, self.values) if not math.isfinite(v))
        return FmuError(self.source.name, self.getter, None, t, self.source.messages,
                        detail=f"{self.getter} returned a non-finite output: {bad}")


def groups(instances, connections):
    grouped = collections.defaultdict(lambda: ([], [], []))
    for c in connections:
        source, target = instances[c.source], instances[c.target]
        out = {v.name: v for v in source.md.modelVariables}[c.output]
        inp = {v.name: v for v in target.md.modelVariables}[c.input]
        outputs, inputs, names = grouped[c.source, c.target, out.type]
        outputs.append(out.valueReference)
        inputs.append(inp.valueReference)
        names.append(out.name)
    return [Group(instances[s], instances[t], kind, o, i, n) for (s, t, kind), (o, i, n) in grouped.items()]


class Op(NamedTuple):
    """One FMI call of a communication step: ``kind`` 'get', 'set', 'step' or 'add' (the test
    signals of ``terms``, (index in the group's array, signal(t)), added before the set)."""
    kind: str
    instance: object
    group: Group = None
    terms: tuple = ()


def _injection(group, connections, inject):
    """The 'add' op of ``inject``'s signals into a group's shared array, or None.

    The source's fmi2Get* rewrites the array every step, so the addition never accumulates.
    """
    if not inject or not group.is_real:
        return None
    source, target = group.source.name, group.target.name
    inputs = [c.input for c in connections if (c.source, c.target) == (source, target)
              and {v.name: v for v in group.target.md.modelVariables}[c.input].type in REAL_TYPES]
    terms = tuple((i, inject[target, name]) for i, name in enumerate(inputs) if (target, name) in inject)
    return Op("add", group.target, group, terms) if terms else None


def sources(instances, order, groups):
    """The components without connected inputs (a reference generator): under Jacobi they step and
    publish ahead of the others, their outputs exact since they depend on nothing."""
    return [n for n in order if all(g.target is not instances[n] for g in groups)]


def stepping_plan(instances, order, groups, algorithm, connections=(), inject=None):
    """The ops of one communication step: Gauss-Seidel sets, step, gets per component in ``order``;
    Jacobi the sources' steps, gets and sets, then all other steps, then their gets and sets."""
    per_component = []
    for name in order:
        inst = instances[name]
        sets = [Op("set", inst, g) for g in groups if g.target is inst]
        adds = [op for g in groups if g.target is inst for op in (_injection(g, connections, inject),) if op]
        gets = [Op("get", inst, g) for g in groups if g.source is inst]
        per_component.append((adds + sets, Op("step", inst), gets))
    if algorithm == "gauss-seidel":
        return [op for sets, step, gets in per_component for op in (*sets, step, *gets)]
    ahead = {id(instances[name]) for name in sources(instances, order, groups)}
    ops = []
    for first in (True, False):  # the sources, then the loop
        ahead_now = [(name, p) for name, p in zip(order, per_component) if (id(instances[name]) in ahead) == first]
        ops += [step for _, (_, step, _) in ahead_now]
        ops += [op for _, (_, _, gets) in ahead_now for op in gets]
        ops += [Op("set", g.target, g) for g in groups if (id(g.source) in ahead) == first]
    return ops


class Recorder:
    """The recorded values in order, one getter call per component and type."""

    def __init__(self, instances, recorded):
        self.instances, self.recorded = instances, recorded
        by_call = collections.defaultdict(list)
        for index, (component, v) in enumerate(recorded):
            by_call[component, v.type].append((index, v.valueReference))
        self.calls = []  # (instance, getter, type, value references, values, columns, the getter's arguments)
        for (component, kind), items in by_call.items():
            instance = instances[component]
            ctype, getter, _ = instance.api.types[kind]
            n = len(items)
            vrs, values = (fmi2ValueReference * n)(*(vr for _, vr in items)), (ctype * n)()
            self.calls.append((instance, getter, kind, vrs, values, [i for i, _ in items],
                               instance.api.array_args(vrs, values)))
        self.row = [0.0] * len(recorded)

    def read(self, t):
        """The row at ``t`` (a list, reused), after the checks the kernel makes too."""
        row = self.row
        for instance, getter, kind, _, values, columns, args in self.calls:
            instance.call(getter, *args, time=t)
            for i, value in zip(columns, values):
                row[i] = value if kind in REAL_TYPES else float(value)
        if not math.isfinite(sum(row)) and not all(map(math.isfinite, row)):
            raise self.non_finite_error(next(i for i, x in enumerate(row) if not math.isfinite(x)), row[:], t)
        return row

    def non_finite_error(self, column, row, t):
        component, v = self.recorded[column]
        getter = self.instances[component].api.types[v.type][1]
        return FmuError(component, getter, None, t, self.instances[component].messages,
                        detail=f"{getter} returned a non-finite value: {v.name} = {row[column]!r}")


def record_points(k_begin, k_end, steps, every):
    """How many of the points k_begin <= k < k_end are record points (every n-th and the last)."""
    n = (k_end - 1) // every - (k_begin - 1) // every if k_end > k_begin else 0
    return n + (1 if k_begin <= steps < k_end and steps % every else 0)


def python_loop(plan, t0, h, steps, every, recorder, on_row, on_rows, progress):
    """Run ``plan`` for k = 0 .. steps in Python; the wall time of the loop (s).

    ``on_rows`` receives the rows of each progress chunk as an array (time first), as the
    kernel's caller passes them; ``on_row`` each row as it is read.
    """
    # every doStep's arguments hold the one c_double of the communication point, set once per step
    t_c, h_c = ctypes.c_double(t0), ctypes.c_double(h)
    ops = []
    for op in plan:
        inst, g = op.instance, op.group
        if op.kind == "step":
            flag = inst.api.types["Boolean"][0](1)  # noSetFMUStatePriorToCurrentPoint
            ops.append((inst.slave.dll[inst.api.do_step], (inst.handle, t_c, h_c, flag, *inst.step_outputs[:-1]),
                        inst, inst.api.do_step))
            if inst.step_outputs:
                ops.append((_termination_check(inst.step_outputs[-1][1]), (), inst, "terminateSimulation"))
        elif op.kind == "set":
            ops.append((g.set, g.set_args, inst, g.setter))
        elif op.kind == "get":
            ops.append((g.get, g.get_args, inst, g.getter))
            if g.is_real:
                ops.append((g.check_finite, (), inst, g))
        else:
            ops.append((_adder(g.values, op.terms), (t_c,), inst, "inject"))
    record = on_row is not None or on_rows is not None
    report_every = max(1, steps // 100)
    chunk = []
    start = time.perf_counter()
    try:
        for k in range(steps + 1):
            t = t0 + k * h
            if record and (k % every == 0 or k == steps):
                row = recorder.read(t)
                if on_row is not None:
                    on_row(t, row)
                if on_rows is not None:
                    chunk.append([t, *row])
            if k == steps:
                break
            t_c.value = t
            for fn, args, inst, what in ops:
                status = fn(*args)
                if status > 1:
                    if status == NON_FINITE:
                        raise what.non_finite_error(t)
                    if status == TERMINATION:
                        raise TerminationRequested(inst.name, t, inst.messages)
                    inst.fail(what, status, t)
            if k % report_every == 0:
                if on_rows is not None and chunk:
                    block, chunk = np.array(chunk), []
                    on_rows(block)
                if progress is not None:
                    progress(k)
    finally:
        if on_rows is not None and chunk:  # the rows up to a failure are kept
            block, chunk = np.array(chunk), []
            on_rows(block)
    return time.perf_counter() - start


def _termination_check(terminate_simulation):
    def check():
        return TERMINATION if terminate_simulation.value else 0
    return check


def _adder(values, terms):
    def add(t):
        for i, signal in terms:
            values[i] += signal(t.value)
        return 0
    return add
