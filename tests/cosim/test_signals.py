"""The signals slave (orchestrator.cosim.signals): a table's columns at the grid points,
against values computed by hand from fmpy's conventions (an event row, the ends held)."""

import numpy as np
import pytest

from orchestrator.cosim.signals import SignalsSlave
from orchestrator.errors import SlaveError
from orchestrator.system.modelinfo import ModelInfo, Variable
from orchestrator.system.signals import Signals


def slave(held):
    time = np.array([1.0, 2.0, 2.0, 3.0])  # an event at t = 2: the value jumps 2 -> 5
    values = {"u": np.array([0.0, 2.0, 5.0, 7.0])}
    model = ModelInfo("signals", "g", "gyrobot", "none",
                      {"u": Variable("u", 0, "Real", "output", "continuous")}, {"u": ()})
    return SignalsSlave("s", model, Signals(None, time, values, {"u": held}))


@pytest.mark.parametrize("held, expected", [
    # t = 0, 0.5 (before the table: its first value), 1, 1.5, 2 (the event: the value
    # after it), 2.5, 3, 3.5 (after the table: its last value)
    (False, [0.0, 0.0, 0.0, 1.0, 5.0, 6.0, 7.0, 7.0]),
    (True, [0.0, 0.0, 0.0, 0.0, 5.0, 5.0, 7.0, 7.0]),
])
def test_the_columns_at_the_grid_points(held, expected):
    s = slave(held)
    buf = np.zeros(1)
    s.bind(["u"], buf, [], None, [], None, [], None)
    s.setup_experiment(0.0, 3.5)
    s.pull()
    seen = [buf[0]]
    for k in range(7):
        assert s.do_step(0.5 * k, 0.5) == 0 and s.pull() == 0
        seen.append(buf[0])
    assert seen == expected


def test_nothing_can_be_set():
    with pytest.raises(SlaveError, match="'u': a signals component's outputs come from its "
                                         "table and cannot be set"):
        slave(False).set_value("u", 1.0)


def _one_column(time, values, held=False):
    model = ModelInfo("signals", "g", "gyrobot", "none",
                      {"u": Variable("u", 0, "Real", "output", "continuous")}, {"u": ()})
    s = SignalsSlave("s", model, Signals(None, np.array(time), {"u": np.array(values)},
                                         {"u": held}))
    buf = np.zeros(1)
    s.bind(["u"], buf, [], None, [], None, [], None)
    s.setup_experiment(0.0, 1.0)
    s.pull()
    seen = [buf[0]]
    for k in range(2):
        s.do_step(0.5 * k, 0.5)
        s.pull()
        seen.append(buf[0])
    return seen


@pytest.mark.parametrize("held", [False, True])
def test_a_table_of_one_row_is_a_constant(held):
    assert _one_column([0.0], [3.0], held) == [3.0, 3.0, 3.0]


@pytest.mark.parametrize("held, expected", [(False, [5.0, 5.0, 5.0]), (True, [5.0, 5.0, 5.0])])
def test_an_event_at_the_first_time_gives_the_value_after_it(held, expected):
    # rows (0, 1), (0, 5), (1, 5): at t = 0 the second row of time 0, as at any event
    assert _one_column([0.0, 0.0, 1.0], [1.0, 5.0, 5.0], held) == expected
