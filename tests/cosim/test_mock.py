"""MockSlave (orchestrator/cosim/mock.py): the model it declares, its bound transfer
calls on numpy buffers, and how a step's exception or an unknown name is reported."""

import numpy as np
import pytest

from orchestrator.cosim.mock import MockSlave
from orchestrator.cosim.slave import DISCARD, ERROR, OK
from orchestrator.errors import SlaveError
from tests import mocks


class _Two(MockSlave):
    """Two Real inputs, an Integer input, a Real and an Integer output."""

    VARIABLES = (("k", "Real", "parameter", 0.5), ("a", "Real", "input", 0.0),
                 ("b", "Real", "input", 0.0), ("n", "Integer", "input", 0),
                 ("s", "Real", "output", 0.0), ("m", "Integer", "output", 7))
    DEPENDENCIES = {"s": ("a", "b")}

    def compute(self):
        self.s = self.k * (self.a + self.b)

    def step(self, t, h):
        self.m = self.n + 1
        return DISCARD if t >= 1.0 else None


def test_the_model_declares_the_variables_in_order():
    m = _Two("two", k=2.0).model
    assert [(v.name, v.vr, v.type, v.causality, v.variability, v.start)
            for v in m.variables.values()] == [
        ("k", 0, "Real", "parameter", "fixed", 0.5),
        ("a", 1, "Real", "input", "continuous", 0.0),
        ("b", 2, "Real", "input", "continuous", 0.0),
        ("n", 3, "Integer", "input", "discrete", 0),
        ("s", 4, "Real", "output", "continuous", 0.0),
        ("m", 5, "Integer", "output", "discrete", 7)]
    assert (m.model_name, m.guid, m.fmi_version) == ("Mock", "mock-_Two", "2.0")
    assert dict(m.dependencies) == {"s": ("a", "b"), "m": ()}


def test_bound_push_pull_and_step_move_the_buffers():
    s = _Two("two", k=2.0)  # k set after the start values
    pull_r, pull_i = np.zeros(1), np.zeros(1, dtype=np.int32)
    push_r, push_i = np.array([1.25, 0.5]), np.array([41], dtype=np.int32)
    s.bind(["s"], pull_r, [], None, ["a", "b"], push_r, ["n"], push_i,
           rec_int=["m"], rec_int_buf=pull_i)
    assert s.push() == OK and (s.a, s.b, s.n) == (1.25, 0.5, 41)
    assert s.pull() == OK and pull_r[0] == 2.0 * (1.25 + 0.5)  # feedthrough recomputed
    assert s.do_step(0.0, 0.1) == OK and s.time == 0.1
    assert s.pull_recorded() == OK and pull_i[0] == 42
    assert s.do_step(1.0, 0.1) == DISCARD


def test_an_exception_in_a_step_is_an_error_status_with_its_message():
    s = mocks.Faulty("f", "raise", fail_at=0.2)
    s.setup_experiment(0.0, 1.0)
    assert s.do_step(0.0, 0.2) == OK and s.y == 0.2
    assert s.do_step(0.2, 0.2) == ERROR
    assert s.last_error() == "ZeroDivisionError: boom at t=0.2"
    assert s.time == 0.2  # the failed step did not advance the slave


def test_set_get_by_name_and_an_unknown_name():
    g = mocks.Gain("g")
    g.set_value("u", 1.5)
    assert g.get_value("y") == 3.0  # k = 2 by default, recomputed on the read
    with pytest.raises(SlaveError, match=r"^g: set returned error: no variable 'v'$"):
        g.set_value("v", 1.0)
    g.instantiate()
    g.free()
    assert g.calls == ["instantiate", "free"]
