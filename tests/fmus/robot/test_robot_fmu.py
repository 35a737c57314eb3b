"""Robot slave and built FMU (fmus/robot/robot_fmu.py): domain, timing, README table, then
the built FMU via fmpy."""

import math
import random
import re
from pathlib import Path

import pytest

from fmus.robot import robot_model as model
from fmus.robot.robot_fmu import Robot
from tests.fmus.robot.conftest import B, I, M, R, dynamic_ivp

README = Path(model.__file__).with_name("README.md")


def test_mass_change_mid_run_acts_as_eq9():
    """The slave: m changed between steps (tunable); the slope of v follows eq 9 with the
    new mass from that step on, and the trajectory matches solve_ivp piecewise."""
    robot = Robot(instance_name="robot")
    robot.model = "dynamic"
    robot.v_start, robot.omega_start, robot.theta_start = 0.5, 0.2, 0.1
    robot.exit_initialization_mode()
    tau1, tau2, h = 0.6, 0.2, 1e-3
    robot.tau1, robot.tau2 = tau1, tau2
    ref = [0.0, 0.0, 0.1, 0.5, 0.2]
    slopes = []
    for k in range(40):
        m_true = 10.0 if k < 20 else 16.0
        robot.m = m_true
        v0 = robot.v
        assert robot.do_step(k * h, h)
        slopes.append((robot.v - v0) / h)
        ref = list(dynamic_ivp(ref, tau1, tau2, h, m=m_true))
    assert slopes[5] == pytest.approx(0.8 / (10.0 * 0.1), rel=1e-10)
    assert slopes[30] == pytest.approx(0.8 / (16.0 * 0.1), rel=1e-10)
    got = [robot.x, robot.y, robot.theta, robot.v, robot.omega]
    assert max(abs(p - q) for p, q in zip(got, ref, strict=True)) < 1e-12


# -- the slave: domain, timing --------------------------------------------------------------
def _slave(**params):
    robot = Robot(instance_name="robot")
    for k, val in params.items():
        setattr(robot, k, val)
    return robot


# A rejected initialisation never raises (an exception would reach pythonfmu's C++ layer,
# see fmus/runtime/core.py): it is logged at error level, kept in .failure, and every step is
# refused.
@pytest.mark.parametrize("params,named,allowed", [
    ({"m": 0.0}, "m=0.0 kg", "must be finite and > 0"),
    ({"m": -1.0}, "m=-1.0 kg", "must be finite and > 0"),
    ({"I": 0.0}, "I=0.0 kg.m2", "must be finite and > 0"),
    ({"b": -1.0}, "b=-1.0 m", "must be finite and > 0"),
    ({"r": float("nan")}, "r=nan m", "must be finite and > 0"),
    ({"m": float("inf")}, "m=inf kg", "must be finite and > 0"),
    ({"model": "bogus"}, "model='bogus'", "(allowed: 'kinematic', 'dynamic')"),
    ({"theta_start": float("nan")}, "theta_start=nan", "non-finite"),
])
def test_bad_parameters_are_rejected_at_initialisation(params, named, allowed):
    robot = _slave(**params)
    robot.exit_initialization_mode()  # returns normally
    assert robot.failure.startswith("Robot 'robot' at t=0 s: initialisation rejected: ")
    assert named in robot.failure and allowed in robot.failure, robot.failure
    assert [(q.status, q.msg) for q in robot.log_queue] == [(3, robot.failure)]  # error
    outputs = [robot.x, robot.y, robot.theta, robot.v, robot.omega, robot.constraint_residual]
    assert all(math.isfinite(q) for q in outputs)
    for k in range(2):  # every step is refused, with the failure logged again
        assert robot.do_step(k * 0.1, 0.1) is False
        assert robot.log_queue[-1].status == 3
        assert robot.log_queue[-1].msg == robot.failure + " (no further step possible)"
    assert [robot.x, robot.y, robot.theta, robot.v, robot.omega] == outputs[:5]


@pytest.mark.parametrize("model_name,changes,message", [
    ("kinematic", {"v_cmd": float("nan")}, "v_cmd"),
    ("kinematic", {"omega_cmd": float("inf")}, "omega_cmd"),
    ("dynamic", {"tau1": float("nan")}, "tau1"),
    ("dynamic", {"tau2": 1e308, "tau1": 1e308}, "v_dot"),
    ("dynamic", {"m": 0.0}, "mass"),
    ("kinematic", {"m": -3.0}, "mass"),
    ("dynamic", {"tau1": 1e6, "tau2": -1e6}, "turns"),  # omega' = 8e6 rad/s2 over 1 s
])
def test_domain_errors_discard_the_step(model_name, changes, message):
    robot = _slave(model=model_name, v_start=1.0)
    robot.exit_initialization_mode()
    robot.v_cmd, robot.omega_cmd, robot.tau1, robot.tau2 = 1.0, 0.5, 0.1, 0.2
    assert robot.do_step(0.0, 0.5)
    before = [robot.x, robot.y, robot.theta, robot.v, robot.omega]
    for k, val in changes.items():
        setattr(robot, k, val)
    assert robot.do_step(0.5, 0.5) is False
    assert message in robot.failure
    after = [robot.x, robot.y, robot.theta, robot.v, robot.omega, robot.constraint_residual]
    assert after[:5] == before and all(math.isfinite(q) for q in after)


def test_kinematic_outputs_are_held_velocities_no_feedthrough():
    robot = _slave(model="kinematic", v_start=0.25, omega_start=-0.5, x_start=1.0)
    robot.exit_initialization_mode()
    assert (robot.x, robot.v, robot.omega, robot.constraint_residual) == (1.0, 0.25, -0.5, 0.0)
    robot.v_cmd, robot.omega_cmd = 2.0, 1.0
    assert (robot.v, robot.omega) == (0.25, -0.5)  # a new input does not reach the outputs
    robot.do_step(0.0, 0.1)
    assert (robot.v, robot.omega) == (2.0, 1.0)
    robot.v_cmd = 3.0
    assert robot.v == 2.0
    assert Robot.OUTPUT_DEPENDENCIES == {}
    assert robot.x == pytest.approx(1.0 + 2.0 * math.sin(0.1) / 1.0, rel=1e-15)


# -- README ---------------------------------------------------------------------------------
def test_readme_table_matches_interface():
    rows = {}
    for line in README.read_text().splitlines():
        cells = [c.strip().strip("`") for c in line.strip().strip("|").split("|")]
        if len(cells) == 6 and cells[0] not in ("name", "---"):
            rows[cells[0]] = cells
    assert set(rows) == {v.name for v in Robot.INTERFACE}
    for var in Robot.INTERFACE:
        name, causality, variability, unit, default, _ = rows[var.name]
        assert (causality, variability) == (var.causality, var.variability), var.name
        assert unit == (var.unit or "-"), var.name
        if var.start is None:
            assert default == "-", var.name
        elif var.type == "String":
            assert default == var.start, var.name
        else:
            assert float(default) == var.start == model.DEFAULTS[var.name], var.name
    assert "Erratum, eq 4" in README.read_text()
    assert re.search(r"Erratum, eq 4", Path(model.__file__).read_text())


# -- the built FMU through fmpy -------------------------------------------------------------
@pytest.fixture(scope="module")
def robot_fmu(built_fmu):
    from fmpy import extract, read_model_description

    from orchestrator.system.fmufile import fmpy_problems

    path = built_fmu("robot")
    assert fmpy_problems(path) == []
    md = read_model_description(str(path))
    return md, extract(str(path))


def _instance(robot_fmu, name, strings=(), reals=()):
    from fmpy.fmi2 import FMU2Slave

    md, unzipped = robot_fmu
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    for k, val in strings:
        fmu.setString([vr[k]], [val])
    for k, val in reals:
        fmu.setReal([vr[k]], [val])
    return fmu, vr


OUTS = ("x", "y", "theta", "v", "omega", "constraint_residual")


def test_fmu_model_structure(robot_fmu):
    md, _ = robot_fmu
    assert [u.variable.name for u in md.outputs] == list(OUTS)
    assert all(u.dependencies == [] for u in md.outputs)  # no direct feedthrough
    m_var = next(v for v in md.modelVariables if v.name == "m")
    assert (m_var.causality, m_var.variability, m_var.unit) == ("parameter", "tunable", "kg")


def test_fmu_kinematic_run_equals_model(robot_fmu):
    fmu, vr = _instance(robot_fmu, "kin", reals=[("theta_start", 0.3), ("y_start", 1.0)])
    fmu.exitInitializationMode()
    rng = random.Random(5)
    s = [0.0, 1.0, 0.3, 0.0, 0.0]
    h = 1e-2
    for k in range(100):
        vc, wc = rng.uniform(-1, 2), rng.uniform(-3, 3)
        fmu.setReal([vr["v_cmd"], vr["omega_cmd"]], [vc, wc])
        fmu.doStep(k * h, h)
        ref = model.step("kinematic", *s, vc, wc, h, M, I, B, R)
        s = list(ref[:5])
        assert fmu.getReal([vr[n] for n in OUTS]) == list(ref)
    fmu.terminate()
    fmu.freeInstance()


def test_fmu_dynamic_run_and_tunable_mass(robot_fmu):
    fmu, vr = _instance(robot_fmu, "dyn", strings=[("model", "dynamic")],
                        reals=[("v_start", 1.0), ("omega_start", 1.0), ("x_start", 1.0)])
    fmu.exitInitializationMode()
    h, s, m_true = 1e-3, [1.0, 0.0, 0.0, 1.0, 1.0], 10.0
    for k in range(60):
        t1, t2 = 0.5 + 0.01 * k, 0.1
        if k == 30:
            m_true = 25.0
            fmu.setReal([vr["m"]], [m_true])  # tunable parameter changed mid-run
        v0 = fmu.getReal([vr["v"]])[0]
        fmu.setReal([vr["tau1"], vr["tau2"]], [t1, t2])
        fmu.doStep(k * h, h)
        ref = model.step("dynamic", *s, t1, t2, h, m_true, I, B, R)
        s = list(ref[:5])
        got = fmu.getReal([vr[n] for n in OUTS])
        assert got == list(ref)
        # the slope of v is eq 9 with the mass in force at this step
        assert (got[3] - v0) / h == pytest.approx((t1 + t2) / (m_true * R), rel=1e-9)
    fmu.terminate()
    fmu.freeInstance()


def test_fmu_bad_model_is_rejected_at_initialisation(built_fmu):
    """fmi2ExitInitializationMode returns fmi2OK after logging the rejection at error level
    (naming the variable, its value and the allowed values); the first fmi2DoStep returns
    fmi2Discard, so fmpy stops there with only the start point recorded."""
    import fmpy

    calls, messages = [], []
    res = fmpy.simulate_fmu(
        str(built_fmu("robot")), stop_time=1.0, start_values={"model": "bogus"},
        fmi_call_logger=calls.append, debug_logging=True,
        logger=lambda env, instance, status, category, message: messages.append(
            (status, message.decode())))
    called = [c.split("(", 1)[0] + " -> " + c.rsplit(" -> ", 1)[1] for c in calls
              if c.startswith(("fmi2ExitInitializationMode", "fmi2DoStep"))]
    assert called == ["fmi2ExitInitializationMode -> OK", "fmi2DoStep -> DISCARD"]
    rejected = ("Robot 'Robot' at t=0 s: initialisation rejected: model='bogus' is not "
                "allowed (allowed: 'kinematic', 'dynamic')")
    assert messages == [(3, rejected), (3, rejected + " (no further step possible)")]
    assert list(res["time"]) == [0.0, 0.0]  # no step completed
    assert all(math.isfinite(res[n][0]) for n in OUTS)


def test_fmu_nan_input_is_discarded(robot_fmu):
    from fmpy.fmi1 import FMICallException

    fmu, vr = _instance(robot_fmu, "nan", strings=[("model", "dynamic")])
    fmu.exitInitializationMode()
    fmu.setReal([vr["tau1"], vr["tau2"]], [0.2, 0.1])
    fmu.doStep(0.0, 1e-3)
    good = fmu.getReal([vr[n] for n in OUTS])
    fmu.setReal([vr["tau1"]], [float("nan")])
    with pytest.raises(FMICallException) as info:
        fmu.doStep(1e-3, 1e-3)
    assert info.value.status == 2  # fmi2Discard
    after = fmu.getReal([vr[n] for n in OUTS])
    assert after == good and all(math.isfinite(q) for q in after)
    fmu.terminate()
    fmu.freeInstance()
