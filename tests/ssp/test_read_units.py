"""Connector units of an imported SSD (orchestrator.ssp.read): a connection between two
units is accepted only when they are one definition (ssd:Units: SI exponents, factor,
offset); one needing a conversion, or between dimensions, is refused naming both units."""

from __future__ import annotations

import pytest
from lxml import etree

from orchestrator import ConfigError
from orchestrator.ssp.read import read_ssd, unit_definitions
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
    (_with(lambda r: _unit(r, "km", m=1, factor=1000), _controller_x_in("km")),
     r"robot\.x \[m\] -> controller\.x \[km\]: one dimension \(m\), but the value would "
     r"have to be converted \(x \* 0\.001 \+ 0\), which gyrobot does not apply: refused"),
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
