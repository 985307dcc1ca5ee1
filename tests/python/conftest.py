"""Shared fixtures of the chimera Python tests (run by ctest: tests/python/CMakeLists.txt puts
the built package on PYTHONPATH and names chimera-demo in CHIMERA_DEMO_EXE)."""
import os

import pytest


@pytest.fixture
def demo_exe():
    exe = os.environ.get("CHIMERA_DEMO_EXE")
    if not exe or not os.path.exists(exe):
        pytest.fail("CHIMERA_DEMO_EXE must name the built chimera-demo (ctest sets it)")
    return exe
