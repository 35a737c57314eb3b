"""Overrides and an experiment's layers of them (orchestrator.system.overrides)."""

import pytest

from orchestrator import ConfigError, load_system
from orchestrator.system.overrides import (
    apply_layers,
    apply_overrides,
    blame_overrides,
    override_key,
    relocate,
)


def test_overrides(base):
    system = load_system(base, overrides={"a.y0": 3.0, "simulation.stop": 2.0})
    assert system.components["a"].parameters["y0"] == 3.0 and system.n_steps == 20
    with pytest.raises(ConfigError, match="unknown component or section 'zz'"):
        load_system(base, overrides={"zz.k": 1.0})


def test_an_overrides_problems_are_located_at_it_in_the_named_file(base, tmp_path):
    path = tmp_path / "sys.yaml"
    import yaml

    path.write_text(yaml.safe_dump(base))
    with pytest.raises(ConfigError) as info:  # the component name: near names, the file
        load_system(path, overrides={"aa.y0": 1.0})
    assert info.value.source == str(path)
    (loc, msg), = info.value.problems
    assert loc == "overrides.aa.y0"
    assert msg.startswith("unknown component or section 'aa' (did you mean a?); allowed: ")
    for key, near in (("a.y00", "did you mean y0?"), ("simulation.stpo", "did you mean 'stop'")):
        with pytest.raises(ConfigError) as info:  # a variable, a schema key
            load_system(path, overrides={key: 1.0})
        (loc, msg), = info.value.problems
        assert loc == f"overrides.{key}" and near in msg


def test_blame_overrides_moves_only_what_an_override_set():
    exc = ConfigError([("components.a.parameters.k", "bad k"), ("simulation.step", "bad h"),
                       ("components.a.parameters.j", "bad j")], "f.yaml")
    out = blame_overrides(exc, {"a.k": 1.0, "simulation.step": 0.3})
    assert out.source == "f.yaml"
    assert out.problems == [("overrides.a.k", "bad k"), ("overrides.simulation.step", "bad h"),
                            ("components.a.parameters.j", "bad j")]


RAW = {"components": {"a": {"fmu": "a.fmu", "parameters": {"k": 1.0}, "start": {"u": 0.0}}},
       "simulation": {"stop": 1.0, "step": 0.1}}


def test_apply_overrides_routes_inputs_to_start_and_copies():
    out = apply_overrides(RAW, {"a.k": 2.0, "a.u": 5.0, "a.new": 1, "simulation.stop": 3.0})
    assert out["components"]["a"]["parameters"] == {"k": 2.0, "new": 1}
    assert out["components"]["a"]["start"] == {"u": 5.0}
    assert out["simulation"] == {"stop": 3.0, "step": 0.1}
    assert RAW["components"]["a"]["parameters"] == {"k": 1.0}  # the input is not changed
    with pytest.raises(ConfigError) as info:
        apply_overrides(RAW, {"k": 1.0, "b.k": 1.0})
    assert info.value.problems == [
        ("overrides.k", "expected 'instance.variable' or 'simulation.key' / 'record.key'"),
        ("overrides.b.k", "unknown component or section 'b'; allowed: a, simulation, record")]


def test_layers_later_wins_and_problems_are_located():
    layers = [("set", "", {"a.k": 2.0}), ("cases[0].set", "case 'x': ", {"a.k": 3.0, "b.k": 1}),
              ("overrides", "", {"simulation.step": 0.5})]
    out, problems = apply_layers(RAW, layers)
    assert out["components"]["a"]["parameters"]["k"] == 3.0
    assert out["simulation"]["step"] == 0.5
    assert problems == [("cases[0].set.b.k", "case 'x': unknown component or section 'b'; "
                                             "allowed: a, simulation, record")]
    assert RAW["components"]["a"]["parameters"]["k"] == 1.0


@pytest.mark.parametrize("loc, key", [
    ("components.robot.parameters.m", "robot.m"),
    ("components.robot.start.x", "robot.x"),
    ("simulation.step", "simulation.step"),
    ("record.interval", "record.interval"),
    ("components.u.interpolation", "u.interpolation"),  # a signals component's key
    ("components.robot.fmu", None),
    ("connections[2]", None),
])
def test_override_key(loc, key):
    assert override_key(loc) == key


def test_relocate_blames_the_last_layer_setting_the_key():
    exc = ConfigError([("components.a.parameters.k", "bad k"), ("simulation.step", "bad h"),
                       ("connections[0]", "bad wire")])
    layers = [("set", "", {"a.k": 2.0, "simulation.step": 0.3}),
              ("grid", "case 'g': ", {"a.k": 5.0})]
    placed, elsewhere = relocate(exc, layers)
    assert placed == [("grid.a.k", "case 'g': bad k"), ("set.simulation.step", "bad h")]
    assert elsewhere == [("system.connections[0]", "bad wire")]
