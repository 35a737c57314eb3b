"""The schema checker (orchestrator.system.structs) against msgspec itself: on the Structs
msgspec can convert alone (no union of Structs, no After marker), the checker's own walk
(what builds the Structs msgspec cannot convert alone: a system, a connection with
options, an experiment) gives exactly msgspec's value for a valid mapping, and an invalid
one reports at least msgspec's first problem, at msgspec's location, with every other
problem beside it."""

import re

import msgspec
import pytest

from orchestrator.results.metrics import MetricSpec
from orchestrator.system import structs
from orchestrator.system.schema import (
    ComponentConfig,
    LoopsConfig,
    RecordConfig,
    SimulationConfig,
    SolverConfig,
)
from orchestrator.system.structs import check

VALID = [
    (SimulationConfig, {"stop": 10, "step": 0.01}),
    (SimulationConfig, {"start": 1.5, "stop": 2.0, "step": 1, "algorithm": "jacobi",
                        "order": ["a", "b"], "step_timeout": 0,
                        "step_control": {"tolerance": 1e-6, "output": "grid"}}),
    (RecordConfig, {"variables": ["robot.*"], "interval": 0.1}),
    (LoopsConfig, {"tolerance": 1e-8, "max_iterations": 5, "method": "redo-step"}),
    (SolverConfig, {"method": "rk45", "rtol": 1e-4, "atol": 1e-8}),
    (ComponentConfig, {"fmu": "a.fmu", "parameters": {"m": 10, "law": "fl", "on": True},
                       "validate": False, "solver": {"max_step": 0.5}, "step_multiple": 2}),
    (MetricSpec, {"transient": 2, "velocity": ["c.v", "c.w"]}),
]


@pytest.mark.parametrize(("struct", "data"), VALID, ids=lambda v: getattr(v, "__name__", ""))
def test_a_valid_mapping_gives_msgspecs_own_value(struct, data):
    assert check(data, struct) == (msgspec.convert(data, struct, strict=True), [])
    # check() converts these with msgspec in one call; the walk, part by part, is what the
    # Structs msgspec cannot convert alone are built by: it must give msgspec's value
    problems = []
    walked = structs._walking(struct, ())(data, "", problems)
    expected = msgspec.convert(data, struct, strict=True)
    assert problems == [] and walked == expected
    assert [type(v) for v in msgspec.structs.astuple(walked)] == \
        [type(v) for v in msgspec.structs.astuple(expected)]


INVALID = [
    (SimulationConfig, {"stop": "ten", "step": 0.01}),
    (SimulationConfig, {"stop": True, "step": 0.01}),  # a Boolean is not a number
    (SimulationConfig, {"stop": 1, "step": 0}),
    (SimulationConfig, {"stop": 1, "step": 0.1, "algorithm": "newton"}),
    (SimulationConfig, {"stop": 1, "step": 0.1, "step_control": {"tolerance": -1}}),
    (RecordConfig, {"variables": "robot.x"}),
    (LoopsConfig, {"max_iterations": 0}),
    (LoopsConfig, {"max_iterations": 2.0}),  # strict: no float for an integer
    (ComponentConfig, {"fmu": "a.fmu", "parameters": {"m": [1, 2]}}),
    (ComponentConfig, {"fmu": "a.fmu", "validate": "yes"}),
    (MetricSpec, {"velocity": ["c.v"]}),
]


def _msgspec_location(message: str) -> str:
    """The location msgspec gives (``$.a.b[1]``; ``$.a[...]`` for a mapping's value: it
    does not name the key) as a pattern of the checker's (``a.b\\[1]``, ``a\\.\\S+``)."""
    found = re.search(r" - at `\$(.*)`$", message)
    where = found.group(1).lstrip(".") if found else ""
    return re.escape(where).replace(re.escape("[...]"), r"\.\S+")


@pytest.mark.parametrize(("struct", "data"), INVALID, ids=lambda v: getattr(v, "__name__", ""))
def test_an_invalid_mapping_reports_msgspecs_problem_at_its_location(struct, data):
    with pytest.raises(msgspec.ValidationError) as info:
        msgspec.convert(data, struct, strict=True)
    value, problems = check(data, struct)
    assert value is None
    where = _msgspec_location(str(info.value))
    assert any(re.fullmatch(where, loc) for loc, _ in problems), (where, problems)


def test_every_problem_of_a_nested_mapping_at_once():
    data = {"fmu": 3, "parameters": {"a": [1], "b": 2, "c": {"x": 1}}, "solvr": {},
            "solver": {"rtol": 0, "method": "euler"}, "step_multiple": 0}
    _, problems = check(data, ComponentConfig, "components.robot")
    assert problems == [
        ("components.robot.solvr", "unknown key (a typo?); did you mean 'solver'?"),
        ("components.robot.fmu", "expected a string (got 3)"),
        ("components.robot.parameters.a",
         "expected true or false, a number or a string (got [1])"),
        ("components.robot.parameters.c",
         "expected true or false, a number or a string (got {'x': 1})"),
        ("components.robot.step_multiple", "must be greater than or equal to 1 (got 0)"),
        ("components.robot.solver.method",
         "must be 'cvode', 'rk45' or 'dop853' (got 'euler')"),
        ("components.robot.solver.rtol", "must be greater than 0 (got 0)"),
    ]


def test_an_integer_stays_an_integer_and_a_pair_becomes_a_tuple():
    sim, _ = check({"stop": 10, "step": 1}, SimulationConfig)
    assert (sim.stop, type(sim.stop), sim.start, type(sim.start)) == (10, int, 0.0, float)
    spec, _ = check({"velocity": ["c.v", "c.w"]}, MetricSpec)
    assert spec.velocity == ("c.v", "c.w") and hash(spec)  # frozen, hashable
