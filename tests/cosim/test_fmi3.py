"""The master runs FMI 3.0 Co-Simulation FMUs (orchestrator/cosim/fmi3.py), alone and mixed with
FMI 2.0 ones in one system.

References: the all-FMI-2.0 run of the same system (the FMI 2.0 FMUs are checked against
scipy/sympy/analytic references in tests/fmus and tests/cosim/test_convergence.py),
the analytic unit circle, and closed forms of a small Int32/Boolean fixture chain.
"""

import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import yaml

from orchestrator import ConfigError, load_system, run_system
from orchestrator.system.fmufile import fmpy_problems

REPO = Path(__file__).resolve().parents[2]
EXAMPLE = REPO / "experiments" / "closed_loop_circle.yaml"
FIXTURES = Path(__file__).parents[1] / "fixtures"
ALL = ("reference", "gyroscope", "robot", "controller")


def circle(fmi3=(), stop=1.0, **sim):
    """closed_loop_circle.yaml, shortened, with the components in ``fmi3`` as FMI 3.0."""
    cfg = yaml.safe_load(EXAMPLE.read_text())
    for name, comp in cfg["components"].items():
        if name in fmi3:
            comp["fmu"] = f"{comp['fmu']}@fmi3"
    cfg["simulation"].update(stop=stop, **sim)
    return cfg


@pytest.fixture(scope="module")
def run_fmi2(fmu_dir, built_fmu):
    """The all-FMI-2.0 run of the shortened circle per algorithm (computed once)."""
    for name in ALL:
        assert fmpy_problems(built_fmu(name)) == [], name
    done = {}

    def run(algorithm):
        if algorithm not in done:
            system = load_system(circle(algorithm=algorithm), fmu_dir=fmu_dir)
            done[algorithm] = run_system(system)
            assert done[algorithm].ok, done[algorithm].message
        return done[algorithm]

    return run


def test_at_fmi3_names_the_fmi3_build_with_the_same_structure(fmu_dir):
    """``fmu: robot@fmi3`` -> fmus.builder.build.fmu_path("robot", fmi=3) (under fmu_dir/fmi3 here);
    types, dependencies and so the order and feedthrough sets are those of FMI 2.0."""
    s2 = load_system(circle(), fmu_dir=fmu_dir)
    s3 = load_system(circle(ALL), fmu_dir=fmu_dir)
    for name in ALL:
        c2, c3 = s2.components[name], s3.components[name]
        assert fmpy_problems(c3.fmu) == [], name
        assert (c2.model.fmi_version, c3.model.fmi_version) == ("2.0", "3.0")
        assert c3.fmu.parent == Path(fmu_dir) / "fmi3" and c3.fmu.name == c2.fmu.name
        assert c3.builtin == name
        v3 = c3.model.variables
        assert (v3["time"].causality, v3["time"].type) == ("independent", "Real")
        for vname, v in c2.model.variables.items():
            assert (v3[vname].type, v3[vname].causality, v3[vname].variability) == (
                v.type, v.causality, v.variability), (name, vname)
        assert c3.model.dependencies == c2.model.dependencies
    assert s3.components["controller"].model.variables["singular_steps"].type == "Integer"
    assert s3.order == s2.order == ["reference", "gyroscope", "robot", "controller"]
    assert s3.feedthrough == s2.feedthrough
    assert s3.feedthrough["controller"] >= {"x", "y", "theta", "x_r"}
    assert s3.feedthrough["robot"] == s3.feedthrough["reference"] == set()
    assert [str(c) for c in s3.connections] == [str(c) for c in s2.connections]


#: FMI 3.0 components: all; the robot alone (connected to the FMI 2.0 controller both
#: ways); robot and controller (FMI 2.0 sources feed FMI 3.0); reference and gyroscope
#: (FMI 3.0 sources feed the FMI 2.0 controller)
MIXES = [ALL, ("robot",), ("robot", "controller"), ("reference", "gyroscope")]


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi", "jacobi-libcosim"])
@pytest.mark.parametrize("fmi3", MIXES, ids=lambda m: "+".join(m))
def test_fmi3_and_mixed_runs_equal_the_fmi2_run(fmu_dir, run_fmi2, algorithm, fmi3):
    """1 s at h = 1e-3 (101 recorded rows): bitwise equal to the all-FMI-2.0 run (measured
    max |difference| 0.0: the FMUs compute the same floating-point operations, and with
    t0 = 0 pythonfmu3's dropped start time changes nothing)."""
    system = load_system(circle(fmi3, algorithm=algorithm), fmu_dir=fmu_dir)
    assert {n for n, c in system.components.items() if c.model.fmi_version == "3.0"} == \
        set(fmi3)
    res = run_system(system)
    assert res.ok, res.message
    ref = run_fmi2(algorithm)
    df, df2 = res.dataframe, ref.dataframe
    assert list(df.columns) == list(df2.columns) and len(df) == 101
    assert np.array_equal(df.to_numpy(), df2.to_numpy())
    t = df["time"].to_numpy()
    np.testing.assert_allclose(df["reference.x_r"], np.cos(t), rtol=0, atol=1e-12)
    np.testing.assert_allclose(df["reference.y_r"], np.sin(t), rtol=0, atol=1e-12)
    assert np.ptp(df["robot.x"]) > 0.5 and np.ptp(df["controller.omega_cmd"]) > 0.1
    assert not [m for msgs in res.messages.values() for m in msgs if m[0] > 0]
    tools = {n: f["generation_tool"] for n, f in res.metadata["fmus"].items()}
    assert all(("PythonFMU3" in tools[n]) == (n in fmi3) for n in ALL), tools


@pytest.mark.parametrize("fmi3", [("gyroscope",), ALL], ids=["gyroscope", "all"])
def test_domain_failure_in_an_fmi3_fmu_stops_the_run(fmu_dir, fmi3):
    """The gyroscope hits the wall in its first step: fmi3DoStep returns fmi3Discard with
    terminateSimulation; the run stops there with the FMU's own message, exactly as the
    FMI 2.0 run does (only the call's name differs), keeping the t0 row."""
    over = {"gyroscope.theta_start": 3.14, "gyroscope.theta_dot_start": 3e4}
    res = run_system(load_system(circle(fmi3), overrides=over, fmu_dir=fmu_dir))
    res2 = run_system(load_system(circle(), overrides=over, fmu_dir=fmu_dir))
    f, f2 = res.failure, res2.failure
    assert not res.ok and not res2.ok
    assert (f.instance, f.call, f.time, f.status) == ("gyroscope", "fmi3DoStep", 0.0, "discard")
    assert f2.call == "fmi2DoStep" and f.message == f2.message
    assert "reached the wall" in f.message and "theta=3.1405" in f.message, f.message
    assert str(f).startswith("gyroscope: fmi3DoStep at t=0 s returned discard: Gyroscope ")
    assert len(res.dataframe) == 1 and res.dataframe.equals(res2.dataframe)


def test_rejected_initialisation_of_an_fmi3_fmu_stops_at_initialisation(fmu_dir):
    """A value only the FMU's initialisation rejects (a bad String choice such as
    ``robot.model`` is refused at load: tests/system)."""
    res = run_system(load_system(circle(("robot", "controller")),
                                 overrides={"robot.m": 0.0}, fmu_dir=fmu_dir))
    f = res.failure
    assert (f.instance, f.call, f.time, f.status) == (
        "robot", "fmi3ExitInitializationMode", 0.0, "error")
    assert f.message == ("Robot 'robot' at t=0 s: initialisation rejected: parameter m=0.0 kg "
                         "is not allowed (must be finite and > 0)")
    assert len(res.dataframe) == 0


def test_start_time_dropped_by_pythonfmu3_shows_only_before_the_first_step(fmu_dir):
    """pythonfmu3 0.3.4 drops fmi3EnterInitializationMode's startTime (the slave assumes
    t = 0 until its first step). With t0 = 0.5: an FMI 3.0 robot and controller, whose
    outputs before the first step do not depend on time, give the FMI 2.0 numbers exactly;
    an FMI 3.0 reference reports the circle at t = 0 in the t0 row, which the controller's
    first step uses, so the runs differ (a documented limit: docs/system.md)."""
    sim = {"start": 0.5, "stop": 1.0}
    base = run_system(load_system(circle(stop=1.0), overrides={"simulation.start": 0.5},
                                  fmu_dir=fmu_dir)).dataframe
    mixed = run_system(load_system(circle(("robot", "controller"), **sim), fmu_dir=fmu_dir))
    assert mixed.ok and np.array_equal(mixed.dataframe.to_numpy(), base.to_numpy())
    warned = [m for m in mixed.messages["robot"] if m[0] == 1]
    assert len(warned) == 1 and "initialising again at 0.5 s" in warned[0][2]
    ref3 = run_system(load_system(circle(("reference",), **sim), fmu_dir=fmu_dir)).dataframe
    assert ref3["reference.x_r"].iloc[0] == 1.0 and base["reference.x_r"].iloc[0] == np.cos(0.5)
    t = ref3["time"].to_numpy()[1:]
    np.testing.assert_allclose(ref3["reference.x_r"].iloc[1:], np.cos(t), rtol=0, atol=1e-12)
    diff = np.abs(ref3["robot.x"] - base["robot.x"]).to_numpy()
    assert diff.max() > 1e-4  # measured 5.0e-4 m at t = 0.52 s, decaying (poles at -100)
    assert diff[-1] < 1e-12


# -- checks of the system description -------------------------------------------------------
@pytest.mark.parametrize("change, expected", [
    ({"connections": ["robot.time -> controller.x"]},
     "the source robot.time is an independent, not an output"),
    ({"record": {"variables": ["robot.time"]}}, "'robot.time' is the FMU's independent "
                                                "variable"),
    ({"components.gyroscope.fmu": "gyro@fmi3"}, "unknown built-in component 'gyro'"),
    ({"components.gyroscope.fmu": "gyroscope@fmi4"}, "FMI 4 is not built"),
])
def test_fmi3_system_problems(fmu_dir, change, expected):
    cfg = {"components": {"robot": {"fmu": "robot@fmi3"},
                          "controller": {"fmu": "controller@fmi3"},
                          "gyroscope": {"fmu": "gyroscope"}},
           "connections": ["robot.x -> controller.x"], "simulation": {"stop": 1.0,
                                                                      "step": 0.01}}
    for key, value in change.items():
        if key.startswith("components."):
            cfg["components"]["gyroscope"]["fmu"] = value
        else:
            cfg[key] = value
    with pytest.raises(ConfigError) as info:
        load_system(cfg, fmu_dir=fmu_dir)
    assert expected in str(info.value), str(info.value)


def test_fmi3_dependencies_are_read_not_assumed(fmu_dir):
    """controller.v_cmd does not depend on the input v (its ModelStructure says so): the
    self-connection is no loop, while e_x -> x (e_x depends on x; both in m, so the
    connection passes the unit check) is one."""
    cfg = {"components": {"controller": {"fmu": "controller@fmi3"}},
           "connections": ["controller.v_cmd -> controller.v"],
           "simulation": {"stop": 1.0, "step": 0.01}}
    system = load_system(cfg, fmu_dir=fmu_dir)
    assert "v" not in system.components["controller"].model.dependencies["v_cmd"]
    assert "v" in system.components["controller"].model.dependencies["tau1"]
    assert system.loops == []
    # e_x -> x is an algebraic loop (refused before issue 15, solved by the master now)
    cfg["connections"] = ["controller.e_x -> controller.x"]
    assert load_system(cfg, fmu_dir=fmu_dir).loops == [
        (["controller"], ["controller.e_x", "controller.x"])]


# -- Int32 and Boolean channels, Fatal ------------------------------------------------------
@pytest.fixture(scope="module")
def parity_fmu(tmp_path_factory):
    from pythonfmu3.builder import FmuBuilder

    out = tmp_path_factory.mktemp("parity3")
    path = Path(FmuBuilder.build_FMU(FIXTURES / "parity3.py", dest=out))
    assert fmpy_problems(path) == []
    return path


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_int32_and_boolean_channels_between_fmi2_and_fmi3(fixture_fmu, parity_fmu, algorithm):
    """ramp (FMI 2.0, Integer count = k after k steps) -> p (FMI 3.0: n_out = 2 n_in,
    odd = n_in odd, latched at each step) -> q (n_in <- p.n_out, b_in <- p.odd) and
    r (enabled = false: outputs stay 0/false). Gauss-Seidel (order ramp, p, q, r) passes
    each value on within the step; Jacobi delays each link by one step."""
    cfg = {"components": {
        "ramp": {"fmu": str(fixture_fmu("ramp_integrator.py")), "validate": False},
        "p": {"fmu": str(parity_fmu)},
        "q": {"fmu": str(parity_fmu)},
        "r": {"fmu": str(parity_fmu), "parameters": {"enabled": False}}},
        "connections": ["ramp.count -> p.n_in", "p.n_out -> q.n_in", "p.odd -> q.b_in",
                        "p.n_out -> r.n_in", "p.odd -> r.b_in"],
        "simulation": {"stop": 0.02, "step": 0.001, "algorithm": algorithm},
        "record": {"variables": ["ramp.count", "p.*", "q.*", "r.*"]}}
    system = load_system(cfg)
    res = run_system(system)
    assert res.ok, res.message
    df = res.dataframe
    j = np.arange(21)
    lag = 0 if algorithm == "gauss-seidel" else 1
    jp, jq = np.maximum(j - lag, 0), np.maximum(j - 2 * lag, 0)  # index seen by p, by q
    assert np.array_equal(df["ramp.count"], j)
    assert np.array_equal(df["p.n_out"], 2 * jp)
    assert np.array_equal(df["p.odd"], jp % 2)
    assert np.array_equal(df["q.n_out"], 4 * jq)
    assert np.array_equal(df["q.odd"], np.zeros(21))  # 2 jp is even
    assert np.array_equal(df["q.not_b"], 1 - jq % 2)  # b_in <- p.odd, one link later
    assert not df[["r.n_out", "r.odd", "r.not_b"]].to_numpy().any()
    assert df["p.odd"].sum() == 10 and df["q.not_b"].sum() == (11 if lag == 0 else 12)


def test_fatal_fmi3_fmu_is_not_freed(parity_fmu):
    """pythonfmu3 turns the fixture's Python exception into fmi3Fatal; the run stops with
    it and the instance is never freed (fmi3FreeInstance after Fatal corrupts the
    interpreter: with it, this script died with SIGSEGV in its 4th round). Six rounds in a
    fresh interpreter, which must exit cleanly."""
    script = textwrap.dedent(f"""
        import gc
        from orchestrator import load_system, run_system
        for _ in range(6):
            cfg = {{"components": {{"p": {{"fmu": {str(parity_fmu)!r},
                                         "parameters": {{"raise_at": 0.05}}}},
                                  "q": {{"fmu": {str(parity_fmu)!r}}}}},
                   "connections": ["p.n_out -> q.n_in"],
                   "simulation": {{"stop": 0.1, "step": 0.01}}}}
            res = run_system(load_system(cfg))
            gc.collect()
            print(res.failure.instance, res.failure.call, res.failure.time,
                  res.failure.status, len(res.dataframe))
            print(res.failure.message.splitlines()[-1])
        print("done")
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120, cwd=REPO)
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = proc.stdout.splitlines()
    assert lines == ["p fmi3DoStep 0.05 fatal 6",
                     "RuntimeError('fixture raised at t=0.05')"] * 6 + ["done"], proc.stdout


def test_mixed_system_round_trips_through_ssp(fmu_dir, tmp_path):
    """export-ssp packs each FMU as it is (here FMI 3.0 robot, FMI 2.0 others); the
    archive loads with the same FMI versions and runs to the same numbers."""
    from orchestrator.ssp.write import export_ssp

    system = load_system(circle(("robot",), stop=0.2), fmu_dir=fmu_dir)
    archive = export_ssp(system, tmp_path / "mixed.ssp")
    back = load_system(archive)
    assert {n: c.model.fmi_version for n, c in back.components.items()} == {
        "reference": "2.0", "gyroscope": "2.0", "robot": "3.0", "controller": "2.0"}
    a, b = run_system(system), run_system(back)
    assert a.ok and b.ok and len(a.dataframe) == 21
    assert np.array_equal(a.dataframe.to_numpy(), b.dataframe.to_numpy())
