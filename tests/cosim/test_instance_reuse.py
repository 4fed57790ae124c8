"""FMU instances kept for the next run (cosim/engine/instances.py): a reused instance runs bit for bit as a fresh
one, a parameter set in one run does not reach the next, and only this project's FMUs that ran without an
error are reused; a kept instance's messages reach its run's error whichever logger fmpy's logging proxy was
given last.

Each check compares against a run on freshly instantiated FMUs (after ``instances.release()``), which is how
every run was made before instances were kept.
"""

import gc
import zipfile

import fmpy
import numpy as np
import pytest

from wmr_ismc.cosim.config import scenario
from wmr_ismc.cosim.engine import instances, master

pytestmark = pytest.mark.fmu


@pytest.fixture
def counted(monkeypatch):
    """How many FMU instances are made (instantiated), by instance name."""
    made = {}

    class Counted(instances.Instance):
        def __init__(self, name, md, unzip_dir):
            made[name] = made.get(name, 0) + 1
            super().__init__(name, md, unzip_dir)

    monkeypatch.setattr(instances, "Instance", Counted)
    instances.release()
    yield made
    instances.release()


def _rows(fmus, sc, **kwargs):
    blocks = []
    master.run(sc, fmus=fmus, on_rows=lambda block: blocks.append(block.copy()), **kwargs)
    return np.concatenate(blocks)


def _pair(paths):
    return {"controller": paths["controller"], "plant": paths["plant"]}


@pytest.mark.parametrize("runtime", ["native", "native-fmi3", "python"])
def test_a_reused_instance_runs_as_a_fresh_one_and_forgets_the_last_runs_parameters(
        runtime, native_fmu_paths, native_fmi3_paths, fmu_paths, counted):
    paths = _pair({"native": native_fmu_paths, "native-fmi3": native_fmi3_paths, "python": fmu_paths}[runtime])
    plain = scenario.load("paper-circle").replace(stop_time=2.0 if runtime == "python" else 10.0)
    # another law, other gains and no disturbances: every one of them must be gone in the run after it
    other = plain.replace(controller={"law": "damped", "switch.observer": False},
                          plant={"disturbance.torque_scale": 0.0, "initial.x": 1.0})
    fresh = _rows(paths, plain)
    instances.release()
    fresh_other = _rows(paths, other)
    again = _rows(paths, plain)  # the instances of the run before, reset
    other_again = _rows(paths, other)
    assert counted == {"plant": 2, "controller": 2}  # instantiated for the first run and after the release only
    assert not np.array_equal(fresh, fresh_other)  # the two scenarios differ: the checks below can fail
    assert np.array_equal(again, fresh) and np.array_equal(other_again, fresh_other)


def test_an_instance_of_a_run_that_failed_is_not_reused(native_fmu_paths, counted, tmp_path):
    # a reference that ends at t = 1 s: the controller FMU refuses the step past it (fmi2Discard)
    t = np.arange(0.0, 1.0 + 1e-9, 0.01)
    np.savetxt(tmp_path / "short.csv", np.column_stack([t, 2 * np.cos(0.3 * t), 2 * np.sin(0.3 * t)]),
               delimiter=",")
    (tmp_path / "short.toml").write_text('stop_time = 3.0\n[controller.trajectory]\nkind = "csv"\n'
                                         'file = "short.csv"\n[plant.initial]\nx = 2.0\ny = 0.0\ntheta = 1.5707963\n')
    short = scenario.load(tmp_path / "short.toml")
    paths = _pair(native_fmu_paths)
    for _ in range(2):
        with pytest.raises(master.FmuError):
            _rows(paths, short)
    plain = scenario.load("paper-circle").replace(stop_time=1.0)
    _rows(paths, plain)
    # the controller failed twice: a new one each time and for the good run; the plant was reset and reused
    assert counted == {"controller": 3, "plant": 1}


def _foreign(fmu, folder):
    """The FMU with another generationTool in its model description: an FMU this project did not build."""
    copy = folder / fmu.name
    with zipfile.ZipFile(fmu) as source, zipfile.ZipFile(copy, "w", zipfile.ZIP_DEFLATED) as target:
        for item in source.infolist():
            data = source.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                assert instances.OWN_BUILD in text  # the FMU is ours before the change: the change is the cause
                data = text.replace(instances.OWN_BUILD, " + another tool").encode()
            target.writestr(item, data)
    return copy


def test_an_fmu_of_another_tool_is_instantiated_for_every_run(native_fmu_paths, counted, tmp_path):
    """Another tool's FMU may answer fmi2Reset with fmi2OK and keep its state: it is never reused."""
    paths = {"controller": _foreign(native_fmu_paths["controller"], tmp_path), "plant": native_fmu_paths["plant"]}
    sc = scenario.load("paper-circle").replace(stop_time=1.0)
    first = _rows(paths, sc)
    second = _rows(paths, sc)
    assert counted == {"controller": 2, "plant": 1}
    assert np.array_equal(first, second)


def test_a_kept_instance_reports_its_messages_after_a_younger_instance_was_freed(native_fmu_paths, counted, tmp_path):
    """fmpy's logging proxy calls the logger of the last instantiation for every FMI 2.0 instance: a kept
    instance made before a freed one must still have its messages, which an error names."""
    sc = scenario.load("paper-circle").replace(stop_time=1.0)
    _rows(_pair(native_fmu_paths), sc)  # the controller and plant kept
    foreign = {"controller": _foreign(native_fmu_paths["controller"], tmp_path), "plant": native_fmu_paths["plant"]}
    _rows(foreign, sc)  # the last instantiation: another tool's controller, freed at the end of its run
    gc.collect()
    # 0.08 s steps: the loop diverges, and the kept controller's step is discarded with the reason
    with pytest.raises(master.FmuError) as failure:
        _rows(_pair(native_fmu_paths), sc.replace(step=0.08, stop_time=2.0, record_interval=0.08))
    assert counted == {"controller": 2, "plant": 1}  # the third run's controller is the first run's, reset
    assert "the loop has diverged at t = 0.56 s" in str(failure.value)


def test_a_kept_instance_reports_its_messages_after_fmpy_simulated_with_its_own_logger(native_fmu_paths, counted):
    """fmpy.simulate_fmu with a logger points fmpy's logging proxy at that logger, which is gone when it returns:
    a kept instance points the proxy back before it runs again."""
    sc = scenario.load("paper-circle").replace(stop_time=1.0)
    _rows(_pair(native_fmu_paths), sc)
    fmpy.simulate_fmu(str(native_fmu_paths["plant"]), stop_time=0.01, output_interval=0.001,
                      logger=lambda *message: None)
    gc.collect()
    with pytest.raises(master.FmuError) as failure:
        _rows(_pair(native_fmu_paths), sc.replace(step=0.08, stop_time=2.0, record_interval=0.08))
    assert counted == {"controller": 1, "plant": 1}
    assert "the loop has diverged at t = 0.56 s" in str(failure.value)
