"""The schema (orchestrator.system.schema): unknown keys, missing keys, wrong types and
syntax, every problem at once with its location."""

import pytest

from orchestrator import ConfigError
from orchestrator.system.schema import (
    ComponentConfig,
    SimulationConfig,
    SystemConfig,
    parse_config,
)
from orchestrator.system.structs import allowed_keys


@pytest.mark.parametrize("edit, loc, words", [
    (lambda c: c["simulation"].update(stpe=0.1), "simulation.stpe", "unknown key"),
    (lambda c: c["components"]["a"].update(paramters={}), "components.a.paramters",
     "unknown key"),
    (lambda c: c.update(conections=[]), "conections", "unknown key"),
    (lambda c: c["simulation"].pop("stop"), "simulation.stop", "required key is missing"),
    (lambda c: c["simulation"].update(algorithm="newton"), "simulation.algorithm",
     "'gauss-seidel' or 'jacobi'"),
    (lambda c: c["connections"].append("a.y => g.u"), "connections[2]",
     "'a.y => g.u' is not a connection: expected 'source.output -> target.input'"),
    (lambda c: c["simulation"].update(step=-0.1), "simulation.step", "greater than 0"),
])
def test_schema_errors(base, problems_of, edit, loc, words):
    edit(base)
    problems, text = problems_of(base)
    assert any(p[0] == loc and words in p[1] for p in problems), problems
    assert loc in text


def test_all_schema_problems_at_once(base, problems_of):
    base["simulation"]["stpe"] = 1
    base["components"]["a"]["validat"] = False
    base["record"] = {"interval": "often"}
    problems, _ = problems_of(base)
    assert {p[0] for p in problems} == {"simulation.stpe", "components.a.validat",
                                        "record.interval"}


def test_a_valid_mapping_gets_the_defaults():
    cfg = parse_config({"components": {"a": {"fmu": "a.fmu"}},
                        "simulation": {"stop": 1.0, "step": 0.5}})
    assert isinstance(cfg, SystemConfig)
    assert (cfg.simulation.start, cfg.simulation.algorithm) == (0.0, "gauss-seidel")
    assert cfg.components["a"].step_multiple == 1 and cfg.components["a"].validate_fmu
    assert cfg.record.variables is None and cfg.connections == []


def test_not_a_mapping():
    with pytest.raises(ConfigError) as info:
        parse_config([1, 2], "f.yaml")
    assert info.value.problems == [("", "the system description must be a mapping, got list")]


def test_allowed_keys_of_a_nested_mapping(base, problems_of):
    assert allowed_keys(SimulationConfig) == [  # issue 14: timeouts
        "start", "stop", "step", "algorithm", "order", "step_timeout", "case_timeout",
        "step_control"]
    assert allowed_keys(ComponentConfig) == [  # validate_fmu as written in YAML
        "fmu", "parameters", "start", "step_multiple", "validate", "interface", "solver",
        "feedthrough"]
    base["components"]["a"]["zzz"] = 1  # no near match: the keys allowed there
    problems, _ = problems_of(base)
    assert problems == [("components.a.zzz", "unknown key (a typo?); allowed: "
                         + ", ".join(allowed_keys(ComponentConfig)))]


def test_a_connection_typo_is_one_located_problem(base):
    base["connections"][1:1] = ["a.y => g.u", "a.y - > g.u"]
    with pytest.raises(ConfigError) as info:
        parse_config(base, "sys.yaml")
    assert info.value.problems == [
        ("connections[1]", "'a.y => g.u' is not a connection: expected "
                           "'source.output -> target.input'"),
        ("connections[2]", "'a.y - > g.u' is not a connection: expected "
                           "'source.output -> target.input'")]
