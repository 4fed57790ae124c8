"""The compiled stepping kernel: ``kernel.c`` (and ``kernel_format.c``), built at first use and cached.

The master keeps everything but the inner loop in Python: fmpy loads the FMUs, the master
initialises them and builds the plan (:mod:`.plan`); :func:`kernel_loop` hands the kernel the
FMI function pointers fmpy loaded (from the ctypes functions of ``slave.dll``), the instance
handles and the plan's ops over the same shared arrays, and runs a chunk of communication
points per call: the rows of each chunk go to the caller and the progress bar, an FMU that fails
is reported with the same :class:`FmuError` as in the Python loop.

The library is compiled by the compiler the native FMUs use (:func:`native_build.c_compiler`,
``native_build.CFLAGS``), into the user's cache folder (``$WMR_ISMC_CACHE``, else
``$XDG_CACHE_HOME/wmr-ismc`` or ``~/.cache/wmr-ismc``; ``%LOCALAPPDATA%`` on Windows; the
temporary folder where that cannot be written) under a
key that hashes the C sources, the FMI headers, the flags and the compiler's identity (path,
version, size and time of its binary), so a changed source or compiler never meets a stale
binary. Extra flags for the kernel (the sanitizer builds of the tests) come from
``$WMR_KERNEL_CFLAGS``. Where no compiler is found or the compile fails, :func:`library` is None
and the master runs its Python loop, with one warning per process.

The GIL: the library is loaded with ``ctypes.CDLL``, so a call releases the GIL for the whole
chunk. A native FMU runs without it; pythonfmu's wrapper takes it back in every FMI call
(``PyGILState_Ensure``) and releases it on return; the FMU logger is a ctypes callback, which
takes the GIL itself. So pythonfmu FMUs run through the kernel unchanged, and other Python
threads (a Dask worker's) run while native FMUs step.
"""

import ctypes
import functools
import hashlib
import logging
import os
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from wmr_ismc.fmu_src import native_build

from .errors import TerminationRequested
from .plan import record_points

log = logging.getLogger(__name__)

HERE = Path(__file__).resolve().parent
SOURCES = ("kernel.c", "kernel_format.c")
HEADERS = ("fmi2FunctionTypes.h", "fmi2TypesPlatform.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")
FLAGS_VARIABLE = "WMR_KERNEL_CFLAGS"

FMI_VERSIONS = {"2.0": 2, "3.0": 3}  # the versions the kernel steps: fmiVersion -> KernelComponent.version
# the value types of each version (fmi_api.FMI2.types, FMI3.types) as KernelOp.type
TYPES = {"Real": 0, "Integer": 1, "Boolean": 2, "Float64": 0, "Int32": 1}
KINDS = {"get": 0, "set": 1, "step": 2, "add": 3}
CHUNK, DONE, STATUS, NON_FINITE, RECORD_STATUS, RECORD_NON_FINITE, BAD_PLAN, TERMINATION = range(8)


class Calls(ctypes.Structure):
    """Fmi2Calls or Fmi3Calls of kernel.c (the same seven pointers): doStep, then the getter and setter
    of each type of :data:`TYPES` in the order of the version's ``Api.types``."""
    _fields_ = [(name, ctypes.c_void_p) for name in ("do_step", "get_real", "set_real", "get_integer", "set_integer",
                                                     "get_boolean", "set_boolean")]


def call_names(api):
    """The names of the FMI functions of :class:`Calls` in ``api`` (a :class:`.fmi_api.Api`), in its order."""
    return (api.do_step, *(name for _, getter, setter in api.types.values() for name in (getter, setter)))


class Component(ctypes.Structure):
    _fields_ = [("version", ctypes.c_int32), ("instance", ctypes.c_void_p), ("calls", Calls)]


class Op(ctypes.Structure):
    _fields_ = [("kind", ctypes.c_int32), ("component", ctypes.c_int32), ("type", ctypes.c_int32),
                ("check", ctypes.c_int32), ("n", ctypes.c_size_t), ("vr", ctypes.c_void_p),
                ("values", ctypes.c_void_p), ("index", ctypes.c_void_p), ("offset", ctypes.c_size_t)]


class Plan(ctypes.Structure):
    _fields_ = [("t0", ctypes.c_double), ("h", ctypes.c_double), ("steps", ctypes.c_int64),
                ("every", ctypes.c_int64), ("record", ctypes.c_void_p), ("n_record", ctypes.c_size_t),
                ("width", ctypes.c_size_t), ("samples", ctypes.c_void_p), ("sample_width", ctypes.c_size_t)]


class Stop(ctypes.Structure):
    _fields_ = [("k", ctypes.c_int64), ("rows", ctypes.c_int64), ("reason", ctypes.c_int32), ("op", ctypes.c_int32),
                ("status", ctypes.c_int32), ("column", ctypes.c_int32)]


MIRRORS = (Component, Op, Plan, Stop)  # in the order of kernel_struct_size


# -- building ---------------------------------------------------------------------------------------

def cache_root():
    """The folder of the compiled kernels."""
    if os.environ.get("WMR_ISMC_CACHE"):
        return Path(os.environ["WMR_ISMC_CACHE"])
    if sys.platform == "win32" and os.environ.get("LOCALAPPDATA"):
        return Path(os.environ["LOCALAPPDATA"]) / "wmr-ismc"
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "wmr-ismc"


def _compiler_identity(compiler):
    stat = os.stat(compiler)
    version = subprocess.run([compiler, "--version"], capture_output=True, text=True).stdout
    return f"{os.path.realpath(compiler)}\0{stat.st_size}\0{stat.st_mtime_ns}\0{version}"


def build(compiler, extra_flags=()):
    """The path of the kernel library for ``compiler`` and ``extra_flags``, compiled if not cached."""
    suffix = ".dll" if sys.platform == "win32" else ".so"
    flags = ("-shared",) if sys.platform == "win32" else ("-shared", "-fPIC")
    extra = ("-I", str(native_build.NATIVE / "include"), *extra_flags)
    digest = hashlib.sha256(_compiler_identity(compiler).encode())
    for path in [HERE / name for name in SOURCES] + [native_build.NATIVE / "include" / name for name in HEADERS]:
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    digest.update("\0".join(native_build.CFLAGS + flags + extra).encode())
    key = digest.hexdigest()[:20]
    for root in (cache_root(), Path(tempfile.gettempdir()) / "wmr-ismc"):  # the second for a read-only home
        folder = root / "kernel" / key
        library = folder / f"wmr_kernel{suffix}"
        if library.is_file():
            return library
        try:
            folder.mkdir(parents=True, exist_ok=True)
            break
        except OSError as error:
            log.info("cannot use %s for the compiled kernel (%s)", root, error)
    # compiled aside and renamed: processes that start at once (sweep workers) never load half a file
    partial = native_build.compile_binary(folder, [str(HERE / s) for s in SOURCES], f".wmr_kernel.{os.getpid()}{suffix}",
                                          compiler, flags, extra)
    os.replace(partial, library)
    log.info("compiled the stepping kernel into %s", library)
    return library


@functools.cache
def library():
    """The loaded kernel (a ``ctypes.CDLL``), or None where it cannot be built (warned once)."""
    compiler = native_build.c_compiler()
    if compiler is None:
        log.warning("no C compiler: the master steps in Python, several times slower (%s)", native_build.INSTALL_HINT)
        return None
    extra = tuple(shlex.split(os.environ.get(FLAGS_VARIABLE, "")))
    try:
        path = build(compiler, extra)
    except (OSError, RuntimeError) as error:
        log.warning("the stepping kernel could not be compiled, the master steps in Python: %s", error)
        return None
    lib = ctypes.CDLL(str(path))
    lib.kernel_run.restype = ctypes.c_int32
    lib.kernel_run.argtypes = (ctypes.POINTER(Component), ctypes.POINTER(Op), ctypes.c_size_t, ctypes.POINTER(Plan),
                               ctypes.c_int64, ctypes.c_int64, ctypes.c_void_p, ctypes.c_int64, ctypes.POINTER(Stop))
    lib.kernel_format_capacity.restype = ctypes.c_size_t
    lib.kernel_format_capacity.argtypes = (ctypes.c_size_t, ctypes.c_size_t)
    lib.kernel_format_rows.restype = ctypes.c_size_t
    lib.kernel_format_rows.argtypes = (ctypes.c_void_p, ctypes.c_size_t, ctypes.c_size_t, ctypes.c_char_p,
                                       ctypes.c_size_t)
    lib.kernel_struct_size.restype = ctypes.c_size_t
    lib.kernel_struct_size.argtypes = (ctypes.c_int32,)
    for which, mirror in enumerate(MIRRORS):
        if lib.kernel_struct_size(which) != ctypes.sizeof(mirror):
            raise RuntimeError(f"{path}: struct {mirror.__name__} is {lib.kernel_struct_size(which)} bytes in C, "
                               f"{ctypes.sizeof(mirror)} in kernel.py: the two disagree")
    return lib


def format_rows(block):
    """Rows of floats (a 2-D array) as CSV text, each number as ``format(x, '.17g')`` writes it; None
    without the kernel (the caller formats in Python then)."""
    lib = library()
    if lib is None:
        return None
    block = np.ascontiguousarray(block, dtype=np.float64)
    rows, width = block.shape
    capacity = lib.kernel_format_capacity(rows, width)
    out = ctypes.create_string_buffer(capacity)
    n = lib.kernel_format_rows(block.ctypes.data, rows, width, out, capacity)
    return out.raw[:n].decode("ascii")


# -- running ------------------------------------------------------------------------------------------

def _address(function):
    return ctypes.cast(function, ctypes.c_void_p).value


def _components(instances):
    components = (Component * len(instances))()
    for c, inst in zip(components, instances):
        c.version, c.instance = FMI_VERSIONS[inst.api.version], inst.component
        for (field, _), name in zip(Calls._fields_, call_names(inst.api), strict=True):
            setattr(c.calls, field, _address(inst.slave.dll[name]))
    return components


class _Ops:
    """The ctypes ops of a plan (and of the recorder), holding every array they point into."""

    def __init__(self, plan, recorder, index_of):
        self.keep = []
        self.ops = (Op * max(1, len(plan)))()
        self.sample_width = 0
        self.signals = []  # (column in a samples row, signal)
        for op, c in zip(plan, self.ops):
            c.kind, c.component = KINDS[op.kind], index_of[id(op.instance)]
            if op.kind == "step":
                continue
            g = op.group
            c.type, c.n, c.values = TYPES[g.kind], len(g.names), ctypes.addressof(g.values)
            if op.kind == "get":
                c.vr, c.check = ctypes.addressof(g.outputs), int(g.is_real)
            elif op.kind == "set":
                c.vr = ctypes.addressof(g.inputs)
            else:
                c.n, c.offset = len(op.terms), self.sample_width
                c.index = self._array(ctypes.c_int32, [i for i, _ in op.terms])
                self.signals += [(self.sample_width + j, signal) for j, (_, signal) in enumerate(op.terms)]
                self.sample_width += len(op.terms)
        self.record = (Op * max(1, len(recorder.calls)))()
        for (instance, _getter, kind, vrs, values, columns, _args), c in zip(recorder.calls, self.record):
            c.kind, c.component, c.type, c.n = KINDS["get"], index_of[id(instance)], TYPES[kind], len(columns)
            c.vr, c.values, c.index = ctypes.addressof(vrs), ctypes.addressof(values), self._array(ctypes.c_int32,
                                                                                                  columns)

    def _array(self, ctype, items):
        array = (ctype * max(1, len(items)))(*items)
        self.keep.append(array)
        return ctypes.addressof(array)


def kernel_loop(lib, plan, t0, h, steps, every, recorder, on_row, on_rows, progress):
    """Run ``plan`` for k = 0 .. steps in the kernel; the wall time of the loop (s).

    The same contract as :func:`.plan.python_loop`: rows to ``on_row`` one by one and to ``on_rows``
    per chunk (an array, time first), ``progress`` per chunk; an FMU that fails raises the
    :class:`FmuError` the Python loop raises, after the rows before it were passed on.
    """
    instances = list(recorder.instances.values())  # all of them, by name
    index_of = {id(inst): n for n, inst in enumerate(instances)}
    components = _components(instances)
    ops = _Ops(plan, recorder, index_of)
    record = on_row is not None or on_rows is not None
    width = len(recorder.recorded)
    chunk = max(1, steps // 100)
    rows = np.zeros((record_points(0, chunk, steps, every) + 1, 1 + width))
    samples = np.zeros((chunk, ops.sample_width)) if ops.signals else None
    c_plan = Plan(t0=t0, h=h, steps=steps, every=every, record=ctypes.addressof(ops.record) if record else None,
                  n_record=len(recorder.calls) if record else 0, width=width,
                  samples=samples.ctypes.data if samples is not None else None, sample_width=ops.sample_width)
    stop = Stop()
    start = time.perf_counter()
    k = 0
    while True:
        end = min(k + chunk, steps + 1)
        if samples is not None:
            for j, t in enumerate(t0 + n * h for n in range(k, end)):
                for column, signal in ops.signals:
                    samples[j, column] = signal(t)
        reason = lib.kernel_run(components, ops.ops, len(plan), ctypes.byref(c_plan), k, end, rows.ctypes.data,
                                len(rows), ctypes.byref(stop))
        if stop.rows:
            block = rows[:stop.rows]
            if on_rows is not None:
                on_rows(block)
            if on_row is not None:
                for row in block.tolist():
                    on_row(row[0], row[1:])
        if reason == DONE:
            break
        if reason != CHUNK:
            _raise(reason, stop, plan, recorder, rows, t0 + stop.k * h)
        if progress is not None:
            progress(end - 1)
        k = end
    return time.perf_counter() - start


def _raise(reason, stop, plan, recorder, rows, t):
    if reason == STATUS:
        op = plan[stop.op]
        what = op.instance.api.do_step if op.kind == "step" else op.group.getter if op.kind == "get" else op.group.setter
        op.instance.fail(what, stop.status, t)
    if reason == NON_FINITE:
        raise plan[stop.op].group.non_finite_error(t)
    if reason == TERMINATION:
        instance = plan[stop.op].instance
        raise TerminationRequested(instance.name, t, instance.messages)
    if reason == RECORD_STATUS:
        instance, getter = recorder.calls[stop.op][:2]
        instance.fail(getter, stop.status, t)
    if reason == RECORD_NON_FINITE:
        raise recorder.non_finite_error(stop.column, rows[stop.rows, 1:].tolist(), t)
    raise RuntimeError(f"the stepping kernel refused its plan at k = {stop.k} (reason {reason}): a bug of the master")
