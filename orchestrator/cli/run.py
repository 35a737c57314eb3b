"""``gyrobot run``: a system, or an experiment's cases (subsets, executors, the
terminal summary)."""

from __future__ import annotations

import contextlib
import sys
from pathlib import Path

import click

from orchestrator.cli import collector
from orchestrator.cli.common import (
    Progress,
    cli,
    err,
    invalid,
    parse_set,
    show_phases,
    steps_text,
    supervision_of,
    supervision_options,
)
from orchestrator.errors import (
    EXIT_INVALID,
    EXIT_OK,
    EXIT_RUN_FAILED,
    ConfigError,
    GyrobotError,
    exit_code_for_signal,
)


@cli.command()
@click.argument("file", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path),
              default=None, help="folder for the result files [default: results for a system, "
                                 "results/<name> for an experiment]")
@click.option("--format", "fmt", type=click.Choice(["csv", "parquet", "both"]),
              default="parquet", show_default=True)
@click.option("--quiet", "-q", is_flag=True, help="no progress bar, no summary")
@click.option("--set", "sets", multiple=True, metavar="KEY=VALUE",
              help="override a value, e.g. robot.m=12 or simulation.stop=2 (repeatable)")
@click.option("--no-validate", is_flag=True,
              help="skip fmpy's validation of every FMU (third-party FMUs that fail it)")
@click.option("--executor", type=click.Choice(["serial", "processes", "dask"]),
              default="processes", show_default=True,
              help="where an experiment's cases run: one process, a process pool, or Dask "
                   "(docs/experiments.md, Executors)")
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="worker processes / Dask workers [default: one per CPU]")
@click.option("--scheduler", metavar="ADDRESS", default=None,
              help="Dask scheduler of an existing cluster, e.g. tcp://10.0.0.1:8786 "
                   "[default: a local cluster] (--executor dask)")
@click.option("--resume", is_flag=True,
              help="run only the cases not finished in DIR by an interrupted run")
@click.option("--overwrite", is_flag=True,
              help="replace the results already in DIR (refused otherwise; docs/errors.md)")
@click.option("--case", "cases", multiple=True, metavar="NAME",
              help="run only the cases whose id or name is NAME (wildcards * ? []; "
                   "repeatable; experiments)")
@click.option("--limit", type=click.IntRange(min=1), default=None, metavar="N",
              help="run only the first N cases (of those selected; experiments)")
@click.option("--samples", type=click.IntRange(min=1), default=None, metavar="N",
              help="Monte Carlo: run only the first N samples (the same draws as the full "
                   "run)")
@click.option("--retry-failed", is_flag=True,
              help="with --resume: run the cases that failed again (crashed, timed out or "
                   "failed); without it only those stopped by the environment are retried")
@supervision_options
def run(file, out_dir, fmt, quiet, sets, no_validate, executor, workers, scheduler, resume,
        overwrite, cases, limit, samples, retry_failed, in_process, step_timeout,
        case_timeout):
    """Run the system FILE.yaml and write its result to DIR/<name>.{csv,parquet}; or run
    the experiment FILE.yaml (it has a `system:` key, see docs/experiments.md): every case
    to DIR/cases/, the summary to DIR/summary.{csv,parquet,md}. Results already in DIR
    are refused unless --overwrite (or --resume). Every run steps its FMUs in a
    supervised child process: a crash, an exit() or a hang of an FMU fails that run (or
    case), naming the instance, the call and the time. Ctrl-C or SIGTERM stops the run
    at the next check (at most 1000 steps; between cases; within about 1 s whatever an
    FMU does): what was recorded is written, exit code 130 / 143 (docs/errors.md)."""
    from orchestrator.interrupt import requested
    from orchestrator.load import load

    show_phases(quiet)
    from orchestrator.results.output import check_writable, claim_system_targets, lock

    if file.suffix.lower() == ".fmu":  # one FMU: gyrobot simulate runs it without a YAML
        err(f"error: {file} is an FMU, not a system or experiment file: run it with "
             f"'gyrobot simulate {file}' (--set, --stop, --input ...)")
        sys.exit(EXIT_INVALID)
    overrides = parse_set(sets)
    supervision = supervision_of(in_process, step_timeout, case_timeout)
    with _started_pool(file, executor, workers) as pool:  # starts while the file loads
        try:
            loaded = load(file, overrides=overrides,
                          validate_fmus=False if no_validate else None)
        except ConfigError as exc:
            invalid(exc)
        collector.resume()  # started: what the loading built is frozen, the work collects
        if hasattr(loaded, "cases"):
            _run_experiment(file, _selected(loaded, cases, limit, samples), out_dir, fmt,
                            quiet, executor=pool or executor, workers=workers,
                            scheduler=scheduler, resume=resume, overwrite=overwrite,
                            retry_failed=retry_failed, supervision=supervision)
    if cases or limit is not None or samples is not None:
        err(f"error: {file}: --case, --limit and --samples select cases of an experiment; "
             f"this is a system file (one run)")
        sys.exit(EXIT_INVALID)
    out_dir = (Path("results") if out_dir is None else out_dir).absolute()  # before any load
    system = loaded
    try:
        stem = system.config.name or file.stem
        check_writable(out_dir)
        lock(out_dir)  # a second run on the folder is refused
        claim_system_targets(out_dir, stem, fmt, overwrite)  # only gyrobot's are replaced
    except GyrobotError as exc:  # OutputError: nothing run, nothing written
        err(f"error: {exc}")
        sys.exit(exc.exit_code)
    result, paths = _run_and_write(system, supervision, out_dir, stem, fmt, quiet,
                                   overrides)
    if not result.ok:  # interrupted (SIGINT/SIGTERM) or failed: what was recorded is kept
        interrupted = result.status == "interrupted"
        err(f"error: {file}: {'' if interrupted else 'the run failed: '}{result.message}")
        err(f"partial result ({result.rows} rows, up to t="
            f"{result.columns['time'][-1] if result.rows else system.t0:.9g}"
            f" s) written to: " + ", ".join(map(str, paths)))
        sys.exit(exit_code_for_signal(requested()) if interrupted else EXIT_RUN_FAILED)
    if not quiet:
        click.echo(f"{file}: ok, {steps_text(system, result)} "
                   f"({system.algorithm}, {result.metadata.get('loop')} loop) in "
                   f"{result.wall_time:.2f} s; "
                   + (f"{result.ended}; " if result.ended is not None else "")
                   + f"{result.rows} rows -> " + ", ".join(map(str, paths)))
        from orchestrator.cosim.native import lib as native

        if result.metadata.get("loop") == "python" and not native.available():
            err(f"note: the compiled stepping loop is not available "
                 f"({native.unavailable_reason()}); the Python loop ran (same results)")


def _run_and_write(system, supervision, out_dir: Path, stem: str, fmt: str, quiet: bool,
                   overrides: dict):
    """``gyrobot run SYSTEM.yaml``'s run (supervised, its rows streamed to
    ``<stem>.partial.arrows``, the FMU messages beyond the caps to ``<stem>.log``) and
    its result files: ``(result, paths)``; exit 1 if the result cannot be written."""
    from orchestrator.cosim import fmulog
    from orchestrator.cosim.isolated import run_supervised
    from orchestrator.interrupt import handle_signals
    from orchestrator.results.partial import SUFFIX, PartialFile
    from orchestrator.results.writers import prepare, write_result

    progress = None if quiet else Progress(desc=stem)
    partial = PartialFile(out_dir / f"{stem}{SUFFIX}")  # the rows while the run runs
    fmulog.spill_to(out_dir / f"{stem}.log")  # FMU messages beyond the caps
    with handle_signals():  # SIGINT/SIGTERM stop the loop cleanly (orchestrator.interrupt)
        try:
            result = run_supervised(system, supervision, progress=progress, sink=partial,
                                    meanwhile=lambda: prepare(fmt))  # imports, meanwhile
        finally:
            partial.close()
        result.metadata["overrides"] = {"command_line": overrides}  # the --set values
        try:
            paths = write_result(result, out_dir, stem, fmt)
        except OSError as exc:
            with contextlib.suppress(OSError):  # what was received, if the disk takes it
                partial.flush(force=True)
                partial.close()
            kept = f"the rows streamed so far are in {partial.path}" \
                if partial.path.exists() else "no half-written file is left"
            err(f"error: cannot write the result to {out_dir}: {exc} (the run's "
                 f"{result.rows} rows are not written; {kept})")
            sys.exit(EXIT_RUN_FAILED)
        partial.remove()  # written first, removed after
    return result, paths


@contextlib.contextmanager
def _started_pool(file: Path, executor: str, workers):
    """For an experiment file run on ``processes``: its process pool, already starting
    (:meth:`~orchestrator.sweep.executors.ProcessExecutor.warm_up`), closed on the way
    out; else None."""
    from orchestrator.load import is_experiment_file

    try:
        start = executor == "processes" and file.is_file() and is_experiment_file(file)
    except ConfigError:  # load() reports it
        start = False
    if not start:
        yield None
        return
    import orchestrator.sweep.runner  # noqa: F401 - what the workers run: forked with it
    from orchestrator.sweep.executors import ProcessExecutor

    pool = ProcessExecutor(workers)
    pool.warm_up()
    try:
        yield pool
    finally:
        pool.close()


#: an experiment with more cases prints its counts, not its summary table
MAX_PRINTED_CASES = 40


def _run_experiment(file, exp, out_dir, fmt, quiet, executor="processes", workers=None,
                    scheduler=None, resume=False, overwrite=False, retry_failed=False,
                    supervision=None):
    """``gyrobot run EXPERIMENT.yaml`` of the loaded experiment ``exp``: exits 0, or 1 when
    a case (or a plot) failed, or 130 / 143 when interrupted (the cases recorded and their
    summary are written)."""
    from orchestrator.interrupt import handle_signals, requested
    from orchestrator.results.output import (
        check_writable,
        experiment_targets,
        lock,
        refuse_existing,
    )
    from orchestrator.results.terminal import wrap
    from orchestrator.sweep.runner import run_experiment

    if scheduler and executor != "dask":
        raise click.BadParameter("needs --executor dask", param_hint="--scheduler")
    out_dir = (Path("results") / exp.name if out_dir is None else out_dir).absolute()
    try:
        if not (overwrite or resume):
            refuse_existing(experiment_targets(out_dir), "--overwrite (or --resume)")
        check_writable(out_dir)
        lock(out_dir)  # a second run on the folder is refused
    except GyrobotError as exc:  # nothing run, nothing written
        err(f"error: {exc}")
        sys.exit(exc.exit_code)

    shown = []  # the report was printed (before the plots)

    def report(res):  # run_experiment's on_summary: before the plots are drawn
        if requested() is not None:  # interrupted: said below, not a table
            return
        shown.append(True)
        failed = res.summary[res.summary["status"] != "ok"]
        if not quiet:
            _print_summary(file, res, out_dir, resume, len(failed))
        else:
            for text in res.warnings:
                err("\n".join(wrap(text, "warning: ")))
        for row in failed.head(MAX_PRINTED_CASES).itertuples(index=False):
            err(f"error: case {row.case} failed: {row.message}")
        if len(failed) > MAX_PRINTED_CASES:
            err(f"error: ... and {len(failed) - MAX_PRINTED_CASES} more failed case(s) "
                 f"(summary.md)")

    with handle_signals():  # SIGINT/SIGTERM: stop between cases (orchestrator.interrupt)
        try:
            res = run_experiment(exp, out_dir=out_dir, progress=not quiet, fmt=fmt,
                                 executor=executor, workers=workers, scheduler=scheduler,
                                 resume=resume, retry_failed=retry_failed,
                                 supervision=supervision, on_summary=report)
        except GyrobotError as exc:  # OutputError: a file gyrobot did not write is there
            err(f"error: {exc}")
            sys.exit(exc.exit_code)
        except OSError as exc:
            err(f"error: cannot write the results to {out_dir}: {exc}")
            sys.exit(EXIT_RUN_FAILED)
    signum = requested()
    if signum is not None and not shown:  # before the report: cases were left undone
        stopped = res.summary[res.summary["status"] == "interrupted"]
        where = "; ".join(f"case {r.case}: {r.message}" for r in stopped.itertuples())
        err(f"error: {file}: interrupted: {len(res.summary)} of {len(exp.cases)} case(s) "
             f"recorded" + (f" ({where})" if where else "") + f", "
             f"{len(exp.cases) - len(res.summary)} not run; their summary and "
             f"{len(res.paths)} files are in {out_dir} (--resume runs the rest)")
        sys.exit(exit_code_for_signal(signum))
    for text in res.plot_errors:
        err(f"error: plot {text}")
    if signum is not None:  # after the report: nothing was left undone
        err(f"error: {file}: interrupted after its report: every case and the summary are "
             f"written ({len(res.paths)} files in {out_dir})")
        sys.exit(exit_code_for_signal(signum))
    failed = res.summary[res.summary["status"] != "ok"]
    if not quiet or len(failed):
        click.echo(f"{len(res.paths)} files written to {out_dir}",
                   err=bool(len(failed) or res.plot_errors))
    sys.exit(EXIT_RUN_FAILED if len(failed) or res.plot_errors else EXIT_OK)


def _selected(exp, cases, limit, samples):
    """The subset of ``exp`` that --case / --limit / --samples ask for (exit 2 if none)."""
    from orchestrator.sweep.select import select_cases

    try:
        return select_cases(exp, cases, limit=limit, samples=samples)
    except ConfigError as exc:
        err(f"error: {exc}")
        sys.exit(EXIT_INVALID)


def _print_summary(file, res, out_dir, resume, n_failed):
    """The end of ``gyrobot run EXPERIMENT.yaml`` within 100 columns
    (orchestrator.sweep.notes.terminal_report); warnings on stderr."""
    from orchestrator.results.terminal import wrap
    from orchestrator.sweep.notes import terminal_report

    for text in res.warnings:
        err("\n".join(wrap(text, "warning: ")))
    click.echo("\n".join(terminal_report(file, res, out_dir, resume, n_failed,
                                          max_cases=MAX_PRINTED_CASES)))

