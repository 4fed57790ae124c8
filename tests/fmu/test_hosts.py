"""Third-party hosts run what `wmr-cosim run` runs: the `ecos` engine (PyPI ecospy) with a scenario SSP, and
the FMU container of PyPI fmu-manipulation-toolbox in sequential mode; paper-circle, native FMUs."""

import ctypes
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from wmr_ismc.cosim.config import scenario as scenarios
from wmr_ismc.cosim.engine import master
from wmr_ismc.fmu_src import build, description, ssp

pytestmark = pytest.mark.fmu
RECORD = {"pose.x": "plant", "pose.y": "plant", "pose.theta": "plant", "tau.right": "controller",
          "tau.left": "controller"}


def load_ecos():
    """ecospy, with the libtbb of PyPI's tbb loaded first: libecosc.so needs libtbb.so.12 but carries no
    search path to it, and the tbb wheel installs it into the environment's lib/, which the dynamic
    linker does not search. Loaded with global symbols, it satisfies the dependency without
    LD_LIBRARY_PATH."""
    ctypes.CDLL(os.path.join(sys.prefix, "lib", "libtbb.so.12"), mode=ctypes.RTLD_GLOBAL)
    import ecospy
    return ecospy


def _master_rows(sc, fmus, algorithm):
    rows = []
    master.run(sc, fmus={k: fmus[k] for k in ("controller", "plant")}, algorithm=algorithm, record=tuple(RECORD),
               on_row=lambda t, v: rows.append(list(v)))
    return np.array(rows)


def test_ecos_runs_the_scenario_ssp_like_the_jacobi_master(native_fmu_paths, tmp_path):
    ecospy = load_ecos()
    sc = scenarios.load("paper-circle")
    fmus = {Path(p).stem: p for p in native_fmu_paths.values() if str(p).endswith(".fmu")}
    ssp_path = build.build_scenario_ssps(tmp_path, fmus, sc.name, sc.controller, sc.plant, sc.step,
                                         sc.stop_time)["two"]
    sim = ecospy.EcosSimulation(ssp_path=str(ssp_path), step_size=sc.step)
    sim.init(parameter_set=sc.name)  # ecos applies the SSP's bindings only when told the set's name

    def read():
        return [sim.get_real(f"{component}::{name}") for name, component in RECORD.items()]

    rows = [read()]
    for _ in range(sc.steps // sc.record_every):
        sim.step(sc.record_every)
        rows.append(read())
    sim.terminate()
    # ecos keeps time as a running sum of steps, the master as t0 + k h: equal to rounding, not bit for bit
    assert np.abs(np.array(rows) - _master_rows(sc, native_fmu_paths, "jacobi")).max() <= 1e-10


def test_the_toolbox_container_in_sequential_mode_equals_the_gauss_seidel_master(native_fmu_paths, tmp_path):
    sc = scenarios.load("paper-circle")
    files = {"plant": "WMRPlant.fmu", "controller": "WMRController.fmu"}
    for key, name in files.items():
        (tmp_path / name).write_bytes(Path(native_fmu_paths[key]).read_bytes())
    links = [[files[source], output, files[target], input]
             for source, output, target, input in ssp.connections(
                 [("controller", "", description.controller_variables()), ("plant", "", description.plant_variables())])]

    def text(value):
        return ("true" if value else "false") if isinstance(value, bool) else repr(value) if isinstance(value, float) \
            else value

    start = [[files[key], name, text(value)] for key, values in (("controller", sc.controller), ("plant", sc.plant))
             for name, value in values.items()]
    # sequential: the FMUs step one after the other in this order, the plant first (the master's Gauss-Seidel)
    (tmp_path / "container.json").write_text(json.dumps({
        "name": "WMRContainer.fmu", "step_size": sc.step, "sequential": True, "auto_local": True,
        "fmu": [files["plant"], files["controller"]], "link": links, "start": start}))
    built = subprocess.run([str(Path(sys.executable).with_name("fmucontainer")), "-container", "container.json"],
                           cwd=tmp_path, capture_output=True, text=True)
    assert built.returncode == 0 and (tmp_path / "WMRContainer.fmu").is_file(), built.stdout + built.stderr
    # fmpy hosts the container in a process of its own, as a tool would: nothing this test process loaded
    # before (other builds of the same FMUs, other hosts' libraries) is in it
    names = [f"wmr{component}.{name}" for name, component in RECORD.items()]
    host = ("import sys, numpy; from fmpy import simulate_fmu; names = sys.argv[2:]; "
            f"r = simulate_fmu('WMRContainer.fmu', stop_time={sc.stop_time!r}, step_size={sc.step!r}, "
            f"output_interval={sc.record_interval!r}, output=names); "
            "numpy.save(sys.argv[1], numpy.array([r[n] for n in names]).T)")
    hosted = subprocess.run([sys.executable, "-c", host, "rows.npy", *names], cwd=tmp_path, capture_output=True,
                            text=True, timeout=600)
    assert hosted.returncode == 0, hosted.stderr[-3000:]
    rows = np.load(tmp_path / "rows.npy")
    assert np.abs(rows - _master_rows(sc, native_fmu_paths, "gauss-seidel")).max() <= 1e-12
