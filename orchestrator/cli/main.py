"""The console script: every command registered on the group, errors as one message
and an exit code (the commands and exit codes: :mod:`orchestrator.cli`)."""


from __future__ import annotations

import click

from orchestrator.cli import build, export, inspect, plot, run, simulate  # noqa: F401  (register)
from orchestrator.cli.common import cli, err
from orchestrator.errors import EXIT_INVALID, EXIT_OK, EXIT_RUN_FAILED, GyrobotError


def main(argv=None) -> int:
    """Console-script entry point; returns the exit code. Called without ``argv`` (the
    console script), the process leaves at once when the command is done, its files
    written and closed (:func:`orchestrator.interrupt.leave`: the exit handlers run, the
    interpreter's finalization -- 0.2-0.7 s with pandas, pyarrow and matplotlib loaded --
    does not); called with ``argv`` (in a Python process of the caller's), it returns.
    The console script starts with the garbage collector's first threshold raised
    (:mod:`orchestrator.cli.collector`)."""
    from orchestrator import interrupt

    if argv is None:  # the process is gyrobot's
        from orchestrator.cli import collector

        collector.pause()
    code = _main(argv)
    if argv is None:
        interrupt.leave(code)
    return code


def _main(argv) -> int:
    try:
        cli.main(args=argv, prog_name="gyrobot", standalone_mode=False)
    except click.exceptions.Abort:
        err("aborted")
        return 130
    except click.ClickException as exc:
        exc.show()
        return EXIT_INVALID
    except SystemExit as exc:
        return int(exc.code or 0)
    except GyrobotError as exc:  # one of gyrobot's errors that no command caught
        err(f"error: {exc}")
        return exc.exit_code
    except Exception as exc:  # a bug: still one message, no traceback (GYROBOT_DEBUG=1)
        import os

        if os.environ.get("GYROBOT_DEBUG"):
            raise
        err(f"error: internal error: {type(exc).__name__}: {exc} (a bug in gyrobot; "
             f"GYROBOT_DEBUG=1 shows the traceback)")
        return EXIT_RUN_FAILED
    return EXIT_OK



__all__ = ["cli", "main"]
