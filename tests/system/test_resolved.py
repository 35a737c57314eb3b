"""orchestrator.system.resolved: the resolved system's dictionary for a result's metadata
(ResolvedSystem.resolved_dict) and a connection's text."""

import json
from pathlib import Path

import msgspec

from orchestrator import load_system


def test_resolved_dict_fills_in_what_was_resolved(base, fixture_fmu):
    base["record"] = {"interval": 0.5}
    system = load_system(base)
    d = system.resolved_dict()
    assert json.loads(json.dumps(d)) == d  # plain JSON
    for name, fx in (("a", "ramp_integrator.py"), ("g", "gain.py")):
        assert Path(d["components"][name]["fmu_path"]).samefile(fixture_fmu(fx))
    assert d["components"]["a"]["parameters"] == {"y0": 1.0}
    assert d["components"]["g"]["parameters"] == {"k": -1.0}
    assert d["simulation"]["order"] == ["a", "g"]
    assert d["simulation"]["n_steps"] == 10  # 1 s / 0.1 s
    assert d["record"]["variables"] == ["a.y", "a.count", "g.y", "g.echo"]
    assert d["record"]["every_steps"] == 5  # 0.5 s / 0.1 s
    assert "fmu_path" not in msgspec.to_builtins(system.config)["components"]["a"]  # not mutated
    assert system.resolved_dict() == d


def test_a_connection_reads_as_written(base):
    base["connections"] = ["a.y   ->  g.u", "g.y -> a.u"]
    assert [str(c) for c in load_system(base).connections] == ["a.y -> g.u", "g.y -> a.u"]
