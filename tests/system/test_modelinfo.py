"""What the master reads from a modelDescription (orchestrator.system.modelinfo), against
fmpy's own reading of the same file and the fixture's source (tests/fixtures/gain.py)."""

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
