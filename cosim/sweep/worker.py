"""One case on a worker: the FMUs from the shared bytes, one co-simulation, its metrics and status.

Cases run in batches, one Dask task each (:func:`run_batch`). A case announces its start on the Dask
event topic :data:`CASE_STARTED` (its key :func:`case_key`, its batch's task key, this process's id
and the worker's address), so that the client can time it and replace the worker of a case that runs
past its time-out. Everything a case writes to disk (the FMU copies and
their extraction) lives in the sweep's own folder, :func:`sweep_dir`, which
:func:`remove_sweep_files` deletes when the sweep ends, also after a worker was killed.
"""

import contextlib
import functools
import logging
import math
import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from ..config import scenario as scenarios
from ..engine import inprocess
from ..records import metrics
from .spec import FMU_NAMES, Diverged

log = logging.getLogger(__name__)

CASE_STARTED = "wmr-sweep-case-started"  # Dask event topic: {"key", "pid", "worker"} of a starting case


def sweep_dir(token):
    """This machine's folder of the sweep ``token``: its FMU copies and the cases' extracted FMUs."""
    return Path(tempfile.gettempdir()) / f"wmr-sweep-{token}"


def remove_sweep_files(token):
    """Delete this machine's folder of the sweep ``token`` (run on every worker when the sweep ends)."""
    shutil.rmtree(sweep_dir(token), ignore_errors=True)


def _worker():
    try:
        from distributed import get_worker
        return get_worker()
    except (ImportError, ValueError):  # ValueError: not running on a worker
        return None


def case_key(task):
    """The name of a case in the start events: ``wmr-case-<index>-<case id>``."""
    return f"wmr-case-{task['index']}-{task['case_id']}"


def _announce_start(worker, task):
    if worker is not None:
        worker.log_event(CASE_STARTED, {"key": case_key(task), "batch": worker.get_current_task(), "pid": os.getpid(),
                                        "worker": worker.address})


@contextlib.contextmanager
def _temp_files_in(folder, worker):
    """Temporary files of this case (the master's extracted FMUs) in ``folder``, if this process
    runs one case at a time: tempfile's folder is per process, and a killed worker cannot clean up."""
    if worker is None or worker.state.nthreads != 1:
        yield
        return
    folder.mkdir(parents=True, exist_ok=True)
    saved, tempfile.tempdir = tempfile.tempdir, str(folder)
    try:
        yield
    finally:
        tempfile.tempdir = saved


def _local_file(folder, name, digest, data):
    """``data`` as a file in ``folder``, written once per content hash."""
    path = folder / digest / name
    if not path.is_file():
        path.parent.mkdir(parents=True, exist_ok=True)
        # worker processes of one machine share the temp dir: write aside, then rename atomically
        partial = path.with_name(f".{name}.{os.getpid()}")
        partial.write_bytes(data)
        os.replace(partial, path)
    return path


def diverged(error, initial_error, growth_m):
    """Whether a position error has grown by more than ``growth_m`` above the case's initial error.

    Relative to the start, so a case that starts far from the reference is not diverged before it moves.
    """
    return error > initial_error + growth_m


def run_case(task, files):
    """Co-simulate one case through the FMUs; runs on a worker and never raises.

    Parameters
    ----------
    task : dict
        ``index``, ``case_id``, ``runtime`` (of the FMUs), ``values`` (by label), ``name``, ``stop_time``, ``step``,
        ``record_interval``, ``controller``, ``plant``, ``divergence_m``, ``success``,
        ``override_constraints``.
    files : dict
        ``controller``, ``plant`` and, for a CSV trajectory, ``trajectory``: (file name, sha256,
        bytes); ``sweep``: the sweep's token, naming its folder (default: one folder for all).

    Returns
    -------
    dict
        The case's row (index, case_id, values, status, error and the metrics of a finished
        run), plus ``wall_time_s`` of the case.
    """
    from wmr_ismc.controller import check

    from ..engine import master

    start = time.perf_counter()
    worker = _worker()
    _announce_start(worker, task)
    folder = sweep_dir(files.get("sweep", "shared"))
    row = {"index": task["index"], "case_id": task["case_id"], "runtime": task["runtime"], **task["values"],
           "status": "ok", "error": ""}
    try:
        paths = {key: _local_file(folder, *files[key]) for key in FMU_NAMES}
        controller = dict(task["controller"])
        if "trajectory" in files:
            controller["trajectory.file"] = str(_local_file(folder, *files["trajectory"]))
        sc = scenarios.make(task["name"], "", task["stop_time"], task["step"], task["record_interval"],
                            controller, task["plant"])
        if not task["override_constraints"]:
            _enforce(sc.controller, sc.stop_time)  # quiet: the client said it once, before starting
        blocks = []
        distance = metrics.reference_distance(("time",) + inprocess.RECORDED)  # the robot's, from its true pose
        growth = task["divergence_m"]
        initial = []  # the first recorded position error

        def keep(block):
            # the rows of a chunk of the run at once (time first): checked with numpy, not one by one
            finite = np.isfinite(block).all(axis=1)
            if not finite.all():
                raise Diverged(f"non-finite value at t = {block[np.argmin(finite), 0]:.6g} s")
            error = distance(block)
            if not initial:
                initial.append(float(error[0]))
            grown = diverged(error, initial[0], growth)
            if grown.any():
                i = int(np.argmax(grown))
                raise Diverged(f"position error {error[i]:.4g} m, more than {growth:g} m above its initial "
                               f"{initial[0]:.4g} m, at t = {block[i, 0]:.6g} s")
            blocks.append(block.copy())  # the kernel reuses its buffer

        with _temp_files_in(folder / "cases", worker):
            master.run(sc, fmus=paths, on_rows=keep)
        data = np.rec.fromarrays(np.concatenate(blocks).T, names=("time",) + inprocess.RECORDED)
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


def run_batch(tasks, files):
    """:func:`run_case` of each task, one after the other; their rows in order.

    The cases of a batch reuse one pair of FMU instances (reset between cases, :mod:`cosim.engine.instances`),
    which are freed, and their extracted files removed, when the batch ends: a batch is one Dask task, so
    the scheduling, the transfer of the rows and the FMUs' loading are paid once per batch, not per case.
    """
    try:
        return [run_case(task, files) for task in tasks]
    finally:
        from ..engine import instances

        instances.release()


def _enforce(controller, stop_time):
    """check.enforce for a case, once per worker process for the same controller (most sweeps vary
    the plant only: the check samples the whole reference, a third of a case's time with the kernel)."""
    from wmr_ismc.controller import check

    try:
        key = tuple(sorted(controller.items()))
        hash(key)
    except TypeError:
        return check.enforce(controller, stop_time, quiet=True)
    return _enforce_once(key, stop_time)


@functools.lru_cache(maxsize=16)
def _enforce_once(controller_items, stop_time):
    from wmr_ismc.controller import check

    return check.enforce(dict(controller_items), stop_time, quiet=True)


def task_of(case, spec, runtime):
    sc = case.scenario
    return {"index": case.index, "case_id": case.case_id, "runtime": runtime, "values": case.values, "name": sc.name,
            "stop_time": sc.stop_time, "step": sc.step, "record_interval": sc.record_interval,
            "controller": sc.controller, "plant": sc.plant, "divergence_m": spec.divergence_m,
            "success": spec.success, "override_constraints": spec.override_constraints}
