"""The native rows of bench_cosim.py for two versions of the code, side by side in one run.

Run: python benchmarks/bench_versions.py [--base REV] [--rounds N] [--repeat N]

The base revision (default ``main``) is taken from git into a temporary folder and imported
from there (:mod:`other_version`, ``PYTHONPATH``); this tree is the installed package. Each
round measures the base, then this tree, each in a fresh process that builds its own FMUs and
compiles its own stepping kernel (cached by source hash), so both versions run on this machine
under the same load, one after the other; the minimum over the rounds (each the best of
``--repeat`` runs) is reported beside the load averages. Rows, in us per communication step of
paper-circle (1 ms, recording every 10 ms):

- ``run``: as ``wmr-cosim run`` counts it (native FMUs, the kernel, results.csv written);
- ``kernel``: the kernel with the native FMUs, the rows dropped;
- ``floor``: the kernel with two no-op native FMUs (bench_cosim.py's floor, no recording).

For the load-independent view, count instructions with ``valgrind --tool=callgrind`` (docs/master.md,
"Where a step's time goes").
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from other_version import ROOT, from_git, importable

# run in a fresh process of each version: argv = FMU folder, repeat; prints the rows as JSON
MEASURE = r"""
import json, logging, sys, tempfile
from pathlib import Path
logging.basicConfig(level=logging.ERROR)
import wmr_ismc
from wmr_ismc.cosim.commands import run as run_command
from wmr_ismc.cosim.config import scenario
from wmr_ismc.cosim.engine import master
from wmr_ismc.cosim.engine.runners import ensure_fmus
from wmr_ismc.cosim.engine.wiring import controller_values
tree = Path(wmr_ismc.cosim.__file__).resolve().parents[1]
sys.path.insert(0, str(tree / "benchmarks"))
import bench_cosim
fmu_dir, repeat = sys.argv[1], int(sys.argv[2])
paths = ensure_fmus(fmu_dir, "native")
native = {k: paths[k] for k in ("controller", "plant")}
sc = scenario.load("paper-circle")
with tempfile.TemporaryDirectory() as tmp:
    no_op = bench_cosim.build_no_op_native_fmus(tmp)
    rows = {"run": lambda: run_command.run(sc, out=Path(tmp) / "out", fmu_dir=fmu_dir, plot=False,
                                           loop="kernel")["wall_time_s"],
            "kernel": lambda: master.run(sc, fmus=native, on_rows=lambda block: None, loop="kernel"),
            "floor": lambda: master.simulate(no_op, sc.stop_time, step=sc.step, order=("plant", "controller"),
                                             loop="kernel", parameters={"controller": controller_values({})})}
    print(json.dumps({"tree": str(tree), **{k: min(f() for _ in range(repeat)) / sc.steps for k, f in rows.items()}}))
"""


def measure(env, fmu_dir, repeat):
    out = subprocess.run([sys.executable, "-c", MEASURE, str(fmu_dir), str(repeat)], env={**os.environ, **env},
                         capture_output=True, text=True, check=True, cwd=fmu_dir.parent).stdout  # tmp: no wmr_ismc
    return json.loads(out.strip().splitlines()[-1])


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--base", default="main", help="the git revision to compare with (default main)")
    parser.add_argument("--rounds", type=int, default=4)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="wmr-bench-versions-") as tmp:
        tree, commit = from_git(args.base, Path(tmp) / "base")
        base = importable(tree, Path(tmp) / "base-path")  # on the base's PYTHONPATH only (the processes run in tmp)
        label = commit if commit.startswith(args.base) else f"{args.base} ({commit})"
        versions = {label: ({"PYTHONPATH": base}, Path(tmp) / "fmus-base", tree),
                    "this tree": ({}, Path(tmp) / "fmus-this", ROOT)}
        best, loads = {}, [os.getloadavg()[0]]
        for _ in range(args.rounds):
            for name, (env, fmu_dir, tree) in versions.items():
                fmu_dir.mkdir(exist_ok=True)
                rows = measure(env, fmu_dir, args.repeat)
                if not Path(rows.pop("tree")).is_relative_to(tree):
                    raise RuntimeError(f"{name}: imported the wrong tree")
                best[name] = {k: min(v, best.get(name, {}).get(k, v)) for k, v in rows.items()}
            loads.append(os.getloadavg()[0])
    us = 1e6
    print(f"paper-circle at 1 ms, recording every 10 ms; minimum over {args.rounds} rounds of the best of "
          f"{args.repeat}; load average (1 min) after each round: {', '.join(f'{x:.2f}' for x in loads)} "
          f"on {os.cpu_count()} CPUs")
    print(f"{'version':24s} {'run us/step':>12s} {'RTF':>6s} {'kernel us/step':>15s} {'floor us/step':>14s}")
    for name, b in best.items():
        print(f"{name:24s} {b['run'] * us:12.3f} {1e-3 / b['run']:6.0f} {b['kernel'] * us:15.3f} {b['floor'] * us:14.3f}")
    (base, this) = best.values()
    print("this tree / base: " + ", ".join(f"{k} {this[k] / base[k]:.3f}" for k in ("run", "kernel", "floor")))


if __name__ == "__main__":
    main()
