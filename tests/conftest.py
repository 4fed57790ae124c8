"""Shared fixtures."""

import tempfile

import pytest


@pytest.fixture(scope="session")
def fmu_paths(tmp_path_factory):
    """WMRController.fmu, WMRPlant.fmu and WMRSystem.ssp, built once per session into a temp dir."""
    from wmr_ismc.fmu_src.build import build

    return build(tmp_path_factory.mktemp("fmus"))


@pytest.fixture(autouse=True)
def private_temp_dir(tmp_path_factory, monkeypatch):
    """Each test's tempfile folder is its own, so a check that a run removed its temporary
    folders cannot see those of another process on the same machine."""
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path_factory.mktemp("tempfile")))
