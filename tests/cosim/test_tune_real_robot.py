"""tune on the real robot: its candidates ranked by runs whose noise is the scenario's seeded one and whose
metrics are of the robot's true pose, not of what its localisation reports."""

import numpy as np

from wmr_ismc.cosim.config import scenario as scenarios
from wmr_ismc.cosim.engine import inprocess
from wmr_ismc.cosim.records import metrics
from wmr_ismc.cosim.tune import search


def test_a_real_robot_candidate_is_ranked_on_its_true_pose_by_a_run_that_repeats():
    sc = scenarios.load("real-robot").replace(stop_time=2.0)
    first, again = search.simulate(sc), search.simulate(sc)
    assert first == again  # noise.seed fixed: a candidate's rank is the same whenever it runs
    rows = []
    inprocess.run(sc, on_row=lambda t, values: rows.append((t, *values)))
    data = np.rec.fromarrays(np.array(rows).T, names=("time", *inprocess.RECORDED))
    assert metrics.summarize(data, sc.plant["limit.tau_max"]) == first
    # the same rows with the measured pose in place of the true one: the localisation's noise (1 mm, 5 mrad) and
    # its one step of delay move the metrics, so the ranking would differ if it read the measured pose
    measured = data.copy()
    for axis in ("x", "y", "theta"):
        measured[f"true_pose.{axis}"] = data[f"pose.{axis}"]
    assert metrics.summarize(measured, sc.plant["limit.tau_max"]) != first
