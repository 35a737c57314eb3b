"""orchestrator.results.summary: tables as exact text, ratios, and the files written."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from orchestrator.results.summary import (
    AGGREGATE_COLUMNS,
    COMPARISON_COLUMNS,
    aggregate,
    compact,
    comparison,
    comparison_markdown,
    group_column,
    markdown_table,
    parameter_columns,
    summary_markdown,
    summary_units,
    write_summary,
)


def test_markdown_table_exact_text():
    df = pd.DataFrame({"case": ["a", "b|c"], "x": [1.5, math.nan], "n": [3, 10]})
    assert markdown_table(df) == "\n".join([
        "| case |   x |   n |",
        "|------|----:|----:|",
        "| a    | 1.5 |   3 |",
        "| b\\|c |     |  10 |",
    ])


def test_markdown_cells():
    df = pd.DataFrame({"v": [2.0, 3.14159265, 1e20, -0.5], "s": ["x\ny", None, "", "z"],
                       "b": [True, False, True, False]})
    lines = markdown_table(df, floatfmt=".3g").splitlines()
    # 2.0 is written as an integer, 1e20 is too large for that; a newline becomes a space
    assert [line.split("|")[1].strip() for line in lines[2:]] == ["2", "3.14", "1e+20", "-0.5"]
    assert [line.split("|")[2].strip() for line in lines[2:]] == ["x y", "", "", "z"]
    assert [line.split("|")[3].strip() for line in lines[2:]] == ["True", "False", "True",
                                                                  "False"]


def _summary():
    return pd.DataFrame({
        "case": ["fl", "chaos"], "name": ["fl", "chaos"], "controller.alpha": [0.1, 0.2],
        "energy_sum": [12.5, 3.0], "energy_integral": [1.25, 0.5],
        "rms_position_error": [math.nan, math.nan], "n_samples": [11, 11],
        "status": ["ok", "failed"], "message": ["", "controller: doStep at t=1 s"],
        "wall_time_s": [0.25, 0.5],
    })


def test_parameter_columns_and_compact():
    s = _summary()
    assert parameter_columns(s) == ["controller.alpha"]
    # rms_position_error is all NaN: dropped; n_samples is not a key metric
    assert list(compact(s).columns) == ["case", "controller.alpha", "energy_sum",
                                        "energy_integral", "status"]


def test_comparison_ratios():
    cases = [SimpleNamespace(id="fl", paper={"energy_sum": 10.0, "energy_integral": 0.0}),
             SimpleNamespace(id="gone", paper={"energy_sum": 4.0}),
             SimpleNamespace(id="chaos", paper=None)]
    table = comparison(cases, _summary())
    assert list(table.columns) == COMPARISON_COLUMNS
    assert table.iloc[0].tolist() == ["fl", "energy_sum", 10.0, 12.5, 1.25]
    assert table.iloc[1, :4].tolist() == ["fl", "energy_integral", 0.0, 1.25]
    assert math.isnan(table.iloc[1]["ratio"])  # the paper's 0: no ratio
    assert table.iloc[2]["case"] == "gone"
    assert math.isnan(table.iloc[2]["gyrobot"]) and math.isnan(table.iloc[2]["ratio"])
    assert len(table) == 3  # a case without published values adds no row


def test_summary_markdown_exact_text():
    text = summary_markdown(_summary(), "Demo", "  two laws\n", notes=["Run at: 1 s.",
                                                                       "Warning: w."])
    # the aggregates: over the ok case fl alone (one group: no name repeats, no law column)
    assert text == "\n".join([
        "# Demo",
        "",
        "two laws",
        "",
        "Run at: 1 s.",
        "",
        "Warning: w.",
        "",
        "| case  | controller.alpha | energy_sum | energy_integral | status |",
        "|-------|-----------------:|-----------:|----------------:|--------|",
        "| fl    |              0.1 |       12.5 |            1.25 | ok     |",
        "| chaos |              0.2 |          3 |             0.5 | failed |",
        "",
        "Failed cases:",
        "",
        "- `chaos`: controller: doStep at t=1 s",
        "",
        "Aggregates over the ok cases: median and 5-95 % range (numpy.percentile):",
        "",
        "| group | metric          |   n | median |   p5 |  p95 |",
        "|-------|-----------------|----:|-------:|-----:|-----:|",
        "| all   | energy_sum      |   1 |   12.5 | 12.5 | 12.5 |",
        "| all   | energy_integral |   1 |   1.25 | 1.25 | 1.25 |",
        "",
        "All columns (every metric; units in the metadata of summary.parquet): summary.csv, "
        "summary.parquet.",
        "",
    ])


def test_comparison_markdown_exact_text():
    table = pd.DataFrame([("fl", "energy_sum", 10.0, 12.5, 1.25)], columns=COMPARISON_COLUMNS)
    assert comparison_markdown(table, "Demo") == "\n".join([
        "# Demo: comparison with the paper",
        "",
        "ratio = gyrobot / paper",
        "",
        "| case | metric     | paper | gyrobot | ratio |",
        "|------|------------|------:|--------:|------:|",
        "| fl   | energy_sum |    10 |    12.5 |  1.25 |",
        "",
    ])


def test_write_summary_files_read_back(tmp_path):
    s = _summary()
    s["energy_sum"] = [1 / 3, math.pi]  # full precision through the CSV
    s["controller.law"] = ["fl", 2]  # a mixed object column: strings in Parquet
    table = comparison([SimpleNamespace(id="fl", paper={"energy_sum": 0.25})], s)
    paths = write_summary(tmp_path / "out", s, table, "Demo")
    assert [p.name for p in paths] == ["summary.csv", "summary.parquet", "summary.md",
                                       "comparison.md", "comparison.csv"]
    back = pd.read_csv(paths[0])
    assert back["energy_sum"].tolist() == [1 / 3, math.pi]  # bit for bit
    assert back["n_samples"].dtype == np.int64
    assert back["message"].fillna("").tolist() == ["", "controller: doStep at t=1 s"]
    assert back["rms_position_error"].isna().all()
    pt = pq.read_table(paths[1])
    assert pt.column("controller.law").to_pylist() == ["fl", "2"]
    assert str(pt.schema.field("n_samples").type) == "int64"
    assert b"pandas" in pt.schema.metadata  # pandas' own metadata: the index is not stored
    df = pd.read_parquet(paths[1])
    assert list(df.columns) == list(s.columns)
    assert df["energy_sum"].tolist() == [1 / 3, math.pi]
    assert paths[2].read_text() == summary_markdown(s, "Demo")
    assert paths[3].read_text() == comparison_markdown(table, "Demo")
    cmp = pd.read_csv(paths[4])
    assert cmp.iloc[0].tolist() == ["fl", "energy_sum", 0.25, 1 / 3, (1 / 3) / 0.25]
    assert s["controller.law"].tolist() == ["fl", 2]  # the caller's frame is not changed


@pytest.mark.parametrize("table", [None, pd.DataFrame(columns=COMPARISON_COLUMNS)])
def test_no_comparison_files_without_rows(tmp_path, table):
    paths = write_summary(tmp_path, _summary(), table, "Demo")
    assert [p.name for p in paths] == ["summary.csv", "summary.parquet", "summary.md"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["summary.csv", "summary.md",
                                                          "summary.parquet"]


def _sweep_summary():
    rng = np.random.default_rng(5)
    n = 40
    return pd.DataFrame({
        "case": [f"c{i}" for i in range(n)], "name": ["a", "b"] * (n // 2),
        "energy_sum": rng.lognormal(size=n), "rms_position_error": rng.uniform(size=n),
        "status": ["ok"] * (n - 2) + ["failed"] * 2, "message": [""] * n,
        "wall_time_s": [0.1] * n})


def test_aggregate_against_numpy():
    s = _sweep_summary()
    s.loc[3, "energy_sum"] = math.nan  # a NaN is left out of n
    agg = aggregate(s)
    assert group_column(s) == "name"
    assert list(agg.columns) == AGGREGATE_COLUMNS
    assert agg[["group", "metric"]].values.tolist() == [
        ["a", "energy_sum"], ["a", "rms_position_error"],
        ["b", "energy_sum"], ["b", "rms_position_error"]]
    for row in agg.itertuples(index=False):
        x = s[(s["name"] == row.group) & (s["status"] == "ok")][row.metric].dropna()
        assert row.n == len(x)
        assert row.median == np.median(x)
        assert (row.p5, row.p95) == tuple(np.percentile(x, [5, 95]))
    assert agg.loc[0, "n"] == 19  # group a (even rows): 20 cases, the failed row 38 left out
    assert agg.loc[2, "n"] == 18  # group b: the failed row 39 and the NaN of row 3 left out


def test_group_column_falls_back_to_the_law():
    s = _summary()
    assert group_column(s) is None
    s["controller.law"] = ["fl", "fl_chaos"]
    assert group_column(s) == "controller.law"


def test_summary_units():
    units = summary_units(["case", "sample", "energy_sum", "simulation.step", "x.y"])
    assert units == {"case": "", "sample": "", "energy_sum":
                     "(m/s)^2+(rad/s)^2 summed per sample", "simulation.step": "s",
                     "x.y": ""}  # without a system: an FMU parameter has no unit


def test_summary_markdown_gives_the_units_of_its_columns():
    s = _summary()
    text = summary_markdown(s, "Demo", units={**summary_units(s.columns),
                                              "controller.alpha": "1"})
    assert "\nUnits: controller.alpha [1], energy_sum [(m/s)^2+(rad/s)^2 summed per " \
           "sample], energy_integral [m^2/s+rad^2/s].\n" in text
