"""gyrobot's error types: one hierarchy under :class:`GyrobotError` (docs/errors.md).

::

    GyrobotError                      every error gyrobot raises on purpose
    +-- ConfigError (ValueError)      a system / experiment / FMU file is invalid; every
    |   |                             problem at once, ``problems`` = [(location, message)]
    |   +-- ExperimentError           (orchestrator.sweep.cases) the same, for experiments
    +-- FMUArchiveError               an FMU archive that is unsafe or unusable to extract
    +-- SlaveError (RuntimeError)     an FMI call of the set-up phase failed (orchestrator.cosim)
    +-- RunFailedError                the run stopped; ``failure`` (a :class:`Failure`)
    +-- OutputError (OSError)         the output folder cannot be used, or a result exists

Outside the hierarchy, on purpose: ``fmus.builder.errors.BuildError`` (the FMU builder does not
depend on the orchestrator; the orchestrator turns it into a ConfigError when it builds a
built-in component) and ``orchestrator.host_env.HostEnvironmentError``.

A run that fails, or is interrupted by SIGINT/SIGTERM, does not raise: ``run_system``
returns a result with ``status`` "failed" or "interrupted" (see
:mod:`orchestrator.interrupt`). The command line maps every error to an exit code
(:data:`EXIT_CODES`) and one message, never a traceback.
"""

from __future__ import annotations

import signal
from dataclasses import dataclass

#: exit codes of the ``gyrobot`` command line
EXIT_OK, EXIT_RUN_FAILED, EXIT_INVALID = 0, 1, 2


def exit_code_for_signal(signum: int) -> int:
    """The exit code of a run interrupted by a signal.

    Parameters
    ----------
    signum : int
        The signal's number (``signal.SIGINT``, ``signal.SIGTERM``).

    Returns
    -------
    int
        The shell convention: 128 + ``signum`` (SIGINT 130, SIGTERM 143).
    """
    return 128 + int(signum)


#: documentation of the exit codes (docs/errors.md has the whole matrix)
EXIT_CODES = {
    EXIT_OK: "success",
    EXIT_RUN_FAILED: "the run failed (the partial result is written), or a result could "
                     "not be written, or a build failed",
    EXIT_INVALID: "an invalid description, FMU, argument or output folder (nothing run, "
                  "nothing written)",
    exit_code_for_signal(signal.SIGINT): "interrupted by SIGINT (Ctrl-C); the partial "
                                         "result is written",
    exit_code_for_signal(signal.SIGTERM): "interrupted by SIGTERM; the partial result is "
                                          "written",
}


class GyrobotError(Exception):
    """Base class of every error gyrobot raises on purpose; ``exit_code`` is the command
    line's exit code for it."""

    exit_code = EXIT_RUN_FAILED


#: a ConfigError's message lists at most this many problems (then their count)
MAX_PROBLEMS = 50


class ConfigError(GyrobotError, ValueError):
    """Every problem found in a system description; ``problems`` is a list of
    ``(location, message)`` pairs, ``source`` the file (or ``"<dict>"``)."""

    exit_code = EXIT_INVALID

    def __init__(self, problems, source: str = "<dict>"):
        self.problems = list(problems)
        self.source = source
        lines = [f"{source}: {len(self.problems)} problem(s) in the system description:"]
        lines += [f"  {loc or '<top>'}: {msg}" for loc, msg in self.problems[:MAX_PROBLEMS]]
        if len(self.problems) > MAX_PROBLEMS:  # 3 M problems must not be 400 MB of stderr
            lines.append(f"  ... and {len(self.problems) - MAX_PROBLEMS} more problem(s)")
        super().__init__("\n".join(lines))


class FMUArchiveError(GyrobotError):
    """An FMU archive that cannot be extracted safely (an entry outside its folder)."""

    exit_code = EXIT_INVALID


class OutputError(GyrobotError, OSError):
    """The output folder cannot be written, or a result in it would be overwritten."""

    exit_code = EXIT_INVALID


#: the FMI status codes' names (FMI 2.0 and 3.0 share them: 0 ok ... 4 fatal, 5 pending);
#: orchestrator.cosim.slave has the codes themselves
FMI_STATUS_NAMES = ("ok", "warning", "discard", "error", "fatal", "pending")


def status_name(status: int) -> str:
    """An FMI status as a word.

    Parameters
    ----------
    status : int
        An FMI status code (0 ok ... 4 fatal, 5 pending).

    Returns
    -------
    str
        Its name in :data:`FMI_STATUS_NAMES`, or ``"illegal status <n>"`` outside 0..5.
    """
    return FMI_STATUS_NAMES[status] if 0 <= status < len(FMI_STATUS_NAMES) \
        else f"illegal status {status}"


class SlaveError(GyrobotError, RuntimeError):
    """An FMI call of a set-up phase (instantiate ... exit initialisation) failed:
    ``instance``, ``call``, ``status`` (the FMI status code) and the FMU's ``message``."""

    def __init__(self, instance: str, call: str, status: int, message: str = ""):
        self.instance, self.call, self.status, self.message = instance, call, status, message
        text = f"{instance}: {call} returned {status_name(status)}"
        super().__init__(text + (f": {message}" if message else ""))


@dataclass
class Failure:
    """Why a run stopped: the instance, the FMI call (or ``"NaN check"``), the time, the
    status and the FMU's own message."""

    instance: str
    call: str
    time: float
    status: str
    message: str

    def __str__(self):
        if self.status == "interrupted":  # orchestrator.interrupt: call = the signal's name
            return (f"interrupted by {self.call} at t={self.time:.9g} s"
                    + (f": {self.message}" if self.message else ""))
        if self.status in ("crashed", "timeout"):  # orchestrator.cosim.isolated
            return f"{self.instance}: {self.call} at t={self.time:.9g} s: {self.message}"
        return (f"{self.instance}: {self.call} at t={self.time:.9g} s returned {self.status}"
                + (f": {self.message}" if self.message else ""))


class RunFailedError(GyrobotError):
    """The run stopped (an FMU failed, a non-finite value, or an interrupt); ``failure``."""

    def __init__(self, failure: Failure):
        super().__init__(str(failure))
        self.failure = failure


__all__ = ["EXIT_CODES", "EXIT_INVALID", "EXIT_OK", "EXIT_RUN_FAILED", "FMI_STATUS_NAMES",
           "ConfigError", "FMUArchiveError", "Failure", "GyrobotError", "OutputError",
           "RunFailedError", "SlaveError", "exit_code_for_signal", "status_name"]
