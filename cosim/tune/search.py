"""The tuning rule: kinematic gains (k1, k2, k3) for a scenario's trajectory and limits.

The rule (docs/derivation.md, "Choosing the gains: wmr-cosim tune"):

1. (19) holds by construction: the law takes k and derives sigma1 = 1/(2 k2),
   sigma2 = k1/(4 k3), sigma3 = 4/k1. (25) is linear in sigma for given trajectory bounds and
   limits; a candidate must meet every row with a margin of ``margin`` times the row's bound.
2. sigma1 is the catch-up speed along the path (v_r - v_d = phi1, |phi1| < sigma1): candidates
   take the largest sigma1 that (25.1), (25.2) and (25.4) allow with margin, and 0.7 of it.
   sigma3 = 4/k1 runs over a geometric grid of k1; sigma2 over fractions of the largest value
   (25.3) and (25.5) then allow. Largest values are found by bisection on the check itself, so
   the rule follows controller/check.py whatever its rows.
3. Every candidate whose kinematic modes (linear/kinematic_modes.py) are stable is simulated
   on the scenario in process (the library loop; the FMU co-simulation reproduces it to 1e-12).
   The torque limit acts in the plant, so the simulation decides how fast the loop can decay
   under it: the score is the settle time within 1 cm among the runs whose late error is at
   most ``late_error_max``; the linear model cannot see the saturated transient.
4. The best candidate is refined by coordinate steps (k1, sigma2 and sigma1 by 1.25 and 0.8).
   The scenario's own gains are a candidate too when they pass, so tuning never returns worse.
5. The caller verifies before and after through the FMUs.
"""

import dataclasses
import logging
import math

import numpy as np

from wmr_ismc.controller import check, parameters, trajectories
from wmr_ismc.controller.kinematic import filter_sigmas

from ..engine import inprocess
from ..engine.errors import RunError
from ..linear.kinematic_modes import damping, reference_points, slowest_mode
from ..records import metrics

log = logging.getLogger(__name__)
DIVERGED_M = 5.0  # a run whose position error grows this far beyond its start is stopped: it has lost the path

K1_GRID = (0.9, 1.5, 2.5, 4.0, 6.0, 9.0)
SIGMA1_FRACTIONS = (1.0, 0.7)
SIGMA2_FRACTIONS = (0.2, 0.5, 0.9)
REFINE_FACTORS = (1.25, 0.8)
SIGMA1_ROWS = ("(25.1)", "(25.2)", "(25.4)")
TINY = 1e-6  # the smallest sigma a bisection tries


@dataclasses.dataclass(frozen=True)
class Candidate:
    """Gains with what the check and a simulation said about them."""

    k1: float
    k2: float
    k3: float
    smallest_margin: float = math.nan  # the smallest margin of (25), relative to its bound
    slowest_mode: complex = complex(math.nan)
    settle_time: float = math.nan
    late_error: float = math.nan
    tau_max: float = math.nan
    rates: tuple = (1.0, 1.0)  # (beta1, beta2) of the filters (14) in the law the gains are for

    @property
    def sigmas(self):
        return filter_sigmas(self.k1, self.k2, self.k3, *self.rates)

    @property
    def gains(self):
        return {"gain.k1": self.k1, "gain.k2": self.k2, "gain.k3": self.k3}

    @property
    def score(self):
        """Sort key: acceptable runs by settle time, then the rest by late error."""
        settled = math.isfinite(self.settle_time)
        return (0 if settled else 1, self.settle_time if settled else self.late_error)


def from_sigmas(sigma1, sigma2, sigma3, rates=(1.0, 1.0)):
    """(k1, k2, k3) with the given sigmas of (19) for filters of rates (beta1, beta2): the inverse of filter_sigmas."""
    beta1, beta2 = rates
    k1 = 4.0 / sigma3
    return k1, 1.0 / (2.0 * sigma1 * beta1), k1 / (4.0 * sigma2 * beta2)


class Problem:
    """A scenario's trajectory bounds and limits, evaluated once; the check of (25) for any gains."""

    def __init__(self, sc, margin):
        self.scenario, self.margin = sc, margin
        self.rates = parameters.filter_rates(parameters.resolve(sc.controller))  # (1, 1) but for the damped law
        self.trajectory = trajectories.from_parameters(sc.controller)
        first = getattr(self.trajectory, "t_start", 0.0)
        last = min(sc.stop_time, getattr(self.trajectory, "t_end", math.inf))
        self.bounds = check.trajectory_bounds(self.trajectory, max(0.0, first), last)
        self.references = reference_points(self.trajectory, max(0.0, first), last)

    def rows(self, k1, k2, k3):
        params = {**self.scenario.controller, "gain.k1": k1, "gain.k2": k2, "gain.k3": k3}
        return [c for c in check.conditions(params, self.scenario.stop_time, self.bounds, self.trajectory)
                if c.label.startswith("(25")]

    def relative_margin(self, k1, k2, k3, labels=None):
        """The smallest margin of the (25) rows (``labels`` only, if given), relative to each bound."""
        rows = [c for c in self.rows(k1, k2, k3) if labels is None or c.label in labels]
        return min(check.margin(c) / max(abs(c.bound), 1e-12) for c in rows)

    def passes(self, k1, k2, k3, labels=None):
        return self.relative_margin(k1, k2, k3, labels) >= self.margin


def largest(passes, low, high, iterations=40):
    """Largest x in [low, high] with passes(x), assuming passes is monotone (True below a threshold)."""
    if not passes(low):
        return None
    if passes(high):
        return high
    for _ in range(iterations):
        mid = math.sqrt(low * high)
        low, high = (mid, high) if passes(mid) else (low, mid)
    return low


def largest_sigma1(problem):
    """The largest sigma1 that (25.1), (25.2), (25.4) allow with the problem's margin, or None."""
    return largest(lambda s1: problem.passes(*from_sigmas(s1, TINY, TINY, problem.rates), labels=SIGMA1_ROWS), TINY, 10.0)


def largest_sigma2(problem, sigma1, sigma3):
    """The largest sigma2 with which every row of (25) holds with margin, or None."""
    return largest(lambda s2: problem.passes(*from_sigmas(sigma1, s2, sigma3, problem.rates)), TINY, 100.0)


def candidates(problem):
    """The grid of (k1, k2, k3) of the rule, each meeting (25) with margin."""
    sigma1_max = largest_sigma1(problem)
    if sigma1_max is None:
        raise ValueError(f"no sigma1 meets {', '.join(SIGMA1_ROWS)} with a margin of {problem.margin:.0%}: the "
                         "reference's speed range does not fit between v_min and v_max (or its acceleration "
                         "exceeds a_v); widen the limits or slow the trajectory")
    grid = []
    for fraction in SIGMA1_FRACTIONS:
        sigma1 = fraction * sigma1_max
        for k1 in K1_GRID:
            sigma3 = 4.0 / k1
            sigma2_max = largest_sigma2(problem, sigma1, sigma3)
            if sigma2_max is None:
                continue
            grid += [from_sigmas(sigma1, f * sigma2_max, sigma3, problem.rates) for f in SIGMA2_FRACTIONS]
    if not grid:
        raise ValueError(f"no gains meet (25) with a margin of {problem.margin:.0%} for this trajectory and limits: "
                         "its turn rate or angular acceleration leaves no room for sigma2 and sigma3; widen w_max "
                         "or a_w, or slow the trajectory")
    return grid


class _Diverged(Exception):
    pass


def simulate(sc, runner=inprocess.run):
    """Metrics of one run of ``sc`` by ``runner`` (an engine's ``(scenario, on_row)``), or None if it diverged."""
    rows = []
    ex, ey = (inprocess.RECORDED.index(n) for n in ("error.x", "error.y"))

    def keep(t, values):
        error = math.hypot(values[ex], values[ey])
        if not error <= DIVERGED_M + (math.hypot(rows[0][1 + ex], rows[0][1 + ey]) if rows else error):
            raise _Diverged
        rows.append((t, *values))

    try:
        runner(sc, on_row=keep)
    except (_Diverged, RunError):  # RunError: the controller refused a sample as diverged (fmi2Discard)
        return None
    data = np.rec.fromarrays(np.array(rows).T, names=("time", *inprocess.RECORDED))
    return metrics.summarize(data, sc.plant["limit.tau_max"])


def evaluate(problem, gains, runner=inprocess.run):
    """A :class:`Candidate` for gains (k1, k2, k3): margin, slowest kinematic mode and, if stable, a run."""
    k1, k2, k3 = gains
    c = Candidate(k1, k2, k3, problem.relative_margin(k1, k2, k3),
                  complex(slowest_mode(k1, k2, k3, problem.references, problem.rates)), rates=problem.rates)
    if c.slowest_mode.real >= 0:
        return c
    summary = simulate(problem.scenario.replace(controller=c.gains), runner)
    if summary is None:
        return dataclasses.replace(c, late_error=math.inf)
    return dataclasses.replace(c, settle_time=summary["settle_time_1cm_s"], late_error=summary["pos_err_late_max_m"],
                               tau_max=summary["tau_applied_abs_max_Nm"])


def acceptable(c, late_error_max):
    return math.isfinite(c.settle_time) and c.late_error <= late_error_max


def best(evaluated, late_error_max):
    ok = [c for c in evaluated if acceptable(c, late_error_max)]
    return min(ok or evaluated, key=lambda c: c.score)


def neighbours(c):
    """Coordinate steps around a candidate in (k1, sigma2, sigma1)."""
    s1, s2, s3 = c.sigmas
    rates = c.rates
    steps = [from_sigmas(s1 * min(REFINE_FACTORS), s2, s3, rates)]  # the grid's sigma1 is at its largest already
    for f in REFINE_FACTORS:
        steps += [from_sigmas(s1, s2, s3 / f, rates), from_sigmas(s1, s2 * f, s3, rates)]
    return steps


def tune(sc, margin=0.05, late_error_max=0.005, refine_rounds=2, runner=inprocess.run, progress=None):
    """Choose (k1, k2, k3) for scenario ``sc``.

    Parameters
    ----------
    sc : wmr_ismc.cosim.config.scenario.Scenario
    margin : float
        Every row of (25) must hold by this fraction of its bound.
    late_error_max : float
        Runs with a larger late position error (m) are not acceptable.
    refine_rounds : int
        Rounds of coordinate refinement around the best candidate.
    runner : callable(scenario, on_row)
        The engine that ranks the candidates (default the in-process loop).
    progress : callable(done, total), optional

    Returns
    -------
    (Candidate, list of Candidate)
        The choice and every evaluated candidate.
    """
    problem = Problem(sc, margin)
    p = sc.controller
    grid = [(p["gain.k1"], p["gain.k2"], p["gain.k3"]), *candidates(problem)]  # the given gains, if they pass
    evaluated, seen = [], set()

    def run(batch):
        for gains in batch:
            key = tuple(round(g, 9) for g in gains)
            if key in seen or not problem.passes(*gains):
                continue
            seen.add(key)
            evaluated.append(evaluate(problem, gains, runner))
            if progress is not None:
                progress(len(evaluated), len(grid) + refine_rounds * (1 + 2 * len(REFINE_FACTORS)))

    run(grid)
    for _ in range(refine_rounds):
        current = best(evaluated, late_error_max)
        run(neighbours(current))
        if best(evaluated, late_error_max) == current:
            break
    choice = best(evaluated, late_error_max)
    if not acceptable(choice, late_error_max):
        log.warning("no candidate settled within 1 cm with a late error <= %.3g m; returning the smallest late error",
                    late_error_max)
    return choice, evaluated


def format_value(x, digits=4):
    if isinstance(x, complex):
        return f"{x.real:.3g} {'+-' if x.imag else ''}{abs(x.imag):.3g}j" if x.imag else f"{x.real:.3g}"
    return "never" if isinstance(x, float) and math.isnan(x) else f"{x:.{digits}g}"


def table(before, after):
    """Before/after as a Markdown table (two :class:`Candidate`, e.g. verified through the FMUs)."""
    rows = [("k1", before.k1, after.k1), ("k2", before.k2, after.k2), ("k3", before.k3, after.k3)]
    rows += [(f"sigma{i + 1}", a, b) for i, (a, b) in enumerate(zip(before.sigmas, after.sigmas))]
    rows += [("slowest kinematic mode (1/s)", before.slowest_mode, after.slowest_mode),
             ("its damping", damping(before.slowest_mode), damping(after.slowest_mode)),
             ("settle within 1 cm (s)", before.settle_time, after.settle_time),
             ("late position error (mm)", 1e3 * before.late_error, 1e3 * after.late_error),
             ("max \\|tau applied\\| (N m)", before.tau_max, after.tau_max),
             ("smallest (25) margin (of its bound)", before.smallest_margin, after.smallest_margin)]
    lines = ["| | before | after |", "|---|---|---|"]
    lines += [f"| {name} | {format_value(a)} | {format_value(b)} |" for name, a, b in rows]
    return "\n".join(lines)
