"""The ``gyrobot`` command line (click).

    gyrobot run FILE.yaml [--out DIR] [--format csv|parquet|both] [--quiet] [--set K=V ...]
                [--executor serial|processes|dask] [--workers N] [--scheduler ADDRESS]
                [--resume] [--case NAME ...] [--limit N] [--samples N]
                (FILE: a system, or an experiment: a file with a `system:` key; the
                executor and subset options are for experiments, docs/experiments.md)
    gyrobot simulate FMU [--set NAME=VALUE ...] [--start/--stop/--step T] [--input CSV]
                [--interpolation linear|hold] [--output-variables NAME ...] [--out FILE]
                [--overwrite] [--fmi 2|3] [--no-validate] [--quiet]  (one FMU, no YAML)
    gyrobot validate FILE.yaml  (a system or an experiment, as `run` takes it)
    gyrobot info FMU            (a path, or a built-in component name)
    gyrobot build [--only NAME] [--fmi 2|3] [--out DIR] [--force]
    gyrobot plot RESULT [VARIABLE ...] [--case NAME ...] [--out FILE.png|FILE.svg]
                [--overwrite]
                (RESULT: a run's .parquet/.csv, or an experiment's output folder)

Exit codes: 0 success; 1 the run failed (the partial result is written) or a build
failed; 2 the system description (or a command-line argument) is invalid. Errors are
one clear message each (file, key or variable, what is allowed), never a traceback.
"""

from __future__ import annotations

import sys
from pathlib import Path

import click

from orchestrator.errors import (
    EXIT_INVALID,
    EXIT_OK,
    EXIT_RUN_FAILED,
    ConfigError,
    GyrobotError,
    exit_code_for_signal,
)
from orchestrator.system.yamlio import load_yaml_text


def _err(text: str) -> None:
    click.echo(text, err=True)


def _invalid(exc: ConfigError):
    """Print a description's problems, those of the caller's overrides located at the
    ``--set`` option that gave them, and exit with :data:`EXIT_INVALID`."""
    from orchestrator.system.overrides import OVERRIDES

    head = f"{OVERRIDES}."
    problems = [(f"--set {loc[len(head):]}" if loc.startswith(head) else loc, msg)
                for loc, msg in exc.problems]
    _err(f"error: {type(exc)(problems, exc.source) if problems != exc.problems else exc}")
    sys.exit(EXIT_INVALID)


def _parse_set(values) -> dict:
    out = {}
    for item in values:
        key, eq, value = item.partition("=")
        if not eq or not key:
            raise click.BadParameter(f"{item!r}: expected KEY=VALUE, e.g. robot.m=12.0",
                                     param_hint="--set")
        try:  # the same strict YAML as the files (no object-constructing tags)
            out[key.strip()] = load_yaml_text(value, f"--set {item}")
        except ConfigError as exc:
            raise click.BadParameter(f"{item!r}: {exc.problems[0][1]}",
                                     param_hint="--set") from None
    return out


class _Progress:
    """tqdm bar labelled ``desc`` (the system's name), shown only once a run has lasted
    ``delay`` seconds."""

    def __init__(self, desc: str | None = None, delay: float = 1.0):
        self.desc = desc
        self.delay = delay
        self.bar = None
        self.last = 0

    def start(self, total):
        from tqdm import tqdm

        self.bar = tqdm(total=total, unit="step", delay=self.delay, file=sys.stderr,
                        dynamic_ncols=True, leave=False, desc=self.desc)

    def update(self, k):
        self.bar.update(k - self.last)
        self.last = k

    def close(self):
        if self.bar is not None:
            self.bar.close()


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="gyrobot")
def cli():
    """gyrobot: FMI 2.0 co-simulation of a chaos-synchronised unicycle robot."""
    _show_phases()


def _show_phases(quiet: bool = False) -> None:
    """Print the ``gyrobot`` loggers' INFO lines (what a phase of seconds is doing, e.g. an
    FMU build) on stderr as ``gyrobot: ...``; with ``quiet``, only warnings."""
    import logging

    class Stderr(logging.Handler):  # the sys.stderr of the moment (tests replace it)
        def emit(self, record):
            _err(f"gyrobot: {record.getMessage()}")

    log = logging.getLogger("gyrobot")
    if not any(type(h).__name__ == "Stderr" for h in log.handlers):
        log.addHandler(Stderr())
        log.propagate = False
    log.setLevel(logging.WARNING if quiet else logging.INFO)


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
def run(file, out_dir, fmt, quiet, sets, no_validate, executor, workers, scheduler, resume,
        overwrite, cases, limit, samples):
    """Run the system FILE.yaml and write its result to DIR/<name>.{csv,parquet}; or run
    the experiment FILE.yaml (it has a `system:` key, see docs/experiments.md): every case
    to DIR/cases/, the summary to DIR/summary.{csv,parquet,md}. Results already in DIR
    are refused unless --overwrite (or --resume). Ctrl-C or SIGTERM stops the run at the
    next check (at most 1000 steps; between cases): what was recorded is written, exit
    code 130 / 143 (docs/errors.md)."""
    from orchestrator.cosim.execution import run_system
    from orchestrator.interrupt import handle_signals, requested
    from orchestrator.load import load

    _show_phases(quiet)
    from orchestrator.results.output import check_writable, refuse_existing, system_targets
    from orchestrator.results.writers import write_result

    if file.suffix.lower() == ".fmu":  # one FMU: gyrobot simulate runs it without a YAML
        _err(f"error: {file} is an FMU, not a system or experiment file: run it with "
             f"'gyrobot simulate {file}' (--set, --stop, --input ...)")
        sys.exit(EXIT_INVALID)
    overrides = _parse_set(sets)
    try:
        loaded = load(file, overrides=overrides, validate_fmus=False if no_validate else None)
    except ConfigError as exc:
        _invalid(exc)
    if hasattr(loaded, "cases"):
        _run_experiment(file, _selected(loaded, cases, limit, samples), out_dir, fmt, quiet,
                        executor=executor, workers=workers, scheduler=scheduler,
                        resume=resume, overwrite=overwrite)
    if cases or limit is not None or samples is not None:
        _err(f"error: {file}: --case, --limit and --samples select cases of an experiment; "
             f"this is a system file (one run)")
        sys.exit(EXIT_INVALID)
    out_dir = Path("results") if out_dir is None else out_dir
    system = loaded
    try:
        stem = system.config.name or file.stem
        if not overwrite:
            refuse_existing(system_targets(out_dir, stem, fmt))
        check_writable(out_dir)
    except GyrobotError as exc:  # OutputError: nothing run, nothing written
        _err(f"error: {exc}")
        sys.exit(exc.exit_code)
    progress = None if quiet else _Progress(desc=stem)
    with handle_signals():  # SIGINT/SIGTERM stop the loop cleanly (orchestrator.interrupt)
        result = run_system(system, progress=progress)
        result.metadata["overrides"] = {"command_line": overrides}  # the --set values
        try:
            paths = write_result(result, out_dir, stem, fmt)
        except OSError as exc:
            _err(f"error: cannot write the result to {out_dir}: {exc} (the run's "
                 f"{result.rows} rows are lost; no half-written file is left)")
            sys.exit(EXIT_RUN_FAILED)
    if result.status == "interrupted":
        _err(f"error: {file}: {result.message}")
        _err(f"partial result ({result.rows} rows, up to t="
             f"{result.columns['time'][-1] if result.rows else system.t0:.9g}"
             f" s) written to: " + ", ".join(map(str, paths)))
        sys.exit(exit_code_for_signal(requested()))
    if not result.ok:
        _err(f"error: {file}: the run failed: {result.message}")
        _err(f"partial result ({result.rows} rows, up to "
             f"t={result.columns['time'][-1] if result.rows else system.t0:.9g}"
             f" s) written to: " + ", ".join(map(str, paths)))
        sys.exit(EXIT_RUN_FAILED)
    if not quiet:
        click.echo(f"{file}: ok, {system.n_steps} steps of {system.h:g} s "
                   f"({system.algorithm}, {result.metadata.get('loop')} loop) in "
                   f"{result.wall_time:.2f} s; {result.rows} rows -> "
                   + ", ".join(map(str, paths)))
        from orchestrator.cosim.native import lib as native

        if result.metadata.get("loop") == "python" and not native.available():
            _err(f"note: the compiled stepping loop is not available "
                 f"({native.unavailable_reason()}); the Python loop ran (same results)")


#: an experiment with more cases prints its counts, not its summary table
MAX_PRINTED_CASES = 40


def _run_experiment(file, exp, out_dir, fmt, quiet, executor="processes", workers=None,
                    scheduler=None, resume=False, overwrite=False):
    """``gyrobot run EXPERIMENT.yaml`` of the loaded experiment ``exp``: exits 0, or 1 when
    a case (or a plot) failed, or 130 / 143 when interrupted (the cases recorded and their
    summary are written)."""
    from orchestrator.interrupt import handle_signals, requested
    from orchestrator.results.output import check_writable, experiment_targets, refuse_existing
    from orchestrator.results.terminal import wrap
    from orchestrator.sweep.runner import run_experiment

    if scheduler and executor != "dask":
        raise click.BadParameter("needs --executor dask", param_hint="--scheduler")
    out_dir = Path("results") / exp.name if out_dir is None else out_dir
    try:
        if not (overwrite or resume):
            refuse_existing(experiment_targets(out_dir), "--overwrite (or --resume)")
        check_writable(out_dir)
    except GyrobotError as exc:  # nothing run, nothing written
        _err(f"error: {exc}")
        sys.exit(exc.exit_code)
    with handle_signals():  # SIGINT/SIGTERM: stop between cases (orchestrator.interrupt)
        try:
            res = run_experiment(exp, out_dir=out_dir, progress=not quiet, fmt=fmt,
                                 executor=executor, workers=workers, scheduler=scheduler,
                                 resume=resume)
        except OSError as exc:
            _err(f"error: cannot write the results to {out_dir}: {exc}")
            sys.exit(EXIT_RUN_FAILED)
    signum = requested()
    if signum is not None:
        stopped = res.summary[res.summary["status"] == "interrupted"]
        where = "; ".join(f"case {r.case}: {r.message}" for r in stopped.itertuples())
        _err(f"error: {file}: interrupted: {len(res.summary)} of {len(exp.cases)} case(s) "
             f"recorded" + (f" ({where})" if where else "") + f", "
             f"{len(exp.cases) - len(res.summary)} not run; their summary and "
             f"{len(res.paths)} files are in {out_dir} (--resume runs the rest)")
        sys.exit(exit_code_for_signal(signum))
    failed = res.summary[res.summary["status"] != "ok"]
    if not quiet:
        _print_summary(file, res, out_dir, resume, len(failed))
    else:
        for text in res.warnings:
            _err("\n".join(wrap(text, "warning: ")))
    for row in failed.head(MAX_PRINTED_CASES).itertuples(index=False):
        _err(f"error: case {row.case} failed: {row.message}")
    if len(failed) > MAX_PRINTED_CASES:
        _err(f"error: ... and {len(failed) - MAX_PRINTED_CASES} more failed case(s) "
             f"(summary.md)")
    for text in res.plot_errors:
        _err(f"error: plot {text}")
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
        _err(f"error: {exc}")
        sys.exit(EXIT_INVALID)


def _print_summary(file, res, out_dir, resume, n_failed):
    """The end of ``gyrobot run EXPERIMENT.yaml`` within 100 columns
    (orchestrator.sweep.notes.terminal_report); warnings on stderr."""
    from orchestrator.results.terminal import wrap
    from orchestrator.sweep.notes import terminal_report

    for text in res.warnings:
        _err("\n".join(wrap(text, "warning: ")))
    click.echo("\n".join(terminal_report(file, res, out_dir, resume, n_failed,
                                          max_cases=MAX_PRINTED_CASES)))


@cli.command()
@click.argument("file", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--no-validate", is_flag=True, help="skip fmpy's validation of every FMU")
def validate(file, no_validate):
    """Check FILE (a system or an experiment, as `gyrobot run` takes it: schema, FMUs,
    values, connections, time grid, every case) without running it. Warnings (inputs
    nothing is connected to) are printed; they do not fail."""
    from orchestrator.load import load, load_warnings

    try:
        loaded = load(file, validate_fmus=False if no_validate else None)
    except ConfigError as exc:
        _invalid(exc)
    for loc, msg in load_warnings(loaded):
        _err(f"warning: {file}: {loc}: {msg}")
    if hasattr(loaded, "cases"):
        click.echo(f"{file}: valid: experiment {loaded.name}: {len(loaded.cases)} case(s); "
                   f"first case: {_describe(loaded.cases[0].system)}")
    else:
        click.echo(f"{file}: valid: {_describe(loaded)}")


def _describe(system) -> str:
    return (f"{len(system.components)} components, {len(system.connections)} connections, "
            f"{system.n_steps} steps of {system.h:g} s ({system.algorithm}, order "
            f"{' -> '.join(system.order)}), {len(system.record)} recorded variables")


_PATH = click.Path(dir_okay=False, path_type=Path)


@cli.command()
@click.argument("fmu")
@click.option("--set", "sets", multiple=True, metavar="NAME=VALUE",
              help="a parameter or an input's start value, e.g. v_cmd=1 (repeatable)")
@click.option("--start", type=float, help="start time [s] [default: DefaultExperiment, or 0]")
@click.option("--stop", type=float, help="stop time [s] [default: DefaultExperiment, or +1 s]")
@click.option("--step", type=float, help="communication step [s] [default: DefaultExperiment,"
                                         " or (stop - start) / 500]")
@click.option("--input", "signals", type=_PATH, help="CSV: 'time' [s], a column per input")
@click.option("--interpolation", type=click.Choice(["linear", "hold"]), default="linear",
              show_default=True, help="--input's Real columns of continuous inputs")
@click.option("--output-variables", "outputs", multiple=True, metavar="NAME",
              help="record it (wildcards; repeatable) [default: every output, the inputs]")
@click.option("--out", type=_PATH, help=".parquet or .csv [default: results/<model>.parquet]")
@click.option("--overwrite", is_flag=True, help="replace an existing result file")
@click.option("--fmi", type=click.Choice(["2", "3"]), help="a built-in component's FMI version")
@click.option("--no-validate", is_flag=True, help="skip fmpy's validation of the FMU")
@click.option("--quiet", "-q", is_flag=True, help="no progress bar, no summary")
def simulate(fmu, sets, start, stop, step, signals, interpolation, outputs, out, overwrite,
             fmi, no_validate, quiet):
    """Run one FMI 2.0 / 3.0 Co-Simulation FMU (an .fmu file or a built-in component:
    robot, robot@fmi3, ...) without a system file, with `gyrobot run`'s checks, loop,
    result files and metadata; --input drives its inputs from a time table."""
    import textwrap

    from orchestrator.cosim.execution import run_system
    from orchestrator.interrupt import handle_signals, requested
    from orchestrator.results.output import check_writable, refuse_existing
    from orchestrator.system.single import RESULT_FORMATS, single_fmu_system

    if out is not None and out.suffix.lower() not in RESULT_FORMATS:
        raise click.BadParameter(f"{str(out)!r}: not .parquet or .csv", param_hint="--out")
    try:
        system = single_fmu_system(fmu, _parse_set(sets), start, stop, step, signals,
                                   interpolation, list(outputs) or None,
                                   int(fmi) if fmi else None, not no_validate)
        out = Path("results") / f"{system.config.name}.parquet" if out is None else out
        refuse_existing([] if overwrite else [out])
        check_writable(out.parent)
    except GyrobotError as exc:  # ConfigError, OutputError: nothing run, nothing written
        _err(f"error: {exc}")
        sys.exit(exc.exit_code)
    with handle_signals():
        result = run_system(system, progress=None if quiet else _Progress(desc=fmu))
        paths = _write_simulated(result, out, RESULT_FORMATS[out.suffix.lower()])
    rows = f"{result.rows} rows -> {', '.join(map(str, paths))}"
    if not result.ok:
        _err(f"error: {fmu}: the run {result.status}: {result.message}\npartial result: {rows}")
        sys.exit(exit_code_for_signal(requested()) if requested() else EXIT_RUN_FAILED)
    if not quiet:
        click.echo("\n  ".join(textwrap.wrap(  # a path is never broken
            f"{fmu}: ok, {system.n_steps} steps of {system.h:g} s ({result.metadata['loop']} "
            f"loop) in {result.wall_time:.2f} s; {rows}", INFO_WIDTH - 2,
            break_long_words=False, break_on_hyphens=False)))


def _write_simulated(result, out: Path, fmt: str) -> list[Path]:
    """``gyrobot simulate``'s result to ``out`` as ``fmt``: the files; exit 1 on failure."""
    from orchestrator.results.writers import write_result

    try:
        return write_result(result, out.parent, out.stem, fmt)
    except OSError as exc:
        _err(f"error: cannot write the result to {out}: {exc} (the run's "
             f"{result.rows} rows are lost)")
        sys.exit(EXIT_RUN_FAILED)


#: the widest line ``gyrobot info`` prints (a longer list or description is wrapped)
INFO_WIDTH = 100


@cli.command()
@click.argument("fmu")
def info(fmu):
    """Variables (causality, variability, unit, start, description; the allowed values of a
    built-in component's String parameters) and capabilities of an FMU."""
    import textwrap

    from fmus import COMPONENTS
    from orchestrator.system.builtin import builtin_choices, builtin_spec
    from orchestrator.system.modelinfo import read_model_info, variable_table

    path = Path(fmu)
    try:
        spec = None if path.exists() else builtin_spec(fmu)  # gyroscope, gyroscope@fmi3
    except ValueError as exc:
        _err(f"error: {exc}")
        sys.exit(EXIT_INVALID)
    if spec is not None:
        from fmus.builder.build import fmu_path

        try:
            path = fmu_path(spec[0], fmi=spec[1])
        except Exception as exc:
            _err(f"error: cannot build the built-in component {fmu!r}: {exc}")
            sys.exit(EXIT_RUN_FAILED)
    if not path.is_file():
        _err(f"error: {fmu}: no such FMU file (or a built-in component: "
             f"{', '.join(COMPONENTS)})")
        sys.exit(EXIT_INVALID)
    try:
        mi = read_model_info(path)
    except Exception as exc:
        _err(f"error: {path}: cannot read the FMU: {exc}")
        sys.exit(EXIT_INVALID)
    click.echo(f"{path}\n  model {mi.model_name}, FMI {mi.fmi_version}, GUID {mi.guid}\n"
               f"  generated by {mi.generation_tool}")
    for line in textwrap.wrap("capabilities (Co-Simulation): " + ", ".join(
            f"{k}={v}" for k, v in mi.capabilities.items()), INFO_WIDTH,
            initial_indent="  ", subsequent_indent="    "):
        click.echo(line)
    if any(v is not None for v in mi.default_experiment.values()):
        click.echo("  default experiment: " + ", ".join(
            f"{k}={v}" for k, v in mi.default_experiment.items() if v is not None))
    choices = builtin_choices(spec[0]) if spec is not None else None
    for line in variable_table(mi, choices, width=INFO_WIDTH):
        click.echo(line)


@cli.command()
@click.option("--only", multiple=True, metavar="NAME", help="build only this component")
@click.option("--fmi", type=click.Choice(["2", "3"]), default="2", show_default=True,
              help="FMI version: 2 (FMI 2.0, what a system's 'robot' uses) or 3 (the FMI 3.0 "
                   "variants, a system's 'robot@fmi3')")
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path),
              default=None, help="output folder [default: build/fmus; with --fmi 3: "
                                 "build/fmus3]")
@click.option("--force", is_flag=True, help="rebuild even if up to date")
def build(only, fmi, out_dir, force):
    """Build gyrobot's FMUs (the built-in components: gyroscope, reference, robot,
    controller) into the --out folder, skipping those already up to date (docs/system.md)."""
    from fmus import COMPONENTS
    from fmus.builder.build import BuildError, build_all

    unknown = [n for n in only if n not in COMPONENTS]
    if unknown:
        _err(f"error: --only {', '.join(unknown)}: unknown component (allowed: "
             f"{', '.join(COMPONENTS)})")
        sys.exit(EXIT_INVALID)
    try:
        build_all(out_dir, list(only) or None, force=force, log=click.echo, fmi=int(fmi))
    except BuildError as exc:
        _err(f"error: {exc}")
        sys.exit(EXIT_RUN_FAILED)


@cli.command("host-env")
@click.option("--shell", type=click.Choice(["sh", "fish", "cmd", "json"]), default="sh",
              show_default=True, help="output format")
def host_env(shell):
    """Print the environment a non-Python FMI host needs to run gyrobot's FMUs
    (libpython preloaded, PYTHONHOME) for this interpreter."""
    from orchestrator.host_env import HostEnvironmentError, host_env_command

    try:
        click.echo(host_env_command(shell))
    except HostEnvironmentError as exc:
        _err(f"error: {exc}")
        sys.exit(EXIT_RUN_FAILED)


@cli.command("export-ssp")
@click.argument("file", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--case", default=None, help="the experiment's case (id or name; default: the "
                                           "first case)")
@click.option("-o", "--out", "out", type=click.Path(dir_okay=False, path_type=Path),
              required=True, help="the SSP archive to write (e.g. out.ssp)")
@click.option("--set", "sets", multiple=True, metavar="KEY=VALUE",
              help="override a value before exporting (repeatable)")
@click.option("--no-validate", is_flag=True, help="skip fmpy's validation of every FMU")
def export_ssp_command(file, case, out, sets, no_validate):
    """Write the system FILE.yaml (or a case of an experiment file) as an SSP 1.0
    archive: SystemStructure.ssd plus the FMUs under resources/ (docs/interop.md)."""
    from orchestrator.load import load_for_export
    from orchestrator.ssp.write import export_ssp

    try:
        system, name = load_for_export(file, case, overrides=_parse_set(sets),
                                       validate_fmus=False if no_validate else None)
    except ConfigError as exc:
        _invalid(exc)
    try:
        path = export_ssp(system, out, name=name)
    except (OSError, ValueError) as exc:
        _err(f"error: cannot write {out}: {exc}")
        sys.exit(EXIT_RUN_FAILED)
    click.echo(f"{file}: {name}: {len(system.components)} components, "
               f"{len(system.connections)} connections, {system.n_steps} steps of "
               f"{system.h:g} s ({system.algorithm}) -> {path}")


# -- gyrobot plot ------------------------------------------------------------------------------
def _plot_inputs(result: Path, cases) -> tuple[dict, dict]:
    """``(label -> frame, column -> unit)`` of RESULT; exits 2 with the message."""
    from orchestrator.results.result_files import read_runs
    from orchestrator.sweep.store import CASES

    try:
        return read_runs(result, cases, CASES)
    except ValueError as exc:
        _err(f"error: {exc}")
        sys.exit(EXIT_INVALID)


@cli.command()
@click.argument("result", type=click.Path(path_type=Path))
@click.argument("variables", nargs=-1)
@click.option("--case", "cases", multiple=True, metavar="NAME",
              help="an experiment's case to draw (repeatable) [default: every case]")
@click.option("--out", "out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="the figure, .png or .svg by its suffix [default: <RESULT>_plot.png "
                   "beside RESULT]")
@click.option("--overwrite", is_flag=True,
              help="replace an existing --out file that gyrobot plot did not write")
def plot(result, variables, cases, out, overwrite):
    """Draw recorded VARIABLEs (names or wildcards such as 'robot.*'; default: every
    column) of RESULT against time: a run's .parquet/.csv, or an experiment's output
    folder (its cases overlaid, one colour each). One panel per unit, each y axis labelled
    with it (variables without a unit: one panel, '(unit unknown)'). An existing output
    file is replaced only if gyrobot plot wrote it, or with --overwrite."""
    from orchestrator.results.result_files import written_by_plot
    from orchestrator.results.varplot import (
        FORMATS,
        MAX_PANELS,
        panel_plan,
        plot_variables,
        select_variables,
    )

    runs, units = _plot_inputs(result, cases)
    out = out if out is not None else result.with_name(f"{result.stem}_plot.png")
    if out.suffix.lower() not in FORMATS:
        _err(f"error: --out {out}: the suffix chooses the format: .png or .svg")
        sys.exit(EXIT_INVALID)
    if out.exists() and not overwrite and not written_by_plot(out):
        _err(f"error: {out} exists and was not written by gyrobot plot: not replaced "
             f"(--overwrite replaces it, --out chooses another file)")
        sys.exit(EXIT_INVALID)
    columns = list(dict.fromkeys(c for df in runs.values() for c in df.columns))
    try:
        names = select_variables(columns, list(variables))
        _, dropped = panel_plan(names, units, len(runs))
        path = plot_variables(runs, names, units, out, title=f"{result.name}: "
                              f"{len(names)} variable(s) of {len(runs)} run(s)")
    except ValueError as exc:
        _err(f"error: VARIABLE: {exc}")
        sys.exit(EXIT_INVALID)
    except OSError as exc:
        _err(f"error: cannot write {out}: {exc}")
        sys.exit(EXIT_RUN_FAILED)
    if dropped:
        _err(f"note: {len(dropped)} variable(s) not drawn (at most {MAX_PANELS} panels; "
             f"name fewer variables or a narrower wildcard): "
             + ", ".join(dropped[:10]) + (", ..." if len(dropped) > 10 else ""))
    click.echo(f"{len(names) - len(dropped)} variable(s) of {len(runs)} run(s) -> {path}")


def main(argv=None) -> int:
    """Console-script entry point; returns the exit code."""
    try:
        cli.main(args=argv, prog_name="gyrobot", standalone_mode=False)
    except click.exceptions.Abort:
        _err("aborted")
        return 130
    except click.ClickException as exc:
        exc.show()
        return EXIT_INVALID
    except SystemExit as exc:
        return int(exc.code or 0)
    except GyrobotError as exc:  # one of gyrobot's errors that no command caught
        _err(f"error: {exc}")
        return exc.exit_code
    except Exception as exc:  # a bug: still one message, no traceback (GYROBOT_DEBUG=1)
        import os

        if os.environ.get("GYROBOT_DEBUG"):
            raise
        _err(f"error: internal error: {type(exc).__name__}: {exc} (a bug in gyrobot; "
             f"GYROBOT_DEBUG=1 shows the traceback)")
        return EXIT_RUN_FAILED
    return EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
