"""The Slave protocol (orchestrator/cosim/slave.py): the FMI status codes, the default
stepping calls and ``last_error``."""

import pytest

from orchestrator.cosim import slave
from orchestrator.cosim.slave import DISCARD, ERROR, FATAL, OK, PENDING, WARNING, Slave


def test_status_codes_and_names_are_fmi_s():
    # FMI 2.0 fmi2Status / FMI 3.0 fmi3Status: OK 0, Warning 1, Discard 2, Error 3, Fatal 4
    assert (OK, WARNING, DISCARD, ERROR, FATAL, PENDING) == (0, 1, 2, 3, 4, 5)
    assert [slave.status_name(c) for c in range(6)] == \
        ["ok", "warning", "discard", "error", "fatal", "pending"]
    assert slave.status_name(6) == "illegal status 6"
    assert slave.SIDES == ("push", "pull", "pull_recorded")


def test_the_default_stepping_calls_move_nothing_and_return_ok():
    s = Slave()
    assert (s.push(), s.pull(), s.pull_recorded(), s.do_step(0.0, 0.1), slave.ok()) == \
        (OK,) * 5


@pytest.mark.parametrize("messages, text", [
    ([], ""),
    ([(OK, "logAll", "started")], "started"),  # no warning: the last message
    ([(WARNING, "logStatusWarning", "clipped"), (OK, "logAll", "step done")], "clipped"),
    ([(ERROR, "logStatusError", "first"), (DISCARD, "logStatusDiscard", "second"),
      (OK, "logAll", "after")], "second"),  # the latest of warning or worse
])
def test_last_error(messages, text):
    s = Slave()
    s.messages = messages
    assert s.last_error() == text
