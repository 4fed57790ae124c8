"""In-process cost per closed-loop step and real-time factor of paper-circle (recording off).

Run: python benchmarks/bench_inprocess.py [--repeat N]
The controller and plant are also timed alone in the same run, so their shares can be compared
side by side on this shared, noisy machine (the minimum over repeats is reported).
"""

import argparse
import time

from wmr_ismc.controller import make_controller
from wmr_ismc.cosim.engine import inprocess
from wmr_ismc.cosim.config import scenario
from wmr_ismc.plant import Robot


def best_of(repeat, function):
    return min(function() for _ in range(repeat))


def time_controller(sc, steps):
    ctrl, robot = make_controller(sc.controller), Robot(sc.plant)
    state, h = robot.state, sc.step
    start = time.perf_counter()
    for k in range(steps):
        ctrl.sample(k * h, *state, 0.0, 0.0)
    return time.perf_counter() - start


def time_plant(sc, steps):
    robot, h = Robot(sc.plant), sc.step
    start = time.perf_counter()
    for k in range(steps):
        robot.step(k * h, h, 0.1, 0.05)
    return time.perf_counter() - start


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    sc = scenario.load("paper-circle")
    steps = sc.steps
    loop = best_of(args.repeat, lambda: inprocess.run(sc))
    ctrl = best_of(args.repeat, lambda: time_controller(sc, steps))
    plant = best_of(args.repeat, lambda: time_plant(sc, steps))
    print(f"paper-circle, {sc.stop_time:g} s at {sc.step * 1e3:g} ms ({steps} steps), best of {args.repeat}")
    print(f"closed loop     {loop / steps * 1e6:7.2f} us/step   real-time factor {sc.stop_time / loop:7.1f}")
    print(f"controller only {ctrl / steps * 1e6:7.2f} us/sample ({ctrl / loop:.0%} of the loop)")
    print(f"plant only      {plant / steps * 1e6:7.2f} us/step   ({plant / loop:.0%} of the loop)")


if __name__ == "__main__":
    main()
