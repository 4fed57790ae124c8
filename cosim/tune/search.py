"""The tuning rule: a kinematic law's gains for a scenario's trajectory and limits.

The rule (docs/derivation.md, "Choosing the gains: wmr-cosim tune"):

1. (19) holds by construction: the law takes k and derives sigma1 = 1/(2 k2 beta1),
   sigma2 = k1/(4 k3 beta2), sigma3 = 4/k1 (beta = 1 for the paper's law). (25) is linear in sigma for
   given trajectory bounds, limits and filter rates; a candidate must meet every row with a margin of
   ``margin`` times the row's bound.
2. Candidates (:func:`candidates`), in sigma. sigma1 is the catch-up speed along the path
   (v_r - v_d = phi1, |phi1| < sigma1): the largest that (25.1), (25.2), (25.4) allow with margin.
   The paper's law: also 0.7 of it, sigma3 = 4/k1 on a grid of k1, sigma2 at fractions of the largest
   (25.3) and (25.5) then allow. The damped law: beta1 at 4 and 6 sigma1 (along the path
   s^2 + beta1 s + beta1 sigma1, critically damped and overdamped), across it the triple pole at -p
   (beta2 = 3p, sigma2 = 16p/9, sigma3 v^2 = p^2/3 at the slowest speed v) for a grid of p, with sigma3
   also 0.6 and 1.6 times that. Largest values are bisections on controller/check.py itself.
3. Filters (:data:`FILTERS`), each a function of the problem and a candidate that returns why it is
   out, or None: (25) with the margin, and stable kinematic modes (linear/kinematic_modes.py).
4. Every candidate that passes is simulated on the scenario (in process by default; the FMU
   co-simulation reproduces it to 1e-12), under the torque limit: the score is the settle time within
   1 cm among the runs whose late error is at most ``late_error_max`` (ties, which a planned join makes
   common, by the slowest kinematic mode); the linear model cannot see the saturated transient. The best
   is refined by coordinate steps in sigma (and beta) by 1.25 and 0.8.
   The scenario's own gains are a candidate too when they pass, so tuning never returns worse.
5. The region of attraction (tune/region.py) is checked in rank order: the first candidate from whose
   starts every start that the scenario's own gains bring within 1 cm also converges is the choice.
6. The caller verifies before and after through the FMUs.
"""

import dataclasses
import inspect
import logging
import math
import types

import numpy as np

from wmr_ismc.controller import check
from wmr_ismc.controller.kinematic import filter_sigmas
from wmr_ismc.controller.parameters import KINEMATIC_LAWS, LAW_GAINS, kinematic_gains

from ..config import reference
from ..engine import inprocess
from ..engine.errors import RunError
from ..linear.kinematic_modes import damping, reference_points, slowest_mode
from ..records import metrics

log = logging.getLogger(__name__)
DIVERGED_M = 5.0  # a run whose position error grows this far beyond its start is stopped: it has lost the path

K1_GRID = (0.9, 1.5, 2.5, 4.0, 6.0, 9.0)  # the paper's law
SIGMA1_FRACTIONS = (1.0, 0.7)
SIGMA2_FRACTIONS = (0.2, 0.5, 0.9)
BETA1_PER_SIGMA1 = (4.0, 6.0)  # the damped law: along the path critically damped, and overdamped
POLES = (0.6, 0.9, 1.2, 1.6)  # 1/s, the damped law's lateral triple pole; the largest (25) allows is added
SIGMA3_SHAPES = (0.6, 1.0, 1.6)  # sigma3 times its triple-pole value: more heading, or more lateral feedback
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
    rates: tuple = (1.0, 1.0)  # (beta1, beta2) of the filters (14): the damped law's are tuned, the paper's are 1
    law: str = "paper"
    stopped: bool = False  # its run was stopped when it could no longer settle before the candidates it had to beat

    @property
    def sigmas(self):
        return filter_sigmas(self.k1, self.k2, self.k3, *self.rates)

    @property
    def gains(self):
        """The law's gain parameters, as a scenario sets them."""
        return dict(zip(LAW_GAINS[self.law], (self.k1, self.k2, self.k3, *self.rates)))

    @property
    def score(self):
        """Sort key: acceptable runs by settle time, then by the slowest kinematic mode (where a planned join
        decides the settle time, many tie: the faster small-signal decay wins), then the rest by late error."""
        settled = math.isfinite(self.settle_time)
        if settled:
            return (0, self.settle_time, self.slowest_mode.real)
        return (1, self.late_error, 0.0)


def from_sigmas(sigma1, sigma2, sigma3, rates=(1.0, 1.0)):
    """(k1, k2, k3) with the given sigmas of (19) for filters of rates (beta1, beta2): the inverse of filter_sigmas."""
    beta1, beta2 = rates
    k1 = 4.0 / sigma3
    return k1, 1.0 / (2.0 * sigma1 * beta1), k1 / (4.0 * sigma2 * beta2)


class Problem:
    """A scenario's law, trajectory bounds and limits, evaluated once; the check of (25) for any gains."""

    def __init__(self, sc, margin):
        self.scenario, self.margin, self.law = sc, margin, sc.controller["law"]
        if self.law not in KINEMATIC_LAWS:
            raise ValueError(f"tune chooses the gains of the kinematic laws ({', '.join(KINEMATIC_LAWS)}); "
                             f"{sc.source!r} runs law = {self.law!r}: pass --controller damped or paper")
        self.trajectory, self.bounds = reference.reference(sc.controller, sc.stop_time)
        first, last = check.reference_span(self.trajectory, sc.stop_time)
        self.references = reference_points(self.trajectory, max(0.0, first), min(sc.stop_time, last))

    def own(self):
        """(k1, k2, k3, rates) of the scenario's own gains."""
        k1, k2, k3, beta1, beta2 = kinematic_gains(self.scenario.controller)
        return k1, k2, k3, (beta1, beta2)

    def rows(self, k1, k2, k3, rates=(1.0, 1.0)):
        values = dict(zip(LAW_GAINS[self.law], (k1, k2, k3, *rates)))
        return [c for c in check.conditions({**self.scenario.controller, **values}, self.scenario.stop_time,
                                            self.bounds, self.trajectory) if c.label.startswith("(25")]

    def relative_margin(self, k1, k2, k3, rates=(1.0, 1.0), labels=None):
        """The smallest margin of the (25) rows (``labels`` only, if given), relative to each bound."""
        rows = [c for c in self.rows(k1, k2, k3, rates) if labels is None or c.label in labels]
        return min(check.margin(c) / max(abs(c.bound), 1e-12) for c in rows)

    def passes(self, k1, k2, k3, rates=(1.0, 1.0), labels=None):
        return self.relative_margin(k1, k2, k3, rates, labels) >= self.margin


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


def largest_sigma1(problem, beta1_per_sigma1=None):
    """The largest sigma1 that (25.1), (25.2), (25.4) allow with the problem's margin, or None.

    ``beta1_per_sigma1``: the damped law's beta1 as a multiple of sigma1 (None: the paper's beta1 = 1).
    """
    def rates(s1):
        return (1.0, 1.0) if beta1_per_sigma1 is None else (beta1_per_sigma1 * s1, 1.0)

    return largest(lambda s1: problem.passes(*from_sigmas(s1, TINY, TINY, rates(s1)), rates(s1), labels=SIGMA1_ROWS),
                   TINY, 10.0)


def largest_sigma2(problem, sigma1, sigma3, rates=(1.0, 1.0)):
    """The largest sigma2 with which every row of (25) holds with margin, or None."""
    return largest(lambda s2: problem.passes(*from_sigmas(sigma1, s2, sigma3, rates), rates), TINY, 100.0)


def _no_room(problem):
    return ValueError(f"no sigma1 meets {', '.join(SIGMA1_ROWS)} with a margin of {problem.margin:.0%}: the "
                      "reference's speed range does not fit between limit.v_min and limit.v_max (or its "
                      "acceleration exceeds limit.a_v); widen those limits or change the path's speed")


def paper_candidates(problem):
    """(k1, k2, k3, rates) of the paper's law: sigma1 fractions x the k1 grid x sigma2 fractions."""
    sigma1_max = largest_sigma1(problem)
    if sigma1_max is None:
        raise _no_room(problem)
    grid = []
    for fraction in SIGMA1_FRACTIONS:
        sigma1 = fraction * sigma1_max
        for k1 in K1_GRID:
            sigma2_max = largest_sigma2(problem, sigma1, 4.0 / k1)
            if sigma2_max is not None:
                grid += [(*from_sigmas(sigma1, f * sigma2_max, 4.0 / k1), (1.0, 1.0)) for f in SIGMA2_FRACTIONS]
    return grid


def damped_candidates(problem):
    """(k1, k2, k3, rates) of the damped law: beta1 per sigma1 x the lateral triple pole p x sigma3 shapes."""
    v = max(problem.bounds.v_d_min, problem.scenario.controller["limit.v_min"])
    grid = []
    for per in BETA1_PER_SIGMA1:
        sigma1 = largest_sigma1(problem, per)
        if sigma1 is None:
            continue
        beta1 = per * sigma1

        def lateral(p, shape):
            return (sigma1, 16.0 * p / 9.0, shape * p * p / (3.0 * v * v)), (beta1, 3.0 * p)

        for shape in SIGMA3_SHAPES:
            fits = lambda p, shape=shape: problem.passes(*from_sigmas(*lateral(p, shape)[0], lateral(p, shape)[1]),  # noqa: E731
                                                         lateral(p, shape)[1])
            p_max = largest(fits, 0.05, max(POLES))
            if p_max is None:
                continue
            for p in sorted({p for p in POLES if p < p_max} | {p_max}):
                sig, rates = lateral(p, shape)
                grid.append((*from_sigmas(*sig, rates), rates))
    if not grid:
        raise _no_room(problem)
    return grid


def meets_25(problem, c):
    if not problem.passes(c.k1, c.k2, c.k3, c.rates):
        return f"(25) not met with a margin of {problem.margin:.0%}"
    return None


def stable_modes(problem, c):
    return "an unstable kinematic mode" if c.slowest_mode.real >= 0 else None


# (problem, Candidate) -> why it is out, or None; one more filter is one more function here
FILTERS = [meets_25, stable_modes]


def candidates(problem):
    """The grid of (k1, k2, k3, rates) of the rule for the problem's law."""
    grid = damped_candidates(problem) if problem.law == "damped" else paper_candidates(problem)
    if not grid:
        raise ValueError(f"no gains meet (25) with a margin of {problem.margin:.0%} for this trajectory and limits: "
                         "its turn rate or angular acceleration leaves no room for sigma2 and sigma3; widen "
                         "limit.w_max or limit.a_w, or slow the trajectory")
    return grid


class _Diverged(Exception):
    pass


class _CannotSettleInTime(Exception):
    pass


STOPPED = "stopped"  # what simulate returns for a run stopped because it could not settle before its deadline
BUFFERED_ROWS = 256  # rows of a runner that passes them one by one, checked together


def simulate(sc, runner=inprocess.run, settle_by=None):
    """Metrics of one run of ``sc`` by ``runner`` (an engine's ``(scenario, on_row)``, or ``on_rows`` for blocks of
    rows), or None if it diverged.

    ``settle_by``: a function returning a time (s), asked at every block of rows: the run is stopped, and
    :data:`STOPPED` returned, at the first recorded row at or after that time whose distance to the path is
    outside the settling band (its settle time, the first row after the last one outside, is later).
    """
    blocks = []
    columns = ("time", *inprocess.RECORDED)
    distance = metrics.reference_distance(columns)  # the robot's, from its true pose
    to_path = metrics.path_distance(columns)  # what the settle time measures
    first = []

    def check(block):
        error = distance(block)
        if not first:
            first.append(error[0])
        if not np.all(error <= DIVERGED_M + first[0]):  # NaN fails too
            raise _Diverged
        if settle_by is not None and np.any((block[:, 0] >= settle_by()) & (to_path(block) >= metrics.SETTLE_BAND)):
            raise _CannotSettleInTime
        blocks.append(block.copy())  # the kernel reuses its buffer

    rows = []

    def keep(t, values):
        rows.append((t, *values))
        if len(rows) == BUFFERED_ROWS:
            check(np.array(rows))
            rows.clear()

    try:
        if "on_rows" in inspect.signature(runner).parameters:
            runner(sc, on_rows=check)
        else:
            runner(sc, on_row=keep)
            if rows:
                check(np.array(rows))
    except (_Diverged, RunError):  # RunError: the controller refused a sample as diverged (fmi2Discard)
        return None
    except _CannotSettleInTime:
        return STOPPED
    data = np.rec.fromarrays(np.concatenate(blocks).T, names=("time", *inprocess.RECORDED))
    return metrics.summarize(data, sc.plant["limit.tau_max"])


def candidate(problem, gains):
    """A :class:`Candidate` for (k1, k2, k3, rates), with its (25) margin and slowest kinematic mode."""
    k1, k2, k3, rates = gains
    return Candidate(k1, k2, k3, problem.relative_margin(k1, k2, k3, rates),
                     complex(slowest_mode(k1, k2, k3, problem.references, rates)), rates=tuple(rates), law=problem.law)


def evaluate(problem, gains, runner=inprocess.run, settle_by=None):
    """:func:`candidate` and, if its modes are stable, a run of the scenario with it (stopped as :func:`simulate`
    says with ``settle_by``: then the candidate is marked ``stopped``)."""
    c = candidate(problem, gains)
    if c.slowest_mode.real >= 0:
        return c
    summary = simulate(problem.scenario.replace(controller=c.gains), runner, settle_by)
    if summary is None:
        return dataclasses.replace(c, late_error=math.inf)
    if summary is STOPPED:
        return dataclasses.replace(c, late_error=math.inf, stopped=True)
    return dataclasses.replace(c, settle_time=summary["settle_time_1cm_s"], late_error=summary["pos_err_late_max_m"],
                               tau_max=summary["tau_applied_abs_max_Nm"])


def acceptable(c, late_error_max):
    return math.isfinite(c.settle_time) and c.late_error <= late_error_max


def ranked(evaluated, late_error_max):
    """Acceptable candidates by settle time, then the rest by late error."""
    return sorted(evaluated, key=lambda c: (not acceptable(c, late_error_max), c.score))


def best(evaluated, late_error_max):
    return ranked(evaluated, late_error_max)[0]


def neighbours(c):
    """Coordinate steps around a candidate in sigma (and the damped law's rates)."""
    s1, s2, s3 = c.sigmas
    rates = c.rates
    steps = [(*from_sigmas(s1 * min(REFINE_FACTORS), s2, s3, rates), rates)]  # the grid's sigma1 is at its largest
    for f in REFINE_FACTORS:
        steps += [(*from_sigmas(s1, s2, s3 / f, rates), rates), (*from_sigmas(s1, s2 * f, s3, rates), rates)]
        if c.law == "damped":
            for i in range(2):
                moved = tuple(r * f if j == i else r for j, r in enumerate(rates))
                steps.append((*from_sigmas(s1, s2, s3, moved), moved))
    return steps


def _key(gains):
    k1, k2, k3, rates = gains
    return tuple(round(g, 9) for g in (k1, k2, k3, *rates))


# The settle time a candidate's run must beat to matter (that of the last of the best candidates the choice is
# made from), read by every run at every block of rows: this process's own, or in a worker of a pool the
# value shared with the tuning process (share_deadline)
_deadline = types.SimpleNamespace(value=math.inf)


def share_deadline(value):
    """Read and write the deadline of the candidates' runs in ``value`` (a multiprocessing.Value made by the tuning
    process, given to each worker of its pool as it starts); None: this process's own again."""
    global _deadline
    _deadline = types.SimpleNamespace(value=math.inf) if value is None else value


def deadline():
    """The settle time a candidate's run must beat, as :func:`tune` last set it."""
    return _deadline.value


def _to_beat(evaluated, late_error_max, needed):
    """The settle time of the ``needed``-th best acceptable candidate (inf while there are fewer): a candidate
    that settles later cannot be among the ones the choice is made from."""
    times = sorted(c.settle_time for c in evaluated if acceptable(c, late_error_max))
    return times[needed - 1] if len(times) >= needed else math.inf


def tune(sc, margin=0.05, late_error_max=0.005, refine_rounds=2, runner=inprocess.run, progress=None, mapper=map,
         region=None):
    """Choose the gains of the scenario's kinematic law for scenario ``sc``.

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
        The engine that ranks the candidates (default the in-process loop; picklable for a process pool).
    progress : callable(done, total), optional
    mapper : callable(function, iterable)
        How the candidates' runs are mapped (``map``, or a process pool's ``imap``).
    region : tune.region.Region, optional
        The start poses whose convergence the choice must keep (None: not checked).

    A candidate's run is stopped as soon as it cannot settle before the best candidates so far, those the
    choice is made from (the best, or the region's :attr:`~tune.region.Region.tries`): it is then kept as
    ``stopped``, and the choice is the one that running it to the end would give.

    Returns
    -------
    (Candidate, list of Candidate)
        The choice and every evaluated candidate.
    """
    problem = Problem(sc, margin)
    own = problem.own()
    grid = [own, *candidates(problem)]  # the given gains, if they pass
    evaluated, seen = [], set()
    total = len(grid) + refine_rounds * len(neighbours(candidate(problem, own)))
    needed = 1 if region is None else region.tries

    def run(batch):
        todo = []
        for gains in batch:
            key = _key(gains)
            if key in seen:
                continue
            seen.add(key)
            c = candidate(problem, gains)
            if not any(f(problem, c) for f in FILTERS):
                todo.append(gains)
        for c in mapper(_Evaluate(problem, runner), todo):
            evaluated.append(c)
            _deadline.value = _to_beat(evaluated, late_error_max, needed)
            if progress is not None:
                progress(len(evaluated), total)

    try:
        run(grid)
        for _ in range(refine_rounds):
            current = best(evaluated, late_error_max)
            run([g for g in neighbours(current)])
            if best(evaluated, late_error_max) == current:
                break
    finally:
        _deadline.value = math.inf
    order = ranked(evaluated, late_error_max)
    choice = order[0]
    if region is not None:
        choice = region.choose(problem, order, own, runner, mapper, late_error_max)
    if not acceptable(choice, late_error_max):
        log.warning("no candidate settled within 1 cm with a late error <= %.3g m; returning the smallest late error",
                    late_error_max)
    return choice, evaluated


class _Evaluate:
    """:func:`evaluate` of one problem as a picklable function of the gains (for a process pool)."""

    def __init__(self, problem, runner):
        self.problem, self.runner = problem, runner

    def __call__(self, gains):
        return evaluate(self.problem, gains, self.runner, settle_by=deadline)


def format_value(x, digits=4, missing="-"):
    """A table cell; ``missing`` for NaN (a run that never settled, or one that diverged and has no metric)."""
    if isinstance(x, complex):
        return f"{x.real:.3g} {'+-' if x.imag else ''}{abs(x.imag):.3g}j" if x.imag else f"{x.real:.3g}"
    return missing if isinstance(x, float) and math.isnan(x) else f"{x:.{digits}g}"


def table(before, after):
    """Before/after as a Markdown table (two :class:`Candidate`, e.g. verified through the FMUs)."""
    rows = [(name, a, b) for name, a, b in zip(LAW_GAINS[after.law], before.gains.values(), after.gains.values())]
    rows += [(f"sigma{i + 1}", a, b) for i, (a, b) in enumerate(zip(before.sigmas, after.sigmas))]
    rows += [("slowest kinematic mode (1/s)", before.slowest_mode, after.slowest_mode),
             ("its damping", damping(before.slowest_mode), damping(after.slowest_mode)),
             ("settle within 1 cm (s)", before.settle_time, after.settle_time),
             ("late position error (mm)", 1e3 * before.late_error, 1e3 * after.late_error),
             ("max \\|tau applied\\| (N m)", before.tau_max, after.tau_max),
             ("smallest (25) margin (of its bound)", before.smallest_margin, after.smallest_margin)]
    lines = ["| | before | after |", "|---|---|---|"]
    missing = {"settle within 1 cm (s)": "never"}  # NaN elsewhere: the run diverged, there is no number
    lines += [f"| {name} | {format_value(a, missing=missing.get(name, '-'))} | "
              f"{format_value(b, missing=missing.get(name, '-'))} |" for name, a, b in rows]
    return "\n".join(lines)
