"""``gyrobot export-ssp``: a system (or an experiment's case) as an SSP 1.0 archive."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from orchestrator.cli.common import cli, err, invalid, parse_set
from orchestrator.errors import (
    EXIT_INVALID,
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
@click.option("--overwrite", is_flag=True,
              help="replace an existing file at --out (never one of the export's inputs)")
def export_ssp_command(file, case, out, sets, no_validate, overwrite):
    """Write the system FILE.yaml (or a case of an experiment file) as an SSP 1.0
    archive: SystemStructure.ssd plus the FMUs under resources/ (docs/interop.md)."""
    from orchestrator.load import load_for_export
    from orchestrator.ssp.write import export_ssp

    try:
        system, name = load_for_export(file, case, overrides=parse_set(sets),
                                       validate_fmus=False if no_validate else None)
    except ConfigError as exc:
        invalid(exc)
    _refuse_target(out, file, system, overwrite)
    try:
        path = export_ssp(system, out, name=name)
    except (OSError, ValueError) as exc:
        err(f"error: cannot write {out}: {exc}")
        sys.exit(EXIT_RUN_FAILED)
    click.echo(f"{file}: {name}: {len(system.components)} components, "
               f"{len(system.connections)} connections, {system.n_steps} steps of "
               f"{system.h:g} s ({system.algorithm}) -> {path}")




def _refuse_target(out: Path, file: Path, system, overwrite: bool) -> None:
    """Exit 2 if ``out`` is an input of the export (the file, its system, an FMU), or
    exists and ``overwrite`` is not given."""
    target = out.resolve()
    inputs = {file.resolve()}
    if getattr(system, "source", None):
        inputs.add(Path(system.source).resolve())
    for comp in system.components.values():
        if getattr(comp, "fmu", None) is not None:
            inputs.add(Path(comp.fmu).resolve())
    if target in inputs:
        err(f"error: -o {out}: refused, it is an input of this export (the description "
             f"or one of its FMUs); choose another file")
        sys.exit(EXIT_INVALID)
    if out.exists() and not overwrite:
        err(f"error: -o {out} exists: pass --overwrite to replace it, or choose another "
             f"file")
        sys.exit(EXIT_INVALID)
