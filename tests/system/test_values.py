"""Single values (orchestrator.system.values): whole numbers of steps, types, ranges,
a String's choices."""

import pytest

from orchestrator.system.modelinfo import Variable
from orchestrator.system.values import check_value, whole_steps


def test_step_rational_test():
    assert whole_steps(10.0, 1e-3) == (10000, 10000.0)
    assert whole_steps(0.7 - 0.1, 0.1)[0] == 6  # 0.6 - 1e-16: within the 1e-9 tolerance
    assert whole_steps(1.0, 0.3)[0] is None
    assert whole_steps(1.0, 1.0 / 3.0 + 1e-6)[0] is None

REAL = Variable("alpha", 0, "Real", "parameter", "fixed", min=0.0, max=0.5, unit="1")
INT = Variable("n", 1, "Integer", "parameter", "fixed")
LAW = Variable("law", 2, "String", "parameter", "fixed")


@pytest.mark.parametrize("var, value, choices, message", [
    (REAL, 0.25, None, None),
    (REAL, 0, None, None),  # an int is a valid Real
    (REAL, True, None, "True (bool) is not a valid Real value for alpha"),
    (REAL, 0.6, None, "alpha=0.6 is outside its allowed range [0, 0.5] (the FMU's min/max, "
                      "unit 1)"),
    (REAL, float("nan"), None, "alpha=nan is not a finite Real value"),
    (REAL, 10**400, None, f"alpha={10**400!r} is not a finite Real value"),
    (INT, 2**31, None, "n=2147483648 does not fit an FMI Integer (32 bits)"),
    (INT, -2**31, None, None),
    (INT, 1.0, None, "1.0 (float) is not a valid Integer value for n"),
    (LAW, "fl", ("fl", "fl_chaos"), None),
    (LAW, "fll", ("fl", "fl_chaos"), "law='fll' is not one of its allowed values 'fl', "
                                     "'fl_chaos'"),
    (LAW, "anything", None, None),  # no declared choices: any String
])
def test_check_value(var, value, choices, message):
    assert check_value(var, value, choices) == message

