"""What the master reads from a modelDescription (orchestrator.system.modelinfo), against
fmpy's own reading of the same file and the fixture's source (tests/fixtures/gain.py)."""

import pytest
from fmpy import read_model_description

from orchestrator.system.modelinfo import read_model_info


def test_gain_fixture(fixture_fmu):
    path = fixture_fmu("gain.py")
    info = read_model_info(path)
    md = read_model_description(str(path), validate=False)
    assert info.model_name == "Gain" and info.fmi_version == "2.0" and info.guid == md.guid
    assert {n: (v.vr, v.causality, v.type) for n, v in info.variables.items()} == {
        v.name: (v.valueReference, v.causality, v.type) for v in md.modelVariables}
    assert set(info.variables) == {"k", "u", "y", "echo"}
    assert info.capabilities["modelIdentifier"] == "Gain"
    # conftest declares y = k u as depending on u, echo on nothing
    assert info.feedthrough_inputs("y") == ("u",)
    assert info.feedthrough_inputs("echo") == ()


def test_undeclared_dependencies_mean_every_input(fixture_fmu):
    info = read_model_info(fixture_fmu("gain.py"))
    info.dependencies["y"] = None
    assert info.feedthrough_inputs("y") == ("u",)  # the one input


def test_declared_type_units_interfaces_and_capability_words():
    """The Reference FMU BouncingBall declares h's unit through its declaredType Position
    (unit m), v's through Velocity (m/s); its interfaces and flags read as words."""
    from orchestrator.system.modelinfo import capability_lines, read_model_info
    from tests.systems import REFERENCE_FMUS

    path = REFERENCE_FMUS / "fmi2" / "BouncingBall.fmu"
    if not path.is_file():
        pytest.skip(f"no Reference FMUs at {REFERENCE_FMUS}")
    mi = read_model_info(path)
    assert (mi.variables["h"].unit, mi.variables["v"].unit) == ("m", "m/s")
    lines = capability_lines(mi)
    assert lines[0] == "interfaces: Model Exchange, Co-Simulation"
    assert lines[1] == "Co-Simulation (modelIdentifier BouncingBall):"
    assert "gets and sets its FMU state" in lines[2] and lines[2].startswith("  yes: ")
    assert "needs an execution tool" in lines[3] and lines[3].startswith("  no: ")
    assert lines[4] == "  maxOutputDerivativeOrder=0"
