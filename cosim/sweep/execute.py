"""Parameter sweeps and Monte Carlo runs of a scenario, one FMU co-simulation per case, on Dask.

A sweep file (TOML) names the parameters to vary; every other parameter keeps the scenario's
value::

    description = "mass and inertia error, 0-3x the paper's disturbance"
    seed = 7            # required when a parameter has a distribution
    samples = 40        # draws of the distribution parameters, required with them
    override_constraints = false   # true: run gains that violate condition (25)

    [parameters.mass_scale]          # a label: the column of sweep.csv
    targets = ["plant.robot.mass"]   # default: the label itself
    scale = true                     # values multiply the scenario's value
    start = 0.7                      # a range: start, stop and num (inclusive) or step
    stop = 1.3
    num = 5

    [parameters."controller.gain.k1"]
    values = [0.9, 2.0, 4.0]         # a list; `"controller.gain.k1" = [0.9, 2.0]` is the same

    [parameters.x0]
    targets = ["plant.initial.x"]
    distribution = "normal"          # normal: mean, std, optional low/high (a truncated normal)
    mean = 1.5                       # uniform: low, high
    std = 0.2
    low = 1.0
    high = 2.0

    [divergence]
    pos_err_m = 5.0     # a case whose position error exceeds this (m) is stopped as diverged

    [success]
    pos_err_late_max_m = 0.1   # a finished case is 'ok' when every listed metric is <= its bound

    [report]
    metric = "pos_err_late_max_m"            # ranks the worst cases, colours the heat map
    heatmap = ["mass_scale", "inertia_scale"]  # two grid labels
    worst = 10

Targets are ``controller.<name>`` (:data:`controller.parameters.BY_NAME`), ``plant.<name>``
(:data:`plant.parameters.DEFAULTS`), ``step`` or ``stop_time``. Every name, range, count and
distribution is checked, and every case's parameter set is resolved against the parameter
tables, before anything runs; a problem is a :class:`SweepError` naming the key.

Cases: the Cartesian product of the grid parameters (in file order, the last one varying
fastest), and for each grid point the ``samples`` draws of the distribution parameters. Every
grid point sees the same draws (common random numbers, so grid points differ only in the grid
parameters). Each distribution parameter draws from its own generator,
``numpy.random.default_rng([seed, crc32(label)])``, all up front: the draws depend on the seed
and the label, not on the order of the file, the number of workers or the order of completion.

Statuses of a case: ``ok`` (ran to the stop time and met ``[success]``), ``failed`` (ran to
the stop time, missed ``[success]``; the error column says which bound), ``diverged`` (stopped
early: position error above ``[divergence] pos_err_m`` or a non-finite recorded value),
``rejected`` (the gains violate condition (25); not run), ``error`` (the case raised, e.g. an
FMU call failed, or the worker was lost). Metrics are written for ``ok`` and ``failed`` cases.

sweep.csv is appended to as cases complete (so an interrupted sweep keeps its rows) and
rewritten in case order at the end. A case is identified by a hash of everything that decides
its row (resolved parameters, run settings, divergence and success bounds, the FMUs' bytes), so
a rerun into the same folder skips the cases it finds there. sweep.csv holds no timings, so the
same spec, seed, scenario and FMUs give the same file on any number of workers; timings go to
sweep.json.
"""

import contextlib
import csv
import hashlib
import itertools
import json
import logging
import math
import os
import tempfile
import time
import zlib
from collections import namedtuple
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

import numpy as np

import controller.parameters as controller_parameters
import plant.parameters as plant_parameters

from . import inprocess, metrics, packaged, scenario as scenarios

log = logging.getLogger(__name__)

RUN_SETTINGS = ("step", "stop_time")
STATUSES = ("ok", "failed", "diverged", "rejected", "error")
DISTRIBUTIONS = {"uniform": ("low", "high"), "normal": ("mean", "std", "low", "high")}
GRID_KEYS = ("values", "start", "stop", "num", "step")
PARAMETER_KEYS = ("targets", "scale", "distribution", "values", "start", "stop", "num", "step", "low", "high",
                  "mean", "std")
TOP_KEYS = ("description", "seed", "samples", "override_constraints", "parameters", "divergence", "success", "report")
DEFAULT_DIVERGENCE_M = 5.0  # far outside any built-in trajectory: the robot has lost it
DEFAULT_SUCCESS = {"pos_err_late_max_m": 0.1}  # the tracking error the paper reports
REPORT_DEFAULTS = {"metric": "pos_err_late_max_m", "heatmap": None, "worst": 10}
FMU_NAMES = ("controller", "plant")


class SweepError(ValueError):
    """A sweep file or sweep folder that cannot be run as given; raised before any case runs."""


class Diverged(RuntimeError):
    """Raised from the row callback to stop a case whose error has left the bound."""


Parameter = namedtuple("Parameter", "label targets scale values distribution")
Parameter.__doc__ = ("One swept quantity: ``values`` (a tuple) for a grid, or ``distribution`` "
                     "(name and its arguments) for random draws; applied to each of ``targets``.")

Spec = namedtuple("Spec", "name description seed samples override_constraints parameters divergence_m success report")
Spec.__doc__ = "A checked sweep file."

Case = namedtuple("Case", "index case_id values scenario")
Case.__doc__ = "One co-simulation: its position, id, the swept values by label and the resolved scenario."


def metric_names():
    """Names of the fields of :func:`cosim.metrics.summarize`, in its order."""
    # summarize is the one definition of the metrics; ask it rather than repeat the list
    probe = np.zeros(2, dtype=[(n, float) for n in ("time",) + inprocess.RECORDED])
    probe["time"] = (0.0, 1.0)
    return tuple(metrics.summarize(probe, 1.0))


# ------------------------------------------------------------------------------------ the file

def builtin_names():
    """Names of the sweep files shipped with the package."""
    return packaged.builtin_names("cosim.sweeps")


def load_spec(name_or_path):
    """Load a built-in sweep file by name, or a sweep file by path, and check it."""
    text, name, _ = packaged.read_toml_text(name_or_path, "cosim.sweeps", "sweep", SweepError)
    return parse_spec(text, name=name)


def parse_spec(text, name="<sweep>"):
    """A checked :data:`Spec` from TOML text.

    Raises
    ------
    SweepError
        Naming the key, for unknown keys or parameters, empty ranges, non-positive counts,
        bad distributions, a parameter targeted twice, or a missing seed or sample count.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise SweepError(f"{name}: not valid TOML: {error}") from None
    _no_unknown(data, TOP_KEYS, name)
    table = data.get("parameters")
    if not isinstance(table, dict) or not table:
        raise SweepError(f"{name}: no [parameters] to sweep")
    parameters, targeted = [], {}
    for label, entry in _parameter_entries(table, name):
        parameter = _parse_parameter(label, entry, f"{name}: parameter {label!r}")
        for target in parameter.targets:
            if target in targeted:
                raise SweepError(f"{name}: {target!r} is set by both {targeted[target]!r} and {label!r}")
            targeted[target] = label
        parameters.append(parameter)
    random = [p.label for p in parameters if p.distribution is not None]
    samples, seed = data.get("samples"), data.get("seed")
    if random:
        if samples is None or seed is None:
            raise SweepError(f"{name}: {', '.join(random)} have distributions: give 'samples' and 'seed'")
        if not _is_int(samples) or samples < 1:
            raise SweepError(f"{name}: samples must be a positive whole number, got {samples!r}")
        if not _is_int(seed) or seed < 0:
            raise SweepError(f"{name}: seed must be a whole number >= 0, got {seed!r}")
    elif samples is not None:
        raise SweepError(f"{name}: samples = {samples!r} but no parameter has a distribution "
                         "(a deterministic case run twice gives the same row)")
    divergence = data.get("divergence", {})
    _no_unknown(divergence, ("pos_err_m",), f"{name}: [divergence]")
    divergence_m = divergence.get("pos_err_m", DEFAULT_DIVERGENCE_M)
    if not _is_number(divergence_m) or not divergence_m > 0:
        raise SweepError(f"{name}: [divergence] pos_err_m must be a positive number of metres, got {divergence_m!r}")
    known_metrics = metric_names()
    success = data.get("success", DEFAULT_SUCCESS)
    for metric, bound in success.items():
        if metric not in known_metrics:
            raise SweepError(f"{name}: [success] unknown metric {metric!r}; known: {', '.join(known_metrics)}")
        if not _is_number(bound):
            raise SweepError(f"{name}: [success] {metric} must be a number, got {bound!r}")
    report = {**REPORT_DEFAULTS, **data.get("report", {})}
    _no_unknown(report, tuple(REPORT_DEFAULTS), f"{name}: [report]")
    if report["metric"] not in known_metrics:
        raise SweepError(f"{name}: [report] unknown metric {report['metric']!r}; known: {', '.join(known_metrics)}")
    grid = [p.label for p in parameters if p.values is not None]
    if report["heatmap"] is not None:
        axes = report["heatmap"]
        if not (isinstance(axes, list) and len(axes) == 2 and all(a in grid for a in axes) and axes[0] != axes[1]):
            raise SweepError(f"{name}: [report] heatmap must name two different grid parameters "
                             f"({', '.join(grid) or 'there are none'}), got {axes!r}")
    if not _is_int(report["worst"]) or report["worst"] < 1:
        raise SweepError(f"{name}: [report] worst must be a positive whole number, got {report['worst']!r}")
    override = data.get("override_constraints", False)
    if not isinstance(override, bool):
        raise SweepError(f"{name}: override_constraints must be true or false, got {override!r}")
    return Spec(name, str(data.get("description", "")), seed, samples if random else None, override,
                tuple(parameters), float(divergence_m), {k: float(v) for k, v in success.items()}, report)


def _parameter_entries(table, name, prefix=""):
    """(label, entry) pairs; nested tables without parameter keys are name prefixes (``[parameters.plant.robot]``)."""
    for key, entry in table.items():
        label = f"{prefix}{key}"
        if isinstance(entry, dict) and entry and not set(entry) & set(PARAMETER_KEYS):
            yield from _parameter_entries(entry, name, label + ".")
        else:
            yield label, entry


def _parse_parameter(label, entry, where):
    if isinstance(entry, list):
        entry = {"values": entry}
    if not isinstance(entry, dict):
        raise SweepError(f"{where}: give a list of values or a table (values, a range or a distribution), "
                         f"got {entry!r}")
    _no_unknown(entry, PARAMETER_KEYS, where)
    targets = entry.get("targets", [label])
    if not (isinstance(targets, list) and targets and all(isinstance(t, str) for t in targets)):
        raise SweepError(f"{where}: targets must be a non-empty list of parameter names, got {targets!r}")
    scale = entry.get("scale", False)
    if not isinstance(scale, bool):
        raise SweepError(f"{where}: scale must be true or false, got {scale!r}")
    kinds = [_target_kind(t, where) for t in targets]
    grid_keys = [k for k in GRID_KEYS if k in entry]
    if "distribution" in entry:
        if grid_keys:
            raise SweepError(f"{where}: give either a distribution or grid keys, not both ({', '.join(grid_keys)})")
        values, distribution = None, _parse_distribution(entry, where)
    else:
        values, distribution = _parse_grid(entry, where), None
    numeric = distribution is not None or all(_is_number(v) for v in values)
    if (scale or distribution is not None) and any(k is not float for k in kinds):
        raise SweepError(f"{where}: scale and distributions need numeric targets; "
                         f"{', '.join(t for t, k in zip(targets, kinds) if k is not float)} is not")
    if not numeric and any(k is float for k in kinds):
        raise SweepError(f"{where}: values for numeric parameters must be numbers, got {values!r}")
    return Parameter(label, tuple(targets), scale, values, distribution)


def _target_kind(target, where):
    """The Python type of a target's value; raises naming unknown targets."""
    if target in RUN_SETTINGS:
        return float
    section, _, key = target.partition(".")
    tables = {"controller": controller_parameters.DEFAULTS, "plant": plant_parameters.DEFAULTS}
    if section not in tables or not key:
        raise SweepError(f"{where}: unknown parameter {target!r}; give controller.<name>, plant.<name>, "
                         f"{' or '.join(RUN_SETTINGS)}")
    if key not in tables[section]:
        raise SweepError(f"{where}: unknown {section} parameter {key!r} in {target!r}; known: "
                         f"{', '.join(sorted(tables[section]))}")
    default = tables[section][key]
    return bool if isinstance(default, bool) else str if isinstance(default, str) else float


def _parse_grid(entry, where):
    if "values" in entry:
        extra = [k for k in ("start", "stop", "num", "step") if k in entry]
        if extra:
            raise SweepError(f"{where}: give either values or a range, not both ({', '.join(extra)})")
        values = entry["values"]
        if not isinstance(values, list) or not values:
            raise SweepError(f"{where}: values must be a non-empty list, got {values!r}")
        for v in values:
            if not (_is_number(v) or isinstance(v, (str, bool))):
                raise SweepError(f"{where}: values must be numbers, strings or booleans, got {v!r}")
        return tuple(float(v) if _is_number(v) else v for v in values)
    if "start" not in entry or "stop" not in entry:
        raise SweepError(f"{where}: give values, a range (start, stop and num or step) or a distribution")
    start, stop = entry["start"], entry["stop"]
    if not (_is_number(start) and _is_number(stop)):
        raise SweepError(f"{where}: start and stop must be numbers, got {start!r} and {stop!r}")
    if ("num" in entry) == ("step" in entry):
        raise SweepError(f"{where}: a range needs exactly one of num and step")
    if "num" in entry:
        num = entry["num"]
        if not _is_int(num) or num < 1:
            raise SweepError(f"{where}: num must be a positive whole number, got {num!r} (empty range)")
        if num == 1 and start != stop:
            raise SweepError(f"{where}: num = 1 with start != stop; give values = [{start}] instead")
        return tuple(float(v) for v in np.linspace(start, stop, num))
    step = entry["step"]
    if not _is_number(step) or step == 0 or not math.isfinite(step):
        raise SweepError(f"{where}: step must be a non-zero number, got {step!r}")
    count = math.floor((stop - start) / step + 1e-9) + 1  # the tolerance keeps stop when it is a whole step
    if count < 1:
        raise SweepError(f"{where}: empty range: start = {start}, stop = {stop}, step = {step}")
    return tuple(float(start + i * step) for i in range(count))


def _parse_distribution(entry, where):
    kind = entry["distribution"]
    if kind not in DISTRIBUTIONS:
        raise SweepError(f"{where}: unknown distribution {kind!r}; choose {' or '.join(DISTRIBUTIONS)}")
    allowed = DISTRIBUTIONS[kind]
    extra = [k for k in ("low", "high", "mean", "std") if k in entry and k not in allowed]
    if extra:
        raise SweepError(f"{where}: a {kind} distribution has no {', '.join(extra)} (it takes {', '.join(allowed)})")
    args = {}
    for key in allowed:
        value = entry.get(key)
        required = kind == "uniform" or key in ("mean", "std")
        if value is None and required:
            raise SweepError(f"{where}: a {kind} distribution needs {key}")
        if value is not None and not (_is_number(value) and math.isfinite(value)):
            raise SweepError(f"{where}: {key} must be a finite number, got {value!r}")
        args[key] = float(value) if value is not None else (-math.inf if key == "low" else math.inf)
    if not args["low"] < args["high"]:
        raise SweepError(f"{where}: low = {args['low']} must be below high = {args['high']}")
    if kind == "normal":
        if not args["std"] > 0:
            raise SweepError(f"{where}: std must be positive, got {args['std']}")
        from scipy.stats import norm
        mass = norm.cdf(args["high"], args["mean"], args["std"]) - norm.cdf(args["low"], args["mean"], args["std"])
        if not mass > 1e-9:
            raise SweepError(f"{where}: the bounds [{args['low']}, {args['high']}] hold no probability of "
                             f"a normal of mean {args['mean']} and std {args['std']}")
    return (kind, args)


def _no_unknown(table, allowed, where):
    if not isinstance(table, dict):
        raise SweepError(f"{where} must be a table")
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise SweepError(f"{where}: unknown key(s) {', '.join(unknown)}; allowed: {', '.join(allowed)}")


def _is_number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _is_int(value):
    return isinstance(value, int) and not isinstance(value, bool)


# ----------------------------------------------------------------------------------- the cases

def draw(parameter, seed, samples):
    """The ``samples`` values of a distribution parameter, from its own seeded generator."""
    from scipy.stats import truncnorm
    kind, args = parameter.distribution
    # one stream per label: adding or reordering parameters does not change the others' draws
    rng = np.random.default_rng([seed, zlib.crc32(parameter.label.encode())])
    u = rng.random(samples)
    if kind == "uniform":
        return args["low"] + (args["high"] - args["low"]) * u
    a, b = (args["low"] - args["mean"]) / args["std"], (args["high"] - args["mean"]) / args["std"]
    # inverse CDF of one uniform per draw: no rejection loop, so the stream is one number per sample
    return truncnorm.ppf(u, a, b, loc=args["mean"], scale=args["std"])


def cases(spec, base, fmu_digests=()):
    """Every case of the sweep, in case order, each resolved against the parameter tables.

    Parameters
    ----------
    spec : Spec
    base : cosim.scenario.Scenario
        The values of everything the sweep does not vary, and the reference of ``scale``.
    fmu_digests : sequence of str
        Content hashes of the FMUs, part of each case id.

    Returns
    -------
    list of Case

    Raises
    ------
    SweepError
        For a case whose parameters the tables reject (naming the case and its values), or two
        identical cases.
    """
    grid = [p for p in spec.parameters if p.values is not None]
    random = [p for p in spec.parameters if p.distribution is not None]
    draws = [draw(p, spec.seed, spec.samples) for p in random]
    result, seen = [], {}
    for point in itertools.product(*(p.values for p in grid)):
        for sample in range(spec.samples or 1):
            chosen = dict(zip((p.label for p in grid), point))
            chosen.update((p.label, float(d[sample])) for p, d in zip(random, draws))
            values = {p.label: chosen[p.label] for p in spec.parameters}  # file order
            index = len(result)
            sc = _apply(base, spec.parameters, values, f"{spec.name}: case {index} {_describe(values)}")
            case_id = _case_id(sc, spec, fmu_digests)
            if case_id in seen:
                raise SweepError(f"{spec.name}: cases {seen[case_id]} and {index} are the same run "
                                 f"{_describe(values)}; remove the duplicate grid value")
            seen[case_id] = index
            result.append(Case(index, case_id, values, sc))
    return result


def _apply(base, parameters, values, where):
    run = {"step": base.step, "stop_time": base.stop_time}
    changes = {"controller": {}, "plant": {}, "run": {}}
    for p in parameters:
        for target in p.targets:
            if target in RUN_SETTINGS:
                section, key, current = "run", target, run[target]
            else:
                section, _, key = target.partition(".")
                current = getattr(base, section)[key]
            changes[section][key] = values[p.label] * current if p.scale else values[p.label]
    try:
        return base.replace(stop_time=changes["run"].get("stop_time"), step=changes["run"].get("step"),
                            controller=changes["controller"], plant=changes["plant"])
    except scenarios.ScenarioError as error:
        raise SweepError(f"{where}: {error}") from None


def _describe(values):
    return "(" + ", ".join(f"{k} = {v!r}" for k, v in values.items()) + ")"


def _case_id(sc, spec, fmu_digests):
    """Hash of everything that decides a case's row."""
    identity = {"stop_time": sc.stop_time, "step": sc.step, "record_interval": sc.record_interval,
                "controller": sc.controller, "plant": sc.plant, "divergence_m": spec.divergence_m,
                "success": spec.success, "override_constraints": spec.override_constraints,
                "fmus": list(fmu_digests)}
    return hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()[:16]


# ---------------------------------------------------------------------------- one case, a worker

def _local_file(name, digest, data):
    """``data`` as a file in this machine's temp dir, written once per content hash."""
    path = Path(tempfile.gettempdir()) / f"wmr-sweep-{digest}" / name
    if not path.is_file():
        path.parent.mkdir(parents=True, exist_ok=True)
        # worker processes of one machine share the temp dir: write aside, then rename atomically
        partial = path.with_name(f".{name}.{os.getpid()}")
        partial.write_bytes(data)
        os.replace(partial, path)
    return path


def run_case(task, files):
    """Co-simulate one case through the FMUs; runs on a worker and never raises.

    Parameters
    ----------
    task : dict
        ``index``, ``case_id``, ``values`` (by label), ``name``, ``stop_time``, ``step``,
        ``record_interval``, ``controller``, ``plant``, ``divergence_m``, ``success``,
        ``override_constraints``.
    files : dict of str to (file name, sha256, bytes)
        The FMUs (``controller``, ``plant``) and, for a CSV trajectory, ``trajectory``.

    Returns
    -------
    dict
        The case's row (index, case_id, values, status, error and the metrics of a finished
        run), plus ``wall_time_s`` of the case.
    """
    from controller import check
    from . import master

    start = time.perf_counter()
    row = {"index": task["index"], "case_id": task["case_id"], **task["values"], "status": "ok", "error": ""}
    try:
        paths = {key: _local_file(*files[key]) for key in FMU_NAMES}
        controller = dict(task["controller"])
        if "trajectory" in files:
            controller["trajectory.file"] = str(_local_file(*files["trajectory"]))
        sc = scenarios.make(task["name"], "", task["stop_time"], task["step"], task["record_interval"],
                            controller, task["plant"])
        if not task["override_constraints"]:
            check.enforce(sc.controller, sc.stop_time)
        rows = []
        ex, ey = (inprocess.RECORDED.index(n) for n in ("error.x", "error.y"))
        bound = task["divergence_m"]

        def keep(t, values):
            # sum() is non-finite when any value is: one cheap test per recorded row
            if not math.isfinite(sum(values)):
                raise Diverged(f"non-finite value at t = {t:.6g} s")
            error = math.hypot(values[ex], values[ey])
            if error > bound:
                raise Diverged(f"position error {error:.4g} m > {bound:g} m at t = {t:.6g} s")
            rows.append((t, *values))

        master.run(sc, fmus=paths, on_row=keep)
        data = np.rec.fromarrays(np.array(rows).T, names=("time",) + inprocess.RECORDED)
        summary = metrics.summarize(data, sc.plant["limit.tau_max"])
        row.update(summary)
        missed = [f"{m} = {summary[m]:.4g} > {b:g}" if math.isfinite(summary[m]) else f"{m} = {summary[m]}"
                  for m, b in task["success"].items() if not summary[m] <= b]
        if missed:
            row.update(status="failed", error="; ".join(missed))
    except Diverged as error:
        row.update(status="diverged", error=str(error))
    except check.ConstraintError as error:
        row.update(status="rejected", error=str(error))
    except Exception as error:  # a case's failure is its result; the sweep goes on
        row.update(status="error", error=f"{type(error).__name__}: {error}")
    row["wall_time_s"] = time.perf_counter() - start
    return row


def _task(case, spec):
    sc = case.scenario
    return {"index": case.index, "case_id": case.case_id, "values": case.values, "name": sc.name,
            "stop_time": sc.stop_time, "step": sc.step, "record_interval": sc.record_interval,
            "controller": sc.controller, "plant": sc.plant, "divergence_m": spec.divergence_m,
            "success": spec.success, "override_constraints": spec.override_constraints}


# ------------------------------------------------------------------------------- the sweep.csv

def columns(spec):
    """Column names of sweep.csv."""
    return ("index", "case_id", *(p.label for p in spec.parameters), "status", "error", *metric_names())


def format_value(value):
    """A value as sweep.csv writes it."""
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)  # shortest text that reads back to the same float
    if isinstance(value, str):
        return " | ".join(value.splitlines())  # one line per case
    return str(value)


def _write_rows(path, names, rows):
    """Write sweep.csv atomically: a reader never sees half a file."""
    partial = path.with_name(path.name + ".partial")
    with open(partial, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(names)
        for row in rows:
            writer.writerow([format_value(row.get(n)) for n in names])
    os.replace(partial, path)


def read_rows(path):
    """The rows of a sweep.csv as dicts of strings, and its header."""
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = next(reader, None)
        if header is None:
            return [], None
        # a row cut short by an interruption has fewer fields; it is dropped and its case rerun
        rows = [dict(zip(header, fields)) for fields in reader if len(fields) == len(header)]
    return rows, tuple(header)


def _resume(path, names, by_id, retry_errors):
    """Rows of ``path`` to keep, keyed by case id; the file is rewritten with exactly those."""
    if not path.is_file():
        return {}
    rows, header = read_rows(path)
    if header is not None and header != names:
        raise SweepError(f"{path} has other columns than this sweep; use another --out or remove the file")
    stale = sorted({r["case_id"] for r in rows} - set(by_id))
    if stale:
        raise SweepError(f"{path} holds {len(stale)} case(s) that are not in this sweep (e.g. {stale[0]}: another "
                         "spec, scenario or FMU build); use another --out or remove the file")
    kept = {r["case_id"]: r for r in rows if not (retry_errors and r["status"] == "error")}
    for case_id, row in kept.items():
        row["index"] = str(by_id[case_id].index)
    _write_rows(path, names, sorted(kept.values(), key=lambda r: int(r["index"])))
    return kept


# ---------------------------------------------------------------------------------- execution

@contextlib.contextmanager
def client_for(workers=None, scheduler=None):
    """A dask.distributed Client: on the cluster at ``scheduler``, or on an embedded LocalCluster.

    The embedded cluster has ``workers`` processes (default: the CPU count) of one thread each:
    a case is CPU-bound Python, so threads would only share one GIL.
    """
    try:
        from distributed import Client, LocalCluster
    except ModuleNotFoundError:
        raise RuntimeError("sweeps run on dask.distributed: pip install 'dask[distributed]'") from None
    if scheduler is not None:
        if workers is not None:
            raise ValueError("--workers sizes the embedded cluster; an existing cluster (--scheduler) keeps its own")
        with Client(scheduler) as client:
            yield client
        return
    n = os.cpu_count() if workers is None else workers
    if not _is_int(n) or n < 1:
        raise ValueError(f"workers must be a positive whole number, got {workers!r}")
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=logging.WARNING) as cluster, \
            Client(cluster) as client:
        yield client


def _file_entry(path):
    data = Path(path).read_bytes()
    return (Path(path).name, hashlib.sha256(data).hexdigest()[:16], data)


def run(scenario="paper-circle", spec="robustness", out=None, workers=None, scheduler=None, stop=None,
        fmu_dir=None, retry_errors=False, progress=True, report=True, client=None):
    """Run a sweep: every case of ``spec`` on ``scenario``, through the FMUs, on Dask.

    Parameters
    ----------
    scenario : str or cosim.scenario.Scenario
        Built-in name or TOML file.
    spec : str or Spec
        Built-in sweep name (``cosim/sweeps/``) or TOML file.
    out : path, optional
        Output folder, default ``results/sweep-<spec>``; a rerun into it skips the cases done.
    workers : int, optional
        Processes of the embedded LocalCluster (default: the CPU count).
    scheduler : str, optional
        Address of an existing cluster (``tcp://host:port``); its workers need this package
        installed, nothing else (the FMUs travel as bytes).
    stop : float, optional
        Override the scenario's stop time (s).
    fmu_dir : path, optional
        Where the FMUs are or are built (default that of ``wmr-cosim run``).
    retry_errors : bool
        Rerun the cases whose recorded status is ``error``.
    progress : bool
        Show a progress bar (on a terminal).
    report : bool
        Write sweep.md and its figures.
    client : distributed.Client, optional
        Use this client instead of ``workers``/``scheduler``.

    Returns
    -------
    dict
        What sweep.json holds: counts per status, success rate, wall time, paths.
    """
    from .run_command import FMU_DIR, ensure_fmus

    sc = scenario if isinstance(scenario, scenarios.Scenario) else scenarios.load(scenario)
    if stop is not None:
        sc = sc.replace(stop_time=stop)
    spec = spec if isinstance(spec, Spec) else load_spec(spec)
    cases(spec, sc)  # every problem of the file is an error before the FMUs are built
    paths = ensure_fmus(FMU_DIR if fmu_dir is None else fmu_dir)
    files = {key: _file_entry(paths[key]) for key in FMU_NAMES}
    trajectory = sc.controller.get("trajectory.file")
    if trajectory and sc.controller["trajectory.kind"] == "csv":
        files["trajectory"] = _file_entry(trajectory)  # no shared disk: it travels with the FMUs
    all_cases = cases(spec, sc, [files[k][1] for k in FMU_NAMES])
    by_id = {c.case_id: c for c in all_cases}
    out = Path(out) if out is not None else Path("results") / f"sweep-{spec.name}"
    out.mkdir(parents=True, exist_ok=True)
    csv_path, names = out / "sweep.csv", columns(spec)
    done = _resume(csv_path, names, by_id, retry_errors)
    todo = [c for c in all_cases if c.case_id not in done]
    log.info("sweep %s on %s: %d cases, %d already in %s, %d to run", spec.name, sc.name, len(all_cases),
             len(done), csv_path, len(todo))
    new_rows, wall = [], 0.0
    if todo:
        with contextlib.ExitStack() as stack:
            if client is None:
                client = stack.enter_context(client_for(workers, scheduler))
            new_rows, wall = _execute(client, todo, spec, files, csv_path, names, len(all_cases), len(done), progress)
    rows = list(done.values()) + new_rows
    _write_rows(csv_path, names, sorted(rows, key=lambda r: int(r["index"])))
    counts = {s: sum(r["status"] == s for r in rows) for s in STATUSES}
    summary = {"sweep": spec.name, "scenario": sc.name, "cases": len(all_cases), "run_now": len(todo),
               "skipped": len(done), "counts": counts, "success_rate": counts["ok"] / len(all_cases),
               "wall_time_s": wall, "case_time_s": sum(r["wall_time_s"] for r in new_rows),
               "csv": str(csv_path)}
    (out / "sweep.json").write_text(json.dumps(summary, indent=2) + "\n")
    if report:
        from . import sweep_report
        summary["report"] = str(sweep_report.write(out, spec, sc.name))
    log.info("sweep %s: %d/%d ok (%s) in %.1f s; wrote %s", spec.name, counts["ok"], len(all_cases),
             ", ".join(f"{n} {s}" for s, n in counts.items() if n and s != "ok") or "no other", wall, out)
    return summary


def _execute(client, todo, spec, files, csv_path, names, total, skipped, progress):
    """Submit the cases, append each row to sweep.csv as it completes; returns the rows and the wall time."""
    from distributed import as_completed
    from tqdm import tqdm

    start = time.perf_counter()
    # one copy of the FMU bytes per worker, not one per task. A fresh key per sweep (hash=False):
    # with the default content key, a second sweep on the same cluster once hung with both
    # workers fetching that key from each other, likely because it re-scattered the key that the
    # first sweep was still releasing
    shared = client.scatter([files], broadcast=True, hash=False)[0]
    futures = {client.submit(run_case, _task(c, spec), shared, key=f"wmr-case-{c.index}-{c.case_id}"): c
               for c in todo}
    rows, failed = [], 0
    bar = tqdm(total=total, initial=skipped, unit="case", disable=None if progress else True, smoothing=0.1)
    try:
        with open(csv_path, "a", newline="") as f:
            writer = csv.writer(f)
            for future in as_completed(futures):
                case = futures.pop(future)
                try:
                    row = future.result()
                except Exception as error:  # the worker died or the task was lost, not the case
                    row = {"index": case.index, "case_id": case.case_id, **case.values, "status": "error",
                           "error": f"{type(error).__name__}: {error}", "wall_time_s": 0.0}
                writer.writerow([format_value(row.get(n)) for n in names])
                f.flush()  # a row on disk is a case that a rerun will skip
                rows.append(row)
                failed += row["status"] != "ok"
                if row["status"] in ("error", "diverged"):
                    log.debug("case %d %s: %s", case.index, row["status"], row["error"])
                bar.set_postfix_str(f"not ok {failed}", refresh=False)
                bar.update(1)
    finally:
        bar.close()
        for future in futures:
            future.cancel()
    return rows, time.perf_counter() - start
