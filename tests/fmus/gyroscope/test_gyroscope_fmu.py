"""Gyroscope slave class and built FMU (fmus/gyroscope/gyroscope_fmu.py) through fmpy,
against the model module and solve_ivp; the README table vs INTERFACE.
"""

import math
from ctypes import byref
from pathlib import Path

import numpy as np
import pytest

from fmus.gyroscope import gyroscope_model as model
from fmus.gyroscope.gyroscope_fmu import Gyroscope
from tests.fmus.gyroscope.conftest import D, reference, step_model

OUTPUTS = ("theta", "theta_dot", "theta_ddot", "theta_dddot")


# -- the slave class and the built FMU ------------------------------------------------
def _fmu_run(path, t0, h, n, start=None, log=None):
    """Run the FMU with fmpy's FMU2Slave; returns rows (t, theta, ...) and the FMU."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CallbackFunctions
    from fmpy.fmi2 import fmi2CallbackLoggerTYPE as Logger
    from fmpy.logging import addLoggerProxy

    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    callbacks = fmi2CallbackFunctions()
    messages = [] if log is None else log

    def logger(env, instance, status, category, message):
        messages.append((status, message.decode()))

    callbacks.logger = Logger(logger)
    callbacks.allocateMemory = defaultCallbacks.allocateMemory
    callbacks.freeMemory = defaultCallbacks.freeMemory
    addLoggerProxy(byref(callbacks))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="gyro")
    fmu.instantiate(callbacks=callbacks, loggingOn=True)
    fmu._keep_callbacks = callbacks
    fmu.setupExperiment(startTime=t0)
    fmu.enterInitializationMode()
    for name, value in (start or {}).items():
        fmu.setReal([vr[name]], [value])
    fmu.exitInitializationMode()
    out = [vr[n] for n in OUTPUTS]
    rows = [(t0, *fmu.getReal(out))]
    for k in range(n):
        t = t0 + k * h
        fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        rows.append((t + h, *fmu.getReal(out)))
    return np.array(rows), fmu, out


def test_built_fmu_validates(built_fmu):
    from orchestrator.system.fmufile import fmpy_problems

    assert fmpy_problems(built_fmu("gyroscope")) == []


@pytest.mark.parametrize("t0, over", [
    (0.0, {}),
    (1.3, {}),
    (0.0, {"f": 31.0, "theta_start": -0.5, "theta_dot_start": 4.0, "omega": 1.7}),
])
def test_built_fmu_equals_model_and_solve_ivp(built_fmu, t0, over):
    from orchestrator.system.fmufile import fmpy_problems

    path = built_fmu("gyroscope")
    assert fmpy_problems(path) == []
    h, n = 1e-3, 1000
    rows, fmu, _ = _fmu_run(path, t0, h, n, over)
    fmu.terminate()
    fmu.freeInstance()
    p = model.params(**{k: v for k, v in over.items() if k in model.Params._fields})
    start = (over.get("theta_start", D["theta_start"]),
             over.get("theta_dot_start", D["theta_dot_start"]))
    ours = step_model(p, t0, h, n, *start)
    assert np.abs(rows - ours).max() <= 1e-12 * max(1.0, np.abs(ours).max())  # measured 0.0
    # measured 2.1e-10, 6.7e-10, 2.8e-10
    assert np.abs(rows[:, 1:3] - reference(p, t0, rows[:, 0], *start)).max() < 5e-9


def test_built_fmu_discards_the_step_that_reaches_the_wall(built_fmu):
    from fmpy.fmi1 import FMICallException

    log = []
    rows, fmu, out = _fmu_run(built_fmu("gyroscope"), 0.0, 1e-3, 0,
                              {"theta_start": 3.14, "theta_dot_start": 3e4}, log)
    with pytest.raises(FMICallException) as info:
        fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
    assert info.value.status == 2  # fmi2Discard
    after = np.array(fmu.getReal(out))
    assert np.all(np.isfinite(after))
    assert np.array_equal(after, rows[0, 1:])  # the last good outputs are kept
    assert any("reached the wall" in m and "theta=3.1405" in m for _, m in log), log
    with pytest.raises(FMICallException):  # no further step after a refused one
        fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
    fmu.terminate()
    fmu.freeInstance()


def test_built_fmu_rejects_a_bad_start_at_initialisation(built_fmu):
    """exitInitializationMode returns fmi2OK (fmpy raises on anything else) and logs the
    rejection at error level; every doStep returns fmi2Discard; outputs stay finite."""
    from fmpy.fmi1 import FMICallException

    log = []
    rows, fmu, out = _fmu_run(built_fmu("gyroscope"), 0.5, 1e-3, 0, {"theta_start": 3.141},
                              log)
    assert log == [(3, "Gyroscope 'gyro' at t=0.5 s: initialisation rejected: theta_start="
                       "3.141 rad must satisfy |theta_start| < pi - wall_margin = "
                       "3.1405926535897932 rad")]
    assert np.all(np.isfinite(rows))
    for _ in range(2):
        with pytest.raises(FMICallException) as info:
            fmu.doStep(currentCommunicationPoint=0.5, communicationStepSize=1e-3)
        assert info.value.status == 2  # fmi2Discard
        assert log[-1] == (3, log[0][1] + " (no further step possible)")
    fmu.terminate()
    fmu.freeInstance()


@pytest.mark.parametrize("name, value, allowed", [
    ("theta_start", 3.141, "must satisfy |theta_start| < pi - wall_margin = 3.14059265358979"),
    ("alpha1_sq", 0.0, "must be > 0"),
    ("wall_margin", 0.0, "must be > 0"),
    ("c2", -1.0, "is below its minimum 0.0"),
    ("tolerance", 1.0, "is above its maximum 0.001"),
])
def test_slave_rejects_bad_parameters(name, value, allowed):
    """Never raised (see fmus/runtime/core.py): logged at error level, every step refused."""
    slave = Gyroscope(instance_name="g")
    setattr(slave, name, value)
    slave.setup_experiment(start_time=0.25)
    slave.exit_initialization_mode()
    assert slave.failure.startswith("Gyroscope 'g' at t=0.25 s: initialisation rejected: ")
    assert f"{name}={value!r}" in slave.failure and allowed in slave.failure, slave.failure
    assert [(q.status, q.msg) for q in slave.log_queue] == [(3, slave.failure)]
    outputs = [slave.theta, slave.theta_dot, slave.theta_ddot, slave.theta_dddot]
    assert all(math.isfinite(q) for q in outputs)
    assert slave.do_step(0.25, 1e-3) is False
    assert slave.log_queue[-1].status == 3 and slave.failure in slave.log_queue[-1].msg
    assert [slave.theta, slave.theta_dot, slave.theta_ddot, slave.theta_dddot] == outputs


def test_slave_outputs_at_start_time_and_after_a_step():
    slave = Gyroscope(instance_name="g")
    slave.setup_experiment(start_time=0.7)
    slave.exit_initialization_mode()
    p = model.params()
    expect = model.outputs(0.7, D["theta_start"], D["theta_dot_start"], p)
    assert tuple(getattr(slave, n) for n in OUTPUTS) == expect
    assert slave.do_step(0.7, 0.01)
    ref = reference(p, 0.7, [0.7, 0.71], D["theta_start"], D["theta_dot_start"], 1e-13, 1e-14)
    assert (slave.theta, slave.theta_dot) == pytest.approx(tuple(ref[-1]), abs=1e-11)
    assert slave.theta_ddot == model.acceleration(0.71, slave.theta, slave.theta_dot, p)


# -- README ---------------------------------------------------------------------------
def test_readme_table_matches_interface():
    text = (Path(model.__file__).parent / "README.md").read_text()
    rows = {}
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("| `") and len(cells) == 6:
            rows[cells[0].strip("`")] = cells[1:]
    assert set(rows) == {v.name for v in Gyroscope.INTERFACE}
    for var in Gyroscope.INTERFACE:
        causality, variability, unit, default, _ = rows[var.name]
        assert (causality, variability) == (var.causality, var.variability), var.name
        assert unit.strip("`") == (var.unit or "-"), var.name
        if var.start is None:
            assert default == "-", var.name
        else:
            assert float(default) == var.start == D[var.name], var.name
    assert "1/2 tan(x/2) sec^2(x/2)" in text  # the identity is documented
