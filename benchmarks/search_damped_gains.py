"""A wider search of the damped law's five gains than `wmr-cosim tune`'s rule: differential evolution.

Run: nice -n 10 python benchmarks/search_damped_gains.py [--scenario paper-circle] [--margin 0.05]
     [--stop 20] [--late-error 0.001] [--popsize 8] [--maxiter 14] [--seed 2] [--polish 80]
     [--start X Y THETA ... --settled-by S --start-stop T]

Searches (sigma1, beta1, sigma3, beta2, sigma2) of the damped law (k1-k3 from (19)) by
scipy's differential evolution, then a Nelder-Mead polish from its best, each candidate run in
process (2 processes) from the scenario's start under the torque limit. Every point of the search
meets (25) with ``--margin``: the five coordinates are fractions of what (25) leaves, in this
order, with the reference's bounds of controller/check.py (docs/derivation.md, "8 s on
paper-circle"):

    sigma1 = f1 sigma1_max                     (25.1), (25.2)
    beta1  = f2 ((1 - m) a_v - a_vd_max) / (2 sigma1)                    (25.4)
    sigma3 = f3 min(room3, room5 / 3) / v_d_max                          (25.3), (25.5) with sigma2 = 0
    beta2  = exp(l), l in [ln 0.5, ln 12]
    sigma2 = f4 min(room3 - sigma3 v_d_max, (room5 - 3 sigma3 v_d_max) / (2 beta2 + 3))

with room3 = (1 - m) w_max - w_d_max and room5 = (1 - m) a_w - a_wd_max - 7 v_d_max - 3 sigma1 - w_d_max.
The score is the settle time within 1 cm among runs whose late error (the last quarter of
``--stop``) is at most ``--late-error``; the others score 50 s + their late error. With ``--start``
(repeated) a point that settles from the scenario's start must also settle within 1 cm by
``--settled-by`` from each of those starts (runs of ``--start-stop``), or it scores 50 s + its settle
time: the search then keeps far starts (e.g. the slowest of the start-poses grid). Prints the
best of each generation, the polished best, its (25) margin and its settle time over the scenario's
stop time. It is slow (about 1000 runs, 15 min on 2 busy cores); `wmr-cosim tune` is the everyday rule.
What it finds is not checked on the start poses: set it as the scenario's ``[controller.damped]`` and
run ``python benchmarks/bench_start_poses.py --law damped --scenario FILE``. Measured with it:
docs/derivation.md section 11 ("8 s on paper-circle").
"""

import argparse
import math
import multiprocessing
import time

from scipy.optimize import differential_evolution, minimize

from wmr_ismc.cosim.config import scenario
from wmr_ismc.cosim.tune import search

BETA2_RANGE = (0.5, 12.0)  # 1/s
BOUNDS = [(0.3, 1.0), (0.05, 1.0), (0.05, 0.95), tuple(math.log(b) for b in BETA2_RANGE), (0.05, 1.0)]
INFEASIBLE = 200.0  # s: the score of a point that misses (25) with the margin (by rounding only)
UNSETTLED = 50.0  # s: added to the late error of a run that does not settle


class Score:
    """The score of a point of the search (picklable for the process pool)."""

    def __init__(self, problem, late_error, starts=(), settled_by=math.inf, start_stop=60.0):
        self.problem, self.late_error = problem, late_error
        self.starts, self.settled_by, self.start_stop = starts, settled_by, start_stop

    def gains(self, x):
        """(k1, k2, k3, (beta1, beta2)) of the point x (the fractions of the module's docstring)."""
        f1, f2, f3, log_beta2, f4 = x
        b, m, p = self.problem.bounds, self.problem.margin, self.problem.scenario.controller
        sigma1 = f1 * min((1 - m) * p["limit.v_max"] - b.v_d_max, b.v_d_min - (1 + m) * p["limit.v_min"])
        beta1 = f2 * ((1 - m) * p["limit.a_v"] - b.a_vd_max) / (2 * sigma1)
        beta2 = math.exp(log_beta2)
        room3 = (1 - m) * p["limit.w_max"] - b.w_d_max
        room5 = (1 - m) * p["limit.a_w"] - b.a_wd_max - 7 * b.v_d_max - 3 * sigma1 - b.w_d_max
        sigma3 = f3 * min(room3, room5 / 3) / b.v_d_max
        sigma2 = f4 * min(room3 - sigma3 * b.v_d_max, (room5 - 3 * sigma3 * b.v_d_max) / (2 * beta2 + 3))
        return (*search.from_sigmas(sigma1, sigma2, sigma3, (beta1, beta2)), (beta1, beta2))

    def __call__(self, x):
        k1, k2, k3, rates = self.gains(x)
        if not self.problem.passes(k1, k2, k3, rates):
            return INFEASIBLE
        c = search.evaluate(self.problem, (k1, k2, k3, rates))
        if not (math.isfinite(c.settle_time) and c.late_error <= self.late_error):
            return UNSETTLED + (c.late_error if math.isfinite(c.late_error) else UNSETTLED)
        sc = self.problem.scenario.replace(controller=c.gains, stop_time=self.start_stop)
        for x0, y0, theta0 in self.starts:
            run = search.simulate(sc.replace(plant={"initial.x": x0, "initial.y": y0, "initial.theta": theta0}))
            if run is None or not run["settle_time_1cm_s"] <= self.settled_by:  # NaN: never settled
                return UNSETTLED + c.settle_time
        return c.settle_time


def show(score, x, label):
    k1, k2, k3, (beta1, beta2) = score.gains(x)
    print(f"{time.strftime('%H:%M:%S')} {label}: k1 = {k1:.6g}, k2 = {k2:.6g}, k3 = {k3:.6g}, beta1 = {beta1:.6g}, "
          f"beta2 = {beta2:.6g}", flush=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scenario", default="paper-circle")
    parser.add_argument("--margin", type=float, default=0.05, help="every row of (25) holds by this fraction")
    parser.add_argument("--stop", type=float, default=20.0, help="run length of the search (s)")
    parser.add_argument("--late-error", type=float, default=0.001, help="largest acceptable late error (m)")
    parser.add_argument("--popsize", type=int, default=8)
    parser.add_argument("--maxiter", type=int, default=14)
    parser.add_argument("--seed", type=int, default=2)
    parser.add_argument("--polish", type=int, default=80, help="Nelder-Mead evaluations after the evolution")
    parser.add_argument("--start", type=float, nargs=3, action="append", default=[], metavar=("X", "Y", "THETA"),
                        help="a start pose that must settle too (repeat for several)")
    parser.add_argument("--settled-by", type=float, default=30.0, help="from each --start: within 1 cm by (s)")
    parser.add_argument("--start-stop", type=float, default=40.0, help="run length from each --start (s)")
    args = parser.parse_args()
    sc = scenario.load(args.scenario).replace(controller={"law": "damped"}, stop_time=args.stop)
    score = Score(search.Problem(sc, args.margin), args.late_error, tuple(map(tuple, args.start)), args.settled_by,
                  args.start_stop)
    with multiprocessing.Pool(2) as pool:
        result = differential_evolution(score, BOUNDS, popsize=args.popsize, maxiter=args.maxiter, tol=0,
                                        seed=args.seed, workers=pool.map, updating="deferred", polish=False,
                                        init="sobol", callback=lambda xk, convergence=None: show(score, xk, "best"))
    print(f"evolution: {result.fun:.2f} s after {result.nfev} runs", flush=True)
    x = result.x
    if args.polish:
        low, high = [b[0] for b in BOUNDS], [b[1] for b in BOUNDS]
        polished = minimize(lambda y: score([min(max(v, lo), hi) for v, lo, hi in zip(y, low, high)]), x,
                            method="Nelder-Mead", options={"maxfev": args.polish, "xatol": 1e-3, "fatol": 0.005})
        if polished.fun < result.fun:
            x = [min(max(v, lo), hi) for v, lo, hi in zip(polished.x, low, high)]
        print(f"polished: {min(polished.fun, result.fun):.2f} s", flush=True)
    show(score, x, "choice")
    k1, k2, k3, rates = score.gains(x)
    full = search.Problem(scenario.load(args.scenario).replace(controller={"law": "damped"}), args.margin)
    c = search.evaluate(full, (k1, k2, k3, rates))
    print(f"smallest (25) margin {c.smallest_margin:.4f}; over the scenario's {full.scenario.stop_time:g} s: settle "
          f"{c.settle_time:.2f} s, late error {1e3 * c.late_error:.3f} mm, max |tau applied| {c.tau_max:.3f} N m")


if __name__ == "__main__":
    main()
