"""What a reader of summary.md, comparison.md and the terminal must know about a run
before reading its numbers: a subset, the time grid, the overrides, the warnings, and
whether the run is at the setting the paper's values are compared at.
"""

from __future__ import annotations

from orchestrator.sweep.cases import SETTINGS, Experiment
from orchestrator.sweep.select import selection_text


def _values(items: dict) -> str:
    return ", ".join(f"{k}={v!r}" if isinstance(v, str) else f"{k}={v:g}"
                     if isinstance(v, float) else f"{k}={v}" for k, v in items.items())


def _distinct(values) -> str:
    found = list(dict.fromkeys(f"{v:g}" for v in values))
    return found[0] if len(found) == 1 else ", ".join(found) + " (by case)"


def settings_text(exp: Experiment) -> str:
    """The time grid of the run's cases in one line.

    Parameters
    ----------
    exp : Experiment
        The experiment run (its cases' resolved systems).

    Returns
    -------
    str
        ``"horizon 0 to 10 s, step 0.001 s, record interval 0.001 s"``, a value that
        differs between cases listed with "(by case)"; ``""`` without cases.
    """
    systems = [c.system for c in exp.cases if c.system is not None]
    if not systems:
        return ""
    return (f"horizon {_distinct(s.t0 for s in systems)} to "
            f"{_distinct(s.stop for s in systems)} s, step {_distinct(s.h for s in systems)}"
            f" s, record interval {_distinct(s.h * s.record_every for s in systems)} s")


def changed_settings(exp: Experiment) -> dict:
    """The time-grid settings the command line changed from the experiment file's.

    Parameters
    ----------
    exp : Experiment
        The experiment run.

    Returns
    -------
    dict
        Key of :data:`orchestrator.sweep.cases.SETTINGS` -> (the file's value or None
        for the default, the command line's), for each that differs.
    """
    out = {}
    for key in SETTINGS:
        if key in exp.caller_overrides and exp.caller_overrides[key] != \
                exp.file_settings.get(key):
            out[key] = (exp.file_settings.get(key), exp.caller_overrides[key])
    return out


def changed_text(exp: Experiment) -> str:
    """The :func:`changed_settings` as text.

    Parameters
    ----------
    exp : Experiment
        The experiment run.

    Returns
    -------
    str
        ``"simulation.stop = 1 (the file: 10)"``, comma-separated; ``""`` when none.
    """
    return ", ".join(f"{k} = {new:g} (the file: "
                     f"{'the default' if old is None else f'{old:g}'})"
                     for k, (old, new) in changed_settings(exp).items())


def _overrides(exp: Experiment) -> list[str]:
    lines = []
    if exp.caller_overrides:
        lines.append(f"Command-line overrides (--set): {_values(exp.caller_overrides)}.")
    file_set = dict(exp.config.overrides) if exp.config is not None else {}
    if file_set:
        lines.append(f"The experiment's `set`: {_values(file_set)}.")
    return lines


def summary_notes(exp: Experiment, warnings: list[str]) -> list[str]:
    """The lines at the top of summary.md (and printed before the terminal table).

    Parameters
    ----------
    exp : Experiment
        The experiment run.
    warnings : list of str
        The run's warnings (:func:`orchestrator.results.metrics.transient_warning`).

    Returns
    -------
    list of str
        The subset line (a subset run), the time grid, the overrides (the command
        line's, then the file's `set`; each case's own are its columns), and one
        ``Warning:`` line per warning.
    """
    lines = [selection_text(exp).capitalize() + "."] if exp.selection else []
    settings = settings_text(exp)
    lines += [f"Run at: {settings}."] if settings else []
    lines += _overrides(exp)
    return lines + [f"Warning: {w}." for w in warnings]


def comparison_notes(exp: Experiment) -> list[str]:
    """The lines at the top of comparison.md: at what setting the paper is compared.

    Parameters
    ----------
    exp : Experiment
        The experiment run.

    Returns
    -------
    list of str
        The run's time grid (said to be the file's when the command line did not change
        it) and command-line overrides; when the command line changed it, a
        ``Warning:`` line naming each change (the published values were compared at
        the file's setting; energy_sum, a plain sum over the recorded samples, scales
        with their number).
    """
    lines = [f"Run at: {settings_text(exp)}."]
    what = changed_text(exp)
    if not what:
        lines[0] = (f"Run at: {settings_text(exp)}, the experiment file's setting, at which "
                    f"its `paper:` values are compared (see the file for what the paper "
                    f"states and what is the experiment's choice).")
    if what:
        lines.append(f"Warning: not the experiment's setting: the command line set {what}. "
                     f"The paper's values are compared at the file's setting; energy_sum, "
                     f"a plain sum over the recorded samples, scales with their number, "
                     f"so the ratios below do not compare like with like.")
    if exp.caller_overrides and not what:
        lines.append(f"Command-line overrides (--set): {_values(exp.caller_overrides)}.")
    return lines


def terminal_report(file, res, out_dir, resume: bool, n_failed: int,
                    max_cases: int = 40) -> list[str]:
    """What ``gyrobot run EXPERIMENT.yaml`` prints at the end, every line within 100
    columns (:mod:`orchestrator.results.terminal`).

    Parameters
    ----------
    file : str or os.PathLike
        The experiment file, as given.
    res : ExperimentResult
        The run's result (its experiment, summary, comparison, counts).
    out_dir : pathlib.Path
        The output folder.
    resume : bool
        Whether the run resumed (the count of cases found finished is then printed).
    n_failed : int
        The cases not ok.
    max_cases : int, optional
        Above this many cases the summary table is not printed (summary.md has it).

    Returns
    -------
    list of str
        The counts (and the subset), the summary table, the aggregates (more than one
        case), the comparison with its warning when the time grid is not the file's,
        and where summary.md is.
    """
    from orchestrator.results.summary import group_column
    from orchestrator.results.terminal import (
        WIDTH,
        aggregate_lines,
        comparison_lines,
        summary_lines,
        wrap,
    )

    exp = res.experiment
    subset = f" ({selection_text(exp)})" if exp.selection else ""
    counts = (f"{len(exp.cases)} case(s){subset}: ran {len(res.ran)} on {res.executor}"
              + (f", {len(res.resumed)} already finished (--resume)" if resume else "")
              + f"; {len(exp.cases) - n_failed} ok, {n_failed} failed")
    first = f"{file}: {counts}"  # the file on a line of its own when both do not fit
    lines = [first] if len(first) <= WIDTH else [f"{file}:", *wrap(counts)]
    if len(exp.cases) <= max_cases:
        lines += ["", *summary_lines(res.summary, res.metadata.get("units"))]
    if len(res.summary) > 1:
        by = group_column(res.summary)
        lines += ["", f"median and 5-95 % range of the ok cases"
                      f"{f' per {by}' if by else ''}:", *aggregate_lines(res.summary)]
    if len(res.comparison):
        lines += ["", "comparison with the paper (ratio = gyrobot / paper):",
                  *comparison_lines(res.comparison)]
        if changed_text(exp):
            lines += wrap(f"not the experiment's time grid: the command line set "
                          f"{changed_text(exp)}; the ratios do not compare like with like "
                          f"(comparison.md)", "warning: ")
    return lines + wrap(f"every column: {out_dir / 'summary.md'}")


__all__ = ["changed_settings", "changed_text", "comparison_notes", "settings_text", "summary_notes",
           "terminal_report"]
