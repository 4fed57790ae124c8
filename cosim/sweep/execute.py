"""Running a sweep on Dask: the cluster, the cases not yet done, sweep.csv as they finish, the report."""

import contextlib
import csv
import hashlib
import json
import logging
import os
import time
from pathlib import Path

from ..config import scenario as scenarios
from .cases import cases
from .spec import FMU_NAMES, STATUSES, Spec, is_int, load_spec
from .table import columns, format_value, resume_rows, write_rows
from .worker import run_case, task_of

log = logging.getLogger(__name__)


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
    if not is_int(n) or n < 1:
        raise ValueError(f"workers must be a positive whole number, got {workers!r}")
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=logging.WARNING) as cluster, \
            Client(cluster) as client:
        yield client


def file_entry(path):
    data = Path(path).read_bytes()
    return (Path(path).name, hashlib.sha256(data).hexdigest()[:16], data)


def run(scenario="paper-circle", spec="robustness", out=None, workers=None, scheduler=None, stop=None,
        fmu_dir=None, retry_errors=False, progress=True, report=True, client=None):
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

    Returns
    -------
    dict
        What sweep.json holds: counts per status, success rate, wall time, paths.
    """
    from ..engine.runners import FMU_DIR, ensure_fmus

    sc = scenario if isinstance(scenario, scenarios.Scenario) else scenarios.load(scenario)
    if stop is not None:
        sc = sc.replace(stop_time=stop)
    spec = spec if isinstance(spec, Spec) else load_spec(spec)
    cases(spec, sc)  # every problem of the file is an error before the FMUs are built
    paths = ensure_fmus(FMU_DIR if fmu_dir is None else fmu_dir)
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
    new_rows, wall = [], 0.0
    if todo:
        with contextlib.ExitStack() as stack:
            if client is None:
                client = stack.enter_context(client_for(workers, scheduler))
            new_rows, wall = _execute(client, todo, spec, files, csv_path, names, len(all_cases), len(done), progress)
    rows = list(done.values()) + new_rows
    write_rows(csv_path, names, sorted(rows, key=lambda r: int(r["index"])))
    counts = {s: sum(r["status"] == s for r in rows) for s in STATUSES}
    summary = {"sweep": spec.name, "scenario": sc.name, "cases": len(all_cases), "run_now": len(todo),
               "skipped": len(done), "counts": counts, "success_rate": counts["ok"] / len(all_cases),
               "wall_time_s": wall, "case_time_s": sum(r["wall_time_s"] for r in new_rows),
               "csv": str(csv_path)}
    (out / "sweep.json").write_text(json.dumps(summary, indent=2) + "\n")
    if report:
        from .report import write as write_sweep_md
        summary["report"] = str(write_sweep_md(out, spec, sc.name))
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
    futures = {client.submit(run_case, task_of(c, spec), shared, key=f"wmr-case-{c.index}-{c.case_id}"): c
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
