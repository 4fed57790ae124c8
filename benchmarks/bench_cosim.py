"""Cost per step of paper-circle: in process, through the FMUs with the fmpy master, and with libcosim.

Run: python benchmarks/bench_cosim.py [--repeat N] [--libcosim-stop S] [--fmu-dir DIR]

All three run in this one process, one after the other, at the scenario's 1 ms step, recording
every 10 ms into a row sink that drops the rows (the CSV writer is timed by ``wmr-cosim run``).
The minimum over repeats is reported, because this 2-core machine is shared and noisy. The FMI
overhead is the master's cost per step minus the in-process runner's. libcosim runs the same
FMU pair from WMRSystem.ssp; at about 0.3 ms per step it is timed over a shorter run
(``--libcosim-stop``), which does not change a cost per step.
Goals (issue 4): real-time factor >= 50, overhead <= 10 us/step, master >= 3x faster than libcosim.
"""

import argparse

from cosim import inprocess, libcosim_engine, master, scenario
from cosim.run_command import FMU_DIR, ensure_fmus


def _drop(t, values):
    pass


def best_of(repeat, function):
    return min(function() for _ in range(repeat))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--libcosim-stop", type=float, default=10.0, help="stop time of the libcosim run (s)")
    parser.add_argument("--fmu-dir", default=str(FMU_DIR))
    args = parser.parse_args()
    paths = ensure_fmus(args.fmu_dir)
    sc = scenario.load("paper-circle")
    fmus = {"controller": paths["controller"], "plant": paths["plant"]}
    lc = sc.replace(stop_time=args.libcosim_stop)
    loop = best_of(args.repeat, lambda: inprocess.run(sc, on_row=_drop)) / sc.steps
    cosim = best_of(args.repeat, lambda: master.run(sc, fmus=fmus, on_row=_drop)) / sc.steps
    libcosim = best_of(args.repeat, lambda: libcosim_engine.run(lc, paths["ssp"], on_row=_drop)) / lc.steps
    us = 1e6
    print(f"paper-circle at {sc.step * 1e3:g} ms, recording every {sc.record_interval * 1e3:g} ms, "
          f"best of {args.repeat} (libcosim over {lc.stop_time:g} s)")
    print(f"{'engine':24s} {'us/step':>9s} {'real-time factor':>17s}")
    for label, cost in (("in process (no FMU)", loop), ("fmpy master, 2 FMUs", cosim), ("libcosim, 2 FMUs", libcosim)):
        print(f"{label:24s} {cost * us:9.2f} {sc.step / cost:17.1f}")
    print(f"FMI overhead of the master: {(cosim - loop) * us:.2f} us/step (goal <= 10)")
    print(f"master real-time factor {sc.step / cosim:.1f} (goal >= 50); "
          f"libcosim / master = {libcosim / cosim:.1f}x (goal >= 3)")


if __name__ == "__main__":
    main()
