"""Scenario files and the command line, run as a user would run them."""

import json
import math
import re
from pathlib import Path

import pytest
from fmpy.util import read_csv

from cli_runner import run_cli
from wmr_ismc.cosim.records import metrics
from wmr_ismc.cosim.config import scenario


def test_every_builtin_scenario_loads_and_passes_the_parameter_check():
    from wmr_ismc.controller import check
    assert {"paper-circle", "unit-circle", "figure-eight", "line", "observer-check",
            "model-mismatch"} <= set(scenario.builtin_names())
    for name in scenario.builtin_names():
        sc = scenario.load(name)
        check.enforce(sc.controller, sc.stop_time)


PAPERS = ("paper-circle", "model-mismatch", "unit-circle")  # reproduce the paper: its law and gains


@pytest.mark.parametrize("name", scenario.builtin_names())
def test_every_builtin_scenario_passes_25_with_every_law(name, tmp_path):
    """`--controller paper|damped|baseline` on every built-in runs with gains that suit the law: (25) holds
    for them, no override; the paper's scenarios run the paper's law, the others the default law."""
    from wmr_ismc.controller import check
    from wmr_ismc.cosim.commands.run import run

    sc = scenario.load(name)
    assert sc.controller["law"] == ("paper" if name in PAPERS else "damped")
    for law in ("damped", "paper", "baseline"):
        rows = check.enforce({**sc.controller, "law": law}, sc.stop_time)
        assert all(check.margin(c) >= 0 for c in rows if c.enforced), (law, rows)
        summary = run(name, controller=law, engine="inprocess", stop=0.2, plot=False, out=tmp_path / law)
        assert summary["controller"] == law


@pytest.mark.parametrize("text, message", [
    ("stop_tme = 3.0\n", "unknown key.*stop_tme"),
    ("[controller.gain]\nk9 = 1.0\n", "gain.k9"),
    ("[controller.gain]\nk1 = 4.0\n", "'gain.k1' is a gain of a law now: damped.k1"),
    ("[plant.robot]\nmass = -2.0\n", "robot.mass"),
    ("[controller.gain]\nc_v = 0.0\n", "gain.c_v"),
    ("step = 0.003\nstop_time = 1.0\n", "whole number of steps"),
    ("step = -1.0\n", "step must be a positive"),
    ("[controller]\nlaw = 'pid'\n", "law"),
    ("stop_time = [", "not valid TOML"),
])
def test_bad_scenario_files_name_the_key(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(scenario.ScenarioError, match=message):
        scenario.load(path)


def test_user_scenario_with_a_relative_csv_trajectory(tmp_path):
    (tmp_path / "path.csv").write_text("t,x,y\n" + "".join(
        f"{t / 10},{2 * math.cos(0.03 * t)},{2 * math.sin(0.03 * t)}\n" for t in range(0, 301)))
    (tmp_path / "mine.toml").write_text('stop_time = 2.0\n[controller.trajectory]\nkind = "csv"\nfile = "path.csv"\n')
    sc = scenario.load(tmp_path / "mine.toml")
    assert sc.controller["trajectory.file"] == str(tmp_path / "path.csv")


def test_unknown_scenario_name_lists_the_builtins():
    with pytest.raises(scenario.ScenarioError, match="paper-circle"):
        scenario.load("paper-circel")




def test_run_command_writes_results_and_a_summary_that_the_csv_reproduces(tmp_path):
    out = tmp_path / "out"
    done = run_cli("run", "--engine", "inprocess", "--stop", "2", "--out", str(out), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    data = read_csv(out / "results.csv")
    assert data.dtype.names[0] == "time" and len(data) == 201
    summary = json.loads((out / "summary.json").read_text())
    for key, value in metrics.summarize(data, tau_max=0.7).items():
        if math.isnan(value):  # never settled: JSON has no NaN, the summary writes null
            assert summary[key] is None, key
        else:
            assert summary[key] == pytest.approx(value, rel=1e-12, abs=1e-15), key
    assert summary["scenario"] == "paper-circle" and summary["engine"] == "inprocess"
    assert summary["real_time_factor"] > 0
    # stdout is one line with the numbers of summary.json (4 digits), not summary.json itself
    (line,) = done.stdout.splitlines()
    found = re.fullmatch(r"paper-circle: not settled within 1 cm; late position error (\S+) (mm|m), late heading "
                         r"error (\S+) rad; max \|tau applied\| (\S+) N m \(commanded (\S+) N m\); files in (.+)/",
                         line)
    assert found, line
    late, unit, heading, applied, commanded, folder = found.groups()
    assert float(late) * (1e-3 if unit == "mm" else 1.0) == pytest.approx(summary["pos_err_late_max_m"], rel=5e-4)
    assert [float(heading), float(applied), float(commanded)] == pytest.approx(
        [summary["heading_err_late_max_rad"], summary["tau_applied_abs_max_Nm"], summary["tau_commanded_abs_max_Nm"]],
        rel=5e-4)
    assert folder == str(out)


def test_a_settled_run_says_when_in_its_result_line(tmp_path):
    done = run_cli("run", "--engine", "inprocess", "--scenario", "observer-check", "--stop", "4", "--no-plot",
                   cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / "results" / "observer-check" / "summary.json").read_text())
    settled = re.search(r"within 1 cm from t = (\S+) s;", done.stdout)
    assert settled and float(settled.group(1)) == pytest.approx(summary["settle_time_1cm_s"], rel=5e-4, abs=1e-12)
    assert done.stdout.rstrip().endswith(f"files in {Path('results') / 'observer-check'}/")
    # it starts on its reference and never reaches the torque limit: the command is not named beside the
    # applied torque (paper-circle's line, which saturates, names it: the test above)
    assert summary["saturated_time_fraction"] == 0
    applied = re.search(r"max \|tau applied\| (\S+) N m; files", done.stdout)
    assert applied and float(applied.group(1)) == pytest.approx(summary["tau_applied_abs_max_Nm"], rel=5e-4)


@pytest.mark.parametrize("command", ["", "run", "compare", "analyze", "sweep", "tune", "build", "info", "validate"])
def test_every_help_is_plain_text_and_lists_the_builtin_scenarios(command, capsys, monkeypatch):
    from wmr_ismc.cosim import cli

    monkeypatch.setenv("COLUMNS", "80")  # the width of a plain terminal, where argparse wraps the lines
    with pytest.raises(SystemExit) as done:
        cli.main([*command.split(), "--help"])
    assert done.value.code == 0
    text = capsys.readouterr().out
    assert not re.search(r"``|:(func|mod|class|data):", text), text
    if command not in ("build", "info", "validate"):  # every command that takes a scenario, and the overview
        missing = set(scenario.builtin_names()) - set(re.findall(r"[\w-]+", text))
        assert not missing, f"'wmr-cosim {command} --help' does not list {missing}"


def test_run_command_switches_reach_the_controller(tmp_path):
    done = run_cli("run", "--engine", "inprocess", "--stop", "1", "--no-observer", "--no-aux", "--controller",
                   "baseline", "--out", str(tmp_path / "o"), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert (summary["observer"], summary["aux"], summary["controller"]) == (False, False, "baseline")
    data = read_csv(tmp_path / "o" / "results.csv")
    assert (data["estimate.right"] == 0).all() and (data["auxiliary.v"] == 0).all()


def test_run_command_rejects_violating_gains_unless_overridden(tmp_path):
    (tmp_path / "k2.toml").write_text("stop_time = 0.5\n[controller.damped]\nk2 = 0.2\n")
    refused = run_cli("run", "--engine", "inprocess", "--scenario", "k2.toml", "--out", "o", cwd=tmp_path)
    assert refused.returncode == 1 and "(25.1)" in refused.stderr
    forced = run_cli("run", "--engine", "inprocess", "--scenario", "k2.toml", "--out", "o",
                     "--override-constraints", cwd=tmp_path)
    assert forced.returncode == 0 and "override" in forced.stderr
