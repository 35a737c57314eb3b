"""SSP 1.0 import (orchestrator.ssp.read, ``gyrobot run x.ssp``): the features gyrobot does
not support are reported; a foreign SSD (without gyrobot's annotation) gets libcosim's
defaults."""

from __future__ import annotations

import numpy as np
import pytest
from lxml import etree

from orchestrator import ConfigError, load_system
from orchestrator.ssp.read import read_ssd
from tests.ssp.conftest import NS, _edited


def _transformation(root):
    conn = root.find(".//ssd:Connection", NS)
    etree.SubElement(conn, f"{{{NS['ssc']}}}BooleanMappingTransformation")


def _nested(root):
    inner = etree.SubElement(root.find("ssd:System/ssd:Elements", NS),
                             f"{{{NS['ssd']}}}System", name="inner")
    elements = etree.SubElement(inner, f"{{{NS['ssd']}}}Elements")
    etree.SubElement(elements, f"{{{NS['ssd']}}}SignalDictionaryReference", name="d")


def _system_connector(root):
    del root.find(".//ssd:Connection", NS).attrib["startElement"]


@pytest.mark.parametrize("edit, message", [
    (_transformation, r"ssd:Connections\[0\]: robot\.\w+ \[\w*\] -> \w+\.\w+ \[\w*\]: an "
                      r"ssc:BooleanMappingTransformation on a connector of type ssc:Real"),
    (_nested, r"ssd:System\[inner\]/ssd:Elements/ssd:SignalDictionaryReference\[d\]: "
              r"ssd:SignalDictionaryReference is not supported in ssd:Elements \(supported: "
              r"ssd:Component, ssd:System\)"),
    (_system_connector, r"ssd:Connections\[0\]: startConnector='\w+': the top-level system has "
                        r"no such connector"),
])
def test_unsupported_ssp_features_are_reported(edit, message, circle_ssp, tmp_path):
    ssd = _edited(circle_ssp, tmp_path, edit)
    with pytest.raises(ConfigError, match=message):
        read_ssd(ssd)


def test_foreign_ssd_defaults_to_libcosim_scheme(circle_ssp, tmp_path):
    """An SSD without gyrobot's annotation (e.g. written by another tool): the step and
    scheme come from libcosim's annotation, the result records every output."""
    def strip(root):
        for ann in root.findall("ssd:Annotations", NS):
            root.remove(ann)

    system = load_system(_edited(circle_ssp, tmp_path, strip))
    assert (system.algorithm, system.h, system.n_steps) == ("jacobi-libcosim", 1e-3, 50)
    assert len(system.record) == sum(
        v.causality == "output" and v.type in ("Real", "Integer", "Boolean")
        for c in system.components.values() for v in c.model.variables.values())
    assert np.isclose(system.stop, 0.05)


@pytest.mark.parametrize("name", ["../x", "a/b", "/abs"])
def test_a_component_name_that_is_a_path_is_refused(name, circle_ssp, tmp_path):
    """An SSD's component names become instance names, checked as the YAML's are
    (identifiers: never a path; docs/errors.md, "Hostile input")."""

    def rename(root):  # the component and the connections that name it
        comp = root.find(".//ssd:Component", NS)
        old = comp.get("name")
        comp.set("name", name)
        for c in root.iter(f"{{{NS['ssd']}}}Connection"):
            for end in ("startElement", "endElement"):
                if c.get(end) == old:
                    c.set(end, name)

    ssd = _edited(circle_ssp, tmp_path, rename)
    with pytest.raises(ConfigError) as info:
        load_system(ssd)
    assert any(f"must match the pattern '^[A-Za-z_][A-Za-z0-9_]*$' (got {name!r})" in m
               for _, m in info.value.problems), info.value.problems
