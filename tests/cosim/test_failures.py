"""How a failure is reported (orchestrator/cosim/failures.py)."""

from types import SimpleNamespace

import numpy as np
import pytest

from orchestrator.cosim import failures
from orchestrator.cosim.slave import DISCARD, FATAL, WARNING
from orchestrator.errors import RunFailedError


class _Slave:
    def __init__(self, version):
        self.model = SimpleNamespace(fmi_version=version)
        self.fatal = False

    def last_error(self):
        return "it broke"

    def mark_fatal(self):
        self.fatal = True


def _plan(version="2.0"):
    return SimpleNamespace(names=["a", "b"], slaves=[_Slave("2.0"), _Slave(version)],
                           real_store=np.array([1.0, np.nan, np.inf, 2.0]),
                           real_owner=[(0, "u"), (1, "y"), (1, "z"), (0, "v")])


def test_fail_at_names_instance_call_time_status_and_message():
    f = failures.fail_at(_plan(), 1, failures.DO_STEP, DISCARD, 0.25).failure
    assert (f.instance, f.call, f.time, f.status, f.message) == \
        ("b", "fmi2DoStep", 0.25, "discard", "it broke")
    assert str(f) == "b: fmi2DoStep at t=0.25 s returned discard: it broke"


def test_fail_at_renames_the_call_for_fmi3_and_marks_fatal():
    p = _plan("3.0")
    f = failures.fail_at(p, 1, failures.GET_OUTPUTS, FATAL, 1.0).failure
    assert f.call == "fmi3Get* (outputs)" and f.status == "fatal"
    assert p.slaves[1].fatal and not p.slaves[0].fatal


def test_check_status_lets_warning_pass():
    failures.check_status(_plan(), 0, failures.SET_INPUTS, WARNING, 0.0)
    with pytest.raises(RunFailedError, match=r"a: fmi2Set\* \(inputs\) at t=0 s returned"):
        failures.check_status(_plan(), 0, failures.SET_INPUTS, DISCARD, 0.0)


def test_check_finite_names_the_first_value_and_counts_the_others():
    with pytest.raises(RunFailedError) as exc:
        failures.check_finite(_plan(), 0.5)
    f = exc.value.failure
    assert (f.instance, f.call, f.time, f.status, f.message) == \
        ("b", "NaN check", 0.5, "non-finite output", "y = nan (and 1 more)")
    p = _plan()
    p.real_store[1:3] = 0.0
    failures.check_finite(p, 0.5)  # all finite: nothing raised
