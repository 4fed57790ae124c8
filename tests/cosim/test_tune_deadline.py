"""A candidate's run stops as soon as it cannot beat the candidates the choice is made from (tune/search.py's
deadline), and tuning chooses what it chose with every run to its end.

The reference for each check is the same computation with the stop switched off (the deadline forced to
infinity); the runs are through the native FMUs, as ``wmr-cosim tune`` ranks its candidates.
"""

import functools
import math

import pytest

from wmr_ismc.cosim.config import scenario
from wmr_ismc.cosim.engine import master
from wmr_ismc.cosim.tune import search
from wmr_ismc.cosim.tune.region import SETTLED_BY, Region

pytestmark = pytest.mark.fmu
PAPER_CIRCLE = scenario.load("paper-circle")  # the paper's law and gains; settles in 16 s of 40
SHORT = PAPER_CIRCLE.replace(stop_time=20.0)


@pytest.fixture(scope="module")
def runner(native_fmu_paths):
    return functools.partial(master.run, fmus={k: native_fmu_paths[k] for k in ("controller", "plant")})


def _gains(c):
    return tuple(round(v, 9) for v in c.gains.values())


def test_a_run_stops_only_when_it_cannot_settle_before_its_deadline(runner):
    full = search.simulate(SHORT, runner)
    settle = full["settle_time_1cm_s"]
    assert math.isfinite(settle) and 1.0 < settle < SHORT.stop_time
    # the first row after the last one outside the band: a deadline at it lets the run finish, one a row earlier
    # (the last row outside) stops it
    assert search.simulate(SHORT, runner, settle_by=lambda: settle) == full
    assert search.simulate(SHORT, runner, settle_by=lambda: settle - SHORT.record_interval) == search.STOPPED
    assert search.simulate(SHORT, runner, settle_by=lambda: 0.0) == search.STOPPED


def test_tuning_with_the_stops_chooses_and_ranks_as_with_every_run_to_its_end(runner, monkeypatch):
    sc = PAPER_CIRCLE
    problem = search.Problem(sc, 0.05)
    region = Region.around(problem, "lean")
    kwargs = dict(refine_rounds=1, region=region, runner=runner)
    stopped_choice, stopped = search.tune(sc, **kwargs)
    assert any(c.stopped for c in stopped)  # the deadline cut runs short here: the comparison below can fail
    monkeypatch.setattr(search, "deadline", lambda: math.inf)
    full_choice, full = search.tune(sc, **kwargs)
    assert not any(c.stopped for c in full)
    assert stopped_choice == full_choice
    # the candidates the region check takes, in the order it takes them, are the same
    top = region.tries
    ranked = [c for c in search.ranked(stopped, 0.005) if search.acceptable(c, 0.005)][:top]
    ranked_full = [c for c in search.ranked(full, 0.005) if search.acceptable(c, 0.005)][:top]
    assert ranked == ranked_full and len(ranked) == top
    # a stopped candidate would have settled after the last of those, or not been acceptable
    full_by_gains = {_gains(c): c for c in full}
    for c in stopped:
        if c.stopped:
            ran = full_by_gains[_gains(c)]
            assert ran.settle_time > ranked_full[-1].settle_time or not search.acceptable(ran, 0.005)


def test_the_region_check_stops_a_start_that_cannot_converge_and_judges_it_as_before(runner):
    sc = PAPER_CIRCLE
    problem = search.Problem(sc, 0.05)
    region = Region.around(problem, "lean")
    gains = search.candidate(problem, problem.own()).gains
    judged = list(region.converged(problem, gains, runner, map))
    settled_by = SETTLED_BY * sc.stop_time
    for start, ok in zip(region.starts, judged):
        x, y, theta = start
        summary = search.simulate(sc.replace(controller=gains,
                                             plant={"initial.x": x, "initial.y": y, "initial.theta": theta}), runner)
        expected = summary is not None and summary["settle_time_1cm_s"] <= settled_by
        assert ok == expected, start
    assert 0 < sum(judged) < len(judged)  # some converge and some not: both outcomes were judged
