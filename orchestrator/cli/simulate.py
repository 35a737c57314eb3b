"""``gyrobot simulate``: one FMU without a system file."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from orchestrator.cli.common import (
    WIDTH,
    Progress,
    cli,
    err,
    parse_set,
    steps_text,
    supervision_of,
    supervision_options,
)
from orchestrator.errors import (
    EXIT_RUN_FAILED,
    GyrobotError,
    exit_code_for_signal,
)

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
              help="record it (wildcards; repeatable) [default: every output, and the "
                   "--input columns]")
@click.option("--out", type=_PATH, help=".parquet or .csv [default: results/<model>.parquet]")
@click.option("--overwrite", is_flag=True, help="replace an existing result file")
@click.option("--plot", "draw", is_flag=True,
              help="also draw the recorded variables to <out>.png (one panel per unit)")
@click.option("--fmi", type=click.Choice(["2", "3"]), help="a built-in component's FMI version")
@click.option("--no-validate", is_flag=True, help="skip fmpy's validation of the FMU")
@click.option("--quiet", "-q", is_flag=True, help="no progress bar, no summary")
@supervision_options
def simulate(fmu, sets, start, stop, step, signals, interpolation, outputs, out, overwrite,
             draw, fmi, no_validate, quiet, in_process, step_timeout, case_timeout):
    """Run one FMI 2.0 / 3.0 Co-Simulation FMU (an .fmu file or a built-in component:
    robot, robot@fmi3, ...) without a system file, with `gyrobot run`'s checks, loop,
    result files and metadata; --input drives its inputs from a time table."""
    import textwrap

    from orchestrator.cosim.isolated import run_supervised
    from orchestrator.interrupt import handle_signals, requested
    from orchestrator.results.output import check_writable, refuse_existing
    from orchestrator.system.single import RESULT_FORMATS, single_fmu_system

    if out is not None and out.suffix.lower() not in RESULT_FORMATS:
        raise click.BadParameter(f"{str(out)!r}: not .parquet or .csv", param_hint="--out")
    overrides = parse_set(sets)
    try:
        system = single_fmu_system(fmu, overrides, start, stop, step, signals,
                                   interpolation, list(outputs) or None,
                                   int(fmi) if fmi else None, not no_validate)
        out = Path("results") / f"{system.config.name}.parquet" if out is None else out
        figure = out.with_suffix(".png")
        refuse_existing([] if overwrite else [out, *([figure] if draw else [])])
        check_writable(out.parent)
    except GyrobotError as exc:  # ConfigError, OutputError: nothing run, nothing written
        err(f"error: {exc}")
        sys.exit(exc.exit_code)
    from orchestrator.cli import collector
    from orchestrator.cosim import fmulog
    from orchestrator.results.writers import prepare

    collector.resume()  # started: what the loading built is frozen, the run collects
    fmt = RESULT_FORMATS[out.suffix.lower()]
    fmulog.spill_to(out.with_suffix(".log"))  # FMU messages beyond the caps
    with handle_signals():
        result = run_supervised(system, supervision_of(in_process, step_timeout, case_timeout),
                                progress=None if quiet else Progress(desc=fmu),
                                meanwhile=lambda: prepare(fmt))  # imports, meanwhile
        result.metadata["overrides"] = {"command_line": overrides}  # the --set values
        paths = _write_simulated(result, out, fmt)
    if draw and result.rows:
        from orchestrator.results.varplot import plot_variables

        paths.append(plot_variables({fmu: result.dataframe}, None,
                                    result.metadata.get("units", {}), figure,
                                    title=f"{fmu}: {system.n_steps} steps of {system.h:g} s"))
    rows = f"{result.rows} rows -> {', '.join(map(str, paths))}"
    if not result.ok:
        err(f"error: {fmu}: the run {result.status}: {result.message}\npartial result: {rows}")
        sys.exit(exit_code_for_signal(requested()) if requested() else EXIT_RUN_FAILED)
    if not quiet:
        click.echo("\n  ".join(textwrap.wrap(  # a path is never broken
            f"{fmu}: ok, {steps_text(system, result)} ({result.metadata['loop']} "
            f"loop) in {result.wall_time:.2f} s; "
            + (f"{result.ended}; " if result.ended is not None else "") + rows, WIDTH - 2,
            break_long_words=False, break_on_hyphens=False)))


def _write_simulated(result, out: Path, fmt: str) -> list[Path]:
    """``gyrobot simulate``'s result to ``out`` as ``fmt``: the files; exit 1 on failure."""
    from orchestrator.results.writers import write_result

    try:
        return write_result(result, out.parent, out.stem, fmt)
    except OSError as exc:
        err(f"error: cannot write the result to {out}: {exc} (the run's "
             f"{result.rows} rows are lost)")
        sys.exit(EXIT_RUN_FAILED)



