"""What the planned join costs a host: the first sample of each controller FMU, with the join and without.

Run: python benchmarks/bench_join.py [--starts N] [--seed S] [--repeats R] [--fmu-dir DIR]

For the paper's start and N random starts in the 7 m box around paper-circle (seed S), each controller FMU
(native C and pythonfmu, FMI 2.0, built into DIR if missing or stale) is instantiated with the damped law and
paper-circle's damped gains, given the start as its pose inputs (at rest) in initialisation mode: the time of
fmi2ExitInitializationMode (the first sample, where the join is planned) and the first 1 ms fmi2DoStep with ``start.join_max`` = 20 s (the join is planned in it) and = 0 (no join), the best
of R repeats each, side by side in one run, and the ratio pythonfmu / native. Also the join's duration and the
time of controller.join.plan in process (its plans kept per input cleared first), which the pythonfmu FMU runs.
"""

import argparse
import math
import statistics
import sys
import tempfile
import time

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from wmr_ismc.controller import join
from wmr_ismc.controller.nominal_model import NominalModel
from wmr_ismc.controller.parameters import resolve
from wmr_ismc.controller.trajectories import from_parameters
from wmr_ismc.cosim.config import scenario
from wmr_ismc.cosim.engine.runners import FMU_DIR, ensure_fmus


def forget_plans():
    """Clear the plans kept per input (join.plan) of this process's join module and of the pythonfmu FMU's: it
    runs in this interpreter with its own copy of the library (``wmr_controller_<hash>.join``)."""
    for module in list(sys.modules.values()):
        if module.__name__.endswith(".join") and isinstance(getattr(module, "_plans", None), dict):
            module._plans.clear()


def first_step(fmu, parameters, start):
    """Seconds of the first doStep of a fresh instance of the controller FMU ``fmu`` (path, unzipped, model
    description) with these parameters, its pose inputs at ``start``."""
    path, unzipped, md = fmu
    refs = {v.name: v.valueReference for v in md.modelVariables}
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="bench")
    slave.instantiate(loggingOn=False)
    reals = {name: value for name, value in parameters.items() if isinstance(value, float)}
    slave.setReal([refs[n] for n in reals], list(reals.values()))
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    pose = {"pose.x": start[0], "pose.y": start[1], "pose.theta": start[2], "velocity.v": 0.0, "velocity.w": 0.0}
    slave.setReal([refs[n] for n in pose], list(pose.values()))
    forget_plans()
    began = time.perf_counter()
    slave.exitInitializationMode()  # the first sample, where the join is planned
    slave.doStep(0.0, 1e-3)
    elapsed = time.perf_counter() - began
    slave.terminate()
    slave.freeInstance()
    return elapsed


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--starts", type=int, default=10, help="random starts besides the paper's")
    parser.add_argument("--seed", type=int, default=18)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--fmu-dir", default=FMU_DIR)
    args = parser.parse_args()
    sc = scenario.load("paper-circle").replace(controller={"law": "damped"})
    gains = {name: value for name, value in sc.controller.items() if name.startswith("damped.")}
    rng = np.random.default_rng(args.seed)
    starts = [(sc.plant["initial.x"], sc.plant["initial.y"], sc.plant["initial.theta"])] + [
        tuple(row) for row in rng.uniform((-3.5, -3.5, -math.pi), (3.5, 3.5, math.pi), (args.starts, 3))]
    fmus = {}
    for runtime in ("native", "python"):
        path = ensure_fmus(args.fmu_dir, runtime)["controller"]
        fmus[runtime] = (path, extract(path, unzipdir=tempfile.mkdtemp()), read_model_description(path))
    p = resolve(sc.controller)
    trajectory, model = from_parameters(p), NominalModel.from_parameters(p)
    print(f"exitInitializationMode + first doStep of the controller FMU (best of {args.repeats}), paper-circle, "
          f"damped law; load "
          f"{open('/proc/loadavg').read().split()[0]}")
    print("| start | join | in process: join.plan | native: with / without | pythonfmu: with / without | "
          "pythonfmu / native (with) |")
    print("|---|---|---|---|---|---|")
    ratios = []
    for start in starts:
        row = {}
        for runtime, fmu in fmus.items():
            for join_max in (20.0, 0.0):
                parameters = {**gains, "start.join_max": join_max}
                row[runtime, join_max] = min(first_step(fmu, parameters, start) for _ in range(args.repeats))
        plans = []
        for _ in range(args.repeats):
            forget_plans()
            began = time.perf_counter()
            planned = join.plan(trajectory, 0.0, *start, 0.0, 0.0, 20.0, model, p["limit.tau_max"], p["limit.v_max"])
            plans.append(time.perf_counter() - began)
        ratio = row["python", 20.0] / row["native", 20.0]
        ratios.append(ratio)
        print(f"| ({start[0]:.2f}, {start[1]:.2f}, {start[2]:.2f}) | {join.duration(planned):.2f} s | "
              f"{1e3 * min(plans):.0f} ms | {1e3 * row['native', 20.0]:.1f} / {1e3 * row['native', 0.0]:.2f} ms | "
              f"{1e3 * row['python', 20.0]:.0f} / {1e3 * row['python', 0.0]:.1f} ms | {ratio:.0f} |", flush=True)
    print(f"median ratio pythonfmu / native with the join: {statistics.median(ratios):.0f}")


if __name__ == "__main__":
    main()
