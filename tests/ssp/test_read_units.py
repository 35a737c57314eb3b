"""Connector units of an imported SSD (orchestrator.ssp.read): a connection between two
units is accepted only when they are one definition (ssd:Units: SI exponents, factor,
offset); one needing a conversion, or between dimensions, is refused naming both units."""

from __future__ import annotations

import numpy as np
import pytest
from lxml import etree

from orchestrator import ConfigError
from orchestrator.ssp.read import read_ssd, unit_conversion, unit_definitions
from tests.ssp.conftest import NS, _edited


def _unit(root, name, **base):
    u = etree.SubElement(root.find("ssd:Units", NS), f"{{{NS['ssc']}}}Unit", name=name)
    etree.SubElement(u, f"{{{NS['ssc']}}}BaseUnit", {k: str(v) for k, v in base.items()})


def _controller_x_in(unit):
    """robot.x [m] -> controller.x, whose connector gets ``unit``."""
    def edit(root):
        c = root.find(".//ssd:Component[@name='controller']/ssd:Connectors/"
                      "ssd:Connector[@name='x']/ssc:Real", NS)
        c.set("unit", unit)
    return edit


def _with(*edits):
    def edit(root):
        for e in edits:
            e(root)
    return edit


@pytest.mark.parametrize("edit, message", [
    (_with(lambda r: _unit(r, "degC", K=1, offset=273.15), _controller_x_in("degC")),
     r"robot\.x \[m\] -> controller\.x \[degC\]: 'm' \(m\) and 'degC' \(K\) are of "
     r"different dimensions: refused"),
    (_controller_x_in("m/s"), r"'m' \(m\) and 'm/s' \(m s\^-1\) are of different dimensions"),
    (_controller_x_in("furlong"), r"'furlong' is not defined in ssd:Units"),
])
def test_a_connection_between_units_is_refused(edit, message, circle_ssp, tmp_path):
    ssd = _edited(circle_ssp, tmp_path, edit)
    with pytest.raises(ConfigError, match=message) as err:
        read_ssd(ssd)
    assert str(ssd) in str(err.value)


def test_a_unit_conversion_is_a_scaled_connection(circle_ssp, tmp_path):
    """m -> km: y = x * 1 / 1000 (SI = factor * value + offset on both sides)."""
    edit = _with(lambda r: _unit(r, "km", m=1, factor=1000), _controller_x_in("km"))
    data, _ = read_ssd(_edited(circle_ssp, tmp_path, edit))
    assert {"connection": "robot.x -> controller.x", "factor": 0.001,
            "offset": 0.0} in data["connections"]


def test_unit_conversion_with_an_offset():
    """degC -> degF: y = (x + 273.15 - 459.67 * 5/9) / (5/9) = 1.8 x + 32."""
    defs = {"degC": ((0, 0, 0, 0, 1, 0, 0, 0), 1.0, 273.15),
            "degF": ((0, 0, 0, 0, 1, 0, 0, 0), 5 / 9, 273.15 - 32 * 5 / 9)}
    factor, offset = unit_conversion("degC", "degF", defs)
    assert factor == pytest.approx(1.8, rel=1e-15)
    assert offset == pytest.approx(32.0, rel=1e-13)
    assert unit_conversion("degC", None, defs) == (1.0, 0.0)


def test_suppress_unit_conversion_passes_the_value(circle_ssp, tmp_path):
    def edit(root):
        _unit(root, "km", m=1, factor=1000)
        _controller_x_in("km")(root)
        conn = root.find(".//ssd:Connection[@endConnector='x'][@endElement='controller']", NS)
        conn.set("suppressUnitConversion", "true")
    data, _ = read_ssd(_edited(circle_ssp, tmp_path, edit))
    assert "robot.x -> controller.x" in data["connections"]


@pytest.mark.parametrize("suppress, factor, offset", [
    (False, 2 * 0.001, 1.0),  # m -> km first, then 2 y + 1 (SSP 1.0: after the units)
    (True, 2.0, 1.0),  # suppressUnitConversion: the transformation instead
])
def test_a_linear_transformation_follows_the_unit_conversion(suppress, factor, offset,
                                                             circle_ssp, tmp_path):
    def edit(root):
        _unit(root, "km", m=1, factor=1000)
        _controller_x_in("km")(root)
        conn = root.find(".//ssd:Connection[@endConnector='x'][@endElement='controller']", NS)
        etree.SubElement(conn, f"{{{NS['ssc']}}}LinearTransformation", factor="2", offset="1")
        if suppress:
            conn.set("suppressUnitConversion", "true")
    data, _ = read_ssd(_edited(circle_ssp, tmp_path, edit))
    found = [c for c in data["connections"] if isinstance(c, dict)
             and c["connection"] == "robot.x -> controller.x"]
    assert len(found) == 1
    assert found[0]["factor"] == pytest.approx(factor, rel=1e-15)
    assert found[0]["offset"] == offset


def test_two_names_of_one_unit_connect(circle_ssp, tmp_path):
    ssd = _edited(circle_ssp, tmp_path, _with(lambda r: _unit(r, "metre", m=1),
                                               _controller_x_in("metre")))
    data, _ = read_ssd(ssd)
    assert "robot.x -> controller.x" in data["connections"]


def test_unit_definitions_read_exponents_factor_offset():
    root = etree.fromstring(
        f'<ssd:SystemStructureDescription xmlns:ssd="{NS["ssd"]}" xmlns:ssc="{NS["ssc"]}">'
        '<ssd:Units><ssc:Unit name="km/h"><ssc:BaseUnit m="1" s="-1" factor="0.2777777777777778"'
        '/></ssc:Unit><ssc:Unit name="bad"><ssc:BaseUnit m="x"/></ssc:Unit></ssd:Units>'
        '</ssd:SystemStructureDescription>')
    problems = []
    assert unit_definitions(root, problems) == {
        "km/h": ((0, 1, -1, 0, 0, 0, 0, 0), 0.2777777777777778, 0.0)}
    assert problems and problems[0][0] == "ssd:Units/ssc:Unit[bad]"


def _run_chain(tmp_path, ssd: bool):
    """Reference FMUs: Dahlquist a.x [m] -> Feedthrough f.Float64_continuous_input [km],
    from an SSD (units m, km) or from YAML (factor: 0.001)."""
    from orchestrator import load_system, run_system
    from tests.systems import REFERENCE_FMUS

    dq, ft = REFERENCE_FMUS / "fmi2" / "Dahlquist.fmu", REFERENCE_FMUS / "fmi2" / "Feedthrough.fmu"
    if not (dq.is_file() and ft.is_file()):
        pytest.skip(f"the Reference FMUs are not at {REFERENCE_FMUS}")
    if ssd:
        def comp(name, fmu, conn, kind, unit):
            return (f'<ssd:Component name="{name}" type="application/x-fmu-sharedlibrary" '
                    f'source="{fmu}"><ssd:Connectors><ssd:Connector name="{conn}" '
                    f'kind="{kind}"><ssc:Real unit="{unit}"/></ssd:Connector>'
                    '</ssd:Connectors></ssd:Component>')
        text = (f'<ssd:SystemStructureDescription version="1.0" name="c" xmlns:ssd="{NS["ssd"]}"'
                f' xmlns:ssc="{NS["ssc"]}"><ssd:System name="c"><ssd:Elements>'
                f'{comp("a", dq, "x", "output", "m")}'
                f'{comp("f", ft, "Float64_continuous_input", "input", "km")}</ssd:Elements>'
                '<ssd:Connections><ssd:Connection startElement="a" startConnector="x" '
                'endElement="f" endConnector="Float64_continuous_input"/></ssd:Connections>'
                '</ssd:System><ssd:Units><ssc:Unit name="m"><ssc:BaseUnit m="1"/></ssc:Unit>'
                '<ssc:Unit name="km"><ssc:BaseUnit m="1" factor="1000"/></ssc:Unit></ssd:Units>'
                '<ssd:DefaultExperiment startTime="0" stopTime="1"/>'
                '</ssd:SystemStructureDescription>')
        path = tmp_path / "SystemStructure.ssd"
    else:
        text = (f"name: c\ncomponents:\n  a: {{fmu: '{dq}'}}\n  f: {{fmu: '{ft}'}}\n"
                "connections:\n  - {connection: 'a.x -> f.Float64_continuous_input', "
                "factor: 0.001}\nsimulation: {start: 0.0, stop: 1.0, step: 0.1}\n")
        path = tmp_path / "c.yaml"
    path.write_text(text)
    res = run_system(load_system(path, overrides={"simulation.step": 0.1}))
    assert res.ok, res.message
    return res


@pytest.mark.parametrize("ssd", [True, False], ids=["ssd-units", "yaml-factor"])
def test_a_converted_connection_scales_the_value_in_the_run(ssd, tmp_path):
    """The Feedthrough's output (its input, passed through) is a.x / 1000 at every
    communication point; such a system runs in the reference loop."""
    res = _run_chain(tmp_path, ssd)
    df = res.dataframe
    assert len(df) == 11 and df["a.x"].iloc[-1] < 1.0
    np.testing.assert_array_equal(df["f.Float64_continuous_output"], df["a.x"] * 0.001)
    assert res.metadata["loop"] == "python"
