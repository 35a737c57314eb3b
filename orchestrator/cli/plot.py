"""``gyrobot plot``: recorded variables of a run or an experiment against time."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from orchestrator.cli.common import cli, err
from orchestrator.errors import (
    EXIT_INVALID,
    EXIT_RUN_FAILED,
)


def _plot_inputs(result: Path, cases) -> tuple[dict, dict]:
    """``(label -> frame, column -> unit)`` of RESULT; exits 2 with the message."""
    from orchestrator.results.result_files import read_runs
    from orchestrator.sweep.store import CASES

    try:
        return read_runs(result, cases, CASES)
    except ValueError as exc:
        err(f"error: {exc}")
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
        err(f"error: --out {out}: the suffix chooses the format: .png or .svg")
        sys.exit(EXIT_INVALID)
    if out.exists() and not overwrite and not written_by_plot(out):
        err(f"error: {out} exists and was not written by gyrobot plot: not replaced "
             f"(--overwrite replaces it, --out chooses another file)")
        sys.exit(EXIT_INVALID)
    columns = list(dict.fromkeys(c for df in runs.values() for c in df.columns))
    try:
        names = select_variables(columns, list(variables))
        _, dropped = panel_plan(names, units, len(runs))
        path = plot_variables(runs, names, units, out, title=f"{result.name}: "
                              f"{len(names)} variable(s) of {len(runs)} run(s)")
    except ValueError as exc:
        err(f"error: VARIABLE: {exc}")
        sys.exit(EXIT_INVALID)
    except OSError as exc:
        err(f"error: cannot write {out}: {exc}")
        sys.exit(EXIT_RUN_FAILED)
    if dropped:
        err(f"note: {len(dropped)} variable(s) not drawn (at most {MAX_PANELS} panels; "
             f"name fewer variables or a narrower wildcard): "
             + ", ".join(dropped[:10]) + (", ..." if len(dropped) > 10 else ""))
    click.echo(f"{len(names) - len(dropped)} variable(s) of {len(runs)} run(s) -> {path}")

