"""A sweep sends its cases in batches (cosim/sweep/execute.py's batches, worker.run_batch): every case once, in
order, and a batch's rows are those of its cases run one by one on fresh FMU instances."""

import tempfile
from pathlib import Path

import pytest

from wmr_ismc.cosim import sweep
from wmr_ismc.cosim.config import scenario
from wmr_ismc.cosim.engine import instances
from wmr_ismc.cosim.sweep import execute as sweep_execute
from wmr_ismc.cosim.sweep import worker as sweep_worker


@pytest.mark.parametrize("cases, workers, per_batch", [(200, 2, 13), (5, 2, 1), (17, 1, 3), (1, 4, 1)])
def test_batches_hold_every_case_once_in_order_about_eight_a_worker(cases, workers, per_batch):
    todo = list(range(cases))
    batches = sweep_execute.batches(todo, workers)
    assert [case for batch in batches for case in batch] == todo
    assert max(len(b) for b in batches) == per_batch  # ceil(cases / (8 workers)), worked out by hand
    assert len(batches) <= 8 * workers


@pytest.mark.fmu
def test_a_batch_s_rows_are_its_cases_rows_run_one_by_one(native_fmu_paths, tmp_path, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # where the worker writes the FMUs
    spec = sweep.parse_spec('[parameters.x0]\ntargets = ["plant.initial.x"]\nvalues = [-1.0, 0.5, 1.5, 3.0]',
                            name="x0")
    files = {key: sweep_execute.file_entry(native_fmu_paths[key]) for key in sweep.FMU_NAMES}
    tasks = [sweep_worker.task_of(case, spec, "native")
             for case in sweep.cases(spec, scenario.load("paper-circle").replace(stop_time=5.0))]
    alone = []
    for task in tasks:  # each on instances of its own
        instances.release()
        alone.append(sweep.run_case(task, files))
    together = sweep_worker.run_batch(tasks, files)
    for row, expected in zip(together, alone):
        assert {k: v for k, v in row.items() if k != "wall_time_s"} == \
            {k: v for k, v in expected.items() if k != "wall_time_s"}
    assert len({row["pos_err_late_max_m"] for row in together}) == len(tasks)  # the cases differ
    assert not list(Path(tmp_path).rglob("wmr-fmus-*"))  # the batch freed its instances and their files
