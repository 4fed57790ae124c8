"""One smooth path written as CSV twelve ways: does the reference depend on how it was sampled?

The path x = 0.4 t + 0.5 sin 0.3t, y = sin 0.15t + 0.3 sin(0.4t + 1), 0 <= t <= 60 s
(0.4-0.7 m/s), sampled at 10 Hz, 100 Hz and 1 kHz and written with full precision, 6 decimals,
3 decimals, and full precision plus 1 mm Gaussian noise. For each variant this prints:

- the agreement of the fitted reference with the exact path away from the ends
  (t in [END_MARGIN, 60 - END_MARGIN]): max |v_fit / v_exact - 1| and
  max |w_d'_fit - w_d'_exact| / max |w_d'_exact| (w_d' crosses zero, so relative to its peak),
  and the same w_d' figure over the whole run;
- whether condition (25) holds with the scenario's gains and the smallest margin;
- a 60 s co-simulation through the FMUs (fmpy master, 1 ms) from a start 0.36 m and 0.3 rad off
  the path: settle time within 1 cm, the largest position error in the last quarter (t >= 45 s),
  max |tau applied|.

Usage: ``python benchmarks/bench_csv_paths.py [--engine fmpy|inprocess] [--time-scale S] [--k1 K1 ...]``.
Writes the CSV files and results under results/bench_csv_paths/.
"""

import argparse
import math
from pathlib import Path

import numpy as np

from wmr_ismc.controller import check, trajectories
from wmr_ismc.controller.trajectories import unicycle_reference
from wmr_ismc.cosim.config import scenario
from wmr_ismc.cosim.engine import inprocess
from wmr_ismc.cosim.records import csv_file as results
from wmr_ismc.cosim.records import metrics

OUT = Path("results/bench_csv_paths")
RATES = (10, 100, 1000)
WRITINGS = ("full", "6 decimals", "3 decimals", "1 mm noise")
END_MARGIN = 5.0  # s: the ends of a least-squares fit see samples on one side only
STOP = 60.0


def exact_derivatives(t):
    """(x, y, x', y', x'', y'', x''', y''') of the path, by hand."""
    return (0.4 * t + 0.5 * math.sin(0.3 * t), math.sin(0.15 * t) + 0.3 * math.sin(0.4 * t + 1.0),
            0.4 + 0.15 * math.cos(0.3 * t), 0.15 * math.cos(0.15 * t) + 0.12 * math.cos(0.4 * t + 1.0),
            -0.045 * math.sin(0.3 * t), -0.0225 * math.sin(0.15 * t) - 0.048 * math.sin(0.4 * t + 1.0),
            -0.0135 * math.cos(0.3 * t), -0.003375 * math.cos(0.15 * t) - 0.0192 * math.cos(0.4 * t + 1.0))


def exact_reference(t):
    x, y, dx, dy, ddx, ddy, dddx, dddy = exact_derivatives(t)
    return unicycle_reference(x, y, dx, dy, ddx, ddy, dddx, dddy)


def write_variant(path, rate, writing, rng):
    """Write the path sampled at ``rate`` Hz as ``writing``; returns the path."""
    ts = np.arange(round(STOP * rate) + 1) / rate
    xy = np.array([exact_derivatives(t)[:2] for t in ts])
    if writing == "1 mm noise":
        xy = xy + rng.normal(0.0, 1e-3, xy.shape)
    fmt = {"6 decimals": "%.6f", "3 decimals": "%.3f"}.get(writing, "%.17g")
    np.savetxt(path, np.column_stack([ts, xy]), delimiter=",", fmt=["%.17g", fmt, fmt], header="t,x,y", comments="")
    return path


def agreement(trajectory):
    """(velocity, w_d' interior, w_d' whole run) agreement with the exact path."""
    tt = np.linspace(0.0, STOP, 6001)
    fit = np.array([trajectory.sample(t) for t in tt])
    exact = np.array([exact_reference(t) for t in tt])
    inner = (tt >= END_MARGIN) & (tt <= STOP - END_MARGIN)
    velocity = np.max(np.abs(fit[inner, 3] / exact[inner, 3] - 1.0))
    peak = np.max(np.abs(exact[:, 6]))
    return (velocity, np.max(np.abs(fit[inner, 6] - exact[inner, 6])) / peak,
            np.max(np.abs(fit[:, 6] - exact[:, 6])) / peak)


def scenario_for(csv_path, gains, time_scale):
    controller = {"law": "paper",  # the law the default gains (k1 4, k2 10/3, k3 1.4) were chosen for
                  "trajectory.kind": "csv", "trajectory.file": str(csv_path.resolve()),
                  "trajectory.fit_time_scale": time_scale, **{f"paper.{k}": v for k, v in gains.items()}}
    x0, y0, dx, dy = exact_derivatives(0.0)[:4]
    plant = {"initial.x": x0 - 0.3, "initial.y": y0 + 0.2, "initial.theta": math.atan2(dy, dx) - 0.3}
    return scenario.make(csv_path.stem, "CSV path variant", STOP, 0.001, 0.01, controller, plant)


def runner(engine):
    if engine == "inprocess":
        return inprocess.run
    from wmr_ismc.cosim.engine import master
    from wmr_ismc.fmu_src.build import build
    paths = build(OUT / "fmus")
    fmus = {"controller": paths["controller"], "plant": paths["plant"]}
    return lambda sc, on_row: master.run(sc, fmus=fmus, on_row=on_row)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--engine", choices=("fmpy", "inprocess"), default="fmpy")
    parser.add_argument("--time-scale", type=float, default=2.0)
    parser.add_argument("--k1", type=float, default=4.0)
    parser.add_argument("--k2", type=float, default=10.0 / 3.0)
    parser.add_argument("--k3", type=float, default=1.4)
    parser.add_argument("--seed", type=int, default=12)
    args = parser.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(args.seed)
    run = runner(args.engine)
    gains = {"k1": args.k1, "k2": args.k2, "k3": args.k3}
    print(f"engine {args.engine}, fit_time_scale {args.time_scale} s, gains {gains}, "
          f"agreement over [{END_MARGIN}, {STOP - END_MARGIN}] s\n")
    print("| samples | written | v agreement | w_d' agreement (whole run) | (25) smallest margin | settle 1 cm (s) "
          "| late error, t >= 45 s (mm) | max abs tau (N m) |")
    print("|---|---|---|---|---|---|---|---|")
    for rate in RATES:
        for writing in WRITINGS:
            path = write_variant(OUT / f"path-{rate}Hz-{writing.replace(' ', '-')}.csv", rate, writing, rng)
            sc = scenario_for(path, gains, args.time_scale)
            v_agree, wd_agree, wd_all = agreement(trajectories.from_parameters(sc.controller))
            rows = [c for c in check.conditions(sc.controller, sc.stop_time) if c.label.startswith("(25")]
            worst = min(rows, key=check.margin)
            passed = "pass" if check.margin(worst) >= 0 else "FAIL"
            with results.CsvWriter(OUT / f"{path.stem}-results.csv", inprocess.RECORDED) as writer:
                run(sc, on_row=writer.write)
            data = results.read(OUT / f"{path.stem}-results.csv")
            summary = metrics.summarize(data, sc.plant["limit.tau_max"])
            print(f"| {rate} Hz | {writing} | {100 * v_agree:.3f} % | {100 * wd_agree:.2f} % ({100 * wd_all:.1f} %) "
                  f"| {passed} {worst.label} {check.margin(worst):.3g} | {summary['settle_time_1cm_s']:.2f} "
                  f"| {1e3 * summary['pos_err_late_max_m']:.2f} | {summary['tau_applied_abs_max_Nm']:.3f} |", flush=True)


if __name__ == "__main__":
    main()
