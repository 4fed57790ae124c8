"""FMU instances, and the idle ones kept for the next run: a run resets one (fmi2Reset, fmi3Reset)
instead of extracting, loading and instantiating its FMU again.

Extracting an FMU into a temporary folder and removing it afterwards, loading its library (fmpy
inspects the signature of every FMI function it binds) and instantiating it cost more than a
whole paper-circle run through the native FMUs (docs/performance.md); ``tune``, ``compare``, the
analysis' checks and a sweep worker run the same FMUs tens to hundreds of times in one process.
After a reset an instance is in the state of a fresh one, every variable at its start value: the
FMI standard's promise, which not every FMU keeps (a minimal FMU may answer fmi2Reset with fmi2OK
and change nothing), so only this project's FMUs are reused (:func:`reusable`: their model
description's generationTool names the build, ``fmu_src/``), whose reset a test checks bit for bit
on whole runs of both runtimes and FMI versions; any other FMU is instantiated for each run.

:func:`take` hands out an idle instance of the same FMU file content and instance name, reset,
or a new one; :func:`give_back` terminates an instance at the end of its run and keeps it for the
next if the run ended without an error of that FMU; a failed instance is freed. An FMU is known by
the sha256 of its file, so a copy of it at another path (an SSP's extraction, a sweep worker's copy)
reuses its instances and a rebuilt FMU gets new ones. Each process extracts each FMU once, into its own temporary folder
(made where :func:`tempfile.gettempdir` points when the first FMU is extracted), which
:func:`release` removes with the idle instances; it runs at exit.
"""

import atexit
import collections
import ctypes
import functools
import hashlib
import logging
import shutil
import tempfile
import threading
from pathlib import Path

from .errors import STATUS, FmuError
from .files import keep_pythonfmu_globals, safe_extract
from .fmi_api import api_of

# an FMU's messages are the master's to report: filters on its logger (the analysis' checks add one) see them
FMU_LOG = logging.getLogger(f"{__package__}.master")

# per instance; the tail (warnings aside, logged as they come) goes into the error of a failed run
LOG_LINES_KEPT = 20
IDLE_PER_FMU = 4  # idle instances kept per FMU and instance name (a run takes one; threads may run at once)
OWN_BUILD = " + fmu_src/"  # in the generationTool of every FMU this project builds (fmu_src/description.py)


class Instance:
    """One instantiated FMU with its raw FMI functions and a tail of its log."""

    def __init__(self, name, md, unzip_dir):
        self.name, self.md = name, md
        self.api = api_of(md)
        self.slave = self.api.slave_class(guid=md.guid, unzipDirectory=str(unzip_dir), instanceName=name,
                                          modelIdentifier=md.coSimulation.modelIdentifier)
        self.fn = self.slave._functions  # raw ctypes functions: return the status, never raise
        self.messages = collections.deque(maxlen=LOG_LINES_KEPT)
        self.alive = False
        keep_pythonfmu_globals(unzip_dir)
        try:
            self._callbacks = self.api.instantiate(self.slave, name, self._log)
        except Exception:  # fmpy raises a bare Exception when the instantiation returns NULL
            raise FmuError(name, f"{self.api.prefix}Instantiate", None, 0.0, self.messages) from None
        self.alive = True
        self.component = self.slave.component
        self.handle = ctypes.c_void_p(self.component)
        self.step_outputs = self.api.step_outputs()  # fmi3DoStep's output arguments, kept alive here

    def _log(self, status, text):
        """The instance's log, forwarded to logging: a warning as it comes, everything else at debug level and
        into the tail that the error of a failed call carries (so that a reason is said once, in the error)."""
        label = STATUS[status] if 0 <= status < len(STATUS) else str(status)
        warning = status == 1
        if not warning:
            self.messages.append(f"[{label}] {text}")
        FMU_LOG.log(logging.WARNING if warning else logging.DEBUG, "%s [%s] %s", self.name, label, text)

    def call(self, function, *args, time=0.0):
        """Call a raw FMI function, raising :class:`FmuError` on error, discard or fatal."""
        status = self.fn[function](self.component, *args)
        if status > 1:
            self.fail(function, status, time)
        return status

    def fail(self, function, status, time):
        if status >= 3:  # after error or fatal only the FreeInstance call is allowed
            self.alive = False
        raise FmuError(self.name, function, status, time, self.messages)

    def reset(self):
        """Back to the state of a fresh instance (fmiXReset); False if the FMU refused."""
        self.messages.clear()
        self.api.claim_logger()
        return self.fn[f"{self.api.prefix}Reset"](self.component) <= 1

    def close(self):
        self.fn[self.api.free_instance](self.component)
        self.slave.freeLibrary()


def reusable(md):
    """Whether instances of the FMU of model description ``md`` are reset and reused: this project's FMUs."""
    return OWN_BUILD in (md.generationTool or "")


@functools.lru_cache(maxsize=64)
def _digest(path, inode, size, mtime_ns):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def content_key(path):
    """The sha256 of an FMU file, read again only when the file changes (path, inode, size, time)."""
    stat = Path(path).stat()
    return _digest(str(Path(path).resolve()), stat.st_ino, stat.st_size, stat.st_mtime_ns)


class _Pool:
    def __init__(self):
        self.lock = threading.Lock()
        self.idle = collections.defaultdict(list)  # (instance name, content key) -> [Instance]
        self.folders = {}  # content key -> the FMU extracted
        self.root = None
        self.generation = 0  # of the files: an instance made before a release() is not kept

    def extracted(self, path, key):
        with self.lock:
            folder = self.folders.get(key)
            if folder is None:
                if self.root is None:
                    self.root = Path(tempfile.mkdtemp(prefix="wmr-fmus-"))
                folder = self.folders[key] = safe_extract(path, self.root / key[:16])
        return folder

    def take(self, name, path, md):
        key = content_key(path)
        instance = None
        with self.lock:
            idle = self.idle.get((name, key))
            if idle:
                instance = idle.pop()
            generation = self.generation
        if instance is not None:
            if instance.reset():
                return instance
            instance.close()
        instance = Instance(name, md, self.extracted(path, key))
        instance.generation = generation
        return instance

    def give_back(self, instance, path, failed):
        if not failed and instance.alive:
            instance.fn[instance.api.terminate](instance.component)
        key = (instance.name, content_key(path))
        with self.lock:
            kept = (not failed and instance.alive and reusable(instance.md) and instance.generation == self.generation
                    and len(self.idle[key]) < IDLE_PER_FMU)
            if kept:
                self.idle[key].append(instance)
        if not kept:
            instance.close()

    def release(self):
        with self.lock:
            idle = [instance for instances in self.idle.values() for instance in instances]
            self.idle.clear()
            root, self.root, self.folders = self.root, None, {}
            self.generation += 1
        for instance in idle:
            instance.close()
        if root is not None:
            shutil.rmtree(root, ignore_errors=True)


_POOL = _Pool()


def take(name, path, md):
    """An instance named ``name`` of the FMU at ``path`` (model description ``md``): an idle one, reset, or a
    new one. Raises :class:`FmuError` when the FMU cannot be instantiated."""
    return _POOL.take(name, path, md)


def give_back(instance, path, failed):
    """The end of an instance's run: terminated and kept for the next run, or freed if the FMU ``failed``
    (returned an error; then only fmiXFreeInstance is certain to be allowed)."""
    _POOL.give_back(instance, path, failed)


def release():
    """Free every idle instance and remove the extracted FMUs (at exit, and after a sweep's batch of cases).

    An instance in a run when this is called is freed when it is given back."""
    _POOL.release()


atexit.register(release)
