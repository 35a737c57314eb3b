"""The feedthrough graph (orchestrator.system.graph), on hand-made models: every expected
order and cycle below is worked out by hand from the edges."""

from orchestrator.system.graph import (
    feedthrough_inputs,
    find_cycle,
    fmu_edges,
    topological,
    variable_edges,
)
from orchestrator.system.modelinfo import ModelInfo, Variable
from orchestrator.system.resolved import Connection


def model(inputs, outputs, deps):
    """A ModelInfo with Real ``inputs`` and ``outputs``; ``deps``: output -> inputs (None:
    undeclared)."""
    variables = {n: Variable(n, i, "Real", "input", "continuous") for i, n in enumerate(inputs)}
    variables |= {n: Variable(n, 100 + i, "Real", "output", "continuous")
                  for i, n in enumerate(outputs)}
    return ModelInfo("M", "g", None, "2.0", variables, deps)


def test_topological_ties_broken_by_priority():
    # a -> c, b -> c, c -> d; a and b are both ready first: priority puts b before a
    edges = {"a": {"c"}, "b": {"c"}, "c": {"d"}}
    prio = {"b": 0, "a": 1, "c": 2, "d": 3}.get
    assert topological(["a", "b", "c", "d"], edges, prio) == (["b", "a", "c", "d"], [])


def test_topological_leaves_a_cycle_out():
    edges = {"a": {"b"}, "b": {"c"}, "c": {"b"}}
    order, left = topological(["a", "b", "c"], edges, {"a": 0, "b": 1, "c": 2}.get)
    assert (order, left) == (["a"], ["b", "c"])


def test_find_cycle():
    edges = {"x": {"y"}, "y": {"z"}, "z": {"y"}}
    assert find_cycle(edges, ["x", "y", "z"]) == ["y", "z", "y"]
    assert find_cycle(edges, ["x", "y"]) == []  # z left out: no cycle
    assert find_cycle({"a": {"b"}}, ["a", "b"]) == []


def test_feedthrough_and_edges():
    models = {"p": model(["u"], ["y"], {"y": ()}),          # no feedthrough
              "c": model(["e", "w"], ["v"], {"v": None})}   # undeclared: every input
    assert feedthrough_inputs(models) == {"p": set(), "c": {"e", "w"}}
    wires = [Connection("p", "y", "c", "e", "Real"), Connection("c", "v", "p", "u", "Real")]
    assert variable_edges(models, wires) == {"p.y": {"c.e"}, "c.v": {"p.u"},
                                             "c.e": {"c.v"}, "c.w": {"c.v"}}
    # only the connection into an input fed through orders the FMUs: p before c
    assert fmu_edges(models, wires, feedthrough_inputs(models)) == {"p": {"c"}, "c": set()}
