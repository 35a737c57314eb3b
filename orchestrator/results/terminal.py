"""An experiment's summary, comparison and aggregates as text that fits a terminal of
:data:`WIDTH` columns (``gyrobot run EXPERIMENT.yaml``). The full tables are summary.md
and comparison.md (:mod:`orchestrator.results.summary`); these are their compact views:
short headers with units, values to :data:`DIGITS` significant digits, only the
parameters that differ between cases, and as many columns as fit (the others named).
"""

from __future__ import annotations

import functools
import math
import numbers
import textwrap

#: the widest line printed
WIDTH = 100
#: significant digits of the printed numbers
DIGITS = 4
#: a float of at least DIGITS integer digits and below this is printed rounded to an
#: integer (as wide as its 4-digit exponent form, and not less exact)
INTEGRAL_BELOW = 1e6
#: significant digits of the paper's published values (printed as published)
PAPER_DIGITS = 8
#: the widest case id / group printed (a longer one is cut, ending in "...")
MAX_LABEL = 34

#: a metric's short header (its unit is added from UNITS when short, else in the legend)
SHORT = {"energy_sum": "E_sum", "energy_integral": "E_int", "torque_energy_sum": "tauE_sum",
         "torque_energy_integral": "tauE_int", "rms_position_error": "rms_err",
         "max_position_error": "max_err", "peak_v": "peak_v", "peak_omega": "peak_w",
         "singular_steps": "singular"}
#: the metrics of the terminal table, most essential first (those that fit are shown)
ESSENTIAL = ("energy_sum", "energy_integral", "torque_energy_integral",
             "rms_position_error", "max_position_error", "singular_steps", "peak_v",
             "peak_omega", "torque_energy_sum")
#: a unit at most this long goes into the header, a longer one into the legend
MAX_HEADER_UNIT = 6


def number(value, digits: int = DIGITS) -> str:
    """A value as a table cell: :data:`DIGITS` significant digits, integers as they are.

    Parameters
    ----------
    value : object
        A number, a string, None or NaN.
    digits : int, optional
        Significant digits of a float.

    Returns
    -------
    str
        ``""`` for None/NaN; ``str`` of an integer or a bool; ``format(v, ".4g")`` of a
        float, except an integral float below 1e15 (as an integer) and one from
        ``10**(digits-1)`` to :data:`INTEGRAL_BELOW` (rounded to an integer: ``20002``,
        not ``2e+04``); other values as text.
    """
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, (bool, numbers.Integral)):
        return str(value)
    if isinstance(value, numbers.Real):
        v = float(value)
        if v.is_integer() and abs(v) < 1e15:
            return str(int(v))
        if 10 ** (digits - 1) <= abs(v) < INTEGRAL_BELOW:  # 20002.4 -> 20002, not 2e+04
            return f"{v:.0f}"
        return format(v, f".{digits}g")
    return str(value)


def _label(text: str) -> str:
    text = str(text)
    return text if len(text) <= MAX_LABEL else text[:MAX_LABEL - 3] + "..."


def header(metric: str) -> str:
    """A metric's short header, with its unit when that is short.

    Parameters
    ----------
    metric : str
        A metric's name.

    Returns
    -------
    str
        E.g. ``rms_err [m]``, ``E_sum`` (a long unit is in :func:`legend`).
    """
    from orchestrator.results.metrics import UNITS  # numpy and msgspec: not for --help

    unit = UNITS.get(metric, "")
    short = SHORT.get(metric, metric)
    return f"{short} [{unit}]" if unit and len(unit) <= MAX_HEADER_UNIT else short


def legend(metrics) -> list[str]:
    """What the short headers stand for, with the units, wrapped to :data:`WIDTH`.

    Parameters
    ----------
    metrics : iterable of str
        The metrics shown.

    Returns
    -------
    list of str
        ``E_sum = energy_sum [(m/s)^2+(rad/s)^2 summed per sample]; ...``, wrapped.
    """
    from orchestrator.results.metrics import UNITS

    items = [f"{SHORT.get(m, m)} = {m}" + (f" [{UNITS[m]}]" if UNITS.get(m) else "")
             for m in metrics if m in SHORT]
    return textwrap.wrap("; ".join(items), WIDTH) if items else []


def _param_header(key: str, keys: list[str]) -> str:
    short = key.rsplit(".", 1)[-1]
    return short if sum(k.rsplit(".", 1)[-1] == short for k in keys) == 1 else key


def text_table(columns: list[tuple[str, list[str], bool]]) -> list[str]:
    """Aligned text columns, two spaces apart, a rule under the header.

    Parameters
    ----------
    columns : list of (header, cells, numeric)
        Each column; numeric ones are right-aligned.

    Returns
    -------
    list of str
        The header, the rule and one line per row, trailing spaces stripped.
    """
    widths = [max([len(h), *map(len, cells)]) for h, cells, _ in columns]
    n = len(columns[0][1]) if columns else 0

    def line(cells):
        return "  ".join(c.rjust(w) if num else c.ljust(w)
                         for c, w, (_, _, num) in zip(cells, widths, columns, strict=True))

    out = [line([h for h, _, _ in columns]), "  ".join("-" * w for w in widths)]
    out += [line([col[1][i] for col in columns]) for i in range(n)]
    return [x.rstrip() for x in out]


def _fit(candidates: list, first: list) -> tuple[list, list]:
    """Columns of ``candidates`` (by priority) that fit :data:`WIDTH` beside ``first``."""
    used = sum(max([len(h), *map(len, c)]) for h, c, _ in first) + 2 * (len(first) - 1)
    shown, dropped = [], []
    for col in candidates:
        w = max([len(col[0]), *map(len, col[1])]) + 2
        if used + w <= WIDTH:
            shown.append(col)
            used += w
        else:
            dropped.append(col)
    return shown, dropped


def summary_lines(summary, units: dict | None = None) -> list[str]:
    """The terminal view of an experiment's summary.

    Parameters
    ----------
    summary : pandas.DataFrame
        An experiment's summary (one row per case).
    units : dict, optional
        Column -> unit (the summary's metadata ``units``): a parameter's header gets
        its unit, e.g. ``m [kg]``.

    Returns
    -------
    list of str
        A table no wider than :data:`WIDTH`: the case, the parameters that differ
        between cases (short names), the :data:`ESSENTIAL` metrics that are not all NaN
        (short headers, units), the status; the columns that do not fit are named in
        a line under it (kept first: the parameter with the most distinct values, then
        the metrics, then the other parameters); then the :func:`legend`.
    """
    import pandas as pd

    from orchestrator.results.summary import parameter_columns

    distinct = {p: summary[p].map(repr).nunique() for p in parameter_columns(summary)
                if p != "sample"}  # the sample's index is in the case id
    params = [p for p in distinct if distinct[p] > 1]
    top = sorted(params, key=lambda p: -distinct[p])[:1]  # the most varied: kept first
    metrics = [m for m in ESSENTIAL if m in summary and summary[m].notna().any()]
    case = ("case", [_label(c) for c in summary["case"]], False)
    status = ("status", [str(s) for s in summary["status"]], False)
    mcols = [(header(m), [number(v) for v in summary[m]], True) for m in metrics]
    units = units or {}
    pcols = [(_param_header(p, params) + (f" [{units[p]}]" if units.get(p) else ""),
              [number(v) for v in summary[p]],
              pd.api.types.is_numeric_dtype(summary[p])) for p in params]
    first = [c for p, c in zip(params, pcols, strict=True) if p in top]
    shown, dropped = _fit(first + mcols + [c for c in pcols if c not in first],
                          [case, status])
    ordered = [case] + [c for c in pcols if c in shown] + [c for c in mcols if c in shown]
    lines = text_table(ordered + [status])
    if dropped:
        lines += textwrap.wrap("not shown here: " + ", ".join(c[0] for c in dropped)
                               + " (summary.md has every column)", WIDTH)
    return lines + legend([m for m, c in zip(metrics, mcols, strict=True) if c in shown])


def comparison_lines(table) -> list[str]:
    """The terminal view of the comparison with the paper.

    Parameters
    ----------
    table : pandas.DataFrame
        The comparison (:func:`orchestrator.results.summary.comparison`).

    Returns
    -------
    list of str
        case, metric (short name), paper (as published, up to :data:`PAPER_DIGITS`
        digits), gyrobot and ratio = gyrobot / paper (:data:`DIGITS` significant
        digits); no wider than :data:`WIDTH`.
    """
    return text_table([
        ("case", [_label(c) for c in table["case"]], False),
        ("metric", [SHORT.get(m, m) for m in table["metric"]], False),
        ("paper", [number(v, PAPER_DIGITS) for v in table["paper"]], True),
        ("gyrobot", [number(v) for v in table["gyrobot"]], True),
        ("ratio", [number(v) for v in table["ratio"]], True)])


def aggregate_lines(summary) -> list[str]:
    """The terminal view of :func:`orchestrator.results.summary.aggregate`.

    Parameters
    ----------
    summary : pandas.DataFrame
        An experiment's summary.

    Returns
    -------
    list of str
        group, metric (short header with unit), n, median, 5 % and 95 % of the ok cases;
        no wider than :data:`WIDTH`.
    """
    from orchestrator.results.summary import KEY_METRICS, aggregate

    agg = aggregate(summary, [m for m in ESSENTIAL if m in KEY_METRICS and m in summary
                              and summary[m].notna().any()])
    return text_table([
        ("group", [_label(g) for g in agg["group"]], False),
        ("metric", [header(m) for m in agg["metric"]], False),
        ("n", [str(n) for n in agg["n"]], True),
        ("median", [number(v) for v in agg["median"]], True),
        ("5 %", [number(v) for v in agg["p5"]], True),
        ("95 %", [number(v) for v in agg["p95"]], True)])


def wrap(text: str, prefix: str = "") -> list[str]:
    """A message wrapped to :data:`WIDTH`, continuation lines indented.

    Parameters
    ----------
    text : str
        The message.
    prefix : str, optional
        Put before its first line (e.g. ``"warning: "``).

    Returns
    -------
    list of str
        The lines; a word longer than the width (a long path) is kept whole.
    """
    return textwrap.wrap(prefix + text, WIDTH, subsequent_indent="  ",
                         break_long_words=False, break_on_hyphens=False) or [prefix]


def progress_bar(**options):
    """A tqdm progress bar (``tqdm(**options)``) without tqdm's monitor thread: tqdm starts
    that thread with its first bar, even a disabled one, and keeps it for the life of the
    process, while gyrobot forks its supervised children and its pool's workers from this
    process (a fork from a process running another thread may inherit a lock that thread
    holds; :func:`orchestrator.sweep.executors.ProcessExecutor.warm_up` forks only from
    one thread). The monitor only adjusts ``miniters`` for slow iterations, which these
    bars, updated by hand, do not use."""
    return _bar_class()(**options)


@functools.cache
def _bar_class():
    """tqdm's bar class without its monitor thread (imported on first use)."""
    from tqdm import tqdm

    class Bar(tqdm):
        monitor_interval = 0  # tqdm's switch for its monitor thread

    return Bar


__all__ = ["DIGITS", "WIDTH", "aggregate_lines", "comparison_lines", "header", "legend",
           "number", "progress_bar", "summary_lines", "text_table", "wrap"]
