"""Fixtures of the FMU tests (the FMI 2.0 ``built_fmu`` is in tests/conftest.py)."""

import pytest

from fmus.builder.build import build_fmu


@pytest.fixture(scope="session")
def built_fmu3(fmu3_dir):
    """``built_fmu3("robot")`` -> path of that component's FMI 3.0 FMU (built once a
    session, in the folder of tests/conftest.py's ``fmu3_dir``)."""
    return lambda name: build_fmu(name, fmu3_dir, fmi=3)
