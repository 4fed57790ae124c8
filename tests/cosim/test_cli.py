"""``wmr-cosim`` through the FMUs, run as a user runs it: a subprocess per command."""

import json
import math
import zipfile
from pathlib import Path

import pytest
from fmpy.util import read_csv

import cli_runner
from wmr_ismc.cosim.commands import compare
from wmr_ismc.cosim.records import metrics
from wmr_ismc.fmu_src import native_build
from wmr_ismc.cosim.records.run_figures import RUN_FIGURES

pytestmark = pytest.mark.fmu

FIGURES = [f"{stem}.png" for stem in RUN_FIGURES]


def run_cli(*args, cwd):
    # a bare environment: nothing of this shell's is needed
    return cli_runner.run_cli(*args, cwd=cwd, env={"PATH": "/usr/bin:/bin", "MPLBACKEND": "Agg"})


def _check_summary(out, engine):
    data = read_csv(out / "results.csv")
    summary = json.loads((out / "summary.json").read_text())
    for key, value in metrics.summarize(data, tau_max=0.7).items():
        if math.isnan(value):
            assert summary[key] is None, key
        else:
            assert summary[key] == pytest.approx(value, rel=1e-12, abs=1e-15), key
    assert summary["engine"] == engine
    return data


@pytest.mark.parametrize("engine", ["fmpy", "libcosim"])
def test_run_through_the_fmus_writes_results_summary_and_figures(fmu_paths, tmp_path, engine):
    out = tmp_path / "out"
    done = run_cli("run", "--engine", engine, "--stop", "2", "--out", str(out),
                   "--fmu-dir", str(Path(fmu_paths["ssp"]).parent.parent), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    data = _check_summary(out, engine)
    assert data.dtype.names[0] == "time" and len(data) == 201
    for name in FIGURES:
        assert (out / name).stat().st_size > 10_000, name


def test_bare_run_builds_the_fmus_and_runs_paper_circle(tmp_path):
    done = run_cli("run", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    runtime = "native" if native_build.available() else "python"  # the default, or its fallback
    assert {p.name for p in (tmp_path / "build" / "fmus" / runtime).iterdir()} >= {"WMRController.fmu", "WMRPlant.fmu",
                                                                                   "WMRSystem.ssp"}
    out = tmp_path / "results" / "paper-circle"
    data = _check_summary(out, "fmpy")
    assert data["time"][-1] == 40.0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["runtime"] == runtime
    assert summary["pos_err_late_max_m"] < 0.01  # the paper's claim, measured through the FMUs


def test_compare_writes_a_run_per_variant_overlays_and_a_table(fmu_paths, tmp_path):
    out = tmp_path / "cmp"
    done = run_cli("compare", "--stop", "1", "--out", str(out), "--fmu-dir", str(Path(fmu_paths["ssp"]).parent.parent),
                   cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    text = (out / "comparison.md").read_text()
    runtime = json.loads((out / "damped" / "summary.json").read_text())["runtime"]
    assert f"Engine fmpy, {runtime} FMUs (FMI 2.0)," in text  # what ran, the FMI version included
    (rows,) = cli_runner.markdown_tables(text)
    header, body = rows[0], {row[0]: dict(zip(rows[0], row)) for row in rows[2:]}
    assert list(body) == [variant.name for variant in compare.VARIANTS]
    assert {"late position error (mm)", "settled < 1 cm (s)", "max \\|v\\| (m/s)", "torque excess (N m s)"} <= set(header)
    for variant in body:
        _check_summary(out / variant, "fmpy")
        summary = json.loads((out / variant / "summary.json").read_text())
        assert float(body[variant]["max \\|v\\| (m/s)"]) == pytest.approx(summary["v_abs_max_mps"], rel=5e-4)
        has_observer = summary["observer"] and summary["controller"] != "baseline"
        assert (body[variant]["late observer error (N m)"] == "n/a") == (not has_observer), variant
        assert f"- `{variant}`: " in text  # each variant described
    # paper-circle sets the printed law and gains itself: its own controller and `printed` are one run
    assert "`full` and `printed` ran identically" in text and "which the scenario already has" in text
    assert (out / "cmp_trajectory.png").is_file() and (out / "cmp_torque_right.png").is_file()


def test_info_and_validate(fmu_paths, tmp_path):
    done = run_cli("info", str(fmu_paths["plant"]), cwd=tmp_path)
    assert done.returncode == 0 and "WMRPlant" in done.stdout and "tau.right" in done.stdout
    done = run_cli("validate", str(fmu_paths["plant"]), str(fmu_paths["controller"]), cwd=tmp_path)
    assert done.returncode == 0, done.stdout
    assert done.stdout.count(": valid") == 2
    broken = tmp_path / "broken.fmu"
    with zipfile.ZipFile(broken, "w") as zf:
        zf.writestr("modelDescription.xml", "<fmiModelDescription/>")
    done = run_cli("validate", str(fmu_paths["plant"]), str(broken), cwd=tmp_path)
    assert done.returncode == 1
    assert f"{broken}:" in done.stdout and "problem" in done.stdout
    # info on a file that is not an FMU or not there: the reason in one line, no traceback
    truncated = tmp_path / "truncated.fmu"
    truncated.write_bytes(Path(fmu_paths["plant"]).read_bytes()[:100])
    for path, reason in ((truncated, "is not an FMU: an FMU is a zip archive"), (tmp_path / "gone.fmu", "no such file")):
        done = run_cli("info", str(path), cwd=tmp_path)
        assert done.returncode == 1 and reason in done.stderr and "Traceback" not in done.stderr, done.stderr

