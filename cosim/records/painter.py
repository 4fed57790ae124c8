"""Figures drawn in other processes: several at once, the first of those started before the caller needs it.

A command that writes figures opens a :class:`Painter` before it simulates. The painter starts one
process at once, which imports the figure modules (matplotlib: a quarter of a second of a CPU) while
the caller goes on with its run. When the figures are asked for (:meth:`Painter.draw`, each a
module-level function of its data and its file, named ``"module:function"`` so that the caller never
imports matplotlib itself), that process draws them together with helpers it forks from itself, its
imports done, one per further CPU: the figures of a run take the time of a few of them. The arrays a
figure shows reach the painting processes as one .npy file per array (:meth:`Painter.share`), not
pickled into every figure's arguments.

The first painting process is forked from the caller where that is safe (on Linux, from a process without
other threads), else started by multiprocessing's forkserver (a process with threads, macOS) or spawn
(Windows). With one worker (``workers=1``, a single CPU,
a crowded machine, or ``$WMR_FIGURE_WORKERS=1``: :func:`default_workers`) the figures are drawn in the calling
process, one after the other, as they are asked for.
"""

import contextlib
import importlib
import multiprocessing
import os
import shutil
import sys
import tempfile
import threading
import uuid
import weakref
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

import numpy as np

MAX_WORKERS = 4  # a run has 9 figures, an analysis 7 per law: more processes would mostly wait for each other
# runnable processes per CPU (load average) from which the figures are drawn in the command's process: measured
# on 2 CPUs, a run's figures in 3 processes took 0.68 of the time in one at load 1.8, 1.15 of it at load 5.8
CROWDED = 1.5
WORKERS_VARIABLE = "WMR_FIGURE_WORKERS"  # the painting processes, chosen (CI: 1), instead of by the load
FIGURES = (f"{__package__}.plots",)  # the module of a run's figures


def default_workers():
    """``$WMR_FIGURE_WORKERS`` if set; else, while the load average of the last minute is below
    :data:`CROWDED` runnable processes per CPU this process may use, one more than those CPUs (the first
    painting process imports while the others draw), at most :data:`MAX_WORKERS`; on a more crowded machine
    one, which draws in this process: there more processes wait behind the others' work and add their
    start for nothing (docs/performance.md measures both)."""
    chosen = os.environ.get(WORKERS_VARIABLE)
    if chosen:
        if not chosen.isdigit() or int(chosen) < 1:
            raise ValueError(f"${WORKERS_VARIABLE} must be a whole number of processes, at least 1 (1: the figures "
                             f"drawn in the command's process), got {chosen!r}; unset it to follow the load")
        return int(chosen)
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    busy = os.getloadavg()[0] if hasattr(os, "getloadavg") else 0.0  # Windows has no load average
    return min(MAX_WORKERS, usable + 1) if busy < CROWDED * usable else 1


def _context(first, preload=()):
    """The start method of the first painting process (``first``) or of its helpers: forked where that is safe
    (from a process of one thread on Linux; the helpers from the first painting process, which has no other),
    else from a server that imported ``preload`` (forkserver), else spawned."""
    methods = multiprocessing.get_all_start_methods()
    if "fork" in methods and (not first or (sys.platform.startswith("linux") and threading.active_count() == 1)):
        return multiprocessing.get_context("fork")
    if "forkserver" in methods:
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(["__main__", *preload])  # used when this process starts its server
        return context
    return multiprocessing.get_context("spawn")


def call(function, *args, **kwargs):
    """Call the function named ``"module:name"``."""
    module, _, name = function.partition(":")
    return getattr(importlib.import_module(module), name)(*args, **kwargs)


def _import(modules):
    for module in modules:
        importlib.import_module(module)


class Shared:
    """An array saved for the painting processes: pickles as its file, unpickles as the array."""

    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        return np.load, (self.path,)


# in the first painting process: the pool of its helpers, forked at its first batch of figures
_helpers = None


def _draw_batch(jobs, helpers):
    """Draw ``jobs`` (function, args, kwargs) here and in ``helpers`` processes forked from here; their results
    in order. A job no helper has started yet is drawn here (cancelled there), so none waits for a busy one."""
    global _helpers
    if _helpers is None and helpers > 0:
        _helpers = ProcessPoolExecutor(helpers, mp_context=_context(first=False))
    if _helpers is None:
        return [call(function, *args, **kwargs) for function, args, kwargs in jobs]
    futures = [_helpers.submit(call, function, *args, **kwargs) for function, args, kwargs in jobs]
    here = {}  # from the last job back, while the helpers take them from the first on
    for k in reversed(range(len(jobs))):
        if futures[k].cancel():
            function, args, kwargs = jobs[k]
            here[k] = call(function, *args, **kwargs)
    return [here[k] if k in here else future.result() for k, future in enumerate(futures)]


def _close_helpers():
    global _helpers
    if _helpers is not None:
        _helpers.shutdown(wait=True, cancel_futures=True)
        _helpers = None


def _stop(pool, folder):
    if pool is not None:
        try:
            with contextlib.suppress(BrokenProcessPool):  # a painting process that died has no helpers left
                pool.submit(_close_helpers).result()
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
    if folder is not None:
        shutil.rmtree(folder, ignore_errors=True)


class Painter:
    """Draws figures in ``workers`` processes (default :func:`default_workers`), or here for one.

    ``preload``: the modules of the figure functions, which the first painting process imports as it starts.
    """

    def __init__(self, workers=None, preload=FIGURES):
        self.workers = default_workers() if workers is None else workers
        if self.workers < 1:
            raise ValueError(f"workers must be at least 1, got {self.workers!r}")
        self.pool, self.folder, self.batch, self.pending = None, None, [], []
        if self.workers > 1:
            self.pool = ProcessPoolExecutor(1, mp_context=_context(True, preload), initializer=_import,
                                            initargs=(tuple(preload),))
            self.pool.submit(os.getpid)  # started now: it imports while the caller works
        self.folder = Path(tempfile.mkdtemp(prefix="wmr-figures-")) if self.pool is not None else None
        # a painter its caller drops (an error before the figures) stops its processes and removes its files
        self._finalizer = weakref.finalize(self, _stop, self.pool, self.folder)

    def share(self, array):
        """``array`` as a figure function's argument: a :class:`Shared` file for other processes, or itself here."""
        if self.pool is None:
            return array
        path = self.folder / f"{uuid.uuid4().hex}.npy"
        np.save(path, np.asarray(array), allow_pickle=False)
        return Shared(path)

    def draw(self, function, *args, **kwargs):
        """Ask for a figure: ``function(*args, **kwargs)``, ``function`` named ``"module:name"`` (a module-level
        function that returns what it wrote). Drawn at once here, else with the others at :meth:`send`."""
        if self.pool is None:
            self.pending.append([call(function, *args, **kwargs)])
        else:
            self.batch.append((function, args, kwargs))

    def send(self):
        """Start drawing the figures asked for so far; the caller goes on meanwhile."""
        if self.batch:
            self.pending.append(self.pool.submit(_draw_batch, self.batch, self.workers - 1))
            self.batch = []

    def finish(self):
        """What every figure asked for since the last call returned, in order (an error of one is raised here)."""
        self.send()
        pending, self.pending = self.pending, []
        return [result for item in pending for result in (item if isinstance(item, list) else item.result())]

    def close(self):
        """Stop the painting processes (after their figures) and remove the shared files."""
        self.batch = []
        self._finalizer()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
