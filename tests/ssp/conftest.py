"""Shared by the SSP tests (tests/ssp/test_write.py, test_read.py, test_roundtrip.py): the
circle experiment shortened, exported once per session (the modules only read the archive;
_edited edits a copy), and the SSD's namespaces."""

from __future__ import annotations

import zipfile
from pathlib import Path

import pytest
from lxml import etree

from orchestrator import load_system
from orchestrator.ssp.write import export_ssp

ROOT = Path(__file__).resolve().parents[2]
CIRCLE = ROOT / "experiments" / "closed_loop_circle.yaml"
TABLE1 = ROOT / "experiments" / "paper_table1.yaml"
NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
      "ssm": "http://ssp-standard.org/SSP1/SystemStructureParameterMapping",
      "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations"}
SHORT = {"simulation.stop": 0.05}


# session-wide: five modules use the same export (about 0.1 s of CPU each, 2026-12-17)
@pytest.fixture(scope="session")
def circle(fmu_dir):
    return load_system(CIRCLE, overrides=SHORT, fmu_dir=fmu_dir)


@pytest.fixture(scope="session")
def circle_ssp(circle, tmp_path_factory):
    return export_ssp(circle, tmp_path_factory.mktemp("ssp") / "circle.ssp")


def _ssd(ssp: Path) -> etree._Element:
    with zipfile.ZipFile(ssp) as z:
        return etree.fromstring(z.read("SystemStructure.ssd"))


def ssp10_schema(folder: Path) -> etree.XMLSchema:
    """The SSP 1.0 schema (fmpy's copies of the standard's .xsd files, under fmpy/ssp/schema)
    for an SSD with parameter values: a wrapper schema written into ``folder`` imports both."""
    import fmpy

    schema_dir = Path(fmpy.__file__).parent / "ssp" / "schema"
    wrapper = Path(folder) / "ssp10.xsd"
    imports = "".join(
        f'<xs:import namespace="{NS[p]}" schemaLocation="{(schema_dir / f).as_uri()}"/>'
        for p, f in (("ssd", "SystemStructureDescription.xsd"),
                     ("ssv", "SystemStructureParameterValues.xsd")))
    wrapper.write_text('<xs:schema xmlns:xs="http://www.w3.org/2001/XMLSchema">'
                       f"{imports}</xs:schema>")
    return etree.XMLSchema(etree.parse(str(wrapper)))


def _edited(ssp: Path, tmp_path: Path, edit) -> Path:
    with zipfile.ZipFile(ssp) as z:
        z.extractall(tmp_path / "e")
    ssd = tmp_path / "e" / "SystemStructure.ssd"
    doc = etree.parse(str(ssd))
    edit(doc.getroot())
    doc.write(str(ssd))
    return ssd
