"""Wall times of the commands that co-simulate, with the master's Python loop and with its kernel, in one run.

Run: python benchmarks/bench_commands.py [--workers N] [--fmu-dir DIR] [--skip sweep,tune,analyze]

For each stepping loop (``$WMR_MASTER_LOOP`` = python, then kernel; the sweep's worker
processes inherit it): the 200-case ``start-poses`` sweep on an embedded LocalCluster of
``--workers`` processes with the native FMUs (sweep.json's wall time, from the first submission
to the last row), ``wmr-cosim tune`` on paper-circle (its ranking runs in process, its before/after
verification through the FMUs) and ``wmr-cosim analyze`` on paper-circle (the nonlinear checks
through the FMUs, with the signal injection). The two sweep.csv files must be identical.

Then where a sweep case's time goes, with the kernel: a few cases run here one after the other,
each split into loading the FMUs (extracting, instantiating, initialising: the master's call minus
its stepping loop), stepping (the loop's own wall time, the rows' handling included) and the rest
of the case (metrics, the case's checks); Dask's share is what the sweep's wall time on the workers
leaves over the cases' own time.
"""

import argparse
import contextlib
import logging
import os
import tempfile
import time
from pathlib import Path

from wmr_ismc.cosim import sweep
from wmr_ismc.cosim.config import scenario as scenarios
from wmr_ismc.cosim.engine import master
from wmr_ismc.cosim.engine.runners import FMU_DIR, ensure_fmus
from wmr_ismc.cosim.sweep.cases import cases as sweep_cases
from wmr_ismc.cosim.sweep.execute import file_entry
from wmr_ismc.cosim.sweep.spec import FMU_NAMES, load_spec
from wmr_ismc.cosim.sweep.worker import run_case, task_of
from wmr_ismc.cosim.tune import verify
from wmr_ismc.cosim.linear.report import analyze
from wmr_ismc.cosim.linear.summary import resolve_backend


def timed(function):
    start = time.perf_counter()
    result = function()
    return time.perf_counter() - start, result


def case_breakdown(fmu_dir, n_cases=5):
    """Seconds per case of loading, stepping and the rest, over start-poses cases 2 .. ``n_cases``, and
    the loading of the first case (a worker's first, which reads and checks the FMU files)."""
    paths = ensure_fmus(fmu_dir, "native")
    files = {key: file_entry(paths[key]) for key in FMU_NAMES}
    spec = load_spec("start-poses")
    sc = scenarios.load("paper-circle")
    todo = sweep_cases(spec, sc, [files[k][1] for k in FMU_NAMES])[:n_cases]
    stepping, calls = [], []
    original = master.run

    def measured(*args, **kwargs):
        call, wall = timed(lambda: original(*args, **kwargs))
        calls.append(call)
        stepping.append(wall)
        return wall

    totals = []
    master.run = measured
    try:
        for case in todo:
            totals.append(timed(lambda: run_case(task_of(case, spec, "native"), files))[0])
    finally:
        master.run = original
    loading = [call - wall for call, wall in zip(calls, stepping)]
    n = len(todo) - 1  # the first case reads and checks the FMU files; the others find them cached
    return {"case": sum(totals[1:]) / n, "stepping": sum(stepping[1:]) / n, "loading": sum(loading[1:]) / n,
            "first loading": loading[0], "rest": (sum(totals[1:]) - sum(calls[1:])) / n,
            "steps": round(todo[0].scenario.stop_time / todo[0].scenario.step)}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--fmu-dir", default=str(FMU_DIR))
    parser.add_argument("--skip", default="", help="comma-separated: sweep, tune, analyze")
    args = parser.parse_args()
    skip = set(filter(None, args.skip.split(",")))
    logging.basicConfig(level=logging.ERROR)
    ensure_fmus(args.fmu_dir, "native")  # a build must not be timed
    times, load = {}, {}
    with tempfile.TemporaryDirectory(prefix="wmr-bench-commands-") as tmp:
        for loop in ("python", "kernel"):
            os.environ[master.LOOP_VARIABLE] = loop
            load[loop] = os.getloadavg()[0]
            if "sweep" not in skip:
                summary = sweep.run("paper-circle", "start-poses", out=Path(tmp) / f"sweep-{loop}", workers=args.workers,
                                    fmu_dir=args.fmu_dir, progress=False, report=False, runtime="native")
                times[loop, "sweep"] = summary["wall_time_s"]
                times[loop, "sweep cases"] = summary["case_time_s"]
            if "tune" not in skip:
                with contextlib.redirect_stdout(None):
                    times[loop, "tune"] = timed(lambda: verify.tune_and_verify(
                        "paper-circle", out=Path(tmp) / f"tune-{loop}.toml", fmu_dir=args.fmu_dir))[0]
            if "analyze" not in skip:
                backend = resolve_backend("fmu", fmu_dir=args.fmu_dir, runtime="native")
                times[loop, "analyze"] = timed(lambda: analyze("paper-circle", out=Path(tmp) / f"analysis-{loop}",
                                                               backend=backend))[0]
        same = None
        if "sweep" not in skip:
            same = all((Path(tmp) / f"sweep-{loop}" / "sweep.csv").read_bytes()
                       == (Path(tmp) / "sweep-python" / "sweep.csv").read_bytes() for loop in ("kernel",))
        parts = case_breakdown(args.fmu_dir)
        del os.environ[master.LOOP_VARIABLE]
    print(f"native FMUs, {args.workers} sweep workers, {os.cpu_count()} CPUs; load average (1 min) at the start of "
          f"the Python-loop runs {load['python']:.2f}, of the kernel runs {load['kernel']:.2f}, now "
          f"{os.getloadavg()[0]:.2f}")
    print(f"{'command':44s} {'Python loop (s)':>16s} {'kernel (s)':>11s} {'ratio':>6s}")
    for label, key in (("sweep --spec start-poses (200 cases)", "sweep"),
                       ("  of it the cases' own time (summed)", "sweep cases"),
                       ("tune --scenario paper-circle", "tune"), ("analyze --scenario paper-circle", "analyze")):
        if ("python", key) in times:
            before, after = times["python", key], times["kernel", key]
            print(f"{label:44s} {before:16.2f} {after:11.2f} {before / after:6.2f}")
    if same is not None:
        print(f"sweep.csv identical with both loops: {same}")
    if ("kernel", "sweep") in times:
        dask = times["kernel", "sweep"] * args.workers - times["kernel", "sweep cases"]
        print(f"the kernel's sweep: of {args.workers} x {times['kernel', 'sweep']:.1f} s of worker time, the cases "
              f"take {times['kernel', 'sweep cases']:.1f} s and Dask (scheduling, transfers, idle workers) "
              f"{dask:.1f} s")
    print(f"a start-poses case here, kernel ({parts['steps']} steps): {parts['case'] * 1e3:.0f} ms = loading the "
          f"FMUs {parts['loading'] * 1e3:.0f} ms + stepping (rows included) {parts['stepping'] * 1e3:.0f} ms "
          f"+ the rest (the case's checks and metrics) {parts['rest'] * 1e3:.0f} ms; loading in a worker's first "
          f"case, which reads and checks the FMU files: {parts['first loading'] * 1e3:.0f} ms")


if __name__ == "__main__":
    main()
