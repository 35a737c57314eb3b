"""orchestrator.ssp.strict through ``read_ssd``: an SSD element, attribute or attribute
value the import does not apply is refused, naming the element (its path in the file), the
file, and what is supported; nothing is dropped in silence."""

from __future__ import annotations

import pytest
from lxml import etree

from orchestrator import ConfigError
from orchestrator.ssp.read import read_ssd
from orchestrator.ssp.strict import APPLIED, check_applied
from tests.ssp.conftest import NS, _edited


def _q(prefix, tag):
    return f"{{{NS[prefix]}}}{tag}"


def _robot(root):
    return root.find(".//ssd:Component[@name='robot']", NS)


def _implementation(root):
    _robot(root).set("implementation", "ModelExchange")


def _unknown_attribute(root):
    _robot(root).set("foo", "1")


def _enumeration_parameter(root):
    p = root.find(".//ssd:Component[@name='robot']//ssv:Parameter", NS)
    for c in list(p):
        p.remove(c)
    etree.SubElement(p, _q("ssv", "Enumeration"), value="a")


def _inout(root):
    _robot(root).find("ssd:Connectors/ssd:Connector", NS).set("kind", "inout")


def _units_differ(root):
    conn = root.find(".//ssd:Connection", NS)
    comp = root.find(f".//ssd:Component[@name='{conn.get('endElement')}']", NS)
    c = comp.find(f"ssd:Connectors/ssd:Connector[@name='{conn.get('endConnector')}']", NS)
    c.find("ssc:Real", NS).set("unit", "km")


def _mapping_transformation(root):
    binding = root.find(".//ssd:Component[@name='robot']//ssd:ParameterBinding", NS)
    m = etree.SubElement(binding, f"{{{NS['ssd']}}}ParameterMapping")
    pm = etree.SubElement(m, _q("ssm", "ParameterMapping"))
    e = etree.SubElement(pm, _q("ssm", "MappingEntry"), source="a", target="b")
    etree.SubElement(e, _q("ssc", "EnumerationMappingTransformation"))


@pytest.mark.parametrize("edit, message", [
    (_implementation, r"ssd:System\[closed_loop_circle\]/ssd:Elements/ssd:Component\[robot\]: "
                      r"implementation='ModelExchange' is not supported \(supported: "
                      r"CoSimulation, any\)"),
    (_unknown_attribute, r"ssd:Component\[robot\]: attribute foo='1' is not supported "
                         r"\(applied: implementation, name, source, type\)"),
    (_enumeration_parameter, r"ssv:Enumeration is not supported in ssv:Parameter "
                             r"\(supported: ssv:Binary, ssv:Boolean, ssv:Integer, ssv:Real, "
                             r"ssv:String\)"),
    (_inout, r"kind='inout' is not supported \(supported: calculatedParameter, input, "
             r"output, parameter\)"),
    (_units_differ, r"-> \w+\.\w+ \[km\]: the units differ and .km. is not "
                    r"defined in ssd:Units"),
    (_mapping_transformation, r"ssm:MappingEntry/ssc:EnumerationMappingTransformation: "
                              r"ssc:EnumerationMappingTransformation is not supported in "
                              r"ssm:MappingEntry \(supported: ssc:BooleanMappingTransformation, "
                              r"ssc:IntegerMappingTransformation, ssc:LinearTransformation\)"),
])
def test_what_is_not_applied_is_refused(edit, message, circle_ssp, tmp_path):
    ssd = _edited(circle_ssp, tmp_path, edit)
    with pytest.raises(ConfigError, match=message) as err:
        read_ssd(ssd)
    assert str(ssd) in str(err.value)


def test_the_export_is_applied_whole(circle_ssp, tmp_path):
    """gyrobot's own export has nothing the import would refuse."""
    read_ssd(_edited(circle_ssp, tmp_path, lambda root: None))


def test_annotations_and_graphics_are_not_walked():
    root = etree.fromstring(
        f'<ssd:System xmlns:ssd="{NS["ssd"]}" name="s"><ssd:Annotations><x/></ssd:Annotations>'
        '<ssd:SystemGeometry x1="0"/><ssd:Foo/></ssd:System>')
    problems = []
    check_applied(root, "f.ssd", problems)
    assert problems == [("f.ssd/ssd:Foo", "ssd:Foo is not supported in ssd:System "
                         "(supported: ssd:Connections, ssd:Connectors, ssd:Elements, "
                         "ssd:ParameterBindings)")]
    assert set().union(*(c for _, c in APPLIED.values())) <= set(APPLIED)
