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

    [parameters."controller.paper.k1"]
    values = [0.9, 2.0, 4.0]         # a list; `"controller.paper.k1" = [0.9, 2.0]` is the same

    [parameters.x0]
    targets = ["plant.initial.x"]
    distribution = "normal"          # normal: mean, std, optional low/high (a truncated normal)
    mean = 1.5                       # uniform: low, high
    std = 0.2
    low = 1.0
    high = 2.0

    [divergence]
    pos_err_m = 5.0     # a case whose position error grows this much (m) above its initial error is stopped

    [success]
    pos_err_late_max_m = 0.1   # a finished case is 'ok' when every listed metric is <= its bound

    [report]
    metric = "pos_err_late_max_m"            # ranks the worst cases, colours the heat map
    heatmap = ["mass_scale", "inertia_scale"]  # two grid labels
    worst = 10

Targets are ``controller.<name>`` (:data:`controller.parameters.BY_NAME`), ``plant.<name>``
(:data:`plant.parameters.DEFAULTS`: the real robot's effects too, ``plant.noise.seed`` for noise draws
that differ per case), ``step`` or ``stop_time``. A whole-number parameter (``plant.sensor.counts_per_rev``,
``plant.delay.steps``, ``plant.noise.seed``) takes whole-number values, neither a scale nor a distribution. Every name, range, count and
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
early: position error more than ``[divergence] pos_err_m`` above its initial error, or a non-finite
recorded value),
``rejected`` (the gains violate condition (25); not run), ``error`` (the case raised, e.g. an
FMU call failed, or the worker was lost). Metrics are written for ``ok`` and ``failed`` cases.

sweep.csv is appended to as cases complete (so an interrupted sweep keeps its rows) and
rewritten in case order at the end. A case is identified by a hash of everything that decides
its row (resolved parameters, run settings, divergence and success bounds, the FMUs' bytes), so
a rerun into the same folder skips the cases it finds there. sweep.csv holds no timings, so the
same spec, seed, scenario and FMUs give the same file on any number of workers; timings go to
sweep.json.
"""


import logging
import math
from collections import namedtuple

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

import numpy as np

import wmr_ismc.controller.parameters as controller_parameters
import wmr_ismc.plant.parameters as plant_parameters

from ..config import packaged
from ..engine import inprocess
from ..records import metrics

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
    """Names of the fields of :func:`cosim.records.metrics.summarize`, in its order."""
    # summarize is the one definition of the metrics; ask it rather than repeat the list
    probe = np.zeros(2, dtype=[(n, float) for n in ("time",) + inprocess.RECORDED])
    probe["time"] = (0.0, 1.0)
    return tuple(metrics.summarize(probe, 1.0))


def builtin_names():
    """Names of the sweep files shipped with the package."""
    return packaged.builtin_names("wmr_ismc.cosim.sweeps")


def load_spec(name_or_path):
    """Load a built-in sweep file by name, or a sweep file by path, and check it."""
    text, name, _ = packaged.read_toml_text(name_or_path, "wmr_ismc.cosim.sweeps", "sweep", SweepError)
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
        if not is_int(samples) or samples < 1:
            raise SweepError(f"{name}: samples must be a positive whole number, got {samples!r}")
        if not is_int(seed) or seed < 0:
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
    if not is_int(report["worst"]) or report["worst"] < 1:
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
        raise SweepError(f"{where}: scale and distributions need real-valued targets; "
                         f"{', '.join(t for t, k in zip(targets, kinds) if k is not float)} is not "
                         "(give whole numbers, text or switches as values)")
    if not numeric and any(k in (float, int) for k in kinds):
        raise SweepError(f"{where}: values for numeric parameters must be numbers, got {values!r}")
    if int in kinds and not all(float(v).is_integer() for v in values):
        raise SweepError(f"{where}: {', '.join(t for t, k in zip(targets, kinds) if k is int)} takes whole "
                         f"numbers, got {values!r}")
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
    return bool if isinstance(default, bool) else str if isinstance(default, str) else int if isinstance(default, int) \
        else float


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
        if not is_int(num) or num < 1:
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


def is_int(value):
    return isinstance(value, int) and not isinstance(value, bool)
