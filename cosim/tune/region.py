"""The region of attraction a tuned choice must keep: start poses in a box around the reference.

A start has converged when the run from it is within 1 cm of the reference from 3/4 of the run on
(the start-poses sweep's criterion: paper-circle's 40 s, settled by 30 s). The scenario's own gains
converge from some of the starts; a candidate is kept only if it converges from every one of those
(:meth:`Region.choose`), so tuning never shrinks the region it was given.
"""

import dataclasses
import functools
import logging
import math
import typing

from wmr_ismc.controller import check

from . import search

log = logging.getLogger(__name__)

LEAN = ((-3.0, 0.0, 3.0), tuple(k * math.pi / 2 for k in range(-1, 3)))  # m from the centre, headings: 36 starts
GRID = ((-3.0, -1.5, 0.0, 1.5, 3.0), tuple(k * math.pi / 4 for k in range(-3, 5)))  # the start-poses grid's 200 starts
KINDS = {"lean": LEAN, "grid": GRID}
SETTLED_BY = 0.75  # of the run
TRIES = 4  # candidates checked in rank order before the scenario's own gains are kept


@dataclasses.dataclass(frozen=True)
class Region:
    """Start poses (x0, y0, theta0)."""

    starts: tuple
    tries: typing.ClassVar[int] = TRIES  # the best candidates :meth:`choose` may need, in rank order

    @classmethod
    def around(cls, problem, kind="lean"):
        """The starts of ``kind`` ('lean' or 'grid') around the centre of the reference's bounding box."""
        offsets, headings = KINDS[kind]
        first, last = check.reference_span(problem.trajectory, problem.scenario.stop_time)
        first, last = max(0.0, first), min(problem.scenario.stop_time, last)
        points = [problem.trajectory.sample(first + (last - first) * i / 200)[:2] for i in range(201)]
        cx = 0.5 * (min(p[0] for p in points) + max(p[0] for p in points))
        cy = 0.5 * (min(p[1] for p in points) + max(p[1] for p in points))
        return cls(tuple((cx + dx, cy + dy, th) for dx in offsets for dy in offsets for th in headings))

    def converged(self, problem, gains, runner, mapper, starts=None):
        """Whether the run from each start (default all) with ``gains`` (a parameter dict) converges, one after
        the other as they finish (a caller that stops asking leaves the rest unrun, with a pool's ``map``). A run
        stops as soon as it is outside the band after :data:`SETTLED_BY` of the run: then it has not converged."""
        settled_by = SETTLED_BY * problem.scenario.stop_time
        runs = mapper(_FromStart(problem.scenario.replace(controller=gains), runner, settled_by),
                      starts or self.starts)
        return (isinstance(s, dict) and math.isfinite(s["settle_time_1cm_s"]) and s["settle_time_1cm_s"] <= settled_by
                for s in runs)

    def choose(self, problem, order, own, runner, mapper, late_error_max=0.005):
        """The first acceptable candidate of ``order`` (up to :data:`TRIES`) that converges from every start
        the scenario's own gains ``own`` (k1, k2, k3, rates) converge from; else the own gains' candidate."""
        mine = search.candidate(problem, own).gains
        kept = [s for s, ok in zip(self.starts, self.converged(problem, mine, runner, mapper)) if ok]  # all run
        for c in [c for c in order if search.acceptable(c, late_error_max)][:TRIES]:
            if c.gains == mine or all(self.converged(problem, c.gains, runner, mapper, kept)):
                log.info("the choice converges from all %d of the %d starts that the scenario's own gains converge "
                         "from", len(kept), len(self.starts))
                return c
        log.warning("none of the %d best candidates converges from all the %d starts (of %d) the scenario's own "
                    "gains converge from; keeping its own gains", TRIES, len(kept), len(self.starts))
        return next((c for c in order if c.gains == mine), None) or search.evaluate(problem, own, runner)


class _FromStart:
    """The metrics of a run of one scenario from a start pose (:data:`search.STOPPED` once it is outside the
    settling band after ``settled_by`` seconds), picklable (for a process pool)."""

    def __init__(self, sc, runner, settled_by):
        self.sc, self.runner, self.settled_by = sc, runner, settled_by

    def __call__(self, start):
        x, y, theta = start
        return search.simulate(self.sc.replace(plant={"initial.x": x, "initial.y": y, "initial.theta": theta}),
                               self.runner, settle_by=functools.partial(float, self.settled_by))
