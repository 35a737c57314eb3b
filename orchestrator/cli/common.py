"""What every ``gyrobot`` command shares: the click group, messages on stderr, a
description's problems, ``--set`` values, the progress bar, the phase lines."""

from __future__ import annotations

import sys

import click

from orchestrator.errors import (
    EXIT_INVALID,
    ConfigError,
)
from orchestrator.results.terminal import WIDTH  # noqa: F401  (the commands' line width)
from orchestrator.system.yamlio import load_yaml_text


def err(text: str) -> None:
    click.echo(text, err=True)


def invalid(exc: ConfigError):
    """Print a description's problems, those of the caller's overrides located at the
    ``--set`` option that gave them, and exit with :data:`EXIT_INVALID`."""
    from orchestrator.system.overrides import OVERRIDES

    head = f"{OVERRIDES}."
    problems = [(f"--set {loc[len(head):]}" if loc.startswith(head) else loc, msg)
                for loc, msg in exc.problems]
    err(f"error: {type(exc)(problems, exc.source) if problems != exc.problems else exc}")
    sys.exit(EXIT_INVALID)


def steps_text(system, result) -> str:
    """How a run stepped, for its ok line: ``"10000 steps of 0.001 s"``, or for a variable
    step its accepted steps and their range (``result.metadata["step_control"]``)."""
    sc = result.metadata.get("step_control")
    if not sc:
        return f"{system.n_steps} steps of {system.h:g} s"
    return (f"{sc['accepted']} variable steps of {sc['min_h']:.3g} to {sc['max_h']:.3g} s "
            f"({sc['rejected']} rejected)")


def parse_set(values) -> dict:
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


class Progress:
    """tqdm bar labelled ``desc`` (the system's name), shown only once a run has lasted
    ``delay`` seconds."""

    def __init__(self, desc: str | None = None, delay: float = 1.0):
        self.desc = desc
        self.delay = delay
        self.bar = None
        self.last = 0

    def start(self, total):
        from orchestrator.results.terminal import progress_bar

        self.bar = progress_bar(total=total, unit="step", delay=self.delay, file=sys.stderr,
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
    """gyrobot: FMI 2.0 / 3.0 co-simulation of a chaos-synchronised unicycle robot."""
    show_phases()


def show_phases(quiet: bool = False) -> None:
    """Print the ``gyrobot`` loggers' INFO lines (what a phase of seconds is doing, e.g. an
    FMU build) on stderr as ``gyrobot: ...``; with ``quiet``, only warnings."""
    import logging

    class Stderr(logging.Handler):  # the sys.stderr of the moment (tests replace it)
        def emit(self, record):
            err(f"gyrobot: {record.getMessage()}")

    log = logging.getLogger("gyrobot")
    if not any(type(h).__name__ == "Stderr" for h in log.handlers):
        log.addHandler(Stderr())
        log.propagate = False
    log.setLevel(logging.WARNING if quiet else logging.INFO)


def supervision_options(fn):
    """``--in-process``, ``--step-timeout`` and ``--case-timeout`` (``gyrobot run``,
    ``gyrobot simulate``); :func:`supervision_of` makes their
    :class:`~orchestrator.cosim.isolated.Supervision`."""
    from orchestrator.interrupt import CASE_TIMEOUT, STEP_TIMEOUT

    fn = click.option("--case-timeout", type=click.FloatRange(min=0), default=None,
                      metavar="SECONDS",
                      help=f"stop a run (a case) that takes longer; 0: no limit [default: "
                           f"simulation.case_timeout, else {CASE_TIMEOUT:g}]")(fn)
    fn = click.option("--step-timeout", type=click.FloatRange(min=0), default=None,
                      metavar="SECONDS",
                      help=f"stop a run when one FMI call does not return within this; 0: "
                           f"no limit [default: simulation.step_timeout, else "
                           f"{STEP_TIMEOUT:g}]")(fn)
    return click.option("--in-process", is_flag=True,
                        help="run the FMUs in this process, not in a supervised child "
                             "(debugging: a crashing FMU then takes gyrobot down)")(fn)


def supervision_of(in_process: bool, step_timeout, case_timeout):
    """The :class:`~orchestrator.cosim.isolated.Supervision` of the options of
    :func:`supervision_options`."""
    from orchestrator.cosim.isolated import Supervision

    return Supervision(in_process, step_timeout, case_timeout)
