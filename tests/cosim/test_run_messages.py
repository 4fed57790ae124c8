"""What a user reads: a run says each thing once (the step above its bound, the divergence), its log is a few
short lines, and `info` prints every variable name whole."""

import re
from pathlib import Path

import pytest
from fmpy.model_description import read_model_description

import cli_runner


def fmu_dir(paths):
    return str(Path(paths["controller"]).parent.parent)


@pytest.mark.fmu
@pytest.mark.parametrize("engine", ["fmpy", "inprocess"])
def test_a_run_that_diverges_says_the_step_warning_and_the_divergence_once(native_fmu_paths, tmp_path, engine):
    # 50 ms is above paper-circle's 19.7 ms bound: the loop diverges at t = 1.6 s (docs/derivation.md section 15)
    done = cli_runner.run_cli("run", "--step", "0.05", "--engine", engine, "--no-plot", "--fmu-dir",
                              fmu_dir(native_fmu_paths), cwd=tmp_path)
    assert done.returncode == 1 and "Traceback" not in done.stderr
    assert done.stderr.count("exceeds the largest sample period") == 1  # the divergence's likely cause
    assert done.stderr.count("the loop has diverged at t = 1.6 s") == 1, done.stderr
    assert done.stderr.count("the largest sample period these gains tolerate") == 1, done.stderr  # the warning


@pytest.mark.fmu
def test_a_run_prints_a_few_short_lines_the_start_pose_among_them(native_fmu_paths, tmp_path):
    done = cli_runner.run_cli("run", "--no-plot", "--fmu-dir", fmu_dir(native_fmu_paths), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    log = done.stderr.splitlines()
    assert len(log) <= 3 and all(len(line) <= 250 for line in log), log  # the information, the run, the kernel
    assert any(line.endswith("running paper-circle from (1.5 m, -0.5 m, 0 rad) at rest: the paper law with "
                             "paper.k1 = 0.9, paper.k2 = 1.667, paper.k3 = 1.4 (set by paper-circle); fmpy engine, "
                             "native FMI 2.0 FMUs, step 0.001 s to 40 s") for line in log), log
    assert len(done.stdout.splitlines()) == 1 and done.stdout.startswith("paper-circle: within 1 cm from t = 16.3")


@pytest.mark.fmu
def test_info_prints_every_variable_name_whole(native_fmu_paths, tmp_path):
    path = native_fmu_paths["controller"]
    done = cli_runner.run_cli("info", str(path), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    names = [v.name for v in read_model_description(str(path)).modelVariables
             if v.causality in ("input", "output", "parameter")]
    listed = [line.split()[0] for line in done.stdout.split("Variables (input, output, parameter)")[1].splitlines()[3:]
              if line.strip()]
    assert listed == names and "trajectory.fit_time_scale" in listed and "model.wheel_friction" in listed
    assert not re.search(r"\.\.\.\w", done.stdout)
