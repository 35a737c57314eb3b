"""An experiment's summary and paper comparison as tables: terminal / Markdown text,
and the files ``summary.csv``, ``summary.parquet``, ``summary.md``, ``comparison.md``
(and ``comparison.csv``), all written atomically (:func:`orchestrator.writers.atomic_file`).
"""

from __future__ import annotations

import io
import math
import numbers
from pathlib import Path

import pandas as pd

from orchestrator.results.metrics import METRICS
from orchestrator.results.writers import atomic_file

#: the metrics of the compact table (printed, and in summary.md); all-NaN columns dropped
KEY_METRICS = ("energy_sum", "energy_integral", "torque_energy_sum", "torque_energy_integral",
               "rms_position_error", "max_position_error", "peak_v", "peak_omega",
               "singular_steps")
COMPARISON_COLUMNS = ["case", "metric", "paper", "gyrobot", "ratio"]


def _cell(value, floatfmt: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        v = float(value)
        return str(int(v)) if v.is_integer() and abs(v) < 1e15 else format(v, floatfmt)
    return str(value).replace("|", "\\|").replace("\n", " ")


def markdown_table(df: pd.DataFrame, floatfmt: str = ".6g") -> str:
    """``df`` as a Markdown (GitHub) table with aligned columns, numbers right-aligned
    and formatted with ``floatfmt``, NaN as an empty cell."""
    header = [str(c) for c in df.columns]
    rows = [[_cell(v, floatfmt) for v in row] for row in df.itertuples(index=False)]
    numeric = [pd.api.types.is_numeric_dtype(df[c]) for c in df.columns]
    widths = [max([len(h), 3] + [len(r[j]) for r in rows]) for j, h in enumerate(header)]

    def line(cells):
        return "| " + " | ".join(c.rjust(w) if num else c.ljust(w)
                                 for c, w, num in zip(cells, widths, numeric, strict=True)) + " |"

    rule = "|" + "|".join(("-" * (w + 1) + ":") if num else ("-" * (w + 2))
                          for w, num in zip(widths, numeric, strict=True)) + "|"
    return "\n".join([line(header), rule] + [line(r) for r in rows])


def parameter_columns(summary: pd.DataFrame) -> list[str]:
    """The summary's override columns (between ``name`` and the metrics)."""
    fixed = {"case", "name", "status", "message", "wall_time_s", *METRICS}
    return [c for c in summary.columns if c not in fixed]


def compact(summary: pd.DataFrame) -> pd.DataFrame:
    """The key columns: case, the overridden parameters, :data:`KEY_METRICS` (those not
    all NaN), status."""
    cols = ["case", *parameter_columns(summary)]
    cols += [m for m in KEY_METRICS if m in summary and summary[m].notna().any()]
    return summary[cols + ["status"]]


def comparison(cases, summary: pd.DataFrame) -> pd.DataFrame:
    """One row per (case, published metric): case id, metric, the paper's value,
    gyrobot's, and the ratio gyrobot / paper (NaN when the paper's value is 0)."""
    by_id = summary.set_index("case")
    rows = []
    for case in cases:
        for metric, paper in (case.paper or {}).items():
            ours = float(by_id.at[case.id, metric]) if case.id in by_id.index else math.nan
            ratio = ours / paper if paper else math.nan
            rows.append((case.id, metric, float(paper), ours, ratio))
    return pd.DataFrame(rows, columns=COMPARISON_COLUMNS)


def summary_markdown(summary: pd.DataFrame, title: str, description: str = "") -> str:
    """summary.md: a title, the description, the compact table, the failed cases'
    messages."""
    parts = [f"# {title}", ""]
    if description:
        parts += [description.strip(), ""]
    parts += [markdown_table(compact(summary)), ""]
    failed = summary[summary["status"] != "ok"]
    if len(failed):
        parts += ["Failed cases:", ""]
        parts += [f"- `{r.case}`: {r.message}" for r in failed.itertuples(index=False)]
        parts.append("")
    parts.append("All columns (every metric, units in `orchestrator.results.metrics`): "
                 "summary.csv, summary.parquet.")
    return "\n".join(parts) + "\n"


def comparison_markdown(table: pd.DataFrame, title: str) -> str:
    return (f"# {title}: comparison with the paper\n\nratio = gyrobot / paper\n\n"
            + markdown_table(table) + "\n")


def _arrow_safe(df: pd.DataFrame) -> pd.DataFrame:
    """Object columns mixing strings with numbers become strings (Parquet needs one type)."""
    df = df.copy()
    for c in df.columns:
        if df[c].dtype == object:
            kinds = {type(v) for v in df[c] if v is not None
                     and not (isinstance(v, float) and math.isnan(v))}
            if str in kinds and len(kinds) > 1:
                df[c] = [None if v is None else str(v) for v in df[c]]
    return df


def write_summary(out_dir, summary: pd.DataFrame, table: pd.DataFrame | None, title: str,
                  description: str = "") -> list[Path]:
    """Write summary.csv / .parquet / .md and, when ``table`` has rows, comparison.md and
    comparison.csv into ``out_dir``; returns the paths written."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    out = Path(out_dir)
    paths = [out / "summary.csv", out / "summary.parquet", out / "summary.md"]
    with atomic_file(paths[0], "w") as f:
        summary.to_csv(f, index=False, float_format="%.17g")
    buf = io.BytesIO()
    pq.write_table(pa.Table.from_pandas(_arrow_safe(summary), preserve_index=False), buf)
    with atomic_file(paths[1], "wb") as f:
        f.write(buf.getvalue())
    with atomic_file(paths[2], "w") as f:
        f.write(summary_markdown(summary, title, description))
    if table is not None and len(table):
        paths += [out / "comparison.md", out / "comparison.csv"]
        with atomic_file(paths[3], "w") as f:
            f.write(comparison_markdown(table, title))
        with atomic_file(paths[4], "w") as f:
            table.to_csv(f, index=False, float_format="%.17g")
    return paths
