"""Sweeps: the sweep file is checked before anything runs, cases are reproducible, and a real
LocalCluster runs them, records failures, resumes and gives the same sweep.csv on 1 or 2 workers."""

import hashlib
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

from locations import ROOT
from wmr_ismc.cosim.config import scenario
from wmr_ismc.cosim import sweep
from wmr_ismc.cosim.sweep import execute as sweep_execute
from wmr_ismc.fmu_src import native_build
from wmr_ismc.cosim.sweep import worker as sweep_worker

BASE = scenario.load("paper-circle")

MONTE_CARLO = """
seed = 11
samples = 3
[parameters.mass_scale]
targets = ["plant.robot.mass"]
scale = true
distribution = "uniform"
low = 0.8
high = 1.2
[parameters."plant.initial.theta"]
distribution = "normal"
mean = 0.0
std = 0.3
low = -0.2
high = 0.2
"""

# three cases that run and one whose FMU fails at initialisation (a CSV trajectory without a file)
WITH_A_FAILING_CASE = """
override_constraints = true
[parameters."controller.trajectory.kind"]
values = ["circle", "csv"]
[parameters.disturbance]
targets = ["plant.disturbance.torque_scale", "plant.disturbance.force_scale"]
values = [0.0, 2.0]
[success]
pos_err_late_max_m = 10.0
"""


def _spec(text, name="test"):
    return sweep.parse_spec(text, name=name)


# ------------------------------------------------------------------------- the file, no FMUs

def test_builtin_sweep_files_give_their_cases():
    counts = {name: len(sweep.cases(sweep.load_spec(name), BASE)) for name in sweep.builtin_names()}
    assert counts == {"gains": 12, "limits": 16, "monte-carlo": 40, "robustness": 5 * 5 * 4,
                      "start-poses": 5 * 5 * 8}


def test_divergence_is_growth_above_the_initial_error():
    """A start 5 m away is not diverged before it moves; growing 5 m beyond its start is."""
    assert not sweep_worker.diverged(5.8, 5.8, 5.0)
    assert not sweep_worker.diverged(10.8, 5.8, 5.0)
    assert sweep_worker.diverged(10.81, 5.8, 5.0)


def test_grid_is_the_product_in_file_order_and_scale_multiplies_the_scenario_value():
    spec = _spec("""
[parameters.m]
targets = ["plant.robot.mass"]
scale = true
start = 0.5
stop = 1.5
step = 0.5
[parameters.tau]
targets = ["plant.limit.tau_max", "controller.limit.tau_max"]
values = [0.5, 1.0]
""")
    cases = sweep.cases(spec, BASE)
    assert [tuple(c.values.values()) for c in cases] == [(0.5, 0.5), (0.5, 1.0), (1.0, 0.5), (1.0, 1.0),
                                                         (1.5, 0.5), (1.5, 1.0)]
    assert cases[4].scenario.plant["robot.mass"] == 1.5 * 10.0  # default mass 10 kg
    assert cases[1].scenario.plant["limit.tau_max"] == cases[1].scenario.controller["limit.tau_max"] == 1.0
    assert len({c.case_id for c in cases}) == 6


def test_draws_depend_on_seed_and_label_only_and_respect_bounds():
    a = sweep.cases(_spec(MONTE_CARLO), BASE)
    reordered = MONTE_CARLO.split("[parameters.")
    b = sweep.cases(_spec(reordered[0] + "[parameters." + reordered[2] + "[parameters." + reordered[1]), BASE)
    assert [c.values["mass_scale"] for c in a] == [c.values["mass_scale"] for c in b]
    assert [c.case_id for c in a] == [c.case_id for c in b]
    theta = np.array([c.values["plant.initial.theta"] for c in a])
    assert np.all(np.abs(theta) <= 0.2)
    other = sweep.cases(_spec(MONTE_CARLO.replace("seed = 11", "seed = 12")), BASE)
    assert [c.case_id for c in other] != [c.case_id for c in a]


@pytest.mark.parametrize("text, message", [
    ('[parameters."plant.robot.mas"]\nvalues = [1.0]', "unknown plant parameter 'robot.mas'"),
    ('[parameters."gain.k1"]\nvalues = [1.0]', "unknown parameter 'gain.k1'"),
    ('[parameters.m]\ntargets = ["controller.gain.k9"]\nvalues = [1.0]', "unknown controller parameter 'gain.k9'"),
    ('[parameters.step]\nstart = 0.002\nstop = 0.001\nstep = 0.001', "empty range"),
    ('[parameters.step]\nstart = 0.001\nstop = 0.002\nnum = 0', "num must be a positive whole number"),
    ('[parameters.step]\nvalues = []', "values must be a non-empty list"),
    ('samples = -3\nseed = 1\n[parameters.step]\ndistribution = "uniform"\nlow = 0.001\nhigh = 0.002',
     "samples must be a positive whole number"),
    ('[parameters.step]\ndistribution = "uniform"\nlow = 0.001\nhigh = 0.002', "give 'samples' and 'seed'"),
    ('samples = 2\nseed = 1\n[parameters.step]\ndistribution = "lognormal"\nlow = 0\nhigh = 1',
     "unknown distribution 'lognormal'"),
    ('samples = 2\nseed = 1\n[parameters.step]\ndistribution = "uniform"\nlow = 2\nhigh = 1',
     "low = 2.0 must be below high = 1.0"),
    ('samples = 2\nseed = 1\n[parameters.step]\ndistribution = "normal"\nmean = 1\nstd = 0', "std must be positive"),
    ('samples = 2\nseed = 1\n[parameters.step]\ndistribution = "normal"\nmean = 0\nstd = 1\nlow = 50\nhigh = 60',
     "hold no probability"),
    ('[parameters."controller.law"]\nvalues = ["paper"]\nscale = true', "need real-valued targets"),
    ('[parameters.a]\ntargets = ["step"]\nvalues = [0.001]\n[parameters.b]\ntargets = ["step"]\nvalues = [0.002]',
     "'step' is set by both 'a' and 'b'"),
    ('sample = 3\n[parameters.step]\nvalues = [0.001]', "unknown key(s) sample"),
    ('[parameters.step]\nvalues = [0.001]\n[success]\npos_err = 1', "[success] unknown metric 'pos_err'"),
    ('[parameters.step]\nvalues = [0.001]\n[report]\nheatmap = ["step", "x"]', "heatmap must name two"),
])
def test_a_bad_sweep_file_is_an_error_naming_the_key(text, message):
    with pytest.raises(sweep.SweepError) as error:
        _spec(text)
    assert message in str(error.value)


def test_a_case_the_parameter_table_rejects_fails_before_anything_runs(tmp_path):
    spec = _spec('[parameters.m]\ntargets = ["plant.robot.mass"]\nscale = true\nvalues = [1.0, -0.5]')
    with pytest.raises(sweep.SweepError, match=r"case 1 \(m = -0.5\).*'robot.mass' = -5.0"):
        sweep.run(BASE, spec, out=tmp_path / "out", fmu_dir=tmp_path / "fmus")
    assert not (tmp_path / "fmus").exists() and not (tmp_path / "out").exists()


def test_cli_reports_a_bad_sweep_file_with_exit_code_1(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[parameters."plant.robot.mas"]\nvalues = [1.0]\n')
    result = subprocess.run([sys.executable, "-m", "wmr_ismc.cosim.cli", "sweep", "--spec", str(bad), "--out",
                             str(tmp_path / "out"), "--fmu-dir", str(tmp_path / "fmus")], cwd=tmp_path,
                            capture_output=True, text=True, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    assert result.returncode == 1
    assert "unknown plant parameter 'robot.mas'" in result.stderr
    assert not (tmp_path / "fmus").exists()


# ------------------------------------------------------------------------------ with the FMUs

def _files(fmu_paths):
    return {key: sweep_execute.file_entry(fmu_paths[key]) for key in sweep.FMU_NAMES}


@pytest.mark.fmu
def test_run_case_reports_divergence_and_errors_without_raising(fmu_paths, tmp_path, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # where the worker writes the FMUs
    spec = _spec("[parameters.step]\nvalues = [0.001]\n[divergence]\npos_err_m = 0.05")
    case = sweep.cases(spec, BASE.replace(stop_time=1.0))[0]
    row = sweep.run_case(sweep_worker.task_of(case, spec, "python"), _files(fmu_paths))
    # paper-circle starts 0.707 m from the reference, sqrt(0.5**2 + 0.5**2), with the robot at rest: the
    # reference runs away at 0.6 m/s, so the error grows by 5 cm within the first second
    assert row["status"] == "diverged" and "above its initial 0.7071 m" in row["error"]
    assert "at t = 0 s" not in row["error"]
    far = _spec("[parameters.x0]\ntargets = [\"plant.initial.x\"]\nvalues = [-4.0]")  # 6 m away, default 5 m
    row = sweep.run_case(sweep_worker.task_of(sweep.cases(far, BASE.replace(stop_time=1.0))[0], far, "python"), _files(fmu_paths))
    assert row["status"] in ("ok", "failed"), row["error"]
    files = _files(fmu_paths)
    files["plant"] = ("WMRPlant.fmu", hashlib.sha256(b"not a zip").hexdigest()[:16], b"not a zip")
    row = sweep.run_case(sweep_worker.task_of(case, spec, "python"), files)
    assert row["status"] == "error" and "WMRPlant.fmu" in row["error"]  # the master names the bad file


@pytest.mark.fmu
def test_local_cluster_records_a_failing_case_resumes_and_is_reproducible(fmu_paths, tmp_path):
    from distributed import Client, LocalCluster

    fmu_dir = Path(fmu_paths["controller"]).parent.parent
    base = BASE.replace(stop_time=1.0)
    failing = _spec(WITH_A_FAILING_CASE, name="failing")
    monte_carlo = _spec(MONTE_CARLO, name="mc")
    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=":0") as cluster, Client(cluster) as client:
        summary = sweep.run(base, failing, out=tmp_path / "f", fmu_dir=fmu_dir, client=client, progress=False)
        rows, _ = sweep.read_rows(tmp_path / "f" / "sweep.csv")
        assert [r["status"] for r in rows] == ["ok", "ok", "error", "error"]
        assert "FmuError" in rows[2]["error"] and "trajectory.file" in rows[2]["error"]
        assert all(float(r["pos_err_late_max_m"]) >= 0 for r in rows[:2]) and rows[2]["pos_err_late_max_m"] == ""
        assert summary["counts"]["error"] == 2 and summary["success_rate"] == 0.5
        assert (tmp_path / "f" / "sweep.md").is_file()
        assert (tmp_path / "f" / "figures" / "heatmap_controller.trajectory.kind_disturbance.png").is_file()

        # resume: nothing to run; a row cut short by an interruption is run again
        before = (tmp_path / "f" / "sweep.csv").read_text()
        assert sweep.run(base, failing, out=tmp_path / "f", fmu_dir=fmu_dir, client=client,
                         progress=False, report=False)["run_now"] == 0
        lines = before.splitlines()
        (tmp_path / "f" / "sweep.csv").write_text("\n".join(lines[:2] + [lines[2][:30]]) + "\n")
        again = sweep.run(base, failing, out=tmp_path / "f", fmu_dir=fmu_dir, client=client, progress=False,
                          report=False)
        assert (again["skipped"], again["run_now"]) == (1, 3)
        assert (tmp_path / "f" / "sweep.csv").read_text() == before
        assert sweep.run(base, failing, out=tmp_path / "f", fmu_dir=fmu_dir, client=client, progress=False,
                         report=False, retry_errors=True)["run_now"] == 2

        sweep.run(base, monte_carlo, out=tmp_path / "two", fmu_dir=fmu_dir, client=client, progress=False,
                  report=False)
    sweep.run(base, monte_carlo, out=tmp_path / "one", workers=1, fmu_dir=fmu_dir, progress=False, report=False)
    assert (tmp_path / "one" / "sweep.csv").read_bytes() == (tmp_path / "two" / "sweep.csv").read_bytes()

    # the same sweep file into the folder of another sweep is refused, not mixed
    with pytest.raises(sweep.SweepError, match="other columns"):
        sweep.run(base, monte_carlo, out=tmp_path / "f", fmu_dir=fmu_dir, client=None, progress=False)


@pytest.mark.fmu
def test_cli_sweep_on_two_workers(fmu_paths, tmp_path):
    spec = tmp_path / "tiny.toml"
    spec.write_text('[parameters.mass_scale]\ntargets = ["plant.robot.mass"]\nscale = true\nvalues = [0.9, 1.1]\n')
    fmu_dir = Path(fmu_paths["controller"]).parent.parent
    command = [sys.executable, "-m", "wmr_ismc.cosim.cli", "sweep", "--spec", str(spec), "--stop", "1", "--workers",
               "2", "--out", str(tmp_path / "out"), "--fmu-dir", str(fmu_dir)]
    env = {"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin", "MPLBACKEND": "Agg"}
    planned = subprocess.run(command + ["--dry-run"], cwd=tmp_path, capture_output=True, text=True, timeout=120,
                             env=env)
    assert planned.returncode == 0, planned.stderr
    assert not (tmp_path / "out").exists()  # nothing run, nothing written
    count = int(re.match(r"sweep tiny on paper-circle: (\d+) cases", planned.stdout).group(1))
    listed = [line.split() for line in planned.stdout.splitlines()[2:]]
    assert listed[0] == ["case", "mass_scale"] and listed[1:] == [["0", "0.9"], ["1", "1.1"]]
    result = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=120, env=env)
    assert result.returncode == 0, result.stderr
    rows, header = sweep.read_rows(tmp_path / "out" / "sweep.csv")
    assert len(rows) == count
    assert result.stdout.startswith(f"sweep tiny on paper-circle: {count} cases (")
    assert [r["mass_scale"] for r in rows] == ["0.9", "1.1"]
    assert header[:6] == ("index", "case_id", "runtime", "mass_scale", "status", "error")
    assert {r["runtime"] for r in rows} == {"native" if native_build.available() else "python"}
    assert (tmp_path / "out" / "sweep.md").is_file() and (tmp_path / "out" / "sweep.json").is_file()
