"""The largest sample period against the measured one: step sweeps of every built-in scenario.

Run: python benchmarks/bench_step_bound.py [--scenario NAME ...] [--law paper|damped] [--engine inprocess|fmu]
     [--resolution S] [--factors F ...]

For each scenario: the bound the controller computes at initialisation (controller/step_bound.py,
the same number the FMU reports as ``step.max`` and ``wmr-cosim analyze`` prints), runs at the
the scenario's own step and at the given factors of the bound, then a scan upwards from the bound in steps of ``--resolution`` (default
1 ms) until the first step whose run does not settle: the largest step that settles and the first
that does not are the measured limit. Settled: within 1 cm for every recorded t >= the last 25 % of
the run, and the run reached its stop time (a run the controller refuses as diverged, fmi2Discard
through the FMUs, counts as not settled, with its reason). The stop time is rounded down to a whole
number of steps; every step is recorded. ``--law damped`` runs the default law with its default
gains on the scenario's reference instead of the scenario's own law. ``--engine fmu`` runs the
native FMUs through the master (bit-identical to the in-process loop, checked in tests/native/test_native.py).
Prints one row per scenario with the load average.
"""

import argparse
import math
import os
import time

import numpy as np

from wmr_ismc.controller.parameters import DEFAULTS, LAW_GAINS
from wmr_ismc.controller.step_bound import largest_sample_period
from wmr_ismc.cosim.config import scenario as scenarios
from wmr_ismc.cosim.engine import inprocess
from wmr_ismc.cosim.engine.errors import RunError
from wmr_ismc.cosim.records import metrics

DAMPED = {"law": "damped", **{name: DEFAULTS[name] for name in LAW_GAINS["damped"]}}


def at_step(sc, h):
    """``sc`` at communication step h, every step recorded, the stop time rounded down to whole steps."""
    n = math.floor(sc.stop_time / h + 1e-9)
    return sc.replace(step=h, stop_time=n * h, record_interval=h)


def outcome(sc, runner):
    """(settled, late error in m or None, reason or '') of one run."""
    rows = []
    distance = metrics.reference_distance(inprocess.RECORDED)  # the robot's: from its true pose
    try:
        runner(sc, on_row=lambda t, values: rows.append((t, float(distance(np.array([values], dtype=float))[0]))))
    except RunError as error:
        return False, None, str(error).split("\n")[0][:160]
    data = np.array(rows)
    late = data[data[:, 0] >= 0.75 * sc.stop_time, 1].max()
    return bool(late < 0.01), float(late), ""


def sweep(sc, runner, factors, resolution):
    bound, label = largest_sample_period(sc.controller)
    at = {"own": outcome(sc, runner)}
    at.update({f: outcome(at_step(sc, f * bound), runner) for f in factors})
    h = bound
    last_ok, first_bad, reason = None, None, ""
    while h < 20 * bound:
        settled, _, why = outcome(at_step(sc, h), runner)
        if not settled:
            first_bad, reason = h, why
            break
        last_ok = h
        h = (math.floor(h / resolution) + 1) * resolution
    return bound, label, at, last_ok, first_bad, reason


def fmu_runner():
    from wmr_ismc.cosim.engine.runners import engine_runner
    return engine_runner("fmpy", "build/fmus", "gauss-seidel", "native")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scenario", nargs="*", default=scenarios.builtin_names())
    parser.add_argument("--law", choices=("scenario", "damped"), default="scenario")
    parser.add_argument("--engine", choices=("inprocess", "fmu"), default="inprocess")
    parser.add_argument("--resolution", type=float, default=0.001)
    parser.add_argument("--factors", type=float, nargs="*", default=(0.9, 1.0))
    args = parser.parse_args()
    if args.engine == "inprocess":
        runner = inprocess.run
    else:
        run = fmu_runner()
        runner = lambda sc, on_row: run(sc, on_row=on_row)  # noqa: E731
    print(f"load average before: {os.getloadavg()[0]:.2f}; engine {args.engine}; law {args.law}")
    head = " | ".join(["scenario's step"] + [f"{f:g}x bound" for f in args.factors])
    print(f"| scenario | law | bound (ms) | {head} | largest settled (ms) | first not settled (ms) | bound / measured | why |")
    print("|---|---|---|" + "---|" * (1 + len(args.factors)) + "---|---|---|---|")
    start = time.perf_counter()
    for name in args.scenario:
        sc = scenarios.load(name)
        if args.law == "damped":
            sc = sc.replace(controller=DAMPED)
        bound, label, at, last_ok, first_bad, reason = sweep(sc, runner, args.factors, args.resolution)
        cells = " | ".join(("settled" if ok else "NOT settled") + (f", {1e3 * late:.3g} mm" if late is not None else "")
                           for ok, late, _ in at.values())
        ratio = f"{bound / first_bad:.2f}" if first_bad else "n/a"
        print(f"| {name} | {sc.controller['law']} | {1e3 * bound:.2f} | {cells} | "
              f"{'n/a' if last_ok is None else f'{1e3 * last_ok:.1f}'} | "
              f"{'none below 20x' if first_bad is None else f'{1e3 * first_bad:.1f}'} | {ratio} | {reason} |", flush=True)
    print(f"wall {time.perf_counter() - start:.0f} s; load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
