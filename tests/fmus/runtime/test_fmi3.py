"""The FMI 3.0 base (fmus/runtime/fmi3.py) in built FMUs: the same numbers as the FMI 2.0
FMUs, the same refusals, its own modules (the build and the model description:
tests/fmus/builder/test_fmi3.py).

The references: the FMI 2.0 FMUs (tested against scipy/sympy/analytic solutions in
test_<name>.py) run through fmpy's FMU2Slave, step for step with identical parameters
and inputs; and, independently of both, the closed-form arc of the kinematic robot.
Both FMI versions run in this one interpreter, which also checks that an FMI 2.0 and an
FMI 3.0 build of one component never share a Python module.
"""

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from fmus import COMPONENTS
from tests.fmus.fmi_host import Instance, controller_inputs, outputs_of, run

# -- the same numbers as FMI 2.0 -----------------------------------------------------------
#: (component, start time, String parameters, Real parameters/input start values,
#:  inputs(t) set every step or None, {step: tunable values})
CASES = [
    ("gyroscope", 0.0, (), {}, None, None),
    ("gyroscope", 0.0, (), {"f": 31.0, "theta_start": -0.5, "theta_dot_start": 4.0,
                            "omega": 1.7}, None, None),
    ("reference", 0.0, (("shape", "circle"),), {"amplitude": 2.0, "frequency": 0.7}, None,
     None),
    ("reference", 0.0, (("shape", "lemniscate"),), {"rotation": 0.4, "x_c": 1.0}, None, None),
    ("reference", 0.0, (("shape", "sinc"),), {"t_offset": 0.5, "speed": 0.8}, None, None),
    ("robot", 0.0, (("model", "kinematic"),), {"v_cmd": 1.0, "omega_cmd": 0.5,
                                               "theta_start": 0.3}, None, None),
    ("robot", 0.0, (("model", "dynamic"),), {"tau1": 0.3, "tau2": 0.1, "v_start": 0.5},
     None, {500: {"m": 12.5}}),
    ("controller", 0.0, (("law", "fl"),), {}, controller_inputs, None),
    ("controller", 0.0, (("law", "fl_chaos"),), {"alpha": 0.05}, controller_inputs, None),
    ("controller", 0.0, (("law", "torque_fl"),), {}, controller_inputs, None),
    ("controller", 0.0, (("law", "torque_fl_chaos"),), {"m": 9.0}, controller_inputs, None),
]


@pytest.mark.parametrize("name, t0, strings, reals, inputs, tunes", CASES)
def test_fmi3_outputs_equal_fmi2(built_fmu, built_fmu3, name, t0, strings, reals, inputs,
                                 tunes):
    """0.6 s at h = 1e-3 (601 communication points: past the dynamic robot's tuned mass
    at step 500 and the sinc's t_offset 0.5 s), same parameters and inputs."""
    h, n = 1e-3, 600
    rows2, _ = run(built_fmu(name), name, t0, h, n, strings, reals, inputs, tunes)
    rows3, log3 = run(built_fmu3(name), name, t0, h, n, strings, reals, inputs, tunes)
    points = n + 1 + (n if inputs else 0)  # with inputs: also read before each step
    assert rows3.shape == rows2.shape == (points, 1 + len(outputs_of(name)))
    assert np.all(np.isfinite(rows3))
    assert np.ptp(rows2[:, 1:], axis=0).max() > 0.01  # the run is not trivially constant
    assert np.array_equal(rows3, rows2)  # bitwise equal (measured max |diff| = 0.0)
    assert not [m for s, m in log3 if s > 0]  # no warning or error logged


@pytest.mark.parametrize("v, w, theta0", [(1.0, 0.5, 0.3), (0.7, -2.0, -1.0), (1.2, 0.0, 2.0)])
def test_fmi3_kinematic_robot_follows_the_exact_arc(built_fmu3, v, w, theta0):
    """Independent of both builds: held (v, w) moves the unicycle on a circular arc."""
    h, n = 1e-2, 100
    rows, _ = run(built_fmu3("robot"), "robot", 0.0, h, n, (("model", "kinematic"),),
                  {"v_cmd": v, "omega_cmd": w, "theta_start": theta0})
    t = rows[:, 0]
    theta = theta0 + w * t
    if w:
        x = v / w * (np.sin(theta) - math.sin(theta0))
        y = -v / w * (np.cos(theta) - math.cos(theta0))
    else:
        x, y = v * t * math.cos(theta0), v * t * math.sin(theta0)
    outs = outputs_of("robot")
    got = {o: rows[:, 1 + i] for i, o in enumerate(outs)}
    assert np.abs(got["theta"] - theta).max() < 1e-12
    assert np.abs(got["x"] - x).max() < 1e-12 and np.abs(got["y"] - y).max() < 1e-12
    assert np.all(got["v"][1:] == v) and np.all(got["omega"][1:] == w)


def test_start_time_not_passed_by_pythonfmu3_is_recovered_at_the_first_step(built_fmu,
                                                                           built_fmu3):
    """pythonfmu3 0.3.4 drops fmi3EnterInitializationMode's startTime: the FMU initialises
    at t = 0 and again at the first step's time (warning logged). From the first step on
    the outputs equal FMI 2.0's; before it only the time-independent ones do."""
    t0, h, n = 1.3, 1e-3, 200
    rows2, _ = run(built_fmu("gyroscope"), "gyroscope", t0, h, n)
    rows3, log3 = run(built_fmu3("gyroscope"), "gyroscope", t0, h, n)
    assert np.array_equal(rows3[1:], rows2[1:])
    assert np.array_equal(rows3[0, :3], rows2[0, :3])  # t, theta, theta_dot
    assert rows3[0, 3] != rows2[0, 3]  # theta_ddot = ... + f sin(omega t) sin(theta), at t=0
    assert any(s == 1 and "initialising again at 1.3 s" in m for s, m in log3), log3


def test_fmi2_and_fmi3_builds_do_not_share_python_modules(built_fmu, built_fmu3):
    """Both loaded into this interpreter: each FMU's slave comes from its own files."""
    for path in (built_fmu("robot"), built_fmu3("robot"), built_fmu("robot")):
        inst = Instance(path, strings=(("model", "kinematic"),), reals={"v_cmd": 1.0})
        inst.fmu.exitInitializationMode()
        inst.step(0.0, 0.1)
        assert inst.get(["x"]) == [pytest.approx(0.1, abs=1e-15)]
        inst.close()
    fmi3 = sys.modules["robot_fmi3_fmu"]
    assert fmi3.GyrobotSlave.__module__ == "robot_fmi3_slavebase"
    assert "Fmi3Slave" in {c.__name__ for c in fmi3.GyrobotSlave.__mro__}
    plain = sys.modules.get("robot_slavebase")  # the FMI 2.0 build's module
    assert plain is not None and "Fmi2Slave" in {c.__name__ for c in plain.GyrobotSlave.__mro__}
    assert Path(fmi3.__file__).parent != Path(plain.__file__).parent
    # each base runs on its own FMU's copy of the core (and its own DomainError)
    core3, core2 = sys.modules["robot_fmi3_slavecore"], sys.modules["robot_slavecore"]
    assert fmi3.GyrobotSlave.__mro__[1] is core3.SlaveCore and fmi3.DomainError is core3.DomainError
    assert plain.GyrobotSlave.__mro__[1] is core2.SlaveCore and core2 is not core3
    assert Path(core3.__file__).parent == Path(fmi3.__file__).parent
    assert Path(core2.__file__).parent == Path(plain.__file__).parent
    # and each core on its own FMU's declarations
    vars3, vars2 = sys.modules["robot_fmi3_slavevars"], sys.modules["robot_slavevars"]
    assert core3.DomainError is vars3.DomainError and core2.DomainError is vars2.DomainError
    assert vars2 is not vars3 and Path(vars3.__file__).parent == Path(fmi3.__file__).parent


# -- errors ------------------------------------------------------------------------------
def test_wall_hit_discards_the_step_in_fmi3(built_fmu3):
    inst = Instance(built_fmu3("gyroscope"), reals={"theta_start": 3.14,
                                                    "theta_dot_start": 3e4})
    inst.fmu.exitInitializationMode()
    outs = outputs_of("gyroscope")
    before = inst.get(outs)
    with pytest.raises(FMICallException) as info:
        inst.step(0.0, 1e-3)
    assert info.value.status == 2  # fmi3Discard
    after = inst.get(outs)
    assert all(math.isfinite(q) for q in after) and after == before  # last good outputs
    assert any(s == 3 and "reached the wall" in m and "theta=3.1405" in m
               for s, m in inst.log), inst.log
    with pytest.raises(FMICallException) as info:  # no further step after a refused one
        inst.step(0.0, 1e-3)
    assert info.value.status == 2
    inst.close()


def test_nan_input_discards_the_step_in_fmi3(built_fmu3):
    inst = Instance(built_fmu3("robot"), strings=(("model", "dynamic"),))
    inst.fmu.exitInitializationMode()
    outs = outputs_of("robot")
    inst.set({"tau1": 0.2, "tau2": 0.1})
    inst.step(0.0, 1e-3)
    good = inst.get(outs)
    inst.set({"tau1": float("nan")})
    with pytest.raises(FMICallException) as info:
        inst.step(1e-3, 1e-3)
    assert info.value.status == 2  # fmi3Discard
    assert inst.get(outs) == good
    inst.close()


@pytest.mark.parametrize("name, variable, value, allowed", [
    ("reference", "shape", "spiral", "'circle', 'sine', 'sinc', 'lemniscate', 'line'"),
    ("robot", "model", "wheeled", "'kinematic', 'dynamic'"),
    ("controller", "law", "pid",
     "'fl', 'fl_chaos', 'torque_fl', 'torque_fl_chaos', 'dfl', 'dfl_chaos', 'torque_dfl', "
     "'torque_dfl_chaos'"),
])
def test_unknown_choice_is_rejected_at_initialisation_in_fmi3(built_fmu3, name, variable,
                                                              value, allowed):
    """No Python exception reaches pythonfmu3 (see fmus/runtime/core.py): fmi3ExitInitialization
    Mode returns fmi3OK after logging the rejection at error level, every fmi3DoStep returns
    fmi3Discard, and the instance can be freed as usual."""
    inst = Instance(built_fmu3(name), strings=((variable, value),))
    inst.fmu.exitInitializationMode()  # fmpy raises FMICallException for any status > OK
    rejected = (f"{COMPONENTS[name]} 'inst' at t=0 s: initialisation rejected: "
                f"{variable}={value!r} is not allowed (allowed: {allowed})")
    assert inst.log == [(3, rejected)]
    outs = outputs_of(name)
    assert all(math.isfinite(q) for q in inst.get(outs))
    for _ in range(2):
        with pytest.raises(FMICallException) as info:
            inst.step(0.0, 1e-3)
        assert info.value.status == 2  # fmi3Discard
        assert inst.log[-1] == (3, rejected + " (no further step possible)")
    inst.close()


def test_rejection_at_the_re_initialisation_of_the_first_step_in_fmi3(built_fmu3):
    """The first step at t0 != 0 initialises again (pythonfmu3 drops the start time); a
    rejection there is logged like one at initialisation and the step is refused."""
    inst = Instance(built_fmu3("reference"), strings=(("shape", "line"),),
                    reals={"speed": 1e308})  # x_r = speed t overflows for t > 1.8 s
    inst.fmu.exitInitializationMode()
    assert inst.log == []  # at t = 0 all is finite
    with pytest.raises(FMICallException) as info:
        inst.step(2.0, 1e-3)
    assert info.value.status == 2  # fmi3Discard
    assert [s for s, _ in inst.log] == [1, 3, 3], inst.log
    assert "initialising again at 2.0 s" in inst.log[0][1]
    rejected = inst.log[1][1]
    assert rejected.startswith("Reference 'inst' at t=2 s: initialisation rejected: ")
    assert "x_r" in rejected, rejected
    assert inst.log[2][1] == rejected + " (no further step possible)"
    inst.close()


def test_fmu3_time_variable_reads_the_communication_point(built_fmu3):
    """FMI 3.0's independent `time` is readable (getFloat64) and follows t_k = k h."""
    inst = Instance(built_fmu3("robot"), 0.0, strings=[("model", "kinematic")])
    inst.fmu.exitInitializationMode()
    seen = [inst.fmu.getFloat64([inst.vr["time"]])[0]]
    for k in range(3):
        inst.step(k * 0.25, 0.25)
        seen.append(inst.fmu.getFloat64([inst.vr["time"]])[0])
    inst.close()
    assert seen == [0.0, 0.25, 0.5, 0.75]
