"""Figures drawn by a painter's processes (cosim/records/painter.py) are the figures drawn in this process, byte for
byte; an error in one reaches the caller; the arrays it shares arrive unchanged."""

import numpy as np
import pytest

from wmr_ismc.cosim.records import painter, run_figures

from made_up_runs import TAU_MAX, made_up_run


def test_a_painter_s_processes_write_the_same_files_as_this_process(tmp_path):
    data = made_up_run(joined=True)
    for folder in ("here", "there"):
        (tmp_path / folder).mkdir()
    here = run_figures.plot_run(data, tmp_path / "here", tau_max=TAU_MAX)
    with painter.Painter(workers=2) as figures:
        assert figures.pool is not None  # the figures go to other processes
        there = run_figures.plot_run(data, tmp_path / "there", tau_max=TAU_MAX, painter=figures)
    assert [p.name for p in here] == [p.name for p in there] == [f"{s}.png" for s in run_figures.RUN_FIGURES]
    for a, b in zip(here, there):
        assert a.read_bytes() == b.read_bytes(), a.name


def _fails(message):
    raise RuntimeError(message)


def test_an_error_of_a_figure_reaches_the_caller_when_it_asks_for_the_figures():
    with painter.Painter(workers=2) as figures:
        figures.draw(f"{__name__}:_fails", "a figure that cannot be drawn")
        with pytest.raises(RuntimeError, match="a figure that cannot be drawn"):
            figures.finish()


def _total(array):
    return float(np.sum(array["time"])), array.dtype.names


def test_a_shared_array_reaches_the_painting_processes_unchanged():
    data = made_up_run(n=501)
    with painter.Painter(workers=2) as figures:
        shared = figures.share(data)
        assert isinstance(shared, painter.Shared)
        figures.draw(f"{__name__}:_total", shared)
        (total, names), = figures.finish()
    assert names == data.dtype.names
    assert total == float(np.sum(data["time"]))
