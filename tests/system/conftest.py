"""Shared by the tests of orchestrator.system: a valid system of two fixture FMUs, and
the problems a description raises."""

import pytest

from orchestrator import ConfigError, load_system


@pytest.fixture()
def base(fixture_fmu):
    """A valid system of two fixture FMUs."""
    return {
        "components": {
            "a": {"fmu": str(fixture_fmu("ramp_integrator.py")), "validate": False,
                  "parameters": {"y0": 1.0}},
            "g": {"fmu": str(fixture_fmu("gain.py")), "validate": False,
                  "parameters": {"k": -1.0}},
        },
        "connections": ["a.y -> g.u", "g.y -> a.u"],
        "simulation": {"start": 0.0, "stop": 1.0, "step": 0.1},
    }


@pytest.fixture()
def problems_of():
    """``problems_of(cfg, **kw)``: the problems and the message of load_system's error."""
    def problems(cfg, **kw):
        with pytest.raises(ConfigError) as info:
            load_system(cfg, **kw)
        return info.value.problems, str(info.value)
    return problems
