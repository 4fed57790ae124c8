"""The least time any controller needs from a start to the reference under the torque limit: a yardstick.

Run: nice -n 10 python benchmarks/least_time.py [--scenario paper-circle] [--start X Y THETA]
     [--target band|state] [--low 3] [--high 10] [--bisections 6] [--seeds 5] [--knots 20]
     [--tau-scale 1] [--v-max V] [--no-disturbance]

Free wheel torques (piecewise constant on --knots intervals), the plant itself with its disturbances, the
scenario's limit.tau_max (times --tau-scale) and |v| <= limit.v_max (or --v-max): the shortest T after which
the robot can stay within 1 cm of the reference for 3 s (``band``), or be on it with its speed (``state``),
by SLSQP and bisection (cosim/tune/least_time.py). Prints each bisection and the bracket: at most the upper
end (a trajectory was found), and no trajectory found below the lower end. Slow: minutes per bracket.
Measured with it: docs/derivation.md section 11, "8 s on paper-circle", point 4.
"""

import argparse
import time

from wmr_ismc.cosim.config import scenario
from wmr_ismc.cosim.tune.least_time import Problem, least_time


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scenario", default="paper-circle")
    parser.add_argument("--start", type=float, nargs=3, metavar=("X", "Y", "THETA"), help="default: the scenario's")
    parser.add_argument("--target", choices=("band", "state"), default="band")
    parser.add_argument("--low", type=float, default=3.0, help="s: the bracket to bisect")
    parser.add_argument("--high", type=float, default=10.0, help="s")
    parser.add_argument("--bisections", type=int, default=6)
    parser.add_argument("--seeds", type=int, default=5, help="random starts of SLSQP before a time counts as not met")
    parser.add_argument("--knots", type=int, default=20, help="torque intervals over [0, T]")
    parser.add_argument("--tau-scale", type=float, default=1.0, help="of the scenario's limit.tau_max")
    parser.add_argument("--v-max", type=float, help="m/s; default: the controller's limit.v_max")
    parser.add_argument("--no-disturbance", action="store_true", help="the plant without the paper's disturbances")
    args = parser.parse_args()
    if not 0.0 < args.low < args.high:
        parser.error(f"--low and --high must bracket the least time: 0 < low < high, got {args.low:g}, {args.high:g}")
    sc = scenario.load(args.scenario)
    plant = {"limit.tau_max": args.tau_scale * sc.plant["limit.tau_max"]}
    if args.start:
        plant.update(zip(("initial.x", "initial.y", "initial.theta"), args.start))
    if args.no_disturbance:
        plant.update({"disturbance.torque_scale": 0.0, "disturbance.force_scale": 0.0})
    sc = sc.replace(plant=plant)
    problem = Problem(sc, args.target, knots=args.knots, v_max=args.v_max)
    start = time.time()
    bracket = least_time(problem, args.low, args.high, args.bisections, args.seeds,
                         log=lambda line: print(line, flush=True))
    print(f"{args.scenario}, start ({sc.plant['initial.x']:g}, {sc.plant['initial.y']:g}, "
          f"{sc.plant['initial.theta']:g}), |tau| <= {sc.plant['limit.tau_max']:g} N m, |v| <= {problem.v_max:g} m/s, "
          f"target {args.target}: least time in ({bracket.low:.3f}, {bracket.high:.3f}] s "
          f"({time.time() - start:.0f} s wall)")


if __name__ == "__main__":
    main()
