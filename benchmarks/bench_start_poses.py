"""Region of attraction under the 0.7 N m torque limit: the grid of 200 start poses.

Run: python benchmarks/bench_start_poses.py [--law damped|paper] [--gains scenario|chosen]
     [--engine inprocess|fmu] [--scenario NAME] [--stop S] [--settled-by S] [--mass-scale F --inertia-scale F]
     [--random N --seed S --box B] [--xy X...] [--join-max S] [--lead-max S]

Start positions x0, y0 in {-3, -1.5, 0, 1.5, 3} m and headings every 45 degrees (200 cases) on
``paper-circle`` lengthened to 60 s (``--scenario`` for another reference; ``--random N`` draws N
starts uniformly in a box, x0, y0 in [-B, B] m (``--box``, default 3), heading in [-pi, pi), from
``--seed``). ``--law`` runs that law with the gains the scenario gives it (``--gains scenario``: its
own table, e.g. paper-circle's tuned damped gains, or the closed-form choice where it sets none) or
with the closed-form choice for the reference (``--gains chosen``: what a scenario without gains
runs). A case is settled when the position error is below 1 cm for every recorded t >= 30 s
(``--settled-by``); settle time is the time after the last sample at or above 1 cm.
``--join-max`` sets the damped law's planned join bound ``start.join_max`` and ``--lead-max`` its start-up lead
bound ``start.lead_max`` (0: off; default the parameter table's). ``--engine inprocess`` runs the library loop
on 2 processes; ``--engine fmu`` runs the same cases as
a sweep through the FMUs on the embedded Dask cluster (2 workers), the ``wmr-cosim sweep`` machinery.
Prints settled count, median and worst settle time, largest |tau applied| and |v|, wall time.

The floors from any start (median <= 12 s, worst <= 20 s), as measured in docs/derivation.md (section 8's table):

    python benchmarks/bench_start_poses.py --law damped        # the 200 starts, paper-circle's damped gains
    python benchmarks/bench_start_poses.py --scenario figure-eight --random 40 --box 3.5 --stop 60 --settled-by 40
    python benchmarks/bench_start_poses.py --scenario line --random 40 --box 3.5 --stop 60 --settled-by 40

The last two are "from any start with the gains `tune` gives them": 40 starts drawn from seed 10 in
the 7 m box around the origin, each settled when within 1 cm for every t >= 40 s of a 60 s run, with
the scenario's gains (on figure-eight and line those `tune` chose for the law with its planned join).
"""

import argparse
import math
import multiprocessing
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from wmr_ismc.controller.parameters import DEFAULTS, LAW_GAINS
from wmr_ismc.cosim.config import reference, scenario
from wmr_ismc.cosim.engine import inprocess
from wmr_ismc.cosim.records import metrics

XY = (-3.0, -1.5, 0.0, 1.5, 3.0)
HEADINGS = tuple(k * math.pi / 4 for k in range(-3, 5))
LAWS = ("damped", "paper")


def starts(args):
    """(x0, y0, theta0) of every case."""
    if args.random:
        rng = np.random.default_rng(args.seed)
        box = args.box
        return [tuple(row) for row in np.column_stack([rng.uniform(-box, box, args.random),
                                                       rng.uniform(-box, box, args.random),
                                                       rng.uniform(-math.pi, math.pi, args.random)])]
    return [(x, y, th) for x in args.xy for y in args.xy for th in HEADINGS]


def base_scenario(args):
    plant = {}
    if args.mass_scale != 1.0:
        plant["robot.mass"] = args.mass_scale * DEFAULTS["model.mass"]
    if args.inertia_scale != 1.0:
        plant["robot.inertia"] = args.inertia_scale * DEFAULTS["model.inertia"]
    controller = {"law": args.law}
    for name, value in (("start.join_max", args.join_max), ("start.lead_max", args.lead_max)):
        if value is not None:
            controller[name] = value
    sc = scenario.load(args.scenario).replace(stop_time=args.stop, record_interval=0.01, controller=controller,
                                              plant=plant)
    if args.gains == "chosen":
        chosen = reference.chosen_gains(sc.controller, sc.stop_time, given=())
        sc = sc.replace(controller={name: chosen[name] for name in LAW_GAINS[args.law]})
    return sc


def run_inprocess(task):
    """Metrics of one case, computed from the rows recorded every 10 ms."""
    sc, (x0, y0, th0) = task
    sc = sc.replace(plant={"initial.x": x0, "initial.y": y0, "initial.theta": th0})
    rows = []
    inprocess.run(sc, on_row=lambda t, values: rows.append((t, *values)))
    data = np.rec.fromrecords(rows, names=("time",) + inprocess.RECORDED)
    summary = metrics.summarize(data, tau_max=sc.plant["limit.tau_max"])
    return summary["settle_time_1cm_s"], summary["tau_applied_abs_max_Nm"], summary["v_abs_max_mps"]


def run_fmu(sc, poses, folder):
    """The same cases as a sweep through the FMUs on 2 Dask workers; rows as (settle, tau, v)."""
    import csv

    from wmr_ismc.cosim import sweep
    from wmr_ismc.cosim.engine.runners import FMU_DIR, ensure_fmus

    ensure_fmus(FMU_DIR)
    spec = Path(folder) / "start-poses.toml"
    # one case per start: a list parameter over the case index would need a grid of the three; the
    # poses are a full grid unless --random, so write them as the three grid axes when they are
    xs, ys, ths = sorted({p[0] for p in poses}), sorted({p[1] for p in poses}), sorted({p[2] for p in poses})
    if len(xs) * len(ys) * len(ths) != len(poses):
        raise SystemExit("--engine fmu runs the grid only (not --random)")
    spec.write_text(f"""description = "start poses"
[parameters.x0]
targets = ["plant.initial.x"]
values = {xs}
[parameters.y0]
targets = ["plant.initial.y"]
values = {ys}
[parameters.theta0]
targets = ["plant.initial.theta"]
values = {[repr(t) for t in ths]}
[divergence]
pos_err_m = 1000.0
""".replace("'", ""))
    sweep.run(sc, str(spec), out=Path(folder) / "out", workers=2, fmu_dir=FMU_DIR, progress=False, report=False)
    with open(Path(folder) / "out" / "sweep.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    bad = [r for r in rows if r["status"] not in ("ok", "failed")]
    if bad:
        raise SystemExit(f"{len(bad)} cases did not finish: {bad[0]['status']} {bad[0]['error']}")
    return [(float(r["settle_time_1cm_s"] or "nan"), float(r["tau_applied_abs_max_Nm"]), float(r["v_abs_max_mps"]))
            for r in rows]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--law", choices=LAWS, default="damped")
    parser.add_argument("--gains", choices=("scenario", "chosen"), default="scenario")
    parser.add_argument("--settled-by", type=float, default=30.0, help="settled: within 1 cm from this time on (s)")
    parser.add_argument("--box", type=float, default=3.0, help="half-width of the box of --random starts (m)")
    parser.add_argument("--engine", choices=("inprocess", "fmu"), default="inprocess")
    parser.add_argument("--scenario", default="paper-circle")
    parser.add_argument("--stop", type=float, default=60.0)
    parser.add_argument("--mass-scale", type=float, default=1.0)
    parser.add_argument("--inertia-scale", type=float, default=1.0)
    parser.add_argument("--random", type=int, default=0, help="random starts instead of the grid")
    parser.add_argument("--xy", type=float, nargs="+", default=XY, help="grid positions x0 = y0 values (m)")
    parser.add_argument("--seed", type=int, default=10)
    parser.add_argument("--join-max", type=float, help="start.join_max of the damped law (s; 0: no planned join)")
    parser.add_argument("--lead-max", type=float, help="start.lead_max of the damped law (s; 0: no start-up lead)")
    args = parser.parse_args()
    sc, poses = base_scenario(args), starts(args)
    start = time.perf_counter()
    if args.engine == "inprocess":
        with multiprocessing.Pool(2) as pool:
            results = pool.map(run_inprocess, [(sc, pose) for pose in poses], chunksize=2)
    else:
        with tempfile.TemporaryDirectory(prefix="wmr-bench-start-poses-") as folder:
            results = run_fmu(sc, poses, folder)
    wall = time.perf_counter() - start
    settle = np.array([r[0] for r in results])
    settle_or_inf = np.where(np.isnan(settle), math.inf, settle)
    settled = settle_or_inf <= args.settled_by
    drawn = f"random in [-{args.box:g}, {args.box:g}] m, seed {args.seed}" if args.random else "grid"
    gains = {name: round(sc.controller[name], 4) for name in LAW_GAINS[args.law]}
    lead = (f", start.join_max {sc.controller['start.join_max']:g} s, "
            f"start.lead_max {sc.controller['start.lead_max']:g} s" if args.law == "damped" else "")
    print(f"{args.scenario}, {args.stop:g} s, law {args.law} ({args.gains}: {gains}{lead}), engine {args.engine}, "
          f"{len(poses)} starts ({drawn}), "
          f"mass x{args.mass_scale:g}, inertia x{args.inertia_scale:g}")
    print(f"settled (< 1 cm for all t >= {args.settled_by:g} s): {settled.sum()}/{len(poses)}; "
          f"settled by the end: {np.isfinite(settle_or_inf).sum()}/{len(poses)}")
    print(f"settle time: median {np.median(settle_or_inf):.2f} s, worst {settle_or_inf.max():.2f} s")
    print(f"max |tau applied| {max(r[1] for r in results):.4f} N m, max |v| {max(r[2] for r in results):.4f} m/s")
    own = run_inprocess((sc, (sc.plant["initial.x"], sc.plant["initial.y"], sc.plant["initial.theta"])))
    print(f"the scenario's own start ({sc.plant['initial.x']:g}, {sc.plant['initial.y']:g}, "
          f"{sc.plant['initial.theta']:.3f}), in process: settles at {own[0]:.2f} s")
    worst = np.argsort(-settle_or_inf)[:5]
    print("slowest starts (x0, y0, theta0 -> settle):",
          "; ".join(f"({poses[i][0]:g}, {poses[i][1]:g}, {poses[i][2]:.3f}) -> {settle_or_inf[i]:.2f} s"
                    for i in worst))
    print(f"wall time {wall:.1f} s, load average {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
