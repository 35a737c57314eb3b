"""An experiment's summary and paper comparison as tables: terminal / Markdown text,
and the files ``summary.csv``, ``summary.parquet``, ``summary.md``, ``comparison.md``
(and ``comparison.csv``), all written atomically
(:func:`orchestrator.results.writers.atomic_file`).
"""

from __future__ import annotations

import io
import math
import numbers
from pathlib import Path

import pandas as pd

from orchestrator.results.metrics import METRICS, UNITS
from orchestrator.results.writers import arrow_table, atomic_file, metadata_json

#: the metrics of the compact table (printed, and in summary.md); all-NaN columns dropped
KEY_METRICS = ("energy_sum", "energy_integral", "torque_energy_sum", "torque_energy_integral",
               "rms_position_error", "max_position_error", "peak_v", "peak_omega",
               "singular_steps")
COMPARISON_COLUMNS = ["case", "metric", "paper", "gyrobot", "ratio"]
#: the columns of :func:`aggregate`
AGGREGATE_COLUMNS = ["group", "metric", "n", "median", "p5", "p95"]
#: the percentiles of the aggregate's range [%]
PERCENTILES = (5.0, 95.0)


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
    """A DataFrame as a GitHub Markdown table with aligned columns.

    Parameters
    ----------
    df : pandas.DataFrame
        The table; its index is not written.
    floatfmt : str, optional
        :func:`format` spec of the non-integral floats; a float with an integral value
        (below 1e15 in magnitude) is written as an integer.

    Returns
    -------
    str
        Header, rule and one line per row, no trailing newline. Numeric columns are
        right-aligned (rule ``---:``), others left-aligned; every column at least 3 wide.
        NaN and None are empty cells; ``|`` in text is escaped, a newline becomes a space.
    """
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
    """The summary's override columns (between ``name`` and the metrics).

    Parameters
    ----------
    summary : pandas.DataFrame
        An experiment's summary.

    Returns
    -------
    list of str
        Its columns that are neither ``case``, ``name``, ``status``, ``message``,
        ``wall_time_s`` nor a metric of :data:`~orchestrator.results.metrics.METRICS`,
        in the summary's order.
    """
    fixed = {"case", "name", "status", "message", "wall_time_s", *METRICS}
    return [c for c in summary.columns if c not in fixed]


def summary_units(columns, system=None) -> dict[str, str]:
    """The unit of each summary column.

    Parameters
    ----------
    columns : iterable of str
        The summary's columns (or a row's keys).
    system : ResolvedSystem, optional
        A case's system: the parameter columns get its variables' units
        (:func:`orchestrator.system.provenance.variable_unit`).

    Returns
    -------
    dict of str to str
        Column -> unit: a metric's from :data:`orchestrator.results.metrics.UNITS`, a
        parameter's from the model description (``s`` for the time grid), ``""`` for
        ``case``, ``name``, ``sample``, ``status``, ``message`` and a dimensionless
        parameter.
    """
    from orchestrator.system.provenance import variable_unit

    text = {"case", "name", "sample", "status", "message"}
    return {c: UNITS[c] if c in UNITS else "" if c in text else variable_unit(system, c)
            for c in columns}


def group_column(summary: pd.DataFrame) -> str | None:
    """The column a sweep's aggregates are grouped by.

    Parameters
    ----------
    summary : pandas.DataFrame
        An experiment's summary.

    Returns
    -------
    str or None
        ``name`` when some case name has several cases (a grid, Monte Carlo samples);
        else ``controller.law`` when it is a column with several values (each case a
        law and a setting, as in paper_table1); else None (one group).
    """
    if "name" in summary and summary["name"].duplicated().any():
        return "name"
    law = "controller.law"
    if law in summary and summary[law].nunique() > 1:
        return law
    return None


def aggregate(summary: pd.DataFrame, metrics=None) -> pd.DataFrame:
    """The median and the 5-95 % range of each metric per group, over the ok cases.

    Parameters
    ----------
    summary : pandas.DataFrame
        An experiment's summary.
    metrics : sequence of str, optional
        The metrics (default: the :data:`KEY_METRICS` present and not all NaN).

    Returns
    -------
    pandas.DataFrame
        Columns :data:`AGGREGATE_COLUMNS`, one row per group (:func:`group_column`, in
        order of appearance; ``all`` for one group) and metric: ``n`` the ok cases with
        a value, ``median`` (:func:`numpy.median`), ``p5`` and ``p95``
        (:func:`numpy.percentile`, linear) of their values; NaN where ``n`` is 0.
    """
    import numpy as np

    if metrics is None:
        metrics = [m for m in KEY_METRICS if m in summary and summary[m].notna().any()]
    ok = summary[summary["status"] == "ok"]
    by = group_column(summary)
    groups = list(dict.fromkeys(summary[by])) if by else ["all"]
    rows = []
    for g in groups:
        members = ok[ok[by] == g] if by else ok
        for m in metrics:
            x = members[m].to_numpy(float)
            x = x[~np.isnan(x)]
            lo, hi = np.percentile(x, PERCENTILES) if len(x) else (math.nan, math.nan)
            rows.append((str(g), m, len(x), float(np.median(x)) if len(x) else math.nan,
                         float(lo), float(hi)))
    return pd.DataFrame(rows, columns=AGGREGATE_COLUMNS)


def compact(summary: pd.DataFrame) -> pd.DataFrame:
    """The summary reduced to its key columns (printed, and the table of summary.md).

    Parameters
    ----------
    summary : pandas.DataFrame
        An experiment's summary.

    Returns
    -------
    pandas.DataFrame
        ``case``, the :func:`parameter_columns`, the :data:`KEY_METRICS` present and not
        all NaN, then ``status``.
    """
    cols = ["case", *parameter_columns(summary)]
    cols += [m for m in KEY_METRICS if m in summary and summary[m].notna().any()]
    return summary[cols + ["status"]]


def comparison(cases, summary: pd.DataFrame) -> pd.DataFrame:
    """The comparison with the paper: one row per case and published metric.

    Parameters
    ----------
    cases : iterable of Case
        The experiment's cases; each has an ``id`` and ``paper`` (metric -> published
        value, or None).
    summary : pandas.DataFrame
        The experiment's summary (a ``case`` column and the metrics).

    Returns
    -------
    pandas.DataFrame
        Columns :data:`COMPARISON_COLUMNS`: case id, metric, the paper's value, gyrobot's
        (NaN for a case not in the summary) and ``ratio`` = gyrobot / paper (NaN when the
        paper's value is 0). Empty when no case has published values.
    """
    by_id = summary.set_index("case")
    rows = []
    for case in cases:
        for metric, paper in (case.paper or {}).items():
            ours = float(by_id.at[case.id, metric]) if case.id in by_id.index else math.nan
            ratio = ours / paper if paper else math.nan
            rows.append((case.id, metric, float(paper), ours, ratio))
    return pd.DataFrame(rows, columns=COMPARISON_COLUMNS)


def summary_markdown(summary: pd.DataFrame, title: str, description: str = "",
                     notes=(), units: dict | None = None) -> str:
    """The text of summary.md.

    Parameters
    ----------
    summary : pandas.DataFrame
        An experiment's summary.
    title : str
        The heading (the experiment's name).
    description : str, optional
        A paragraph under the heading (stripped; none when empty).
    notes : sequence of str, optional
        Lines under the description (the subset, the time grid, the overrides, the
        warnings: :func:`orchestrator.sweep.notes.summary_notes`), one paragraph each.
    units : dict, optional
        Column -> unit (:func:`summary_units`): a line under the table gives the unit
        of each of its columns that has one.

    Returns
    -------
    str
        The heading, the description, the notes, the :func:`compact` table, its units,
        the failed cases with their messages, for more than one case the
        :func:`aggregate` table, and where every column is; ends with a newline.
    """
    parts = [f"# {title}", ""]
    if description:
        parts += [description.strip(), ""]
    if notes:
        parts += [line for n in notes for line in (n, "")]
    table = compact(summary)
    parts += [markdown_table(table), ""]
    known = [f"{c} [{units[c]}]" for c in table.columns if (units or {}).get(c)]
    if known:
        parts += ["Units: " + ", ".join(known) + ".", ""]
    failed = summary[summary["status"] != "ok"]
    if len(failed):
        parts += ["Failed cases:", ""]
        parts += [f"- `{r.case}`: {r.message}" for r in failed.itertuples(index=False)]
        parts.append("")
    if len(summary) > 1:
        by = group_column(summary)
        parts += [f"Aggregates over the ok cases{f' per {by}' if by else ''}: median and "
                  f"5-95 % range (numpy.percentile):", "",
                  markdown_table(aggregate(summary)), ""]
    parts.append("All columns (every metric; units in the metadata of summary.parquet): "
                 "summary.csv, summary.parquet.")
    return "\n".join(parts) + "\n"


def comparison_markdown(table: pd.DataFrame, title: str, notes=()) -> str:
    """The text of comparison.md.

    Parameters
    ----------
    table : pandas.DataFrame
        The table of :func:`comparison`.
    title : str
        The experiment's name, in the heading.
    notes : sequence of str, optional
        Lines under the heading (the time grid, and a warning when it is not the
        experiment's: :func:`orchestrator.sweep.notes.comparison_notes`).

    Returns
    -------
    str
        A heading, the notes, what the ratio is, and the table; ends with a newline.
    """
    head = "".join(f"{n}\n\n" for n in notes)
    return (f"# {title}: comparison with the paper\n\n{head}ratio = gyrobot / paper\n\n"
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
                  description: str = "", metadata: dict | None = None, notes=(),
                  comparison_notes=()) -> list[Path]:
    """Write an experiment's summary (and comparison) files, each atomically.

    Parameters
    ----------
    out_dir : str or os.PathLike
        The experiment's output folder (created if needed).
    summary : pandas.DataFrame
        The summary: summary.csv (floats with ``%.17g``, bit for bit), summary.parquet
        (an object column mixing text and numbers written as text) and summary.md
        (:func:`summary_markdown`).
    table : pandas.DataFrame or None
        The :func:`comparison` table: comparison.md and comparison.csv when it has rows.
    title : str
        The experiment's name, in the Markdown headings.
    description : str, optional
        The experiment's description, in summary.md.
    metadata : dict, optional
        summary.parquet's metadata (JSON under ``gyrobot``, its ``units`` as each
        column's field metadata ``unit``: :func:`orchestrator.results.writers.arrow_table`),
        also written as summary.meta.json beside summary.csv.
    notes, comparison_notes : sequence of str, optional
        The lines at the top of summary.md and of comparison.md.

    Returns
    -------
    list of pathlib.Path
        The files written: summary.csv, summary.parquet, summary.md, then comparison.md
        and comparison.csv if written (not summary.meta.json, as for a case's CSV).
    """
    import pyarrow.parquet as pq

    out = Path(out_dir)
    paths = [out / "summary.csv", out / "summary.parquet", out / "summary.md"]
    with atomic_file(paths[0], "w") as f:
        summary.to_csv(f, index=False, float_format="%.17g")
    if metadata is not None:  # the CSV's metadata beside it, as for a case's CSV
        with atomic_file(out / "summary.meta.json", "w") as f:
            f.write(metadata_json(metadata))
    buf = io.BytesIO()
    pq.write_table(arrow_table(_arrow_safe(summary), metadata), buf)
    with atomic_file(paths[1], "wb") as f:
        f.write(buf.getvalue())
    with atomic_file(paths[2], "w") as f:
        f.write(summary_markdown(summary, title, description, notes,
                                 (metadata or {}).get("units")))
    if table is not None and len(table):
        paths += [out / "comparison.md", out / "comparison.csv"]
        with atomic_file(paths[3], "w") as f:
            f.write(comparison_markdown(table, title, comparison_notes))
        with atomic_file(paths[4], "w") as f:
            table.to_csv(f, index=False, float_format="%.17g")
    return paths
