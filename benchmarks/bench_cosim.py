"""Cost per step of paper-circle: in process, through the FMUs with the fmpy master, and with libcosim.

Run: python benchmarks/bench_cosim.py [--repeat N] [--libcosim-stop S] [--fmu-dir DIR]

All three run in this one process, one after the other, at the scenario's 1 ms step, recording
every 10 ms into a row sink that drops the rows (the CSV writer is timed by ``wmr-cosim run``).
The minimum over repeats is reported, because this 2-core machine is shared and noisy. The FMI
overhead is the master's cost per step minus the in-process runner's. libcosim runs the same
FMU pair from WMRSystem.ssp; at about 0.3 ms per step it is timed over a shorter run
(``--libcosim-stop``), which does not change a cost per step.
Goals (issue 4): real-time factor >= 50, overhead <= 10 us/step, master >= 3x faster than libcosim.

The native rows are the same runs with the C FMUs (fmu_src/native, built here; FMI 2.0 and 3.0), and the floor
of that runtime: the same generic C glue and variables with a model that does nothing, so what
is left is the fmpy master's own Python loop (ctypes calls, the finiteness check), which no FMU
can go below. The pythonfmu floor row is the floor that pythonfmu sets: two FMUs with the same inputs and outputs whose
slaves do nothing (no values are even stored), built here with pythonfmu and stepped by the same
master loop. What it costs
per step is the C++-to-Python bridge of pythonfmu's six FMI calls plus the master loop; no
adapter can go below it.
"""

import argparse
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


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--libcosim-stop", type=float, default=10.0, help="stop time of the libcosim run (s)")
    parser.add_argument("--fmu-dir", default=str(FMU_DIR))
    args = parser.parse_args()
    paths = ensure_fmus(args.fmu_dir, "python")
    native_paths = ensure_fmus(args.fmu_dir, "native")
    native = {"controller": native_paths["controller"], "plant": native_paths["plant"]}
    fmi3_paths = ensure_fmus(args.fmu_dir, "native", fmi=3)
    native3 = {"controller": fmi3_paths["controller"], "plant": fmi3_paths["plant"]}
    sc = scenario.load("paper-circle")
    fmus = {"controller": paths["controller"], "plant": paths["plant"]}
    lc = sc.replace(stop_time=args.libcosim_stop)
    loop = best_of(args.repeat, lambda: inprocess.run(sc, on_row=_drop), sc.steps)
    cosim = best_of(args.repeat, lambda: master.run(sc, fmus=fmus, on_row=_drop), sc.steps)
    libcosim = best_of(args.repeat, lambda: libcosim_engine.run(lc, paths["ssp"], on_row=_drop), lc.steps)
    native_libcosim = best_of(args.repeat, lambda: libcosim_engine.run(lc, native_paths["ssp"], on_row=_drop), lc.steps)
    with tempfile.TemporaryDirectory() as tmp:
        no_op = build_no_op_fmus(tmp)
        floor = best_of(args.repeat, lambda: master.simulate(no_op, sc.stop_time, step=sc.step,
                                                              order=("plant", "controller")), sc.steps)
        native_cosim = best_of(args.repeat, lambda: master.run(sc, fmus=native, on_row=_drop), sc.steps)
        native3_cosim = best_of(args.repeat, lambda: master.run(sc, fmus=native3, on_row=_drop), sc.steps)
        native_no_op = build_no_op_native_fmus(tmp)
        native_floor = best_of(args.repeat, lambda: master.run(sc, fmus=native_no_op, on_row=_drop), sc.steps)
        native_steps = lambda: master.simulate(native_no_op, sc.stop_time, step=sc.step, order=("plant", "controller"))
        native_bare = best_of(args.repeat, native_steps, sc.steps)
    us = 1e6
    print(f"paper-circle at {sc.step * 1e3:g} ms, recording every {sc.record_interval * 1e3:g} ms, "
          f"best of {args.repeat} (libcosim over {lc.stop_time:g} s); load average (1 min) {os.getloadavg()[0]:.2f} "
          f"on {os.cpu_count()} CPUs")
    print(f"{'engine':40s} {'us/step':>9s} {'real-time factor':>17s} {'CPU us/step':>12s} {'CPU RTF':>8s}")
    for label, cost in (("in process (no FMU)", loop), ("fmpy master, 2 pythonfmu FMUs", cosim),
                        ("fmpy master, 2 native FMUs", native_cosim), ("fmpy master, 2 native FMI 3.0 FMUs", native3_cosim),
                        ("libcosim, 2 pythonfmu FMUs", libcosim),
                        ("libcosim, 2 native FMUs", native_libcosim),
                        ("master, 2 no-op pythonfmu FMUs", floor),
                        ("master, 2 no-op native FMUs, recording", native_floor),
                        ("master, 2 no-op native FMUs, no recording", native_bare)):
        print(f"{label:40s} {cost[0] * us:9.2f} {sc.step / cost[0]:17.1f} {cost[1] * us:12.2f} {sc.step / cost[1]:8.1f}")
    wall = {name: value[0] for name, value in (("loop", loop), ("cosim", cosim), ("libcosim", libcosim),
                                               ("floor", floor))}
    cpu = {name: value[1] for name, value in (("native_cosim", native_cosim), ("native_floor", native_floor),
                                              ("cosim", cosim), ("loop", loop))}
    loop, cosim, libcosim, floor = wall["loop"], wall["cosim"], wall["libcosim"], wall["floor"]
    print(f"native FMI 3.0 / FMI 2.0 through the master: {native3_cosim[0] / native_cosim[0]:.3f} (wall), "
          f"{native3_cosim[1] / native_cosim[1]:.3f} (CPU) (goal <= 1.10)")
    native_cosim, native_libcosim, native_floor = native_cosim[0], native_libcosim[0], native_floor[0]
    print(f"FMI overhead of the master (pythonfmu): {(cosim - loop) * us:.2f} us/step (goal <= 10)")
    print(f"master real-time factor {sc.step / cosim:.1f} (goal >= 50); "
          f"libcosim / master = {libcosim / cosim:.1f}x (goal >= 3)")
    print(f"pythonfmu floor (bridge + master loop): {floor * us:.2f} us/step; in-process + floor = "
          f"{(loop + floor) * us:.2f}; remainder (the adapters' Python, and whatever else differs from "
          f"the no-op FMUs): {(cosim - loop - floor) * us:.2f} us/step")
    print(f"native: libcosim with the native SSP {native_libcosim * us:.2f} us/step, {libcosim / native_libcosim:.1f}x "
          f"faster than with the pythonfmu SSP")
    print(f"native: real-time factor {sc.step / native_cosim:.1f} (goal >= 200, stretch 400), "
          f"{cosim / native_cosim:.1f}x the pythonfmu FMUs (goal >= 5), {loop / native_cosim:.2f}x the in-process "
          f"loop (goal > 1); the master's own loop with no-op native FMUs costs {native_floor * us:.2f} us/step "
          f"(RTF {sc.step / native_floor:.0f}): the native FMUs' work is {(native_cosim - native_floor) * us:.2f} us/step")
    print(f"native by CPU time: real-time factor {sc.step / cpu['native_cosim']:.1f}, "
          f"{cpu['cosim'] / cpu['native_cosim']:.1f}x the pythonfmu FMUs, {cpu['loop'] / cpu['native_cosim']:.2f}x the "
          f"in-process loop; master floor {cpu['native_floor'] * us:.2f} us/step (RTF {sc.step / cpu['native_floor']:.0f})")


if __name__ == "__main__":
    main()
