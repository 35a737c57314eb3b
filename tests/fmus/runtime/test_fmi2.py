"""The FMI 2.0 base (fmus/runtime/fmi2.py): its re-exports of the declarations, the '%'
escaping of every logged message, the log statuses, setup_experiment's start time."""

from pythonfmu.enums import Fmi2Status

from fmus.robot.robot_fmu import Robot
from fmus.runtime import core, fmi2, variables


def test_the_declarations_are_the_ones_of_variables():
    for name in ("Var", "DomainError", "parameter", "choice", "real_input", "real_output",
                 "integer_output"):
        assert getattr(fmi2, name) is getattr(variables, name) is getattr(core, name), name
    assert sorted(fmi2.__all__) == sorted(
        ["DefaultExperiment", "DomainError", "GyrobotSlave", "Var", "choice",
         "integer_output", "parameter", "real_input", "real_output"])


def test_log_escapes_every_percent_sign():
    slave = Robot(instance_name="r")
    slave.log("50% done, %s and %n")
    slave.warn("100%")
    assert [(m.status, m.msg) for m in slave.log_queue[-2:]] == [
        (Fmi2Status.ok, "50%% done, %%s and %%n"), (Fmi2Status.warning, "100%%")]


def test_setup_experiment_sets_a_float_start_time():
    slave = Robot(instance_name="r")
    slave.setup_experiment(2, 9, 1e-6)
    assert slave.start_time == 2.0 and type(slave.start_time) is float


def test_a_rejection_is_logged_at_error_level_escaped_at_the_start_time():
    slave = Robot(instance_name="r")
    slave.model = "50%s"
    slave.setup_experiment(0.25)
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    failure = ("Robot 'r' at t=0.25 s: initialisation rejected: model='50%s' is not allowed "
               "(allowed: 'kinematic', 'dynamic')")
    assert slave.failure == failure
    last = slave.log_queue[-1]
    assert (last.status, last.msg) == (Fmi2Status.error, failure.replace("%", "%%"))
