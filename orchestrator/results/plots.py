"""Plots of an experiment's result (matplotlib, Agg canvas: no display needed).

:data:`PLOTS` maps the names an experiment lists under ``plots:`` to functions
``f(result, folder) -> [paths]``; each draws from an
:class:`orchestrator.sweep.experiment.ExperimentResult` (its ``summary``, ``runs`` and
``experiment``) and writes ``<folder>/<name>.png`` and ``.svg``:

- ``path``: per case, the path followed (robot.x, robot.y) against the reference
  (reference.x_r, reference.y_r) [m] -- the left panels of the paper's Figs 5-7;
- ``controls``: per case, the control signals against time: the ``metrics.velocity`` pair
  (v [m/s], w [rad/s]) and, when given, the ``metrics.torque`` pair [N m]; symmetric-log
  y axis, since start transients are orders of magnitude above the steady state;
- ``gyroscope``: the chaotic gyroscope's theta [rad], theta' [rad/s] against time and
  its phase portrait, from the first run that recorded them (the paper's Fig 1 a, b);
- ``sync``: for the chaos-synchronised laws, the synchronised outputs against alpha times
  the gyroscope signal (fl_chaos: e_y vs alpha theta_g, e_theta vs alpha theta_g';
  torque_fl_chaos: e_x vs alpha theta_g, e_theta vs alpha theta_g');
- ``table1``: bar chart of the comparison table (paper vs gyrobot, one pair of bars per
  case and published metric), log scale;
- ``sweep``: energy_sum, energy_integral and max_position_error against the swept
  parameter, one line per law (per case name for a grid): the swept parameter is the
  experiment's single grid key, otherwise the numeric override that varies between
  cases, or (when only the robot's start pose varies) the recorded initial heading
  error |e_theta(t0)| [rad];
- ``montecarlo``: per law (case name), the distribution of the tracking error and energy
  metrics over the Monte Carlo samples (box plots), and each against the sampled
  parameter (from the summary alone: no time series is read).

Long time series are reduced to at most ``MAX_POINTS`` points per line by a min/max
envelope (every peak is kept; :func:`orchestrator.results.figure.decimate`) so that the
SVG files stay small.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from orchestrator.results.figure import MAX_POINTS, decimate, grid_shape, save_figure

#: the laws synchronised with the gyroscope: law -> first synchronised output
SYNC_LAWS = {"fl_chaos": "controller.e_y", "torque_fl_chaos": "controller.e_x"}


# -- helpers -------------------------------------------------------------------------------
def _cases(result) -> list:
    """The experiment's cases that have a run with at least one recorded row."""
    return [c for c in result.experiment.cases
            if c.id in result.runs and len(result.runs[c.id].dataframe)]


def _param(result, case, instance: str, name: str, default=None):
    """A case's parameter value: the resolved configuration in the run's metadata, then
    the overrides applied, then ``default``."""
    run = result.runs.get(case.id)
    try:
        params = run.metadata["config"]["components"][instance].get("parameters", {})
        if name in params:
            return params[name]
    except (AttributeError, KeyError, TypeError):
        pass
    return (getattr(case, "applied", None) or {}).get(f"{instance}.{name}", default)


def _law(result, case) -> str:
    return str(_param(result, case, "controller", "law", "fl"))


def _status_note(result, case) -> str:
    run = result.runs[case.id]
    return "" if run.ok else " (FAILED)"


# -- the plots -----------------------------------------------------------------------------
def plot_path(result, folder) -> list[Path]:
    """Draw the robot's path against the reference, one panel per case (x, y in m).

    Parameters
    ----------
    result : ExperimentResult
        The experiment's result (see the module docstring for what each plot reads).
    folder : str or os.PathLike
        Where ``path.png`` and ``path.svg`` are written (created if needed).

    Returns
    -------
    list of pathlib.Path
        The PNG and the SVG; empty, and nothing written, when no case recorded a row.
    """
    spec = result.experiment.metrics
    pos = getattr(spec, "position", None) or ("robot.x", "robot.y")
    ref = getattr(spec, "reference", None) or ("reference.x_r", "reference.y_r")
    cases = _cases(result)
    if not cases:
        return []
    nr, nc = grid_shape(len(cases))
    fig = Figure(figsize=(4.2 * nc, 3.8 * nr), layout="constrained")
    for i, case in enumerate(cases):
        ax = fig.add_subplot(nr, nc, i + 1)
        df = result.runs[case.id].dataframe
        if all(c in df for c in ref):
            ax.plot(df[ref[0]], df[ref[1]], "k--", lw=1.0, label="reference")
        if all(c in df for c in pos):
            ax.plot(df[pos[0]], df[pos[1]], "C0", lw=1.2, label="robot")
            ax.plot(df[pos[0]].iloc[0], df[pos[1]].iloc[0], "C3o", ms=4, label="start")
        ax.set_title(case.id + _status_note(result, case), fontsize=9)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        if i == 0:
            ax.legend(fontsize=7)
    fig.suptitle(f"{result.experiment.name}: path followed against the reference")
    return save_figure(fig, folder, "path")


def plot_controls(result, folder) -> list[Path]:
    """Draw the control signals against time, one row of panels per case.

    The velocity pair (v [m/s], w [rad/s]) and the torque pair [N m] of the metrics
    (``controller.v_cmd``, ``controller.omega_cmd`` when neither is given); symlog y.

    Parameters
    ----------
    result : ExperimentResult
        The experiment's result (see the module docstring for what each plot reads).
    folder : str or os.PathLike
        Where ``controls.png`` and ``controls.svg`` are written (created if needed).

    Returns
    -------
    list of pathlib.Path
        The PNG and the SVG; empty, and nothing written, when no case recorded a row.
    """
    spec = result.experiment.metrics
    pairs = []
    for key, units in (("velocity", ("[m/s]", "[rad/s]")), ("torque", ("[N m]", "[N m]"))):
        pair = getattr(spec, key, None)
        if pair:
            pairs += [(pair[0], units[0]), (pair[1], units[1])]
    if not pairs:
        pairs = [("controller.v_cmd", "[m/s]"), ("controller.omega_cmd", "[rad/s]")]
    cases = _cases(result)
    if not cases:
        return []
    fig = Figure(figsize=(3.6 * len(pairs), 2.3 * len(cases)), layout="constrained")
    for i, case in enumerate(cases):
        df = result.runs[case.id].dataframe
        t = df["time"].to_numpy(float)
        for j, (col, unit) in enumerate(pairs):
            ax = fig.add_subplot(len(cases), len(pairs), i * len(pairs) + j + 1)
            if col in df:
                ax.plot(*decimate(t, df[col].to_numpy(float)), "C0", lw=0.9)
                ax.set_yscale("symlog", linthresh=1.0)
            ax.set_title(f"{case.id}: {col.split('.')[-1]}", fontsize=8)
            ax.set_ylabel(f"{col.split('.')[-1]} {unit}", fontsize=8)
            ax.tick_params(labelsize=7)
            ax.grid(alpha=0.3)
            if i == len(cases) - 1:
                ax.set_xlabel("t [s]")
    fig.suptitle(f"{result.experiment.name}: control signals (symlog scale, linear within +-1)")
    return save_figure(fig, folder, "controls")


def plot_gyroscope(result, folder) -> list[Path]:
    """Draw the gyroscope's theta [rad], theta' [rad/s] against t and its phase portrait.

    Parameters
    ----------
    result : ExperimentResult
        The experiment's result (see the module docstring for what each plot reads).
    folder : str or os.PathLike
        Where ``gyroscope.png`` and ``gyroscope.svg`` are written (created if needed).

    Returns
    -------
    list of pathlib.Path
        The PNG and the SVG; empty, and nothing written, when no run recorded both.
    """
    for case in _cases(result):
        df = result.runs[case.id].dataframe
        if "gyroscope.theta" in df and "gyroscope.theta_dot" in df:
            break
    else:
        return []
    t = df["time"].to_numpy(float)
    th, om = df["gyroscope.theta"].to_numpy(float), df["gyroscope.theta_dot"].to_numpy(float)
    fig = Figure(figsize=(11, 3.8), layout="constrained")
    ax = fig.add_subplot(1, 2, 1)
    ax.plot(t, th, "C0", lw=0.8, label="theta [rad]")
    ax.plot(t, om, "C1", lw=0.8, label="theta' [rad/s]")
    ax.set_xlabel("t [s]")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax.set_title("(a) time series of x1 = theta, x2 = theta'")
    ax = fig.add_subplot(1, 2, 2)
    ax.plot(th, om, "C2", lw=0.5)
    ax.set_xlabel("theta [rad]")
    ax.set_ylabel("theta' [rad/s]")
    ax.grid(alpha=0.3)
    ax.set_title("(b) phase portrait")
    f = _param(result, case, "gyroscope", "f", 35.5)
    fig.suptitle(f"chaotic gyroscope (eq 2, f = {f}), recorded in case {case.id}, "
                 f"t = {t[0]:g}..{t[-1]:g} s")
    return save_figure(fig, folder, "gyroscope")


def plot_sync(result, folder) -> list[Path]:
    """Draw the chaos laws' synchronised outputs against alpha times the gyroscope's.

    Parameters
    ----------
    result : ExperimentResult
        The experiment's result (see the module docstring for what each plot reads).
    folder : str or os.PathLike
        Where ``sync.png`` and ``sync.svg`` are written (created if needed).

    Returns
    -------
    list of pathlib.Path
        The PNG and the SVG; empty, and nothing written, when no case with rows runs a
        law of :data:`SYNC_LAWS`.
    """
    cases = [c for c in _cases(result) if _law(result, c) in SYNC_LAWS]
    if not cases:
        return []
    fig = Figure(figsize=(10, 2.6 * len(cases)), layout="constrained")
    for i, case in enumerate(cases):
        df = result.runs[case.id].dataframe
        t = df["time"].to_numpy(float)
        alpha = float(_param(result, case, "controller", "alpha", 0.01))
        first = SYNC_LAWS[_law(result, case)]
        for j, (col, gyro) in enumerate(((first, "gyroscope.theta"),
                                         ("controller.e_theta", "gyroscope.theta_dot"))):
            ax = fig.add_subplot(len(cases), 2, 2 * i + j + 1)
            if col in df and gyro in df:
                ax.plot(*decimate(t, alpha * df[gyro].to_numpy(float)), "k--", lw=0.9,
                        label=f"alpha {gyro.split('.')[-1]}")
                ax.plot(*decimate(t, df[col].to_numpy(float)), "C0", lw=0.9,
                        label=col.split(".")[-1])
            ax.set_title(f"{case.id} (alpha = {alpha:g})", fontsize=8)
            ax.set_xlabel("t [s]")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
    fig.suptitle(f"{result.experiment.name}: errors synchronised with alpha x gyroscope")
    return save_figure(fig, folder, "sync")


def plot_table1(result, folder) -> list[Path]:
    """Draw the comparison table as bars: paper vs gyrobot per case and metric, log y.

    Parameters
    ----------
    result : ExperimentResult
        The experiment's result (see the module docstring for what each plot reads).
    folder : str or os.PathLike
        Where ``table1.png`` and ``table1.svg`` are written (created if needed).

    Returns
    -------
    list of pathlib.Path
        The PNG and the SVG; empty, and nothing written, when the comparison table has no row.
    """
    table = getattr(result, "comparison", None)
    if table is None or not len(table):
        return []
    labels = [f"{r.case}\n{r.metric}" if len(set(table["metric"])) > 1 else str(r.case)
              for r in table.itertuples(index=False)]
    x = np.arange(len(table))
    fig = Figure(figsize=(max(6.0, 1.3 * len(table)), 4.5), layout="constrained")
    ax = fig.add_subplot(1, 1, 1)
    paper = table["paper"].to_numpy(float)
    ours = table["gyrobot"].to_numpy(float)
    ax.bar(x - 0.2, np.where(paper > 0, paper, np.nan), 0.4, label="paper", color="C7")
    ax.bar(x + 0.2, np.where(ours > 0, ours, np.nan), 0.4, label="gyrobot", color="C0")
    for xi, val in zip(x, ours, strict=True):
        if np.isfinite(val) and val > 0:
            ax.annotate(f"{val:.3g}", (xi + 0.2, val), ha="center", va="bottom", fontsize=7)
    for xi, val in zip(x, paper, strict=True):
        if np.isfinite(val) and val > 0:
            ax.annotate(f"{val:.5g}", (xi - 0.2, val), ha="center", va="bottom", fontsize=7)
    ax.set_yscale("log")
    ax.set_xticks(x, labels, fontsize=8, rotation=20)
    ax.set_ylabel("energy (eq 30, plain sum)")
    ax.grid(alpha=0.3, axis="y")
    ax.legend()
    ax.set_title(f"{result.experiment.name}: paper vs gyrobot")
    return save_figure(fig, folder, "table1")


def _sweep_axis(result) -> tuple[str, dict]:
    """``(label, case id -> x value)`` of the swept parameter (see the module docstring)."""
    cases = _cases(result)
    cfg = getattr(result.experiment, "config", None)
    grid = dict(getattr(cfg, "grid", None) or {})
    if len(grid) == 1:
        key = next(iter(grid))
        return key, {c.id: float(c.grid[key]) for c in cases}
    keys = []
    for c in cases:
        keys += [k for k in c.overrides if k not in keys]
    varying = []
    for k in keys:
        vals = {repr(c.overrides.get(k)) for c in cases}
        nums = all(isinstance(c.overrides.get(k), (int, float)) and
                   not isinstance(c.overrides.get(k), bool) for c in cases)
        if len(vals) > 1 and nums:
            varying.append(k)
    if varying and all(k.startswith("robot.") and k.endswith("_start") for k in varying):
        out = {}
        for c in cases:
            df = result.runs[c.id].dataframe
            out[c.id] = abs(float(df["controller.e_theta"].iloc[0]))
        return "initial heading error |e_theta(0)| [rad]", out
    if varying:
        key = varying[0]
        return key, {c.id: float(c.overrides[key]) for c in cases}
    return "case", {c.id: float(i) for i, c in enumerate(cases)}


def plot_sweep(result, folder) -> list[Path]:
    """Draw the metrics against the swept parameter, one line per law (case name: grid).

    Parameters
    ----------
    result : ExperimentResult
        The experiment's result (see the module docstring for what each plot reads).
    folder : str or os.PathLike
        Where ``sweep.png`` and ``sweep.svg`` are written (created if needed).

    Returns
    -------
    list of pathlib.Path
        The PNG and the SVG; empty, and nothing written, when no case recorded a row or
        no metric has a value.
    """
    cases = _cases(result)
    if not cases:
        return []
    label, xs = _sweep_axis(result)
    cfg = getattr(result.experiment, "config", None)
    by_name = bool(getattr(cfg, "grid", None))
    groups: dict[str, list] = {}
    for c in cases:
        groups.setdefault(c.name if by_name else _law(result, c), []).append(c)
    summary = result.summary.set_index("case")
    metrics = [m for m in ("energy_sum", "energy_integral", "max_position_error")
               if m in summary and summary[m].notna().any()]
    if not metrics:
        return []
    fig = Figure(figsize=(4.3 * len(metrics), 3.8), layout="constrained")
    log_x = all(v > 0 for v in xs.values()) and \
        max(xs.values()) / max(min(xs.values()), 1e-300) >= 50
    for j, metric in enumerate(metrics):
        ax = fig.add_subplot(1, len(metrics), j + 1)
        for g, members in groups.items():
            pts = sorted((xs[c.id], float(summary.at[c.id, metric]),
                          summary.at[c.id, "status"] == "ok") for c in members)
            x = np.array([p[0] for p in pts])
            y = np.array([p[1] for p in pts])
            y = np.where(y > 0, y, np.nan)
            line, = ax.plot(x, y, "o-", label=g)
            bad = [p for p in pts if not p[2]]
            if bad:
                ax.plot([p[0] for p in bad], [p[1] if p[1] > 0 else np.nan for p in bad], "x",
                        color=line.get_color(), ms=9)
        ax.set_yscale("log")
        if log_x:
            ax.set_xscale("log")
        ax.set_xlabel(label)
        ax.set_title(metric, fontsize=9)
        ax.grid(alpha=0.3, which="both")
        if j == 0:
            ax.legend(fontsize=7)
    fig.suptitle(f"{result.experiment.name}: metrics against {label} (x = failed run)")
    return save_figure(fig, folder, "sweep")


#: metrics of the ``montecarlo`` plot (those not all NaN are drawn)
MC_METRICS = ("rms_position_error", "max_position_error", "torque_energy_integral",
              "energy_integral")


def plot_montecarlo(result, folder) -> list[Path]:
    """Draw the Monte Carlo distributions, from the summary alone.

    Per metric of :data:`MC_METRICS`: a box plot per case name (law) of the ok runs (top)
    and the metric against the first Monte Carlo parameter (bottom); log y.

    Parameters
    ----------
    result : ExperimentResult
        The experiment's result (see the module docstring for what each plot reads).
    folder : str or os.PathLike
        Where ``montecarlo.png`` and ``montecarlo.svg`` are written (created if needed).

    Returns
    -------
    list of pathlib.Path
        The PNG and the SVG; empty, and nothing written, when no run is ok or no metric is positive.
    """
    s = result.summary[result.summary["status"] == "ok"]
    cfg = getattr(result.experiment, "config", None)
    mc = getattr(cfg, "montecarlo", None)
    key = next(iter(mc.parameters)) if mc is not None else None
    metrics = [m for m in MC_METRICS if m in s and (s[m] > 0).any()]
    if not len(s) or not metrics:
        return []
    names = list(dict.fromkeys(s["name"]))
    fig = Figure(figsize=(3.6 * len(metrics), 6.4), layout="constrained")
    for j, metric in enumerate(metrics):
        top = fig.add_subplot(2, len(metrics), j + 1)
        data = [s.loc[s["name"] == n, metric].to_numpy(float) for n in names]
        top.boxplot([d[d > 0] for d in data], whis=(5, 95), showfliers=True)
        top.set_xticks(range(1, len(names) + 1), names, fontsize=7)
        top.set_yscale("log")
        top.set_title(f"{metric} (whiskers 5-95 %)", fontsize=9)
        top.grid(alpha=0.3, which="both", axis="y")
        bottom = fig.add_subplot(2, len(metrics), len(metrics) + j + 1)
        for n in names:
            rows = s[s["name"] == n]
            y = rows[metric].to_numpy(float)
            if key is not None and key in rows:
                bottom.plot(rows[key].to_numpy(float), np.where(y > 0, y, np.nan), ".",
                            ms=3, label=n)
        bottom.set_yscale("log")
        bottom.set_xlabel(key or "")
        bottom.set_ylabel(metric, fontsize=8)
        bottom.grid(alpha=0.3, which="both")
        if j == 0:
            bottom.legend(fontsize=7)
    failed = int((result.summary["status"] != "ok").sum())
    fig.suptitle(f"{result.experiment.name}: {len(s)} ok runs, {failed} failed")
    return save_figure(fig, folder, "montecarlo")


PLOTS: dict[str, Callable[[object, Path], list[Path]]] = {
    "path": plot_path,
    "controls": plot_controls,
    "gyroscope": plot_gyroscope,
    "sync": plot_sync,
    "table1": plot_table1,
    "sweep": plot_sweep,
    "montecarlo": plot_montecarlo,
}

__all__ = ["MAX_POINTS", "PLOTS", "decimate", "plot_controls", "plot_gyroscope", "plot_montecarlo",
           "plot_path", "plot_sweep", "plot_sync", "plot_table1"]

