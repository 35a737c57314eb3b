"""Fixtures of the FMU tests (the FMI 2.0 ``built_fmu`` is in tests/conftest.py)."""

import pytest

from fmus.builder.build import build_fmu


@pytest.fixture(scope="module")
def built_fmu3(tmp_path_factory):
    """``built_fmu3("robot")`` -> path of that component's FMI 3.0 FMU (built once)."""
    out = tmp_path_factory.mktemp("fmus3")
    return lambda name: build_fmu(name, out, fmi=3)
