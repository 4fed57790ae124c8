"""Which engine runs a scenario, and the FMUs it needs, built when missing or stale.

Engines: ``fmpy`` co-simulates the controller and plant FMUs with :mod:`.master`
(Gauss-Seidel plant then controller); ``libcosim`` runs the same FMUs from ``WMRSystem.ssp``
with libcosim (Jacobi, so one step of delay); ``inprocess`` calls the libraries directly.
Runtimes of the FMUs: ``native`` (C, the default) and ``python`` (pythonfmu), in
``<fmu_dir>/native/`` and ``<fmu_dir>/python/``; where the native FMUs cannot be built (no C
compiler) the python ones are used, with a warning.
"""

import functools
import logging
from pathlib import Path

from wmr_ismc.fmu_src import native_build

from . import inprocess

log = logging.getLogger(__name__)
ENGINES = ("fmpy", "libcosim", "inprocess")
FMU_DIR = Path("build/fmus")
FMU_FILES = {"controller": "WMRController.fmu", "plant": "WMRPlant.fmu", "ssp": "WMRSystem.ssp"}
SOURCE_DIRS = ("controller", "plant", "fmu_src")
RUNTIMES = ("native", "python")
SOURCE_PATTERNS = {"native": ("*.py", "*.c", "*.h"), "python": ("*.py",)}


def resolve_runtime(runtime="native"):
    """The runtime to use for ``runtime``: 'native' becomes 'python', with a warning that says
    what to install, where the native FMUs cannot be built."""
    if runtime not in RUNTIMES:
        raise ValueError(f"unknown runtime {runtime!r}; choose one of {', '.join(RUNTIMES)}")
    if runtime == "native" and not native_build.available():
        log.warning("the native FMUs cannot be built here, using the python (pythonfmu) ones: %s",
                    native_build.INSTALL_HINT)
        return "python"
    return runtime


def ensure_fmus(fmu_dir=FMU_DIR, runtime="native"):
    """Paths of the two FMUs and the SSP of ``runtime`` in ``fmu_dir/<runtime>``, built first if
    missing or stale.

    Stale means older than a source of the libraries or of ``fmu_src`` (Python files, and the C
    files for the native runtime): a run must not silently use FMUs of an older controller.
    ``runtime`` is taken as it is (see :func:`resolve_runtime` for the fallback).

    Returns
    -------
    dict
        ``{"controller": Path, "plant": Path, "ssp": Path}``.
    """
    fmu_dir = Path(fmu_dir) / runtime
    paths = {key: fmu_dir / name for key, name in FMU_FILES.items()}
    root = Path(__file__).resolve().parents[2]
    sources = [p for d in SOURCE_DIRS for pattern in SOURCE_PATTERNS[runtime] for p in (root / d).rglob(pattern)]
    newest = max((p.stat().st_mtime for p in sources), default=0.0)
    missing = [p.name for p in paths.values() if not p.is_file()]
    if missing or min(p.stat().st_mtime for p in paths.values()) < newest:
        log.info("building the %s FMUs into %s (%s)", runtime, fmu_dir,
                 f"missing {', '.join(missing)}" if missing else "stale")
        from wmr_ismc.fmu_src.build import build
        return {key: Path(path) for key, path in build(out_dir=fmu_dir, runtime=runtime).items()}
    return paths


def engine_runner(engine, fmu_dir=FMU_DIR, algorithm="gauss-seidel", runtime="native"):
    """A function ``(scenario, on_row, progress) -> wall time`` for ``engine`` and the FMUs of
    ``runtime`` (resolved by the caller with :func:`resolve_runtime`; unused in process), picklable."""
    if engine not in ENGINES:
        raise ValueError(f"unknown engine {engine!r}; choose one of {', '.join(ENGINES)}")
    if engine == "inprocess":
        return inprocess.run
    paths = ensure_fmus(fmu_dir, runtime)
    if engine == "libcosim":
        from . import libcosim
        return functools.partial(libcosim.run, ssp=paths["ssp"])
    from . import master
    fmus = {"controller": paths["controller"], "plant": paths["plant"]}
    return functools.partial(master.run, fmus=fmus, algorithm=algorithm)  # picklable: a process pool can run it
