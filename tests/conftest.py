"""Shared fixtures."""

import pytest


@pytest.fixture(scope="session")
def fmu_paths(tmp_path_factory):
    """WMRController.fmu, WMRPlant.fmu and WMRSystem.ssp, built once per session into a temp dir."""
    from fmu_src.build import build

    return build(tmp_path_factory.mktemp("fmus"))
