"""Rollback through the master's FMU state wrappers (orchestrator/cosim/fmustate.py) on
gyrobot's four FMUs, FMI 2.0 and 3.0: save, step, restore, step again -- bit for bit.

The reference is the FMU's own first pass: the outputs after the steps that follow a
saved state must be identical (same bytes) when those steps are repeated from the
restored state, with the same inputs; a state may be set more than once."""

import numpy as np
import pytest

from fmus.builder.build import build_fmu
from orchestrator.cosim.fmi2 import FMUSlave
from orchestrator.cosim.fmi3 import FMU3Slave
from orchestrator.errors import SlaveError
from orchestrator.system.modelinfo import read_model_info

#: component -> String parameters set (exercises the stateful variants)
VARIANTS = {"reference": {}, "gyroscope": {}, "robot": {"model": "dynamic"},
            "controller": {"law": "fl_chaos"}}
H = 1e-3


@pytest.fixture(scope="module")
def built_fmu3(fmu3_dir):
    return lambda name: build_fmu(name, fmu3_dir, fmi=3)


def _slave(path, fmi):
    model = read_model_info(str(path))
    s = (FMU3Slave if fmi == 3 else FMUSlave)("s", str(path), model)
    s.instantiate()
    return s, model


def _inputs(k, n):
    """Inputs of step k: a smooth, non-trivial signal per input (the same on every pass)."""
    return np.array([0.3 + 0.1 * np.sin(0.7 * (k + 1) * (i + 1)) for i in range(n)])


class Pass:
    """One bound instance of a component, stepped with the inputs of :func:`_inputs`."""

    def __init__(self, path, fmi, strings):
        self.s, model = _slave(path, fmi)
        v = model.variables
        self.ins = [n for n, x in v.items() if x.causality == "input" and x.type == "Real"]
        outs = [n for n, x in v.items() if x.causality == "output" and x.type == "Real"]
        ints = [n for n, x in v.items() if x.causality == "output" and x.type == "Integer"]
        self.out, self.iout = np.zeros(len(outs)), np.zeros(len(ints), dtype=np.int32)
        self.inp = np.zeros(len(self.ins))
        self.s.bind(outs, self.out, ints, self.iout, self.ins, self.inp, [], None)
        self.s.setup_experiment(0.0, 1.0)
        self.s.enter_initialization_mode()
        for key, value in strings.items():
            self.s.set_value(key, value)
        self.inp[:] = _inputs(-1, len(self.ins))
        assert self.s.push() == 0
        self.s.exit_initialization_mode()

    def run(self, k0, n):
        """Steps k0 .. k0+n-1; the outputs after each, as bytes."""
        rows = []
        for k in range(k0, k0 + n):
            self.inp[:] = _inputs(k, len(self.ins))
            assert self.s.push() == 0
            assert self.s.do_step(k * H, H, 0) == 0, self.s.last_error()
            assert self.s.pull() == 0
            rows.append(self.out.tobytes() + self.iout.tobytes())
        return rows


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("name", list(VARIANTS))
def test_save_step_restore_step_is_bit_for_bit(name, fmi, built_fmu, built_fmu3):
    path = built_fmu3(name) if fmi == 3 else built_fmu(name)
    p = Pass(path, fmi, VARIANTS[name])
    try:
        assert p.s.can_get_set_state
        p.run(0, 5)
        state = p.s.get_state()
        first = p.run(5, 4)
        assert len(set(first)) == 4  # the outputs move: the comparison can fail
        for _ in range(2):  # one state, set twice
            p.s.set_state(state)
            assert p.run(5, 4) == first
        p.s.free_state(state)
        p.s.free_state(state)  # freed once: now NULL, a no-op
        assert state.value is None
    finally:
        p.s.terminate()
        p.s.free()


def test_a_rolled_back_step_equals_a_fresh_instance(built_fmu):
    """Restore, then a different step size: the result is that of an instance that never
    took the discarded step (the state holds everything the step depends on)."""
    path = built_fmu("controller")
    a, b = Pass(path, 2, VARIANTS["controller"]), Pass(path, 2, VARIANTS["controller"])
    try:
        a.run(0, 3)
        b.run(0, 3)
        state = a.s.get_state()
        a.run(3, 2)                    # steps later rolled back
        a.s.set_state(state)
        a.s.free_state(state)
        assert a.run(3, 3) == b.run(3, 3)
    finally:
        for p in (a, b):
            p.s.terminate()
            p.s.free()


def test_an_fmu_without_the_capability_is_refused_with_a_message(fixture_fmu):
    path = fixture_fmu("gain.py")
    s, model = _slave(path, 2)
    try:
        assert not s.can_get_set_state
        with pytest.raises(SlaveError, match="canGetAndSetFMUstate"):
            s.get_state()
    finally:
        s.free()
