"""Signals components in a system (orchestrator.system.signals): a time table drives the
Reference FMU Feedthrough, held or linear, against values computed by hand; the table's
and the connections' problems, located."""


import pytest
import yaml

from orchestrator import ConfigError, load_system
from orchestrator.cosim.execution import run_system
from orchestrator.load import load_warnings
from tests.systems import REFERENCE_FMUS

FEEDTHROUGH = REFERENCE_FMUS / "fmi2" / "Feedthrough.fmu"
pytestmark = pytest.mark.skipif(not FEEDTHROUGH.is_file(), reason="no Reference FMUs")

#: u = 0 at t = 0, 2 at t = 1, held after; sampled every 0.25 s up to 1.5 s
TABLE = "time,Float64_continuous_input,Float64_discrete_input\n0,0,0\n1,2,2\n"
T = [0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5]
LINEAR = [0, 0.5, 1.0, 1.5, 2.0, 2.0, 2.0]  # the table at t_k, end value held after 1 s
HOLD = [0, 0, 0, 0, 2.0, 2.0, 2.0]  # the last row with time <= t_k


def system(tmp_path, table=TABLE, interpolation="linear", algorithm="gauss-seidel",
           connections=None, order=None):
    (tmp_path / "u.csv").write_text(table)
    sim = {"stop": 1.5, "step": 0.25, "algorithm": algorithm}
    if order:
        sim["order"] = order
    return {
        "components": {"u": {"signals": "u.csv", "interpolation": interpolation},
                       "ft": {"fmu": str(FEEDTHROUGH)}},
        "connections": connections if connections is not None else [
            "u.Float64_continuous_input -> ft.Float64_continuous_input",
            "u.Float64_discrete_input -> ft.Float64_discrete_input"],
        "simulation": sim,
    }


def load(tmp_path, doc):
    path = tmp_path / "sys.yaml"
    path.write_text(yaml.safe_dump(doc))
    return load_system(path)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi", "jacobi-libcosim"])
@pytest.mark.parametrize("interpolation, expected", [("linear", LINEAR), ("hold", HOLD)])
def test_a_table_drives_the_inputs(tmp_path, interpolation, expected, algorithm):
    s = load(tmp_path, system(tmp_path, interpolation=interpolation, algorithm=algorithm))
    assert s.order[-1] == "u"  # stepped last: an FMU's step from t_k sees u(t_k)
    df = run_system(s).dataframe
    assert df["time"].tolist() == T
    assert df["u.Float64_continuous_input"].tolist() == expected
    assert df["u.Float64_discrete_input"].tolist() == HOLD  # discrete: always held
    # Feedthrough's outputs after its step from t_k: the input held over that step
    assert df["ft.Float64_continuous_output"].tolist() == [0.0] + expected[:-1]
    assert df["ft.Float64_discrete_output"].tolist() == [0.0] + HOLD[:-1]


def test_the_columns_take_the_inputs_types(tmp_path):
    table = "time,i,b\n0,3,0\n0.5,-4,1\n"
    s = load(tmp_path, system(tmp_path, table, connections=[
        "u.i -> ft.Int32_input", "u.b -> ft.Boolean_input"]))
    variables = s.components["u"].model.variables
    assert (variables["i"].type, variables["b"].type) == ("Integer", "Boolean")
    df = run_system(s).dataframe
    assert df["u.i"].tolist() == [3, 3, -4, -4, -4, -4, -4]
    assert df["ft.Int32_output"].tolist() == [3, 3, 3, -4, -4, -4, -4]
    assert df["ft.Boolean_output"].tolist() == [False] * 3 + [True] * 4


def problems(tmp_path, doc):
    with pytest.raises(ConfigError) as info:
        load(tmp_path, doc)
    return info.value.problems


@pytest.mark.parametrize("table, words", [
    ("t,Float64_continuous_input\n0,1\n", "the first column must be 'time' [s], found 't'"),
    ("time,Float64_continuous_input\n0,1\n1,2\n0.5,3\n",
     "line 4: time 0.5 is before the row above (1.0): times must not decrease"),
    ("time,Float64_continuous_input\n0,1\n1,abc\n",
     "line 3, column 'Float64_continuous_input': 'abc' is not a finite number"),
    ("time,Float64_continuous_input\n0,1\n1\n", "line 3: 1 values, the header has 2"),
    ("time,Float64_continuous_input\n", "no rows after the header"),
])
def test_a_bad_table_is_one_located_problem(tmp_path, table, words):
    found = problems(tmp_path, system(tmp_path, table, connections=[
        "u.Float64_continuous_input -> ft.Float64_continuous_input"]))
    assert len(found) == 1 and found[0][0] == "components.u.signals", found
    assert words in found[0][1] and str(tmp_path / "u.csv") in found[0][1]


def test_a_missing_file(tmp_path):
    doc = system(tmp_path)
    doc["components"]["u"]["signals"] = "nowhere.csv"
    assert problems(tmp_path, doc) == [("components.u.signals", f"signals file not found: "
                                        f"{tmp_path / 'nowhere.csv'} (a CSV file, relative "
                                        f"to the system file)")]


def test_an_unknown_column_suggests_near_names(tmp_path):
    found = problems(tmp_path, system(tmp_path, connections=[
        "u.Float64_continuous_inptu -> ft.Float64_continuous_input"]))
    assert found[0][0] == "connections[0]"
    assert "has no variable 'Float64_continuous_inptu' (did you mean " \
           "Float64_continuous_input" in found[0][1]


def test_an_integer_column_must_hold_whole_numbers(tmp_path):
    found = problems(tmp_path, system(tmp_path, "time,i\n0,1.5\n", connections=[
        "u.i -> ft.Int32_input"]))
    assert found == [("components.u.signals", f"{tmp_path / 'u.csv'} line 2, column 'i': "
                      f"1.5 is not an Integer in [-2147483648, 2147483647] (the input it "
                      f"drives is Integer)")]


def test_a_string_input_is_driven_by_the_cells_text(tmp_path):
    """A String column: each cell's text, held (the Feedthrough echoes it one step on)."""
    doc = system(tmp_path, "time,s\n0,grüß dich\n0.5,1e3\n", connections=[
        "u.s -> ft.String_input"])
    res = run_system(load(tmp_path, doc))
    assert res.ok, res.message
    assert res.dataframe["u.s"].tolist() == ["grüß dich"] * 2 + ["1e3"] * 5
    assert res.dataframe["ft.String_output"].tolist() == ["grüß dich"] * 3 + ["1e3"] * 4


def test_a_signals_component_steps_last(tmp_path):
    found = problems(tmp_path, system(tmp_path, order=["u", "ft"]))
    assert found == [("simulation.order", "the signals component(s) u must come last (so "
                                          "that every FMU's step from t_k sees their values "
                                          "at t_k)")]


def test_an_unconnected_column_is_a_warning(tmp_path):
    s = load(tmp_path, system(tmp_path, connections=[
        "u.Float64_continuous_input -> ft.Float64_continuous_input"]))
    assert ("components.u.signals", f"column 'Float64_discrete_input' of {tmp_path / 'u.csv'}"
            f" is connected to no input (it is only recorded)") in load_warnings(s)


def test_a_system_with_signals_is_not_exported_to_ssp(tmp_path):
    from orchestrator.ssp.write import export_ssp

    s = load(tmp_path, system(tmp_path))
    with pytest.raises(ValueError, match=r"^the signals component\(s\) u cannot be exported "
                                         r"\(an SSP 1.0 system holds FMUs only\)$"):
        export_ssp(s, tmp_path / "x.ssp")
    assert not (tmp_path / "x.ssp").exists()


def test_an_experiment_runs_a_system_with_signals(tmp_path):
    """The sweep's slaves (orchestrator.cosim.execution.make_slaves) include the table:
    each case gets the same held/linear inputs as the system run alone."""
    from orchestrator.sweep.cases import load_experiment
    from orchestrator.sweep.runner import run_experiment

    doc = {"name": "tab", "system": system(tmp_path),
           "cases": [{"name": "lin", "set": {}}, {"name": "fast", "set": {"simulation.step": 0.5}}],
           "metrics": {"transient": 0.0}}
    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump(doc))
    res = run_experiment(load_experiment(path), executor="serial")
    assert res.ok, res.summary[["case", "status", "message"]]
    lin = res.runs["lin"].dataframe
    assert lin["u.Float64_continuous_input"].tolist() == LINEAR
    assert lin["ft.Float64_continuous_output"].tolist() == [0.0] + LINEAR[:-1]
    fast = res.runs["fast"].dataframe  # t = 0, 0.5, 1, 1.5
    assert fast["u.Float64_continuous_input"].tolist() == [0.0, 1.0, 2.0, 2.0]


def test_a_utf8_byte_order_mark_is_not_part_of_the_header(tmp_path):
    """Excel writes 'UTF-8 CSV' with a byte-order mark before 'time'."""
    s = load(tmp_path, system(tmp_path, table="\ufeff" + TABLE))  # written as UTF-8
    assert (tmp_path / "u.csv").read_bytes().startswith(b"\xef\xbb\xbftime,")
    assert run_system(s).dataframe["u.Float64_continuous_input"].tolist() == LINEAR


def test_set_on_a_signals_component(tmp_path):
    from orchestrator import ConfigError

    path = tmp_path / "sys.yaml"
    path.write_text(yaml.safe_dump(system(tmp_path)))
    held = load_system(path, overrides={"u.interpolation": "hold"})
    assert run_system(held).dataframe["u.Float64_continuous_input"].tolist() == HOLD
    with pytest.raises(ConfigError) as info:
        load_system(path, overrides={"u.x": 1.0})
    assert info.value.problems == [("overrides.u.x", "u is a signals component (a time "
                                    "table): only signals and interpolation can be set")]
    with pytest.raises(ConfigError) as info:  # a bad value: located at the override too
        load_system(path, overrides={"u.interpolation": "cubic"})
    assert [loc for loc, _ in info.value.problems] == ["overrides.u.interpolation"]
