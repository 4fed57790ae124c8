"""The controller on a real robot: each effect alone, all of them together, random starts, both laws.

Run: python benchmarks/bench_real_robot.py [--engine fmu|inprocess] [--fmu-dir DIR] [--stop S] [--workers N]

Every row is paper-circle's reference (40 s at 1 ms) with the controller's defaults for the law (what a user
who drops the FMU in gets: `law = "damped"` is the default law, `law = "paper"` the paper's with its gains), on
a plant that is ideal but for the row's effects, from the paper's start unless the row says otherwise. The
FMU engine runs the native FMI 2.0 FMUs by this project's master; inprocess the libraries. Errors are the
robot's, from its true pose (cosim/records/metrics.py): the late position error (t >= 30 s) and the time from
which the robot stays within 1 cm of the path; "saturated" is the fraction of samples whose command exceeds
the torque limit; "lost" how many episodes the controller's monitor reported (tracking.lost) and from when.
The random starts are drawn (seeded) in a 6 m box around the circle's centre, headings anywhere. Prints the
load average beside the tables.
"""

import argparse
import math
import os
import random
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from tqdm import tqdm

from wmr_ismc.cosim.config import scenario as scenarios
from wmr_ismc.cosim.engine import inprocess, master
from wmr_ismc.cosim.engine.runners import FMU_DIR, ensure_fmus
from wmr_ismc.cosim.records import metrics
from wmr_ismc.plant.parameters import DEFAULTS

REAL_ROBOT = {k: v for k, v in scenarios.load("real-robot").plant.items()
              if v != DEFAULTS[k] and not k.startswith("initial.")}
EFFECTS = {
    "ideal plant": {},
    "encoders, 1024 counts/rev": {"sensor.counts_per_rev": 1024},
    "speed noise 0.01 m/s, 0.05 rad/s": {"noise.v": 0.01, "noise.w": 0.05},
    "actuator lag 50 ms": {"actuator.time_constant": 0.05},
    "geometry: r +5 %, b -5 %, 65536 counts/rev": {"robot.wheel_radius": 0.0525, "robot.half_track": 0.1425,
                                                   "sensor.counts_per_rev": 65536},
    "Coulomb 0.1 N m + viscous 0.01": {"robot.coulomb_friction": 0.1, "robot.wheel_friction": 0.01},
    "pose noise 1 mm, 0.005 rad, 1 step late": {"noise.x": 0.001, "noise.y": 0.001, "noise.theta": 0.005,
                                               "delay.steps": 1},
    "mass and inertia +50 %": {"robot.mass": 15.0, "robot.inertia": 11.826},
    "all moderate together (real-robot)": REAL_ROBOT,
    "gyro noise 1 rad/s (hopeless)": {"noise.w": 1.0},
}
LAWS = ("damped", "paper")


def random_starts(count, seed=7, half_box=3.0):
    rng = random.Random(seed)
    return [(rng.uniform(-half_box, half_box), rng.uniform(-half_box, half_box), rng.uniform(-math.pi, math.pi))
            for _ in range(count)]


def case(task):
    """The summary of one run: (law, plant overrides, stop time, engine, FMU paths)."""
    law, plant, stop, engine, fmus = task
    sc = scenarios.make("bench", "", stop, 0.001, 0.01, controller={"law": law}, plant=plant)
    rows = []

    def keep(t, values):
        rows.append((t, *values))
    if engine == "fmu":
        master.run(sc, fmus=fmus, on_row=keep)
    else:
        inprocess.run(sc, on_row=keep)
    data = np.rec.fromarrays(np.array(rows, dtype=float).T, names=("time",) + inprocess.RECORDED)
    return metrics.summarize(data, sc.plant["limit.tau_max"])


def cells(s):
    settle = "never" if not np.isfinite(s["settle_time_1cm_s"]) else f"{s['settle_time_1cm_s']:.2f}"
    late = s["pos_err_late_max_m"]
    late = f"{1e3 * late:.3g} mm" if late < 0.1 else f"{late:.3g} m"
    lost = s.get("tracking_lost_episodes", 0)
    lost = f"{lost} (from {s['tracking_lost_first_s']:.1f} s)" if lost else "0"
    return f"{late} | {settle} | {s['saturated_time_fraction']:.3f} | {lost}"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--engine", choices=("fmu", "inprocess"), default="fmu")
    parser.add_argument("--fmu-dir", default=FMU_DIR)
    parser.add_argument("--stop", type=float, default=40.0)
    parser.add_argument("--starts", type=int, default=6)
    parser.add_argument("--workers", type=int, default=os.cpu_count())
    args = parser.parse_args()
    fmus = None
    if args.engine == "fmu":
        paths = ensure_fmus(args.fmu_dir, "native")
        fmus = {key: paths[key] for key in ("controller", "plant")}
    starts = random_starts(args.starts)
    rows = [(label, plant) for label, plant in EFFECTS.items()]
    rows += [(f"real-robot from ({x:.2f}, {y:.2f}, {theta:.2f})",
              {**REAL_ROBOT, "initial.x": x, "initial.y": y, "initial.theta": theta}) for x, y, theta in starts]
    tasks = [(law, plant, args.stop, args.engine, fmus) for _, plant in rows for law in LAWS]
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(tqdm(pool.map(case, tasks), total=len(tasks), desc="runs", leave=False))
    late_from = 0.75 * args.stop
    print("| plant | " + " | ".join(f"{law}: late error (t >= {late_from:g} s) | within 1 cm from (s) | saturated | "
                                    "lost" for law in LAWS) + " |")
    print("|---|" + "---|---|---|---|" * len(LAWS))
    for k, (label, _) in enumerate(rows):
        print(f"| {label} | " + " | ".join(cells(results[len(LAWS) * k + j]) for j in range(len(LAWS))) + " |")
    print(f"engine {args.engine}; load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
