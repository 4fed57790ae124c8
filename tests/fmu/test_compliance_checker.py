"""Every FMI 2.0 FMU in the FMU Compliance Checker (2.0.4): its default step, 1 ms and 20 ms.

The checker validates the model description and simulates each interface the FMU has (the native plant:
Model Exchange too) with its inputs at their start values. What must hold: exit 0, no error or fatal
line from the checker or the FMU, output rows to the stop time, and the controller's step-bound warning
where the step is above the bound. At the default step (stopTime/500 = 80 ms) the lone controller
diverges (its inputs never move, its integrators wind up) and discards a step (at 1.2 s): the checker
then asks fmi2GetRealStatus(fmi2LastSuccessfulTime) and fmi2GetBooleanStatus(fmi2Terminated), and
ends the run there, as the FMU asks, without an error.
"""

import pytest

from wmr_ismc.controller import DEFAULTS
from wmr_ismc.controller.step_bound import STEP_WARNING, largest_sample_period

import importers
from lone_controller import divergence_start

STEPS = ("default", 0.001, 0.02)
KEYS = [(runtime, key) for runtime in ("native", "python") for key in ("controller", "plant", "reference")]
BOUND = largest_sample_period(DEFAULTS)[0]


@pytest.mark.fmu
@pytest.mark.parametrize("step", STEPS, ids=str)
@pytest.mark.parametrize("runtime, key", KEYS)
def test_the_compliance_checker_runs_every_fmu_without_an_error(runtime, key, step, native_fmu_paths,
                                                                native_fmi3_paths, fmu_paths, tmp_path):
    checker = importers.tool("fmuCheck")
    fmu = importers.fmus(native_fmu_paths, native_fmi3_paths, fmu_paths, versions=(2,))[runtime, 2, key]
    h = importers.STOP_TIME / 500 if step == "default" else step
    # the pythonfmu FMUs at 1 ms for a tenth of the experiment: the same calls, 4,000 steps of Python, not 40,000
    stop = importers.STOP_TIME / 10 if runtime == "python" and step == 0.001 else importers.STOP_TIME
    command = [checker, "-l", "4", "-n", "0", "-s", repr(stop), "-t", str(tmp_path), "-o", str(tmp_path / "out.csv")]
    code, log = importers.run([*command, *(() if step == "default" else ("-h", repr(step))), str(fmu)], runtime, tmp_path)
    print(log[-3000:])
    assert code == 0, log[-3000:]
    lines = log.splitlines()
    assert not [line for line in lines if "[ERROR]" in line or "[FATAL]" in line or "status:Error" in line], log
    assert "Checker reported:" in log and "0 Error(s)" in log.split("Checker reported:")[1]
    warned = [line for line in lines if "logStatusWarning" in line and STEP_WARNING in line]
    assert len(warned) == (1 if key == "controller" and h > BOUND else 0), warned
    if warned:
        assert f"wmr-cosim tune --step {h:g}" in warned[0]
    times = importers.times(tmp_path / "out.csv")
    if key == "controller" and step == "default":  # the lone controller diverges at 80 ms and asks to stop
        start = divergence_start(h)
        assert "the loop has diverged" in log and f"FMU requests to terminate simulation at time {start:g}" in log, log
        assert times[-1] == pytest.approx(start + h)  # the checker writes the row of the refused step's end
    else:
        assert times[-1] == pytest.approx(stop) and "Simulation finished successfully" in log
