"""``gyrobot simulate``: one FMU without a YAML. The Reference FMU Feedthrough driven by a
table against fmpy.simulate_fmu at the same step (FMI 2.0 and 3.0, linear and held), the
kinematic robot against its closed form, and the errors, each naming its option."""

from pathlib import Path

import fmpy
import numpy as np
import pandas as pd
import pytest

from orchestrator.cli.main import main
from orchestrator.cosim.execution import run_system
from orchestrator.system.single import DEFAULT_STEPS, single_fmu_system
from tests.systems import REFERENCE_FMUS

REFERENCE = REFERENCE_FMUS
FIXTURES = Path(__file__).resolve().parent / "fixtures"
EVENTS = FIXTURES / "Feedthrough_events.csv"  # an event at t = 0.5 (two rows)
pytestmark = pytest.mark.skipif(not REFERENCE.is_dir(), reason="no Reference FMUs")
H, STOP = 0.1, 2.0  # every row of the table on the grid


def gyrobot(capsys, *args):
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    assert "Traceback" not in out.err
    return code, out.out, out.err


def fmpy_input(table: pd.DataFrame, model, hold: bool) -> np.ndarray:
    """The table as fmpy's input array, typed by the FMU's inputs; ``hold``: as a
    staircase (every row repeated at the next row's time), which fmpy's linear
    interpolation turns into a zero-order hold."""
    rows = table.to_numpy()
    if hold:
        rows = np.vstack([np.r_[rows[i + 1, :1], rows[i, 1:]] if j else rows[i]
                          for i in range(len(rows) - 1) for j in (0, 1)] + [rows[-1:]])
    types = {v.name: v.type for v in model.modelVariables}
    dtype = [("time", np.float64)] + [
        (c, {"Boolean": np.bool_}.get(types[c], np.int32 if "Int" in types[c]
                                      else np.float64)) for c in table.columns[1:]]
    return np.array([tuple(r) for r in rows], dtype=dtype)


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("interpolation", ["linear", "hold"])
def test_feedthrough_driven_by_a_table_as_fmpy(fmi, interpolation):
    fmu = REFERENCE / f"fmi{fmi}" / "Feedthrough.fmu"
    system = single_fmu_system(str(fmu), stop=STOP, step=H, signals=EVENTS,
                               interpolation=interpolation)
    result = run_system(system)
    assert result.ok and result.metadata["loop"] == "python"
    ours = result.dataframe
    md = fmpy.read_model_description(str(fmu))
    signals = fmpy_input(pd.read_csv(EVENTS), md, interpolation == "hold")
    ref = fmpy.simulate_fmu(str(fmu), stop_time=STOP, output_interval=H, input=signals)
    np.testing.assert_allclose(ours["time"], ref["time"], rtol=0, atol=1e-12)
    compared = [n for n in ref.dtype.names[1:] if f"Feedthrough.{n}" in ours]
    assert "Float64_continuous_output" in compared and len(compared) >= 4
    for name in compared:
        np.testing.assert_allclose(ours[f"Feedthrough.{name}"].to_numpy(np.float64),
                                   ref[name].astype(np.float64), rtol=0, atol=1e-12,
                                   err_msg=name)
    # the linear and the held runs differ where the table ramps (0.5 < t < 1)
    out = ours["Feedthrough.Float64_continuous_output"].to_numpy()
    assert out[7] == pytest.approx(1.8 if interpolation == "linear" else 2.0, abs=1e-12)


def test_the_robot_against_its_closed_form(tmp_path, capsys):
    out = tmp_path / "robot.parquet"
    code, text, err = gyrobot(capsys, "simulate", "robot", "--set", "v_cmd=1", "--set",
                              "x_start=0.5", "--set", "theta_start=0.3", "--stop", "1",
                              "--out", out)
    assert code == 0, err
    assert text.startswith("robot: ok, 1000 steps of 0.001 s") and str(out) in text
    assert max(map(len, text.splitlines())) <= 100
    df = pd.read_parquet(out)
    t = df["time"].to_numpy()
    assert t[-1] == 1.0 and len(t) == 1001
    # kinematic unicycle, v = 1, omega = 0 (fmus/robot/README.md): a straight line
    np.testing.assert_allclose(df["Robot.x"], 0.5 + t * np.cos(0.3), rtol=0, atol=1e-12)
    np.testing.assert_allclose(df["Robot.y"], t * np.sin(0.3), rtol=0, atol=1e-12)
    assert (df["Robot.theta"] == 0.3).all()
    from orchestrator.results.writers import read_parquet_metadata

    assert read_parquet_metadata(out)["overrides"] == {
        "command_line": {"v_cmd": 1, "x_start": 0.5, "theta_start": 0.3}}  # the --set values
    code, _, err = gyrobot(capsys, "simulate", "robot", "--stop", "1", "--out", out)
    assert code == 2 and "--overwrite" in err  # an existing result is refused


def test_plot_draws_the_figure_beside_the_result_and_refuses_an_existing_one(tmp_path,
                                                                              capsys):
    from PIL import Image

    out = tmp_path / "robot.parquet"
    code, text, err = gyrobot(capsys, "simulate", "robot", "--set", "v_cmd=1", "--stop", "0.1",
                              "--out", out, "--plot")
    assert code == 0, err
    png = tmp_path / "robot.png"
    assert str(png) in text and Image.open(png).format == "PNG"
    out.unlink()  # the figure alone is in the way: refused before the run
    code, _, err = gyrobot(capsys, "simulate", "robot", "--stop", "0.1", "--out", out, "--plot")
    assert code == 2 and str(png) in err and "--overwrite" in err
    assert not out.exists()
    code, _, err = gyrobot(capsys, "simulate", "robot", "--stop", "0.1", "--out", out, "--plot",
                           "--overwrite")
    assert code == 0 and out.exists()


def test_the_defaults_of_the_grid():
    fmu = REFERENCE / "fmi2" / "Feedthrough.fmu"  # DefaultExperiment stopTime=2, no step
    system = single_fmu_system(str(fmu), validate=False)
    assert (system.t0, system.stop, system.n_steps) == (0.0, 2.0, DEFAULT_STEPS)
    assert system.record == [("Feedthrough", v) for v in (
        "Float64_continuous_output", "Float64_discrete_output", "Int32_output",
        "Boolean_output", "String_output", "Enumeration_output")]


FT = REFERENCE / "fmi2" / "Feedthrough.fmu"


@pytest.mark.parametrize("args, words", [
    (["nosuch.fmu"], "  FMU: no such FMU file: "),
    ([FT, "--set", "Float64_fixed_paramter=1"],
     "  --set Float64_fixed_paramter: Feedthrough has no variable 'Float64_fixed_paramter' "
     "(did you mean Float64_fixed_parameter"),
    ([FT, "--stop", "1.05", "--step", "0.1"],
     "  --step: the step 0.1 does not divide the horizon"),
    ([FT, "--input", "{tmp}/t.csv"], "the first column must be 'time' [s], found 't'"),
    ([FT, "--input", "{tmp}/dec.csv"],
     "dec.csv line 3: time 0.0 is before the row above (1.0): times must not decrease"),
    ([FT, "--input", "{tmp}/unknown.csv"],
     "unknown.csv: column(s) 'Float64_continuous_inptu' match no input of Feedthrough "
     "(did you mean Float64_continuous_input, Float64_discrete_input?) (its inputs: "
     "Float64_continuous_input, Float64_discrete_input, Int32_input, Boolean_input, "),
])
def test_errors_name_their_option(tmp_path, capsys, args, words):
    (tmp_path / "t.csv").write_text("t,Float64_continuous_input\n0,1\n")
    (tmp_path / "dec.csv").write_text("time,Float64_continuous_input\n1,1\n0,2\n")
    (tmp_path / "unknown.csv").write_text("time,Float64_continuous_inptu\n0,1\n")
    args = [str(a).format(tmp=tmp_path) for a in args]
    code, out, err = gyrobot(capsys, "simulate", *args, "--out", tmp_path / "r.csv")
    assert code == 2 and out == ""
    assert words in err, err
    assert not (tmp_path / "r.csv").exists()


def test_run_of_an_fmu_points_to_simulate(capsys):
    code, _, err = gyrobot(capsys, "run", FT)
    assert code == 2
    assert err == (f"error: {FT} is an FMU, not a system or experiment file: run it with "
                   f"'gyrobot simulate {FT}' (--set, --stop, --input ...)\n")


def test_the_reference_table_of_fmi3_integer_types_runs(capsys, tmp_path):
    """Feedthrough_in.csv drives every FMI 3.0 Int8 ... UInt64 input (each type's minimum,
    then its maximum): the CSV written holds the extremes exactly (the comparison with
    fmpy at every row is tests/cosim/test_types.py)."""
    code, _, err = gyrobot(capsys, "simulate", REFERENCE / "fmi3" / "Feedthrough.fmu",
                           "--input", FIXTURES / "Feedthrough_in.csv", "--out",
                           tmp_path / "r.csv")
    assert code == 0, err
    ours = pd.read_csv(tmp_path / "r.csv", dtype=str)
    table = pd.read_csv(FIXTURES / "Feedthrough_in.csv", dtype=str)
    for column in table.columns[1:]:
        out = ours[f"Feedthrough.{column.replace('_input', '_output')}"]
        assert out.iloc[-1] == table[column].iloc[-1], column
        assert out.iloc[0] == table[column].iloc[0], column


def test_its_int32_column_as_fmpy(tmp_path):
    """The one column of Feedthrough_in.csv the master transfers (Int32, the int32 range's
    ends), held, against fmpy."""
    table = pd.read_csv(FIXTURES / "Feedthrough_in.csv")[["time", "Int32_input"]]
    table.to_csv(tmp_path / "int32.csv", index=False)
    fmu = REFERENCE / "fmi3" / "Feedthrough.fmu"
    ours = run_system(single_fmu_system(str(fmu), stop=2.0, step=0.25,
                                        signals=tmp_path / "int32.csv")).dataframe
    md = fmpy.read_model_description(str(fmu))
    ref = fmpy.simulate_fmu(str(fmu), stop_time=2.0, output_interval=0.25,
                            input=fmpy_input(table, md, hold=False))
    assert ours["Feedthrough.Int32_output"].tolist() == ref["Int32_output"].tolist()
    assert ours["Feedthrough.Int32_output"].tolist() == [-2**31] * 5 + [2**31 - 1] * 4
