"""``gyrobot export-ssp``: a system (or an experiment's case) as an SSP 1.0 archive."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from orchestrator.cli.common import cli, err, invalid, parse_set
from orchestrator.errors import (
    EXIT_RUN_FAILED,
    ConfigError,
)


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
        system, name = load_for_export(file, case, overrides=parse_set(sets),
                                       validate_fmus=False if no_validate else None)
    except ConfigError as exc:
        invalid(exc)
    try:
        path = export_ssp(system, out, name=name)
    except (OSError, ValueError) as exc:
        err(f"error: cannot write {out}: {exc}")
        sys.exit(EXIT_RUN_FAILED)
    click.echo(f"{file}: {name}: {len(system.components)} components, "
               f"{len(system.connections)} connections, {system.n_steps} steps of "
               f"{system.h:g} s ({system.algorithm}) -> {path}")


