"""Which engine runs a scenario, and the FMUs it needs, built when missing or stale.

Engines: ``fmpy`` co-simulates the controller and plant FMUs with :mod:`.master`
(Gauss-Seidel plant then controller); ``libcosim`` runs the same FMUs from ``WMRSystem.ssp``
with libcosim (Jacobi, so one step of delay); ``inprocess`` calls the libraries directly.
"""

import logging
from pathlib import Path

from . import inprocess

log = logging.getLogger(__name__)
ENGINES = ("fmpy", "libcosim", "inprocess")
FMU_DIR = Path("build/fmus")
FMU_FILES = {"controller": "WMRController.fmu", "plant": "WMRPlant.fmu", "ssp": "WMRSystem.ssp"}
SOURCE_DIRS = ("controller", "plant", "fmu_src")


def ensure_fmus(fmu_dir=FMU_DIR):
    """Paths of the two FMUs and the SSP in ``fmu_dir``, built first if missing or stale.

    Stale means older than a Python file of the libraries or of ``fmu_src``: a run must not
    silently use FMUs of an older controller.

    Returns
    -------
    dict
        ``{"controller": Path, "plant": Path, "ssp": Path}``.
    """
    fmu_dir = Path(fmu_dir)
    paths = {key: fmu_dir / name for key, name in FMU_FILES.items()}
    root = Path(__file__).resolve().parents[2]
    sources = [p for d in SOURCE_DIRS for p in (root / d).rglob("*.py")]
    newest = max((p.stat().st_mtime for p in sources), default=0.0)
    missing = [p.name for p in paths.values() if not p.is_file()]
    if missing or min(p.stat().st_mtime for p in paths.values()) < newest:
        log.info("building the FMUs into %s (%s)", fmu_dir, f"missing {', '.join(missing)}" if missing else "stale")
        from wmr_ismc.fmu_src.build import build
        return {key: Path(path) for key, path in build(out_dir=fmu_dir).items()}
    return paths


def engine_runner(engine, fmu_dir=FMU_DIR, algorithm="gauss-seidel"):
    """A function ``(scenario, on_row, progress) -> wall time`` for ``engine``."""
    if engine not in ENGINES:
        raise ValueError(f"unknown engine {engine!r}; choose one of {', '.join(ENGINES)}")
    if engine == "inprocess":
        return inprocess.run
    paths = ensure_fmus(fmu_dir)
    if engine == "libcosim":
        from . import libcosim
        return lambda sc, on_row=None, progress=None: libcosim.run(sc, paths["ssp"], on_row, progress)
    from . import master
    fmus = {"controller": paths["controller"], "plant": paths["plant"]}
    return lambda sc, on_row=None, progress=None: master.run(sc, fmus=fmus, algorithm=algorithm,
                                                             on_row=on_row, progress=progress)
