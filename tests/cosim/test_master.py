"""The fmpy co-simulation master: equal to the in-process runner, wiring checked before t = 0,
failures reported with a partial result, SSPs read safely, libcosim as a cross-check."""

import glob
import math
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.util import read_csv

from wmr_ismc.cosim.engine import inprocess, instances
from wmr_ismc.cosim.engine import libcosim as libcosim_engine
from wmr_ismc.cosim.engine import master
from wmr_ismc.cosim.records import csv_file as results
from wmr_ismc.cosim.config import scenario
from wmr_ismc.cosim.engine.master import Connection, FmuError, SspError, WiringError

pytestmark = pytest.mark.fmu


def _rows(run, *args, **kwargs):
    rows = []
    run(*args, on_row=lambda t, values: rows.append((t, *values)), **kwargs)
    return np.array(rows)


def _fmus(fmu_paths):
    return {"controller": fmu_paths["controller"], "plant": fmu_paths["plant"]}


def _temp_dirs():
    """The master's temporary folders: an SSP's extraction, and the FMUs extracted for the idle instances."""
    return {path for prefix in ("wmr-master-", "wmr-fmus-")
            for path in glob.glob(str(Path(tempfile.gettempdir()) / f"{prefix}*"))}


def test_cosimulation_equals_the_inprocess_runner(fmu_paths):
    sc = scenario.load("paper-circle").replace(stop_time=3.0)
    reference = _rows(inprocess.run, sc)
    through_fmus = _rows(master.run, sc, fmus=_fmus(fmu_paths))
    through_ssp = _rows(master.run, sc, ssp=fmu_paths["ssp"])
    assert through_fmus.shape == reference.shape == (301, 1 + len(inprocess.RECORDED))
    # same step and Gauss-Seidel plant -> controller: the FMU layer adds nothing
    assert np.abs(through_fmus - reference).max() <= 1e-9
    assert np.abs(through_ssp - reference).max() <= 1e-9


def test_scenario_parameters_reach_both_fmus(fmu_paths):
    sc = scenario.load("paper-circle").replace(stop_time=0.5, plant={"initial.x": 0.7},
                                               controller={"trajectory.radius": 3.0})
    rows = _rows(master.run, sc, ssp=fmu_paths["ssp"])
    names = ("time",) + inprocess.RECORDED
    assert rows[0, names.index("pose.x")] == 0.7
    assert rows[0, names.index("reference.x")] == pytest.approx(3.0)  # circle of radius 3 at phase 0


def test_jacobi_delays_the_controller_by_one_step_and_libcosim_agrees(fmu_paths):
    sc = scenario.load("paper-circle").replace(stop_time=1.0, record_interval=0.001)
    gauss_seidel = _rows(master.run, sc, fmus=_fmus(fmu_paths))
    jacobi = _rows(master.run, sc, fmus=_fmus(fmu_paths), algorithm="jacobi")
    libcosim = _rows(libcosim_engine.run, sc, fmu_paths["ssp"])
    x = 1 + inprocess.RECORDED.index("error.x")
    assert np.abs(jacobi[:, x] - gauss_seidel[:, x]).max() > 1e-6  # the orderings differ ...
    assert np.abs(libcosim - jacobi).max() <= 1e-9  # ... and libcosim is Jacobi


@pytest.mark.parametrize("change, message", [
    (lambda c: [Connection("plant", "pose.q", "controller", "pose.x") if x.input == "pose.x" else x for x in c],
     r"unknown variable plant\.pose\.q"),
    (lambda c: [Connection("plant", "tau.right", "controller", "pose.x") if x.input == "pose.x" else x for x in c],
     r"plant\.tau\.right has causality 'input', not 'output'"),
    (lambda c: [Connection("controller", "saturated", "plant", "tau.right") if x.input == "tau.right" else x
                for x in c],
     r"type mismatch, controller\.saturated is Boolean but plant\.tau\.right is Real"),
    (lambda c: [x for x in c if x.input != "tau_applied.left"],
     r"input controller\.tau_applied\.left is not connected"),
])
def test_wiring_errors_name_the_variable_before_t0(fmu_paths, change, message):
    from fmpy import read_model_description
    descriptions = {k: read_model_description(str(p)) for k, p in _fmus(fmu_paths).items()}
    connections = change(list(master.connect_by_name(descriptions)))
    rows = []
    with pytest.raises(WiringError, match=message):
        master.simulate(_fmus(fmu_paths), 1.0, 0.001, connections, order=["plant", "controller"],
                        record=["pose.x"], on_row=lambda t, v: rows.append(t))
    assert rows == []


def test_unknown_parameter_and_recorded_variable_are_wiring_errors(fmu_paths):
    with pytest.raises(WiringError, match=r"unknown variable plant\.robot\.colour"):
        master.simulate(_fmus(fmu_paths), 1.0, 0.001, parameters={"plant": {"robot.colour": 1.0}})
    with pytest.raises(WiringError, match="'pose.z' is in no component"):
        master.simulate(_fmus(fmu_paths), 1.0, 0.001, record=["pose.z"],
                        parameters={"controller": master.controller_values({})})
    with pytest.raises(WiringError, match=r"controller\.law is String"):
        master.simulate(_fmus(fmu_paths), 1.0, 0.001, parameters={"controller": {"law": 1.0}})


def test_failing_fmu_mid_run_keeps_a_partial_csv_and_names_fmu_time_and_log(fmu_paths, tmp_path):
    # a reference trajectory that ends at t = 1 s: the controller FMU fails when it samples past it
    t = np.arange(0.0, 1.0 + 1e-9, 0.01)
    np.savetxt(tmp_path / "short.csv", np.column_stack([t, 2 * np.cos(0.3 * t), 2 * np.sin(0.3 * t)]),
               delimiter=",")
    (tmp_path / "short.toml").write_text('stop_time = 3.0\n[controller.trajectory]\nkind = "csv"\n'
                                         'file = "short.csv"\n[plant.initial]\nx = 2.0\ny = 0.0\ntheta = 1.5707963\n')
    sc = scenario.load(tmp_path / "short.toml")  # the run command's parameter check would refuse it
    before = _temp_dirs()
    with pytest.raises(FmuError) as caught, results.CsvWriter(tmp_path / "results.csv", inprocess.RECORDED) as out:
        master.run(sc, fmus=_fmus(fmu_paths), on_row=out.write)
    error = caught.value
    assert error.component == "controller"
    assert error.time == pytest.approx(1.0)  # the step from t = 1 s samples the reference at 1.001 s
    assert "fmi2DoStep returned discard at t = 1 s" in str(error)
    assert "1.001 s is outside the trajectory samples" in str(error)  # what the FMU logged
    partial = read_csv(tmp_path / "results.csv")  # readable by fmpy
    assert partial["time"][0] == 0.0 and partial["time"][-1] == pytest.approx(1.0)
    assert np.isfinite(partial["pose.x"]).all()
    instances.release()  # the failed instance is freed; the plant's is kept for the next run until released
    assert _temp_dirs() <= before  # then the extracted FMUs are removed


def _zip(path, members):
    with zipfile.ZipFile(path, "w") as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return path


def test_ssp_with_a_path_outside_the_archive_is_refused(tmp_path):
    bad = _zip(tmp_path / "bad.ssp", {"SystemStructure.ssd": "<x/>", "../evil.txt": "x"})
    with pytest.raises(SspError, match=r"refusing zip member '\.\./evil\.txt'"):
        master.read_ssp(bad, tmp_path / "x")
    absolute = _zip(tmp_path / "abs.ssp", {"/etc/evil": "x"})
    with pytest.raises(SspError, match="absolute paths"):
        master.read_ssp(absolute, tmp_path / "y")
    assert not (tmp_path / "evil.txt").exists()


def test_ssd_with_a_doctype_is_refused(tmp_path):
    ssd = '<?xml version="1.0"?><!DOCTYPE x [<!ENTITY a "aaaa">]><x>&a;</x>'
    bad = _zip(tmp_path / "bomb.ssp", {"SystemStructure.ssd": ssd})
    with pytest.raises(SspError, match="DOCTYPE or ENTITY"):
        master.read_ssp(bad, tmp_path / "x")


def test_ssp_of_the_build_gives_components_connections_and_bindings(fmu_paths, tmp_path):
    system = master.read_ssp(fmu_paths["ssp"], tmp_path / "x")
    assert set(system.components) == {"controller", "plant"}
    assert Connection("plant", "pose.x", "controller", "pose.x") in system.connections
    assert Connection("controller", "tau.left", "plant", "tau.left") in system.connections
    assert len(system.connections) == 9  # 7 measurements and 2 torques
    assert math.isclose(system.parameters["plant"]["initial.x"], 1.5)
    assert system.step == pytest.approx(0.001)
