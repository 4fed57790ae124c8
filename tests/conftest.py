"""Shared fixtures; the helper modules of tests/helpers/ are importable by name from every test folder."""

import json
import os
import sys
import tempfile
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "helpers"))

try:
    import fcntl  # the xdist workers share their builds under a file lock (POSIX)
except ImportError:
    fcntl = None


def _run_folder(tmp_path_factory):
    """The folder every process of this test run shares: the session's own, or under pytest-xdist the
    run's, which holds each worker's session folder (without file locks, each worker keeps its own)."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") and fcntl is not None else base


def built_once(folder, build, name="built"):
    """``build(folder)``'s paths, built by the first process of the run that asks for ``name``; the
    others wait for it and reuse them (under pytest-xdist every worker has its own session fixtures)."""
    folder.mkdir(parents=True, exist_ok=True)
    done = folder / f"{name}.json"
    with open(folder / f"{name}.lock", "w") as lock:
        if fcntl is not None:
            fcntl.flock(lock, fcntl.LOCK_EX)
        if not done.is_file():
            done.write_text(json.dumps({key: str(path) for key, path in build(folder).items()}))
    return {key: Path(path) for key, path in json.loads(done.read_text()).items()}


@pytest.fixture(scope="session", autouse=True)
def one_blas_thread():
    """The suite's matrices are small (26 x 26 at most): BLAS threads would only wait on each other and
    on the other workers' (analyze() itself runs on one, cosim/linear/report.py)."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        yield


@pytest.fixture(scope="session")
def fmu_root(tmp_path_factory):
    """The --fmu-dir of the run: the FMUs of each runtime in its subfolder (native/, python/), the
    FMI 3.0 ones beside the FMI 2.0 ones."""
    root = _run_folder(tmp_path_factory) / "fmus"
    root.mkdir(exist_ok=True)
    return root


@pytest.fixture(scope="session")
def fmu_paths(fmu_root):
    """The pythonfmu WMRController.fmu, WMRPlant.fmu and WMRSystem.ssp, built once per run."""
    from wmr_ismc.fmu_src.build import build

    return built_once(fmu_root / "python", build)


@pytest.fixture(scope="session", autouse=True)
def kernel_cache(tmp_path_factory):
    """The master's compiled kernel goes to the session's folder, not the user's cache (the CLI
    subprocesses inherit it)."""
    with pytest.MonkeyPatch.context() as patch:
        # shared by xdist workers: the kernel cache is written under a temporary name and renamed
        patch.setenv("WMR_ISMC_CACHE", str(_run_folder(tmp_path_factory) / "kernel-cache"))
        yield


@pytest.fixture(autouse=True)
def private_temp_dir(tmp_path_factory, monkeypatch):
    """Each test's tempfile folder is its own, so a check that a run removed its temporary
    folders cannot see those of another process on the same machine."""
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path_factory.mktemp("tempfile")))


@pytest.fixture(scope="session")
def native_fmu_paths(fmu_root):
    """The native (C) WMRController.fmu, WMRPlant.fmu and WMRSystem.ssp; skipped without a C compiler."""
    from wmr_ismc.fmu_src import native_build
    from wmr_ismc.fmu_src.build import build

    if not native_build.available():
        pytest.skip(f"no C compiler: {native_build.INSTALL_HINT}")
    return built_once(fmu_root / "native", lambda folder: build(folder, runtime="native"))


@pytest.fixture(scope="session")
def native_fmi3_paths(fmu_root, native_fmu_paths):
    """The FMI 3.0 native FMUs and SSP (WMRController-fmi3.fmu, ...), beside the FMI 2.0 ones."""
    from wmr_ismc.fmu_src.build import build

    return built_once(fmu_root / "native", lambda folder: build(folder, runtime="native", fmi=3), "fmi3")


# the runs in the FMI standard's own importers (tests/helpers/importers.py): CI shows how many ran and how many skipped
IMPORTER_TESTS = ("test_compliance_checker.py", "test_fmusim.py")


def pytest_terminal_summary(terminalreporter):
    outcomes = {}
    for outcome in ("passed", "failed", "skipped"):
        for report in terminalreporter.stats.get(outcome, []):
            if any(name in getattr(report, "nodeid", "") for name in IMPORTER_TESTS):
                outcomes.setdefault(report.nodeid, outcome)
    if outcomes:
        counts = {outcome: list(outcomes.values()).count(outcome) for outcome in ("passed", "failed", "skipped")}
        terminalreporter.write_line(f"importer runs (FMU Compliance Checker, fmusim): {counts['passed']} passed, "
                                    f"{counts['failed']} failed, {counts['skipped']} skipped")
