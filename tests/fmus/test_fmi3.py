"""FMI 3.0 variants (pythonfmu3): built from the same model and slave files as the FMI 2.0
FMUs, they validate, declare the same interface, and give the same numbers.

The references: the FMI 2.0 FMUs (tested against scipy/sympy/analytic solutions in
test_<name>.py) run through fmpy's FMU2Slave, step for step with identical parameters
and inputs; and, independently of both, the closed-form arc of the kinematic robot.
Both FMI versions run in this one interpreter, which also checks that an FMI 2.0 and an
FMI 3.0 build of one component never share a Python module.
"""

import math
import subprocess
import sys
import zipfile
from ctypes import byref
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from fmus import COMPONENTS
from fmus.build import (
    UNITS,
    BuildError,
    _load_slave_class,
    build_fmu,
    default_out_dir,
    source_digest,
)
from tests.fmus.test_build import assert_self_contained

NAMES = list(COMPONENTS)
REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def built_fmu3(tmp_path_factory):
    """``built_fmu3("robot")`` -> path of that component's FMI 3.0 FMU (built once)."""
    out = tmp_path_factory.mktemp("fmus3")
    return lambda name: build_fmu(name, out, fmi=3)


class Instance:
    """One FMU instance through fmpy (FMU2Slave or FMU3Slave), by variable name."""

    def __init__(self, path, t0=0.0, strings=(), reals=(), name="inst"):
        md = read_model_description(str(path))
        self.fmi3 = md.fmiVersion.startswith("3")
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.type = {v.name: v.type for v in md.modelVariables}
        self.log = []
        unzipped = extract(str(path))
        common = dict(guid=md.guid, unzipDirectory=unzipped, instanceName=name,
                      modelIdentifier=md.coSimulation.modelIdentifier)
        if self.fmi3:
            from fmpy.fmi3 import FMU3Slave

            def logger(env, status, category, message):
                self.log.append((status, message.decode()))

            self.fmu = FMU3Slave(**common)
            self.fmu.instantiate(loggingOn=True, logMessage=logger)
            self.fmu.enterInitializationMode(startTime=t0)
        else:
            from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CallbackFunctions
            from fmpy.fmi2 import fmi2CallbackLoggerTYPE as Logger
            from fmpy.logging import addLoggerProxy

            def logger(component, instance, status, category, message):
                self.log.append((status, message.decode()))

            callbacks = fmi2CallbackFunctions()
            callbacks.logger = Logger(logger)
            callbacks.allocateMemory = defaultCallbacks.allocateMemory
            callbacks.freeMemory = defaultCallbacks.freeMemory
            addLoggerProxy(byref(callbacks))
            self.fmu = FMU2Slave(**common)
            self.fmu.instantiate(callbacks=callbacks, loggingOn=True)
            self.fmu._keep_callbacks = callbacks
            self.fmu.setupExperiment(startTime=t0)
            self.fmu.enterInitializationMode()
        for key, value in strings:
            self.fmu.setString([self.vr[key]], [value])
        self.set(dict(reals))

    def set(self, values):
        if values:
            refs = [self.vr[k] for k in values]
            (self.fmu.setFloat64 if self.fmi3 else self.fmu.setReal)(refs, list(values.values()))

    def get(self, names):
        """Values of ``names`` (Real and Integer) as floats, in order."""
        real = [n for n in names if self.type[n] in ("Real", "Float64")]
        integer = [n for n in names if n not in real]
        get_real = self.fmu.getFloat64 if self.fmi3 else self.fmu.getReal
        get_int = self.fmu.getInt32 if self.fmi3 else self.fmu.getInteger
        got = dict(zip(real, get_real([self.vr[n] for n in real]), strict=True))
        if integer:
            got.update(zip(integer, get_int([self.vr[n] for n in integer]), strict=True))
        return [float(got[n]) for n in names]

    def step(self, t, h):
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def outputs_of(name):
    return [v.name for v in _load_slave_class(name).INTERFACE if v.causality == "output"]


def run(path, name, t0, h, n, strings=(), reals=(), inputs=None, tunes=None):
    """Rows (t, outputs...) at t0, t0 + h, ..., t0 + n h; ``inputs(t)`` -> input values
    set before each step (the outputs are also read right after setting them, before
    the step: direct feedthrough), ``tunes`` = {step index: values} set before that step."""
    inst = Instance(path, t0, strings, reals)
    if inputs is not None:
        inst.set(inputs(t0))
    inst.fmu.exitInitializationMode()
    outs = outputs_of(name)
    rows = [[t0, *inst.get(outs)]]
    for k in range(n):
        t = t0 + k * h
        if inputs is not None:
            inst.set(inputs(t))
            rows.append([t, *inst.get(outs)])
        inst.set((tunes or {}).get(k, {}))
        inst.step(t, h)
        rows.append([t + h, *inst.get(outs)])
    inst.close()
    return np.array(rows), inst.log


def controller_inputs(t):
    """Smooth, plausible inputs of the controller (robot near a circle reference)."""
    xr, yr = math.cos(t), math.sin(t)
    return {"x": xr - 0.1 + 0.05 * math.sin(3 * t), "y": yr + 0.2 * math.cos(2 * t),
            "theta": t + math.pi / 2 - 0.1 * math.sin(t), "v": 0.9 + 0.1 * math.cos(t),
            "omega": 1.0 + 0.2 * math.sin(2 * t),
            "x_r": xr, "y_r": yr, "theta_r": t + math.pi / 2, "v_r": 1.0, "omega_r": 1.0,
            "v_r_dot": 0.0, "omega_r_dot": 0.0, "x_r_dot": -yr, "y_r_dot": xr,
            "x_r_ddot": -xr, "y_r_ddot": -yr,
            "theta_g": 0.5 * math.sin(5 * t), "theta_g_dot": 2.5 * math.cos(5 * t),
            "theta_g_ddot": -12.5 * math.sin(5 * t), "theta_g_dddot": -62.5 * math.cos(5 * t)}


# -- build and model description ------------------------------------------------------------
@pytest.mark.parametrize("name", NAMES)
def test_fmi3_fmu_validates_clean(built_fmu3, name):
    path = built_fmu3(name)
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    assert md.fmiVersion == "3.0" and md.coSimulation is not None
    assert md.coSimulation.modelIdentifier == md.modelName == COMPONENTS[name]
    assert path.name == f"{COMPONENTS[name]}.fmu"


@pytest.mark.parametrize("name", NAMES)
def test_model_description_declares_the_same_interface_as_fmi2(built_fmu, built_fmu3, name):
    """Same variables (plus the independent time), causality, variability, units, ranges,
    exact start values, descriptions, dependencies and default experiment as FMI 2.0."""
    md2 = read_model_description(str(built_fmu(name)), validate=True)
    md3 = read_model_description(str(built_fmu3(name)), validate=True)
    declared = {v.name: v for v in _load_slave_class(name).INTERFACE}
    v2 = {v.name: v for v in md2.modelVariables}
    v3 = {v.name: v for v in md3.modelVariables}
    assert set(v3) == set(declared) | {"time"}
    assert (v3["time"].causality, v3["time"].type, v3["time"].unit) == (
        "independent", "Float64", "s")
    types = {"Real": "Float64", "Integer": "Int32", "String": "String", "Boolean": "Boolean"}
    for name_, d in declared.items():
        a, b = v2[name_], v3[name_]
        assert b.type == types[d.type] and a.type == d.type, name_
        for attr in ("causality", "variability", "unit", "description"):
            assert getattr(b, attr) == getattr(a, attr), (name_, attr)
        for attr in ("min", "max"):
            if getattr(d, attr) is not None:
                assert float(getattr(b, attr)) == getattr(d, attr), (name_, attr)
        if d.causality in ("parameter", "input"):
            got = b.start if d.type == "String" else float(b.start)
            assert got == d.start, name_  # exact: 17 significant digits written
    units3 = {u.name: u for u in md3.unitDefinitions}
    assert set(units3) == {u.name for u in md2.unitDefinitions} | {"s"}
    for unit in units3.values():
        exponents = {k: getattr(unit.baseUnit, k) for k in ("kg", "m", "s", "A", "K", "mol",
                                                            "cd", "rad")
                     if getattr(unit.baseUnit, k)}
        assert exponents == UNITS[unit.name], unit.name

    def deps(md):
        return {u.variable.name: sorted(d.name for d in (u.dependencies or []))
                for u in md.outputs}

    assert deps(md3) == deps(md2)
    assert {u.variable.name for u in md3.initialUnknowns} == set(deps(md2))
    e2, e3 = md2.defaultExperiment, md3.defaultExperiment
    assert (e3.startTime, e3.stopTime, e3.stepSize) == (e2.startTime, e2.stopTime, e2.stepSize)
    assert (md3.description, md3.author, md3.license, md3.version) == (
        md2.description, md2.author, md2.license, md2.version)
    assert md3.coSimulation.canHandleVariableCommunicationStepSize is True


@pytest.mark.parametrize("name", NAMES)
def test_fmu3_ships_its_own_runtime_and_the_unchanged_sources(built_fmu3, name):
    """resources/: the unchanged slave, model and slavecore files, slavebase3 as
    <name>_slavebase, the entry module named in slavemodule.txt; pythonfmu3's runtime but
    not pythonfmu's (no slave file imports pythonfmu); imports only stdlib or shipped."""
    with zipfile.ZipFile(built_fmu3(name)) as z:
        files = {n: z.read(n) for n in z.namelist()}
    src = REPO / "fmus"
    assert files[f"resources/{name}_fmu.py"] == (src / name / f"{name}_fmu.py").read_bytes()
    assert files[f"resources/{name}_model.py"] == (src / name / f"{name}_model.py").read_bytes()
    assert files[f"resources/{name}_slavebase.py"] == (src / "slavebase3.py").read_bytes()
    assert files[f"resources/{name}_slavecore.py"] == (src / "slavecore.py").read_bytes()
    assert files["resources/slavemodule.txt"].decode() == f"{name}_fmi3"
    assert "resources/pythonfmu3/fmi3slave.py" in files
    assert not [n for n in files if n.startswith("resources/pythonfmu/")]
    shipped = assert_self_contained(files, "pythonfmu3")
    assert shipped == {f"{name}_{part}" for part in ("fmi3", "model", "fmu", "slavebase",
                                                      "slavecore")}


def test_fmi3_has_its_own_folder_and_digest(monkeypatch, tmp_path):
    assert default_out_dir(3) != default_out_dir(2)
    assert default_out_dir(3).name == "fmus3"
    monkeypatch.setenv("GYROBOT_FMU3_DIR", str(tmp_path))
    assert default_out_dir(3) == tmp_path.resolve()
    assert all(source_digest(n, 3) != source_digest(n, 2) for n in NAMES)
    with pytest.raises(BuildError, match="allowed: 2, 3"):
        build_fmu("robot", tmp_path, fmi=4)


def test_command_line_builds_only_the_robot(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, str(REPO / "build_fmus.py"), "--fmi", "3",
                           "--only", "robot", "--out", str(out)],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "FMI 3.0" in proc.stdout
    assert sorted(p.name for p in out.iterdir()) == ["Robot.fmu", "Robot.fmu.sha256"]
    assert read_model_description(str(out / "Robot.fmu")).fmiVersion == "3.0"
    assert validate_fmu(str(out / "Robot.fmu")) == []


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
    """1 s at h = 1e-3 (1001 communication points), same parameters and inputs."""
    h, n = 1e-3, 1000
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
    ("controller", "law", "pid", "'fl', 'fl_chaos', 'torque_fl', 'torque_fl_chaos'"),
])
def test_unknown_choice_is_rejected_at_initialisation_in_fmi3(built_fmu3, name, variable,
                                                              value, allowed):
    """No Python exception reaches pythonfmu3 (see fmus/slavecore.py): fmi3ExitInitialization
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
