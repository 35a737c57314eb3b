"""orchestrator.results.varplot and ``gyrobot plot``: units from a result's metadata (in
the form the writers give them: the metadata's ``units`` and each Parquet field's
``unit``), one panel per unit, wildcards and near names, the panel cap, envelopes that
keep every extreme, runs overlaid, and the output file rules."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from orchestrator.cli.main import main
from orchestrator.results import varplot
from orchestrator.results.result_files import PLOT_SOFTWARE, read_run, written_by_plot
from orchestrator.results.varplot import (
    MAX_LINES,
    MAX_PANELS,
    UNKNOWN_UNIT,
    panel_plan,
    plot_variables,
    select_variables,
)


def _frame(n=50):
    t = np.linspace(0.0, 1.0, n)
    return pd.DataFrame({"time": t, "robot.x": np.cos(t), "robot.y": np.sin(t),
                         "controller.v_cmd": 1 + t, "controller.omega_cmd": -t,
                         "gyroscope.theta": np.sin(3 * t)})


def _write_parquet(path, df, units, field_units=None):
    """A result as the writers give it: metadata JSON under ``gyrobot`` with ``units``,
    and each field's ``unit`` metadata."""
    fields = [pa.field(c, pa.float64(), metadata={b"unit": (field_units or units)
                                                  .get(c, "").encode()}) for c in df]
    table = pa.Table.from_pandas(df, schema=pa.schema(fields), preserve_index=False)
    meta = {b"gyrobot": json.dumps({"status": "ok", "units": units}).encode()}
    pq.write_table(table.replace_schema_metadata(meta), path)
    return path


UNITS = {"time": "s", "robot.x": "m", "robot.y": "m", "controller.v_cmd": "m/s",
         "controller.omega_cmd": "rad/s", "gyroscope.theta": ""}


@pytest.fixture
def grab(monkeypatch):
    """The figure plot_variables draws (it is still written)."""
    figs = []
    real = varplot.panel_figure

    def spy(*args, **kwargs):
        fig, axes = real(*args, **kwargs)
        figs.append(fig)
        return fig, axes

    monkeypatch.setattr(varplot, "panel_figure", spy)
    return figs


def test_units_from_the_metadata_and_the_parquet_fields(tmp_path):
    units = {"robot.x": "m"}
    path = _write_parquet(tmp_path / "r.parquet", _frame(), units,
                          field_units={"robot.x": "ignored", "robot.y": "m"})
    df, meta, got = read_run(path)
    assert got == {"robot.x": "m", "robot.y": "m"}  # the metadata first, fields fill in
    assert meta["status"] == "ok" and list(df.columns) == list(_frame().columns)


def test_csv_units_come_from_the_sidecar(tmp_path):
    _frame().to_csv(tmp_path / "r.csv", index=False)
    (tmp_path / "r.meta.json").write_text(json.dumps({"units": {"robot.x": "m"}}))
    assert read_run(tmp_path / "r.csv")[2] == {"robot.x": "m"}
    (tmp_path / "r.meta.json").unlink()
    assert read_run(tmp_path / "r.csv")[1:] == ({}, {})  # a third-party CSV


def test_one_panel_per_unit_labelled_with_it(grab, tmp_path):
    out = plot_variables({"run": _frame()}, None, UNITS, tmp_path / "p.png")
    assert out == tmp_path / "p.png" and written_by_plot(out)
    axes = grab[0].axes
    assert [ax.get_ylabel() for ax in axes] == ["[m]", "[m/s]", "[rad/s]", UNKNOWN_UNIT]
    assert [ln.get_label() for ln in axes[0].get_lines()] == ["robot.x", "robot.y"]
    assert axes[-1].get_xlabel() == "t [s]"


def test_a_result_without_units_plots_in_one_unknown_panel(grab, tmp_path):
    plot_variables({"run": _frame()}, ["robot.*", "controller.v_cmd"], {}, tmp_path / "p.svg")
    (ax,) = grab[0].axes
    assert ax.get_ylabel() == UNKNOWN_UNIT
    assert [ln.get_label() for ln in ax.get_lines()] == ["robot.x", "robot.y",
                                                         "controller.v_cmd"]
    assert PLOT_SOFTWARE in (tmp_path / "p.svg").read_text()


def test_wildcards_and_unknown_names_with_near_names():
    cols = list(_frame().columns)
    assert select_variables(cols, ["controller.*_cmd", "robot.x"]) == [
        "controller.v_cmd", "controller.omega_cmd", "robot.x"]
    assert select_variables(cols) == cols[1:]
    with pytest.raises(ValueError, match=r"'robot\.xx': no such recorded variable \(did you "
                                         r"mean robot\.x.*'gyro\.\*': no such"):
        select_variables(cols, ["robot.xx", "gyro.*"])


def test_hundreds_of_variables_are_capped_and_the_rest_named():
    names = [f"m.v{i}" for i in range(300)]
    panels, dropped = panel_plan(names, {})
    assert len(panels) == MAX_PANELS
    assert sum(len(vs) for _, vs in panels) == MAX_PANELS * MAX_LINES
    assert dropped == names[MAX_PANELS * MAX_LINES:]
    panels, _ = panel_plan(names[:10], {}, n_runs=3)  # several runs: 4 styles per panel
    assert [len(vs) for _, vs in panels] == [4, 4, 2]


def test_a_long_run_is_drawn_as_an_envelope_that_keeps_every_extreme(grab, tmp_path):
    n = 200_001
    t = np.linspace(0.0, 100.0, n)
    y = np.sin(t)
    y[123_457] = 2.7e3
    y[7] = -50.0
    plot_variables({"run": pd.DataFrame({"time": t, "a.y": y})}, None, {"a.y": "m"},
                   tmp_path / "p.png")
    (line,) = grab[0].axes[0].get_lines()
    assert len(line.get_ydata()) < 5000
    assert line.get_ydata().max() == 2.7e3 and line.get_ydata().min() == -50.0
    assert "clipped: max 2.7e+03, min -50 m" in grab[0].axes[0].texts[0].get_text()


def test_runs_are_overlaid_one_colour_each(grab, tmp_path):
    runs = {"a": _frame(), "b": _frame().assign(**{"robot.x": 2.0})}
    plot_variables(runs, ["robot.x", "robot.y"], UNITS, tmp_path / "p.png")
    lines = grab[0].axes[0].get_lines()
    assert [(ln.get_color(), ln.get_linestyle()) for ln in lines] == [
        ("C0", "-"), ("C0", "--"), ("C1", "-"), ("C1", "--")]
    np.testing.assert_array_equal(lines[2].get_ydata(), 2.0)


def test_bad_suffix_and_no_run(tmp_path):
    with pytest.raises(ValueError, match=r"\.png or \.svg"):
        plot_variables({"r": _frame()}, None, {}, tmp_path / "p.pdf")
    with pytest.raises(ValueError, match="no run"):
        plot_variables({}, None, {}, tmp_path / "p.png")


# -- gyrobot plot ----------------------------------------------------------------------------
def test_cli_plot_a_run_default_output_and_overwrite_rules(tmp_path, capsys):
    result = _write_parquet(tmp_path / "run.parquet", _frame(), UNITS)
    assert main(["plot", str(result), "robot.*"]) == 0
    out = tmp_path / "run_plot.png"
    assert out.is_file() and written_by_plot(out)
    assert main(["plot", str(result)]) == 0  # its own file: replaced
    foreign = tmp_path / "mine.png"
    foreign.write_bytes(b"\x89PNG not gyrobot's")
    assert main(["plot", str(result), "--out", str(foreign)]) == 2
    assert "was not written by gyrobot plot" in capsys.readouterr().err
    assert foreign.read_bytes() == b"\x89PNG not gyrobot's"
    assert main(["plot", str(result), "--out", str(foreign), "--overwrite"]) == 0
    assert written_by_plot(foreign)
    assert main(["plot", str(result), "robot.q"]) == 2
    assert "'robot.q': no such recorded variable (did you mean robot.y, robot.x?)" in \
        capsys.readouterr().err


def test_cli_plot_an_experiment_folder_and_its_cases(tmp_path, capsys):
    (tmp_path / "exp" / "cases").mkdir(parents=True)
    for name in ("fl_circle", "fl_sine"):
        _write_parquet(tmp_path / "exp" / "cases" / f"{name}.parquet", _frame(), UNITS)
    assert main(["plot", str(tmp_path / "exp"), "--case", "fl_sine", "--out",
                 str(tmp_path / "f.svg")]) == 0
    assert "of 1 run(s)" in capsys.readouterr().out
    assert main(["plot", str(tmp_path / "exp"), "--case", "fl_cirle"]) == 2
    err = capsys.readouterr().err
    assert "'fl_cirle': no such case (did you mean fl_circle" in err
    assert "cases in" in err and "fl_sine" in err
    assert main(["plot", str(tmp_path / "nothing")]) == 2
