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


# fmpy's native logger proxy keeps ONE global pointer to the Python logger registered
# last (fmpy.logging.addLoggerProxy). A test that passes its own logger (simulate_fmu(
# logger=...)) leaves that pointer to a callback that is freed after the test; a later FMU
# on fmpy's default callbacks would then call freed memory. After every test, point the
# proxy back at a logger that lives as long as the session.
def _immortal_callbacks():
    from ctypes import byref

    from fmpy.fmi2 import (
        calloc,
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
        free,
        printLogMessage,
    )
    from fmpy.logging import addLoggerProxy

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(printLogMessage)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return callbacks, lambda: addLoggerProxy(byref(callbacks))


_CALLBACKS, _RESTORE_LOGGER_PROXY = _immortal_callbacks()


@pytest.fixture(autouse=True)
def _restore_fmpy_logger_proxy():
    yield
    _RESTORE_LOGGER_PROXY()
