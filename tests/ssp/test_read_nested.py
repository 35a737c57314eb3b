"""Nested SSP systems (orchestrator.ssp.read, ssp/flatten.py): a hierarchy of three
systems (one inline, one in a referenced .ssd, one in a referenced .ssp), written here
with zipfile around the Reference FMUs Dahlquist (x' = -k x by forward Euler) and
Feedthrough (output = input), runs bit for bit like the flat YAML system it stands for;
the transformations and unit conversions of a chain through system connectors compose
to the factor and offset worked out by hand; the bindings of the higher level win (SSP
1.0.1, "ParameterBindings"); the analytic values x_n = (1 - k h)^n check both."""

from __future__ import annotations

import re
import zipfile

import numpy as np
import pytest

from orchestrator import ConfigError, load_system, run_system
from orchestrator.ssp.read import read_ssd
from tests.ssp.conftest import NS
from tests.systems import REFERENCE_FMUS

DQ = REFERENCE_FMUS / "fmi2" / "Dahlquist.fmu"
FT = REFERENCE_FMUS / "fmi2" / "Feedthrough.fmu"
STAIR = REFERENCE_FMUS / "fmi2" / "Stair.fmu"
pytestmark = pytest.mark.skipif(not (DQ.is_file() and FT.is_file() and STAIR.is_file()),
                                reason=f"the Reference FMUs are not at {REFERENCE_FMUS}")
H = 0.1
FMU = "application/x-fmu-sharedlibrary"
XMLNS = " ".join(f'xmlns:{p}="{NS[p]}"' for p in ("ssd", "ssc", "ssv", "ssm"))
UNITS = ('<ssd:Units><ssc:Unit name="m"><ssc:BaseUnit m="1"/></ssc:Unit>'
         '<ssc:Unit name="km"><ssc:BaseUnit m="1" factor="1000"/></ssc:Unit></ssd:Units>')
IN, OUT = "Float64_continuous_input", "Float64_continuous_output"


def connector(name, kind, typ="Real", unit=None):
    u = f' unit="{unit}"' if unit else ""
    return f'<ssd:Connector name="{name}" kind="{kind}"><ssc:{typ}{u}/></ssd:Connector>'


def connectors(*items) -> str:
    return f"<ssd:Connectors>{''.join(items)}</ssd:Connectors>" if items else ""


def values(*params, mapping="") -> str:
    """An ssd:ParameterBindings with one inline set of Real/Integer/Boolean values."""
    body = ""
    for name, value, *unit in params:
        typ = ("Boolean" if isinstance(value, bool) else "Integer" if isinstance(value, int)
               else "Real")
        text = str(value).lower() if isinstance(value, bool) else repr(value)
        u = f' unit="{unit[0]}"' if unit else ""
        body += f'<ssv:Parameter name="{name}"><ssv:{typ} value="{text}"{u}/></ssv:Parameter>'
    return ('<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>'
            f'<ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>{body}</ssv:Parameters>'
            f'</ssv:ParameterSet></ssd:ParameterValues>{mapping}</ssd:ParameterBinding>'
            '</ssd:ParameterBindings>')


def component(name, source, conns="", bindings="", typ=FMU):
    return (f'<ssd:Component name="{name}" type="{typ}" source="{source}">{conns}{bindings}'
            '</ssd:Component>')


def connection(start, end, inner=""):
    """``"a.y"`` or ``".y"`` (the system's own connector) to the same."""
    (se, sc), (ee, ec) = start.split("."), end.split(".")
    attrs = (f'startElement="{se}" ' if se else "") + f'startConnector="{sc}" ' + \
        (f'endElement="{ee}" ' if ee else "") + f'endConnector="{ec}"'
    return f"<ssd:Connection {attrs}>{inner}</ssd:Connection>" if inner else \
        f"<ssd:Connection {attrs}/>"


def system(name, elements, conns=(), own="", bindings="") -> str:
    c = f"<ssd:Connections>{''.join(conns)}</ssd:Connections>" if conns else ""
    return (f'<ssd:System name="{name}">{own}<ssd:Elements>{"".join(elements)}</ssd:Elements>'
            f"{c}{bindings}</ssd:System>")


def ssd(sys_text, units=UNITS, experiment=True) -> str:
    exp = '<ssd:DefaultExperiment startTime="0" stopTime="1"/>' if experiment else ""
    return (f'<ssd:SystemStructureDescription version="1.0" name="top" {XMLNS}>{sys_text}'
            f"{units}{exp}</ssd:SystemStructureDescription>")


def archive(path, files: dict):
    """An .ssp at ``path`` holding ``files`` (name -> text or a file to copy)."""
    with zipfile.ZipFile(path, "w") as z:
        for name, content in files.items():
            if isinstance(content, str):
                z.writestr(name, content)
            else:
                z.write(content, name)
    return path


def _deep() -> str:
    """resources/deep.ssd: u [m] -> ft's input [km] (factor 0.001), ft's output -> y;
    Dahlquist dq with its own k = 1.5 and the file's system-level dq.k = 2.0."""
    ft = component("ft", "Feedthrough.fmu", connectors(connector(IN, "input", unit="km"),
                                                       connector(OUT, "output")))
    dq = component("dq", "Dahlquist.fmu", connectors(connector("x", "output"),
                                                     connector("k", "parameter")),
                   values(("k", 1.5)))
    return ssd(system("deep", [ft, dq],
                      [connection(".u", f"ft.{IN}"), connection(f"ft.{OUT}", ".y")],
                      own=connectors(connector("u", "input", unit="m"), connector("y", "output")),
                      bindings=values(("dq.k", 2.0))), experiment=False)


def _top(tmp_path):
    """Three levels: top (src, and the inline system mid), mid (ft2, and deep from
    resources/deep.ssd), deep (ft, dq). src.x reaches mid__ft2 unchanged (fan-out) and
    mid__deep__ft through mid's LinearTransformation 2 x + 0.5 and deep's m -> km:
    0.001 (2 x + 0.5) = 0.002 x + 0.0005. Bindings: src's own k = 0.5 < top's src.k = 1.0;
    dq's own 1.5 < deep's 2.0 < the deep component's 2.5 < mid's deep.dq.k = 3.0."""
    src = component("src", "resources/Dahlquist.fmu",
                    connectors(connector("x", "output", unit="m"), connector("k", "parameter")),
                    values(("k", 0.5)))
    ft2 = component("ft2", "resources/Feedthrough.fmu",
                    connectors(connector(IN, "input"), connector(OUT, "output")))
    deep = component("deep", "resources/deep.ssd",
                     connectors(connector("u", "input", unit="m"), connector("y", "output")),
                     values(("dq.k", 2.5)), typ="application/x-ssp-definition")
    lin = '<ssc:LinearTransformation factor="2" offset="0.5"/>'
    mid = system("mid", [ft2, deep],
                 [connection(".u", f"ft2.{IN}"), connection(".u", "deep.u", lin),
                  connection("deep.y", ".y")],
                 own=connectors(connector("u", "input", unit="m"), connector("y", "output")),
                 bindings=values(("deep.dq.k", 3.0)))
    top = system("top", [src, mid], [connection("src.x", "mid.u"), connection("mid.y", ".y")],
                 own=connectors(connector("y", "output")), bindings=values(("src.k", 1.0)))
    return archive(tmp_path / "nested.ssp", {
        "SystemStructure.ssd": ssd(top), "resources/deep.ssd": _deep(),
        "resources/Dahlquist.fmu": DQ, "resources/Feedthrough.fmu": FT})


FLAT = {"src": 1.0, "mid__ft2": None, "mid__deep__ft": None, "mid__deep__dq": 3.0}


def _flat_yaml(tmp_path, factor=0.002, offset=0.0005):
    comps = "".join(f"  {n}: {{fmu: '{DQ if k else FT}'"
                    + (f", parameters: {{k: {k}}}" if k else "") + "}\n"
                    for n, k in FLAT.items())
    text = (f"name: top\ncomponents:\n{comps}connections:\n"
            f"  - 'src.x -> mid__ft2.{IN}'\n"
            f"  - {{connection: 'src.x -> mid__deep__ft.{IN}', factor: {factor!r}, "
            f"offset: {offset!r}}}\n"
            f"simulation: {{start: 0.0, stop: 1.0, step: {H}}}\n")
    (tmp_path / "flat.yaml").write_text(text)
    return tmp_path / "flat.yaml"


def test_three_levels_flatten_to_the_flat_system(tmp_path):
    data, _ = read_ssd(_top(tmp_path))
    assert list(data["components"]) == list(FLAT)
    assert data["components"]["src"]["parameters"] == {"k": 1.0}
    assert data["components"]["mid__deep__dq"]["parameters"] == {"k": 3.0}
    assert data["components"]["mid__deep__ft"]["fmu"].endswith("resources/Feedthrough.fmu")
    conns = data["connections"]
    assert conns[0] == f"src.x -> mid__ft2.{IN}"
    assert conns[1]["connection"] == f"src.x -> mid__deep__ft.{IN}"
    assert conns[1]["factor"] == pytest.approx(0.002, rel=1e-15)
    assert conns[1]["offset"] == pytest.approx(0.0005, rel=1e-15)
    assert len(conns) == 2  # ft's output reaches the top-level output y, an FMU nowhere


def test_a_nested_ssp_runs_bit_for_bit_like_the_flat_yaml(tmp_path):
    data, _ = read_ssd(ssp := _top(tmp_path))
    c = data["connections"][1]
    ours = run_system(load_system(ssp, overrides={"simulation.step": H})).dataframe
    ref = run_system(load_system(_flat_yaml(tmp_path, c["factor"], c["offset"]))).dataframe
    assert list(ours.columns) == list(ref.columns) and len(ours) == round(1 / H) + 1
    for col in ref.columns:
        np.testing.assert_array_equal(ours[col].to_numpy(), ref[col].to_numpy(), err_msg=col)
    n = np.arange(len(ours))
    np.testing.assert_allclose(ours["src.x"], (1 - 1.0 * H) ** n, rtol=1e-12)
    np.testing.assert_allclose(ours["mid__deep__dq.x"], (1 - 3.0 * H) ** n, rtol=1e-12)
    np.testing.assert_array_equal(ours[f"mid__ft2.{OUT}"], ours["src.x"])
    np.testing.assert_allclose(ours[f"mid__deep__ft.{OUT}"], 0.002 * ours["src.x"] + 0.0005,
                               rtol=1e-14)


def test_a_referenced_ssp_package_and_its_bindings(tmp_path):
    """A component of type application/x-ssp-package: its archive's system (Dahlquist dq
    with k = 2 bound in the archive) under the flat name pkg__dq; the top-level binding
    pkg.dq.k = 4 wins; the FMU is read from the inner archive."""
    dq = component("dq", "resources/Dahlquist.fmu",
                   connectors(connector("x", "output"), connector("k", "parameter")))
    inner = archive(tmp_path / "pkg.ssp", {
        "SystemStructure.ssd": ssd(system("p", [dq], bindings=values(("dq.k", 2.0))),
                                   experiment=False),
        "resources/Dahlquist.fmu": DQ})
    top = system("top", [component("pkg", "resources/pkg.ssp",
                                   typ="application/x-ssp-package")],
                 bindings=values(("pkg.dq.k", 4.0)))
    ssp = archive(tmp_path / "top.ssp", {"SystemStructure.ssd": ssd(top),
                                         "resources/pkg.ssp": inner})
    res = run_system(load_system(ssp, overrides={"simulation.step": H}))
    assert res.ok, res.message
    df = res.dataframe
    np.testing.assert_allclose(df["pkg__dq.x"], (1 - 4.0 * H) ** np.arange(len(df)), rtol=1e-12)


# -- Boolean and Integer mapping transformations ---------------------------------------------
def _mapped(tmp_path):
    """Stair's counter (1, 2, 3, ... each second) -> ft.Int32_input through the
    IntegerMappingTransformation {2: 20, 4: 40}; b (a Feedthrough whose Boolean_input
    starts true) -> ft.Boolean_input through the BooleanMappingTransformation
    {true: false}."""
    int_map = ('<ssc:IntegerMappingTransformation><ssc:MapEntry source="2" target="20"/>'
               '<ssc:MapEntry source="4" target="40"/></ssc:IntegerMappingTransformation>')
    bool_map = ('<ssc:BooleanMappingTransformation><ssc:MapEntry source="true" '
                'target="false"/></ssc:BooleanMappingTransformation>')
    ft_conns = connectors(connector("Int32_input", "input", "Integer"),
                          connector("Boolean_input", "input", "Boolean"))
    top = system("m", [component("stair", str(STAIR)), component("ft", str(FT), ft_conns),
                       component("b", str(FT), connectors(connector("Boolean_input", "input",
                                                                    "Boolean")),
                                 values(("Boolean_input", True)))],
                 [connection("stair.counter", "ft.Int32_input", int_map),
                  connection("b.Boolean_output", "ft.Boolean_input", bool_map)])
    path = tmp_path / "m.ssd"
    path.write_text(ssd(top).replace('stopTime="1"', 'stopTime="5"'))
    return path


def test_mapping_transformations_reach_the_inputs_as_mapped(tmp_path):
    data, _ = read_ssd(_mapped(tmp_path))
    assert data["connections"] == [
        {"connection": "stair.counter -> ft.Int32_input", "map": {2: 20, 4: 40}},
        {"connection": "b.Boolean_output -> ft.Boolean_input", "map": {True: False}}]
    res = run_system(load_system(_mapped(tmp_path), overrides={"simulation.step": 0.5}))
    assert res.ok, res.message
    df = res.dataframe
    counter = df["stair.counter"].to_numpy()
    want = np.where(counter == 2, 20, np.where(counter == 4, 40, counter))
    np.testing.assert_array_equal(df["ft.Int32_output"], want)
    assert {1, 3, 20, 40} <= set(df["ft.Int32_output"])  # mapped and unmapped values
    assert df["b.Boolean_output"].all() and not df["ft.Boolean_output"].any()
    assert res.metadata["loop"] == "python"  # a mapped connection: the reference loop


def test_a_yaml_map_runs_like_the_ssp_mapping(tmp_path):
    text = (f"name: m\ncomponents:\n  stair: {{fmu: '{STAIR}'}}\n  ft: {{fmu: '{FT}'}}\n"
            f"  b: {{fmu: '{FT}', start: {{Boolean_input: true}}}}\nconnections:\n"
            "  - {connection: 'stair.counter -> ft.Int32_input', map: {2: 20, 4: 40}}\n"
            "  - {connection: 'b.Boolean_output -> ft.Boolean_input', map: {true: false}}\n"
            "simulation: {start: 0.0, stop: 5.0, step: 0.5}\n")
    (tmp_path / "m.yaml").write_text(text)
    ours = run_system(load_system(_mapped(tmp_path), overrides={"simulation.step": 0.5}))
    ref = run_system(load_system(tmp_path / "m.yaml"))
    for col in ref.dataframe.columns:
        np.testing.assert_array_equal(ours.dataframe[col], ref.dataframe[col], err_msg=col)


@pytest.mark.parametrize("conn, message", [
    ("{connection: 'b.Float64_continuous_output -> ft.Float64_continuous_input', map: {1: 2}}",
     "map applies between two Integer or two Boolean variables; the source is Real, "
     "the target Real"),
    ("{connection: 'b.Boolean_output -> ft.Boolean_input', map: {1: 2}}",
     "map: 2 is not a Boolean value"),
    ("{connection: 'stair.counter -> ft.Int32_input', map: {1: 2}, delay: 1}",
     "map cannot be combined with delay"),
])
def test_a_yaml_map_that_cannot_apply_is_refused(conn, message, tmp_path):
    text = (f"name: m\ncomponents:\n  stair: {{fmu: '{STAIR}'}}\n  ft: {{fmu: '{FT}'}}\n"
            f"  b: {{fmu: '{FT}'}}\nconnections:\n  - {conn}\n"
            "simulation: {start: 0.0, stop: 1.0, step: 0.5}\n")
    (tmp_path / "m.yaml").write_text(text)
    with pytest.raises(ConfigError, match=message):
        load_system(tmp_path / "m.yaml")


# -- ssm mapping entries with transformations, ssv units ---------------------------------------
def test_mapping_entries_transform_and_units_convert(tmp_path):
    """A system-level set {gain: 0.5, flag: true, n: 3, len: 0.002 km} mapped to
    a.k (x 2 -> 1.0), f.Boolean_input (true -> false), f.Int32_input (3 -> 7) and
    f.Float64_fixed_parameter [m] (0.002 km = 2 m, then x 10 -> 20)."""
    mapping = (
        '<ssd:ParameterMapping><ssm:ParameterMapping version="1.0">'
        '<ssm:MappingEntry source="gain" target="a.k"><ssc:LinearTransformation factor="2"/>'
        '</ssm:MappingEntry><ssm:MappingEntry source="flag" target="f.Boolean_input">'
        '<ssc:BooleanMappingTransformation><ssc:MapEntry source="true" target="false"/>'
        '</ssc:BooleanMappingTransformation></ssm:MappingEntry>'
        '<ssm:MappingEntry source="n" target="f.Int32_input"><ssc:IntegerMappingTransformation>'
        '<ssc:MapEntry source="3" target="7"/></ssc:IntegerMappingTransformation>'
        '</ssm:MappingEntry><ssm:MappingEntry source="len" target="f.Float64_fixed_parameter">'
        '<ssc:LinearTransformation factor="10"/></ssm:MappingEntry>'
        '</ssm:ParameterMapping></ssd:ParameterMapping>')
    f = component("f", str(FT), connectors(
        connector("Boolean_input", "input", "Boolean"), connector("Int32_input", "input",
                                                                  "Integer"),
        connector("Float64_fixed_parameter", "parameter", unit="m")))
    a = component("a", str(DQ), connectors(connector("x", "output"), connector("k", "parameter")))
    top = system("s", [a, f], bindings=values(("gain", 0.5), ("flag", True), ("n", 3),
                                              ("len", 0.002, "km"), mapping=mapping))
    path = tmp_path / "s.ssd"
    path.write_text(ssd(top))
    data, _ = read_ssd(path)
    assert data["components"]["a"]["parameters"] == {"k": 1.0}
    assert data["components"]["f"]["start"] == {"Boolean_input": False, "Int32_input": 7}
    assert data["components"]["f"]["parameters"]["Float64_fixed_parameter"] == \
        pytest.approx(20.0, rel=1e-15)
    res = run_system(load_system(path, overrides={"simulation.step": H}))
    assert res.ok, res.message
    df = res.dataframe
    assert (df["f.Int32_output"] == 7).all() and not df["f.Boolean_output"].any()
    np.testing.assert_allclose(df["a.x"], (1 - 1.0 * H) ** np.arange(len(df)), rtol=1e-12)


# -- refusals (docs/errors.md) -----------------------------------------------------------------
def _refused(tmp_path, sys_text, units=UNITS):
    path = tmp_path / "r.ssd"
    path.write_text(ssd(sys_text, units))
    with pytest.raises(ConfigError) as err:
        read_ssd(path)
    assert str(path) in str(err.value)
    return str(err.value)


DQC = connectors(connector("x", "output"), connector("k", "parameter"))
FTC = connectors(connector(IN, "input"), connector(OUT, "output"))


@pytest.mark.parametrize("case, message", [
    ("undriven", r"ssd:Connections\[0\]: the top-level system's connector 'u' feeds FMU "
                 r"inputs but has neither a source nor a bound value: gyrobot runs a closed "
                 r"system"),
    ("inner undriven", r"ssd:System\[inner\]/ssd:Connections\[0\]: the system 'inner''s "
                       r"connector 'u' feeds FMU inputs but nothing drives it \(no "
                       r"connection, no bound value\)"),
    ("two drivers", r"the system 'inner''s connector 'u' is driven by two connections"),
    ("no element", r"ssd:Connections\[0\]: endElement='nope': the top-level system has no "
                   r"such element"),
    ("no connector", r"endConnector='v': the system 'inner' has no such connector"),
    ("value and driver", r"ssd:System/ssd:ParameterBindings\.inner\.u: the system "
                         r"'inner''s connector 'u' has a bound value and is driven by a "
                         r"connection \(ssd:Connections\[0\]\): one source"),
    ("collision", r"ssd:Elements\.inner__ft: its flat name 'inner__ft' \(the path joined "
                  r"by '__'\) is also another component's"),
    ("missing file", r"ssd:Elements\.sub: resources/none\.ssd: cannot read the file"),
    ("real mapping", r"an ssc:IntegerMappingTransformation on a connector of type ssc:Real"),
    ("ambiguous", r"ssc:IntegerMappingTransformation/ssc:MapEntry\[1\]: a second entry for "
                  r"the source value '1' \(entries must be unambiguous\)"),
    ("two transformations", r"more than one transformation \(ssc:LinearTransformation, "
                            r"ssc:LinearTransformation\): the standard allows exactly one"),
    ("unit without connector unit", r"ssd:System/ssd:ParameterBindings\.a\.k: the value's "
                                    r"unit 'km' is not the connector's \(None\): its "
                                    r"connector declares no unit"),
    ("unit of another dimension", r"the value's unit 's' is not the connector's \('m'\): 's' "
                                  r"\(s\) and 'm' \(m\) are of different dimensions"),
    ("linear on a Boolean value", r"\.b\.Boolean_input: an ssc:LinearTransformation applies "
                                  r"to a Real value; this value is Boolean"),
    ("cycle", r"ssd:System\[inner\]/ssd:Connections\[1\]: the connections through the "
              r"system 'inner''s connector 'u' form a cycle of system connectors"),
    ("referenced connector", r"ssd:Elements\.sub\.w: the connector is not a connector of the "
                             r"system in resources/sub\.ssd \(u\)"),
    ("referenced kind", r"ssd:Elements\.sub\.u: the connector is output \[None\] here and "
                        r"input \[m\] in resources/sub\.ssd"),
    ("no FMU", r"ssd:System: no FMU component in the system or its subsystems: nothing to "
               r"run"),
    ("name", r"ssd:System/ssd:ParameterBindings\.inner\.zz\.k: the parameter names no "
             r"connector of the top-level system or of its elements \(its elements: inner; "
             r"its connectors: none"),
])
def test_what_cannot_be_flattened_is_refused_by_name(case, message, tmp_path):
    ft = component("ft", str(FT), FTC)
    inner_own = connectors(connector("u", "input"), connector("p", "parameter"))
    lin = '<ssc:LinearTransformation/>'
    units = UNITS
    if case == "undriven":
        s = system("t", [ft], [connection(".u", f"ft.{IN}")], own=connectors(
            connector("u", "input")))
    elif case == "inner undriven":
        s = system("t", [system("inner", [ft], [connection(".u", f"ft.{IN}")],
                                own=inner_own)])
    elif case == "two drivers":
        a, b = component("a", str(DQ), DQC), component("b", str(DQ), DQC)
        s = system("t", [a, b, system("inner", [ft], [connection(".u", f"ft.{IN}")],
                                      own=inner_own)],
                   [connection("a.x", "inner.u"), connection("b.x", "inner.u")])
    elif case == "no element":
        s = system("t", [ft], [connection(f"ft.{OUT}", f"nope.{IN}")])
    elif case == "no connector":
        s = system("t", [ft, system("inner", [], own=inner_own)],
                   [connection(f"ft.{OUT}", "inner.v")])
    elif case == "value and driver":
        s = system("t", [ft, system("inner", [component("g", str(FT), FTC)],
                                    [connection(".u", f"g.{IN}")], own=inner_own)],
                   [connection(f"ft.{OUT}", "inner.u")], bindings=values(("inner.u", 1.0)))
    elif case == "collision":
        s = system("t", [system("inner", [ft]), component("inner__ft", str(FT))])
    elif case == "missing file":
        s = system("t", [component("sub", "resources/none.ssd",
                                   typ="application/x-ssp-definition")])
    elif case in ("real mapping", "ambiguous", "two transformations"):
        entries = ('<ssc:MapEntry source="1" target="2"/><ssc:MapEntry source="1" '
                   'target="3"/>' if case == "ambiguous" else
                   '<ssc:MapEntry source="1" target="2"/>')
        inner = (lin + lin if case == "two transformations" else
                 f"<ssc:IntegerMappingTransformation>{entries}"
                 "</ssc:IntegerMappingTransformation>")
        s = system("t", [ft, component("g", str(FT), FTC)],
                   [connection(f"ft.{OUT}", f"g.{IN}", inner)])
    elif case == "unit without connector unit":
        s = system("t", [component("a", str(DQ), DQC)], bindings=values(("a.k", 1.0, "km")))
    elif case == "unit of another dimension":
        units = UNITS.replace("</ssd:Units>", '<ssc:Unit name="s"><ssc:BaseUnit s="1"/>'
                              "</ssc:Unit></ssd:Units>")
        f = component("f", str(FT), connectors(connector("Float64_fixed_parameter",
                                                         "parameter", unit="m")))
        s = system("t", [f], bindings=values(("f.Float64_fixed_parameter", 1.0, "s")))
    elif case == "linear on a Boolean value":
        mapping = ('<ssd:ParameterMapping><ssm:ParameterMapping version="1.0">'
                   '<ssm:MappingEntry source="x" target="b.Boolean_input">'
                   '<ssc:LinearTransformation factor="2"/></ssm:MappingEntry>'
                   '</ssm:ParameterMapping></ssd:ParameterMapping>')
        s = system("t", [component("b", str(FT))], bindings=values(("x", True),
                                                                   mapping=mapping))
    elif case == "cycle":
        s = system("t", [ft, system("inner", [component("g", str(FT), FTC)],
                                    [connection(".u", f"g.{IN}"), connection(".u", ".u")],
                                    own=inner_own)],
                   [connection(f"ft.{OUT}", "inner.u")])
    elif case in ("referenced connector", "referenced kind"):
        (tmp_path / "resources").mkdir()
        (tmp_path / "resources" / "sub.ssd").write_text(ssd(system(
            "sub", [component("a", str(DQ), DQC)],
            own=connectors(connector("u", "input", unit="m"))), experiment=False))
        outer = (connector("w", "input") if case == "referenced connector" else
                 connector("u", "output"))
        s = system("t", [component("sub", "resources/sub.ssd", connectors(outer),
                                   typ="application/x-ssp-definition")])
    elif case == "no FMU":
        s = system("t", [system("inner", [])])
    else:  # name
        s = system("t", [system("inner", [ft])], bindings=values(("inner.zz.k", 1.0)))
    assert re.search(message, _refused(tmp_path, s, units))


def test_a_chain_composes_a_linear_and_a_mapping_refused(tmp_path):
    """A LinearTransformation into a system connector, then an IntegerMapping out of it:
    the chain cannot compose (Real and Integer values); refused naming both ends."""
    lin = '<ssc:LinearTransformation factor="2"/>'
    imap = ('<ssc:IntegerMappingTransformation><ssc:MapEntry source="1" target="2"/>'
            '</ssc:IntegerMappingTransformation>')
    ft = component("ft", str(FT))
    s = system("t", [component("a", str(DQ)),
                     system("inner", [ft], [connection(".u", "ft.Int32_input", imap)],
                            own=connectors(connector("u", "input", "Integer")))],
               [connection("a.x", "inner.u", lin)])
    msg = _refused(tmp_path, s)
    assert ("a.x -> inner__ft.Int32_input: a LinearTransformation (Real values) and a "
            "mapping transformation (Integer or Boolean values) on one chain") in msg


def test_values_bound_to_system_connectors_drive_their_connections(tmp_path):
    """The top-level parameter connector kp = 0.2 (bound on the system) -> inner.kp ->
    dq.k through a LinearTransformation 2 x + 0.1: k = 0.5; the top-level input u0 =
    0.25 -> f's input: its start value (a constant input). The run: x_n = (1 - 0.5 h)^n,
    f's output 0.25 at every row. OMSimulator writes startElement="" for a system's own
    connector (so here for u0)."""
    lin = '<ssc:LinearTransformation factor="2" offset="0.1"/>'
    inner = system("inner", [component("dq", str(DQ), DQC)],
                   [connection(".kp", "dq.k", lin)],
                   own=connectors(connector("kp", "parameter")))
    top = system("t", [inner, component("f", str(FT), FTC)],
                 [connection(".kp", "inner.kp"),
                  connection(".u0", f"f.{IN}").replace("<ssd:Connection ",
                                                       '<ssd:Connection startElement="" ')],
                 own=connectors(connector("kp", "parameter"), connector("u0", "input")),
                 bindings=values(("kp", 0.2), ("u0", 0.25)))
    path = tmp_path / "v.ssd"
    path.write_text(ssd(top))
    data, _ = read_ssd(path)
    assert data["components"]["inner__dq"]["parameters"]["k"] == pytest.approx(0.5, rel=1e-15)
    assert data["components"]["f"]["start"] == {IN: 0.25}
    assert data["connections"] == []
    res = run_system(load_system(path, overrides={"simulation.step": H}))
    assert res.ok, res.message
    df = res.dataframe
    np.testing.assert_allclose(df["inner__dq.x"], (1 - 0.5 * H) ** np.arange(len(df)),
                               rtol=1e-12)
    assert (df[f"f.{OUT}"] == 0.25).all()


def test_a_top_level_connector_connected_to_nothing_is_a_warning(tmp_path):
    """It has no effect on the run (OMSimulator's files carry such connectors): the system
    loads, and ``gyrobot validate``'s warnings (orchestrator.load.load_warnings) name it,
    and a bound value that reaches nothing."""
    from orchestrator.load import load, load_warnings

    top = system("t", [component("a", str(DQ), DQC)],
                 own=connectors(connector("u", "input"), connector("p", "parameter")),
                 bindings=values(("p", 1.0)))
    path = tmp_path / "w.ssd"
    path.write_text(ssd(top))
    warned = load_warnings(load(path, overrides={"simulation.step": H}))
    assert ("ssd:System/ssd:Connectors/ssd:Connector[u]", "the top-level system's input "
            "connector 'u' is connected to nothing: it has no effect on the run") in warned
    assert ("ssd:System/ssd:Connectors/ssd:Connector[p]", "the top-level system's parameter "
            "connector 'p' is connected to nothing (its bound value reaches nothing): it has "
            "no effect on the run") in warned


def test_export_round_trip_of_map_and_unit_factor(tmp_path):
    """A YAML system with a map and a unit conversion (Dahlquist's x [no unit] scaled by
    factor 0.001) exported and imported again: the same connections, maps and factors
    (the export marks its LinearTransformation suppressUnitConversion, so a re-import
    does not convert twice) and the same rows."""
    from orchestrator.ssp.write import export_ssp

    text = (f"name: m\ncomponents:\n  stair: {{fmu: '{STAIR}'}}\n  ft: {{fmu: '{FT}'}}\n"
            f"  a: {{fmu: '{DQ}'}}\nconnections:\n"
            "  - {connection: 'stair.counter -> ft.Int32_input', map: {2: 20}}\n"
            f"  - {{connection: 'a.x -> ft.{IN}', factor: 0.001, offset: 2.0}}\n"
            "simulation: {start: 0.0, stop: 2.0, step: 0.5}\n")
    (tmp_path / "m.yaml").write_text(text)
    ours = load_system(tmp_path / "m.yaml")
    back = load_system(ssp := export_ssp(ours, tmp_path / "m.ssp"))
    with zipfile.ZipFile(ssp) as z:
        text = z.read("SystemStructure.ssd").decode()
    assert 'suppressUnitConversion="true"' in text
    assert '<ssc:MapEntry source="2" target="20" />' in text
    assert [(str(c), c.factor, c.offset, c.map) for c in back.connections] == \
        [(str(c), c.factor, c.offset, c.map) for c in ours.connections]
    a, b = run_system(ours).dataframe, run_system(back).dataframe
    assert a.equals(b) and 20 in set(a["ft.Int32_output"])


def test_plain_nesting_runs_in_the_compiled_loop_like_the_flat_yaml(tmp_path):
    """Without transformations a nested system is plain connections: it runs in the
    compiled loop, bit for bit like the flat YAML system (the same loop)."""
    mid = system("mid", [component("ft", str(FT), FTC)], [connection(".u", f"ft.{IN}")],
                 own=connectors(connector("u", "input")))
    top = system("t", [component("src", str(DQ), DQC), mid], [connection("src.x", "mid.u")])
    path = tmp_path / "p.ssd"
    path.write_text(ssd(top))
    (tmp_path / "p.yaml").write_text(
        f"name: t\ncomponents:\n  src: {{fmu: '{DQ}'}}\n  mid__ft: {{fmu: '{FT}'}}\n"
        f"connections: ['src.x -> mid__ft.{IN}']\n"
        f"simulation: {{start: 0.0, stop: 1.0, step: {H}}}\n"
        f"record: {{variables: [src.x, 'mid__ft.{OUT}']}}\n")
    # (a recorded String output would run both in the reference loop: docs/system.md, "Types")
    ours = run_system(load_system(path, overrides={
        "simulation.step": H, "record.variables": ["src.x", f"mid__ft.{OUT}"]}))
    ref = run_system(load_system(tmp_path / "p.yaml"))
    assert ours.metadata["loop"] == ref.metadata["loop"] == "native"
    assert ours.dataframe.equals(ref.dataframe)
    np.testing.assert_array_equal(ours.dataframe[f"mid__ft.{OUT}"], ours.dataframe["src.x"])
