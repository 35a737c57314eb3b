"""The FMU state of gyrobot's slaves (fmus/runtime/state.py), in-process and through a
built FMU's serialisation: a state taken, serialised to bytes, read back and set gives
the same next steps bit for bit, and a bad state never raises into pythonfmu."""

import collections
import math

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

from fmus.builder.build import build_fmu
from fmus.controller.controller_fmu import Controller
from fmus.gyroscope.gyroscope_fmu import Gyroscope
from fmus.reference.reference_fmu import Reference
from fmus.robot.robot_fmu import Robot
from fmus.runtime import state as fmustate

CASES = [(Reference, {"shape": "lemniscate"}), (Gyroscope, {}), (Robot, {"model": "dynamic"}),
         (Controller, {"law": "fl_chaos"})]


def _started(cls, params):
    s = cls(instance_name="st")
    for k, v in params.items():
        setattr(s, k, v)
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    s._in[:] = [0.2 + 0.01 * i for i in range(len(s._in))]
    s.exit_initialization_mode()
    assert s.failure is None
    return s


def _steps(s, k0, n, h=1e-2):
    rows = []
    for k in range(k0, k0 + n):
        s._in[:] = [0.2 + 0.05 * math.sin(k + i) for i in range(len(s._in))]
        s._due = s._due_on_set
        assert s.do_step(k * h, h) is not False
        rows.append(repr(s.get_real(sorted(s._real_at))) + repr(s.get_integer(s._int_names)))
    return rows


@pytest.mark.parametrize(("cls", "params"), CASES, ids=[c.__name__ for c, _ in CASES])
def test_a_serialised_state_restores_the_next_steps_bit_for_bit(cls, params):
    s = _started(cls, params)
    _steps(s, 0, 3)
    data = cls._fmu_state_to_bytes(s._get_fmu_state())
    assert data and isinstance(data, bytes)
    first = _steps(s, 3, 3)
    assert len(set(first)) == 3
    s._set_fmu_state(cls._fmu_state_from_bytes(data))
    assert _steps(s, 3, 3) == first


def test_the_state_is_a_copy_and_holds_the_private_state():
    s = _started(Controller, {"law": "fl"})
    _steps(s, 0, 2)
    state = s._get_fmu_state()
    assert {"_in", "_out", "_ext", "_t", "_cache", "failure", "law"} <= set(state)
    assert not set(state) & fmustate.NOT_STATE
    ext = s._ext
    _steps(s, 2, 2)
    assert state["_ext"] == ext != s._ext
    assert state["_out"] is not s._out


def test_bytes_keep_tuples_dicts_and_every_float():
    state = {"a": (1.0, None, (0.1, -0.0)), "b": [math.inf, 5e-324, 1 / 3],
             "c": {"k": (True, 2)}, "d": "x"}
    back = fmustate.state_from_bytes(fmustate.state_to_bytes(state))
    assert back == state and isinstance(back["a"][2], tuple)
    assert math.copysign(1.0, back["a"][2][1]) == -1.0
    point = collections.namedtuple("Point", "x y")(0.5, [1.0])
    back = fmustate.state_from_bytes(fmustate.state_to_bytes({"p": point}))["p"]
    assert (back.x, back.y, type(back).__name__) == (0.5, [1.0], "Point")
    nan = fmustate.state_from_bytes(fmustate.state_to_bytes({"n": math.nan}))["n"]
    assert math.isnan(nan)


def test_a_bad_state_is_logged_and_refuses_the_next_steps_without_raising():
    s = _started(Robot, {})
    assert Robot._fmu_state_from_bytes(b"not json") is None
    s._set_fmu_state(None)
    assert s.failure is not None and "FMU state not set" in s.failure
    assert any("could not set the FMU state" in m.msg for m in s.log_queue)
    assert s.do_step(0.0, 0.1) is False
    assert Robot._fmu_state_to_bytes({"x": object()}) == b""


@pytest.mark.parametrize("fmi", [2, 3])
def test_a_built_fmu_serialises_and_restores_its_state(fmi, fmu_dir, fmu3_dir):
    """Through fmpy on the built robot: fmi2SerializeFMUstate / DeSerialize (FMI 3.0
    fmi3SerializeFMUState / DeserializeFMUState), then set: the next step repeats."""
    path = build_fmu("robot", fmu3_dir if fmi == 3 else fmu_dir, fmi=fmi)
    md = read_model_description(str(path))
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = (FMU3Slave if fmi == 3 else FMU2Slave)(
        guid=md.guid, unzipDirectory=extract(str(path)), instanceName="r",
        modelIdentifier=md.coSimulation.modelIdentifier)
    fmu.instantiate()
    get = fmu.getFloat64 if fmi == 3 else fmu.getReal
    if fmi == 2:
        fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    (fmu.setFloat64 if fmi == 3 else fmu.setReal)([vr["v_cmd"], vr["omega_cmd"]], [1.0, 0.5])
    fmu.exitInitializationMode()
    outs = [vr[n] for n in ("x", "y", "theta")]
    fmu.doStep(0.0, 0.1)
    state = fmu.getFMUState()
    data = fmu.serializeFMUState(state) if fmi == 3 else fmu.serializeFMUstate(state)
    fmu.doStep(0.1, 0.1)
    after = get(outs)
    back = fmu.deserializeFMUState(data) if fmi == 3 else fmu.deSerializeFMUstate(data)
    fmu.setFMUState(back)
    fmu.doStep(0.1, 0.1)
    assert get(outs) == after
    assert after[0] == pytest.approx(2 * math.sin(0.1), abs=1e-15)  # arc of radius 2
    for st in (state, back):
        fmu.freeFMUState(st)
    fmu.terminate()
    fmu.freeInstance()
