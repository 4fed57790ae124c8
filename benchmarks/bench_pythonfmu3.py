"""pythonfmu3 as the Python runtime's FMI 3.0: validation, statuses, speed, exit.

Run: pip install pythonfmu3 (into any environment with this project), then
python benchmarks/bench_pythonfmu3.py [--repeat N] [--stop S] [--fmu-dir DIR]

Builds the plant on pythonfmu3 (a thin slave over plant.Robot, as fmu_src/python/plant_fmu.py is
for pythonfmu 0.7) and measures, in one run:

- fmpy's validation of it;
- what its wrapper returns for calls a native FMU refuses with fmi3Error;
- paper-circle through the master with the native FMI 3.0 controller: results against the native
  FMI 3.0 plant (bit for bit?) and the cost per step, beside the pythonfmu 0.7 plant with the
  native FMI 2.0 controller;
- the process exit after fmi3FreeInstance, with a C++ heap guard preloaded (tests/fmu/test_reliability.py's:
  freed C++ memory becomes inaccessible) and without, ``--exits`` times each.
"""

import argparse
import ctypes
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from wmr_ismc.cosim.config import scenario
from wmr_ismc.cosim.engine import master
from wmr_ismc.cosim.engine.runners import FMU_DIR, ensure_fmus

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

SLAVE = '''
from pythonfmu3 import Fmi3Causality, Fmi3Slave, Fmi3StepResult, Fmi3Status, Fmi3Variability, Float64

from plant import INPUTS, OUTPUTS, Robot


class WMRPlant3(Fmi3Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.robot = Robot()
        self.time = 0.0
        self.u = {s.name: 0.0 for s in INPUTS}
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous), nested=False)
        for s in INPUTS:
            self.register_variable(Float64(s.name, start=0.0, causality=Fmi3Causality.input,
                                           variability=Fmi3Variability.continuous, getter=lambda n=s.name: self.u[n],
                                           setter=lambda v, n=s.name: self.u.__setitem__(n, v)), nested=False)
        for i, s in enumerate(OUTPUTS):
            self.register_variable(Float64(s.name, causality=Fmi3Causality.output,
                                           variability=Fmi3Variability.continuous,
                                           getter=lambda i=i: self.robot.outputs()[i]), nested=False)

    def do_step(self, current_time, step_size):
        try:
            self.robot.step(current_time, step_size, self.u["tau.right"], self.u["tau.left"])
        except ValueError:
            return Fmi3StepResult(status=Fmi3Status.discard)
        self.time = current_time + step_size
        return Fmi3StepResult()
'''

CALLS = r'''
import ctypes, json, sys
from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave
fmu = sys.argv[1]
md = read_model_description(fmu)
vr = {v.name: v.valueReference for v in md.modelVariables}
slave = FMU3Slave(guid=md.guid, unzipDirectory=extract(fmu), modelIdentifier=md.coSimulation.modelIdentifier)
slave.instantiate(loggingOn=True, logMessage=lambda env, status, category, text: None)
c = ctypes.c_void_p(slave.component)
out = lambda: (*(ctypes.byref(ctypes.c_bool()),) * 3, ctypes.byref(ctypes.c_double()))
step = lambda t: slave.dll.fmi3DoStep(c, ctypes.c_double(t), ctypes.c_double(1e-3), ctypes.c_bool(True), *out())
reals = lambda *x: (ctypes.c_double * len(x))(*x)
one = (ctypes.c_size_t(1),)
statuses = {"fmi3DoStep before initialisation": step(0.0),
            "fmi3GetFloat64 of an unknown value reference": slave.dll.fmi3GetFloat64(
                c, (ctypes.c_uint * 1)(999), *one, reals(0.0), *one)}
slave.enterInitializationMode(startTime=0.0)
slave.exitInitializationMode()
statuses["a second fmi3ExitInitializationMode"] = slave.dll.fmi3ExitInitializationMode(c)
statuses["fmi3SetFloat64 of an output"] = slave.dll.fmi3SetFloat64(c, (ctypes.c_uint * 1)(vr["pose.x"]), *one,
                                                                     reals(1.0), *one)
slave.setFloat64([vr["tau.left"]], [float("nan")])
statuses["fmi3DoStep after a NaN input (the slave discards)"] = step(0.0)
if sys.argv[2] == "free":
    slave.terminate()
    slave.freeInstance()
print(json.dumps(statuses))
'''

STATUS = ("ok", "warning", "discard", "error", "fatal")


def build_plant(directory):
    """WMRPlant3.fmu on pythonfmu3, bundling a copy of plant/."""
    work = Path(directory)
    (work / "wmr_plant3.py").write_text(SLAVE)
    shutil.copytree(ROOT / "plant", work / "plant", ignore=shutil.ignore_patterns("__pycache__"))
    subprocess.run([sys.executable, "-m", "pythonfmu3", "build", "-f", "wmr_plant3.py", "plant", "-d", "out"],
                   cwd=work, check=True, capture_output=True)
    return work / "out" / "WMRPlant3.fmu"


def cost(fmus, sc, repeat):
    """(rows, wall us/step, CPU us/step), the minimum over ``repeat`` runs; the master sets only the
    controller's parameters (the pythonfmu3 plant has none: the defaults, as paper-circle's)."""
    walls, cpus = [], []
    for _ in range(repeat):
        rows = []
        cpu = time.process_time()
        walls.append(master.simulate(fmus, sc.stop_time, sc.step, parameters={"controller": dict(sc.controller)},
                                     order=("plant", "controller"), record=("pose.x", "pose.y", "pose.theta",
                                                                             "tau.right", "tau.left"),
                                     on_row=lambda t, v: rows.append((t, *map(float, v)))))
        cpus.append(time.process_time() - cpu)
    return np.array(rows), min(walls) / sc.steps * 1e6, min(cpus) / sc.steps * 1e6


def exits(plant, guard, n):
    """Exit codes of ``n`` processes that free the instance and exit, and the statuses of the first."""
    codes, statuses = [], None
    env = dict(os.environ, **({"LD_PRELOAD": str(guard)} if guard else {}))
    for _ in range(n):
        out = subprocess.run([sys.executable, "-c", CALLS, str(plant), "free"], capture_output=True, text=True,
                             env=env, timeout=120)
        codes.append(out.returncode)
        statuses = statuses or (json.loads(out.stdout) if out.returncode == 0 or out.stdout.strip() else None)
    return codes, statuses


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--stop", type=float, default=10.0, help="stop time of paper-circle (s)")
    parser.add_argument("--exits", type=int, default=5)
    parser.add_argument("--fmu-dir", default=str(FMU_DIR))
    args = parser.parse_args()
    import pythonfmu3
    from fmpy.validation import validate_fmu

    sys.path[:0] = [str(ROOT / "tests" / "helpers"), str(ROOT / "tests" / "fmu")]
    from test_reliability import HEAP_GUARD_C

    sc = scenario.load("paper-circle").replace(stop_time=args.stop)
    fmi3, fmi2 = ensure_fmus(args.fmu_dir, "native", fmi=3), ensure_fmus(args.fmu_dir, "native", fmi=2)
    python = ensure_fmus(args.fmu_dir, "python")
    with tempfile.TemporaryDirectory() as tmp:
        plant = build_plant(tmp)
        (Path(tmp) / "guard.c").write_text(HEAP_GUARD_C)
        subprocess.run(["gcc", "-shared", "-fPIC", "-O1", "-o", "guard.so", "guard.c"], cwd=tmp, check=True)
        problems = validate_fmu(str(plant))
        native3, n3_wall, n3_cpu = cost({"controller": fmi3["controller"], "plant": fmi3["plant"]}, sc, args.repeat)
        mixed3, p3_wall, p3_cpu = cost({"controller": fmi3["controller"], "plant": plant}, sc, args.repeat)
        _, p2_wall, p2_cpu = cost({"controller": fmi2["controller"], "plant": python["plant"]}, sc, args.repeat)
        guarded, statuses = exits(plant, Path(tmp) / "guard.so", args.exits)
        plain, _ = exits(plant, None, args.exits)
    print(f"pythonfmu3 {pythonfmu3.__version__}: fmpy validation problems {problems}")
    print("statuses of calls a native FMU refuses with fmi3Error:")
    for call, status in (statuses or {}).items():
        print(f"  {call}: {STATUS[status] if 0 <= status < len(STATUS) else status}")
    print(f"paper-circle {sc.stop_time:g} s at {sc.step * 1e3:g} ms, best of {args.repeat}, load average "
          f"{os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    print(f"{'master with':58s} {'us/step':>8s} {'CPU us/step':>12s}")
    for label, wall, cpu in (("native FMI 3.0 controller + native FMI 3.0 plant", n3_wall, n3_cpu),
                             ("native FMI 3.0 controller + pythonfmu3 plant", p3_wall, p3_cpu),
                             ("native FMI 2.0 controller + pythonfmu 0.7 plant", p2_wall, p2_cpu)):
        print(f"{label:58s} {wall:8.1f} {cpu:12.1f}")
    print(f"pythonfmu3 plant equals the native plant bit for bit: {np.array_equal(native3, mixed3)} "
          f"(max |diff| {np.abs(native3 - mixed3).max():.3g})")
    print(f"exit after fmi3FreeInstance, {args.exits} processes: with the C++ heap guard {guarded}, without {plain} "
          "(-11: killed by SIGSEGV)")


if __name__ == "__main__":
    main()
