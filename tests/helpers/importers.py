"""The FMI standard's own importers for the tests: where they are, how to run them, what they wrote.

The FMU Compliance Checker (``$WMR_FMUCHECK``, its ``fmuCheck.linux64``) and Reference-FMUs' fmusim
(``$WMR_FMUSIM``) are found through those variables only: .ci/run sets them (to ../shared/tools/ beside
the clone, where that exists), and a user points them at their own builds. Without them the tests skip,
saying so. The pythonfmu FMUs need a shared libpython in the importer's process (docs/fmu.md, "What a
third-party tool needs"): it is preloaded where this interpreter has one.
"""

import csv
import os
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

TOOLS = {"fmuCheck": ("WMR_FMUCHECK", "the FMU Compliance Checker 2.0.4 (fmuCheck.linux64)"),
         "fmusim": ("WMR_FMUSIM", "Reference-FMUs' fmusim v0.0.39 (its run-time libraries: apt-get install "
                                  "libminizip1 libxml2 libsundials-cvode6)")}
STOP_TIME = 40.0  # the FMUs' DefaultExperiment


def tool(name):
    """The importer's path, or a skip that says which variable to set and what it must point at."""
    variable, what = TOOLS[name]
    path = os.environ.get(variable)
    if not path or not Path(path).is_file():
        pytest.skip(f"{variable} is not set to {what}: .ci/run sets it; point it at your own build to run these")
    probe = subprocess.run([path, "--version" if name == "fmusim" else "-v"], capture_output=True, text=True)
    if probe.returncode != 0 and name == "fmusim":
        pytest.skip(f"{path} does not start ({probe.stderr.strip()[:200]}): install {what}")
    return path


def environment(runtime):
    """The importer's environment: none of this interpreter's, and for a pythonfmu FMU its libpython preloaded."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "LD_PRELOAD"))}
    if runtime == "python":
        library = Path(sysconfig.get_config_var("LIBDIR") or "") / (sysconfig.get_config_var("LDLIBRARY") or "")
        if not sysconfig.get_config_var("Py_ENABLE_SHARED") or not library.is_file():
            pytest.skip(f"{sys.executable} has no shared libpython for a native host to preload")
        env.update(LD_PRELOAD=str(library), PYTHONHOME=sys.base_prefix)
    return env


def run(command, runtime, cwd):
    """(exit code, everything the importer printed) of one run."""
    done = subprocess.run(command, capture_output=True, text=True, env=environment(runtime), cwd=cwd, timeout=600)
    return done.returncode, done.stdout + done.stderr


def fmus(native_fmu_paths, native_fmi3_paths, fmu_paths, versions=(2, 3)):
    """{(runtime, FMI version, key): FMU path} of every FMU of ``versions`` (the pythonfmu ones are FMI 2.0)."""
    found = {}
    for runtime, fmi, paths in (("native", 2, native_fmu_paths), ("native", 3, native_fmi3_paths),
                                ("python", 2, fmu_paths)):
        if fmi in versions:
            found.update({(runtime, fmi, key): paths[key] for key in ("controller", "plant", "reference")})
    return found


def times(path):
    """The time column of an importer's CSV output."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return [float(row[0]) for row in rows[1:]]
