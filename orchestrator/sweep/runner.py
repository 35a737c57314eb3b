"""Running an experiment's cases: :func:`run_case` (one case on this process's cached
FMUs), :func:`summary_row`, and :func:`run_experiment`, which runs every case on an
executor (:mod:`orchestrator.sweep.executors`), stores each as it finishes
(:mod:`orchestrator.sweep.store`), then writes the summary and the plots.

>>> from orchestrator.sweep.cases import load_experiment
>>> from orchestrator.sweep.runner import run_experiment
>>> exp = load_experiment("experiments/paper_table1.yaml", overrides={"simulation.stop": 1.0})
>>> res = run_experiment(exp, out_dir="results/paper_table1")
>>> res.ok, res.summary, res.comparison, res.runs[exp.cases[0].id].dataframe
"""

from __future__ import annotations

import contextlib
import errno
import logging
import math
import os
import socket
import sys
import time as _time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import msgspec
import numpy as np

from orchestrator import interrupt as _interrupt
from orchestrator.cosim.execution import RunResult, make_slaves
from orchestrator.results import metrics as _metrics
from orchestrator.sweep.cases import Case, Experiment
from orchestrator.sweep.store import ENVIRONMENT_FAILURE

if TYPE_CHECKING:  # imported where used: see _summary
    import pandas as pd


@dataclass
class ExperimentResult:
    """``summary``: one row per case (case id, name, the overridden parameters, every
    metric of :data:`orchestrator.results.metrics.METRICS`, status, message, wall_time_s);
    ``runs``: case id -> RunResult; ``comparison``: case, metric, paper, gyrobot, ratio;
    ``paths``: the files written; ``plot_errors``: plots that raised; ``ran``: the ids of
    the cases run now, ``resumed``: those found finished in the output folder (``resume``);
    ``executor``: where the cases ran (:meth:`orchestrator.sweep.executors.Executor.describe`);
    ``warnings``: what the results may not mean (a transient not shorter than the
    horizon); ``metadata``: the summary's (:func:`summary_metadata`). With an output
    folder, ``runs`` reads each run back from it on access."""

    experiment: Experiment
    summary: pd.DataFrame
    runs: Mapping[str, RunResult]
    comparison: pd.DataFrame
    paths: list[Path] = field(default_factory=list)
    plot_errors: list[str] = field(default_factory=list)
    ran: list[str] = field(default_factory=list)
    resumed: list[str] = field(default_factory=list)
    executor: str = "serial"
    warnings: list[str] = field(default_factory=list)
    metadata: dict = field(default_factory=dict)  # what summary.parquet carries

    @property
    def ok(self) -> bool:
        return bool(len(self.summary)) and bool((self.summary["status"] == "ok").all())


# -- one case ----------------------------------------------------------------------------------
@dataclass
class CaseOutcome:
    """A finished case: its summary row (see :func:`summary_row`) and its
    :class:`~orchestrator.cosim.execution.RunResult`; ``worker``: host:pid that ran it."""

    case_id: str
    row: dict
    result: object
    worker: str


def summary_row(case: Case, res: RunResult, message: str, spec, wall: float,
                steps: Mapping | None = None) -> dict:
    """The summary row of a finished case.

    Parameters
    ----------
    case : Case
    res : RunResult
        Its run.
    message : str
        The run's message (empty when it went well).
    spec : MetricSpec or None
        The experiment's metrics (:mod:`orchestrator.results.metrics`).
    wall : float
        The case's wall time [s].
    steps : mapping of str to numpy.ndarray, optional
        The metrics' variables at every communication step (a
        :class:`~orchestrator.cosim.observers.StepRecorder`'s ``columns()``), which the
        metrics are computed from; None: from the recorded rows (``res.columns``).

    Returns
    -------
    dict
        case, name, sample (Monte Carlo), the case's overrides, every metric, status,
        message, wall_time_s.
    """
    s = case.system
    values = _metrics.compute(res.columns if steps is None else steps, spec,
                              record_interval=s.h * s.record_every, horizon=s.stop - s.t0)
    sample = {} if case.sample is None else {"sample": case.sample}
    return {"case": case.id, "name": case.name, **sample, **case.overrides, **values,
            "status": res.status, "message": message, "wall_time_s": wall}


def _failed_run() -> RunResult:
    return RunResult(status="failed", columns={"time": np.empty(0)},
                     failure=None)


#: errno values of an environment failure (a full disk, no memory): the case is not
#: recorded as finished, --resume runs it again
_ENVIRONMENT_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.ENOMEM, errno.EMFILE, errno.ENFILE}


def _environment_failure(exc: BaseException) -> bool:
    return isinstance(exc, MemoryError) or (isinstance(exc, OSError)
                                            and exc.errno in _ENVIRONMENT_ERRNOS)


def run_case(case, spec, supervision=None, partial=None) -> CaseOutcome:
    """Run one case (on this process's extracted FMUs) and compute its summary row.

    Parameters
    ----------
    case : Case
    spec : MetricSpec or None
        The experiment's metrics.
    supervision : Supervision, optional
        :class:`orchestrator.cosim.isolated.Supervision`: by default the case runs in a
        supervised child process (a crash or a hang of an FMU is this case's failure).
    partial : str, optional
        A file the rows are streamed to while the case runs
        (:class:`orchestrator.results.partial.PartialFile`; the caller removes it once
        the case is stored).

    Returns
    -------
    CaseOutcome
        Never raises: whatever goes wrong is the case's ``failed`` status and message
        (an environment failure -- a full disk, MemoryError -- starts with
        :data:`ENVIRONMENT_FAILURE`); ``wall_time_s`` covers instantiation to free.
    """
    from orchestrator.cosim.execution import cleanup, run_system
    from orchestrator.cosim.isolated import run_supervised

    t = _time.perf_counter()
    slaves = {}
    steps = _metrics.step_variables(spec)  # recorded at every step, for the metrics
    try:
        if supervision is None or not supervision.in_process:
            from orchestrator.cosim import fmulog
            from orchestrator.results.partial import PartialFile

            sink = PartialFile(partial) if partial else None
            if partial:  # FMU messages beyond the caps: cases/<id>.log
                fmulog.spill_to(Path(partial).with_name(f"{case.id}.log"))
            try:
                res = run_supervised(case.system, supervision, sink=sink, step_variables=steps)
            finally:
                fmulog.spill_to(None)
                if sink is not None:
                    sink.close()
        else:
            slaves = make_slaves(case.system)
            res = run_system(case.system, slaves=slaves, step_variables=steps)
            cleanup(slaves, res.failure.instance if res.failure else None)
        message = res.message
    except Exception as exc:  # run_system reports run failures; anything else lands here
        with contextlib.suppress(Exception):
            cleanup(slaves, None)
        res = _failed_run()
        message = (ENVIRONMENT_FAILURE if _environment_failure(exc) else "") + \
            f"{type(exc).__name__}: {exc}"
    wall = _time.perf_counter() - t
    row = summary_row(case, res, message, spec, wall, res.steps)
    res.steps = None  # used: the summary row holds the metrics; the result goes on without
    return CaseOutcome(case.id, row, res, f"{socket.gethostname()}:{os.getpid()}")


# -- every case --------------------------------------------------------------------------------
def _summary():
    """:mod:`orchestrator.results.summary`, imported on first use: it imports pandas
    (half a second), which the command line's workers, forked from this process before
    the cases run (:meth:`~orchestrator.sweep.executors.ProcessExecutor.warm_up`), do not
    need; the parent imports it when the first case comes back."""
    from orchestrator.results import summary

    return summary


def _summary_frame(rows: list[dict]) -> pd.DataFrame:
    import pandas as pd  # the parent's only: a worker forked without it never imports it

    params = []
    for r in rows:
        params += [k for k in r if k not in params]
    fixed = ["case", "name", *_metrics.METRICS, "status", "message", "wall_time_s"]
    columns = ["case", "name"] + [k for k in params if k not in fixed] + fixed[2:]
    return pd.DataFrame([{c: r.get(c) for c in columns} for r in rows], columns=columns)


def overrides_of(exp: Experiment, case: Case | None = None) -> dict:
    """The overrides of a run, kept apart by where they came from.

    Parameters
    ----------
    exp : Experiment
        The experiment.
    case : Case, optional
        One of its cases.

    Returns
    -------
    dict
        ``{"command_line": the --set values, "experiment": the file's set, "case": the
        case's own (set, grid point, Monte Carlo sample)}``; without ``case``, no
        ``"case"`` key.
    """
    cfg = exp.config
    out = {"command_line": dict(exp.caller_overrides),
           "experiment": dict(cfg.overrides) if cfg is not None else {}}
    if case is not None:
        out["case"] = dict(case.overrides)
    return out


def _warnings(exp: Experiment) -> list[str]:
    """The transient warning of each distinct horizon of the cases, once each."""
    found = []
    for c in exp.cases:
        text = _metrics.transient_warning(exp.metrics, c.system.t0, c.system.stop)
        if text is not None and text not in found:
            found.append(text)
    return found


def case_metadata(exp: Experiment, case: Case, meta: dict) -> dict:
    """A case's run metadata with what the experiment adds.

    Parameters
    ----------
    exp : Experiment
        The experiment.
    case : Case
        The case run.
    meta : dict
        Its run's metadata (:func:`orchestrator.cosim.execution.metadata`).

    Returns
    -------
    dict
        ``meta`` plus ``experiment``, ``case``, ``overrides`` (:func:`overrides_of`),
        ``metric_spec``, ``metric_windows`` (:func:`orchestrator.results.metrics.windows`)
        and ``warnings``.
    """
    s, spec = case.system, exp.metrics
    warning = _metrics.transient_warning(spec, s.t0, s.stop)
    return {**meta, "experiment": exp.name, "case": case.id,
            "overrides": overrides_of(exp, case),
            "metric_spec": msgspec.to_builtins(spec) if spec is not None else None,
            "metric_windows": _metrics.windows(spec, s.t0, s.stop),
            "warnings": [warning] if warning else []}


def summary_metadata(exp: Experiment, summary: pd.DataFrame, started: str,
                     warnings: list[str]) -> dict:
    """What summary.parquet carries under ``gyrobot`` (docs/experiments.md).

    Parameters
    ----------
    exp : Experiment
        The experiment run.
    summary : pandas.DataFrame
        Its summary.
    started : str
        When the run started (UTC, ISO 8601).
    warnings : list of str
        The run's warnings.

    Returns
    -------
    dict
        ``experiment``, ``source``, ``config`` (the experiment as parsed, defaults
        filled in), ``overrides`` (:func:`overrides_of`; each case's own are its
        parameter columns), ``metric_spec``, ``metric_windows`` (of the first case's
        horizon), ``units`` (every column), ``versions``, ``fmus`` (instance -> path and
        sha256), ``started_utc``, ``selection`` and ``warnings``.
    """
    from orchestrator.system import provenance

    first = exp.cases[0].system if exp.cases else None
    spec = exp.metrics
    digests = provenance.fmu_digests(first) if first is not None else {}
    return {
        "gyrobot_version": provenance.package_versions()["gyrobot"],
        "experiment": exp.name, "source": str(exp.path) if exp.path else None,
        "config": msgspec.to_builtins(exp.config) if exp.config else None,
        "overrides": overrides_of(exp),
        "metric_spec": msgspec.to_builtins(spec) if spec is not None else None,
        "metric_windows": _metrics.windows(spec, first.t0, first.stop) if first else {},
        "units": _summary().summary_units(summary.columns, first),
        "versions": provenance.package_versions(),
        "fmus": {n: {"path": str(c.fmu), "sha256": digests.get(n, "")}
                 for n, c in (first.components.items() if first is not None else ())},
        "started_utc": started, "selection": exp.selection, "warnings": list(warnings),
    }


def _run_pending(exp, pending, ex, store, prints, rows, bar, supervision=None):
    """Run the pending cases on ``ex``, storing each; ``(memory runs, paths, ran ids)``."""
    memory, paths, ran = {}, [], []
    failed = sum(r.get("status") != "ok" for r in rows.values())
    bar.set_postfix(failed=failed)
    tasks = [(c, exp.metrics, supervision,
              str(store.partial_path(c.id)) if store is not None else None) for c in pending]
    for c in pending if store is not None else ():
        store.expect_streams(c.id)  # in the manifest before a worker creates them
    for i, outcome in (ex.map_unordered(run_case, tasks) if pending else ()):
        case = pending[i]
        if isinstance(outcome, BaseException):
            # the executor failed (a worker died), not the case: nothing is stored, so
            # --resume runs it again
            row = summary_row(case, _failed_run(), f"executor error: "
                              f"{type(outcome).__name__}: {outcome}", exp.metrics, math.nan)
            memory[case.id] = _failed_run()
        else:
            from orchestrator.sweep.store import plain_row

            row = plain_row(outcome.row)
            outcome.result.metadata = meta = case_metadata(exp, case, outcome.result.metadata)
            if store is not None:
                units = _summary().summary_units(row, case.system)
                paths += store.write(case.id, outcome.result, row, prints[case.id],
                                     part_meta={**meta, "units": units})
                store.settle_streams(case.id)  # stored: its partial rows not needed
            else:
                memory[case.id] = outcome.result
        rows[case.id] = row
        ran.append(case.id)
        failed += row["status"] != "ok"
        bar.set_postfix(failed=failed, refresh=False)
        bar.update(1)
        if _interrupt.requested() is not None:  # SIGINT/SIGTERM: no further case
            break
    return memory, paths, ran


def run_experiment(exp: Experiment, out_dir=None, progress: bool = False,
                   fmt: str = "parquet", plots: bool = True, executor="serial",
                   workers: int | None = None, scheduler: str | None = None,
                   resume: bool = False, retry_failed: bool = False,
                   supervision=None, on_summary=None) -> ExperimentResult:
    """Run every case of an experiment; a failed case is recorded and the others still run.

    Parameters
    ----------
    exp : Experiment
        From :func:`orchestrator.sweep.cases.load_experiment`.
    out_dir : str or pathlib.Path, optional
        The output folder (layout: :mod:`orchestrator.sweep.store`): each case's time
        series ``cases/<id>.parquet`` and its summary part, written as soon as the case
        finishes; then summary.csv/.parquet/.md, comparison.md/.csv (when cases carry
        ``paper:`` values) and, if ``plots``, the experiment's plots in ``plots/``.
        Without it the runs stay in memory.
    progress : bool, optional
        A tqdm bar (cases done, failed, time left) on stderr.
    fmt : {"parquet", "csv", "both"}, optional
        The format of the cases' time series.
    plots : bool, optional
        Draw the experiment's plots (with ``out_dir``).
    executor : str or Executor, optional
        "serial", "processes", "dask" or an :class:`orchestrator.sweep.executors.Executor`
        (which the caller then closes).
    workers : int, optional
        Workers (default: the CPUs available).
    scheduler : str, optional
        For dask, the cluster's address (default: a local cluster).
    resume : bool, optional
        The cases already finished in ``out_dir`` (same id, same configuration) are not
        run again; their rows are read back. A case that failed (crashed, timed out)
        is finished too, unless ``retry_failed``; one stopped by its environment
        (:data:`ENVIRONMENT_FAILURE`, a lost worker) is not.
    retry_failed : bool, optional
        With ``resume``: run the failed cases again.
    supervision : Supervision, optional
        How each case runs (:class:`orchestrator.cosim.isolated.Supervision`; default:
        in a supervised child process, the systems' own timeouts).
    on_summary : callable, optional
        ``on_summary(result)``, called once the summary is written (with ``out_dir``;
        without one, once the summary is made) and before the plots are drawn
        (``result.paths`` without the plots yet): ``gyrobot run`` prints the table there,
        so that the user reads it while the plots are drawn. If it raises, the plots are
        drawn all the same, then its exception propagates.

    Returns
    -------
    ExperimentResult

    Raises
    ------
    ValueError
        ``resume`` without ``out_dir``.
    OSError
        When the results cannot be written.
    """
    from orchestrator.results.terminal import progress_bar
    from orchestrator.sweep.executors import Executor, make_executor
    from orchestrator.sweep.notes import comparison_notes, summary_notes
    from orchestrator.system.provenance import utc_timestamp

    started = utc_timestamp()
    out = Path(out_dir) if out_dir is not None else None
    if resume and out is None:
        raise ValueError("resume needs the output folder of the interrupted run (out_dir)")
    store, prints, rows = _prepared(exp, out, fmt, resume, retry_failed)
    resumed = [c.id for c in exp.cases if c.id in rows]
    pending = [c for c in exp.cases if c.id not in rows]
    own = not isinstance(executor, Executor)
    ex = make_executor(executor, workers, scheduler) if own and pending else executor
    bar = progress_bar(total=len(exp.cases), initial=len(resumed), unit="case",
                       file=sys.stderr, disable=not progress, dynamic_ncols=True,
                       leave=False, desc=exp.name)
    if plots and exp.plots and out is not None and pending:
        from orchestrator.sweep.drawing import import_meanwhile

        import_meanwhile(ex)
    try:
        try:
            memory, paths, ran = _run_pending(exp, pending, ex, store, prints, rows, bar,
                                              supervision)
        finally:
            bar.close()
            described = ex.describe() if isinstance(ex, Executor) and pending else \
                f"{getattr(ex, 'name', ex)} (nothing to run)"
        result = _result(exp, rows, out, memory, paths, ran, resumed, described, started)
        if out is not None:
            paths += _summary().write_summary(out, result.summary, result.comparison, exp.name,
                                            exp.description, metadata=result.metadata,
                                            notes=summary_notes(exp, result.warnings),
                                            comparison_notes=comparison_notes(exp))
        try:
            if on_summary is not None:
                on_summary(result)
        finally:  # the plots are drawn even if it raised (a closed stdout, say)
            if out is not None and plots and exp.plots:
                _plot(result, out / "plots")
    finally:
        if own and isinstance(ex, Executor):
            ex.close()
    return result


def _result(exp, rows, out, memory, paths, ran, resumed, described, started):
    """The :class:`ExperimentResult` of the cases in ``rows`` (summary, comparison,
    runs read back from ``out`` or kept in ``memory``, metadata)."""
    from orchestrator.sweep.store import StoredRuns

    summary = _summary_frame([rows[c.id] for c in exp.cases if c.id in rows])
    table = _summary().comparison(exp.cases, summary)
    runs = StoredRuns([c.id for c in exp.cases if c.id in rows], out, memory)
    warnings = _warnings(exp)
    return ExperimentResult(exp, summary, runs, table, paths, ran=ran, resumed=resumed,
                            executor=described, warnings=warnings,
                            metadata=summary_metadata(exp, summary, started, warnings))


def _prepared(exp, out, fmt, resume, retry_failed):
    """``(store, fingerprints, finished rows)`` of an experiment's output folder (or
    ``(None, {}, {})`` without one; :meth:`~orchestrator.sweep.store.ResultStore.prepare`)."""
    from orchestrator.sweep.store import ResultStore, fingerprint

    if out is None:
        return None, {}, {}
    store = ResultStore(out, fmt)
    prints = {c.id: fingerprint(c, exp.metrics) for c in exp.cases}
    return store, prints, store.prepare(prints, resume, keep=exp.excluded,
                                        retry_failed=retry_failed)


def draw_plot(name: str, result: ExperimentResult, folder) -> list[str]:
    """Draw the plot ``name`` of :data:`orchestrator.results.plots.PLOTS` from ``result``
    into ``folder``: the files written."""
    from orchestrator.results.plots import PLOTS

    return [str(p) for p in PLOTS[name](result, Path(folder))]


def _plot(result: ExperimentResult, folder: Path) -> None:
    """Draw the experiment's plots into ``folder``, at once where the machine has the
    cores (:func:`orchestrator.sweep.drawing.draw_all`), adding their files to
    ``result.paths`` (in the order of ``plots:``) and a plot that failed to
    ``result.plot_errors``."""
    from orchestrator.sweep.drawing import draw_all

    folder.mkdir(parents=True, exist_ok=True)
    names = result.experiment.plots
    logging.getLogger("gyrobot.sweep").info(  # a second or more: say so (cli shows it)
        "drawing %d plot(s) into %s: %s ...", len(names), folder, ", ".join(names))
    paths, errors = draw_all(list(names), lambda name: draw_plot(name, result, folder))
    result.paths += paths
    result.plot_errors += errors
