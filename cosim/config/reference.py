"""A scenario's reference: built and bounded once, the gains it gets when it sets none, and the check
of (25) with remedies in the tool's words.

The trajectory and its bounds are cached by the parameters that define them (a CSV path by its file's
path, size and modification time too), so a CSV path is fitted once per process however many scenarios,
sweep cases and checks use it. :func:`chosen_gains` is the closed-form choice of controller/gains.py for
each kinematic law whose gains the scenario does not set; :func:`enforce` refuses a scenario with the
remedy that fits the cause, naming the user's own scenario (docs/derivation.md, "Refusals").
"""

import functools
import logging
import os
from pathlib import Path

from wmr_ismc.controller import check, gains, trajectories
from wmr_ismc.controller.parameters import DEFAULTS, KINEMATIC_LAWS, LAW_GAINS

log = logging.getLogger(__name__)


def _file_stamp(path):
    try:
        stat = os.stat(path)
    except OSError:
        return None
    return stat.st_size, stat.st_mtime_ns


def _key(controller):
    key = tuple(sorted((k, v) for k, v in controller.items() if k.startswith("trajectory.")))
    stamp = _file_stamp(controller["trajectory.file"]) if controller["trajectory.kind"] == "csv" else None
    return key, stamp


def reference(controller, stop_time):
    """(trajectory, bounds) of resolved controller parameters over [0, stop_time] (where it is defined).

    Raises ValueError (from the trajectory) where the reference cannot be built, e.g. a bad CSV file.
    """
    return _reference(*_key(controller), stop_time)


def trajectory_of(controller):
    """The trajectory of resolved controller parameters (ValueError where it cannot be built)."""
    return _trajectory(*_key(controller))


@functools.lru_cache(maxsize=16)
def _trajectory(key, stamp):
    return trajectories.from_parameters(dict(key))


@functools.lru_cache(maxsize=16)
def _reference(key, stamp, stop_time):
    trajectory = _trajectory(key, stamp)
    first, last = check.reference_span(trajectory, stop_time)
    return trajectory, check.trajectory_bounds(trajectory, max(0.0, first), min(stop_time, last))


def chosen_gains(controller, stop_time, given):
    """The closed-form gains of every kinematic law none of whose gains is in ``given`` (parameter names).

    Returns {name: value}; a law whose reference cannot be built, or does not fit the limits, keeps the
    table's gains (the check of (25) then says why).
    """
    laws = [law for law in KINEMATIC_LAWS if not set(LAW_GAINS[law]) & set(given)]
    if not laws:
        return {}
    try:
        _, bounds = reference(controller, stop_time)
    except ValueError:
        return {}
    chosen = {}
    for law in laws:
        chosen.update(gains.closed_form(law, bounds, controller) or {})
    return chosen


def words(sc, law_flag=""):
    """The remedies of controller/check.py in the tool's words, with the scenario ``sc`` filled in.

    ``law_flag`` is the ``--controller X`` of the command that ran a law other than the scenario's own.
    """
    src = sc.source
    file = sc.controller["trajectory.file"] if sc.controller["trajectory.kind"] == "csv" else ""
    law = sc.controller["law"]
    return {
        "tune": f"`wmr-cosim tune --scenario {src}{law_flag}` chooses gains of the {law} law that meet (25) for "
                f"this reference with a margin (or leave [controller.{law}] out of the scenario: the closed-form "
                "choice meets it)",
        "override": "`--override-constraints` runs anyway",
        "set": "set [controller.{table}] {key} = {value:.3g} in " + src,
        "stop": "`--stop {t:.6g}`, or stop_time = {t:.6g} in " + src,
        "path": f"the samples of {Path(file).name}" if file else "the reference",
    }


def enforce(sc, override=False, quiet=False, law_flag=""):
    """controller.check.enforce on scenario ``sc`` with its cached reference and the tool's remedies."""
    trajectory, bounds = reference(sc.controller, sc.stop_time)
    return check.enforce(sc.controller, sc.stop_time, override=override, bounds=bounds, trajectory=trajectory,
                         words=words(sc, law_flag), quiet=quiet)


def gains_note(sc):
    """Which gains a run of ``sc`` uses and where they come from, for the log."""
    law = sc.controller["law"]
    names = LAW_GAINS[law]
    values = ", ".join(f"{name} = {sc.controller[name]:.4g}" for name in names)
    if set(names) & sc.given:
        origin = f"set by {sc.source}"
    elif law in KINEMATIC_LAWS and any(sc.controller[name] != DEFAULTS[name] for name in names):
        origin = "the closed-form choice for this reference and these limits (controller/gains.py)"
    else:
        origin = "the parameter table's defaults"
    return f"the {law} law with {values} ({origin})"
