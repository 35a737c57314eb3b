"""The interface declarations (fmus/runtime/variables.py): each constructor's fields, exactly
as the builder and the base read them."""

import pytest

from fmus.runtime import variables
from fmus.runtime.variables import (
    DomainError,
    Var,
    choice,
    integer_output,
    parameter,
    real_input,
    real_output,
)


def test_var_fields_and_defaults():
    v = Var("x", "Real", "output", "continuous", "m", None, "position")
    assert v._fields == ("name", "type", "causality", "variability", "unit", "start",
                         "description", "min", "max", "choices")
    assert (v.min, v.max, v.choices) == (None, None, None)


def test_parameter_is_a_fixed_real_with_a_float_start():
    p = parameter("m", "kg", 10, "mass")
    assert p == Var("m", "Real", "parameter", "fixed", "kg", 10.0, "mass", None, None, None)
    assert type(p.start) is float


def test_tunable_parameter_keeps_its_bounds():
    p = parameter("m", "kg", 2, "mass", tunable=True, min=0.5, max=4.0)
    assert p == Var("m", "Real", "parameter", "tunable", "kg", 2.0, "mass", 0.5, 4.0, None)


def test_choice_is_a_fixed_string_with_its_choices_as_a_tuple():
    c = choice("law", "fl", (s for s in ["fl", "fl_chaos"]), "the law")
    assert c == Var("law", "String", "parameter", "fixed", None, "fl", "the law", None, None,
                    ("fl", "fl_chaos"))
    assert type(c.choices) is tuple


def test_inputs_and_outputs():
    assert real_input("v", "m/s", 1, "speed") == Var(
        "v", "Real", "input", "continuous", "m/s", 1.0, "speed", None, None, None)
    assert type(real_input("v", "m/s", 1, "speed").start) is float
    assert real_output("x", "m", "position") == Var(
        "x", "Real", "output", "continuous", "m", None, "position", None, None, None)
    assert integer_output("n", "count") == Var(
        "n", "Integer", "output", "discrete", None, None, "count", None, None, None)


def test_domain_error_is_an_arithmetic_error():
    assert issubclass(DomainError, ArithmeticError)
    with pytest.raises(ArithmeticError, match="^outside$"):
        raise variables.DomainError("outside")
