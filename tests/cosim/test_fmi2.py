"""The FMI 2.0 slave's raw functions (orchestrator/cosim/fmi2.py): taken from fmpy's
public ``dll`` with gyrobot's own prototypes, never from fmpy's private attributes."""

import ctypes
import ctypes.util
import math
from pathlib import Path

import pytest

from orchestrator.cosim.fmi2 import FMI2_PROTOTYPES, FMUSlave, raw_function
from orchestrator.system.modelinfo import read_model_info

ROOT = Path(__file__).resolve().parents[2]


def test_raw_function_applies_the_given_prototype():
    libm = ctypes.CDLL(ctypes.util.find_library("m"))
    cos = raw_function(libm, "cos", {"cos": (ctypes.c_double, [ctypes.c_double])})
    assert cos(0.0) == 1.0 and cos(math.pi / 3) == pytest.approx(0.5, abs=1e-15)
    assert raw_function(libm, "cos", {"cos": (None, [])}) is not cos  # a fresh object


def test_the_slave_uses_its_own_prototypes_on_fmpys_dll(fixture_fmu):
    path = fixture_fmu("gain.py")
    s = FMUSlave("a", path, read_model_info(path))
    try:
        s.instantiate()
        step = s._raw("fmi2DoStep")
        assert (step.restype, step.argtypes) == FMI2_PROTOTYPES["fmi2DoStep"]
        assert step is s._raw("fmi2DoStep")  # prototyped once per instance
        assert ctypes.cast(step, ctypes.c_void_p).value == \
            ctypes.cast(s._fmu.dll.fmi2DoStep, ctypes.c_void_p).value
        s.setup_experiment(0.0, 1.0)
        s.enter_initialization_mode()
        s.exit_initialization_mode()
        assert s.do_step(0.0, 0.1, 1) == 0
    finally:
        s.terminate()
        s.free()
