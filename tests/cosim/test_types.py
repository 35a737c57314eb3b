"""Every FMI scalar type across connections (docs/system.md, "Types"): the Reference FMU
Feedthrough (FMI 2.0 and 3.0) feeding a second Feedthrough, each output to the input of
its type, against fmpy.simulate_fmu of one Feedthrough with the same start values; the
extremes of each type; ``convert: Real``; arrays and Clocks refused by name."""

import math

import numpy as np
import pandas as pd
import pytest

from orchestrator import ConfigError, load_system, run_system
from orchestrator.system.modelinfo import read_model_info
from tests.systems import REFERENCE_FMUS

pytestmark = pytest.mark.skipif(not REFERENCE_FMUS.is_dir(),
                                reason=f"the Reference FMUs are not at {REFERENCE_FMUS}")

FT = {v: REFERENCE_FMUS / f"fmi{v}" / "Feedthrough.fmu" for v in (2, 3)}
FIXTURES = __import__("pathlib").Path(__file__).resolve().parents[1] / "fixtures"

#: the Feedthrough's <stem>_input -> <stem>_output pairs, by FMI version
STEMS = {
    2: ["Float64_continuous", "Float64_discrete", "Int32", "Boolean", "String",
        "Enumeration"],
    3: ["Float32_continuous", "Float32_discrete", "Float64_continuous", "Float64_discrete",
        "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64", "Boolean",
        "String", "Binary", "Enumeration"],
}
#: the first Feedthrough's start values: each type's extremes (the second keeps the FMU's
#: own starts, so an input that is not transferred shows)
EXTREMES = {
    "Float32_continuous": 3.4028234663852886e38,  # the largest float32
    "Float32_discrete": 0.1,  # float32(0.1) = 0.100000001490116...
    "Float64_continuous": -1.7976931348623157e308, "Float64_discrete": 5e-324,
    "Int8": -128, "UInt8": 255, "Int16": -32768, "UInt16": 65535, "Int32": -2**31,
    "UInt32": 2**32 - 1, "Int64": -2**63, "UInt64": 2**64 - 1, "Boolean": True,
    "String": "gyrobot: grüße, ∂x/∂t, 🤖", "Binary": "00ff000000fe00",  # NUL bytes
    "Enumeration": 2,
}
STOP, STEP = 0.5, 0.1


def chain(fmi: int, stems=None, **extra) -> dict:
    """a -> b, two Feedthroughs, every <stem>_output of a to <stem>_input of b."""
    stems = STEMS[fmi] if stems is None else stems
    return {
        "name": f"feedthrough{fmi}",
        "components": {
            "a": {"fmu": str(FT[fmi]), "start": {f"{s}_input": EXTREMES[s] for s in stems}},
            "b": {"fmu": str(FT[fmi])},
        },
        "connections": [f"a.{s}_output -> b.{s}_input" for s in stems],
        "simulation": {"start": 0.0, "stop": STOP, "step": STEP},
        "record": {"variables": [f"{i}.{s}_output" for i in "ab" for s in stems]},
        **extra,
    }


def fmpy_value(stem, value):
    """A start value as fmpy takes it (a Binary as bytes)."""
    return bytes.fromhex(value) if stem == "Binary" else value


#: the outputs fmpy.simulate_fmu does not record (its Recorder takes numbers only)
UNRECORDED = ("String", "Binary")


def fmpy_text_outputs(fmi: int, stems) -> dict[str, list]:
    """String / Binary outputs of one Feedthrough with a's start values, by fmpy's own
    FMU classes (set in initialisation mode, read after exitInitializationMode and after
    each fmi*DoStep of STEP up to STOP): the reference fmpy.simulate_fmu cannot give."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(str(FT[fmi]))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = (FMU2Slave if fmi == 2 else FMU3Slave)(
        guid=md.guid, unzipDirectory=extract(str(FT[fmi])),
        modelIdentifier=md.coSimulation.modelIdentifier, instanceName="reference")
    fmu.instantiate()
    if fmi == 2:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
    else:
        fmu.enterInitializationMode(startTime=0.0)
    for s in stems:
        setter = fmu.setBinary if s == "Binary" else fmu.setString
        setter([vr[f"{s}_input"]], [fmpy_value(s, EXTREMES[s])])
    fmu.exitInitializationMode()

    def read():
        out = {}
        for s in stems:
            got = (fmu.getBinary if s == "Binary" else fmu.getString)([vr[f"{s}_output"]])[0]
            out[s] = got.decode("utf-8") if isinstance(got, bytes) and s == "String" else got
        return out

    rows = [read()]
    for k in range(round(STOP / STEP)):
        fmu.doStep(currentCommunicationPoint=k * STEP, communicationStepSize=STEP)
        rows.append(read())
    fmu.terminate()
    fmu.freeInstance()
    return {s: [r[s] for r in rows] for s in stems}


@pytest.mark.parametrize("fmi", [2, 3])
def test_every_type_crosses_a_connection_bit_for_bit_as_fmpy(fmi):
    """b's outputs equal a's at every row, bit for bit, and both equal fmpy's run of one
    Feedthrough with a's start values; the columns have their natural dtypes."""
    import fmpy

    res = run_system(load_system(chain(fmi)))
    assert res.ok, res.message
    assert res.metadata["loop"] == "python"  # the value store's types: the reference loop
    ours = res.dataframe
    assert len(ours) == round(STOP / STEP) + 1
    theirs = fmpy.simulate_fmu(
        str(FT[fmi]), stop_time=STOP, output_interval=STEP, fmi_type="CoSimulation",
        start_values={f"{s}_input": EXTREMES[s] for s in STEMS[fmi]},  # Binary: hex
        output=[f"{s}_output" for s in STEMS[fmi] if s not in UNRECORDED])
    texts = fmpy_text_outputs(fmi, [s for s in STEMS[fmi] if s in UNRECORDED])
    assert len(theirs) == len(ours)
    for s in STEMS[fmi]:
        a, b = ours[f"a.{s}_output"].to_numpy(), ours[f"b.{s}_output"].to_numpy()
        assert a.dtype == b.dtype
        if a.dtype.kind == "f":  # bit for bit
            assert a.tobytes() == b.tobytes(), s
        else:
            assert a.tolist() == b.tolist(), s
        ref = texts[s] if s in UNRECORDED else theirs[f"{s}_output"].tolist()
        assert a.tolist() == ref, (s, a.tolist()[:2], ref[:2])
    expected = {s: EXTREMES[s] for s in STEMS[fmi]}
    row = ours.iloc[-1]
    assert row[f"b.{'Int32'}_output"] == -2**31
    assert row["b.String_output"] == expected["String"]
    assert row["b.Boolean_output"] is np.True_ or row["b.Boolean_output"] == True  # noqa: E712
    if fmi == 3:
        assert row["b.Binary_output"] == bytes.fromhex("00ff000000fe00")
        assert row["b.UInt64_output"] == 2**64 - 1 and row["b.Int64_output"] == -2**63
        assert row["b.Float32_discrete_output"] == float(np.float32(0.1))
        dtypes = {s: str(ours[f"b.{s}_output"].dtype) for s in STEMS[3]}
        assert dtypes == {
            "Float32_continuous": "float32", "Float32_discrete": "float32",
            "Float64_continuous": "float64", "Float64_discrete": "float64", "Int8": "int8",
            "UInt8": "uint8", "Int16": "int16", "UInt16": "uint16", "Int32": "int32",
            "UInt32": "uint32", "Int64": "int64", "UInt64": "uint64", "Boolean": "bool",
            "String": dtypes["String"], "Binary": "object", "Enumeration": "int64"}
        assert dtypes["String"] in ("object", "str")  # pandas 3 names its strings "str"
        assert {type(x) for x in ours["b.String_output"]} == {str}
        assert {type(x) for x in ours["b.Binary_output"]} == {bytes}


def test_the_second_feedthrough_keeps_its_own_starts_without_the_connections():
    """The reference for the test above: without the connections b reports its own start
    values (0, 'Set me!', 'foo'), so equal columns there mean the values crossed."""
    cfg = chain(3)
    cfg["connections"] = []
    row = run_system(load_system(cfg)).dataframe.iloc[-1]
    assert row["b.UInt64_output"] == 0 and row["b.String_output"] == "Set me!"
    assert row["b.Binary_output"] == b"foo" and row["b.Enumeration_output"] == 1


def test_the_types_are_written_with_their_natural_dtypes(tmp_path):
    """Parquet keeps int8 ... uint64, float32, bool, string and binary; the CSV writes a
    Binary as hexadecimal text and reads the extremes back exactly."""
    import pyarrow.parquet as pq

    from orchestrator.results.writers import write_csv, write_parquet

    res = run_system(load_system(chain(3)))
    write_parquet(res, tmp_path / "r.parquet")
    schema = pq.read_schema(tmp_path / "r.parquet")
    kinds = {f.name: str(f.type) for f in schema}
    assert [kinds[f"b.{s}_output"] for s in ("Float32_discrete", "Int8", "UInt8", "Int16",
                                             "UInt16", "UInt32", "Int64", "UInt64",
                                             "Boolean", "String", "Binary",
                                             "Enumeration")] == [
        "float", "int8", "uint8", "int16", "uint16", "uint32", "int64", "uint64", "bool",
        "string", "binary", "int64"]
    back = pq.read_table(tmp_path / "r.parquet").to_pydict()
    assert back["b.Binary_output"][-1] == bytes.fromhex(EXTREMES["Binary"])
    assert back["b.String_output"][-1] == EXTREMES["String"]
    assert back["b.UInt64_output"][-1] == 2**64 - 1
    write_csv(res, tmp_path / "r.csv")
    csv = pd.read_csv(tmp_path / "r.csv", dtype=str)
    assert csv["b.Binary_output"].iloc[-1] == EXTREMES["Binary"]
    assert int(csv["b.UInt64_output"].iloc[-1]) == 2**64 - 1
    assert csv["b.String_output"].iloc[-1] == EXTREMES["String"]


def test_a_delayed_connection_of_a_value_type_holds_the_previous_value():
    """delay: 1 on a String / UInt64 connection: the value store's held slot."""
    cfg = chain(3, ["String", "UInt64"])
    cfg["connections"] = [{"connection": c, "delay": 1} for c in cfg["connections"]]
    res = run_system(load_system(cfg))
    assert res.ok, res.message
    assert res.dataframe["b.UInt64_output"].tolist() == [2**64 - 1] * 6


def test_integer_feeds_real_with_convert():
    """Int8, UInt64, Enumeration, Float32 (FMI 3.0) and Integer (FMI 2.0) outputs into
    Real inputs with 'convert: Real': the values as floats."""
    cfg = {
        "components": {"a": {"fmu": str(FT[3]), "start": {"Int8_input": -128,
                                                          "UInt64_input": 2**64 - 1,
                                                          "Float32_discrete_input": 0.1}},
                       "b": {"fmu": str(FT[3])},
                       "c": {"fmu": str(FT[2]), "start": {"Int32_input": -7}},
                       "d": {"fmu": str(FT[2])}},
        "connections": [
            {"connection": "a.Int8_output -> b.Float64_continuous_input", "convert": "Real"},
            {"connection": "a.UInt64_output -> b.Float64_discrete_input", "convert": "Real"},
            {"connection": "a.Float32_discrete_output -> d.Float64_continuous_input",
             "convert": "Real"},
            {"connection": "c.Int32_output -> d.Float64_discrete_input", "convert": "Real"}],
        "simulation": {"stop": 0.2, "step": 0.1},
        "record": {"variables": ["b.Float64_*", "d.Float64_*"]},
    }
    res = run_system(load_system(cfg))
    assert res.ok, res.message
    df = res.dataframe
    assert df["b.Float64_continuous_output"].tolist() == [-128.0] * 3
    assert df["b.Float64_discrete_output"].tolist() == [float(2**64 - 1)] * 3
    assert df["d.Float64_continuous_output"].tolist() == [float(np.float32(0.1))] * 3
    assert df["d.Float64_discrete_output"].tolist() == [-7.0] * 3


def test_a_type_mismatch_names_the_file_the_connection_the_types_and_the_key(tmp_path):
    import yaml

    cfg = {"components": {"a": {"fmu": str(FT[3])}, "b": {"fmu": str(FT[3])}},
           "connections": ["a.Int16_output -> b.Float64_continuous_input",
                           "a.String_output -> b.Int8_input"],
           "simulation": {"stop": 0.2, "step": 0.1}}
    path = tmp_path / "mismatch.yaml"
    path.write_text(yaml.safe_dump(cfg))
    with pytest.raises(ConfigError) as info:
        load_system(path)
    text = str(info.value)
    assert str(path) in text
    assert info.value.problems == [
        ("connections[0]", "'a.Int16_output -> b.Float64_continuous_input': type mismatch: "
                           "a.Int16_output is Int16, b.Float64_continuous_input is Real; to "
                           "pass the Int16 value as a float, give the connection 'convert: "
                           "Real': {connection: a.Int16_output -> b.Float64_continuous_input,"
                           " convert: Real}"),
        ("connections[1]", "'a.String_output -> b.Int8_input': type mismatch: "
                           "a.String_output is String, b.Int8_input is Int8; only the same "
                           "types connect (and convert: Real takes Integer, Boolean, Float32, "
                           "Int8, UInt8, Int16, UInt16, UInt32, Int64, UInt64, Enumeration to "
                           "Real)")]


@pytest.mark.parametrize("stem, value, why", [
    ("UInt64", 2**64, "does not fit an FMI UInt64 ([0, 18446744073709551615])"),
    ("Int8", 128, "does not fit an FMI Int8 ([-128, 127])"),
    ("Float32", 1e39, "does not fit an FMI 3.0 Float32"),
    ("Binary", "0g", "is not a valid Binary value for Binary_input (hexadecimal text of "
                     "whole bytes, e.g. '00ff')"),
])
def test_a_start_value_outside_its_type_is_refused(problems_of_types, stem, value, why):
    name = f"{stem}_discrete_input" if stem == "Float32" else f"{stem}_input"
    cfg = {"components": {"a": {"fmu": str(FT[3]), "start": {name: value}}},
           "simulation": {"stop": 0.2, "step": 0.1}}
    problems = problems_of_types(cfg)
    assert len(problems) == 1 and problems[0][0] == f"components.a.start.{name}"
    assert why in problems[0][1]


@pytest.fixture()
def problems_of_types():
    def problems(cfg):
        with pytest.raises(ConfigError) as info:
            load_system(cfg)
        return info.value.problems
    return problems


SS = REFERENCE_FMUS / "fmi3" / "StateSpace.fmu"


def test_an_array_as_a_whole_is_refused_naming_its_elements(problems_of_types):
    """StateSpace (FMI 3.0) has array inputs, outputs and parameters: connecting,
    recording or setting one as a whole is refused before anything runs, naming it and
    its elements."""
    info = read_model_info(str(SS))
    assert info.variables["y"].type == "Float64 array"
    assert info.variables["y"].elements == ("y[1]", "y[2]", "y[3]")
    assert info.variables["A"].elements[:4] == ("A[1,1]", "A[1,2]", "A[1,3]", "A[2,1]")
    cfg = {"components": {"s": {"fmu": str(SS), "start": {"u": 1.0}},
                          "t": {"fmu": str(SS)}},
           "connections": ["s.y -> t.u"],
           "simulation": {"stop": 0.2, "step": 0.1},
           "record": {"variables": ["s.y"]}}
    problems = problems_of_types(cfg)
    why = ("y is an FMI 3.0 array (Float64 array, dimensions [r]): an array is not "
           "transferred or recorded as a whole; connect, record and set its elements "
           "(y[1] ... y[3]), each a scalar")
    assert ("connections[0]", f"'s.y -> t.u': s.y: {why}") in problems
    assert ("record.variables[0]", f"'s.y': {why}") in problems
    assert any(loc == "components.s.start.u" and "u is an FMI 3.0 array" in msg
               and "(u[1] ... u[3])" in msg for loc, msg in problems)


def test_statespace_through_a_yaml_system_matches_its_reference_csv_and_fmpy(tmp_path):
    """StateSpace alone, its y recorded as one column per element (``s.y*``), on its
    CSV's grid: equal to the archive's reference CSV (y written "1 2 3") and to
    fmpy.simulate_fmu's array field, at every row."""
    import fmpy
    import yaml

    sys_file = tmp_path / "ss.yaml"
    sys_file.write_text(yaml.safe_dump({
        "components": {"s": {"fmu": str(SS)}},
        "simulation": {"stop": 10.0, "step": 1.0}, "record": {"variables": ["s.y*"]}}))
    res = run_system(load_system(sys_file))
    assert res.ok, res.message
    ours = res.dataframe
    assert list(ours.columns) == ["time", "s.y[1]", "s.y[2]", "s.y[3]"]
    import zipfile

    with zipfile.ZipFile(SS) as z:
        csv = pd.read_csv(z.open("extra/org.fmi-standard.fmi-ls-ref/StateSpace_out.csv"))
    ref = np.array([[float(x) for x in cell.split()] for cell in csv["y"]])
    assert csv["time"].tolist() == ours["time"].tolist()
    theirs = fmpy.simulate_fmu(str(SS), stop_time=10.0, step_size=1.0, output_interval=1.0,
                               fmi_type="CoSimulation")
    for j in range(3):
        assert ours[f"s.y[{j + 1}]"].tolist() == ref[:, j].tolist()
        assert ours[f"s.y[{j + 1}]"].tolist() == theirs["y"][:, j].tolist()
    assert ref[0].tolist() == [1.0, 2.0, 3.0]  # y(0) = x0 + D u = u


def test_array_elements_connect_to_scalars_and_elements():
    """s.y[1] (an element) feeds a Feedthrough's Float64 input (a scalar), whose discrete
    output feeds t.u[2] (an element); u[1] of s is set by its element name. Against fmpy:
    s alone with u = [0.5, 2, 3], t alone with u = [1, 4, 3], the Feedthrough's output
    equal to s.y[1] (direct feedthrough) at every row."""
    import fmpy

    cfg = {"components": {"s": {"fmu": str(SS), "start": {"u[1]": 0.5}},
                          "f": {"fmu": str(FT[3]), "start": {"Float64_discrete_input": 4.0}},
                          "t": {"fmu": str(SS)}},
           "connections": ["s.y[1] -> f.Float64_continuous_input",
                           "f.Float64_discrete_output -> t.u[2]"],
           "simulation": {"stop": 5.0, "step": 1.0},
           "record": {"variables": ["s.y*", "f.Float64_continuous_output", "t.y*"]}}
    res = run_system(load_system(cfg))
    assert res.ok, res.message
    df = res.dataframe
    assert df["f.Float64_continuous_output"].tolist() == df["s.y[1]"].tolist()
    for inst, u in (("s", [0.5, 2.0, 3.0]), ("t", [1.0, 4.0, 3.0])):
        ref = fmpy.simulate_fmu(str(SS), stop_time=5.0, step_size=1.0, output_interval=1.0,
                                fmi_type="CoSimulation", start_values={"u": u})
        for j in range(3):
            assert df[f"{inst}.y[{j + 1}]"].tolist() == ref["y"][:, j].tolist(), (inst, j)


def test_a_clock_is_refused_by_name(problems_of_types):
    """Clocks (FMI 3.0, Scheduled Execution only) read as Clock variables; with a model of
    Clock variables standing in (mock slaves) a Clock connection or record is refused
    naming the Clock."""
    from tests import mocks

    clocks = read_model_info(str(REFERENCE_FMUS / "fmi3" / "Clocks.fmu"))
    assert clocks.variables["inClock1"].type == "Clock"
    assert clocks.variables["outClock"].type == "Clock"
    a, b = mocks.Gain("a"), mocks.Gain("b")
    for m in (a.model, b.model):
        m.variables.update({k: clocks.variables[k] for k in ("inClock1", "outClock")})
    cfg = {"components": {"a": {"fmu": "mock"}, "b": {"fmu": "mock"}},
           "connections": ["a.outClock -> b.inClock1"],
           "simulation": {"stop": 0.2, "step": 0.1},
           "record": {"variables": ["a.outClock"]}}
    with pytest.raises(ConfigError) as info:
        load_system(cfg, models={"a": a.model, "b": b.model})
    why = ("outClock is an FMI 3.0 Clock: clocks need Scheduled Execution or event mode, "
           "which the master does not run; Clock variables are not transferred, recorded "
           "or set")
    assert info.value.problems == [
        ("connections[0]", f"'a.outClock -> b.inClock1': a.outClock: {why}"),
        ("record.variables[0]", f"'a.outClock': {why}")]


def fmpy_table(table: pd.DataFrame, model) -> np.ndarray:
    """Feedthrough_in.csv as fmpy's input array, each column of its input's exact dtype
    (the Int64/UInt64 extremes are read from the text, never through a float)."""
    dtypes = {"Int8": np.int8, "UInt8": np.uint8, "Int16": np.int16, "UInt16": np.uint16,
              "Int32": np.int32, "UInt32": np.uint32, "Int64": np.int64, "UInt64": np.uint64}
    types = {v.name: v.type for v in model.modelVariables}
    dtype = [("time", np.float64)] + [(c, dtypes[types[c]]) for c in table.columns[1:]]
    return np.array([tuple([float(r[0])] + [int(x) for x in r[1:]])
                     for r in table.itertuples(index=False)], dtype=dtype)


@pytest.mark.parametrize("native", [None, False])
def test_feedthrough_in_csv_drives_every_integer_type_as_fmpy(native):
    """The Reference FMUs' own Feedthrough_in.csv (Int8 ... UInt64 from their minimum at
    t = 0 to their maximum at t = 1) through a signals component, held, equal to
    fmpy.simulate_fmu(input=...) at every row."""
    import fmpy

    from orchestrator.system.single import single_fmu_system

    table = pd.read_csv(FIXTURES / "Feedthrough_in.csv", dtype=str)
    md = fmpy.read_model_description(str(FT[3]))
    ours = run_system(single_fmu_system(str(FT[3]), stop=2.0, step=0.25,
                                        signals=FIXTURES / "Feedthrough_in.csv"),
                      native=native)
    assert ours.ok, ours.message
    df = ours.dataframe
    ref = fmpy.simulate_fmu(str(FT[3]), stop_time=2.0, output_interval=0.25,
                            input=fmpy_table(table, md))
    assert len(ref) == len(df) == 9
    for c in table.columns[1:]:
        out = c.replace("_input", "_output")
        assert df[f"Feedthrough.{out}"].tolist() == ref[out].tolist(), c
        lo, hi = (int(x) for x in table[c])
        assert df[f"Feedthrough.{out}"].tolist() == [lo] * 5 + [hi] * 4, c
    assert math.isclose(df["time"].iloc[-1], 2.0)


def test_the_types_through_ssp_export_and_import(tmp_path):
    """The FMI 3.0 chain exported as SSP 1.0 (Float32 as ssc:Real, Int8 ... UInt64 and
    Enumeration as ssc:Integer, Binary as ssc:Binary: valid against the SSP 1.0 schema),
    then read back with an ssc:Enumeration connector put in: the same run."""
    from lxml import etree

    from orchestrator.ssp.write import export_ssp
    from tests.ssp.conftest import NS, _edited, _ssd, ssp10_schema

    stems = ["Float32_discrete", "Int8", "UInt16", "Boolean", "String", "Binary",
             "Enumeration"]
    cfg = chain(3, stems)
    cfg["components"]["a"]["start"]["UInt16_input"] = 65535
    system = load_system(cfg)
    ssp = export_ssp(system, tmp_path / "types.ssp")
    doc = _ssd(ssp)
    schema = ssp10_schema(tmp_path)
    assert schema.validate(doc), schema.error_log
    kinds = {c.get("name"): etree.QName(c[0]).localname
             for c in doc.iterfind(".//ssd:Component[@name='b']/ssd:Connectors/ssd:Connector",
                                   NS)}
    assert [kinds[f"{s}_input"] for s in stems] == [
        "Real", "Integer", "Integer", "Boolean", "String", "Binary", "Integer"]

    def enumeration(root):
        for c in root.iterfind(".//ssd:Connector[@name='Enumeration_input']", NS):
            c.remove(c[0])
            etree.SubElement(c, f"{{{NS['ssc']}}}Enumeration", name="Option")

    back = load_system(_edited(ssp, tmp_path, enumeration))
    ours, theirs = run_system(system), run_system(back)
    assert ours.ok and theirs.ok, (ours.message, theirs.message)
    assert ours.dataframe.equals(theirs.dataframe)
    assert ours.dataframe["b.UInt16_output"].iloc[-1] == 65535


def test_a_signals_table_drives_every_other_type_exactly(tmp_path):
    """A signals table of Float32, UInt64, Enumeration, String and Binary columns: each
    cell reaches its input exactly (held; the Feedthrough echoes it one step later)."""
    (tmp_path / "u.csv").write_text(
        "time,Float32_discrete_input,UInt64_input,Enumeration_input,String_input,"
        "Binary_input\n"
        "0,0.1,18446744073709551615,2,über,00ff00\n"
        "0.2,-3.5,0,1,plain,\n")
    cfg = {"components": {"u": {"signals": str(tmp_path / "u.csv")},
                          "f": {"fmu": str(FT[3])}},
           "connections": [f"u.{c} -> f.{c}" for c in (
               "Float32_discrete_input", "UInt64_input", "Enumeration_input",
               "String_input", "Binary_input")],
           "simulation": {"stop": 0.4, "step": 0.1},
           "record": {"variables": ["f.Float32_discrete_output", "f.UInt64_output",
                                    "f.Enumeration_output", "f.String_output",
                                    "f.Binary_output"]}}
    res = run_system(load_system(cfg))
    assert res.ok, res.message
    df = res.dataframe
    assert df["f.Float32_discrete_output"].tolist() == [float(np.float32(0.1))] * 3 + [-3.5] * 2
    assert df["f.UInt64_output"].tolist() == [2**64 - 1] * 3 + [0] * 2
    assert df["f.Enumeration_output"].tolist() == [2] * 3 + [1] * 2
    assert df["f.String_output"].tolist() == ["über"] * 3 + ["plain"] * 2
    assert df["f.Binary_output"].tolist() == [b"\x00\xff\x00"] * 3 + [b""] * 2


def test_an_algebraic_loop_through_an_array_element_is_refused(problems_of_types):
    cfg = {"components": {"s": {"fmu": str(SS)}, "f": {"fmu": str(FT[3])}},
           "connections": ["s.y[1] -> f.Float64_continuous_input",
                           "f.Float64_continuous_output -> s.u[1]"],
           "simulation": {"stop": 3.0, "step": 1.0}}
    assert problems_of_types(cfg) == [(
        "connections", "the algebraic loop of f.Float64_continuous_input, "
                       "f.Float64_continuous_output, s.u[1], s.y[1] goes through the "
                       "connection 's.y[1] -> f.Float64_continuous_input' of an array "
                       "element: only scalar Real loops are iterated (break it with "
                       "'delay: 1')")]
    cfg["connections"][1] = {"connection": cfg["connections"][1], "delay": 1}
    assert run_system(load_system(cfg)).ok


def test_a_system_with_array_elements_exports_to_valid_ssp_and_reads_back(tmp_path):
    """StateSpace's elements are connectors (ssc:Real) of a schema-valid SSD (the arrays as
    a whole are not); the archive read back runs the same rows."""

    from orchestrator.ssp.write import export_ssp
    from tests.ssp.conftest import NS, _ssd, ssp10_schema

    cfg = {"components": {"s": {"fmu": str(SS), "start": {"u[2]": -1.5}},
                          "f": {"fmu": str(FT[3])}},
           "connections": ["s.y[2] -> f.Float64_continuous_input"],
           "simulation": {"stop": 3.0, "step": 1.0},
           "record": {"variables": ["s.y*", "f.Float64_continuous_output"]}}
    system = load_system(cfg)
    ssp = export_ssp(system, tmp_path / "ss.ssp")
    doc = _ssd(ssp)
    schema = ssp10_schema(tmp_path)
    assert schema.validate(doc), schema.error_log
    names = [c.get("name") for c in doc.iterfind(
        ".//ssd:Component[@name='s']/ssd:Connectors/ssd:Connector", NS)]
    assert "y[2]" in names and "u[2]" in names and "y" not in names and "u" not in names
    ours, theirs = run_system(system), run_system(load_system(ssp))
    assert ours.ok and theirs.ok
    assert ours.dataframe.equals(theirs.dataframe)
    assert ours.dataframe["s.y[2]"].iloc[0] == -1.5  # y(0) = u
