"""A scenario file's defaults fit its path: without a start it starts on the reference at rest, a CSV path
without a stop time runs to its last sample; the built-ins keep the starts they set; the run says where from."""

import json
import math
from pathlib import Path

import pytest
from fmpy.util import read_csv

import cli_runner
from wmr_ismc.cosim.config import scenario


def s_curve(path, end=8.0, rate=10):
    """An S-curve x = 0.3 t, y = 0.5 sin(0.5 t) sampled at ``rate`` Hz to ``end`` s: it leaves (0, 0) heading
    atan2(0.25, 0.3) (dy/dt = 0.25 cos 0, dx/dt = 0.3)."""
    rows = [f"{k / rate:.4f},{0.3 * k / rate:.6f},{0.5 * math.sin(0.5 * k / rate):.6f}"
            for k in range(round(end * rate) + 1)]
    path.write_text("t,x,y\n" + "\n".join(rows) + "\n")


def write(folder, text, csv_end=8.0, rate=10):
    s_curve(folder / "path.csv", csv_end, rate)
    (folder / "mine.toml").write_text(text)
    return folder / "mine.toml"


CSV = '[controller.trajectory]\nkind = "csv"\nfile = "path.csv"\n'


def test_a_csv_path_without_start_or_stop_starts_on_its_first_sample_at_rest_and_runs_to_its_end(tmp_path):
    sc = scenario.load(write(tmp_path, CSV))
    assert sc.stop_time == 8.0
    start = sc.start
    assert math.hypot(start["x"], start["y"]) < 1e-4  # the fitted path at t = 0, within 0.1 mm of (0, 0)
    assert start["theta"] == pytest.approx(math.atan2(0.25, 0.3), abs=0.01) and (start["v"], start["w"]) == (0, 0)


def test_a_path_that_ends_between_two_steps_stops_at_the_last_whole_step(tmp_path):
    # samples to 5.003 s, a step of 2 ms: 2501.5 steps, so the run stops at 2501 * 0.002 = 5.002 s
    sc = scenario.load(write(tmp_path, "step = 0.002\nrecord_interval = 0.01\n" + CSV, csv_end=5.003, rate=1000))
    assert sc.stop_time == pytest.approx(5.002, abs=1e-12) and round(sc.stop_time / sc.step) == 2501


def test_a_start_the_file_sets_is_kept_and_the_rest_comes_from_the_path(tmp_path):
    sc = scenario.load(write(tmp_path, CSV + "[plant.initial]\ny = 0.2\n"))
    assert sc.start["y"] == 0.2 and abs(sc.start["x"]) < 1e-4
    assert sc.start["theta"] == pytest.approx(math.atan2(0.25, 0.3), abs=0.01)
    assert scenario.load(write(tmp_path, "stop_time = 3.0\n" + CSV)).stop_time == 3.0


def test_an_analytic_path_without_a_start_starts_on_it(tmp_path):
    # a circle of radius 1 about (-1, 0) at 0.2 rad/s from phase 0: it starts at (0, 0) heading +y
    sc = scenario.load(write(tmp_path, '[controller.trajectory]\nkind = "circle"\nradius = 1.0\nrate = 0.2\nx0 = -1.0\n'))
    assert sc.start == pytest.approx({"x": 0.0, "y": 0.0, "theta": math.pi / 2, "v": 0.0, "w": 0.0}, abs=1e-12)
    assert sc.stop_time == scenario.STOP_TIME


def test_the_builtin_scenarios_keep_the_starts_they_set():
    assert scenario.load("paper-circle").start == {"x": 1.5, "y": -0.5, "theta": 0.0, "v": 0.0, "w": 0.0}
    assert scenario.load("model-mismatch").start == scenario.load("paper-circle").start
    assert scenario.load("observer-check").start == {"x": 2.0, "y": 0.0, "theta": math.pi / 2, "v": 0.6, "w": 0.3}


@pytest.mark.fmu
def test_an_own_csv_path_through_the_fmus_starts_on_it_at_rest_and_runs_to_its_end(native_fmu_paths, tmp_path):
    write(tmp_path, CSV)
    done = cli_runner.run_cli("run", "--scenario", "mine.toml", "--no-plot", "--fmu-dir",
                              str(Path(native_fmu_paths["controller"]).parent.parent), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    rows = read_csv(tmp_path / "results" / "mine" / "results.csv")
    assert rows["time"][-1] == 8.0  # the last sample of path.csv
    first = rows[0]
    assert math.hypot(first["pose.x"], first["pose.y"]) < 1e-3 and first["velocity.v"] < 0.01  # one step in
    assert "running mine from (0 m, 0 m, 0.69" in done.stderr and "rad) at rest" in done.stderr
    summary = json.loads((tmp_path / "results" / "mine" / "summary.json").read_text())
    assert summary["start"]["v"] == 0.0 and summary["stop_time_s"] == 8.0
    assert summary["pos_err_late_max_m"] < 0.01  # and it tracks the path it started on
