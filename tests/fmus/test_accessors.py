"""The slaves' value accessors (fmus/slavecore.py get_real / set_real): the names of each
value-reference sequence are resolved once and cached; what a host reads and writes must
be exactly what the attributes hold, for any sequence, order, repetition, beyond the
cache's size, for properties (the Controller's outputs) and through a built FMU."""

import math

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from fmus import slavecore
from fmus.controller.controller_fmu import Controller
from fmus.reference.reference_fmu import Reference
from fmus.robot.robot_fmu import Robot


def _vr(slave):
    return {v.name: v.value_reference for v in slave.vars.values()}


def _started(cls, **params):
    s = cls(instance_name="acc")
    for k, v in params.items():
        setattr(s, k, v)
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    s.exit_initialization_mode()
    return s


def test_get_real_returns_the_attributes_in_the_order_asked():
    s = _started(Reference, shape="circle")
    s.do_step(0.0, 0.25)
    vr = _vr(s)
    names = ["y_r", "x_r", "theta_r", "x_r", "omega_r_dot"]  # any order, repeated names
    got = s.get_real([vr[n] for n in names])
    assert got == [getattr(s, n) for n in names]
    assert got[1] == pytest.approx(math.cos(0.25), abs=1e-15)  # unit circle: x_r = cos t
    assert s.get_real([]) == []
    assert s.get_real([vr["x_r"]]) == [s.x_r]
    s.do_step(0.25, 0.25)  # the cached getter reads the current values, not old ones
    assert s.get_real([vr[n] for n in names]) == [getattr(s, n) for n in names]
    assert s.get_real([vr[n] for n in names])[1] == pytest.approx(math.cos(0.5), abs=1e-15)


def test_more_sequences_than_the_cache_holds_are_still_served():
    s = _started(Reference, shape="sine")
    s.do_step(0.0, 0.1)
    vr = _vr(s)
    outs = [n for n in ("x_r", "y_r", "theta_r", "v_r", "omega_r", "x_r_dot", "y_r_dot")]
    seqs = [[vr[outs[i % len(outs)]], vr[outs[(i // 7) % len(outs)]]] for i in range(49)]
    seqs += [[vr["x_r"]] * k for k in range(1, 40)]
    assert len(seqs) > slavecore._ACCESS_CACHE
    for seq in seqs:
        names = {v: n for n, v in vr.items()}
        assert s.get_real(seq) == [getattr(s, names[v]) for v in seq]
    assert len(s._real_getters) == slavecore._ACCESS_CACHE


def test_unknown_value_reference_is_a_key_error_as_before():
    s = _started(Robot)
    with pytest.raises(KeyError):
        s.get_real([10_000])
    with pytest.raises(KeyError):  # an output is not writable
        s.set_real([_vr(s)["x"]], [1.0])


def test_set_real_sets_the_inputs_named():
    s = _started(Robot)
    vr = _vr(s)
    s.set_real([vr["omega_cmd"], vr["v_cmd"]], [0.5, 2.0])
    assert (s.v_cmd, s.omega_cmd) == (2.0, 0.5)
    s.set_real([vr["omega_cmd"], vr["v_cmd"]], [-1.0, 3.0])  # cached sequence, new values
    assert (s.v_cmd, s.omega_cmd) == (3.0, -1.0)
    assert s._plain_inputs


def test_set_real_goes_through_a_property_input():
    class WithPropertyInput(Robot):
        seen = []

        @property
        def v_cmd(self):
            return self.__dict__.get("_v", 0.0)

        @v_cmd.setter
        def v_cmd(self, value):
            type(self).seen.append(value)
            self.__dict__["_v"] = value

    s = _started(WithPropertyInput)
    assert not s._plain_inputs
    vr = _vr(s)
    s.set_real([vr["v_cmd"], vr["omega_cmd"]], [1.25, 0.5])
    assert s.v_cmd == 1.25 and s.omega_cmd == 0.5
    assert WithPropertyInput.seen[-1] == 1.25


def test_controller_outputs_follow_its_inputs_through_the_cached_accessors():
    """The Controller's outputs are properties over its law's cache: reading them through
    the cached getter after new inputs gives the law re-evaluated for those inputs."""
    c = _started(Controller, law="fl")
    vr = _vr(c)
    outs = [vr["v_cmd"], vr["omega_cmd"], vr["e_x"], vr["e_y"]]
    c.set_real([vr["x_r"], vr["y_r"], vr["x"], vr["y"], vr["theta"]], [1.0, 0.0, 0.0, 0.0, 0.0])
    first = c.get_real(outs)
    assert first[2] == pytest.approx(1.0, abs=1e-15)  # e_x = cos(0)(1-0) + sin(0)(0-0)
    assert first[3] == pytest.approx(0.0, abs=1e-15)
    c.set_real([vr["x_r"], vr["y_r"], vr["x"], vr["y"], vr["theta"]],
               [0.0, 2.0, 0.0, 0.0, math.pi / 2])
    second = c.get_real(outs)
    assert second[2] == pytest.approx(2.0, abs=1e-15)  # e_x along the heading (+y)
    assert second[3] == pytest.approx(0.0, abs=1e-14)
    assert second == [c.v_cmd, c.omega_cmd, c.e_x, c.e_y]


def test_through_fmpy_repeated_reads_and_writes(built_fmu, tmp_path):
    """A host reading and writing the same sequences every step (the cached path) sees
    the same values as one reading each variable alone (a fresh sequence each time)."""
    path = built_fmu("robot")
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path), str(tmp_path / "u")),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="acc")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    outs = [vr[n] for n in ("x", "y", "theta", "v", "omega")]
    t, h = 0.0, 0.01
    for k in range(50):
        fmu.setReal([vr["v_cmd"], vr["omega_cmd"]], [1.0, 0.5 + 0.01 * k])
        fmu.doStep(t, h)
        t = (k + 1) * h
        together = fmu.getReal(outs)
        alone = [fmu.getReal([v])[0] for v in outs]
        assert together == alone
    # the unicycle under v = 1 and the omega ramp: theta = sum(omega_k h)
    assert together[2] == pytest.approx(sum(0.5 + 0.01 * k for k in range(50)) * h, rel=1e-12)
    fmu.terminate()
    fmu.freeInstance()
