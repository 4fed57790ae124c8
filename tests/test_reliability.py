"""Reliability: random FMI call sequences, faults in the master, hostile files, determinism.

Everything that can crash the process (an FMU's C wrapper, a deliberately broken FMU) runs
in a subprocess, so that a crash is a failed assertion on its exit code and not a dead
test runner. The fuzzer is tests/fuzz_driver.py (its docstring has the table of allowed
statuses); benchmarks/bench_reliability.py runs it at 10,000 sequences per FMU.
"""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from test_fmu import HOST, run_host

pytestmark = pytest.mark.fmu

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def _host(script, fmu_paths, tmp_path, timeout=60):
    """Run ``script`` after the ctypes host of test_fmu.py; returns its JSON output."""
    rc, stdout, stderr = run_host(HOST + script, {"controller": str(fmu_paths["controller"]),
                                                  "plant": str(fmu_paths["plant"])}, tmp_path, timeout=timeout)
    assert rc == 0, f"the host crashed (rc {rc}): {stderr}"
    return json.loads(stdout)


# -- regressions found by the fuzzer -------------------------------------------------------------

HUGE_STEP = r'''
args = json.loads(sys.argv[1])
s = FMU(args["plant"], "plant")
s.init()
s.call("fmi2ExitInitializationMode")
print(json.dumps({"statuses": [s.step(0.0, 1.6e167), s.step(0.0, 1e-3)], "errors": s.errors()}))
'''


def test_a_huge_plant_step_is_refused_instead_of_hanging(fmu_paths, tmp_path):
    # h / solver.max_step RK4 substeps: 1.6e170 of them hung the host before the limit
    result = _host(HUGE_STEP, fmu_paths, tmp_path, timeout=30)
    assert result["statuses"] == [2, 2]  # discard, then latched
    assert any("more than 1000000 RK4 substeps" in e for e in result["errors"]), result["errors"]


EXIT_TWICE = r'''
args = json.loads(sys.argv[1])
s = FMU(args["controller"], "controller")
s.init()
s.call("fmi2ExitInitializationMode")
statuses = [s.step(0.0, 1e-3), s.call("fmi2ExitInitializationMode"), s.step(1e-3, 1e-3)]
print(json.dumps({"statuses": statuses, "errors": s.errors()}))
'''


def test_a_second_exit_initialization_mode_is_an_error_not_a_silent_restart(fmu_paths, tmp_path):
    # before the fix it rebuilt the controller and moved its time back to the start
    result = _host(EXIT_TWICE, fmu_paths, tmp_path)
    assert result["statuses"] == [0, 0, 2]
    assert any("already initialised" in e for e in result["errors"]), result["errors"]


# -- interface fuzzing -----------------------------------------------------------------------------

FUZZ_EXAMPLES = 250  # per FMU in CI, about 2 s each; the benchmark runs 10,000


@pytest.mark.parametrize("key", ["controller", "plant"])
def test_random_fmi_call_sequences_are_answered_as_fmi_and_pythonfmu_allow(fmu_paths, tmp_path, key):
    report = tmp_path / "report.json"
    command = [sys.executable, str(HERE / "fuzz_driver.py"), str(fmu_paths[key]), "--seed", "20240613",
               "--examples", str(FUZZ_EXAMPLES), "--report", str(report), "--journal", str(tmp_path / "last.json")]
    out = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert out.returncode in (0, 1), f"the fuzzed host crashed (rc {out.returncode}) on the sequence in " \
                                     f"{tmp_path / 'last.json'}: {out.stderr[-2000:]}"
    result = json.loads(report.read_text())
    assert result["failures"] == 0, json.dumps(result["first_failures"], indent=1)
    assert result["examples"] == FUZZ_EXAMPLES
    statuses = result["statuses"]
    # the sequences reach stepping, refusals and state handling, not just the first calls
    assert statuses["fmi2DoStep ok"] > 20 and statuses["fmi2DoStep discard"] > 50
    assert statuses["fmi2SetFMUstate ok"] > 10 and statuses["fmi2Reset ok"] > 5
    assert not any(s.split()[-1] in ("error", "fatal") for s in statuses)
