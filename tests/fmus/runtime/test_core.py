"""The slaves' storage and value accessors (fmus/runtime/core.py): Real inputs and outputs
live in two lists (``_in``, ``_out``) behind a property per name; each value-reference
sequence is resolved once into a list slice (consecutive slots in order) or names. What a
host reads and writes must be exactly what the named attributes hold, for any sequence,
order, repetition, alternation, beyond the cache's size, for a subclass's own property,
for the Controller's lazily evaluated outputs, and through a built FMU."""

import math

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from fmus.controller.controller_fmu import Controller
from fmus.gyroscope import gyroscope_model
from fmus.gyroscope.gyroscope_fmu import Gyroscope
from fmus.reference import reference_model
from fmus.reference.reference_fmu import PARAMETERS as REFERENCE_PARAMETERS
from fmus.reference.reference_fmu import Reference
from fmus.robot import robot_model
from fmus.robot.robot_fmu import Robot
from fmus.runtime import core as slavecore
from fmus.runtime.fmi2 import GyrobotSlave, real_input, real_output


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
    assert s._in == [3.0, -1.0, 0.0, 0.0]  # IN_NAMES order: v_cmd, omega_cmd, tau1, tau2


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
    vr = _vr(s)
    assert s._real_at[vr["v_cmd"]] == (slavecore._ATTR, "v_cmd")   # its own property
    assert s._real_at[vr["omega_cmd"]] == (slavecore._IN, 1)        # still a list slot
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


def test_consecutive_slots_resolve_to_one_slice_others_to_names():
    s = _started(Reference, shape="circle")
    vr = _vr(s)
    outs = list(Reference.OUT_NAMES)
    run = [vr[n] for n in outs[2:9]]
    assert s._resolved(run, {}, False) == (slavecore._OUT, slice(2, 9))
    assert s._resolved([vr[n] for n in outs[3:1:-1]], {}, False) == \
        (slavecore._ATTR, (outs[3], outs[2]))                       # reversed: names
    assert s._resolved([vr["x_r"], vr["amplitude"]], {}, False) == \
        (slavecore._ATTR, ("x_r", "amplitude"))                     # output + parameter
    r = _started(Robot)
    rv = _vr(r)
    assert r._resolved([rv["tau1"], rv["tau2"]], {}, True) == (slavecore._IN, slice(2, 4))
    assert r._resolved([rv["tau2"], rv["x"]], {}, False) == (slavecore._ATTR, ("tau2", "x"))


def test_the_glue_unpacks_the_lists_in_their_declared_order():
    """Robot.step and Gyroscope._set_outputs move whole lists: their slot order must be
    the order the model functions take and return."""
    assert Robot.IN_NAMES == ("v_cmd", "omega_cmd", "tau1", "tau2")
    assert Robot.OUT_NAMES == ("x", "y", "theta", "v", "omega", "constraint_residual")
    # theta_ddddot is a property (computed when read); its slot stays unused
    assert Gyroscope.OUT_NAMES == ("theta", "theta_dot", "theta_ddot", "theta_dddot",
                                   "theta_ddddot")
    r = _started(Robot, x_start=0.5, y_start=-0.25, theta_start=0.3)
    r.v_cmd, r.omega_cmd = 1.5, 0.5
    r.do_step(0.0, 0.2)
    expected = robot_model.step("kinematic", 0.5, -0.25, 0.3, r.v_start, r.omega_start,
                                1.5, 0.5, 0.2, r.m, r.I, r.b, r.r)
    assert [getattr(r, n) for n in Robot.OUT_NAMES] == list(expected)
    g = _started(Gyroscope)
    p = gyroscope_model.params(**{k: getattr(g, k) for k in gyroscope_model.Params._fields})
    want = gyroscope_model.outputs(0.0, g.theta_start, g.theta_dot_start, p)
    assert (g.theta, g.theta_dot, g.theta_ddot, g.theta_dddot) == want
    assert g.theta_ddddot == gyroscope_model.snap(0.0, g.theta_start, g.theta_dot_start, p)


def _curve(s, t):
    """The reference's outputs at ``t`` from its model function (not through the slave)."""
    return reference_model.reference(t, **{n: getattr(s, n) for n in REFERENCE_PARAMETERS})


def test_alternating_sequences_and_a_caller_that_reuses_its_list():
    s = _started(Reference, shape="sine")
    s.do_step(0.0, 0.3)
    want = _curve(s, 0.3)
    vr = _vr(s)
    a = [vr["x_r"], vr["y_r"], vr["theta_r"]]
    b = [vr["v_r"], vr["x_r"]]
    for _ in range(3):  # what served one sequence must not serve the other one
        assert s.get_real(a) == [want["x_r"], want["y_r"], want["theta_r"]]
        assert s.get_real(b) == [want["v_r"], want["x_r"]]
    seq = [vr["x_r"], vr["y_r"]]
    assert s.get_real(seq) == [want["x_r"], want["y_r"]]
    seq[1] = vr["omega_r"]  # the same list object, changed by its caller
    assert s.get_real(seq) == [want["x_r"], want["omega_r"]]
    r = _started(Robot)
    rv = _vr(r)
    ins = [rv["v_cmd"], rv["omega_cmd"]]
    r.set_real(ins, [1.0, 2.0])
    ins[0] = rv["tau1"]
    r.set_real(ins, [3.0, 4.0])
    assert (r.v_cmd, r.omega_cmd, r.tau1) == (1.0, 4.0, 3.0)


def test_a_set_with_a_wrong_count_of_values_changes_nothing():
    r = _started(Robot)
    rv = _vr(r)
    for values in ([1.0], [1.0, 2.0, 3.0]):
        with pytest.raises(ValueError, match="2 value references, .* values"):
            r.set_real([rv["v_cmd"], rv["omega_cmd"]], values)
    assert r._in == [0.0, 0.0, 0.0, 0.0]
    r.set_real([rv["v_cmd"], rv["omega_cmd"]], [1.0, 2.0])  # now the sequence is cached
    with pytest.raises(ValueError, match="2 value references, 3 values"):
        r.set_real([rv["v_cmd"], rv["omega_cmd"]], [5.0, 6.0, 7.0])
    assert r._in == [1.0, 2.0, 0.0, 0.0]


def test_two_runs_read_in_turn_and_a_third():
    """Reads alternating between two runs of outputs (a host's every-step read and its
    recording-step read) and a third one now and then: always the current values."""
    s = _started(Reference, shape="lemniscate")
    vr = _vr(s)
    runs = [[vr[n] for n in Reference.OUT_NAMES[a:b]] for a, b in ((0, 11), (11, 13), (2, 5))]
    t = 0.0
    for k in range(12):
        s.do_step(t, 0.05)
        t += 0.05
        for run in ([runs[0], runs[1]] if k % 4 else [runs[0], runs[2], runs[1], runs[0]]):
            names = [n for n in Reference.OUT_NAMES if vr[n] in run]
            want = _curve(s, t)
            assert s.get_real(run) == [want[n] for n in names]


def test_a_class_that_defines_its_own_accessor_keeps_it_and_so_do_its_subclasses():
    class Own(Robot):
        def get_real(self, vrs):
            return ["own"] * len(vrs)

    class Below(Own):
        pass

    assert Below.get_real is Own.__dict__["get_real"]
    assert Below(instance_name="b").get_real([0, 1]) == ["own", "own"]
    r = _started(Below)
    r.set_real([_vr(r)["v_cmd"]], [2.5])  # the inherited set_real still serves
    assert r.v_cmd == 2.5 and r._in[0] == 2.5


def test_the_lists_are_updated_in_place_and_a_refused_step_restores_them():
    r = _started(Robot, x_start=1.0)
    ins, outs = r._in, r._out
    r.set_real([_vr(r)["v_cmd"]], [2.0])
    assert r.do_step(0.0, 0.1)
    good = list(outs)
    assert good[0] == pytest.approx(1.2, abs=1e-15)   # x = 1 + v h, heading 0
    r.v_cmd = math.inf
    assert not r.do_step(0.1, 0.1)                    # refused (Discard)
    assert r._in is ins and r._out is outs and outs == good


class _Huge(GyrobotSlave):
    """Two finite outputs whose sum overflows: not a reason to refuse a step."""

    INTERFACE = (real_input("u", "1", 1.0, "scale"), real_output("a", "1", "a"),
                 real_output("b", "1", "b"))

    def step(self, t, h):
        self._out[:] = [1e308 * self._in[0], 1e308 * self._in[0]]


def test_the_finite_check_after_a_step_is_exact():
    s = _started(_Huge)
    assert s.do_step(0.0, 1.0)  # 1e308 + 1e308 = inf, but each output is finite
    assert (s.a, s.b) == (1e308, 1e308)
    s.u = 10.0                  # now the outputs themselves are inf
    assert not s.do_step(1.0, 1.0)
    assert "non-finite outputs after the step: {'a': inf, 'b': inf}" in s.failure
    assert (s.a, s.b) == (1e308, 1e308)


def test_a_stepped_instance_is_freed_once_the_host_lets_go_of_it():
    """No reference cycle keeps a slave alive after its host drops it."""
    import gc
    import weakref

    s = _started(Robot)
    assert s.do_step(0.0, 0.1) and s.get_real([_vr(s)["x"]]) == [s.x]
    ref = weakref.ref(s)
    del s
    gc.collect()
    assert ref() is None


def test_value_references_as_a_numpy_array_or_a_tuple():
    """pythonfmu passes lists; a Python caller may pass a tuple or a numpy array."""
    import numpy as np

    s = _started(Reference, shape="circle")
    s.do_step(0.0, 0.5)
    vr = _vr(s)
    seq = [vr["x_r"], vr["y_r"]]
    want = [s.x_r, s.y_r]
    for form in (np.array(seq), tuple(seq), seq, np.array(seq)):
        assert s.get_real(form) == want
    r = _started(Robot)
    rv = _vr(r)
    ins = [rv["v_cmd"], rv["omega_cmd"]]
    r.set_real(ins, [1.0, 2.0])
    r.set_real(np.array(ins), np.array([3.0, 4.0]))
    r.set_real(tuple(ins), (5.0, 6.0))
    assert (r.v_cmd, r.omega_cmd) == (5.0, 6.0)
