"""Running a sweep on Dask: the cluster, the cases not yet done, sweep.csv as they finish, the report.

The cases go to the workers in batches (:func:`batches`, about :data:`BATCHES_PER_WORKER` a worker),
one Dask task each, whose cases run one after the other with one pair of FMU instances
(:func:`worker.run_batch`): the scheduling, the transfers and the FMUs' loading are paid per batch, small
beside the cases' own time (docs/sweeps.md, "Speed").

A sweep cannot hang on one case: :class:`_Watchdog` times every running case from its start
event (:data:`worker.CASE_STARTED`); a case still running after ``case_timeout`` seconds is
recorded as ``error`` with the reason, its batch is cancelled and its worker process restarted
(Dask's nanny starts a fresh one), the batch's other cases are submitted again, and the sweep goes
on. A worker process that dies in the middle of a batch (killed, out of memory) costs that batch a
rerun on another worker: Dask reschedules it, up to its ``distributed.scheduler.allowed-failures``
(3 by default, then its cases are ``error``). The FMUs reach the workers as the result of a task, not
as scattered data, so a lost copy is recomputed instead of failing every case that needs it. The workers' FMU copies
are removed when the sweep ends.
"""

import contextlib
import csv
import hashlib
import json
import logging
import math
import multiprocessing
import os
import threading
import time
import uuid
from pathlib import Path

from wmr_ismc.controller import check

from ..config import reference
from ..config import scenario as scenarios
from ..records import painter
from .cases import cases
from .spec import FMU_NAMES, STATUSES, Spec, is_int, load_spec
from .table import columns, format_value, resume_rows, write_rows
from .worker import CASE_STARTED, case_key, remove_sweep_files, run_batch, task_of

log = logging.getLogger(__name__)

CASE_TIMEOUT_S = 600.0  # default time-out of one case; the built-in scenarios take seconds
BATCHES_PER_WORKER = 8  # cases are sent to the workers in about this many batches each (see batches)
REPORT_FIGURES = f"{__package__}.figures"


@contextlib.contextmanager
def client_for(workers=None, scheduler=None):
    """A dask.distributed Client: on the cluster at ``scheduler``, or on an embedded LocalCluster.

    The embedded cluster has ``workers`` processes (default: the CPU count) of one thread each:
    a case is CPU-bound Python, so threads would only share one GIL.
    """
    try:
        import dask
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
    if not is_int(n) or n < 1:
        raise ValueError(f"workers must be a positive whole number, got {workers!r}")
    # the workers forked from a server that imported dask.distributed once, where the platform has one (spawn
    # imports it in each: a second of the sweep's start); the scheduler's HTTP server on a free port (None
    # would still take 8787 and warn beside another cluster)
    method = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
    with dask.config.set({"distributed.worker.multiprocessing-method": method}), \
            LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                         silence_logs=logging.WARNING) as cluster, \
            Client(cluster) as client:
        yield client


def file_entry(path):
    data = Path(path).read_bytes()
    return (Path(path).name, hashlib.sha256(data).hexdigest()[:16], data)


def plan(scenario="paper-circle", spec="robustness", stop=None):
    """The scenario, the sweep file and the cases that :func:`run` would run, without running anything.

    Returns
    -------
    (Scenario, Spec, list of Case)
    """
    sc = scenario if isinstance(scenario, scenarios.Scenario) else scenarios.load(scenario)
    if stop is not None:
        sc = sc.replace(stop_time=stop)
    spec = spec if isinstance(spec, Spec) else load_spec(spec)
    return sc, spec, cases(spec, sc)


def run(scenario="paper-circle", spec="robustness", out=None, workers=None, scheduler=None, stop=None,
        fmu_dir=None, retry_errors=False, progress=True, report=True, client=None, case_timeout=CASE_TIMEOUT_S,
        runtime="native", fmi=2):
    """Run a sweep: every case of ``spec`` on ``scenario``, through the FMUs, on Dask.

    Parameters
    ----------
    scenario : str or cosim.config.scenario.Scenario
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
    case_timeout : float
        Seconds a case may run (from its start on a worker); a case past it is an ``error``
        and its worker process is replaced. None: no time-out.
    runtime : {'native', 'python'}
        The FMUs: C (default; 'python' where no C compiler is found) or pythonfmu. sweep.csv
        and sweep.json record which ran.
    fmi : {2, 3}
        FMI version of the FMUs (3: native only); sweep.json records it.

    Returns
    -------
    dict
        What sweep.json holds: counts per status, success rate, wall time, paths.
    """
    from ..engine.runners import FMU_DIR, ensure_fmus, resolve_runtime

    if case_timeout is not None and not case_timeout > 0:
        raise ValueError(f"case_timeout must be a positive number of seconds, got {case_timeout!r}")
    sc, spec, _ = plan(scenario, spec, stop)  # every problem of the file is an error before the FMUs are built
    runtime = resolve_runtime(runtime, fmi)
    paths = ensure_fmus(FMU_DIR if fmu_dir is None else fmu_dir, runtime, fmi)
    files = {key: file_entry(paths[key]) for key in FMU_NAMES}
    trajectory = sc.controller.get("trajectory.file")
    if trajectory and sc.controller["trajectory.kind"] == "csv":
        files["trajectory"] = file_entry(trajectory)  # no shared disk: it travels with the FMUs
    all_cases = cases(spec, sc, [files[k][1] for k in FMU_NAMES])
    by_id = {c.case_id: c for c in all_cases}
    out = Path(out) if out is not None else Path("results") / f"sweep-{spec.name}"
    out.mkdir(parents=True, exist_ok=True)
    csv_path, names = out / "sweep.csv", columns(spec)
    done = resume_rows(csv_path, names, by_id, retry_errors)
    todo = [c for c in all_cases if c.case_id not in done]
    log.info("sweep %s on %s: %d cases, %d already in %s, %d to run", spec.name, sc.name, len(all_cases),
             len(done), csv_path, len(todo))
    if not spec.override_constraints:
        _say_rejections(todo)
    new_rows, wall = [], 0.0
    # the report's painter starts before the cluster (its first process forked from this one while it has no
    # threads) and has imported matplotlib when the cases are done
    figures = painter.Painter(preload=(REPORT_FIGURES,)) if report else None
    if todo:
        with contextlib.ExitStack() as stack:
            if client is None:
                client = stack.enter_context(client_for(workers, scheduler))
            files["sweep"] = uuid.uuid4().hex[:12]  # names the workers' folder of this sweep
            try:
                new_rows, wall = _execute(client, todo, spec, files, csv_path, names, len(all_cases), len(done),
                                          progress, case_timeout, runtime)
            finally:
                _remove_worker_files(client, files["sweep"])
    rows = list(done.values()) + new_rows
    write_rows(csv_path, names, sorted(rows, key=lambda r: int(r["index"])))
    counts = {s: sum(r["status"] == s for r in rows) for s in STATUSES}
    summary = {"sweep": spec.name, "scenario": sc.name, "runtime": runtime, "fmi": fmi, "cases": len(all_cases),
               "run_now": len(todo),
               "skipped": len(done), "counts": counts, "success_rate": counts["ok"] / len(all_cases),
               "wall_time_s": wall, "case_time_s": sum(r["wall_time_s"] for r in new_rows),
               "csv": str(csv_path)}
    (out / "sweep.json").write_text(json.dumps(summary, indent=2) + "\n")
    if figures is not None:
        from .report import reference_path, write as write_sweep_md
        with figures:
            summary["report"] = str(write_sweep_md(out, spec, sc.name, reference=reference_path(all_cases),
                                                   painter=figures))
    log.info("sweep %s: %d/%d ok (%s) in %.1f s; wrote %s", spec.name, counts["ok"], len(all_cases),
             ", ".join(f"{n} {s}" for s, n in counts.items() if n and s != "ok") or "no other", wall, out)
    return summary


def _say_rejections(todo):
    """Check (25) for every case before starting and say once how many will be rejected, and why the first is."""
    rejected = []
    for case in todo:
        try:
            reference.enforce(case.scenario, quiet=True)
        except (check.ConstraintError, ValueError) as error:  # ValueError: a reference that cannot be built
            rejected.append((case, error))
    if rejected:
        case, error = rejected[0]
        log.warning("%d of %d cases will be recorded as rejected, not run (spec override_constraints = true runs "
                    "them); the first, %s: %s", len(rejected), len(todo), case.case_id, error)


def _hold(files):
    return files


def _remove_worker_files(client, token):
    remove_sweep_files(token)  # the client's machine, when it runs workers too
    try:
        client.run(remove_sweep_files, token)
    except Exception as error:  # a worker that is gone has nothing to remove, or is on a lost machine
        log.warning("could not remove the sweep's files on every worker: %s", error)


class _Watchdog:
    """Times the running cases; past ``timeout``, cancels the batch of the case and restarts its worker.

    The start of a case is taken when its start event reaches the client (events arrive within
    milliseconds), so the worker's clock does not matter. A batch runs its cases one after the other, so
    each batch has at most one running case, the one whose start came last. A rerun after a lost worker
    starts its clock again.
    """

    def __init__(self, client, timeout, poll=0.2):
        self.client, self.timeout, self.poll = client, timeout, poll
        self.by_key = {}  # batch key -> future
        self.running = {}  # batch key -> (case key, start on the client's clock, worker address, pid)
        self.timed_out = {}  # batch key -> (case key, reason)
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="wmr-sweep-watchdog", daemon=True)

    def __enter__(self):
        self.client.subscribe_topic(CASE_STARTED, self._started)
        if self.timeout is not None:
            self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()
        with contextlib.suppress(Exception):  # a closed client has no subscription left
            self.client.unsubscribe_topic(CASE_STARTED)

    def add(self, future):
        with self._lock:
            self.by_key[future.key] = future

    def finished(self, future):
        """Forget a batch that has its rows: holding its future would keep its result on the workers,
        and a worker restarted later would then compute it again."""
        with self._lock:
            self.by_key.pop(future.key, None)
            self.running.pop(future.key, None)

    def _started(self, event):
        _, message = event
        if message.get("batch") in self.by_key:
            with self._lock:
                self.running[message["batch"]] = (message["key"], time.monotonic(), message["worker"], message["pid"])

    def _loop(self):
        while not self._stop.wait(self.poll):
            now = time.monotonic()
            with self._lock:
                late = [(batch, case, worker, pid, self.by_key[batch])
                        for batch, (case, start, worker, pid) in self.running.items()
                        if now - start > self.timeout and not self.by_key[batch].done()]
                for batch, *_ in late:
                    del self.running[batch]
            for batch, case, worker, pid, future in late:
                reason = (f"time-out: still running after {self.timeout:g} s on worker {worker} (pid {pid}), which "
                          "was restarted")
                self.timed_out[batch] = (case, reason)
                log.warning("case %s: %s", case, reason)
                self.client.cancel([future])
                try:
                    self.client.restart_workers([worker], raise_for_error=False)
                except Exception as error:  # e.g. a worker without a nanny: it stays blocked
                    log.warning("could not restart worker %s: %s", worker, error)


def batches(todo, workers, per_worker=BATCHES_PER_WORKER):
    """The cases in batches of consecutive cases, about ``per_worker`` per worker: few enough that scheduling,
    transfers and the FMUs' loading are paid rarely, enough that the workers finish about together."""
    size = max(1, math.ceil(len(todo) / (workers * per_worker)))
    return [todo[i:i + size] for i in range(0, len(todo), size)]


def _execute(client, todo, spec, files, csv_path, names, total, skipped, progress, case_timeout, runtime):
    """Submit the cases in batches, append each row to sweep.csv as its batch completes; returns the rows and the
    wall time."""
    from distributed import as_completed
    from tqdm import tqdm

    start = time.perf_counter()
    # one copy of the FMU bytes per worker, not one per task; as a task's result with a fresh key
    # per sweep, not scattered: a worker restarted after a time-out or killed loses its copy, and
    # the scheduler then recomputes it where scattered data would be gone. (With the default
    # content key of scatter, a second sweep on the same cluster once hung with both workers
    # fetching that key from each other.)
    shared = client.submit(_hold, files, key=f"wmr-files-{files['sweep']}", pure=False)
    cases_of = {}
    rows, failed = [], 0
    bar = tqdm(total=total, initial=skipped, unit="case", disable=None if progress else True, smoothing=0.1)
    try:
        with open(csv_path, "a", newline="") as f, _Watchdog(client, case_timeout) as watchdog:

            def submit(batch):
                future = client.submit(run_batch, [task_of(c, spec, runtime) for c in batch], shared,
                                       key=f"wmr-batch-{batch[0].index}-{uuid.uuid4().hex[:8]}")
                cases_of[future] = batch
                watchdog.add(future)
                return future

            writer = csv.writer(f)
            done = as_completed([submit(batch) for batch in batches(todo, sum(client.nthreads().values()) or 1)])
            for future in done:
                batch = cases_of.pop(future)
                try:
                    finished = future.result()
                except Exception as error:  # timed out, or the worker was lost too often: not the cases' result
                    finished = []
                    late = watchdog.timed_out.get(future.key)
                    for case in batch:
                        if late is None or case_key(task_of(case, spec, runtime)) == late[0]:
                            finished.append({"index": case.index, "case_id": case.case_id, **case.values,
                                             "status": "error", "wall_time_s": 0.0,
                                             "error": late[1] if late else f"{type(error).__name__}: {error}"})
                    rest = [c for c in batch if late is not None and case_key(task_of(c, spec, runtime)) != late[0]]
                    if rest:  # the other cases of a batch that timed out: their rows were lost with it
                        done.add(submit(rest))
                watchdog.finished(future)
                future.release()
                for row in finished:
                    writer.writerow([format_value(row.get(n)) for n in names])
                    rows.append(row)
                    failed += row["status"] != "ok"
                    if row["status"] in ("error", "diverged"):
                        log.debug("case %d %s: %s", row["index"], row["status"], row["error"])
                f.flush()  # a row on disk is a case that a rerun will skip
                bar.set_postfix_str(f"not ok {failed}", refresh=False)
                bar.update(len(finished))
    finally:
        bar.close()
        for future in cases_of:
            future.cancel()
        shared.release()
    return rows, time.perf_counter() - start
