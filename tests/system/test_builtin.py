"""gyrobot's built-in components (orchestrator.system.builtin): names, FMI versions and the
String choices their INTERFACE declares (the values listed in each fmus/*/README.md)."""

import pytest

from orchestrator.system.builtin import builtin_choices, builtin_spec


@pytest.mark.parametrize("fmu, spec", [
    ("gyroscope", ("gyroscope", 2)),
    ("robot@fmi3", ("robot", 3)),
    ("controller@fmi2", ("controller", 2)),
    ("path/to/robot.fmu", None),
])
def test_builtin_spec(fmu, spec):
    assert builtin_spec(fmu) == spec


@pytest.mark.parametrize("fmu, words", [
    ("robto@fmi3", "unknown built-in component 'robto' (built-in: gyroscope, reference, "
                   "robot, controller) (did you mean robot?)"),
    ("robot@fmi4", "FMI 4 is not built (allowed: robot@fmi2, robot@fmi3)"),
])
def test_builtin_spec_refuses(fmu, words):
    with pytest.raises(ValueError, match=None) as info:
        builtin_spec(fmu)
    assert words in str(info.value)


def test_choices():
    assert builtin_choices("controller") == {
        "law": ("fl", "fl_chaos", "torque_fl", "torque_fl_chaos", "dfl", "dfl_chaos",
                "torque_dfl", "torque_dfl_chaos")}
    assert builtin_choices("gyroscope") == {}
    assert set(builtin_choices("robot")) == {"model"}
    assert set(builtin_choices("reference")) == {"shape"}
