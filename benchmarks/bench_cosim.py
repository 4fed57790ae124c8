"""Cost per step of paper-circle through every engine and stepping loop, peers included, in one run.

Run: python benchmarks/bench_cosim.py [--repeat N] [--peer-stop S] [--fmu-dir DIR]

Every row runs in this one process, one after the other, at the scenario's 1 ms step; the
minimum over repeats is reported (this 2-core machine is shared and noisy), beside the load
average. Rows:

- the master's two stepping loops (:mod:`cosim.engine.kernel`, the compiled one, and the Python
  loop of :mod:`cosim.engine.plan`) on the native and the pythonfmu FMUs, recording every 10 ms
  into a row sink that drops the rows, and the in-process library loop;
- the same counted as ``wmr-cosim run`` counts its real-time factor: the stepping loop with
  results.csv written as the run goes (``commands.run.run``, no figures);
- the floors: two FMUs whose models do nothing (the native glue and variables around a no-op
  model; pythonfmu slaves that do nothing), so what is left is the master's own cost (and the
  FMI glue's);
- the peers on the same FMUs, over ``--peer-stop`` seconds (cost per step does not depend on
  it): libcosim (libcosimpy) with WMRSystem.ssp; ecos (PyPI ``ecospy``, its C++ engine stepping
  the SSP in one call, no recording); the container FMU that fmu-manipulation-toolbox builds from
  the native SSP (its C scheduler steps both FMUs inside one fmi2DoStep), stepped by this
  master's kernel. ecos needs libtbb from PyPI ``tbb``: :func:`load_ecospy` preloads it with
  ctypes, so no LD_LIBRARY_PATH is needed (tests/fmu/test_hosts.py does the same); the test extra
  installs both.
- FMI 3.0: the native FMI 3.0 pair through both loops and through ``wmr-cosim run --fmi 3``,
  beside the FMI 2.0 rows of the same loops (the aim: FMI 3.0 within 10 % of FMI 2.0).
"""

import argparse
import logging
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from wmr_ismc.controller import INPUTS as CONTROLLER_INPUTS, OUTPUTS as CONTROLLER_OUTPUTS
from wmr_ismc.plant import INPUTS as PLANT_INPUTS, OUTPUTS as PLANT_OUTPUTS

from wmr_ismc.cosim.engine import inprocess
from wmr_ismc.cosim.engine import libcosim as libcosim_engine
from wmr_ismc.cosim.engine import master
from wmr_ismc.cosim.config import scenario
from wmr_ismc.cosim.engine.runners import FMU_DIR, ensure_fmus
from wmr_ismc.cosim.engine.wiring import controller_values
from wmr_ismc.fmu_src import native_build


def _drop(t, values):
    pass


def best_of(repeat, function, steps):
    """(wall, CPU) seconds per step, each the minimum over ``repeat`` runs. Wall is the stepping
    loop's own time (what ``function`` returns); CPU is this process's CPU time of the whole call
    (set-up included, so an upper bound), which other processes on the machine barely change."""
    walls, cpus = [], []
    for _ in range(repeat):
        cpu = time.process_time()
        walls.append(function())
        cpus.append(time.process_time() - cpu)
    return min(walls) / steps, min(cpus) / steps


NO_OP_SLAVE = """
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class {name}(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.values = {{}}
        for causality, names in ((Fmi2Causality.input, {inputs!r}), (Fmi2Causality.output, {outputs!r})):
            for n in names:
                self.values[n] = 0.0
                self.register_variable(Real(n, causality=causality, getter=lambda n=n: self.values[n],
                                            setter=lambda v, n=n: self.values.__setitem__(n, v)), nested=False)

    def set_real(self, vrs, values):
        pass

    def get_real(self, vrs):
        return [0.0] * len(vrs)

    def do_step(self, current_time, step_size):
        return True
"""


def build_no_op_fmus(directory):
    """Two do-nothing pythonfmu FMUs with the controller's and the plant's connected variables."""
    controller_outputs = [s.name for s in CONTROLLER_OUTPUTS if s.name != "saturated"]
    specs = {"controller": ("WMRBenchNoOpController", [s.name for s in CONTROLLER_INPUTS], controller_outputs),
             "plant": ("WMRBenchNoOpPlant", [s.name for s in PLANT_INPUTS], [s.name for s in PLANT_OUTPUTS])}
    paths = {}
    for role, (name, inputs, outputs) in specs.items():
        script = Path(directory) / f"wmr_bench_no_op_{role}.py"
        script.write_text(NO_OP_SLAVE.format(name=name, inputs=inputs, outputs=outputs))
        # pythonfmu's builder imports the script: keep that out of this process
        subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(script), "-d", str(directory)],
                       check=True, capture_output=True)
        paths[role] = Path(directory) / f"{name}.fmu"
    return paths


NO_OP_MODEL = """/* a model that does nothing: the floor of the native runtime (benchmarks/bench_cosim.py) */
#include <stdlib.h>
#include <string.h>
#include "model.h"
struct ModelConstants { char unused; };
ModelStatus model_build(const Parameters *p, ModelConstants **c, char *why, size_t n)
{ (void)p; (void)why; (void)n; *c = calloc(1, sizeof **c); return *c ? MODEL_OK : MODEL_ERROR; }
void model_free(ModelConstants *c) { free(c); }
void model_reset(const ModelConstants *c, ModelState *s, double t) { (void)c; (void)t; memset(s, 0, sizeof *s); }
ModelStatus model_start(const ModelConstants *c, ModelState *s, double t, const Inputs *u, char *why, size_t n)
{ (void)c; (void)s; (void)t; (void)u; (void)why; (void)n; return MODEL_OK; }
ModelStatus model_step(const ModelConstants *c, ModelState *s, double t, double h, const Inputs *u, char *why,
                       size_t n)
{ (void)c; (void)s; (void)t; (void)h; (void)u; (void)why; (void)n; return MODEL_OK; }
void model_outputs(const ModelConstants *c, const ModelState *s, Outputs *y) { (void)c; (void)s; (void)y; }
#if N_STATES > 0
void model_get_states(const ModelState *s, double x[N_STATES]) { (void)s; memset(x, 0, N_STATES * sizeof *x); }
void model_set_states(const ModelConstants *c, ModelState *s, double t, const double x[N_STATES], const Inputs *u)
{ (void)c; (void)s; (void)t; (void)x; (void)u; }
void model_derivatives(const ModelConstants *c, const ModelState *s, double dx[N_STATES])
{ (void)c; (void)s; memset(dx, 0, N_STATES * sizeof *dx); }
#endif
"""


def build_no_op_native_fmus(directory):
    """The native glue and variables of both FMUs around a model that does nothing."""
    paths = {}
    for role, model in (("controller", "WMRController"), ("plant", "WMRPlant")):
        model_dir = Path(directory) / f"{model}-no-op"
        model_dir.mkdir()
        (model_dir / "model.c").write_text(NO_OP_MODEL)
        (model_dir / "model_state.h").write_bytes((native_build.NATIVE / model / "model_state.h").read_bytes())
        paths[role] = native_build.build_fmu(model, Path(directory) / "no-op", model_dir=model_dir)
    return paths


def load_ecospy():
    """``ecospy.EcosSimulation``, with PyPI tbb's libtbb preloaded (ecospy's engine links it, and
    the loader would otherwise look for it only on LD_LIBRARY_PATH); None if not installed."""
    import ctypes
    import importlib.metadata

    try:
        files = importlib.metadata.files("tbb") or []
    except importlib.metadata.PackageNotFoundError:
        return None
    for name in ("libtbb.so.12", "libtbb.so", "tbb12.dll"):
        found = [f.locate() for f in files if f.name == name]
        if found:
            ctypes.CDLL(str(found[0]), mode=getattr(ctypes, "RTLD_GLOBAL", 0))
            break
    try:
        from ecospy import EcosSimulation
    except ImportError:
        return None
    return EcosSimulation


def ecos_run(EcosSimulation, ssp, sc):
    """Wall time of stepping ``sc`` with ecos from ``ssp`` (its parameters set by name first)."""
    with EcosSimulation(step_size=sc.step, ssp_path=str(ssp)) as sim:
        for component, table in (("controller", sc.controller), ("plant", sc.plant)):
            for name, value in table.items():
                setter = (sim.set_bool if isinstance(value, bool) else sim.set_string if isinstance(value, str)
                          else sim.set_integer if isinstance(value, int) else sim.set_real)
                setter(f"{component}::{name}", value if not setter == sim.set_real else float(value))
        sim.init()
        start = time.perf_counter()
        sim.step(sc.steps)
        return time.perf_counter() - start


def build_container(ssp, directory, step):
    """The container FMU of fmu-manipulation-toolbox for the SSP's FMUs (its own parameters: the
    FMUs' defaults); None if the toolbox is not installed."""
    try:
        from fmu_manipulation_toolbox.assembly import Assembly
    except ImportError:
        return None
    import logging
    import shutil

    Path(directory).mkdir(parents=True, exist_ok=True)
    shutil.copy(ssp, Path(directory) / "WMRSystem.ssp")
    logging.getLogger("fmu_manipulation_toolbox").setLevel(logging.ERROR)
    Assembly(str(Path(directory) / "WMRSystem.ssp"), default_step_size=step, fmu_directory=Path(directory)).make_fmu()
    return Path(directory) / "WMRSystem.fmu"


def run_counted(sc, fmu_dir, out, **kwargs):
    """Wall time of the stepping loop as ``wmr-cosim run`` counts it (results.csv written, no figures)."""
    from wmr_ismc.cosim.commands import run as run_command

    return run_command.run(sc, out=out, fmu_dir=fmu_dir, plot=False, **kwargs)["wall_time_s"]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--peer-stop", type=float, default=10.0, help="stop time of the peer engines' runs (s)")
    parser.add_argument("--fmu-dir", default=str(FMU_DIR))
    args = parser.parse_args()
    logging.basicConfig(level=logging.ERROR)
    python_paths = ensure_fmus(args.fmu_dir, "python")
    native_paths = ensure_fmus(args.fmu_dir, "native")
    python = {k: python_paths[k] for k in ("controller", "plant")}
    native = {k: native_paths[k] for k in ("controller", "plant")}
    fmi3_paths = ensure_fmus(args.fmu_dir, "native", fmi=3)
    native3 = {k: fmi3_paths[k] for k in ("controller", "plant")}
    sc = scenario.load("paper-circle")
    peer = sc.replace(stop_time=args.peer_stop)
    rows = []  # (label, steps, (wall, cpu))

    def row(label, steps, function):
        rows.append((label, steps, best_of(args.repeat, function, steps)))

    with tempfile.TemporaryDirectory() as tmp:
        row("in process (library loop, no FMU)", sc.steps, lambda: inprocess.run(sc, on_row=_drop))
        for runtime, fmus in (("native", native), ("native FMI 3.0", native3), ("pythonfmu", python)):
            for loop in ("kernel", "python"):
                row(f"master, {loop} loop, {runtime} FMUs", sc.steps,
                    lambda: master.run(sc, fmus=fmus, on_row=_drop, loop=loop))
        out = Path(tmp) / "out"
        row("wmr-cosim run: in process", sc.steps, lambda: run_counted(sc, args.fmu_dir, out, engine="inprocess"))
        for label, loop, fmi in (("kernel loop", "kernel", 2), ("kernel loop, FMI 3.0", "kernel", 3),
                                 ("python loop", "python", 2)):
            row(f"wmr-cosim run: {label}, native FMUs", sc.steps,
                lambda: run_counted(sc, args.fmu_dir, out, loop=loop, fmi=fmi))
        native_no_op = build_no_op_native_fmus(tmp)
        python_no_op = build_no_op_fmus(tmp)
        for label, fmus, loop in (("kernel loop, 2 no-op native FMUs", native_no_op, "kernel"),
                                  ("Python loop, 2 no-op native FMUs", native_no_op, "python"),
                                  ("kernel loop, 2 no-op pythonfmu FMUs", python_no_op, "kernel"),
                                  ("Python loop, 2 no-op pythonfmu FMUs", python_no_op, "python")):
            # the controller's desired.* inputs (the reference from a host) are left at their start values, as master.run leaves them
            row(f"floor: {label}", sc.steps, lambda: master.simulate(fmus, sc.stop_time, step=sc.step,
                                                                      order=("plant", "controller"), loop=loop,
                                                                      parameters={"controller": controller_values({})}))
        for runtime, paths in (("native", native_paths), ("pythonfmu", python_paths)):
            row(f"libcosim, {runtime} FMUs (SSP)", peer.steps,
                lambda: libcosim_engine.run(peer, paths["ssp"], on_row=_drop))
        EcosSimulation = load_ecospy()
        if EcosSimulation is not None:
            row("ecos (ecospy), native FMUs (SSP), no recording", peer.steps,
                lambda: ecos_run(EcosSimulation, native_paths["ssp"], peer))
        container = build_container(native_paths["ssp"], Path(tmp) / "container", sc.step)
        if container is not None:
            row("fmu-manipulation-toolbox container, native", peer.steps,
                lambda: master.simulate({"container": container}, peer.stop_time, step=peer.step, loop="kernel"))

    us = 1e6
    print(f"paper-circle at {sc.step * 1e3:g} ms, recording every {sc.record_interval * 1e3:g} ms, best of "
          f"{args.repeat} (peers over {peer.stop_time:g} s); load average (1 min) {os.getloadavg()[0]:.2f} "
          f"on {os.cpu_count()} CPUs")
    print(f"{'engine':52s} {'us/step':>9s} {'real-time factor':>17s} {'CPU us/step':>12s}")
    cost = {}
    for label, steps, (wall, cpu) in rows:
        cost[label] = wall
        print(f"{label:52s} {wall * us:9.3f} {sc.step / wall:17.1f} {cpu * us:12.3f}")
    if EcosSimulation is None:
        print("ecos: not installed (pip install -e '.[test]')")
    if container is None:
        print("fmu-manipulation-toolbox: not installed (pip install -e '.[test]')")
    kernel_run = cost["wmr-cosim run: kernel loop, native FMUs"]
    print(f"wmr-cosim run, kernel, native: real-time factor {sc.step / kernel_run:.0f} (goal >= 1000, stretch 2000); "
          f"{cost['wmr-cosim run: in process'] / kernel_run:.1f}x wmr-cosim run in process (goal >= 8), "
          f"{cost['wmr-cosim run: python loop, native FMUs'] / kernel_run:.1f}x the Python-loop master (goal >= 5)")
    print(f"loops alone (rows dropped): kernel {cost['in process (library loop, no FMU)'] / cost['master, kernel loop, native FMUs']:.1f}x "
          f"the in-process loop, {cost['master, python loop, native FMUs'] / cost['master, kernel loop, native FMUs']:.1f}x "
          f"the Python loop; pythonfmu FMUs: kernel {cost['master, python loop, pythonfmu FMUs'] / cost['master, kernel loop, pythonfmu FMUs']:.2f}x the Python loop")
    floor = cost["floor: kernel loop, 2 no-op native FMUs"]
    print(f"the master's own cost per step (kernel, 2 no-op native FMUs, their FMI glue included): {floor * us:.3f} us "
          f"(goal <= 0.3); the real native FMUs' work: {(cost['master, kernel loop, native FMUs'] - floor) * us:.3f} us/step")
    fmi3 = {what: cost[three] / cost[two] for what, three, two in (
        ("master, kernel loop", "master, kernel loop, native FMI 3.0 FMUs", "master, kernel loop, native FMUs"),
        ("master, python loop", "master, python loop, native FMI 3.0 FMUs", "master, python loop, native FMUs"),
        ("wmr-cosim run, kernel", "wmr-cosim run: kernel loop, FMI 3.0, native FMUs",
         "wmr-cosim run: kernel loop, native FMUs"))}
    print(f"native FMI 3.0 / FMI 2.0 (aim <= 1.10): "
          + ", ".join(f"{what} {ratio:.3f}" for what, ratio in fmi3.items())
          + f"; load average (1 min) now {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
