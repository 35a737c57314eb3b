"""Plots of an experiment's result (matplotlib, Agg canvas: no display needed).

:data:`PLOTS` maps the names an experiment lists under ``plots:`` to functions
``f(result, folder) -> [paths]``; each draws from an
:class:`orchestrator.sweep.experiment.ExperimentResult` (its ``summary``, ``runs`` and
``experiment``) and writes ``<folder>/<name>.png`` (``sweep`` and ``montecarlo`` an
``.svg`` too; :data:`TIME_FORMATS`). Every axis is labelled
with its unit (the run's metadata ``units``, else the components' model descriptions).

- ``path``: per case, the path followed (robot.x, robot.y) [m], thin, under the
  reference (reference.x_r, reference.y_r), dashed, on top; both start points marked,
  equal aspect; the singular steps marked on the robot's path -- the left panels of the
  paper's Figs 5-7;
- ``controls``: per case, the control signals against time, linear axes: the
  ``metrics.velocity`` pair (v, w) with the reference's feed-forward v_r, omega_r dashed,
  and, when given, the ``metrics.torque`` pair;
- ``gyroscope``: the chaotic gyroscope's theta [rad] and theta' [rad/s] against time and
  its phase portrait, from the first run that recorded them (the paper's Fig 1 a, b);
- ``sync``: for the chaos-synchronised laws, the synchronisation residual of each
  synchronised output, e - alpha times the gyroscope signal (fl_chaos: e_y - alpha
  theta_g, e_theta - alpha theta_g'; torque_fl_chaos: e_x - alpha theta_g, e_theta -
  alpha theta_g'; the world-frame laws dfl_chaos, torque_dfl_chaos: (x_r - x) - alpha
  theta_g, (y_r - y) - alpha theta_g', labelled "world frame"), in the output's unit;
- ``table1``, ``sweep``, ``montecarlo``: from the summary,
  :mod:`orchestrator.results.plots_summary`.

On the time plots the singular steps (the samples where the controller's counter of
regularised steps, ``metrics.singular``, goes up) are marked (red lines, their count in
the panel's title) and do not set the axis range: the range comes from the regular
samples, robustly (:func:`orchestrator.results.figure.robust_limits`: a start transient
or a singular kick far above the rest is clipped, and a note in the panel says how far
it goes); an axis spans at least 10 % of its signal's magnitude, so a constant reads as
a flat line. Long series are drawn as a min/max envelope of two points per pixel column
(every extreme kept; the stored results are never thinned). The layout is fixed
(margins in inches), which keeps a figure's drawing to a fraction of a second.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from fmus.controller.controller_model import DEFAULTS as CONTROLLER_DEFAULTS
from orchestrator.results import plot_data as pd_
from orchestrator.results.figure import (
    MAX_POINTS,
    clip_note,
    decimate,
    envelope,
    grid_shape,
    panel_figure,
    robust_limits,
    save_figure,
    ticks,
    title,
)
from orchestrator.results.plots_summary import (
    MC_METRICS,
    plot_montecarlo,
    plot_sweep,
    plot_table1,
)

#: the laws synchronised with the gyroscope in the robot frame: law -> first synchronised
#: output (the second is controller.e_theta)
SYNC_LAWS = {"fl_chaos": "controller.e_y", "torque_fl_chaos": "controller.e_x"}
#: the laws whose world-frame error (x_r - x, y_r - y) is synchronised (derivations.md 3e,
#: 3f): each channel as (reference column, robot column)
WORLD_SYNC_LAWS = ("dfl_chaos", "torque_dfl_chaos")
WORLD_CHANNELS = (("reference.x_r", "robot.x"), ("reference.y_r", "robot.y"))

#: the reference's feed-forward of each velocity command (drawn dashed beside it)
FEED_FORWARD = ("reference.v_r", "reference.omega_r")

#: the formats of the time plots (path, controls, gyroscope, sync): PNG alone; an SVG of
#: thousands of samples per line costs about half as much again as the PNG (the sweep and
#: Monte Carlo plots, a few hundred marks each, keep theirs)
TIME_FORMATS = ("png",)

#: the controls plot's grid (``figure.panel_figure``: a panel's size [in], shared time
#: axis, margins [in])
CONTROLS_LAYOUT = {"panel": (3.3, 1.55), "sharex": True, "top": 0.65, "hspace": 0.4,
                   "wspace": 0.7, "left": 0.75}

#: how the singular steps are drawn
SINGULAR_STYLE = {"color": "C3", "lw": 0.8, "alpha": 0.45}


# -- shared pieces -------------------------------------------------------------------------
def _mark_singular(ax, t, mask) -> None:
    """Vertical lines at the singular samples' times (one collection)."""
    if mask is not None and mask.any():
        ax.vlines(t[mask], 0, 1, transform=ax.get_xaxis_transform(), **SINGULAR_STYLE)


def _note(ax, text: str) -> None:
    if text:
        ax.text(0.01, 0.97, text, transform=ax.transAxes, fontsize=6.5, va="top",
                ha="left", color="0.25",
                bbox={"fc": "white", "ec": "none", "alpha": 0.8, "pad": 1})


def _singular_title(df, spec) -> tuple[np.ndarray | None, str]:
    """``(mask, " (N singular steps)" or "")`` of a run."""
    column = getattr(spec, "singular", None) or pd_.SINGULAR_COLUMN
    mask = pd_.singular_mask(df, column)
    if mask is None or not mask.any():
        return mask, ""
    count = int(np.nan_to_num(df[column].to_numpy(float, na_value=np.nan))[-1])
    return mask, f", {count} singular step{'s' * (count != 1)}"


def _power(lo: float, hi: float) -> int:
    """The power of ten an axis of limits ``lo, hi`` is drawn in: 0 unless its values
    are below 1e-2 or above 1e4 (then the axis label carries the factor)."""
    big = max(abs(lo), abs(hi))
    return int(np.floor(np.log10(big))) if big and not 1e-2 <= big < 1e4 else 0


def _time_panel(ax, t, series, mask, unit: str, extra: str = "") -> str:
    """Draw ``series`` [(y, style dict)] against ``t`` with robust limits (the first
    series without its singular samples, and the others whole, set the range); the note
    says what is clipped, then ``extra``. Returns the unit of the axis: ``unit``, or
    ``"1e-7 m"`` when the values are drawn in a power of ten of it."""
    values = [y for y, _ in series]
    regular = [~mask if mask is not None else np.ones(len(t), bool)] + \
              [np.ones(len(t), bool)] * (len(series) - 1)
    lo, hi = robust_limits(values, regular)
    k = _power(lo, hi)
    for y, style in series:
        ax.plot(*envelope(ax, t, y / 10.0 ** k), **style)
    _mark_singular(ax, t, mask)
    ax.set_ylim(lo / 10.0 ** k, hi / 10.0 ** k)
    _note(ax, "\n".join(n for n in (clip_note(values, lo, hi, unit, t), extra) if n))
    ticks(ax)
    ax.grid(alpha=0.3)
    return f"1e{k} {unit}".rstrip() if k else unit


def _legend(fig, handles: dict) -> None:
    """One legend for the figure, top right, from ``label -> style``."""
    from matplotlib.lines import Line2D

    lines = [Line2D([], [], **style) for style in handles.values()]
    fig.legend(lines, list(handles), loc="upper right", fontsize=7, ncol=len(lines),
               frameon=False, bbox_to_anchor=(1.0, 1.0))


def _laws(result, cases) -> str:
    return ", ".join(dict.fromkeys(pd_.law(result, c) for c in cases))


# -- the plots -----------------------------------------------------------------------------
#: a path panel shows the reference's box widened by this fraction of its larger side on
#: each side; the robot's excursions beyond it are clipped (and the note says how far)
PATH_MARGIN = 0.5


def _path_limits(xs, ys, regular, aspect: float):
    """Robust x and y limits of a path panel (the first series, the reference, bounds the
    frame to :data:`PATH_MARGIN`), widened to the panel's ``aspect`` (w / h) so that
    equal scales fill it."""
    (x0, x1), (y0, y1) = robust_limits(xs, regular), robust_limits(ys, regular)
    if len(xs) > 1:
        rx, ry = xs[0], ys[0]
        pad = PATH_MARGIN * max(np.ptp(rx), np.ptp(ry), 1e-3)
        x0, x1 = max(x0, rx.min() - pad), min(x1, rx.max() + pad)
        y0, y1 = max(y0, ry.min() - pad), min(y1, ry.max() + pad)
    dx, dy = x1 - x0, y1 - y0
    if dx / dy < aspect:
        cx, dx = 0.5 * (x0 + x1), dy * aspect
        x0, x1 = cx - dx / 2, cx + dx / 2
    else:
        cy, dy = 0.5 * (y0 + y1), dx / aspect
        y0, y1 = cy - dy / 2, cy + dy / 2
    return (x0, x1), (y0, y1)


def plot_path(result, folder) -> list[Path]:
    """Draw the robot's path against the reference, one panel per case (x, y in m).

    Parameters
    ----------
    result : ExperimentResult
        The experiment's result (see the module docstring for what each plot reads).
    folder : str or os.PathLike
        Where ``path.png`` is written (created if needed).

    Returns
    -------
    list of pathlib.Path
        The PNG; empty, and nothing written, when no case recorded a row.
    """
    spec = result.experiment.metrics
    pos = getattr(spec, "position", None) or ("robot.x", "robot.y")
    ref = getattr(spec, "reference", None) or ("reference.x_r", "reference.y_r")
    cases = pd_.cases(result)
    if not cases:
        return []
    nr, nc = grid_shape(len(cases))
    panel = (3.6, 3.2)
    fig, axes = panel_figure(nr, nc, panel, top=0.75, wspace=0.7, hspace=0.75)
    styles = {"reference": {"color": "k", "ls": "--", "lw": 1.3, "zorder": 3},
              "robot": {"color": "C0", "lw": 0.8, "alpha": 0.85, "zorder": 2},
              "robot start": {"color": "C0", "marker": "o", "ls": "", "ms": 5, "zorder": 4},
              "reference start": {"color": "k", "marker": "s", "ls": "", "ms": 6,
                                  "mfc": "none", "zorder": 4},
              "singular step": {"color": "C3", "marker": "x", "ls": "", "ms": 5,
                                "zorder": 5}}
    for ax, case in zip(axes, cases, strict=False):
        df = result.runs[case.id].dataframe
        mask, count = _singular_title(df, spec)
        xs, ys, regular = [], [], []
        if all(c in df for c in ref):
            rx, ry = df[ref[0]].to_numpy(float), df[ref[1]].to_numpy(float)
            ax.plot(rx, ry, **styles["reference"])
            ax.plot(rx[:1], ry[:1], **styles["reference start"])
            xs, ys, regular = [rx], [ry], [np.ones(len(rx), bool)]
        if all(c in df for c in pos):
            x, y = df[pos[0]].to_numpy(float), df[pos[1]].to_numpy(float)
            ax.plot(x, y, **styles["robot"])
            ax.plot(x[:1], y[:1], **styles["robot start"])
            if mask is not None and mask.any():
                ax.plot(x[mask], y[mask], **styles["singular step"])
            xs, ys = [*xs, x], [*ys, y]
            regular.append(~mask if mask is not None else np.ones(len(x), bool))
        if xs:
            (x0, x1), (y0, y1) = _path_limits(xs, ys, regular, panel[0] / panel[1])
            ax.set_xlim(x0, x1)
            ax.set_ylim(y0, y1)
            notes = [f"{a} {n.removeprefix('clipped: ')}" for a, n in
                     (("x", clip_note(xs, x0, x1, "m")), ("y", clip_note(ys, y0, y1, "m")))
                     if n]
            _note(ax, "robot clipped: " + "; ".join(notes) if notes else "")
        ax.set_aspect("equal", adjustable="datalim")
        ticks(ax)
        title(ax, f"{case.id}{pd_.status_note(result, case)}{count}", fontsize=8)
        ax.set_xlabel(f"x{pd_.bracket(pd_.unit(result, case, pos[0]))}", fontsize=8)
        ax.set_ylabel(f"y{pd_.bracket(pd_.unit(result, case, pos[1]))}", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    for ax in axes[len(cases):]:
        ax.set_visible(False)
    _legend(fig, styles)
    fig.suptitle(f"{result.experiment.name}: path followed against the reference "
                 f"(law {_laws(result, cases)})", x=0.01, ha="left", y=0.995, va="top",
                 fontsize=10)
    return save_figure(fig, folder, "path", TIME_FORMATS)


def _control_pairs(spec) -> list[tuple[str, str | None]]:
    """``[(column, feed-forward column or None)]`` of the controls plot."""
    pairs = []
    vel = getattr(spec, "velocity", None) or ("controller.v_cmd", "controller.omega_cmd")
    pairs += list(zip(vel, FEED_FORWARD, strict=True))
    torque = getattr(spec, "torque", None)
    if torque:
        pairs += [(torque[0], None), (torque[1], None)]
    return pairs


def plot_controls(result, folder) -> list[Path]:
    """Draw the control signals against time, one row of panels per case.

    The velocity pair of the metrics (``controller.v_cmd``, ``controller.omega_cmd`` when
    none is given) with the reference's feed-forward (``reference.v_r``,
    ``reference.omega_r``) dashed, and the torque pair when given; linear axes.

    Parameters
    ----------
    result : ExperimentResult
        The experiment's result (see the module docstring for what each plot reads).
    folder : str or os.PathLike
        Where ``controls.png`` is written (created if needed).

    Returns
    -------
    list of pathlib.Path
        The PNG; empty, and nothing written, when no case recorded a row.
    """
    spec = result.experiment.metrics
    pairs = _control_pairs(spec)
    cases = pd_.cases(result)
    if not cases:
        return []
    fig, axes = panel_figure(len(cases), len(pairs), **CONTROLS_LAYOUT)
    signal = {"color": "C0", "lw": 0.9}
    ff = {"color": "k", "ls": "--", "lw": 0.9}
    for i, case in enumerate(cases):
        df = result.runs[case.id].dataframe
        t = df["time"].to_numpy(float)
        mask, count = _singular_title(df, spec)
        for j, (col, ref) in enumerate(pairs):
            ax = axes[i * len(pairs) + j]
            u = pd_.unit(result, case, col)
            series = []
            if col in df:
                series.append((df[col].to_numpy(float), signal))
            if series and ref is not None and ref in df:
                series.append((df[ref].to_numpy(float), ff))
            if series:
                u = _time_panel(ax, t, series, mask, u)
            name = col.split(".")[-1]
            title(ax, f"{case.id}{pd_.status_note(result, case)}: {name}"
                         + (count if j == 0 else ""), fontsize=8)
            ax.set_ylabel(f"{name}{pd_.bracket(u)}", fontsize=8)
            ax.tick_params(labelsize=7)
            if i == len(cases) - 1:
                ax.set_xlabel("t [s]", fontsize=8)
    handles = {"recorded signal": signal, "feed-forward v_r, omega_r (reference)": ff,
               "singular step": {"color": "C3", "lw": 0.8, "alpha": 0.45}}
    _legend(fig, handles)
    fig.suptitle(f"{result.experiment.name}: control signals (law {_laws(result, cases)})",
                 x=0.01, ha="left", y=0.995, va="top", fontsize=10)
    return save_figure(fig, folder, "controls", TIME_FORMATS)


def plot_gyroscope(result, folder) -> list[Path]:
    """Draw the gyroscope's theta [rad], theta' [rad/s] against t and its phase portrait.

    Parameters
    ----------
    result : ExperimentResult
        The experiment's result (see the module docstring for what each plot reads).
    folder : str or os.PathLike
        Where ``gyroscope.png`` is written (created if needed).

    Returns
    -------
    list of pathlib.Path
        The PNG; empty, and nothing written, when no run recorded both.
    """
    for case in pd_.cases(result):
        df = result.runs[case.id].dataframe
        if "gyroscope.theta" in df and "gyroscope.theta_dot" in df:
            break
    else:
        return []
    t = df["time"].to_numpy(float)
    th, om = df["gyroscope.theta"].to_numpy(float), df["gyroscope.theta_dot"].to_numpy(float)
    u_th = pd_.bracket(pd_.unit(result, case, "gyroscope.theta"))
    u_om = pd_.bracket(pd_.unit(result, case, "gyroscope.theta_dot"))
    fig, axes = panel_figure(1, 3, (3.3, 2.6), top=0.6, wspace=0.75)
    for ax, y, label, color in ((axes[0], th, f"theta{u_th}", "C0"),
                                (axes[1], om, f"theta'{u_om}", "C1")):
        ax.plot(*envelope(ax, t, y), color=color, lw=0.8)
        ax.set_xlabel("t [s]", fontsize=8)
        ax.set_ylabel(label, fontsize=8)
    title(axes[0], "(a) x1 = theta against time", fontsize=8)
    title(axes[1], "(a) x2 = theta' against time", fontsize=8)
    axes[2].plot(th, om, "C2", lw=0.4)
    axes[2].set_xlabel(f"theta{u_th}", fontsize=8)
    axes[2].set_ylabel(f"theta'{u_om}", fontsize=8)
    title(axes[2], "(b) phase portrait", fontsize=8)
    for ax in axes:
        ticks(ax)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    f = pd_.param(result, case, "gyroscope", "f", 35.5)
    fig.suptitle(f"chaotic gyroscope (eq 2, f = {f}), recorded in case {case.id}, "
                 f"t = {t[0]:g}..{t[-1]:g} s", x=0.01, ha="left", fontsize=10)
    return save_figure(fig, folder, "gyroscope", TIME_FORMATS)


def _sync_channels(law, df):
    """The two synchronised errors of a case: [(name, values or None, unit column), ...],
    robot frame (:data:`SYNC_LAWS`) or world frame (:data:`WORLD_SYNC_LAWS`); None when a
    column is not recorded."""
    if law in SYNC_LAWS:
        return [(col.split(".")[-1], df[col].to_numpy(float) if col in df else None, col)
                for col in (SYNC_LAWS[law], "controller.e_theta")]
    out = []
    for ref, pos in WORLD_CHANNELS:
        e = f"({ref.split('.')[-1]} - {pos.split('.')[-1]})"
        have = ref in df and pos in df
        out.append((e, (df[ref].to_numpy(float) - df[pos].to_numpy(float)) if have else None,
                    ref))
    return out


def plot_sync(result, folder) -> list[Path]:
    """Draw the chaos laws' synchronisation residuals e - alpha x gyroscope signal (the
    robot-frame errors of :data:`SYNC_LAWS`, the world-frame errors of
    :data:`WORLD_SYNC_LAWS`).

    Parameters
    ----------
    result : ExperimentResult
        The experiment's result (see the module docstring for what each plot reads).
    folder : str or os.PathLike
        Where ``sync.png`` is written (created if needed).

    Returns
    -------
    list of pathlib.Path
        The PNG; empty, and nothing written, when no case with rows runs a
        law of :data:`SYNC_LAWS` or :data:`WORLD_SYNC_LAWS`.
    """
    cases = [c for c in pd_.cases(result)
             if pd_.law(result, c) in SYNC_LAWS or pd_.law(result, c) in WORLD_SYNC_LAWS]
    if not cases:
        return []
    spec = result.experiment.metrics
    fig, axes = panel_figure(len(cases), 2, (4.0, 1.6), sharex=True, top=0.65, hspace=0.5,
                             wspace=0.8, left=0.9)
    style = {"color": "C0", "lw": 0.9}
    for i, case in enumerate(cases):
        df = result.runs[case.id].dataframe
        t = df["time"].to_numpy(float)
        alpha = float(pd_.param(result, case, "controller", "alpha",
                                CONTROLLER_DEFAULTS["alpha"]))
        mask, count = _singular_title(df, spec)
        law = pd_.law(result, case)
        frame = "world frame, " if law in WORLD_SYNC_LAWS else ""
        channels = _sync_channels(law, df)
        for j, ((e, y, col), gyro) in enumerate(zip(channels, ("gyroscope.theta",
                                                               "gyroscope.theta_dot"),
                                                    strict=True)):
            ax = axes[2 * i + j]
            g = gyro.split(".")[-1].replace("theta_dot", "theta'")
            u = pd_.unit(result, case, col)
            name = f"{e} - alpha {g.replace('theta', 'theta_g')}"
            if y is not None and gyro in df:
                r = y - alpha * df[gyro].to_numpy(float)
                rel = np.nanmax(np.abs(r[len(r) // 2:])) / max(np.nanmax(np.abs(y)), 1e-300)
                u = _time_panel(ax, t, [(r, style)], mask, u,
                                f"t > {t[len(t) // 2]:.3g} s: max |residual| / max |{e}| = "
                                f"{rel:.1e}")
            title(ax, f"{case.id}{pd_.status_note(result, case)}: {name} "
                         f"({frame}alpha = {alpha:g}){count if j == 0 else ''}", fontsize=8)
            ax.set_ylabel(f"residual{pd_.bracket(u)}", fontsize=8)
            ax.tick_params(labelsize=7)
            if i == len(cases) - 1:
                ax.set_xlabel("t [s]", fontsize=8)
    _legend(fig, {"e - alpha x gyroscope": style, "singular step": SINGULAR_STYLE})
    fig.suptitle(f"{result.experiment.name}: synchronisation residual of each synchronised "
                 f"output (0 = synchronised)", x=0.01, ha="left", y=0.995, va="top",
                 fontsize=10)
    return save_figure(fig, folder, "sync", TIME_FORMATS)


PLOTS: dict[str, Callable[[object, Path], list[Path]]] = {
    "path": plot_path,
    "controls": plot_controls,
    "gyroscope": plot_gyroscope,
    "sync": plot_sync,
    "table1": plot_table1,
    "sweep": plot_sweep,
    "montecarlo": plot_montecarlo,
}

__all__ = ["CONTROLS_LAYOUT", "FEED_FORWARD", "MAX_POINTS", "MC_METRICS", "PLOTS",
           "SYNC_LAWS", "TIME_FORMATS", "WORLD_SYNC_LAWS", "decimate", "plot_controls",
           "plot_gyroscope", "plot_montecarlo", "plot_path", "plot_sweep", "plot_sync",
           "plot_table1"]
