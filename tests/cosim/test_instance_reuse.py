"""FMU instances kept for the next run (cosim/engine/instances.py): a reused instance runs bit for bit as a fresh
one, a parameter set in one run does not reach the next, and only this project's FMUs that ran without an
error are reused.

Each check compares against a run on freshly instantiated FMUs (after ``instances.release()``), which is how
every run was made before instances were kept.
"""

import zipfile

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
