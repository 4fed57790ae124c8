"""wmr-cosim tune: the (25) box by hand, the selection rule, the tuned scenario file, the command end to end."""

import math

import pytest
from cli_runner import markdown_tables

from wmr_ismc.controller import check
from wmr_ismc.controller.kinematic import sigmas
from wmr_ismc.cosim import cli
from wmr_ismc.cosim.config import scenario
from wmr_ismc.cosim.tune import search
from wmr_ismc.cosim.tune.verify import tune_and_verify

FIGURE_EIGHT = {"trajectory.kind": "figure-eight", "trajectory.radius": 1.5, "trajectory.rate": 0.25,
                "gain.k1": 4.0, "gain.k2": 10 / 3}


def test_the_largest_sigma1_is_the_hand_derived_corner_of_25():
    sc = scenario.load("figure-eight").replace(controller=FIGURE_EIGHT)
    problem = search.Problem(sc, margin=0.05)
    b, p = problem.bounds, sc.controller
    # (25.1), (25.2), (25.4) with 5 % of each bound to spare, solved for sigma1 by hand
    expected = min(0.95 * p["limit.v_max"] - b.v_d_max, b.v_d_min - 1.05 * p["limit.v_min"],
                   (0.95 * p["limit.a_v"] - b.a_vd_max) / 2)
    assert search.largest_sigma1(problem) == pytest.approx(expected, rel=1e-9)


def test_every_candidate_meets_25_with_the_margin():
    sc = scenario.load("figure-eight").replace(controller=FIGURE_EIGHT)
    with pytest.raises(check.ConstraintError, match=r"\(25\.2\).*wmr-cosim tune"):
        check.enforce(sc.controller, sc.stop_time)  # the figure-eight, refused with today's gains
    problem = search.Problem(sc, margin=0.05)
    grid = search.candidates(problem)
    assert len(grid) >= 12
    for k1, k2, k3 in grid:
        rows = check.conditions({**sc.controller, "gain.k1": k1, "gain.k2": k2, "gain.k3": k3}, sc.stop_time)
        for c in rows:
            if c.label.startswith("(25"):
                assert check.margin(c) >= 0.05 * abs(c.bound) - 1e-9, (k1, k2, k3, c)


def test_selection_prefers_the_fastest_acceptable_run_then_the_smallest_late_error():
    fast_but_late = search.Candidate(1, 1, 1, settle_time=9.0, late_error=0.008)
    slow = search.Candidate(2, 1, 1, settle_time=20.0, late_error=0.001)
    faster = search.Candidate(3, 1, 1, settle_time=15.0, late_error=0.004)
    never = search.Candidate(4, 1, 1, settle_time=math.nan, late_error=0.0005)
    assert search.best([fast_but_late, slow, faster, never], late_error_max=0.005) is faster
    assert search.best([never, search.Candidate(5, 1, 1, late_error=0.02)], late_error_max=0.005) is never


@pytest.mark.parametrize("name", scenario.builtin_names())
def test_a_written_scenario_reads_back_equal(name, tmp_path):
    sc = scenario.load(name).replace(controller={"gain.k1": 3.3, "trajectory.fit_time_scale": 1.5})
    path = tmp_path / "copy.toml"
    path.write_text(scenario.dumps(sc, base_dir=tmp_path))
    back = scenario.load(path)
    assert (back.description, back.stop_time, back.step, back.record_interval, back.controller, back.plant) == (
        sc.description, sc.stop_time, sc.step, sc.record_interval, sc.controller, sc.plant)


def test_tune_never_returns_worse_than_the_given_gains_and_writes_a_runnable_scenario(tmp_path):
    # a short line with the paper's k1 (51 mm late error on the 30 s line): quick enough for CI
    sc = scenario.load("line").replace(stop_time=10.0, controller={"gain.k1": 0.9})
    before, after, out = tune_and_verify(sc, out=tmp_path / "line-tuned.toml", engine="inprocess")
    assert after.score <= before.score
    assert after.smallest_margin >= 0.05 - 1e-9
    s1, s2, s3 = sigmas(after.k1, after.k2, after.k3)
    assert (s1, s2, s3) == pytest.approx((1 / (2 * after.k2), after.k1 / (4 * after.k3), 4 / after.k1))
    tuned = scenario.load(out)
    assert (tuned.controller["gain.k1"], tuned.controller["gain.k2"], tuned.controller["gain.k3"]) == pytest.approx(
        (after.k1, after.k2, after.k3), rel=1e-15)
    assert check.enforce(tuned.controller, tuned.stop_time)  # runs without the override
    table = search.table(before, after)
    assert "| k1 | 0.9 |" in table and "settle within 1 cm (s)" in table


def test_the_command_prints_the_table_and_writes_the_file(tmp_path, capsys):
    path = tmp_path / "short.toml"
    path.write_text('stop_time = 6.0\n[controller.trajectory]\nkind = "line"\n[plant.initial]\nx = 0.0\ny = 0.2\n')
    code = cli.main(["tune", "--scenario", str(path), "--engine", "inprocess", "--out", str(tmp_path / "t.toml")])
    printed = capsys.readouterr().out
    assert "| | before | after |" in printed and "slowest kinematic mode" in printed
    (rows,) = markdown_tables(printed)
    assert [row[0] for row in rows[2:5]] == ["k1", "k2", "k3"] and "max \\|tau applied\\| (N m)" in printed
    assert code in (0, 1)  # 1: no candidate settles within 6 s, said in the log
    tuned = scenario.load(tmp_path / "t.toml")
    # the file had no description: the tuned one names the scenario and the gains, without a stray blank
    k1, k2, k3 = (float(row[2]) for row in rows[2:5])
    assert tuned.description.startswith("short with k1 = ") and "chosen by wmr-cosim tune" in tuned.description
    assert [tuned.controller[f"gain.k{i}"] for i in (1, 2, 3)] == pytest.approx([k1, k2, k3], rel=1e-3)


def test_a_start_far_from_the_path_is_not_taken_for_divergence():
    # the divergence stop is relative to the start: a start 6 m behind a line is a run to rank, not a failure
    sc = scenario.load("line").replace(stop_time=3.0, plant={"initial.x": -6.0, "initial.y": 0.0})
    summary = search.simulate(sc)
    assert summary is not None and summary["pos_err_final_m"] < 6.0
