"""Wall time of ``wmr-cosim analyze --scenario paper-circle`` (full and --quick): this tree against another, in one run.

Run: python benchmarks/bench_analyze.py --before DIR [--scenario NAME] [--fmu-dir DIR] [--repeat N]

``DIR`` is a source tree of the version to compare with (the repository's top-level folders
controller/, plant/, cosim/, fmu_src/), e.g. ``git archive <commit> | tar -x -C DIR``. Each run is
a fresh process (``python -m wmr_ismc.cosim.cli analyze``, the native FMUs, built before timing);
the other tree is put first on the import path under the name wmr_ismc
(:func:`other_version.importable`). The variants alternate (before, after, before, after, ...) so that both see the
same load; the load average is printed at each run.
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from other_version import importable

from wmr_ismc.cosim.engine.runners import FMU_DIR, ensure_fmus


def run(path, scenario, quick, fmu_dir, out):
    env = dict(os.environ)
    if path:
        env["PYTHONPATH"] = path + os.pathsep + env.get("PYTHONPATH", "")
    command = [sys.executable, "-m", "wmr_ismc.cosim.cli", "analyze", "--scenario", scenario, "--out", str(out),
               "--fmu-dir", fmu_dir, "--runtime", "native"] + (["--quick"] if quick else [])
    load = os.getloadavg()[0]
    start = time.perf_counter()
    subprocess.run(command, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start, load


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--before", required=True, help="source tree of the version to compare with")
    parser.add_argument("--scenario", default="paper-circle")
    parser.add_argument("--fmu-dir", default=str(FMU_DIR))
    parser.add_argument("--repeat", type=int, default=1)
    args = parser.parse_args()
    ensure_fmus(args.fmu_dir, "native")  # a build must not be timed
    times = {}
    with tempfile.TemporaryDirectory(prefix="wmr-bench-analyze-") as tmp:
        before = importable(args.before, Path(tmp) / "before")
        for mode, quick in (("full", False), ("--quick", True)):
            for k in range(args.repeat):
                for variant, path in (("before", before), ("after", None)):
                    wall, load = run(path, args.scenario, quick, args.fmu_dir, Path(tmp) / f"{variant}-{mode}-{k}")
                    times.setdefault((variant, mode), []).append(wall)
                    print(f"{variant:6s} analyze {mode:7s} {wall:8.1f} s  (load average at the start {load:.2f})",
                          flush=True)
    print(f"{os.cpu_count()} CPUs, load average now {os.getloadavg()[0]:.2f}; best of {args.repeat}")
    print(f"{'analyze --scenario ' + args.scenario:40s} {'before (s)':>11s} {'after (s)':>10s} {'ratio':>6s}")
    for mode in ("full", "--quick"):
        b, a = min(times["before", mode]), min(times["after", mode])
        print(f"{'  ' + mode:40s} {b:11.1f} {a:10.1f} {b / a:6.1f}")


if __name__ == "__main__":
    main()
