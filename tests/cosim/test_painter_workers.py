"""How many processes a painter draws in when its caller does not say: $WMR_FIGURE_WORKERS if set (a whole number,
at least 1), else side by side unless the machine is crowded (cosim/records/painter.py's default_workers)."""

import os

import pytest

from wmr_ismc.cosim.records import painter


@pytest.mark.parametrize("chosen, processes", [("1", 1), ("3", 3)])
def test_the_chosen_number_of_painting_processes_is_used_whatever_the_load(monkeypatch, chosen, processes):
    monkeypatch.setenv(painter.WORKERS_VARIABLE, chosen)
    with painter.Painter() as figures:
        assert figures.workers == processes
        assert (figures.pool is None) == (processes == 1)  # one: drawn in this process, no pool started


@pytest.mark.parametrize("chosen", ["0", "-2", "two", "1.5"])
def test_a_number_of_painting_processes_that_is_not_a_whole_number_from_1_up_is_refused(monkeypatch, chosen):
    monkeypatch.setenv(painter.WORKERS_VARIABLE, chosen)
    with pytest.raises(ValueError, match=rf"\$WMR_FIGURE_WORKERS must be a whole number .* got '{chosen}'"):
        painter.default_workers()


def test_without_a_choice_the_figures_are_drawn_side_by_side_unless_the_machine_is_crowded(monkeypatch):
    monkeypatch.delenv(painter.WORKERS_VARIABLE, raising=False)
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    side_by_side = min(painter.MAX_WORKERS, usable + 1)
    # below 1.5 runnable processes per CPU: one process per CPU and the one that imports; from there on, one
    for load, expected in ((0.0, side_by_side), (1.49 * usable, side_by_side), (1.5 * usable, 1), (usable + 5.0, 1)):
        monkeypatch.setattr(os, "getloadavg", lambda load=load: (load, load, load))
        assert painter.default_workers() == expected, load
