"""Time series of any recorded variables of one or more runs (``gyrobot plot``).

:func:`plot_variables` draws one panel per unit (the variables of a unit share it; a
panel holds at most :data:`MAX_LINES` variables, several panels of a unit follow each
other), all panels on one time axis, each y axis labelled with its unit; variables
without a unit share a panel labelled :data:`UNKNOWN_UNIT`. Several runs (the cases of an
experiment) are overlaid: one colour per run, one line style per variable, a legend of
each. At most :data:`MAX_PANELS` panels are drawn; what is left out is named in a note
on the figure (and by :func:`panel_plan`, for a caller to print). Long runs are drawn
as min/max envelopes (two points per pixel column, every extreme kept); the axis range
is robust (:func:`orchestrator.results.figure.robust_limits`), and where a run records
the controller's counter of regularised steps, those samples do not set it.
"""

from __future__ import annotations

import fnmatch
from pathlib import Path

import numpy as np

from orchestrator.results import plot_data as pd_
from orchestrator.results.figure import (
    DPI,
    clip_note,
    envelope,
    panel_figure,
    robust_limits,
    ticks,
)
from orchestrator.results.result_files import PLOT_MARK_KEY, PLOT_SOFTWARE
from orchestrator.system.builtin import suggest

#: the most panels in one figure
MAX_PANELS = 8
#: the most variables in one panel with one run (with several: one per line style)
MAX_LINES = 6
#: the line styles of the variables of a panel when several runs are overlaid
STYLES = ("-", "--", ":", "-.")
#: the label of the panel of the variables without a unit
UNKNOWN_UNIT = "(unit unknown)"
#: the most runs named in the legend (the others are drawn, and counted)
MAX_LEGEND_RUNS = 12
#: the suffixes plot_variables writes
FORMATS = (".png", ".svg")


def select_variables(columns, patterns=None) -> list[str]:
    """The variables named by ``patterns`` among a record's columns.

    Parameters
    ----------
    columns : iterable of str
        The recorded columns (``time`` is never selected).
    patterns : sequence of str, optional
        Column names or shell wildcards (``robot.*``, ``controller.v_?``); default:
        every column but ``time``.

    Returns
    -------
    list of str
        The columns, in the order of the patterns (a wildcard's matches in the record's
        order), each once.

    Raises
    ------
    ValueError
        One message for every pattern that names no column, with the near names.
    """
    columns = [c for c in columns if c != "time"]
    if not patterns:
        return columns
    out, problems = [], []
    for p in patterns:
        hits = [c for c in columns if fnmatch.fnmatchcase(c, p)] if any(
            ch in p for ch in "*?[") else [p] if p in columns else []
        if not hits:
            problems.append(f"{p!r}: no such recorded variable{suggest(p, columns)}")
        out += [h for h in hits if h not in out]
    if problems:
        raise ValueError("; ".join(problems) + f" ({len(columns)} recorded: "
                         f"{', '.join(columns[:6])}{', ...' if len(columns) > 6 else ''})")
    return out


def panel_plan(variables, units: dict, n_runs: int = 1) -> tuple[list, list[str]]:
    """Which variables go to which panel.

    Parameters
    ----------
    variables : sequence of str
        The variables to draw, in order.
    units : dict of str to str
        Column -> unit ("" or missing: :data:`UNKNOWN_UNIT`).
    n_runs : int, optional
        The runs overlaid: with more than one, a panel holds at most ``len(STYLES)``
        variables (one line style each), otherwise :data:`MAX_LINES`.

    Returns
    -------
    panels : list of (str, list of str)
        ``(unit label, variables)`` per panel, at most :data:`MAX_PANELS`: the units in
        the order of their first variable, the unknown unit last.
    dropped : list of str
        The variables left out (beyond :data:`MAX_PANELS` panels).
    """
    per_panel = MAX_LINES if n_runs <= 1 else len(STYLES)
    groups: dict[str, list[str]] = {}
    for v in variables:
        groups.setdefault(units.get(v) or UNKNOWN_UNIT, []).append(v)
    if UNKNOWN_UNIT in groups:
        groups[UNKNOWN_UNIT] = groups.pop(UNKNOWN_UNIT)
    panels = [(u, vs[i:i + per_panel]) for u, vs in groups.items()
              for i in range(0, len(vs), per_panel)]
    dropped = [v for _, vs in panels[MAX_PANELS:] for v in vs]
    return panels[:MAX_PANELS], dropped


def _numeric(df, column):
    """A column as floats (booleans 0/1), or None when it is not numeric."""
    s = df[column]
    if s.dtype == object or str(s.dtype).startswith(("string", "category")):
        return None
    return s.to_numpy(float, na_value=np.nan)


def _colours(n: int) -> list:
    if n <= 10:
        return [f"C{i}" for i in range(n)]
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    return [cmap(i / (n - 1)) for i in range(n)]


def _draw_panel(ax, runs, names, colours, unit_label) -> tuple[list, list]:
    """One panel; returns ``(values drawn, regular masks)`` for its limits."""
    values, regular = [], []
    single = len(runs) == 1
    labelled = set()
    for k, df in enumerate(runs.values()):
        t = df["time"].to_numpy(float)
        mask = pd_.singular_mask(df)
        for j, v in enumerate(names):
            y = _numeric(df, v) if v in df else None
            if y is None:
                continue
            style = {"color": f"C{j % 10}", "ls": "-"} if single else \
                {"color": colours[k], "ls": STYLES[j % len(STYLES)]}
            ax.plot(*envelope(ax, t, y), lw=0.9, label=None if v in labelled else v, **style)
            labelled.add(v)
            values.append(y)
            regular.append(~mask if mask is not None else np.ones(len(y), bool))
        if single and mask is not None and mask.any():
            ax.vlines(t[mask], 0, 1, transform=ax.get_xaxis_transform(), color="C3",
                      lw=0.8, alpha=0.45, label="singular step")
    ax.set_ylabel(unit_label if unit_label == UNKNOWN_UNIT else f"[{unit_label}]",
                  fontsize=8)
    return values, regular


def _legend_runs(fig, runs, colours) -> None:
    from matplotlib.lines import Line2D

    labels = list(runs)[:MAX_LEGEND_RUNS]
    handles = [Line2D([], [], color=c, lw=1.5) for c in colours[:len(labels)]]
    if len(runs) > MAX_LEGEND_RUNS:
        labels.append(f"... {len(runs) - MAX_LEGEND_RUNS} more")
        handles.append(Line2D([], [], color="none"))
    fig.legend(handles, labels, loc="upper right", fontsize=7, frameon=False,
               title="runs (colour)", title_fontsize=7, bbox_to_anchor=(1.0, 1.0))


def plot_variables(runs, variables, units, path, title: str | None = None) -> Path:
    """Draw recorded variables against time, one panel per unit, runs overlaid.

    Parameters
    ----------
    runs : dict of str to pandas.DataFrame
        Label (case id, file name) -> record with a ``time`` column [s]; at least one.
    variables : list of str or None
        Column names or wildcards (:func:`select_variables`) over the columns of all
        runs; None: every column but ``time``.
    units : dict of str to str
        Column -> unit ("" or missing: drawn in the :data:`UNKNOWN_UNIT` panel).
    path : str or os.PathLike
        The file written: ``.png`` or ``.svg`` (its folder must exist); its metadata
        carries :data:`orchestrator.results.result_files.PLOT_SOFTWARE`.
    title : str, optional
        The figure's title (default: the variables' count and the runs).

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    ValueError
        No run, an unknown variable (with near names), no numeric variable to draw, or
        another suffix.
    """
    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise ValueError(f"{path}: the plot is written as .png or .svg (by the suffix)")
    if not runs:
        raise ValueError("no run to plot")
    columns = list(dict.fromkeys(c for df in runs.values() for c in df.columns))
    names = select_variables(columns, variables)
    numeric = [v for v in names if any(v in df and _numeric(df, v) is not None
                                       for df in runs.values())]
    skipped = [v for v in names if v not in numeric]
    if not numeric:
        raise ValueError(f"no numeric variable to plot among {', '.join(names[:6]) or 'none'}")
    panels, dropped = panel_plan(numeric, units, len(runs))
    right = 2.3 if len(runs) == 1 else 2.6
    fig, axes = panel_figure(len(panels), 1, (6.2, 1.55), sharex=True, left=0.9,
                             right=right, top=0.45, hspace=0.3,
                             bottom=0.5 + 0.18 * bool(dropped or skipped))
    colours = _colours(len(runs))
    for ax, (unit_label, group) in zip(axes, panels, strict=True):
        values, regular = _draw_panel(ax, runs, group, colours, unit_label)
        lo, hi = robust_limits(values, regular)
        ax.set_ylim(lo, hi)
        note = clip_note(values, lo, hi, "" if unit_label == UNKNOWN_UNIT else unit_label)
        if note:
            ax.text(0.01, 0.97, note, transform=ax.transAxes, fontsize=6.5, va="top",
                    color="0.25", bbox={"fc": "white", "ec": "none", "alpha": 0.8, "pad": 1})
        ticks(ax)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False,
                  title=None if len(runs) == 1 else "variable (style)", title_fontsize=7)
    axes[-1].set_xlabel("t [s]", fontsize=8)
    if len(runs) > 1:
        _legend_runs(fig, runs, colours)
    left_out = [f"{len(dropped)} variable(s) beyond {MAX_PANELS} panels: "
                f"{', '.join(dropped[:5])}{', ...' if len(dropped) > 5 else ''}"] * bool(dropped)
    left_out += [f"not numeric: {', '.join(skipped[:5])}"] * bool(skipped)
    if left_out:
        fig.text(0.01, 0.01, "not drawn: " + "; ".join(left_out), fontsize=7, color="0.3")
    fig.suptitle(title or f"{len(numeric)} variable(s) of {len(runs)} run(s): "
                 f"{', '.join(list(runs)[:3])}{', ...' if len(runs) > 3 else ''}",
                 x=0.01, ha="left", y=0.995, va="top", fontsize=10)
    fig.savefig(path, dpi=DPI, metadata={PLOT_MARK_KEY[path.suffix.lower()]: PLOT_SOFTWARE})
    return path


__all__ = ["FORMATS", "MAX_LINES", "MAX_PANELS", "STYLES", "UNKNOWN_UNIT", "panel_plan",
           "plot_variables", "select_variables"]
