"""Every FMU in Reference-FMUs' fmusim (v0.0.39), which ends a run at the first status above fmi2OK.

Co-simulation of FMI 2.0 and 3.0 at 1 ms and 20 ms (above the controller's step bound, 19.7 ms for its
defaults), and the native plant's Model Exchange with CVode; the inputs stay at their start values.
What must hold: exit 0, no error or fatal line, output rows to the stop time, and the controller's
step-bound warning at 20 ms, logged while the step returns fmi2OK (fmi.warning_status = 'ok'), and the
tracking monitor's warning that the robot (which never moves here) has not converged. At
50 ms the lone controller diverges and discards a step: fmusim ends there, with the FMU's reason in its
log (after fmi2Discard it asks fmi2Terminated in FMI 2.0, and stops at any such status in FMI 3.0).
"""

import pytest

from wmr_ismc.controller import DEFAULTS
from wmr_ismc.controller.step_bound import STEP_WARNING, largest_sample_period

import importers
from lone_controller import divergence_start

BOUND = largest_sample_period(DEFAULTS)[0]
FMUS = [(runtime, fmi, key) for runtime, fmi in (("native", 2), ("native", 3), ("python", 2))
        for key in ("controller", "plant", "reference")]


def _simulate(fmu, runtime, tmp_path, *options):
    command = [importers.tool("fmusim"), *options, "--logging-on", "--log-level", "warning",
               "--output-file", str(tmp_path / "out.csv"), str(fmu)]
    code, log = importers.run(command, runtime, tmp_path)
    print(log[-3000:])
    return code, log, importers.times(tmp_path / "out.csv")


def _no_errors(log):
    return not [line for line in log.splitlines() if line.startswith(("[Error]", "[Fatal]"))]


@pytest.mark.fmu
@pytest.mark.parametrize("h", (0.001, 0.02), ids=str)
@pytest.mark.parametrize("runtime, fmi, key", FMUS)
def test_fmusim_cosimulates_every_fmu_to_the_stop_time(runtime, fmi, key, h, native_fmu_paths, native_fmi3_paths,
                                                       fmu_paths, tmp_path):
    fmu = importers.fmus(native_fmu_paths, native_fmi3_paths, fmu_paths)[runtime, fmi, key]
    code, log, times = _simulate(fmu, runtime, tmp_path, "--interface-type", "cs", "--output-interval", repr(h))
    assert code == 0 and _no_errors(log), log[-3000:]
    assert len(times) == round(importers.STOP_TIME / h) + 1 and times[-1] == pytest.approx(importers.STOP_TIME)
    warned = [line for line in log.splitlines() if line.startswith("[Warning]") and STEP_WARNING in line]
    assert len(warned) == (1 if key == "controller" and h > BOUND else 0), log[-3000:]
    if warned:
        assert f"wmr-cosim tune --step {h:g}" in warned[0]
    # the lone controller's robot never moves: its monitor says so once, monitor.converge_time after it was due
    lost = [line for line in log.splitlines() if line.startswith("[Warning]") and "has not come within" in line]
    assert len(lost) == (1 if key == "controller" else 0), log[-3000:]
    if lost:
        assert f"of the path {DEFAULTS['monitor.converge_time']:g} s after it was due to" in lost[0]


@pytest.mark.fmu
@pytest.mark.parametrize("fmi", (2, 3))
def test_fmusim_integrates_the_plants_model_exchange_with_cvode(fmi, native_fmu_paths, native_fmi3_paths,
                                                                fmu_paths, tmp_path):
    fmu = importers.fmus(native_fmu_paths, native_fmi3_paths, fmu_paths)["native", fmi, "plant"]
    code, log, times = _simulate(fmu, "native", tmp_path, "--interface-type", "me", "--solver", "cvode",
                                 "--output-interval", "0.02")
    assert code == 0 and _no_errors(log) and times[-1] == pytest.approx(importers.STOP_TIME), log[-3000:]


@pytest.mark.fmu
@pytest.mark.parametrize("runtime, fmi", (("native", 2), ("native", 3), ("python", 2)))
def test_fmusim_ends_at_the_discard_of_a_diverged_loop_with_its_reason(runtime, fmi, native_fmu_paths,
                                                                        native_fmi3_paths, fmu_paths, tmp_path):
    fmu = importers.fmus(native_fmu_paths, native_fmi3_paths, fmu_paths)[runtime, fmi, "controller"]
    code, log, times = _simulate(fmu, runtime, tmp_path, "--interface-type", "cs", "--output-interval", "0.05")
    start = divergence_start(0.05)
    assert f"the loop has diverged at t = {start + 0.05:.4g} s" in log and "wmr-cosim tune --step 0.05" in log, log[-3000:]
    assert times[-1] == pytest.approx(start)  # the last completed step: the discarded one is not recorded
    # FMI 2.0: the FMU asks to terminate (fmi2Terminated) and fmusim ends cleanly; FMI 3.0: fmusim stops at
    # the status itself and exits with it (2, fmi3Discard)
    assert code == (0 if fmi == 2 else 2), log[-3000:]
