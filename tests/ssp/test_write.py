"""SSP 1.0 export (orchestrator.ssp.write, ``gyrobot export-ssp``); the import side:
tests/ssp/test_read.py, round trips: tests/ssp/test_roundtrip.py.

References, independent of the exporter:
- the normative SSP 1.0 XML schemas (SystemStructureDescription.xsd and
  SystemStructureParameterValues.xsd, XSD 1.0, as shipped in the installed fmpy package
  under fmpy/ssp/schema), validated with lxml; a wrapper schema imports both, so the
  inline ssv:ParameterSet (an xs:any with processContents="lax" in SSD 1.0) is validated
  too; mutated documents must fail;
- the YAML files read with yaml.safe_load and the FMUs' modelDescription.xml read with
  fmpy.read_model_description (not with orchestrator.cosim.slave);
- the unit exponents of fmus.builder.model_description.UNITS.
"""

from __future__ import annotations

import copy
import hashlib
import zipfile
from pathlib import Path

import fmpy
import pytest
import yaml
from lxml import etree

from fmus.builder.model_description import UNITS
from orchestrator.cli.main import main
from tests.ssp.conftest import CIRCLE, NS, SHORT, TABLE1, _ssd, ssp10_schema


@pytest.fixture(scope="module")
def schema(tmp_path_factory):
    return ssp10_schema(tmp_path_factory.mktemp("xsd"))


def test_archive_layout_and_fmus(circle, circle_ssp):
    with zipfile.ZipFile(circle_ssp) as z:
        names = sorted(z.namelist())
        digests = {n: hashlib.sha256(z.read(n)).hexdigest() for n in names}
    assert names == ["SystemStructure.ssd", "resources/Controller.fmu",
                     "resources/Gyroscope.fmu", "resources/Reference.fmu", "resources/Robot.fmu"]
    for comp in circle.components.values():  # byte-identical copies of the built FMUs
        want = hashlib.sha256(Path(comp.fmu).read_bytes()).hexdigest()
        assert digests[f"resources/{Path(comp.fmu).name}"] == want


def test_validates_against_ssp10_schema(schema, circle_ssp):
    doc = _ssd(circle_ssp)
    assert schema.validate(doc), schema.error_log
    assert doc.get("version") == "1.0"


def _drop_kind(doc):
    del doc.find(".//ssd:Connector", NS).attrib["kind"]


def _swap_order(doc):
    exp = doc.find("ssd:DefaultExperiment", NS)
    doc.remove(exp)
    doc.insert(0, exp)


def _bad_ssv_real(doc):
    doc.find(".//ssv:Real", NS).set("value", "one point one")


def _bad_version(doc):
    doc.set("version", "2.0")


def _bad_kind(doc):
    doc.find(".//ssd:Connector", NS).set("kind", "state")


@pytest.mark.parametrize("mutate", [_drop_kind, _swap_order, _bad_ssv_real, _bad_version,
                                    _bad_kind])
def test_schema_rejects_mutated_document(mutate, schema, circle_ssp):
    doc = copy.deepcopy(_ssd(circle_ssp))
    mutate(doc)
    assert not schema.validate(doc)


def test_components_connectors_match_model_descriptions(circle, circle_ssp):
    doc = _ssd(circle_ssp)
    raw = yaml.safe_load(CIRCLE.read_text())
    comps = doc.findall("ssd:System/ssd:Elements/ssd:Component", NS)
    assert [c.get("name") for c in comps] == list(raw["components"])
    for c in comps:
        assert c.get("type") == "application/x-fmu-sharedlibrary"
        assert c.get("source").startswith("resources/") and c.get("source").endswith(".fmu")
        md = fmpy.read_model_description(str(circle.components[c.get("name")].fmu))
        want = {v.name: (v.causality, v.type, v.unit) for v in md.modelVariables
                if v.causality in ("parameter", "input", "output")}
        got = {}
        for conn in c.findall("ssd:Connectors/ssd:Connector", NS):
            (typ,) = list(conn)
            got[conn.get("name")] = (conn.get("kind"), etree.QName(typ).localname,
                                     typ.get("unit"))
            assert etree.QName(typ).namespace == NS["ssc"]
        assert got == want


def test_units_defined_with_si_exponents(circle_ssp):
    doc = _ssd(circle_ssp)
    used = {e.get("unit") for e in doc.iterfind(".//ssd:Connector/ssc:Real", NS)
            if e.get("unit")}
    units = {u.get("name"): u.find("ssc:BaseUnit", NS)
             for u in doc.findall("ssd:Units/ssc:Unit", NS)}
    assert used and used == set(units)
    for name, base in units.items():
        exps = {k: int(v) for k, v in base.attrib.items()}
        assert exps == UNITS[name], name


def test_connections_parameters_experiment_match_yaml(circle_ssp):
    doc = _ssd(circle_ssp)
    raw = yaml.safe_load(CIRCLE.read_text())
    conns = [f"{c.get('startElement')}.{c.get('startConnector')} -> "
             f"{c.get('endElement')}.{c.get('endConnector')}"
             for c in doc.findall("ssd:System/ssd:Connections/ssd:Connection", NS)]
    assert conns == [" ".join(c.split()) for c in raw["connections"]]
    for name, comp in raw["components"].items():
        (el,) = doc.findall(f"ssd:System/ssd:Elements/ssd:Component[@name='{name}']", NS)
        params = {}
        for p in el.findall("ssd:ParameterBindings/ssd:ParameterBinding/ssd:ParameterValues/"
                            "ssv:ParameterSet/ssv:Parameters/ssv:Parameter", NS):
            (typ,) = list(p)
            kind, text = etree.QName(typ).localname, typ.get("value")
            params[p.get("name")] = float(text) if kind == "Real" else text
        assert params == comp.get("parameters", {}), name
    names = {s.get("name") for s in doc.findall(".//ssv:ParameterSet", NS)}
    assert names == {"parameters"}  # issue 15: one set name for all components (ecos)
    exp = doc.find("ssd:DefaultExperiment", NS)
    assert float(exp.get("startTime")) == raw["simulation"]["start"]
    assert float(exp.get("stopTime")) == SHORT["simulation.stop"]
    (fixed,) = exp.findall("ssd:Annotations/ssc:Annotation[@type='com.opensimulationplatform']/"
                           "osp:Algorithm/osp:FixedStepAlgorithm", NS)
    assert float(fixed.get("baseStepSize")) == raw["simulation"]["step"]


def test_cli_export_experiment_case_and_run(tmp_path, capsys):
    raw = yaml.safe_load(TABLE1.read_text())
    out = tmp_path / "sinc.ssp"
    assert main(["export-ssp", str(TABLE1), "--case", "fl_sinc", "-o", str(out),
                 "--set", "simulation.stop=0.1"]) == 0
    doc = _ssd(out)
    assert doc.get("name") == "paper_table1_fl_sinc"
    (case,) = [c for c in raw["cases"] if c["name"] == "fl_sinc"]
    values = {}
    for p in doc.iterfind(".//ssv:Parameter", NS):
        comp = p.getparent().getparent().getparent().getparent().getparent().getparent()
        values[f"{comp.get('name')}.{p.get('name')}"] = list(p)[0].get("value")
    for key, want in {**raw["set"], **case["set"]}.items():
        if not key.startswith(("simulation.", "record.")):
            got = values[key]
            assert (float(got) if isinstance(want, float) else got) == want, key
    assert float(doc.find("ssd:DefaultExperiment", NS).get("stopTime")) == 0.1
    assert main(["run", str(out), "--out", str(tmp_path / "res"), "--format", "csv",
                 "--quiet"]) == 0
    rows = (tmp_path / "res" / "paper_table1_fl_sinc.csv").read_text().splitlines()
    assert len(rows) == 1 + 101  # header + t = 0 .. 0.1 s every 1e-3 s
    capsys.readouterr()
    # without --case: the first case; an unknown case: exit 2 naming the cases
    assert main(["export-ssp", str(TABLE1), "-o", str(tmp_path / "first.ssp"),
                 "--set", "simulation.stop=0.1"]) == 0
    assert _ssd(tmp_path / "first.ssp").get("name") == f"paper_table1_{raw['cases'][0]['name']}"
    assert main(["export-ssp", str(TABLE1), "--case", "nope", "-o",
                 str(tmp_path / "n.ssp")]) == 2
    assert "no case 'nope' (cases: fl_circle" in capsys.readouterr().err


def test_a_scaled_connection_is_a_linear_transformation(schema, tmp_path):
    """factor/offset on a connection: exported as ssc:LinearTransformation (valid SSD 1.0)
    and read back as the same factor and offset."""
    from orchestrator import load_system
    from orchestrator.ssp.read import read_ssd
    from orchestrator.ssp.write import export_ssp
    from tests.systems import REFERENCE_FMUS

    dq, ft = REFERENCE_FMUS / "fmi2" / "Dahlquist.fmu", REFERENCE_FMUS / "fmi2" / "Feedthrough.fmu"
    if not (dq.is_file() and ft.is_file()):
        pytest.skip(f"the Reference FMUs are not at {REFERENCE_FMUS}")
    conn = {"connection": "a.x -> f.Float64_continuous_input", "factor": 0.001, "offset": 2.5}
    system = load_system({"components": {"a": {"fmu": str(dq)}, "f": {"fmu": str(ft)}},
                          "connections": [conn], "simulation": {"stop": 0.2, "step": 0.1}})
    ssp = export_ssp(system, tmp_path / "c.ssp")
    doc = _ssd(ssp)
    assert schema.validate(doc), schema.error_log
    lin = doc.find(".//ssd:Connection/ssc:LinearTransformation", NS)
    assert (lin.get("factor"), lin.get("offset")) == ("0.001", "2.5")
    data, _ = read_ssd(ssp)
    assert data["connections"] == [conn]
