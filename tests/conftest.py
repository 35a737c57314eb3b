"""Shared fixtures: FMUs built once per test session into a temporary folder."""

import pytest

from fmus.build import build_fmu


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    """A session-wide folder for built FMUs (never the developer's build/ folder)."""
    return tmp_path_factory.mktemp("fmus")


@pytest.fixture(scope="session")
def built_fmu(fmu_dir):
    """``built_fmu("gyroscope")`` -> path of that component's FMU, built on first use."""

    def build(name):
        return build_fmu(name, fmu_dir)

    return build
