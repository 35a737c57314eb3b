"""gyrobot's error tree and exit codes (orchestrator/errors.py)."""

import signal

import pytest

from orchestrator import errors
from orchestrator.errors import (
    ConfigError,
    Failure,
    FMUArchiveError,
    GyrobotError,
    OutputError,
    RunFailedError,
    SlaveError,
)


@pytest.mark.parametrize("cls, bases, code", [
    (ConfigError, (GyrobotError, ValueError), 2),
    (FMUArchiveError, (GyrobotError,), 2),
    (OutputError, (GyrobotError, OSError), 2),
    (SlaveError, (GyrobotError, RuntimeError), 1),
    (RunFailedError, (GyrobotError,), 1),
    (GyrobotError, (Exception,), 1),
])
def test_the_tree_and_each_exit_code(cls, bases, code):
    assert all(issubclass(cls, b) for b in bases)
    assert cls.exit_code == code


def test_experiment_error_is_a_config_error():
    from orchestrator.sweep.cases import ExperimentError

    assert issubclass(ExperimentError, ConfigError)


def test_exit_codes_follow_the_shell_convention_for_signals():
    assert errors.exit_code_for_signal(signal.SIGINT) == 130  # 128 + 2
    assert errors.exit_code_for_signal(signal.SIGTERM) == 143  # 128 + 15
    assert (errors.EXIT_OK, errors.EXIT_RUN_FAILED, errors.EXIT_INVALID) == (0, 1, 2)
    assert sorted(errors.EXIT_CODES) == [0, 1, 2, 130, 143]
    assert errors.EXIT_CODES[130].startswith("interrupted by SIGINT")


@pytest.mark.parametrize("failure, text", [
    (Failure("robot", "fmi2DoStep", 0.1 + 0.2, "discard", "wall hit"),
     "robot: fmi2DoStep at t=0.3 s returned discard: wall hit"),  # 9 significant digits
    (Failure("c", "NaN check", 1.0 / 3.0, "non-finite output", ""),
     "c: NaN check at t=0.333333333 s returned non-finite output"),  # no ': ' without text
    (Failure("master", "SIGTERM", 12.5, "interrupted", "stopped after 125 of 200 steps"),
     "interrupted by SIGTERM at t=12.5 s: stopped after 125 of 200 steps"),
    (Failure("master", "SIGINT", 1e-10, "interrupted", ""),
     "interrupted by SIGINT at t=1e-10 s"),
])
def test_failure_text(failure, text):
    assert str(failure) == text
    exc = RunFailedError(failure)
    assert str(exc) == text and exc.failure is failure


def test_config_error_lists_every_problem():
    exc = ConfigError([("simulation.stpe", "unknown key"), ("", "empty file")], "sys.yaml")
    assert str(exc) == ("sys.yaml: 2 problem(s) in the system description:\n"
                        "  simulation.stpe: unknown key\n"
                        "  <top>: empty file")
    assert exc.problems == [("simulation.stpe", "unknown key"), ("", "empty file")]
    assert ConfigError([("a", "b")]).source == "<dict>"


def test_slave_error_text():
    assert str(SlaveError("g", "fmi2Instantiate", 3, "no such GUID")) == \
        "g: fmi2Instantiate returned error: no such GUID"
    assert str(SlaveError("g", "fmi2ExitInitializationMode", 4)) == \
        "g: fmi2ExitInitializationMode returned fatal"
    assert str(SlaveError("g", "x", 9)) == "g: x returned illegal status 9"
    assert errors.status_name(-1) == "illegal status -1"
