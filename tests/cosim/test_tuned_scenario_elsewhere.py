"""The scenario `wmr-cosim tune` writes runs wherever it is written and from wherever it is run: its CSV path is
found through a path relative to the written file, not to the folder the user tuned in."""

import math
from pathlib import Path

import pytest

import cli_runner
from wmr_ismc.cosim.config import scenario


@pytest.mark.fmu
def test_tune_a_csv_scenario_in_another_folder_then_run_its_output_from_a_third(native_fmu_paths, tmp_path):
    paths, tuning, running = (tmp_path / name for name in ("paths", "tuning", "running"))
    for folder in (paths, tuning, running):
        folder.mkdir()
    # a 6 s S-curve at 10 Hz, x = 0.3 t, y = 0.5 sin(0.5 t), and a scenario beside it that names it relatively
    (paths / "scurve.csv").write_text("t,x,y\n" + "".join(
        f"{k / 10:.1f},{0.03 * k:.6f},{0.5 * math.sin(0.05 * k):.6f}\n" for k in range(61)))
    (paths / "scurve.toml").write_text('[controller.trajectory]\nkind = "csv"\nfile = "scurve.csv"\n')
    done = cli_runner.run_cli("tune", "--scenario", "../paths/scurve.toml", "--engine", "inprocess", "--region", "none",
                              "--workers", "1", cwd=tuning, timeout=600)
    assert done.returncode == 0, done.stderr
    tuned = tuning / "results" / "tune" / "scurve.toml"
    assert done.stdout.rstrip().endswith(f"wrote {Path('results') / 'tune' / 'scurve.toml'}")
    # the file names the CSV relative to itself: results/tune/ -> ../../../paths/scurve.csv
    assert 'file = "../../../paths/scurve.csv"' in tuned.read_text()
    fmu_dir = str(Path(native_fmu_paths["controller"]).parent.parent)
    ran = cli_runner.run_cli("run", "--scenario", str(Path("..") / "tuning" / "results" / "tune" / "scurve.toml"),
                             "--no-plot", "--fmu-dir", fmu_dir, cwd=running)
    assert ran.returncode == 0, ran.stderr
    assert ran.stdout.startswith("scurve: within 1 cm from t = ")
    assert scenario.load(tuned).controller["trajectory.file"] == str(paths / "scurve.csv")
