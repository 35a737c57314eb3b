"""Every validation error of issue 4, provoked, with its message checked; all problems of
one description are reported at once in one ConfigError (orchestrator.system.resolve; a
component's own checks: tests/system/test_components.py)."""

import numpy as np
import pytest

from orchestrator import load_system, run_system


def test_base_is_valid(base, problems_of):
    system = load_system(base)
    assert system.n_steps == 10 and system.order == ["a", "g"]


@pytest.mark.parametrize("edit, loc, words", [
    (lambda c: c["connections"].append("b.y -> g.u"), "connections[2]",
     "unknown component 'b'"),
    (lambda c: c["connections"].append("a.z -> g.k"), "connections[2]",
     "a (RampIntegrator) has no variable 'z'"),
    (lambda c: c["connections"].__setitem__(0, "a.u -> g.u"), "connections[0]",
     "the source a.u is an input, not an output"),
    (lambda c: c["connections"].__setitem__(0, "a.y -> g.echo"), "connections[0]",
     "the target g.echo is an output, not an input"),
    (lambda c: c["connections"].__setitem__(0, "a.count -> g.u"), "connections[0]",
     "type mismatch: a.count is Integer, g.u is Real"),
    (lambda c: c["connections"].append("a.y -> g.u"), "connections[2]",
     "the target g.u is already connected by connections[0]"),
    (lambda c: c["components"]["a"].update(fmu="missing.fmu"), "components.a.fmu",
     "FMU file not found"),
    (lambda c: c["simulation"].update(step=0.3), "simulation.step",
     "does not divide the horizon"),
    (lambda c: c["components"]["a"]["parameters"].update(y0="one"),
     "components.a.parameters.y0", "'one' (str) is not a valid Real value for y0"),
    (lambda c: c["components"]["a"]["parameters"].update(fail_mode=1.5),
     "components.a.parameters.fail_mode", "1.5 (float) is not a valid Integer value"),
    (lambda c: c["components"]["a"]["parameters"].update(gian=2.0),
     "components.a.parameters.gian", "did you mean gain?"),
    (lambda c: c["components"]["a"]["parameters"].update(u=2.0),
     "components.a.parameters.u", "set it under 'start'"),
    (lambda c: c["simulation"].update(order=["a"]), "simulation.order", "missing ['g']"),
    (lambda c: c["components"]["g"].update(step_multiple=3), "components.g.step_multiple",
     "does not divide the 10 steps"),
    (lambda c: c.update(record={"variables": ["a.nothing*"]}), "record.variables[0]",
     "matches no variable"),
    (lambda c: c.update(record={"interval": 0.25}), "record.interval",
     "not a whole number of steps"),
])
def test_semantic_errors(base, problems_of, edit, loc, words):
    edit(base)
    problems, text = problems_of(base)
    assert any(p[0] == loc and words in p[1] for p in problems), problems
    assert words in text


def test_algebraic_loop_is_accepted_and_solved(base):
    """g.y depends directly on g.u: g.y -> g.u is a loop of direct feedthrough. Refused
    before issue 15; now the master solves it: y = -y at every point, so y = 0 (plain
    iteration would oscillate forever on the slope -1; Aitken's secant step solves it)."""
    base["connections"] = ["g.y -> g.u"]
    base["components"]["g"]["start"] = {"u": 3.0}
    system = load_system(base)
    assert system.loops == [(["g"], ["g.u", "g.y"])]
    res = run_system(system)
    assert res.ok and res.metadata["loop"] == "python", res.message
    np.testing.assert_array_equal(res.columns["g.y"], 0.0)
    assert res.metadata["loops"][0]["inputs"] == ["g.u"]


def test_all_problems_at_once(base, problems_of):
    base["connections"] += ["b.y -> g.u", "a.z -> g.k", "a.y -> g.u"]
    base["simulation"]["step"] = 0.3
    base["components"]["a"]["parameters"]["y0"] = "one"
    problems, text = problems_of(base)
    locs = [p[0] for p in problems]
    # connections[2]: unknown component b, and g.u is already connected;
    # connections[3]: no variable a.z, and g.k is a parameter, not an input
    assert locs == ["components.a.parameters.y0", "connections[2]", "connections[2]",
                    "connections[3]", "connections[3]", "connections[4]", "simulation.step"]
    assert "the target g.k is a parameter, not an input" in problems[4][1]
    assert text.splitlines()[0] == "<dict>: 7 problem(s) in the system description:"


def test_unconnected_inputs_are_warned_about(base):
    from orchestrator.system.resolve import unconnected_inputs

    base["connections"] = ["a.y -> g.u"]  # a.u is now fed by nothing
    assert unconnected_inputs(load_system(base)) == [
        ("components.a.start.u", "the input a.u is not connected and has no start value "
                                 "set: it keeps the FMU's start value 0")]
    base["components"]["a"]["start"] = {"u": 0.5}
    assert unconnected_inputs(load_system(base)) == []


def test_an_fmu_instantiable_once_per_process_is_refused_twice():
    """canBeInstantiatedOnlyOncePerProcess: a second component on the same FMU file is
    refused, naming both (the run instantiates all of them in one process)."""
    from orchestrator.errors import ConfigError
    from tests import mocks

    a, b = mocks.Gain("a"), mocks.Gain("b")
    a.model.capabilities["canBeInstantiatedOnlyOncePerProcess"] = True
    cfg = {"components": {"a": {"fmu": "mock"}, "b": {"fmu": "mock"}},
           "simulation": {"stop": 0.2, "step": 0.1}}
    models = {"a": a.model, "b": a.model}
    with pytest.raises(ConfigError) as info:
        load_system(cfg, models=models)
    assert info.value.problems == [(
        "components.b.fmu", "<mock b> can be instantiated only once per process "
        "(canBeInstantiatedOnlyOncePerProcess) and a already instantiates it")]
    b.model.guid = "another"  # another FMU: allowed
    assert load_system(cfg, models={"a": a.model, "b": b.model}).components


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_factor_and_offset_scale_a_connection(algorithm):
    """{connection, convert: Real, factor: 0.5, offset: 3}: the Gain's input is
    0.5 n + 3 for the Counter's n = 0, 1, ..., so its output (2 u) is n + 6."""
    from orchestrator.errors import ConfigError
    from tests import mocks

    conn = {"connection": "c.n -> g.u", "convert": "Real", "factor": 0.5, "offset": 3.0}
    system, res = mocks.run({"c": mocks.Counter("c"), "g": mocks.Gain("g")}, [conn],
                            algorithm=algorithm, stop=0.5)
    assert res.ok, res.message
    np.testing.assert_array_equal(res.columns["g.y"], np.arange(6) + 6.0)
    assert system.resolved_dict()["connections"][0] == {**conn, "delay": 0}
    comps = {"c": mocks.Counter("c"), "g": mocks.Gain("g")}
    models = {n: s.model for n, s in comps.items()}
    cfg = {"components": {"c": {"fmu": "mock"}, "g": {"fmu": "mock"}},
           "connections": [{"connection": "g.y -> g.u", "factor": 2.0, "delay": 1}],
           "simulation": {"stop": 0.2, "step": 0.1}}
    with pytest.raises(ConfigError, match="factor/offset and delay cannot be combined"):
        load_system(cfg, models=models)
    cfg["connections"] = [{"connection": "g.y -> g.u", "factor": 2.0}]
    with pytest.raises(ConfigError, match=r"the algebraic loop of .* goes through the scaled "
                                          r"connection 'g.y -> g.u'"):
        load_system(cfg, models=models)


def _with_units(slave, var: str, unit: str, units: dict):
    """The mock ``slave`` with ``var`` in ``unit`` and the UnitDefinitions ``units``."""
    import dataclasses

    slave.model.variables[var] = dataclasses.replace(slave.model.variables[var], unit=unit)
    slave.model.units = units
    return slave


M, KM, S = ((0, 1, 0, 0, 0, 0, 0, 0), 1.0, 0.0), ((0, 1, 0, 0, 0, 0, 0, 0), 1000.0, 0.0), \
    ((0, 0, 1, 0, 0, 0, 0, 0), 1.0, 0.0)


def test_a_yaml_connection_between_units_is_converted_or_refused():
    """e.y [m] = 5 -> g.u [km]: the FMUs' UnitDefinitions give factor 0.001, so g.u is
    0.005 and g.y (2 u) 0.01 at every row; [m] -> [s] and an undefined unit are refused
    naming both units."""
    from orchestrator.errors import ConfigError
    from tests import mocks

    def slaves(unit, units):
        e = _with_units(mocks.Euler("e"), "y", "m", {"m": M})
        return {"e": e, "g": _with_units(mocks.Gain("g"), "u", unit, units)}

    comps = slaves("km", {"km": KM})
    cfg = {"components": {"e": {"fmu": "mock", "parameters": {"x0": 5.0}},
                          "g": {"fmu": "mock"}},
           "connections": ["e.y -> g.u"], "simulation": {"stop": 0.3, "step": 0.1}}
    system = load_system(cfg, models={n: s.model for n, s in comps.items()})
    (c,) = system.connections
    assert (c.factor, c.offset) == (0.001, 0.0)
    res = run_system(system, slaves=comps)
    assert res.ok, res.message
    np.testing.assert_array_equal(res.columns["g.y"], np.full(4, 2 * 5.0 * 0.001))
    for unit, units, message in (("s", {"s": S}, r"'e.y -> g.u': \[m\] -> \[s\]: 'm' \(m\) "
                                  r"and 's' \(s\) are of different dimensions: refused"),
                                 ("furlong", {}, r"'furlong' is not defined in the FMU's "
                                  r"UnitDefinitions")):
        comps = slaves(unit, units)
        with pytest.raises(ConfigError, match=message):
            load_system(cfg, models={n: s.model for n, s in comps.items()})
