"""Parallel efficiency of sweeps: the same 40-case sweep on 1 and on 2 workers of an embedded LocalCluster.

Run: python benchmarks/bench_sweep.py [--stop S] [--spec NAME|FILE] [--fmu-dir DIR] [--runtime native|python]

The sweep is ``monte-carlo`` (40 seeded draws of model error, disturbance and initial pose) on
``paper-circle`` through the FMUs, each case ``--stop`` seconds of simulated time (default 20 s,
about 0.6 s of computing), long enough that Dask's per-task overhead (milliseconds) is small.
The timed interval is from the first submission to the last row written (sweep.json's
``wall_time_s``); starting the cluster is reported apart. Efficiency = T1 / (2 T2). The 1-minute
load average is printed before and after, because this 2-core machine is shared: anything else
running takes a core from the 2-worker run. To tell that apart from Dask's overhead, the
utilisation is printed too: the cases' own compute time over (workers x sweep time), i.e. the
fraction of the workers' time spent inside cases; contention slows the cases but does not lower
it. The two sweep.csv files must be identical.
Aim: efficiency >= 80 % on 2 cores.
"""

import argparse
import os
import tempfile
import time
from pathlib import Path

from wmr_ismc.cosim import sweep
from wmr_ismc.cosim.engine.runners import FMU_DIR, RUNTIMES, ensure_fmus, resolve_runtime


def timed_sweep(workers, out, args):
    start = time.perf_counter()
    summary = sweep.run("paper-circle", args.spec, out=out, workers=workers, stop=args.stop, fmu_dir=args.fmu_dir,
                        progress=False, report=False, runtime=args.runtime)
    total = time.perf_counter() - start
    return summary, total


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--stop", type=float, default=20.0, help="simulated time per case (s)")
    parser.add_argument("--spec", default="monte-carlo", help="sweep file (default monte-carlo, 40 cases)")
    parser.add_argument("--fmu-dir", default=str(FMU_DIR))
    parser.add_argument("--runtime", choices=RUNTIMES, default="native", help="the FMUs of the cases (default native)")
    args = parser.parse_args()
    args.runtime = resolve_runtime(args.runtime)
    ensure_fmus(args.fmu_dir, args.runtime)  # a build must not be timed
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="wmr-bench-sweep-") as tmp:
        runs = {n: timed_sweep(n, Path(tmp) / f"w{n}", args) for n in (1, 2)}
        same = (Path(tmp) / "w1" / "sweep.csv").read_bytes() == (Path(tmp) / "w2" / "sweep.csv").read_bytes()
    load_after = os.getloadavg()[0]
    cases = runs[1][0]["cases"]
    print(f"{args.spec} on paper-circle, {cases} cases of {args.stop:g} s simulated, {args.runtime} FMUs, "
          f"{os.cpu_count()} CPUs, "
          f"load average (1 min) {load_before:.2f} before, {load_after:.2f} after")
    print(f"{'workers':>7s} {'sweep (s)':>10s} {'with cluster start (s)':>23s} {'case compute (s)':>17s} "
          f"{'cases/s':>8s} {'utilisation':>12s}")
    for n, (summary, total) in runs.items():
        busy = summary["case_time_s"] / (n * summary["wall_time_s"])
        print(f"{n:7d} {summary['wall_time_s']:10.2f} {total:23.2f} {summary['case_time_s']:17.2f} "
              f"{cases / summary['wall_time_s']:8.2f} {100 * busy:11.1f}%")
    t1, t2 = runs[1][0]["wall_time_s"], runs[2][0]["wall_time_s"]
    print(f"speed-up {t1 / t2:.2f}, parallel efficiency {100 * t1 / (2 * t2):.1f} % (goal >= 80 %)")
    print(f"sweep.csv identical on 1 and 2 workers: {same}")


if __name__ == "__main__":
    main()
