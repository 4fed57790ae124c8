"""Reliability at scale: 10,000 fuzzed call sequences per FMU, 1,000 instantiate/free cycles, a 1 h run.

Run: python benchmarks/bench_reliability.py [--examples N] [--cycles N] [--hours H] [--fmu-dir DIR]
     [--parts fuzz cycles long] [--runtime native|python] [--sanitize]

1. tests/helpers/fuzz_driver.py with ``--keep-going`` on each FMU, in its own process: prints the number
   of failing sequences (must be 0), the successful doSteps per sequence (at least half of the
   sequences must reach 100), the restores and resets after >= 100 steps, and the statuses seen.
2. In one fresh process per FMU: instantiate, initialise, take 10 steps and free, ``--cycles``
   times; prints the resident-memory growth after a warm-up of 50 cycles (must be < 20 MB).
3. paper-circle for ``--hours`` of simulated time at 1 ms through both FMUs with the fmpy master,
   recording every 100 ms: prints the bounds of errors, states and torques, and compares the
   first and the last 10 minutes (observer error, sliding variables, auxiliary states) to show
   whether anything drifts. The tests do not run this: at about 40 us per step even 10
   simulated minutes would take longer than the whole reliability test file's budget.
With ``--sanitize`` (native runtime) step 1 fuzzes AddressSanitizer + UndefinedBehaviorSanitizer
builds of the native FMUs and counts every sanitizer report in the host's stderr (must be 0).
Exit code 1 if a limit is broken.
"""

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from wmr_ismc.cosim.engine import inprocess
from wmr_ismc.cosim.engine import master
from wmr_ismc.cosim.config import scenario
from wmr_ismc.cosim.engine.runners import FMU_DIR, RUNTIMES, ensure_fmus, resolve_runtime
from wmr_ismc.fmu_src import native_build

ROOT = Path(__file__).resolve().parent.parent
RSS_LIMIT_MB = 20.0

CYCLES = r'''
import ctypes, json, sys, tempfile
import psutil
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
path, cycles = sys.argv[1], int(sys.argv[2])
md = read_model_description(path)
unzipped = extract(path, unzipdir=tempfile.mkdtemp())
process = psutil.Process()


def cycle(k):
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=f"cycle{k}")
    s.instantiate(loggingOn=False)
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    for i in range(10):
        s.doStep(i * 1e-3, 1e-3)
    s.terminate()
    s.freeInstance()
    s.freeLibrary()


for k in range(50):  # warm-up: module caches, allocator arenas
    cycle(k)
rss0 = process.memory_info().rss
for k in range(cycles):
    cycle(k)
print(json.dumps({"cycles": cycles, "rss_growth_mb": (process.memory_info().rss - rss0) / 2**20}))
'''


def fuzz(paths, examples, env=None):
    """Fuzz both FMUs; with ``env`` (sanitizer_environment) sanitizer reports count as failures."""
    failed = 0
    for key in ("controller", "plant"):
        with tempfile.TemporaryDirectory() as tmp:
            report = Path(tmp) / "report.json"
            started = time.perf_counter()
            out = subprocess.run([sys.executable, str(ROOT / "tests" / "helpers" / "fuzz_driver.py"), str(Path(paths[key]).resolve()),
                                  "--seed", "1", "--examples", str(examples), "--keep-going", "--report", str(report),
                                  "--journal", str(Path(tmp) / "last.json")], cwd=tmp, capture_output=True, text=True,
                                 env=env)
            reports = [line for line in out.stderr.splitlines() if any(s in line for s in native_build.SANITIZER_REPORTS)]
            if env is not None:
                failed += bool(reports)
                print(f"fuzz {key}: {len(reports)} sanitizer report lines" + "".join(f"\n  {r}" for r in reports[:10]))
            if not report.is_file():
                print(f"fuzz {key}: the host crashed (rc {out.returncode}): {out.stderr[-1000:]}")
                failed += 1
                continue
            result = json.loads(report.read_text())
        failed += result["failures"]
        steps = result["successful_steps"]
        print(f"fuzz {key}: {result['examples']} sequences, {result['failures']} failures, "
              f"{time.perf_counter() - started:.0f} s")
        print(f"  successful doSteps per sequence: min {steps['min']}, p10 {steps['p10']}, p25 {steps['p25']}, "
              f"median {steps['median']:g}, p75 {steps['p75']}, p90 {steps['p90']}, max {steps['max']}, "
              f"mean {steps['mean']:.1f}; {result['share_with_100_steps']:.1%} of the sequences reach 100")
        print(f"  restores after >= 100 steps: {result['restores_after_100_steps']}, "
              f"resets after >= 100 steps: {result['resets_after_100_steps']}")
        if result["share_with_100_steps"] < 0.5:
            print("  FAILED: fewer than half of the sequences reach 100 successful steps")
            failed += 1
        print("  statuses: " + ", ".join(f"{k}: {v}" for k, v in result["statuses"].items()))
        for failure in result["first_failures"]:
            print("  FAILED: " + failure["error"][:300])
    return failed


def cycles(paths, n):
    failed = 0
    for key in ("controller", "plant"):
        started = time.perf_counter()
        out = subprocess.run([sys.executable, "-c", CYCLES, str(paths[key]), str(n)], capture_output=True, text=True)
        if out.returncode != 0:
            print(f"cycles {key}: failed (rc {out.returncode}): {out.stderr[-1000:]}")
            failed += 1
            continue
        result = json.loads(out.stdout)
        growth = result["rss_growth_mb"]
        failed += growth >= RSS_LIMIT_MB
        print(f"cycles {key}: {n} instantiate/init/10 steps/free cycles, resident memory grew by {growth:.2f} MB "
              f"(limit {RSS_LIMIT_MB} MB), {time.perf_counter() - started:.0f} s")
    return failed


def long_run(paths, hours):
    stop = round(hours * 3600.0, 3)
    sc = scenario.load("paper-circle").replace(stop_time=stop, record_interval=0.1)
    rows = []
    wall = master.run(sc, fmus={"controller": paths["controller"], "plant": paths["plant"]},
                      on_row=lambda t, values: rows.append((t, *values)))
    data = np.array(rows)
    col = {name: 1 + i for i, name in enumerate(inprocess.RECORDED)}
    t = data[:, 0]
    pos_err = np.hypot(data[:, col["error.x"]], data[:, col["error.y"]])
    obs_err = np.maximum(np.abs(data[:, col["estimate.right"]] - data[:, col["disturbance.right"]]),
                         np.abs(data[:, col["estimate.left"]] - data[:, col["disturbance.left"]]))
    tau = np.abs(data[:, [col["tau_applied.right"], col["tau_applied.left"]]]).max(axis=1)
    late = t >= 30.0
    print(f"long run: {stop:g} s simulated at 1 ms in {wall:.0f} s wall ({stop / wall:.0f}x real time), "
          f"{len(t)} rows; all finite: {bool(np.isfinite(data).all())}")
    print(f"  t >= 30 s: max position error {pos_err[late].max() * 1e3:.2f} mm, max |heading error| "
          f"{np.abs(data[late, col['error.theta']]).max():.4f} rad, max |v| {np.abs(data[:, col['velocity.v']]).max():.3f} "
          f"m/s, max |w| {np.abs(data[:, col['velocity.w']]).max():.3f} rad/s, max |tau applied| {tau.max():.3f} N m")
    window = 600.0 if stop >= 1800.0 else stop / 3.0
    first = (t >= 30.0) & (t < 30.0 + window)
    last = t > stop - window
    drift = {}
    for name, values in (("position error (m)", pos_err), ("observer error (N m)", obs_err),
                         ("|sliding.v|", np.abs(data[:, col["sliding.v"]])),
                         ("|sliding.w|", np.abs(data[:, col["sliding.w"]])),
                         ("|auxiliary.v|", np.abs(data[:, col["auxiliary.v"]])),
                         ("|auxiliary.w|", np.abs(data[:, col["auxiliary.w"]]))):
        drift[name] = (values[first].max(), values[last].max(), values[first].mean(), values[last].mean())
        print(f"  {name}: max first/last {window:g} s window {drift[name][0]:.3g} / {drift[name][1]:.3g}, "
              f"mean {drift[name][2]:.3g} / {drift[name][3]:.3g}")
    bounded = (np.isfinite(data).all() and pos_err[late].max() < 0.05 and tau.max() <= 0.7 + 1e-12
               and obs_err[t >= 2.0].max() < 0.05)
    # no drift: the last window is no worse than the first by more than 10 % (plus a floor for tiny numbers)
    steady = all(last_max <= 1.1 * first_max + 1e-6 for first_max, last_max, _, _ in drift.values())
    print(f"  bounded: {bounded}, no drift: {steady}")
    return int(not bounded) + int(not steady)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--examples", type=int, default=10_000)
    parser.add_argument("--cycles", type=int, default=1_000)
    parser.add_argument("--hours", type=float, default=1.0)
    parser.add_argument("--fmu-dir", default=str(FMU_DIR))
    parser.add_argument("--parts", nargs="+", choices=("fuzz", "cycles", "long"), default=("fuzz", "cycles", "long"))
    parser.add_argument("--runtime", choices=RUNTIMES, default="native")
    parser.add_argument("--sanitize", action="store_true",
                        help="fuzz AddressSanitizer + UndefinedBehaviorSanitizer builds of the native FMUs")
    args = parser.parse_args()
    runtime = resolve_runtime(args.runtime)
    paths = ensure_fmus(args.fmu_dir, runtime)
    print(f"{runtime} FMUs")
    with tempfile.TemporaryDirectory() as tmp:
        fuzzed, env = paths, None
        if args.sanitize:
            env = native_build.sanitizer_environment()
            if runtime != "native" or env is None:
                print("--sanitize needs the native runtime and a compiler with AddressSanitizer")
                return 1
            fuzzed = {key: native_build.build_fmu(model, tmp, extra_cflags=native_build.SANITIZER_FLAGS)
                      for key, model in (("controller", "WMRController"), ("plant", "WMRPlant"))}
        parts = {"fuzz": lambda: fuzz(fuzzed, args.examples, env), "cycles": lambda: cycles(paths, args.cycles),
                 "long": lambda: long_run(paths, args.hours)}
        failed = sum(parts[name]() for name in args.parts)
    print("OK" if not failed else f"{failed} limit(s) broken")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
