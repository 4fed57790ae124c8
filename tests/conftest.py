"""Shared fixtures."""

import tempfile

import pytest


@pytest.fixture(scope="session")
def fmu_root(tmp_path_factory):
    """The --fmu-dir of the session: the FMUs of each runtime in its subfolder (native/, python/)."""
    return tmp_path_factory.mktemp("fmus")


@pytest.fixture(scope="session")
def fmu_paths(fmu_root):
    """The pythonfmu WMRController.fmu, WMRPlant.fmu and WMRSystem.ssp, built once per session."""
    from wmr_ismc.fmu_src.build import build

    return build(fmu_root / "python")


@pytest.fixture(scope="session", autouse=True)
def kernel_cache(tmp_path_factory):
    """The master's compiled kernel goes to the session's folder, not the user's cache (the CLI
    subprocesses inherit it)."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("WMR_ISMC_CACHE", str(tmp_path_factory.mktemp("kernel-cache")))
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
    return build(fmu_root / "native", runtime="native")


@pytest.fixture(scope="session")
def native_fmi3_paths(fmu_root, native_fmu_paths):
    """The FMI 3.0 native FMUs and SSP (WMRController-fmi3.fmu, ...), beside the FMI 2.0 ones."""
    from wmr_ismc.fmu_src.build import build

    return build(fmu_root / "native", runtime="native", fmi=3)
