"""The compiled stepping loop (orchestrator/cosim/native/_stepper.c and _loop.h through
orchestrator/cosim/native/loop.py and lib.py).

It must run exactly the steps of the reference loop (orchestrator/cosim/loop.py): the
reference here is always the reference ("python") loop on the same system, and the comparison is
bit for bit (every recorded column's bytes, not a tolerance). Failures must come back
as the same Failure (instance, call, time, status, message) with the same rows kept.
FMI 3.0 FMUs, alone and mixed with FMI 2.0 ones, take the same test (Float64, Int32 and
one-byte Boolean channels, terminateSimulation, Fatal). Where the native loop cannot run
a plan (mock slaves, bound calls replaced after bind(), Gauss-Seidel refreshes before a
slot, GYROBOT_NATIVE=0, a stale build) the Python loop runs and ``metadata["loop"]`` says
so.
"""

import contextlib
import copy
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from orchestrator import load_experiment, load_system, run_system
from orchestrator.cosim.ending import Ended
from orchestrator.cosim.execution import initialised
from orchestrator.cosim.fmi2 import FMUSlave
from orchestrator.cosim.loop import run_loop
from orchestrator.cosim.native import lib as native
from orchestrator.cosim.native.loop import compile_plan, run_native
from orchestrator.cosim.observers import Observer, Recorder, StepRecorder
from orchestrator.cosim.slave import SIDES
from orchestrator.errors import RunFailedError
from tests import mocks
from tests.systems import loop_system

REPO = Path(__file__).resolve().parents[3]
CIRCLE = yaml.safe_load((REPO / "experiments" / "closed_loop_circle.yaml").read_text())
TABLE1 = REPO / "experiments" / "paper_table1.yaml"


@pytest.fixture(autouse=True)
def _native_not_switched_off(monkeypatch):
    """Every test starts with the native loop allowed (whatever the developer's shell)."""
    monkeypatch.delenv("GYROBOT_NATIVE", raising=False)


def circle(stop=0.24, algorithm="gauss-seidel", params=None, multiples=None, order=None,
           record=None) -> dict:
    """experiments/closed_loop_circle.yaml (h = 1e-3 s, recorded every 10 steps), shortened;
    ``params``: {instance: {parameter: value}}, ``multiples``: {instance: step_multiple}."""
    cfg = copy.deepcopy(CIRCLE)
    cfg["simulation"].update(stop=stop, algorithm=algorithm)
    if order is not None:
        cfg["simulation"]["order"] = list(order)
    for name, values in (params or {}).items():
        cfg["components"][name].setdefault("parameters", {}).update(values)
    for name, m in (multiples or {}).items():
        cfg["components"][name]["step_multiple"] = m
    if record is not None:
        cfg["record"]["variables"] = list(record)
    return cfg


def failure_fields(res):
    f = res.failure
    return None if f is None else (f.instance, f.call, f.time, f.status, f.message)


def assert_bit_identical(a: pd.DataFrame, b: pd.DataFrame) -> None:
    """Same columns, dtypes and values, and the same bytes in every column (so -0.0 vs
    0.0 or two NaN payloads would differ too)."""
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    for col in a.columns:
        x, y = np.ascontiguousarray(a[col].to_numpy()), np.ascontiguousarray(b[col].to_numpy())
        assert x.tobytes() == y.tobytes(), col


def run_both(system):
    """Run ``system`` by the native loop (auto) and by the Python loop: the loops that ran
    are the ones asked for, and the results are the same (status, failure, rows, the
    FMUs' log messages). Returns (native result, python result)."""
    nat = run_system(system)
    py = run_system(system, native=False)
    assert nat.metadata["loop"] == "native", nat.message
    assert py.metadata["loop"] == "python", py.message
    assert nat.status == py.status, (nat.message, py.message)
    assert failure_fields(nat) == failure_fields(py)
    assert nat.metadata["failure"] == py.metadata["failure"]
    assert nat.ended == py.ended
    assert_bit_identical(nat.dataframe, py.dataframe)
    assert nat.messages == py.messages
    return nat, py


@pytest.fixture(scope="module")
def circle_runs(fmu_dir):
    """``circle_runs(algorithm)`` -> (system, native result, python result) of
    ``circle(algorithm=algorithm)`` through :func:`run_both` (its checks made once), run
    once per module: several tests need exactly that run (the loops' equality, the
    schemes' difference, the reference a decimated or wrapped run differs from or equals)
    and each run of the 4-FMU loop costs about 0.1-0.2 s of CPU."""
    done = {}

    def get(algorithm):
        if algorithm not in done:
            system = load_system(circle(algorithm=algorithm), fmu_dir=fmu_dir)
            done[algorithm] = (system, *run_both(system))
        return done[algorithm]

    return get


@contextlib.contextmanager
def session(system, slaves=None):
    """``initialised`` with the system's Recorder: yields (plan, recorder)."""
    rec = Recorder.of(system)
    with initialised(system, slaves, [rec]) as p:
        yield p, rec


def recorded(rec):
    return rec.real[:rec.rows].copy(), rec.int[:rec.rows].copy()


def assert_same_records(a, b):
    assert a[0].shape == b[0].shape and a[1].shape == b[1].shape
    assert a[0].tobytes() == b[0].tobytes()
    assert a[1].tobytes() == b[1].tobytes()


# -- 1. the build ---------------------------------------------------------------------------------

def test_native_loop_is_built_and_loadable():
    """CI has a C compiler: a missing or stale build fails here, it is not skipped."""
    assert native.available(), native.unavailable_reason()
    assert native.unavailable_reason() is None
    assert native.enabled()


# -- 2. bit-identical results ------------------------------------------------------------------

@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi", "jacobi-libcosim"])
def test_circle_bit_identical(circle_runs, algorithm):
    system, nat, py = circle_runs(algorithm)  # run_both: the two loops, bit for bit
    assert system.n_steps == 240 and system.record_every == 10
    assert nat.ok, nat.message
    df = nat.dataframe
    assert len(df) == 25 and df["time"].iloc[-1] == 0.24
    assert df["robot.x"].nunique() > 20  # a trajectory, not constants
    assert np.isfinite(df.drop(columns="controller.singular_steps").to_numpy()).all()


def test_algorithms_differ(circle_runs):
    """The comparison above can fail: the three schemes give different bits."""
    frames = {a: circle_runs(a)[1].dataframe for a in ("gauss-seidel", "jacobi",
                                                        "jacobi-libcosim")}
    gs, jac, lib = (frames[a]["robot.x"].to_numpy() for a in frames)
    assert not np.array_equal(gs, jac) and not np.array_equal(jac, lib)


def test_recorded_only_outputs_with_the_integer_singular_steps(circle_runs):
    """controller.* is recorded and mostly connected to nothing: e_x ... and the Integer
    singular_steps are read by pull_recorded only on recorded steps."""
    system, nat, _ = circle_runs("gauss-seidel")  # run_both: the loops agree
    with session(system) as (p, rec):
        c = p.names.index("controller")
        assert p.slave_plans[c].has_recorded
        assert "controller.singular_steps" in rec.int_names
        nat_calls = p.slaves[c].native_calls()
        assert nat_calls is not None and len(nat_calls["pull_recorded"]) == 2  # Real, Integer
    assert nat.dataframe["controller.singular_steps"].dtype == np.int32


DECIMATED = {"gyroscope": 4, "robot": 2, "controller": 3}  # 240 steps; a row every 10


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi", "jacobi-libcosim"])
def test_decimation_bit_identical(fmu_dir, circle_runs, algorithm):
    system = load_system(circle(algorithm=algorithm, multiples=DECIMATED), fmu_dir=fmu_dir)
    assert {n: c.step_multiple for n, c in system.components.items()} == \
        {"reference": 1, **DECIMATED}
    assert system.record_every == 10 and 10 % DECIMATED["controller"]
    with session(system) as (p, rec):
        loop = compile_plan(p, [rec])
        assert loop is not None
        assert {p.names[loop.c.seq[j].index]: loop.c.seq[j].m for j in range(4)} == \
            {"reference": 1, **DECIMATED}
    nat, _ = run_both(system)
    assert nat.ok, nat.message
    # the decimation took effect: it changes the trajectory
    plain = circle_runs(algorithm)[1]
    assert not np.array_equal(plain.dataframe["robot.x"], nat.dataframe["robot.x"])


def _table1(fmu_dir, case):
    exp = load_experiment(TABLE1, overrides={"simulation.stop": 1.0}, fmu_dir=fmu_dir)
    return next(c.system for c in exp.cases if c.id == case)


@pytest.mark.parametrize("make, singular_at_least", [
    # the paper's fl_chaos on the sine wave (Table 1): a regularised step within 1 s
    (lambda d: _table1(d, "fl_chaos_sine"), 1),
    # fl with the floor eps raised above |xi| ~ v_r = 1 m/s: most steps regularised
    (lambda d: load_system(circle(stop=1.0, algorithm="jacobi",
                                  params={"controller": {"eps": 1.5}}), fmu_dir=d), 500),
], ids=["fl_chaos_sine", "fl_circle_eps_1.5_jacobi"])
def test_regularised_control_law_bit_identical(fmu_dir, make, singular_at_least):
    system = make(fmu_dir)
    assert system.n_steps == 1000
    nat, _ = run_both(system)
    assert nat.ok, nat.message
    steps = nat.dataframe["controller.singular_steps"].to_numpy()
    assert steps[-1] >= singular_at_least and (np.diff(steps) >= 0).all()


#: an FMI 2.0 fixture with Integer and Boolean inputs and outputs (no gyrobot FMU has
#: integer-like inputs); written and built by the test file itself
PARITY2 = """
from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer


class Parity2(Fmi2Slave):
    description = "Integer and Boolean channels (test fixture of test_native.py)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.n_in = 0
        self.b_in = False
        self.flips = 0
        out, disc = Fmi2Causality.output, Fmi2Variability.discrete
        self.register_variable(Integer("n_in", causality=Fmi2Causality.input,
                                       variability=disc))
        self.register_variable(Boolean("b_in", causality=Fmi2Causality.input,
                                       variability=disc))
        self.register_variable(Integer("n_out", causality=out, variability=disc,
                                       getter=lambda: 3 * self.n_in + self.flips))
        self.register_variable(Boolean("odd", causality=out, variability=disc,
                                       getter=lambda: self.n_in % 2 == 1))
        self.register_variable(Integer("flips", causality=out, variability=disc))

    def do_step(self, current_time, step_size):
        self.flips += 1 if self.b_in else 0
        return True
"""


@pytest.fixture(scope="module")
def parity2_fmu(tmp_path_factory):
    from pythonfmu.builder import FmuBuilder

    folder = tmp_path_factory.mktemp("parity2")
    script = folder / "parity2.py"
    script.write_text(PARITY2)
    return Path(FmuBuilder.build_FMU(script, dest=folder / "out"))


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_integer_and_boolean_channels_bit_identical(fixture_fmu, parity2_fmu, algorithm):
    """Integer and Boolean connections (the Integer store, fmi2SetInteger/Boolean from the
    gathered int32 buffer): a.count -> p.n_in -> q.n_in, p.odd -> q.b_in."""
    doc = loop_system(fixture_fmu, algorithm=algorithm, stop=1.2,
                      record={"variables": ["a.y", "a.count", "p.*", "q.*"]})
    for n in ("p", "q"):
        doc["components"][n] = {"fmu": str(parity2_fmu), "validate": False}
    doc["components"]["q"]["step_multiple"] = 3
    doc["connections"] += ["a.count -> p.n_in", "p.n_out -> q.n_in", "p.odd -> q.b_in"]
    system = load_system(doc)
    with session(system) as (p, rec):
        q = p.names.index("q")
        assert p.slave_plans[q].in_int_idx.size == 2  # one Integer, one Boolean input
        assert [len(p.slaves[q].native_calls()[side]) for side in ("push", "pull")] == [2, 0]
    nat, _ = run_both(system)
    assert nat.ok, nat.message
    df = nat.dataframe
    assert df["a.count"].tolist() == list(range(25))
    assert df["p.odd"].nunique() == 2 and df["q.flips"].iloc[-1] > 0
    assert df["q.n_out"].nunique() > 5


def test_jacobi_feedthrough_refresh(fmu_dir, circle_runs):
    """Jacobi refreshes the feedthrough controller at the end of every step (p.refresh):
    the compiled plan carries it, and runs it bit for bit as the Python loop (run_both,
    in circle_runs); jacobi-libcosim has no refresh."""
    system = circle_runs("jacobi")[0]
    with session(system) as (p, rec):
        assert [p.names[i] for i in p.refresh] == ["controller"]
        assert not any(p.pre.values())
        loop = compile_plan(p, [rec])
        assert loop is not None and loop.c.jacobi == 1 and loop.c.n_refresh == 1
        assert loop.c.refresh[0].index == p.names.index("controller")
    with session(load_system(circle(algorithm="jacobi-libcosim"), fmu_dir=fmu_dir)) as (p, rec):
        assert p.refresh == []


# -- 3. failures ---------------------------------------------------------------------------------

def _loop(fixture_fmu, m=1, **kw):
    """The fixture loop a <-> g (tests/systems.py); ``m``: a's step_multiple."""
    doc = loop_system(fixture_fmu, **kw)
    doc["components"]["a"]["step_multiple"] = m
    return load_system(doc)


def _alone(fixture_fmu, a, interval, m=1):
    """a and g unconnected: every output recorded only (read on recorded steps)."""
    return _loop(fixture_fmu, m=m, a=a, connections=[],
                 record={"variables": ["a.y", "a.count", "g.y", "g.echo"],
                         "interval": interval})


DISCARD = {"fail_at": 0.5, "fail_mode": 1}
FATAL = {"fail_at": 0.5, "fail_mode": 2}
NAN = {"fail_at": 0.5, "fail_mode": 3}

FAILURES = [  # (case, system maker, m of a, instance, call, status, time, rows)
    ("discard", lambda fx: _loop(fx, a=DISCARD), 1, "a", "fmi2DoStep", "discard", 0.5, 11),
    ("exception (fatal)", lambda fx: _loop(fx, a=FATAL), 1, "a", "fmi2DoStep", "fatal", 0.5,
     11),
    ("NaN", lambda fx: _loop(fx, a=NAN), 1, "a", "NaN check", "non-finite output", 0.55, 11),
    # g.y = 1e308 a.y, a.y += h * 1e308 * g.y: inf after the first step
    ("inf", lambda fx: _loop(fx, a={"gain": 1e308}, g={"k": 1e308}), 1, None, "NaN check",
     "non-finite output", 0.05, 1),
    ("discard, jacobi", lambda fx: _loop(fx, a=DISCARD, algorithm="jacobi"), 1, "a",
     "fmi2DoStep", "discard", 0.5, 11),
    ("NaN, jacobi", lambda fx: _loop(fx, a=NAN, algorithm="jacobi"), 1, None, "NaN check",
     "non-finite output", 0.55, 11),
    ("discard, jacobi-libcosim", lambda fx: _loop(fx, a=DISCARD, algorithm="jacobi-libcosim"),
     1, "a", "fmi2DoStep", "discard", 0.5, 11),
    # a steps at even k (k = 10 starts at t = 0.5); a row every 3 steps: q = 0, 3, 6, 9
    ("discard, decimated", lambda fx: _loop(fx, m=2, a=DISCARD, stop=1.2,
                                            record={"interval": 0.15}),
     2, "a", "fmi2DoStep", "discard", 0.5, 4),
    # a's NaN from its step k = 10 is read when that step ends, at q = 12 (t = 0.6)
    ("NaN, decimated", lambda fx: _loop(fx, m=2, a=NAN), 2, "a", "NaN check",
     "non-finite output", 0.6, 12),
    ("NaN, decimated, jacobi", lambda fx: _loop(fx, m=2, a=NAN, algorithm="jacobi"), 2, "a",
     "NaN check", "non-finite output", 0.6, 12),
    # at the last step: the time is stop exactly (0.3, not 3 * 0.1 = 0.30000000000000004)
    ("NaN, last step", lambda fx: _loop(fx, a={**NAN, "fail_at": 0.2}, stop=0.3, step=0.1), 1,
     "a", "NaN check", "non-finite output", 0.3, 3),
    # recorded-only output: found at the next recorded step (a row every 4: q = 12, t = 0.6)
    ("NaN, recorded only", lambda fx: _alone(fx, NAN, 0.2), 1, "a", "NaN check",
     "non-finite output", 0.6, 3),
    # ... a with step_multiple 2 and a row every 5 steps: read at q = 4, 10, 14 (t = 0.7)
    ("NaN, recorded only, decimated", lambda fx: _alone(fx, NAN, 0.25, m=2), 2, "a",
     "NaN check", "non-finite output", 0.7, 3),
]


@pytest.mark.parametrize("case, make, m, instance, call, status, t_fail, rows", FAILURES,
                         ids=[c[0] for c in FAILURES])
def test_run_failure_same_in_both_loops(fixture_fmu, case, make, m, instance, call, status,
                                        t_fail, rows):
    system = make(fixture_fmu)
    assert system.components["a"].step_multiple == m
    nat, _ = run_both(system)
    assert nat.status == "failed"
    f = nat.failure
    assert (f.call, f.status) == (call, status), str(f)
    assert instance is None or f.instance == instance
    assert f.time == pytest.approx(t_fail, abs=1e-12)
    if case == "NaN, last step":
        assert f.time == system.stop == 0.3
    assert len(nat.dataframe) == rows
    assert np.isfinite(nat.dataframe.select_dtypes("number").to_numpy()).all()


def test_gyroscope_wall_same_in_both_loops(built_fmu):
    """A discard of the real Gyroscope FMU in its first step (tests/fmus: the wall)."""
    doc = {"name": "wall", "components": {"gyroscope": {
        "fmu": str(built_fmu("gyroscope")),
        "parameters": {"theta_start": 3.14, "theta_dot_start": 3.0e4}}},
        "simulation": {"stop": 0.1, "step": 0.001}}
    nat, _ = run_both(load_system(doc))
    f = nat.failure
    assert (f.instance, f.call, f.status, f.time) == ("gyroscope", "fmi2DoStep", "discard",
                                                      0.0)
    assert "reached the wall" in f.message and len(nat.dataframe) == 1


def test_failure_in_the_closed_loop_same_in_both_loops(fmu_dir):
    """The 4-FMU loop, Jacobi with the controller refreshed, the robot decimated: the
    gyroscope (almost no wall potential, no damping, no forcing) coasts into its wall at
    theta = pi - 1e-3 after (3.1406 - 3.0) / 5 = 28 ms."""
    gyro = {"theta_start": 3.0, "theta_dot_start": 5.0, "alpha1_sq": 1e-8, "c1": 0.0,
            "c2": 0.0, "f": 0.0}
    system = load_system(circle(algorithm="jacobi", multiples={"robot": 2},
                                params={"gyroscope": gyro}), fmu_dir=fmu_dir)
    nat, _ = run_both(system)
    f = nat.failure
    assert nat.status == "failed"
    assert (f.instance, f.call, f.status) == ("gyroscope", "fmi2DoStep", "discard")
    assert f.time == pytest.approx(0.028, abs=1e-12) and "reached the wall" in f.message
    assert len(nat.dataframe) == 3  # t = 0, 0.01, 0.02


def test_interrupt_same_in_both_loops(fmu_dir, monkeypatch):
    """A SIGINT recorded (orchestrator.interrupt) after 100 of 240 steps: both loops stop
    at the same chunk boundary with the same failure and rows."""
    import signal

    from orchestrator import interrupt

    class Progress:
        def start(self, total):
            self.total = total

        def update(self, k):
            if k >= 100:
                monkeypatch.setattr(interrupt, "_pending", signal.SIGINT)

        def close(self):
            pass

    system = load_system(circle(algorithm="jacobi"), fmu_dir=fmu_dir)
    out = {}
    for use_native in (None, False):
        monkeypatch.setattr(interrupt, "_pending", None)
        out[use_native] = run_system(system, progress=Progress(), native=use_native)
    nat, py = out[None], out[False]
    assert (nat.metadata["loop"], py.metadata["loop"]) == ("native", "python")
    assert nat.status == py.status == "interrupted"
    assert failure_fields(nat) == failure_fields(py)
    assert (nat.failure.call, nat.failure.time) == ("SIGINT", pytest.approx(0.1))
    assert len(nat.dataframe) == 11
    assert_bit_identical(nat.dataframe, py.dataframe)


# -- 4. fallbacks to the Python loop -------------------------------------------------------

def _mock_system():
    comps = {"ramp": mocks.Ramp("ramp"), "delay": mocks.Delay("delay")}
    cfg = {"components": {n: {"fmu": "mock"} for n in comps},
           "connections": ["ramp.y -> delay.u"],
           "simulation": {"start": 0.0, "stop": 1.0, "step": 0.1}}
    return load_system(cfg, models={n: s.model for n, s in comps.items()}), comps


def test_mock_slaves_run_the_python_loop():
    system, comps = _mock_system()
    res = run_system(system, slaves=comps)
    assert res.ok and res.metadata["loop"] == "python"
    np.testing.assert_allclose(res.dataframe["ramp.y"], res.dataframe["time"], atol=1e-12)


def test_native_true_on_a_mock_plan_raises():
    system, comps = _mock_system()
    with session(system, comps) as (p, rec):
        assert compile_plan(p, [rec]) is None
        with pytest.raises(ValueError, match="not every slave is an FMU"):
            run_loop(p, [rec], native=True)
        assert rec.rows == 1  # nothing stepped
        assert run_loop(p, [rec]) == "python" and p.loop == "python" and rec.rows == 11


@pytest.mark.parametrize("value, loop", [("0", "python"), ("off", "python"), ("Off", "python"),
                                         ("FALSE", "python"),
                                         ("false", "python"), ("1", "native")])
def test_gyrobot_native_env(fixture_fmu, monkeypatch, value, loop):
    system = load_system(loop_system(fixture_fmu))
    reference = run_system(system, native=False)
    monkeypatch.setenv("GYROBOT_NATIVE", value)
    assert native.enabled() is (loop == "native")
    res = run_system(system)
    assert res.ok and res.metadata["loop"] == loop
    assert_bit_identical(res.dataframe, reference.dataframe)
    # asking for it explicitly still runs it: native=True means native or ValueError
    assert run_system(system, native=True).metadata["loop"] == "native"


def test_wrapped_do_step_runs_the_python_loop(circle_runs, monkeypatch):
    """A do_step replaced after bind() (a profiler, fault injection) must be called: the
    native loop would bypass it, so the Python loop runs (and calls it every step)."""
    system, reference, _ = circle_runs("gauss-seidel")
    assert reference.metadata["loop"] == "native"
    calls = []
    original = FMUSlave.bind

    def bind(self, *args, **kwargs):
        original(self, *args, **kwargs)
        if self.name == "controller":
            step = self.do_step

            def do_step(t, h, no_set_prior=1):
                calls.append(t)
                return step(t, h, no_set_prior)

            self.do_step = do_step

    monkeypatch.setattr(FMUSlave, "bind", bind)
    res = run_system(system)
    assert res.metadata["loop"] == "python"
    assert len(calls) == system.n_steps
    assert_bit_identical(res.dataframe, reference.dataframe)
    with session(system) as (p, rec):
        c = p.names.index("controller")
        assert p.slaves[c].native_calls() is None
        assert all(p.slaves[i].native_calls() is not None for i in range(4) if i != c)
        assert compile_plan(p, [rec]) is None


@pytest.mark.parametrize("attr", SIDES)
def test_replaced_transfer_calls_are_seen(fmu_dir, attr):
    system = load_system(circle(), fmu_dir=fmu_dir)
    with session(system) as (p, rec):
        s = p.slaves[p.names.index("controller")]
        assert s.native_calls() is not None
        fn = getattr(s, attr)
        setattr(s, attr, lambda: fn())
        assert s.native_calls() is None and compile_plan(p, [rec]) is None


def test_gauss_seidel_refresh_before_a_slot_runs_the_python_loop(fmu_dir):
    """The controller (feedthrough) stepped before its sources: the robot's inputs need a
    refresh of the controller first (p.pre), which only the Python loop does."""
    order = ["controller", "reference", "gyroscope", "robot"]
    system = load_system(circle(order=order), fmu_dir=fmu_dir)
    assert system.order == order
    with session(system) as (p, rec):
        assert p.pre[p.names.index("robot")] == [p.names.index("controller")]
        assert compile_plan(p, [rec]) is None
        with pytest.raises(ValueError, match="refresh before a slot"):
            run_loop(p, [rec], native=True)
    res = run_system(system)
    assert res.ok and res.metadata["loop"] == "python"


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi", "jacobi-libcosim"])
@pytest.mark.parametrize("fmi3", [("reference",), ("robot", "controller"),
                                  ("reference", "gyroscope", "robot", "controller")],
                         ids=lambda m: "+".join(m))
def test_fmi3_and_mixed_bit_identical(fmu_dir, fmi3, algorithm):
    """FMI 3.0 FMUs (fmi3Get/SetFloat64 with nValues, fmi3DoStep with its flags), alone
    and mixed with FMI 2.0 ones: the compiled loop runs them, bit for bit as the Python
    loop."""
    cfg = circle(stop=0.1, algorithm=algorithm)
    for name in fmi3:
        cfg["components"][name]["fmu"] = f"{name}@fmi3"
    system = load_system(cfg, fmu_dir=fmu_dir)
    assert {n for n, c in system.components.items()
            if c.model.fmi_version.startswith("3.")} == set(fmi3)
    nat, _ = run_both(system)
    assert nat.ok, nat.message


@pytest.fixture(scope="module")
def parity3_fmu(tmp_path_factory):
    from pythonfmu3.builder import FmuBuilder

    out = tmp_path_factory.mktemp("parity3")
    return Path(FmuBuilder.build_FMU(REPO / "tests" / "fixtures" /
                                     "parity3.py", dest=out))


def parity3_system(fixture_fmu, parity3_fmu, stop=0.021, algorithm="gauss-seidel", **p_params):
    """ramp (FMI 2.0, Integer count) -> p (FMI 3.0 Int32/Boolean) -> q, q decimated x3."""
    return {"components": {
        "ramp": {"fmu": str(fixture_fmu("ramp_integrator.py")), "validate": False},
        "p": {"fmu": str(parity3_fmu), "parameters": p_params},
        "q": {"fmu": str(parity3_fmu), "step_multiple": 3}},
        "connections": ["ramp.count -> p.n_in", "p.n_out -> q.n_in", "p.odd -> q.b_in"],
        "simulation": {"stop": stop, "step": 0.001, "algorithm": algorithm},
        "record": {"variables": ["ramp.count", "p.*", "q.*"]}}


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_fmi3_int32_and_boolean_channels_bit_identical(fixture_fmu, parity3_fmu, algorithm):
    """FMI 3.0 Booleans are one-byte bools: the compiled loop converts them from and to the
    master's int32 store (fmi3SetBoolean from q's gathered inputs, fmi3GetBoolean into
    p's outputs), as the Python loop's numpy copies do."""
    system = load_system(parity3_system(fixture_fmu, parity3_fmu, algorithm=algorithm))
    with session(system) as (p, rec):
        kinds = {side: [c[4] for c in p.slaves[p.names.index(n)].native_calls()[side]]
                 for n, side in (("p", "pull"), ("q", "push"))}
    assert kinds == {"pull": [native.FMI3, native.FMI3_GET_BOOLEAN],
                     "push": [native.FMI3, native.FMI3_SET_BOOLEAN]}
    nat, _ = run_both(system)
    assert nat.ok, nat.message
    df = nat.dataframe
    # p.n_in = ramp.count = k at row k (Gauss-Seidel), k - 1 (Jacobi): 22 rows
    assert df["p.odd"].sum() == (11 if algorithm == "gauss-seidel" else 10)
    assert df["q.not_b"].nunique() == 2 and df["q.n_out"].max() > 0


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_fmi3_terminate_flag_ends_the_run_in_both_loops(fixture_fmu, parity3_fmu, algorithm):
    """fmi3DoStep returns fmi3OK with terminateSimulation set and logs nothing: an
    FMU-requested end (issue 15; before, a failure). The compiled loop stops after p's
    step, the Python loop finishes that step (q, which ends its decimated step there, and
    the reads and the row at t_9 = 0.009 s), and the run ends "ok" at t_9: the rows are
    bit for bit those of the same system stopped at 0.009 s without the request (but the
    time of the last row), in both loops. (pythonfmu3 cannot set earlyReturn; that flag
    takes the failure path.)"""
    plain = run_system(load_system(parity3_system(fixture_fmu, parity3_fmu, stop=0.009,
                                                  algorithm=algorithm)))
    for warn_at in (-1.0, 0.003):  # a warning of an earlier step is not this step's reason
        system = load_system(parity3_system(fixture_fmu, parity3_fmu, terminate_at=0.008,
                                            warn_at=warn_at, algorithm=algorithm))
        nat, py = run_both(system)
        assert nat.ok and nat.failure is None
        t9 = 9 * 0.001  # t0 + k h, k = 9 (the plain run's last row is its stop, 0.009)
        assert nat.ended == py.ended == Ended("p", "fmi3DoStep", t9)
        assert nat.metadata["ended_by"] == {"instance": "p", "call": "fmi3DoStep",
                                            "time": t9, "complete": True}
        assert nat.message == nat.metadata["message"] == (
            "ended by p at t=0.009 s (fmi3DoStep requested the end of the simulation)")
        assert len(nat.dataframe) == 10 and nat.columns["time"][-1] == t9
        assert_bit_identical(nat.dataframe.iloc[:, 1:], plain.dataframe.iloc[:, 1:])
        assert nat.messages["p"][-1] == (2, "gyrobot",  # 2: discard, below error
                                         "fmi3DoStep at t=0.008 s set terminateSimulation")
        assert any("fixture warning" in m[2] for m in nat.messages["p"]) == (warn_at > 0)


def test_fmi3_fatal_same_in_both_loops(fixture_fmu, parity3_fmu):
    """The fixture raises in its step at t = 0.005 (pythonfmu3: fmi3Fatal): same failure,
    same rows; the instance is marked fatal (never freed) in both."""
    system = load_system(parity3_system(fixture_fmu, parity3_fmu, raise_at=0.005))
    nat, _ = run_both(system)
    f = nat.failure
    assert (f.instance, f.call, f.time, f.status) == ("p", "fmi3DoStep", 0.005, "fatal")
    assert len(nat.dataframe) == 6


# -- 5. a stale build ---------------------------------------------------------------------------

def test_stale_build_is_refused(fixture_fmu, monkeypatch):
    abi = native.ABI
    monkeypatch.setattr(native, "ABI", native.ABI + 1)
    monkeypatch.setattr(native, "_LIB", None)
    monkeypatch.setattr(native, "_WHY_NOT", None)
    assert not native.available()
    reason = native.unavailable_reason()
    assert reason is not None and "stale" in reason and "pip install -e ." in reason
    assert not native.enabled()
    system = load_system(loop_system(fixture_fmu))
    res = run_system(system)
    assert res.ok and res.metadata["loop"] == "python"
    with session(system) as (p, rec):
        assert compile_plan(p, [rec]) is None
        with pytest.raises(ValueError, match="stale"):
            run_loop(p, [rec], native=True)
    monkeypatch.undo()  # ABI, _LIB and _WHY_NOT restored: the build is usable again
    assert abi == native.ABI and native.available(), native.unavailable_reason()
    assert run_system(system).metadata["loop"] == "native"


# -- 6. chunks and progress -----------------------------------------------------------------

def test_chunks_give_the_same_rows_and_progress(fmu_dir):
    system = load_system(circle(algorithm="jacobi", multiples=DECIMATED), fmu_dir=fmu_dir)
    N = system.n_steps
    runs = {}
    for chunk in (0, 7, 1):
        seen = []
        with session(system) as (p, rec):
            loop = compile_plan(p, [rec])
            assert loop is not None
            run_native(p, loop, progress=seen.append, chunk=chunk)
            runs[chunk] = recorded(rec)
            assert rec.rows == N // system.record_every + 1
        expected = list(range(chunk, N, chunk)) + [N] if chunk else [N]
        assert seen == expected, chunk
    with session(system) as (p, rec):
        seen_py = []
        assert run_loop(p, [rec], progress=seen_py.append, chunk=7, native=False) == "python"
        runs["python"] = recorded(rec)
    assert seen_py == list(range(7, N, 7)) + [N]
    for key in (7, 1, "python"):
        assert_same_records(runs[0], runs[key])


def test_chunked_failure_stops_progress_like_the_python_loop(fixture_fmu):
    system = load_system(loop_system(fixture_fmu, a=DISCARD))
    out = {}
    for use_native in (True, False):
        seen = []
        with session(system) as (p, rec), pytest.raises(RunFailedError) as exc:
            run_loop(p, [rec], progress=seen.append, chunk=3, native=use_native)
        f = exc.value.failure
        out[use_native] = (seen, rec.rows, (f.instance, f.call, f.time, f.status, f.message),
                           p.loop)
    assert out[True][:3] == out[False][:3]
    assert out[True][0] == [3, 6, 9] and out[True][1] == 11  # step 10 (t = 0.5) fails
    assert (out[True][3], out[False][3]) == ("native", "python")


# -- 7. timing mode -------------------------------------------------------------------------------

def _expected_xfer(p, rec) -> int:
    """fmi2Get*/fmi2Set* calls of steps 0 .. N-1 by the documented semantics
    (orchestrator/cosim/loop.py's module docstring): inputs set when an FMU steps,
    outputs read when its step ends, feedthrough refreshes at the end of its step,
    recorded-only outputs at the end of its last step before a recorded step."""
    nat = {i: p.slaves[i].native_calls() for i in p.order}
    every = rec.every
    n = 0
    for k in range(p.n_steps):
        q = k + 1
        for i in p.order:
            m = p.slave_plans[i].m
            n += len(nat[i]["push"]) * (k % m == 0) + len(nat[i]["pull"]) * (q % m == 0)
        for i in p.refresh:
            m = p.slave_plans[i].m
            n += (len(nat[i]["push"]) + len(nat[i]["pull"])) * (q % m == 0)
        for i in p.order:
            m = p.slave_plans[i].m
            if q % m == 0 and any(r % every == 0 for r in range(q, q + m)):
                n += len(nat[i]["pull_recorded"])
    return n


def _counted_python_run(system):
    """Rows and the number of raw get/set calls the Python loop makes (its bound calls
    wrapped, after initialisation)."""
    with session(system) as (p, rec):
        count = [0]
        for s in p.slaves:
            specs = s.native_calls()
            for side in SIDES:
                fn, n = getattr(s, side), len(specs[side])

                def counted(fn=fn, n=n):
                    count[0] += n
                    return fn()

                setattr(s, side, counted)
        assert compile_plan(p, [rec]) is None  # the wrapped calls: the Python loop
        assert run_loop(p, [rec]) == "python"
        return recorded(rec), count[0]


def test_timing_uniform_gauss_seidel(fmu_dir):
    """No recorded-only outputs, no refresh, every FMU every step: N * (sets + gets)."""
    system = load_system(circle(record=["robot.x", "robot.y", "controller.v_cmd",
                                        "reference.x_r", "gyroscope.theta"]), fmu_dir=fmu_dir)
    with session(system) as (p, rec):
        assert p.refresh == [] and not any(sp.has_recorded for sp in p.slave_plans)
        per_step = sum(len(s.native_calls()["push"]) + len(s.native_calls()["pull"])
                       for s in p.slaves)
        # one Real call each: the robot's and the controller's inputs, the four FMUs' outputs
        assert per_step == 6
        loop = compile_plan(p, [rec], timed=True)
        assert loop.timers is not None and loop.timers.n_xfer == 0
        run_native(p, loop)
        rows = recorded(rec)
        assert loop.timers.n_xfer == system.n_steps * per_step
        assert loop.timers.t_step > 0 and loop.timers.t_xfer > 0
    with session(system) as (p, rec):
        run_native(p, compile_plan(p, [rec]))
        assert_same_records(rows, recorded(rec))


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_timing_counts_every_call(fmu_dir, algorithm):
    """Decimation, Jacobi refreshes and recorded-only reads: n_xfer is the number of calls
    the semantics prescribe, and the number the Python loop makes."""
    system = load_system(circle(algorithm=algorithm, multiples=DECIMATED), fmu_dir=fmu_dir)
    with session(system) as (p, rec):
        assert any(sp.has_recorded for sp in p.slave_plans)
        assert (p.refresh != []) is (algorithm == "jacobi")
        expected = _expected_xfer(p, rec)
        loop = compile_plan(p, [rec], timed=True)
        run_native(p, loop, chunk=13)
        rows = recorded(rec)
        assert loop.timers.n_xfer == expected
        assert loop.timers.t_step > 0 and loop.timers.t_xfer > 0
    py_rows, py_calls = _counted_python_run(system)
    assert py_calls == expected
    assert_same_records(rows, py_rows)


def test_timer_bias_is_the_reading_of_an_empty_interval(fmu_dir, monkeypatch):
    """The bias the benchmark subtracts per timed call: positive, far below a call to an
    FMU (the timed doSteps of a run average at least as much as one empty interval), and
    an error naming the reason when the extension is not usable."""
    bias = native.timer_bias()
    assert 0.0 < bias < 2e-6
    system = load_system(circle(stop=0.05), fmu_dir=fmu_dir)
    with session(system) as (p, rec):
        loop = compile_plan(p, [rec], timed=True)
        run_native(p, loop)
        n_do = system.n_steps * len(p.slaves)
        assert loop.timers.t_step / n_do > bias
        assert loop.timers.t_xfer / loop.timers.n_xfer > bias
    monkeypatch.setattr(native, "_LIB", None)
    monkeypatch.setattr(native, "_WHY_NOT", "not built (test)")
    with pytest.raises(RuntimeError, match=r"not built \(test\)"):
        native.timer_bias()


def test_timing_off_by_default(fmu_dir):
    system = load_system(circle(stop=0.05), fmu_dir=fmu_dir)
    with session(system) as (p, rec):
        loop = compile_plan(p, [rec])
        run_native(p, loop)
        assert loop.timers is None


# -- 8. the recorded-only reads and the observers ------------------------------------------

@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_recorded_only_reads_counted(fmu_dir, algorithm):
    """Per step: the six Real calls (the robot's and controller's inputs, the four FMUs'
    outputs; + the controller's refresh under Jacobi); per recorded row: the controller's
    recorded-only Reals and its Integer (singular_steps), the robot's recorded-only
    Real (constraint_residual): three calls (hand count of experiments/closed_loop_circle
    .yaml's record list)."""
    system = load_system(circle(algorithm=algorithm), fmu_dir=fmu_dir)
    with session(system) as (p, rec):
        loop = compile_plan(p, [rec], timed=True)
        run_native(p, loop)
        rows = recorded(rec)
        N, rows_n = system.n_steps, system.n_steps // system.record_every
        per_step = 6 + 2 * (algorithm == "jacobi")
        assert loop.timers.n_xfer == N * per_step + rows_n * 3
        assert loop.timers.n_xfer == _expected_xfer(p, rec)
    py_rows, py_calls = _counted_python_run(system)
    assert py_calls == N * per_step + rows_n * 3
    assert_same_records(rows, py_rows)


class _Counter(Observer):
    """An observer the compiled loop does not know: counts what it sees."""

    def __init__(self, every):
        self.every = every
        self.seen = []

    def attach(self, p):
        self.p = p

    def observe(self, n):
        self.seen.append((n, float(self.p.real_store.sum())))


def test_an_unknown_observer_runs_the_reference_loop(fmu_dir):
    """A second observer (every 4th step) besides the Recorder: the reference loop runs,
    the Recorder's rows are bit for bit the compiled loop's, the counter sees counts 0,
    4, 8, ... and the recorded-only reads follow both observers' steps."""
    system = load_system(circle(stop=0.05), fmu_dir=fmu_dir)
    with session(system) as (p, rec):
        run_loop(p, [rec])
        alone = recorded(rec)
    rec2, counter = Recorder.of(system), _Counter(4)
    with initialised(system, observers=[rec2, counter]) as p:
        assert compile_plan(p, [rec2, counter]) is None
        assert run_loop(p, [rec2, counter]) == "python"
        assert [n for n, _ in counter.seen] == list(range(0, system.n_steps + 1, 4))
        assert_same_records(alone, recorded(rec2))


@pytest.mark.parametrize("multiples", [None, DECIMATED])
def test_a_step_recorder_beside_the_recorder_bit_identical(fmu_dir, multiples):
    """Issue 18: a StepRecorder (every step) beside the Recorder (every 10th): the
    compiled loop runs both; each recording is bit for bit the reference loop's; the
    StepRecorder's rows at the recorded counts are the Recorder's own values; the
    recorded-only outputs (controller.e_x, the Integer singular_steps) are read at every
    step (the get/set calls counted as by the documented semantics, every = 1)."""
    system = load_system(circle(multiples=multiples), fmu_dir=fmu_dir)
    names = ["robot.x", "controller.e_x", "controller.singular_steps", "robot.nothing"]
    runs = {}
    for native_loop in (True, False):
        rec, steps = Recorder.of(system), StepRecorder.of_names(names)
        with initialised(system, observers=[rec, steps]) as p:
            if native_loop:
                loop = compile_plan(p, [rec, steps], timed=True)
                assert loop is not None and loop.steps is steps
                run_native(p, loop)
                assert loop.timers.n_xfer == _expected_xfer(p, steps)
            else:
                assert run_loop(p, [rec, steps], native=False) == "python"
            runs[native_loop] = (recorded(rec), recorded(steps), rec.columns(),
                                 steps.columns())
    nat, py = runs[True], runs[False]
    assert_same_records(nat[0], py[0])
    assert_same_records(nat[1], py[1])
    cols, stored = nat[3], nat[2]
    assert list(cols) == ["time", "robot.x", "controller.e_x", "controller.singular_steps"]
    assert len(cols["time"]) == system.n_steps + 1 == 241 and cols["time"][-1] == 0.24
    m = (multiples or {}).get("controller", 1)  # read at the end of each of its steps
    assert np.unique(cols["controller.e_x"]).size == system.n_steps // m + 1
    every = system.record_every
    for name in names[:3]:
        assert cols[name][::every].tobytes() == stored[name].tobytes(), name
