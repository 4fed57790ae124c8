"""The twin library, built once per process of the run (it takes a second or two)."""

import pytest

from twin_library import Twins
from wmr_ismc.fmu_src import native_build


@pytest.fixture(scope="session")
def twins(tmp_path_factory):
    if not native_build.available():
        pytest.skip(f"no C compiler: {native_build.INSTALL_HINT}")
    return Twins(tmp_path_factory.mktemp("twins"))
