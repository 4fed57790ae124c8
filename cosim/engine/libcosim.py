"""The second engine: the controller and plant FMUs of ``WMRSystem.ssp`` run by libcosim.

libcosim (through libcosimpy) loads the SSP (extracted here with the master's checks); this module only sets the scenario's
parameter values as initial values, steps in chunks of ``record_every`` steps and reads the
recorded variables from a last-value observer after each chunk.

libcosim's fixed-step algorithm is Jacobi (every FMU steps on the outputs of the previous
communication point), so its results equal those of :func:`cosim.engine.master.run` with
``algorithm="jacobi"``, not those of the Gauss-Seidel default: there is a one-step delay in
the plant-to-controller connection. Time is kept in integer nanoseconds, so the step must be
a whole number of nanoseconds.

The values at t = 0 cannot come from the last-value observer (libcosim initialises inside the
first step), so they come from a time-series observer that is stopped after the first chunk;
that observer records only Real variables, so the Boolean outputs at t = 0 are recomputed: ``saturated``
from the commanded torques with the controller's definition, the tracking monitor's (``tracking.lost``,
``command.chatter``) false, as the monitor watches from the second sample on.
"""

import logging
import tempfile
import time
from pathlib import Path

from wmr_ismc.controller.sampled import BOOLEAN_OUTPUTS
from wmr_ismc.fmu_src.ssp import with_reference

from .errors import RunError
from .files import keep_pythonfmu_globals, read_ssp, safe_extract
from .inprocess import RECORDED

log = logging.getLogger(__name__)

# libcosimpy's enum values (CosimEnums): causality input/parameter/output, type real/.../boolean
_INPUT, _PARAMETER, _OUTPUT = 0, 1, 2
_REAL, _INTEGER, _STRING, _BOOLEAN = 0, 1, 2, 3


def run(scenario, ssp, on_row=None, progress=None, record=RECORDED):
    """Co-simulate ``scenario`` with libcosim; the same contract as :func:`cosim.engine.inprocess.run`.

    Parameters
    ----------
    scenario : cosim.config.scenario.Scenario
    ssp : path of ``WMRSystem.ssp`` (a reference component generating the trajectory is set up too, but
        libcosim initialises every FMU before it passes values, so the controller refuses the start values
        of its reference inputs: see :func:`cosim.engine.runners.engine_runner`)
    on_row : callable(time, values), optional
    progress : callable(steps_done), optional
    record : sequence of str
        Variable names, each in exactly one of the two FMUs.

    Returns
    -------
    float
        Wall-clock time of the stepping (s), libcosim's initialisation in the first step included.
    """
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.ERROR)
    step_ns = round(scenario.step * 1e9)
    if abs(step_ns - scenario.step * 1e9) > 1e-6:
        raise ValueError(f"libcosim keeps time in nanoseconds; step = {scenario.step} s is not a whole number of them")
    with tempfile.TemporaryDirectory(prefix="wmr-libcosim-") as tmp:
        system = read_ssp(ssp, Path(tmp) / "ssp")
        for name, fmu in system.components.items():
            keep_pythonfmu_globals(safe_extract(fmu, Path(tmp) / name))
        # an SSD without a FixedStepAlgorithm annotation crashes libcosim unless the step is given
        try:
            execution = CosimExecution.from_ssp_file(str(Path(tmp) / "ssp"), step_size=step_ns)
        except AssertionError as error:  # libcosimpy reports a failed load with an assert
            raise RuntimeError(f"libcosim cannot load {ssp}: {error}") from None
        return _simulate(execution, scenario, on_row, progress, record)


def _simulate(execution, scenario, on_row, progress, record):
    from libcosimpy._internal import get_last_error_message
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimObserver import CosimObserver

    slaves = {info.name.decode(): info.index for info in execution.slave_infos()}
    variables = {name: {v.name.decode(): v for v in execution.slave_variables(index)}
                 for name, index in slaves.items()}
    roles = _roles(variables)
    values = {"controller": scenario.controller, "plant": scenario.plant}
    if "reference" in roles:
        values["controller"], values["reference"] = with_reference(scenario.controller)
    for role, table in values.items():
        _set_initial_values(execution, slaves[roles[role]], roles[role], variables[roles[role]], table)

    columns = []  # (slave index, reference, type) per recorded name
    for name in record:
        owners = [s for s, table in variables.items() if name in table]
        producers = [s for s in owners if variables[s][name].causality == _OUTPUT]
        owners = producers if len(producers) == 1 else owners
        if len(owners) != 1:
            raise ValueError(f"recorded variable {name!r} is in {' and '.join(owners) or 'no component'}")
        v = variables[owners[0]][name]
        columns.append((slaves[owners[0]], v.reference, v.type))
    last = CosimObserver.create_last_value()
    read_last = _last_value_reader(last, columns)
    execution.add_observer(last)
    every, steps = scenario.record_every, scenario.steps
    first = CosimObserver.create_time_series(buffer_size=every + 2)
    execution.add_observer(first)
    for index, reference, kind in columns:
        if kind == _REAL:
            first.start_time_series(index, reference, CosimVariableType.REAL)

    def fail(t):
        raise RunError(f"libcosim run of {scenario.name!r} failed between t = {t:.6g} s and the next "
                       f"record: {get_last_error_message()}", t)

    report_every = max(1, steps // 100)
    start = time.perf_counter()
    k = 0
    while k < steps:
        n = min(every, steps - k)
        if not execution.step(n):
            fail(k * scenario.step)
        if k == 0 and on_row is not None:
            on_row(0.0, _first_row(first, columns, scenario.controller["limit.tau_max"], record))
            for index, reference, kind in columns:
                if kind == _REAL:
                    first.stop_time_series(index, reference, CosimVariableType.REAL)
        k += n
        if on_row is not None:
            on_row(execution.status().current_time / 1e9, read_last())
        if progress is not None and k // report_every != (k - n) // report_every:
            progress(k)
    return time.perf_counter() - start


def _roles(variables):
    roles = {}
    for name, table in variables.items():
        inputs = {n for n, v in table.items() if v.causality == _INPUT}
        if "tau.right" in inputs:
            roles["plant"] = name
        if "pose.x" in inputs:
            roles["controller"] = name
        if any(n == "desired.x" and v.causality == _OUTPUT for n, v in table.items()):
            roles["reference"] = name
    if not {"plant", "controller"} <= set(roles):
        raise ValueError(f"the SSP must hold the plant and the controller; found components {', '.join(variables)}")
    return roles


def _set_initial_values(execution, index, component, table, values):
    setters = {_REAL: execution.real_initial_value, _INTEGER: execution.integer_initial_value,
               _BOOLEAN: execution.boolean_initial_value, _STRING: execution.string_initial_value}
    for name, value in values.items():
        v = table.get(name)
        if v is None or v.causality != _PARAMETER:
            raise ValueError(f"{component} has no parameter {name!r}")
        if not setters[v.type](index, v.reference, value):
            raise ValueError(f"libcosim refused {component}.{name} = {value!r}")


def _first_row(series, columns, tau_max, record):
    values = {}
    for position, (index, reference, kind) in enumerate(columns):
        if kind == _REAL:
            # libcosimpy 0.0.6 returns nothing for sample_count=1, so ask for two
            _, step_numbers, samples = series.time_series_real_samples(index, reference, from_step=0, sample_count=2)
            if not step_numbers or step_numbers[0] != 0:
                raise RuntimeError(f"libcosim kept no sample of {record[position]!r} at t = 0")
            values[record[position]] = samples[0]
    row = []
    for position, (index, reference, kind) in enumerate(columns):
        if kind == _REAL:
            row.append(values[record[position]])
        elif record[position] == "saturated":
            row.append(float(abs(values["tau.right"]) > tau_max or abs(values["tau.left"]) > tau_max))
        elif record[position] in BOOLEAN_OUTPUTS:  # the monitor's: false until it has watched a sample
            row.append(0.0)
        else:
            raise ValueError(f"libcosim cannot record the non-Real {record[position]!r} at t = 0")
    return row


def _last_value_reader(observer, columns):
    """A function returning the recorded row, with one observer call per slave and type."""
    getters = {_REAL: observer.last_real_values, _INTEGER: observer.last_integer_values,
               _BOOLEAN: observer.last_boolean_values}
    groups = {}
    for position, (index, reference, kind) in enumerate(columns):
        groups.setdefault((index, kind), []).append((position, reference))
    calls = [(getters[kind], index, [r for _, r in items], [p for p, _ in items])
             for (index, kind), items in groups.items()]
    row = [0.0] * len(columns)

    def read():
        for getter, index, references, positions in calls:
            for position, value in zip(positions, getter(index, references)):
                row[position] = float(value)
        return row

    return read
