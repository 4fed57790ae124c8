"""An analysis builds each linear model once (cosim/linear/loop.py's built_once) and computes the velocity loop's
figures of merit once for the kinematic laws that share it (cosim/linear/summary.py): each is what building or
computing afresh gives, to the last bit."""

import numpy as np

from wmr_ismc.cosim.config import scenario as scenarios
from wmr_ismc.cosim.linear import summary
from wmr_ismc.cosim.linear.loop import loop_model
from wmr_ismc.cosim.linear.two_wheel import mimo_closed_loop, velocity_loop
from wmr_ismc.cosim.linear.whole_loop import full_loop_gain


def _matrices(sys):
    return [np.asarray(m) for m in (sys.A, sys.B, sys.C, sys.D)]


def test_a_model_is_built_once_per_loop_model_and_equals_one_built_afresh():
    sc = summary.analysed("paper-circle", "paper")[0]
    lm, again = loop_model(sc), loop_model(sc)
    assert velocity_loop(lm) is velocity_loop(lm)  # the second call gets the first's
    assert velocity_loop(lm) is not velocity_loop(again)  # another loop model (equal values): its own
    for a, b in zip(_matrices(full_loop_gain(lm, 0, dt=True)), _matrices(full_loop_gain(again, 0, dt=True))):
        assert np.array_equal(a, b)
    slower = lm.replace(h=2 * lm.h)  # a changed copy is another model
    assert not np.array_equal(_matrices(mimo_closed_loop(slower, dt=True))[0], _matrices(mimo_closed_loop(lm, dt=True))[0])


def test_two_laws_at_one_operating_point_share_the_velocity_loop_s_figures_of_merit(monkeypatch):
    # the damped law's velocity loop is the paper's with damped.velocity_rate = 0 (parameters.velocity_gains)
    unplaced = scenarios.load("paper-circle").replace(controller={"damped.velocity_rate": 0.0})
    paper = loop_model(summary.analysed(unplaced, "paper")[0])
    damped = loop_model(summary.analysed(unplaced, "damped")[0])
    assert paper.controller_params["law"] != damped.controller_params["law"]
    assert paper.velocity_key() == damped.velocity_key()  # paper-circle's reference is one operating point
    placed = loop_model(summary.analysed("paper-circle", "damped")[0])
    assert placed.velocity_key() != paper.velocity_key() and placed.c == (8.0, 8.0)  # c = damped.velocity_rate
    monkeypatch.setattr(summary, "_VELOCITY_MERITS", {})
    first = summary._velocity_loop_merits(paper, True, lambda stage: None)
    shared = summary._velocity_loop_merits(damped, True, lambda stage: None)
    assert shared is first
    monkeypatch.setattr(summary, "_VELOCITY_MERITS", {})
    fresh = summary._velocity_loop_merits(loop_model(summary.analysed(unplaced, "damped")[0]), True,
                                          lambda stage: None)
    assert fresh is not first and fresh == first  # computed again for the damped law: the same, bit for bit
    other = paper.replace(c=tuple(2 * c for c in paper.c))  # another velocity loop: computed for itself
    assert other.velocity_key() != paper.velocity_key()
