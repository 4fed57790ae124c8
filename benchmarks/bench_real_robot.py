"""The default controller on a real robot: each effect of the real-robot scenario alone, then all of them.

Run: python benchmarks/bench_real_robot.py [--fmu-dir DIR] [--stop S]

Every row is the real-robot scenario's run (paper-circle's reference from the paper's start, the default law
with the controller FMU's defaults, 40 s at 1 ms) through the native FMI 2.0 FMUs by the master, on a plant
that is ideal but for the row's effects. Errors are the robot's, from its true pose (cosim/records/metrics.py):
the late position error (t >= 30 s), the time from which the robot stays within 1 cm of the path, and the
largest true speed; "saturated" is the fraction of samples whose command exceeds the torque limit. The last
rows are the colleague's speed noise of 0.01 m/s and 0.05 rad/s per sample, not part of real-robot, and the
real-robot scenario itself. Prints the load average beside the table.
"""

import argparse
import os

import numpy as np

from wmr_ismc.cosim.config import scenario as scenarios
from wmr_ismc.cosim.engine import inprocess, master
from wmr_ismc.cosim.engine.runners import FMU_DIR, ensure_fmus
from wmr_ismc.cosim.records import metrics
from wmr_ismc.plant.parameters import DEFAULTS

REAL_ROBOT = {k: v for k, v in scenarios.load("real-robot").plant.items() if v != DEFAULTS[k]}
VARIANTS = {
    "ideal plant": {},
    "encoders, 1024 counts/rev": {"sensor.counts_per_rev": 1024},
    "wheel radius +5 %, half track -5 %": {"robot.wheel_radius": 0.0525, "robot.half_track": 0.1425},
    "pose noise 1 mm, 0.005 rad": {"noise.x": 0.001, "noise.y": 0.001, "noise.theta": 0.005},
    "delay 1 step": {"delay.steps": 1},
    "actuator lag 20 ms": {"actuator.time_constant": 0.02},
    "Coulomb 0.1 N m + viscous 0.01": {"robot.coulomb_friction": 0.1, "robot.wheel_friction": 0.01},
    "mass and inertia +50 %": {"robot.mass": 15.0, "robot.inertia": 11.826},
    "speed noise 0.01 m/s, 0.05 rad/s": {"noise.v": 0.01, "noise.w": 0.05},
    "real-robot (all of the above but speed noise)": REAL_ROBOT,
}


def summary(plant, fmus, stop):
    sc = scenarios.make("bench", "", stop, 0.001, 0.01, plant=plant)
    rows = []
    master.run(sc, fmus=fmus, on_row=lambda t, values: rows.append((t, *values)))
    data = np.rec.fromarrays(np.array(rows, dtype=float).T, names=("time",) + inprocess.RECORDED)
    return metrics.summarize(data, sc.plant["limit.tau_max"])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmu-dir", default=FMU_DIR)
    parser.add_argument("--stop", type=float, default=40.0)
    args = parser.parse_args()
    paths = ensure_fmus(args.fmu_dir, "native")
    fmus = {key: paths[key] for key in ("controller", "plant")}
    print(f"| plant | late position error, t >= {0.75 * args.stop:g} s (mm) | within 1 cm from (s) | "
          "saturated | max true v (m/s) |")
    print("|---|---|---|---|---|")
    for label, plant in VARIANTS.items():
        s = summary(plant, fmus, args.stop)
        settle = "never" if not np.isfinite(s["settle_time_1cm_s"]) else f"{s['settle_time_1cm_s']:.2f}"
        print(f"| {label} | {1e3 * s['pos_err_late_max_m']:.4g} | {settle} | {s['saturated_time_fraction']:.3f} | "
              f"{s['v_abs_max_mps']:.3f} |")
    print(f"load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
