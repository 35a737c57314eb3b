"""``gyrobot build`` and ``gyrobot host-env``: gyrobot's FMUs, and what a non-Python
host needs to run them."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from orchestrator.cli.common import cli, err
from orchestrator.errors import (
    EXIT_INVALID,
    EXIT_RUN_FAILED,
)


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
        err(f"error: --only {', '.join(unknown)}: unknown component (allowed: "
             f"{', '.join(COMPONENTS)})")
        sys.exit(EXIT_INVALID)
    try:
        build_all(out_dir, list(only) or None, force=force, log=click.echo, fmi=int(fmi))
    except BuildError as exc:
        err(f"error: {exc}")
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
        err(f"error: {exc}")
        sys.exit(EXIT_RUN_FAILED)

