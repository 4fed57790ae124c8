"""Which engine runs a scenario, and the FMUs it needs, built when missing or stale.

Engines: ``fmpy`` co-simulates the controller and plant FMUs with :mod:`.master`
(Gauss-Seidel plant then controller); ``libcosim`` runs the same FMUs from ``WMRSystem.ssp``
with libcosim (Jacobi, so one step of delay); ``inprocess`` calls the libraries directly.
Runtimes of the FMUs: ``native`` (C, the default) and ``python`` (pythonfmu), in
``<fmu_dir>/native/`` and ``<fmu_dir>/python/``; where the native FMUs cannot be built (no C
compiler) the python ones are used, with a warning. FMI versions: 2 (default) and 3 (native
only, ``WMRController-fmi3.fmu`` ... beside the FMI 2.0 files; libcosim runs FMI 2.0 only).
"""

import functools
import logging
from pathlib import Path

from wmr_ismc.fmu_src import native_build

from . import inprocess

log = logging.getLogger(__name__)
ENGINES = ("fmpy", "libcosim", "inprocess")
FMU_DIR = Path("build/fmus")
FMI_VERSIONS = native_build.FMI_VERSIONS
# where the controller's reference comes from: its own trajectory (two FMUs) or WMRReference.fmu (three)
REFERENCES = ("internal", "fmu")


def fmu_files(fmi=2):
    """{key: file name} of the FMUs and SSPs of FMI version ``fmi`` (FMI 3.0: ``*-fmi3.fmu``, ``*-fmi3.ssp``)."""
    ssp = {"ssp": "WMRSystem.ssp", "reference_ssp": "WMRReferenceSystem.ssp"}
    return {"controller": native_build.fmu_name("WMRController", fmi), "plant": native_build.fmu_name("WMRPlant", fmi),
            "reference": native_build.fmu_name("WMRReference", fmi),
            **{key: name if fmi == 2 else f"{Path(name).stem}-fmi{fmi}.ssp" for key, name in ssp.items()}}


FMU_FILES = fmu_files(2)
SOURCE_DIRS = ("controller", "plant", "fmu_src")
RUNTIMES = ("native", "python")
SOURCE_PATTERNS = {"native": ("*.py", "*.c", "*.h"), "python": ("*.py",)}


def resolve_runtime(runtime="native", fmi=2):
    """The runtime to use for ``runtime``: 'native' becomes 'python', with a warning that says
    what to install, where the native FMUs cannot be built (FMI 2.0 only: the python runtime
    has no FMI 3.0 FMUs, so then it is an error)."""
    if runtime not in RUNTIMES:
        raise ValueError(f"unknown runtime {runtime!r}; choose one of {', '.join(RUNTIMES)}")
    if fmi not in FMI_VERSIONS:
        raise ValueError(f"unknown FMI version {fmi!r}; choose one of {', '.join(map(str, FMI_VERSIONS))}")
    if fmi != 2 and (runtime == "python" or not native_build.available()):
        raise ValueError(f"FMI {fmi}.0 FMUs are native (C) only: "
                         + ("use --runtime native" if runtime == "python" else native_build.INSTALL_HINT))
    if runtime == "native" and not native_build.available():
        log.warning("the native FMUs cannot be built here, using the python (pythonfmu) ones: %s",
                    native_build.INSTALL_HINT)
        return "python"
    return runtime


def ensure_fmus(fmu_dir=FMU_DIR, runtime="native", fmi=2):
    """Paths of the two FMUs and the SSP of ``runtime`` and FMI version ``fmi`` in
    ``fmu_dir/<runtime>``, built first if missing or stale.

    Stale means older than a source of the libraries or of ``fmu_src`` (Python files, and the C
    files for the native runtime): a run must not silently use FMUs of an older controller.
    ``runtime`` is taken as it is (see :func:`resolve_runtime` for the fallback).

    Returns
    -------
    dict
        The paths of :data:`FMU_FILES`, by their keys.
    """
    fmu_dir = Path(fmu_dir) / runtime
    paths = {key: fmu_dir / name for key, name in fmu_files(fmi).items()}
    root = Path(__file__).resolve().parents[2]
    sources = [p for d in SOURCE_DIRS for pattern in SOURCE_PATTERNS[runtime] for p in (root / d).rglob(pattern)]
    newest = max((p.stat().st_mtime for p in sources), default=0.0)
    missing = [p.name for p in paths.values() if not p.is_file()]
    if missing or min(p.stat().st_mtime for p in paths.values()) < newest:
        log.info("building the %s FMI %d.0 FMUs into %s (%s)", runtime, fmi, fmu_dir,
                 f"missing {', '.join(missing)}" if missing else "stale")
        from wmr_ismc.fmu_src.build import build
        built = build(out_dir=fmu_dir, runtime=runtime, fmi=fmi)
        return {key: Path(built[key]) for key in paths}
    return paths


def engine_runner(engine, fmu_dir=FMU_DIR, algorithm="gauss-seidel", runtime="native", reference="internal", fmi=2,
                  loop="auto"):
    """A function ``(scenario, on_row, progress) -> wall time`` for ``engine`` and the FMUs of
    ``runtime`` and FMI version ``fmi`` (resolved by the caller with :func:`resolve_runtime`;
    unused in process), picklable (a process pool can run it); the fmpy engine's also takes
    ``on_rows`` (blocks of rows) and steps in the ``loop`` of :func:`.master.stepping_loop`.

    ``reference='fmu'`` runs the three-FMU system: WMRReference.fmu generates the scenario's
    trajectory into the controller's inputs (fmpy and libcosim engines).
    """
    if engine not in ENGINES:
        raise ValueError(f"unknown engine {engine!r}; choose one of {', '.join(ENGINES)}")
    if reference not in REFERENCES:
        raise ValueError(f"unknown reference {reference!r}; choose one of {', '.join(REFERENCES)}")
    if engine == "inprocess":
        if reference == "fmu":
            raise ValueError("the reference FMU needs an FMU engine (fmpy or libcosim), not inprocess")
        return inprocess.run
    if engine == "libcosim" and fmi != 2:
        raise ValueError(f"libcosim runs FMI 2.0 FMUs only (libcosimpy 0.0.6 cannot load an FMI 3.0 FMU): use "
                         f"--engine fmpy with --fmi {fmi}, or --fmi 2 with libcosim")
    paths = ensure_fmus(fmu_dir, runtime, fmi)
    if engine == "libcosim":
        if reference == "fmu":
            # measured: libcosim exits initialisation mode of every FMU before it passes any value
            raise ValueError("libcosim cannot run the reference FMU: it initialises every FMU before passing any "
                             "value, so the controller's first sample sees the start values of its desired.* inputs "
                             "and refuses them; use the fmpy engine (or ecos with WMRReferenceSystem.ssp)")
        from . import libcosim
        return functools.partial(libcosim.run, ssp=paths["ssp"])
    from . import master
    fmus = {"controller": paths["controller"], "plant": paths["plant"]}
    if reference == "fmu":
        fmus["reference"] = paths["reference"]
    return functools.partial(master.run, fmus=fmus, algorithm=algorithm, loop=loop)
