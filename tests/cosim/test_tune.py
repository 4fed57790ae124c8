"""wmr-cosim tune: the (25) box by hand, the candidates of both laws, the selection rule, the region of attraction,
the tuned scenario file, the command end to end."""

import math

import pytest
from cli_runner import markdown_tables

from wmr_ismc.controller import check
from wmr_ismc.controller.kinematic import filter_sigmas
from wmr_ismc.cosim import cli
from wmr_ismc.cosim.config import scenario
from wmr_ismc.cosim.tune import search
from wmr_ismc.cosim.tune.region import Region
from wmr_ismc.cosim.tune.verify import tune_and_verify

# the figure-eight with gains for the paper's law (the paper's k3 = 1.4)
FIGURE_EIGHT = {"trajectory.kind": "figure-eight", "trajectory.radius": 1.5, "trajectory.rate": 0.25, "law": "paper",
                "paper.k1": 4.0, "paper.k2": 10 / 3}


def test_the_largest_sigma1_is_the_hand_derived_corner_of_25():
    sc = scenario.load("figure-eight").replace(controller=FIGURE_EIGHT)
    problem = search.Problem(sc, margin=0.05)
    b, p = problem.bounds, sc.controller
    # (25.1), (25.2), (25.4) with 5 % of each bound to spare, solved for sigma1 by hand
    expected = min(0.95 * p["limit.v_max"] - b.v_d_max, b.v_d_min - 1.05 * p["limit.v_min"],
                   (0.95 * p["limit.a_v"] - b.a_vd_max) / 2)
    assert search.largest_sigma1(problem) == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("law", ["paper", "damped"])
def test_every_candidate_meets_25_with_the_margin(law):
    sc = scenario.load("figure-eight").replace(controller={**FIGURE_EIGHT, "law": law})
    if law == "paper":
        with pytest.raises(check.ConstraintError, match=r"\(25\.2\).*wmr-cosim tune"):
            check.enforce(sc.controller, sc.stop_time)  # the figure-eight, refused with today's gains
    problem = search.Problem(sc, margin=0.05)
    grid = search.candidates(problem)
    assert len(grid) >= (12 if law == "paper" else 6)
    for k1, k2, k3, rates in grid:
        assert rates == (1.0, 1.0) if law == "paper" else rates[0] >= 4 * filter_sigmas(k1, k2, k3, *rates)[0] - 1e-9
        gains = search.Candidate(k1, k2, k3, rates=rates, law=law).gains
        for c in check.conditions({**sc.controller, **gains}, sc.stop_time):
            if c.label.startswith("(25"):
                assert check.margin(c) >= 0.05 * abs(c.bound) - 1e-9, (gains, c)


def test_the_damped_candidates_place_the_lateral_triple_pole():
    """beta2 = 3p, sigma2 = 16p/9 and sigma3 v^2 = p^2/3 (times a shape) at the slowest speed, by hand."""
    sc = scenario.load("line").replace(controller={"trajectory.speed": 0.5})
    for k1, k2, k3, (beta1, beta2) in search.candidates(search.Problem(sc, margin=0.05)):
        s1, s2, s3 = filter_sigmas(k1, k2, k3, beta1, beta2)
        p = beta2 / 3
        assert s2 == pytest.approx(16 * p / 9, rel=1e-9)
        assert min(abs(s3 * 0.25 / (p * p / 3) - shape) for shape in search.SIGMA3_SHAPES) < 1e-9


def test_selection_prefers_the_fastest_acceptable_run_then_the_smallest_late_error():
    fast_but_late = search.Candidate(1, 1, 1, settle_time=9.0, late_error=0.008)
    slow = search.Candidate(2, 1, 1, settle_time=20.0, late_error=0.001)
    faster = search.Candidate(3, 1, 1, settle_time=15.0, late_error=0.004)
    never = search.Candidate(4, 1, 1, settle_time=math.nan, late_error=0.0005)
    assert search.best([fast_but_late, slow, faster, never], late_error_max=0.005) is faster
    assert search.best([never, search.Candidate(5, 1, 1, late_error=0.02)], late_error_max=0.005) is never


def test_the_table_says_never_for_a_run_that_did_not_settle_and_leaves_a_diverged_runs_metrics_blank():
    diverged = search.Candidate(0.9, 5 / 3, 1.4, smallest_margin=0.1, slowest_mode=complex(-0.0173, 1.32))
    settled = search.Candidate(0.9, 1.429, 0.6977, smallest_margin=0.05, slowest_mode=complex(-0.0315, 1.34),
                               settle_time=13.3, late_error=0.003945, tau_max=0.7)
    rows = {line.split(" | ")[0].lstrip("| "): line.split(" | ")[1:] for line in
            search.table(diverged, settled).splitlines()[2:]}
    assert rows["settle within 1 cm (s)"] == ["never", "13.3 |"]
    assert rows["max \\|tau applied\\| (N m)"] == ["-", "0.7 |"]
    assert rows["late position error (mm)"] == ["-", "3.945 |"]


@pytest.mark.parametrize("name", scenario.builtin_names())
def test_a_written_scenario_reads_back_equal(name, tmp_path):
    sc = scenario.load(name).replace(controller={"damped.k1": 3.3, "trajectory.fit_time_scale": 1.5})
    path = tmp_path / "copy.toml"
    path.write_text(scenario.dumps(sc, base_dir=tmp_path))
    back = scenario.load(path)
    assert (back.description, back.stop_time, back.step, back.record_interval, back.controller, back.plant) == (
        sc.description, sc.stop_time, sc.step, sc.record_interval, sc.controller, sc.plant)
    defaults = scenario.controller_parameters.DEFAULTS
    assert back.given == {n for n in sc.given if sc.controller[n] != defaults[n] or n in scenario.GAINS}


def test_tune_never_returns_worse_than_the_given_gains_and_writes_a_runnable_scenario(tmp_path):
    # a short line with a slow heading gain: quick enough for CI (the paper's law: the command test below)
    law = "damped"
    sc = scenario.load("line").replace(stop_time=6.0, controller={"law": law, "damped.k1": 9.0})
    before, after, out = tune_and_verify(sc, out=tmp_path / "line-tuned.toml", engine="inprocess", region="none")
    assert after.score <= before.score and after.law == law
    assert after.smallest_margin >= 0.05 - 1e-9
    tuned = scenario.load(out)
    assert tuned.controller["law"] == law
    assert {n: tuned.controller[n] for n in after.gains} == pytest.approx(after.gains, rel=1e-15)
    assert check.enforce(tuned.controller, tuned.stop_time)  # runs without the override
    table = search.table(before, after)
    assert f"| {next(iter(after.gains))} | {before.k1:.4g} |" in table and "settle within 1 cm (s)" in table


def test_the_region_keeps_every_start_the_given_gains_converge_from():
    """Two starts beside a short line: the given gains converge from both; a candidate that fails one is not
    chosen though it ranks first, the next one that keeps both is. (The planned join off: it starts the law on its
    reference, and from these starts the candidate that fails with it off converges with it.)"""
    sc = scenario.load("line").replace(stop_time=14.0, controller={"law": "damped", "start.join_max": 0.0})
    problem = search.Problem(sc, margin=0.05)
    region = Region(((0.0, -0.3, 0.0), (0.5, 0.2, 0.0)))  # settled by 3/4 of 14 s with the closed-form gains
    own = problem.own()
    assert all(region.converged(problem, search.candidate(problem, own).gains, search.inprocess.run, map))
    k1, k2, k3, rates = own
    fails = search.Candidate(k1 * 10.0, k2, k3, settle_time=1.0, late_error=0.0, rates=rates, law="damped")
    keeps = search.Candidate(k1, k2, k3, settle_time=2.0, late_error=0.0, rates=rates, law="damped")
    assert not all(region.converged(problem, fails.gains, search.inprocess.run, map))
    assert region.choose(problem, [fails, keeps], own, search.inprocess.run, map) is keeps


def test_the_command_prints_the_table_and_writes_the_file(tmp_path, capsys):
    path = tmp_path / "short.toml"
    path.write_text('stop_time = 6.0\n[controller.trajectory]\nkind = "line"\n[plant.initial]\nx = 0.0\ny = 0.2\n')
    code = cli.main(["tune", "--scenario", str(path), "--controller", "paper", "--engine", "inprocess",
                     "--out", str(tmp_path / "t.toml"), "--region", "none", "--workers", "1"])
    printed = capsys.readouterr().out
    assert "| | before | after |" in printed and "slowest kinematic mode" in printed
    (rows,) = markdown_tables(printed)
    assert [row[0] for row in rows[2:5]] == ["paper.k1", "paper.k2", "paper.k3"]
    assert "max \\|tau applied\\| (N m)" in printed
    written = (tmp_path / "t.toml").read_text()
    assert 'law = "paper"' in written and "[controller.paper]" in written
    assert code in (0, 1)  # 1: no candidate settles within 6 s, said in the log
    tuned = scenario.load(tmp_path / "t.toml")
    # the file had no description: the tuned one names the scenario and the gains, without a stray blank
    k1, k2, k3 = (float(row[2]) for row in rows[2:5])
    assert tuned.description.startswith("short with paper.k1 = ") and "chosen by wmr-cosim tune" in tuned.description
    assert [tuned.controller[f"paper.k{i}"] for i in (1, 2, 3)] == pytest.approx([k1, k2, k3], rel=1e-3)


def test_a_start_far_from_the_path_is_not_taken_for_divergence():
    # the divergence stop is relative to the start: a start 6 m behind a line is a run to rank, not a failure
    sc = scenario.load("line").replace(stop_time=3.0, plant={"initial.x": -6.0, "initial.y": 0.0})
    summary = search.simulate(sc)
    assert summary is not None and summary["pos_err_final_m"] < 6.0


def test_a_tie_in_settle_time_goes_to_the_faster_small_signal_decay():
    """From a start a planned join decides, candidates settle at the same time: the faster slowest kinematic mode
    ranks first; a later settle ranks after both whatever its modes; a run beyond the late error last."""
    def make(settle, mode, late=0.0):
        return search.Candidate(1.0, 1.0, 1.0, slowest_mode=mode, settle_time=settle, late_error=late,
                                rates=(1.0, 1.0), law="damped")
    slow, fast, later, off = make(4.96, -0.068 + 0.72j), make(4.96, -0.134 + 0.82j), make(4.97, -2.0), make(1.0, -3.0, 1.0)
    assert search.ranked([slow, off, later, fast], 0.005) == [fast, slow, later, off]
