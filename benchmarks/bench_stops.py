"""References that stop: the fit through a stop, the rest-to-rest example, corners and noise at a stop.

The example (cosim/scenarios/rest-to-rest.csv, written by ``example_path`` below): at rest for 1 s,
an S-curve x = u, y = 0.4 sin 0.6u over u = 0..4.8 m, the speed u' rising to 0.4 m/s as a quintic
smoothstep over 2 s, cruising 10 s, falling over 2 s; a 5 s stop; 4 m of (u, 0.3 sin 0.5u) turned
``corner`` to the left of where leg 1 arrived (the shipped file: 90 degrees), in 12 s; at rest to
36 s. 10 Hz, 6 decimals. This prints, side by side in one run:

1. the fit: one least-squares spline through the samples (no stops found) against the parts
   fitted between the stops that trajectories.Sampled finds: the largest speed inside the stop
   and after the end, the fastest backwards motion along the path, |w_d| above 1 cm/s (the exact
   path's is at most 0.06 rad/s), for trajectory.fit_time_scale 1 s and 2 s;
2. the example with its own gains: through the FMUs of both runtimes (fmpy master) and in
   process: the position error in the second half of each moving part, the distance from the
   stop point and the speed at rest (17-20 s), the final pose error, max |tau applied|;
3. the corner at the stop 0, 45, 90, 135 and 180 degrees (in process);
4. 1 mm noise on every sample, trajectory.stop_radius 1 mm and 5 mm (in process): condition (25)
   with the example's gains, and the same figures, run with the override where (25) refuses.

Usage: ``python benchmarks/bench_stops.py [--write-example FILE]`` (writes the example CSV and stops).
"""

import argparse
import math
import os
import tempfile
from pathlib import Path

import numpy as np

from wmr_ismc.controller import bspline, check, trajectories
from wmr_ismc.cosim.config import scenario
from wmr_ismc.cosim.engine import inprocess, master
from wmr_ismc.fmu_src.build import build

SHIPPED = Path(scenario.__file__).resolve().parent.parent / "scenarios" / "rest-to-rest.csv"
NAMES = ("time",) + inprocess.RECORDED


def along(t, t0, ramp, cruise, speed):
    """Distance along a leg at time t: the speed rises to ``speed`` as a quintic smoothstep over ``ramp``."""
    s = np.asarray(t, float) - t0

    def up(s):
        u = np.clip(s / ramp, 0.0, 1.0)
        return np.where(s <= 0.0, 0.0, np.where(s < ramp, ramp * u ** 4 * (2.5 - 3.0 * u + u * u), s - 0.5 * ramp))
    return speed * (up(s) - up(s - ramp - cruise))


def example_path(t, corner=math.pi / 2):
    """(x, y) of the example at times t, leg 2 leaving ``corner`` to the left of where leg 1 arrived."""
    u1 = along(t, 1.0, 2.0, 10.0, 0.4)
    end = 4.8
    px, py = end, 0.4 * math.sin(0.6 * end)
    psi = math.atan2(0.24 * math.cos(0.6 * end), 1.0) + corner
    u2 = along(t, 20.0, 2.0, 8.0, 0.4)
    a, b = u2, 0.3 * np.sin(0.5 * u2)
    second = np.asarray(t) >= 20.0
    return (np.where(second, px + math.cos(psi) * a - math.sin(psi) * b, u1),
            np.where(second, py + math.sin(psi) * a + math.cos(psi) * b, 0.4 * np.sin(0.6 * u1)))


def write_example(path, corner=math.pi / 2, noise=0.0, seed=1):
    ts = np.arange(361) / 10.0
    x, y = example_path(ts, corner)
    rng = np.random.default_rng(seed)
    x, y = x + noise * rng.standard_normal(ts.size), y + noise * rng.standard_normal(ts.size)
    Path(path).write_text("t,x,y\n" + "".join(f"{a:.1f},{b:.6f},{c:.6f}\n" for a, b, c in zip(ts, x, y)))
    return path


def fit_figures(sample, t):
    """Speed inside the stop and after the end, fastest backwards motion along the exact path where it moves,
    |w_d| where faster than 1 cm/s."""
    ref = np.array([sample(s) for s in t])
    ex, ey = example_path(t)
    exact = np.gradient(np.stack([ex, ey]), t, axis=1)
    fitted = np.gradient(ref[:, :2].T, t, axis=1)
    moves = np.hypot(*exact) > 0.0
    along_path = (fitted * exact)[:, moves].sum(axis=0) / np.hypot(*exact)[moves]
    faster = ref[:, 3] >= trajectories.STOPPED_SPEED
    return (ref[(t > 15.5) & (t < 19.5), 3].max(), ref[t > 32.5, 3].max(), max(0.0, -along_path.min()),
            np.abs(ref[faster, 4]).max())


def one_fit(ts, xs, ys, time_scale):
    """sample(t) of one least-squares spline through all the samples (what Sampled did before it found stops)."""
    t0, h, (px, py) = bspline.fit(list(ts), [list(xs), list(ys)], time_scale)

    def sample(s):
        x, y = bspline.evaluate(px, t0, h, s), bspline.evaluate(py, t0, h, s)
        return trajectories.unicycle_reference(x[0], y[0], x[1], y[1], x[2], y[2], x[3], y[3], heading=0.0)
    return sample


def measures(rows):
    d = {n: rows[:, i] for i, n in enumerate(NAMES)}
    t, error = d["time"], np.hypot(d["error.x"], d["error.y"])
    rest = (t >= 17.0) & (t <= 20.0)
    stop = (4.8, 0.4 * math.sin(0.6 * 4.8))
    return (error[(t >= 8.0) & (t <= 15.0)].max(), error[(t >= 26.0) & (t <= 32.0)].max(),
            np.hypot(d["pose.x"][rest] - stop[0], d["pose.y"][rest] - stop[1]).max(), np.abs(d["velocity.v"][rest]).max(),
            error[-1], abs(d["error.theta"][-1]),
            np.abs(np.stack([d["tau_applied.right"], d["tau_applied.left"]])).max())


def run(sc, fmus=None):
    rows = []
    if fmus is None:
        inprocess.run(sc, on_row=lambda t, v: rows.append((t, *v)))
    else:
        master.run(sc, fmus={k: fmus[k] for k in ("controller", "plant")}, on_row=lambda t, v: rows.append((t, *v)))
    return np.array(rows)


HEADER = ("| run | late leg 1 | late leg 2 | at rest from the stop point | speed at rest | final position | "
          "final heading | max \\|tau applied\\| |\n|---|---|---|---|---|---|---|---|")


def row(name, m):
    return (f"| {name} | {1e3 * m[0]:.2f} mm | {1e3 * m[1]:.2f} mm | {1e3 * m[2]:.2f} mm | {1e3 * m[3]:.2f} mm/s | "
            f"{1e3 * m[4]:.2f} mm | {m[5]:.2g} rad | {m[6]:.3f} N m |")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write-example", type=Path, help="write the example CSV there and stop")
    args = parser.parse_args()
    if args.write_example:
        write_example(args.write_example)
        return
    print(f"load average {os.getloadavg()[0]:.1f}")
    example = scenario.load("rest-to-rest")
    with tempfile.TemporaryDirectory() as tmp:
        generated = write_example(Path(tmp) / "example.csv")
        print("shipped CSV is the generated one:", generated.read_text() == SHIPPED.read_text())
        ts, xs, ys = np.loadtxt(SHIPPED, delimiter=",", skiprows=1).T
        t = np.linspace(0.0, 36.0, 7201)  # 5 ms
        print("\n| fit | time scale | speed inside the stop | speed after the end | fastest backwards | "
              "max \\|w_d\\| above 1 cm/s |\n|---|---|---|---|---|---|")
        for time_scale in (1.0, 2.0):
            for name, sample in (("one fit through the samples", one_fit(ts, xs, ys, time_scale)),
                                 ("parts between the stops found", trajectories.Sampled(
                                     list(ts), list(xs), list(ys), time_scale).sample)):
                f = fit_figures(sample, t)
                print(f"| {name} | {time_scale} s | {f[0]:.3g} m/s | {f[1]:.3g} m/s | {f[2]:.3g} m/s | {f[3]:.3g} rad/s |")

        print("\n" + HEADER)
        check.enforce(example.controller, example.stop_time)
        for runtime in ("native", "python"):
            fmus = build(Path(tmp) / runtime, runtime=runtime)
            print(row(f"example, {runtime} FMUs", measures(run(example, fmus))), flush=True)
        print(row("example, in process", measures(run(example))))

        print("\n" + HEADER)
        for degrees in (0, 45, 90, 135, 180):
            path = write_example(Path(tmp) / f"corner{degrees}.csv", math.radians(degrees))
            sc = example.replace(controller={"trajectory.file": str(path)})
            print(row(f"corner {degrees} deg", measures(run(sc))), flush=True)

        print("\n" + HEADER)
        noisy = write_example(Path(tmp) / "noisy.csv", noise=1e-3)
        nts, nxs, nys = np.loadtxt(noisy, delimiter=",", skiprows=1).T.tolist()
        for radius in (1e-3, 5e-3):
            sc = example.replace(controller={"trajectory.file": str(noisy), "trajectory.stop_radius": radius})
            refused = [c.label for c in check.conditions(sc.controller, sc.stop_time) if c.enforced and check.margin(c) < 0]
            verdict = f"refused by {', '.join(refused)}, with the override" if refused else "passes (25)"
            stops = trajectories.rest_spans(nts, nxs, nys, radius)
            print(row(f"1 mm noise, stop radius {1e3 * radius:g} mm ({len(stops)} stops found; {verdict})",
                      measures(run(sc))), flush=True)


if __name__ == "__main__":
    main()
