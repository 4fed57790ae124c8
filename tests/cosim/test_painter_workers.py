"""How many processes a painter draws in when its caller does not say: $WMR_FIGURE_WORKERS if set (a whole number,
at least 1), else what the machine's load leaves idle (cosim/records/painter.py's default_workers)."""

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


def test_without_a_choice_the_painting_processes_are_the_cpus_the_load_leaves_idle(monkeypatch):
    monkeypatch.delenv(painter.WORKERS_VARIABLE, raising=False)
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    for load, expected in ((0.0, min(painter.MAX_WORKERS, usable + 1)), (usable + 5.0, 1)):
        monkeypatch.setattr(os, "getloadavg", lambda load=load: (load, load, load))
        assert painter.default_workers() == expected
