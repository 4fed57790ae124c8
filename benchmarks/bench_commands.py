"""What a user waits for: each command's wall time beside ``wmr-cosim run --no-plot`` measured in the same run.

Run: python benchmarks/bench_commands.py [--rounds N] [--only run,compare,...] [--base REV] [--workers N]
     python benchmarks/bench_commands.py --loops [--workers N]   (the Python loop against the kernel)

Each command runs as a user runs it, ``python -m wmr_ismc.cosim.cli ...`` in a fresh process, the native
FMUs built beforehand (a build is never timed). In every round, each command is timed between two runs of
the yardstick, paper-circle through ``run --no-plot``, and its ratio to their mean is the figure: the
machine's load moves wall times by a factor of two from minute to minute, and moves both alike. Printed:
the median ratio over the rounds (and the range), the median wall times and the load average (1 min)
before and after. ``--base REV`` measures the git revision REV (default none) the same way in the same
rounds, from a copy of its tree (:mod:`other_version`), so before and after stand side by side; the two
sweep.csv files of each sweep must then hold the same rows.

The commands: ``run`` (paper-circle with its 9 figures), ``compare``, ``analyze --scenario paper-circle``,
``tune --scenario paper-circle``, ``tune`` on an own 30 s CSV path (a lemniscate from (2, 0), written
here), ``sweep --spec start-poses --workers N`` and ``sweep --spec robustness --workers N``. A sweep is
also set against the cases' own time (sweep.json's ``case_time_s``, the sum of the cases' times on the
workers) divided by the workers: the share the sweep's machinery adds.

``--loops``: the commands that co-simulate (the start-poses sweep on an embedded cluster, tune and
analyze on paper-circle) with ``$WMR_MASTER_LOOP`` = python, then kernel, in this process, the two
sweep.csv identical, and where a sweep case's time goes (loading the FMUs, stepping, the rest).
"""

import argparse
import contextlib
import csv
import hashlib
import json
import logging
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from other_version import ROOT, from_git, importable

from wmr_ismc.cosim.engine.runners import FMU_DIR, ensure_fmus

COMMANDS = ("run", "compare", "analyze", "tune", "tune-csv", "sweep-start-poses", "sweep-robustness")
LEMNISCATE_S = 30.0  # the own CSV path: a lemniscate of Bernoulli from (2, 0), once round in this time


def lemniscate(folder):
    """A 30 s CSV path and its scenario file in ``folder``; returns the scenario's path."""
    rows = ["t,x,y"]
    for i in range(int(LEMNISCATE_S * 10) + 1):
        t = i / 10
        s = 2 * math.pi * t / LEMNISCATE_S
        rows.append(f"{t:.1f},{2 * math.cos(s) / (1 + math.sin(s) ** 2):.6f},"
                    f"{2 * math.sin(s) * math.cos(s) / (1 + math.sin(s) ** 2):.6f}")
    (folder / "lemniscate.csv").write_text("\n".join(rows) + "\n")
    scenario = folder / "lemniscate.toml"
    scenario.write_text(f'description = "a lemniscate from (2, 0)"\nstop_time = {LEMNISCATE_S}\nstep = 0.001\n'
                        'record_interval = 0.01\n\n[controller]\nlaw = "damped"\n\n[controller.trajectory]\n'
                        'kind = "csv"\nfile = "lemniscate.csv"\n\n[plant.initial]\nx = 2.2\ny = -0.3\n'
                        'theta = 1.5707963\n')
    return scenario


def command_lines(name, out, fmu_dir, workers, csv_scenario):
    """The arguments of the CLI for command ``name``, writing into ``out``."""
    common = ["--fmu-dir", str(fmu_dir)]
    return {"yardstick": ["run", "--scenario", "paper-circle", "--no-plot", "--out", str(out), *common],
            "run": ["run", "--scenario", "paper-circle", "--out", str(out), *common],
            "compare": ["compare", "--scenario", "paper-circle", "--out", str(out), *common],
            "analyze": ["analyze", "--scenario", "paper-circle", "--out", str(out), *common],
            "tune": ["tune", "--scenario", "paper-circle", "--out", str(out / "tuned.toml"), *common],
            "tune-csv": ["tune", "--scenario", str(csv_scenario), "--out", str(out / "tuned.toml"), *common],
            "sweep-start-poses": ["sweep", "--spec", "start-poses", "--workers", str(workers), "--out", str(out),
                                  *common],
            "sweep-robustness": ["sweep", "--spec", "robustness", "--workers", str(workers), "--out", str(out),
                                 *common]}[name]


def fmu_digests(fmu_dir):
    """The content hashes of the controller's and the plant's native FMUs in ``fmu_dir``, as a sweep takes them."""
    return tuple(hashlib.sha256((Path(fmu_dir) / "native" / f"{name}.fmu").read_bytes()).hexdigest()
                 for name in ("WMRController", "WMRPlant"))


def sweep_rows(path, without_case_id):
    """The text of sweep.csv's rows, without the case_id column if ``without_case_id``: a case's id hashes the
    FMU files, so two versions whose FMUs differ in any byte (a log message) give their cases other ids."""
    with open(path, newline="") as file:
        rows = list(csv.DictReader(file))
    return [{k: v for k, v in row.items() if not (without_case_id and k == "case_id")} for row in rows]


def timed(arguments, env, cwd):
    """Wall time (s) of one CLI command in a fresh process; an error stops the benchmark."""
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "wmr_ismc.cosim.cli", *arguments], env=env, cwd=cwd,
                          capture_output=True, text=True)
    wall = time.perf_counter() - start
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(arguments)} failed:\n{done.stderr[-3000:]}")
    return wall


def measure(args):
    with tempfile.TemporaryDirectory(prefix="wmr-bench-commands-") as tmp:
        tmp = Path(tmp)
        versions = {"this tree": ({**os.environ}, Path(args.fmu_dir).resolve())}
        if args.base:
            tree, commit = from_git(args.base, tmp / "base")
            env = {**os.environ, "PYTHONPATH": importable(tree, tmp / "base-path")}
            versions[f"{args.base} ({commit})"] = (env, tmp / "base-fmus")
        for name, (env, fmu_dir) in versions.items():  # built now, never timed
            subprocess.run([sys.executable, "-c", f"from wmr_ismc.cosim.engine.runners import ensure_fmus; "
                            f"ensure_fmus({str(fmu_dir)!r}, 'native')"], env=env, cwd=tmp, check=True,
                           capture_output=True)
        csv_scenario = lemniscate(tmp)
        chosen = [c for c in COMMANDS if not args.only or c in args.only.split(",")]
        walls = {(v, c): [] for v in versions for c in ("yardstick", *chosen)}
        ratios = {(v, c): [] for v in versions for c in chosen}
        cases = {}  # (version, sweep) -> the cases' own time over the workers, per round
        loads = [os.getloadavg()[0]]
        for round_ in range(args.rounds):
            for command in chosen:
                for version, (env, fmu_dir) in versions.items():
                    out = tmp / "out" / str(round_) / version.split()[0] / command  # a sweep would resume

                    def run(name):
                        wall = timed(command_lines(name, out if name != "yardstick" else out.parent / "yardstick",
                                                   fmu_dir, args.workers, csv_scenario), env, tmp)
                        walls[version, name].append(wall)
                        return wall
                    before = run("yardstick")
                    wall = run(command)
                    after = run("yardstick")
                    ratios[version, command].append(wall / (0.5 * (before + after)))
                    if command.startswith("sweep"):
                        summary = json.loads((out / "sweep.json").read_text())
                        cases.setdefault((version, command), []).append(wall / (summary["case_time_s"] / args.workers))
            loads.append(os.getloadavg()[0])
        same = {}
        if args.base:
            fmus_differ = len({fmu_digests(fmu_dir) for _, fmu_dir in versions.values()}) > 1
            for command in chosen:
                if command.startswith("sweep"):
                    tables = [sweep_rows(tmp / "out" / "0" / v.split()[0] / command / "sweep.csv", fmus_differ)
                              for v in versions]
                    same[command] = tables[0] == tables[1]
    print(f"{os.cpu_count()} CPUs, {args.rounds} rounds; load average (1 min) before and after each round: "
          f"{', '.join(f'{x:.2f}' for x in loads)}")
    print(f"{'command':20s} {'version':18s} {'ratio to run --no-plot':>24s} {'(range)':>14s} {'wall (s)':>9s} "
          f"{'run --no-plot (s)':>18s}")
    for command in chosen:
        for version in versions:
            r = ratios[version, command]
            print(f"{command:20s} {version[:18]:18s} {statistics.median(r):24.2f} "
                  f"{f'{min(r):.2f}-{max(r):.2f}':>14s} {statistics.median(walls[version, command]):9.2f} "
                  f"{statistics.median(walls[version, 'yardstick']):18.2f}")
    for (version, command), r in cases.items():
        print(f"{command} ({version}): wall / (the cases' own time / {args.workers} workers) = "
              f"{statistics.median(r):.2f} (range {min(r):.2f}-{max(r):.2f})")
    for command, equal in same.items():
        print(f"{command}: sweep.csv of both versions the same{' but for case_id' if fmus_differ else ''}: {equal}")
    if same and fmus_differ:
        print("(the two versions' FMU files differ, and a case's id hashes them with the case's inputs)")


def case_breakdown(fmu_dir, n_cases=5):
    """Seconds per case of loading, stepping and the rest, over start-poses cases 2 .. ``n_cases`` run one after
    the other here as a sweep worker's batch runs them, and the loading of the first (which reads and checks the
    FMU files and instantiates the FMUs; the others reset the same instances)."""
    from wmr_ismc.cosim.config import scenario as scenarios
    from wmr_ismc.cosim.engine import master
    from wmr_ismc.cosim.sweep.cases import cases as sweep_cases
    from wmr_ismc.cosim.sweep.execute import file_entry
    from wmr_ismc.cosim.sweep.spec import FMU_NAMES, load_spec
    from wmr_ismc.cosim.sweep.worker import run_case, task_of

    paths = ensure_fmus(fmu_dir, "native")
    files = {key: file_entry(paths[key]) for key in FMU_NAMES}
    spec = load_spec("start-poses")
    todo = sweep_cases(spec, scenarios.load("paper-circle"), [files[k][1] for k in FMU_NAMES])[:n_cases]
    stepping, calls, totals = [], [], []
    original = master.run

    def measured(*args, **kwargs):
        start = time.perf_counter()
        wall = original(*args, **kwargs)
        calls.append(time.perf_counter() - start)
        stepping.append(wall)
        return wall

    master.run = measured
    try:
        for case in todo:
            start = time.perf_counter()
            run_case(task_of(case, spec, "native"), files)
            totals.append(time.perf_counter() - start)
    finally:
        master.run = original
    loading = [call - wall for call, wall in zip(calls, stepping)]
    n = len(todo) - 1
    return {"case": sum(totals[1:]) / n, "stepping": sum(stepping[1:]) / n, "loading": sum(loading[1:]) / n,
            "first loading": loading[0], "rest": (sum(totals[1:]) - sum(calls[1:])) / n,
            "steps": round(todo[0].scenario.stop_time / todo[0].scenario.step)}


def loops(args):
    """The Python loop against the kernel, in this process (the commands that co-simulate)."""
    from wmr_ismc.cosim import sweep
    from wmr_ismc.cosim.engine import master
    from wmr_ismc.cosim.linear.report import analyze
    from wmr_ismc.cosim.linear.summary import resolve_backend
    from wmr_ismc.cosim.tune import verify

    def seconds(function):
        start = time.perf_counter()
        function()
        return time.perf_counter() - start

    logging.basicConfig(level=logging.ERROR)
    ensure_fmus(args.fmu_dir, "native")
    times = {}
    with tempfile.TemporaryDirectory(prefix="wmr-bench-loops-") as tmp:
        for loop in ("python", "kernel"):
            os.environ[master.LOOP_VARIABLE] = loop
            summary = sweep.run("paper-circle", "start-poses", out=Path(tmp) / f"sweep-{loop}", workers=args.workers,
                                fmu_dir=args.fmu_dir, progress=False, report=False, runtime="native")
            times[loop, "sweep --spec start-poses (200 cases)"] = summary["wall_time_s"]
            times[loop, "  of it the cases' own time (summed)"] = summary["case_time_s"]
            with contextlib.redirect_stdout(None):
                times[loop, "tune --scenario paper-circle"] = seconds(lambda: verify.tune_and_verify(
                    "paper-circle", out=Path(tmp) / f"tune-{loop}.toml", fmu_dir=args.fmu_dir))
            backend = resolve_backend("fmu", fmu_dir=args.fmu_dir, runtime="native")
            times[loop, "analyze --scenario paper-circle"] = seconds(lambda: analyze(
                "paper-circle", out=Path(tmp) / f"analysis-{loop}", backend=backend))
        same = (Path(tmp) / "sweep-python" / "sweep.csv").read_bytes() == (Path(tmp) / "sweep-kernel" /
                                                                           "sweep.csv").read_bytes()
        del os.environ[master.LOOP_VARIABLE]
    print(f"native FMUs, {args.workers} sweep workers, {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}")
    print(f"{'command':44s} {'Python loop (s)':>16s} {'kernel (s)':>11s} {'ratio':>6s}")
    for label in dict.fromkeys(label for _, label in times):
        before, after = times["python", label], times["kernel", label]
        print(f"{label:44s} {before:16.2f} {after:11.2f} {before / after:6.2f}")
    print(f"sweep.csv identical with both loops: {same}")
    parts = case_breakdown(args.fmu_dir)
    print(f"a start-poses case here, kernel ({parts['steps']} steps): {parts['case'] * 1e3:.0f} ms = loading the "
          f"FMUs {parts['loading'] * 1e3:.0f} ms (resetting the instances, setting the parameters, initialising: the "
          f"controller plans its join there) + stepping (rows included) {parts['stepping'] * 1e3:.0f} ms + the rest "
          f"(the case's checks and metrics) {parts['rest'] * 1e3:.0f} ms; loading in the first case, which reads "
          f"the FMU files and instantiates: {parts['first loading'] * 1e3:.0f} ms")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--only", default="", help=f"comma-separated, of: {', '.join(COMMANDS)}")
    parser.add_argument("--base", help="a git revision to measure beside this tree (e.g. main)")
    parser.add_argument("--workers", type=int, default=2, help="workers of the sweeps")
    parser.add_argument("--fmu-dir", default=str(FMU_DIR))
    parser.add_argument("--loops", action="store_true", help="the Python loop against the kernel instead")
    args = parser.parse_args()
    if args.loops:
        loops(args)
    else:
        if not (ROOT / "cosim").is_dir():
            raise SystemExit("run from a checkout of this repository")
        measure(args)


if __name__ == "__main__":
    main()
