"""The cases of a sweep: grid products and seeded draws, each a resolved scenario with a stable id."""

import hashlib
import itertools
import json
import logging
import zlib

import numpy as np

from ..config import scenario as scenarios
from .spec import RUN_SETTINGS, Case, SweepError

log = logging.getLogger(__name__)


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
    base : cosim.config.scenario.Scenario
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
