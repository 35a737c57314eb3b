"""The plots drawn from an experiment's summary (:data:`orchestrator.results.plots.PLOTS`
names them; PNG, and SVG for ``sweep`` and ``montecarlo``): ``table1`` (the comparison
with the paper), ``sweep (metrics against the
swept parameter) and ``montecarlo`` (the distributions over the samples). Every axis
carries its unit (:data:`orchestrator.results.metrics.UNITS`, the parameters'
from the components' model descriptions); a panel that would repeat another (a metric
proportional to, or within 10 % of, one already drawn) is left out and the title says
so."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.ticker import NullLocator

from orchestrator.results import metrics as _metrics
from orchestrator.results import plot_data as pd_
from orchestrator.results.figure import log_scale, panel_figure, save_figure, title

#: the formats of the ``table1`` plot: PNG alone (its SVG twin cost 45 % of the plot's
#: time for six pairs of bars whose values are printed on them)
TABLE1_FORMATS = ("png",)

#: the metrics of the ``sweep`` plot, in order (those with a value are drawn)
SWEEP_METRICS = ("energy_sum", "energy_integral", "max_position_error")

#: metrics of the ``montecarlo`` plot (those not all NaN are drawn)
MC_METRICS = ("rms_position_error", "max_position_error", "torque_energy_integral",
              "energy_integral")

#: a metric within this relative distance of one already drawn, in every run, is not drawn
SAME_METRIC = 0.1

#: the sweep plot's x axis is logarithmic when its largest value is this many times its
#: smallest (all positive)
LOG_X_RATIO = 10

#: the units of the settings an experiment may sweep outside the components
SETTING_UNITS = {"simulation.step": "s", "simulation.stop": "s", "simulation.start": "s",
                 "record.interval": "s"}


def _label(result, key: str) -> str:
    """``key [unit]`` of a swept parameter (its unit from the model description)."""
    if "[" in key:
        return key
    u = SETTING_UNITS.get(key) or pd_.unit(result, None, key)
    return f"{key}{pd_.bracket(u)}"


def _metric_label(metric: str) -> str:
    return f"{metric}{pd_.bracket(_metrics.UNITS.get(metric, ''))}"


def plot_table1(result, folder) -> list[Path]:
    """Draw the comparison table as bars: paper vs gyrobot per case and metric, log y.

    Parameters
    ----------
    result : ExperimentResult
        The experiment's result (see the module docstring for what each plot reads).
    folder : str or os.PathLike
        Where ``table1.png`` is written (created if needed).

    Returns
    -------
    list of pathlib.Path
        The PNG; empty, and nothing written, when the comparison table has no row.
    """
    table = getattr(result, "comparison", None)
    if table is None or not len(table):
        return []
    metrics = list(dict.fromkeys(table["metric"]))
    labels = [f"{r.case}\n{r.metric}" if len(metrics) > 1 else str(r.case)
              for r in table.itertuples(index=False)]
    x = np.arange(len(table))
    fig, (ax,) = panel_figure(1, 1, (max(5.0, 1.1 * len(table)), 3.2), bottom=0.95,
                              left=0.95, top=0.45)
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
    log_scale(ax)
    ax.yaxis.set_minor_locator(NullLocator())  # the bars carry their values
    ax.set_xticks(x, labels, fontsize=8, rotation=20)
    ax.set_xlabel("case", fontsize=8)
    unit = pd_.bracket(_metrics.UNITS.get(metrics[0], "")) if len(metrics) == 1 else ""
    ax.set_ylabel(("energy (eq 30, plain sum)" if metrics == ["energy_sum"]
                   else ", ".join(metrics)) + unit, fontsize=8)
    ax.tick_params(axis="y", labelsize=7)
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=8)
    title(ax, f"{result.experiment.name}: {', '.join(metrics)}, paper vs gyrobot "
                 f"(log scale)", fontsize=10)
    return save_figure(fig, folder, "table1", TABLE1_FORMATS)


def _sweep_axis(result) -> tuple[str, dict]:
    """``(label, case id -> x value)`` of the swept parameter (see
    :mod:`orchestrator.results.plots`)."""
    cases = pd_.cases(result)
    cfg = getattr(result.experiment, "config", None)
    grid = dict(getattr(cfg, "grid", None) or {})
    if len(grid) == 1:
        key = next(iter(grid))
        return key, {c.id: float(c.grid[key]) for c in cases}
    keys = []
    for c in cases:
        keys += [k for k in c.overrides if k not in keys]
    laws: dict[str, list] = {}
    for c in cases:
        laws.setdefault(pd_.law(result, c), []).append(c)

    def numeric_varying(k, members) -> bool:
        vals = {repr(c.overrides.get(k)) for c in members}
        return len(vals) > 1 and all(isinstance(c.overrides.get(k), (int, float)) and
                                     not isinstance(c.overrides.get(k), bool) for c in cases)

    # a key that varies within a law (a law's own poles, set per law, do not count) ...
    varying = [k for k in keys if any(numeric_varying(k, m) for m in laws.values())]
    if not varying:  # ... else one that varies between the cases
        varying = [k for k in keys if numeric_varying(k, cases)]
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


def _sweep_metrics(summary) -> tuple[list[str], str]:
    """The sweep plot's metrics, and the note on one left out: energy_integral is
    energy_sum times the communication step (the metrics' sampling step, horizon /
    (n_samples - 1)) when every case has the same step."""
    metrics = [m for m in SWEEP_METRICS if m in summary and summary[m].notna().any()]
    if {"energy_sum", "energy_integral"} <= set(metrics) and \
            {"horizon", "n_samples"} <= set(summary):
        steps = (summary["horizon"] / (summary["n_samples"] - 1)).round(12)
        if steps.nunique() == 1:
            metrics.remove("energy_integral")
            return metrics, f"energy_integral ~ energy_sum x {steps.iloc[0]:g} s (one " \
                            f"communication step): not drawn"
    return metrics, ""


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
    cases = pd_.cases(result)
    if not cases:
        return []
    label, xs = _sweep_axis(result)
    cfg = getattr(result.experiment, "config", None)
    by_name = bool(getattr(cfg, "grid", None))
    groups: dict[str, list] = {}
    for c in cases:
        groups.setdefault(c.name if by_name else pd_.law(result, c), []).append(c)
    summary = result.summary.set_index("case")
    metrics, left_out = _sweep_metrics(summary)
    if not metrics:
        return []
    fig, axes = panel_figure(1, len(metrics), (3.6, 2.8), top=0.75, wspace=0.85, left=0.9)
    log_x = all(v > 0 for v in xs.values()) and \
        max(xs.values()) / max(min(xs.values()), 1e-300) >= LOG_X_RATIO
    for ax, metric in zip(axes, metrics, strict=True):
        for g, members in groups.items():
            pts = sorted((xs[c.id], float(summary.at[c.id, metric]),
                          summary.at[c.id, "status"] == "ok") for c in members)
            x = np.array([p[0] for p in pts])
            y = np.array([p[1] for p in pts])
            y = np.where(y > 0, y, np.nan)
            line, = ax.plot(x, y, "o-", ms=4, label=g)
            bad = [p for p in pts if not p[2]]
            if bad:
                ax.plot([p[0] for p in bad], [p[1] if p[1] > 0 else np.nan for p in bad], "x",
                        color=line.get_color(), ms=9)
        log_scale(ax)
        if log_x:
            log_scale(ax, "x")
        ax.set_xlabel(_label(result, label), fontsize=8)
        ax.set_ylabel(_metric_label(metric), fontsize=8)
        ax.tick_params(labelsize=7, which="both")
        title(ax, metric, fontsize=9)
        ax.grid(alpha=0.3, which="both")
    axes[0].legend(fontsize=7)
    fig.suptitle(f"{result.experiment.name}: metrics against {label} (x = failed run)"
                 + (f"\n{left_out}" if left_out else ""), x=0.01, ha="left", fontsize=10)
    return save_figure(fig, folder, "sweep")


def _distinct_metrics(s, metrics) -> tuple[list[str], list[str]]:
    """The metrics not within :data:`SAME_METRIC` of one kept before them in every run;
    the notes on those left out."""
    kept, notes = [], []
    for m in metrics:
        a = s[m].to_numpy(float)
        twin = next((k for k in kept if _metrics.UNITS.get(k) == _metrics.UNITS.get(m)
                     and np.all(np.abs(a - s[k].to_numpy(float))
                                <= SAME_METRIC * np.abs(s[k].to_numpy(float)))), None)
        if twin is None:
            kept.append(m)
        else:
            notes.append(f"{m} within {SAME_METRIC:.0%} of {twin} in every run: not drawn")
    return kept, notes


def plot_montecarlo(result, folder) -> list[Path]:
    """Draw the Monte Carlo distributions, from the summary alone.

    Per metric of :data:`MC_METRICS` (less those that repeat another): a box plot per
    case name (law) of the ok runs (top) and the metric against the first Monte Carlo
    parameter (bottom), with the controllers' nominal value of that parameter marked
    when the controller has a parameter of the same name; log y.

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
    metrics, notes = _distinct_metrics(s, metrics)
    names = list(dict.fromkeys(s["name"]))
    nominal = None
    if key is not None and result.experiment.cases:
        nominal = pd_.param(result, result.experiment.cases[0], "controller",
                            key.partition(".")[2])
    key_label = _label(result, key) if key else ""
    key_unit = pd_.unit(result, None, key) if key else ""
    fig, axes = panel_figure(2, len(metrics), (3.3, 2.3), top=0.85, wspace=0.85,
                             hspace=0.75, left=0.9)
    for j, metric in enumerate(metrics):
        top, bottom = axes[j], axes[len(metrics) + j]
        data = [s.loc[s["name"] == n, metric].to_numpy(float) for n in names]
        top.boxplot([d[d > 0] for d in data], whis=(5, 95), showfliers=True)
        top.set_xticks(range(1, len(names) + 1), names, fontsize=7)
        top.set_xlabel("law (case name)", fontsize=8)
        log_scale(top)
        top.set_ylabel(_metric_label(metric), fontsize=8)
        title(top, f"{metric} (whiskers 5-95 %)", fontsize=8)
        top.grid(alpha=0.3, which="both", axis="y")
        for n in names:
            rows = s[s["name"] == n]
            y = rows[metric].to_numpy(float)
            if key is not None and key in rows:
                bottom.plot(rows[key].to_numpy(float), np.where(y > 0, y, np.nan), ".",
                            ms=3, label=n)
        if isinstance(nominal, (int, float)):
            bottom.axvline(float(nominal), color="k", ls=":", lw=1.0,
                           label=f"nominal {key.partition('.')[2]} = {nominal:g}"
                                 f"{' ' + key_unit if key_unit else ''} (controllers)")
        log_scale(bottom)
        bottom.set_xlabel(key_label, fontsize=8)
        bottom.set_ylabel(_metric_label(metric), fontsize=8)
        title(bottom, f"{metric} against {key}", fontsize=8)
        bottom.grid(alpha=0.3, which="both")
        for ax in (top, bottom):
            ax.tick_params(labelsize=7, which="both")
    axes[len(metrics)].legend(fontsize=7)
    failed = int((result.summary["status"] != "ok").sum())
    fig.suptitle(f"{result.experiment.name}: {len(s)} ok runs, {failed} failed; "
                 f"{key or 'no'} sampled" + "".join(f"\n{n}" for n in notes),
                 x=0.01, ha="left", fontsize=10)
    return save_figure(fig, folder, "montecarlo")


__all__ = ["MC_METRICS", "SAME_METRIC", "SWEEP_METRICS", "TABLE1_FORMATS", "plot_montecarlo",
           "plot_sweep", "plot_table1"]
