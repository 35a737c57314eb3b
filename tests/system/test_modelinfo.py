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
    # the Model Exchange interface, against the file's own XML (2 states h, v; 1 indicator)
    me = _me_element(path)
    assert lines[1] == (f"Model Exchange (modelIdentifier {me.get('modelIdentifier')}): "
                        "2 continuous state(s), 1 event indicator(s):")
    # FMI 2.0: completedIntegratorStepNotNeeded defaults to false, and this file leaves it out
    assert me.get("canGetAndSetFMUstate") == "true"
    assert me.get("completedIntegratorStepNotNeeded") is None
    assert lines[2] == "  yes: gets and sets its FMU state, needs completedIntegratorStep"
    assert lines[3] == "  no: -"
    lines = lines[:1] + lines[4:]
    assert lines[1] == "Co-Simulation (modelIdentifier BouncingBall):"
    assert "gets and sets its FMU state" in lines[2] and lines[2].startswith("  yes: ")
    assert "needs an execution tool" in lines[3] and lines[3].startswith("  no: ")
    assert lines[4] == "  maxOutputDerivativeOrder=0"


def _me_element(path):
    """The <ModelExchange> element of an FMU's modelDescription.xml, read with the
    standard library (not fmpy)."""
    import xml.etree.ElementTree as ET
    import zipfile

    with zipfile.ZipFile(path) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    return root.find("ModelExchange")


def test_model_exchange_only_fmu_has_no_co_simulation_lines(tmp_path):
    """An FMU with its Co-Simulation interface removed (VanDerPol, FMI 3.0) shows only its
    Model Exchange interface: 2 states, 0 event indicators, as its XML declares."""
    from orchestrator.system.modelinfo import capability_lines, read_model_info
    from tests.systems import REFERENCE_FMUS, model_exchange_only

    src = REFERENCE_FMUS / "fmi3" / "VanDerPol.fmu"
    if not src.is_file():
        pytest.skip(f"no Reference FMUs at {REFERENCE_FMUS}")
    dst = model_exchange_only(src, tmp_path / "VanDerPolME.fmu")
    lines = capability_lines(read_model_info(dst))
    assert lines == ["interfaces: Model Exchange",
                     "Model Exchange (modelIdentifier VanDerPol): 2 continuous state(s), "
                     "0 event indicator(s):",
                     "  yes: gets and sets its FMU state",
                     "  no: needs completedIntegratorStep"]
