"""Algebraic loops solved at each communication point (orchestrator.cosim.loops), on mock
slaves with a closed-form fixed point (tests/mocks.py: Affine, affine_loop)."""

import numpy as np
import pytest

from orchestrator import load_system
from orchestrator.errors import ConfigError
from tests import mocks

LOOP = ["a.y -> b.u", "b.y -> a.u"]


def affine(ka, ca, kb, cb):
    return {"a": mocks.Affine("a", k=ka, c=ca), "b": mocks.Affine("b", k=kb, c=cb)}


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize(("ka", "kb"), [(0.5, -1.5), (2.0, 0.9)], ids=["contracting", "expanding"])
def test_a_linear_loop_is_at_its_fixed_point_at_every_row(algorithm, ka, kb):
    """a.y = ka b.y + (1 + t), b.y = kb a.y + 2 (1 + t): every row, t0 included, holds the
    analytic fixed point. ka kb = 1.8 diverges under plain iteration; Aitken's secant step
    solves a loop of one input in 3 iterations."""
    system, res = mocks.run(affine(ka, 1.0, kb, 2.0), LOOP, algorithm=algorithm, stop=0.5)
    assert res.ok, res.message
    assert res.metadata["loop"] == "python"
    assert [tuple(x) for x, _v in system.loops] == [("a", "b")]
    t = res.columns["time"]
    ya, yb = mocks.affine_loop(ka, 1.0, kb, 2.0, t)
    np.testing.assert_allclose(res.columns["a.y"], ya, rtol=1e-9, atol=0)
    np.testing.assert_allclose(res.columns["b.y"], yb, rtol=1e-9, atol=0)
    stats = res.metadata["loops"][0]
    assert stats["inputs"] == ["a.u"] and stats["solves"] >= len(t)
    assert stats["max_iterations_used"] <= 4


def test_plain_iteration_of_an_expanding_loop_fails_naming_the_loop():
    system, res = mocks.run(affine(2.0, 1.0, 0.9, 2.0), LOOP,
                            loops={"acceleration": "none", "max_iterations": 30})
    assert not res.ok and res.rows == 0  # fails at t0, in the initialisation
    f = res.failure
    assert (f.instance, f.call, f.status, f.time) == ("master", "algebraic loop",
                                                      "not converged", 0.0)
    assert f.message.startswith("the loop of a.u did not converge in 30 iterations: "
                                "residual max |G(u) - u| = ")
    assert "loops.tolerance" in f.message


def test_plain_iteration_of_a_contracting_loop_converges_to_the_tolerance():
    _, res = mocks.run(affine(0.5, 1.0, -0.5, 2.0), LOOP, stop=0.2,
                       loops={"acceleration": "none", "tolerance": 1e-12})
    assert res.ok
    ya, _ = mocks.affine_loop(0.5, 1.0, -0.5, 2.0, res.columns["time"])
    np.testing.assert_allclose(res.columns["a.y"], ya, rtol=1e-11)
    # |ka kb| = 0.25 per iteration: about log(1e-12)/log(0.25) = 20 iterations
    assert 15 <= res.metadata["loops"][0]["max_iterations_used"] <= 25


def test_feedthrough_false_breaks_the_loop():
    """b asserted without direct feedthrough: no loop, the dependency order a after b; b's
    output read after its (empty) step is its value at the previous refresh."""
    comps = affine(0.5, 1.0, -1.5, 2.0)
    cfg = {"components": {"a": {"fmu": "mock"}, "b": {"fmu": "mock", "feedthrough": False}},
           "connections": LOOP, "simulation": {"stop": 0.2, "step": 0.1}}
    system = load_system(cfg, models={n: s.model for n, s in comps.items()})
    assert system.loops == [] and system.feedthrough["b"] == set()
    assert system.dependency_order == ["b", "a"]


def test_a_loop_through_a_decimated_fmu_is_refused():
    comps = affine(0.5, 1.0, -1.5, 2.0)
    cfg = {"components": {"a": {"fmu": "mock"}, "b": {"fmu": "mock", "step_multiple": 2}},
           "connections": LOOP, "simulation": {"stop": 0.2, "step": 0.1}}
    with pytest.raises(ConfigError, match="the algebraic loop of a.u, a.y, b.u, b.y holds b, "
                                          "which is decimated"):
        load_system(cfg, models={n: s.model for n, s in comps.items()})


def undeclared(slave):
    """The slave's model as an exporter that declares no output dependencies writes it
    (FMI: every output then depends on every input)."""
    for o in slave.model.dependencies:
        slave.model.dependencies[o] = None
    return slave


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_outputs_without_declared_dependencies_form_a_loop_that_runs(algorithm):
    """libcosim's demo system: two integrators x1' = x2, x2' = -x1 whose model descriptions
    declare no output dependencies, so the FMI rule makes a loop of them. It is solved at
    every point (one iteration: the outputs do not really depend on the inputs) and the
    rows equal those of the same system with ``feedthrough: false`` asserted on both,
    which has no loop."""
    def comps(mark):
        a, b = mocks.Euler("a", x0=1.0), mocks.Euler("b", x0=0.0)
        return {"a": mark(a), "b": mark(b)}

    wiring = ["a.y -> b.u", "b.y -> a.u"]
    system, res = mocks.run(comps(undeclared), wiring, algorithm=algorithm, stop=0.5)
    assert system.loops and res.ok, res.message
    assert res.metadata["loops"][0]["max_iterations_used"] == 1
    cfg = {"components": {"a": {"fmu": "mock", "feedthrough": False},
                          "b": {"fmu": "mock", "feedthrough": False}},
           "connections": wiring,
           "simulation": {"stop": 0.5, "step": 0.1, "algorithm": algorithm}}
    plain = comps(lambda s: s)
    from orchestrator import run_system

    ref = run_system(load_system(cfg, models={n: s.model for n, s in plain.items()}),
                     slaves=plain)
    assert res.dataframe.equals(ref.dataframe)
    # the scheme is the known one: x_a' = x_b, x_b' = x_a by Euler, b using a's new value
    # (Gauss-Seidel) or its old one (Jacobi)
    m = np.array([[1.0, 0.1], [0.1, 1.01]]) if algorithm == "gauss-seidel" else \
        np.array([[1.0, 0.1], [0.1, 1.0]])
    x = np.linalg.matrix_power(m, 5) @ [1.0, 0.0]
    np.testing.assert_allclose([res.columns["a.y"][-1], res.columns["b.y"][-1]], x,
                               rtol=1e-12)


class IntEcho(mocks.MockSlave):
    """n_out = n_in + 1, direct feedthrough (an Integer loop)."""

    VARIABLES = (("n_in", "Integer", "input", 0), ("n_out", "Integer", "output", 0))
    DEPENDENCIES = {"n_out": ("n_in",)}

    def compute(self):
        self.n_out = self.n_in + 1

    def step(self, t, h):
        pass


def test_an_integer_loop_is_refused_naming_the_connection():
    e = IntEcho("e")
    cfg = {"components": {"e": {"fmu": "mock"}}, "connections": ["e.n_out -> e.n_in"],
           "simulation": {"stop": 0.2, "step": 0.1}}
    with pytest.raises(ConfigError, match=r"the connection 'e.n_out -> e.n_in', which is not "
                                          r"Real: only Real loops are iterated"):
        load_system(cfg, models={"e": e.model})


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_a_delayed_connection_breaks_the_loop(algorithm):
    """``{connection: b.y -> a.u, delay: 1}``: no loop left (the compiled loop would not
    run it either); a.u holds b.y at t_k all through step k, so at every row after t0
    a.y(t_{k+1}) = ka b.y(t_k) + ca (1 + t_{k+1}) and b.y = kb a.y + cb (1 + t)."""
    ka, ca, kb, cb = 2.0, 1.0, 0.9, 2.0
    system, res = mocks.run(affine(ka, ca, kb, cb),
                            ["a.y -> b.u", {"connection": "b.y -> a.u", "delay": 1}],
                            algorithm=algorithm, stop=0.5)
    assert system.loops == [] and res.ok, res.message
    assert [c.delay for c in system.connections] == [0, 1]
    t, ya, yb = (res.columns[k] for k in ("time", "a.y", "b.y"))
    np.testing.assert_allclose(ya[1:], ka * yb[:-1] + ca * (1 + t[1:]), rtol=1e-14)
    np.testing.assert_allclose(yb, kb * ya + cb * (1 + t), rtol=1e-14)
    assert "loops" not in res.metadata
    assert system.resolved_dict()["connections"][1] == {"connection": "b.y -> a.u", "convert": None,
                                                        "delay": 1}


def test_fmu_systems_with_a_loop_or_a_delay_run_in_the_reference_loop(fixture_fmu):
    """The compiled loop runs neither (compile_plan returns None). In the loop x' = -x of
    tests/systems.py (Gauss-Seidel, a before g) a.u already sees g.y at t_k during step k,
    so delaying g.y -> a.u changes nothing: a.y_k = 0.95^k (h = 0.05) in both."""
    from orchestrator import run_system
    from tests.systems import loop_system

    cfg = loop_system(fixture_fmu, stop=0.2)
    plain = run_system(load_system(cfg))
    cfg["connections"][1] = {"connection": cfg["connections"][1], "delay": 1}
    res = run_system(load_system(cfg))
    assert plain.metadata["loop"] == "native" and res.metadata["loop"] == "python"
    assert res.ok, res.message
    np.testing.assert_allclose(res.columns["a.y"], 0.95 ** np.arange(5), rtol=1e-14)
    np.testing.assert_array_equal(res.columns["a.y"], plain.columns["a.y"])


def test_a_delayed_connection_is_not_exported_to_ssp(fixture_fmu, tmp_path):
    from orchestrator.ssp.write import export_ssp
    from tests.systems import loop_system

    cfg = loop_system(fixture_fmu, stop=0.2)
    cfg["connections"][1] = {"connection": cfg["connections"][1], "delay": 1}
    with pytest.raises(ValueError, match=r"the delayed connection\(s\) g.y -> a.u cannot be "
                                         r"exported \(SSP 1.0 has no connection delay\)"):
        export_ssp(load_system(cfg), tmp_path / "x.ssp")
    assert not (tmp_path / "x.ssp").exists()


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_convert_real_feeds_an_integer_output_to_a_real_input(algorithm):
    """``{connection: c.n -> g.u, convert: Real}``: the counter's n (Integer, k after k
    steps) reaches the gain (y = 2 u) as a float: g.y = 2 k (Gauss-Seidel: the counter
    first; Jacobi: the feedthrough refresh brings g up to date at t_{k+1} too)."""
    _, res = mocks.run({"c": mocks.Counter("c"), "g": mocks.Gain("g")},
                       [{"connection": "c.n -> g.u", "convert": "Real"}],
                       algorithm=algorithm, stop=0.5)
    assert res.ok, res.message
    np.testing.assert_array_equal(res.columns["g.y"], 2.0 * np.arange(6))
    assert res.columns["g.y"].dtype == np.float64


def test_a_type_mismatch_names_the_conversion_key():
    comps = {"c": mocks.Counter("c"), "g": mocks.Gain("g")}
    models = {n: s.model for n, s in comps.items()}
    cfg = {"components": {"c": {"fmu": "mock"}, "g": {"fmu": "mock"}},
           "connections": ["c.n -> g.u"], "simulation": {"stop": 0.2, "step": 0.1}}
    with pytest.raises(ConfigError, match="type mismatch: c.n is Integer, g.u is Real; to "
                                          "pass the Integer value as a float, give the "
                                          "connection 'convert: Real'"):
        load_system(cfg, models=models)
    cfg["connections"] = [{"connection": "g.y -> g.u", "convert": "Real"}]
    with pytest.raises(ConfigError, match="convert: Real takes a source of type Integer, "
                                          "Boolean, Float32, .* to a Real target; g.y is Real, "
                                          "g.u is Real"):
        load_system(cfg, models=models)


def stepped(ka, ca, kb, cb, can=True):
    a, b = mocks.SteppedAffine("a", k=ka, c=ca), mocks.SteppedAffine("b", k=kb, c=cb)
    if not can:
        b.CAN_GET_SET_STATE = False
        b.model.capabilities["canGetAndSetFMUstate"] = False
    return {"a": a, "b": b}


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize(("ka", "kb"), [(0.5, -1.5), (2.0, 0.9)], ids=["contracting", "expanding"])
def test_redo_step_puts_fmus_that_compute_in_dostep_at_the_fixed_point(algorithm, ka, kb):
    """FMUs whose outputs change only in doStep (SteppedAffine): with ``method:
    redo-step`` every row after t0 holds the analytic fixed point of the loop at its time
    (the inputs held over step k equal their sources at t_{k+1}); the refresh method
    cannot see the feedthrough and lags (its b.y follows a.y of the step before, as a
    Gauss-Seidel sweep without iteration would)."""
    ca, cb = 1.0, 2.0
    system, res = mocks.run(stepped(ka, ca, kb, cb), LOOP, algorithm=algorithm, stop=0.5,
                            loops={"method": "redo-step"})
    assert res.ok, res.message
    assert res.metadata["loop"] == "python"
    t = res.columns["time"]
    ya, yb = mocks.affine_loop(ka, ca, kb, cb, t)
    np.testing.assert_allclose(res.columns["a.y"][1:], ya[1:], rtol=1e-9, atol=0)
    np.testing.assert_allclose(res.columns["b.y"][1:], yb[1:], rtol=1e-9, atol=0)
    assert (res.columns["a.y"][0], res.columns["b.y"][0]) == (0.0, 0.0)  # no step at t0
    stats = res.metadata["loops"][0]
    assert stats["method"] == "redo-step" and stats["inputs"] == ["a.u"]
    # the t0 solve (by refresh, in the initialisation) and one redone step per step
    assert stats["solves"] == len(t) and 2 <= stats["max_iterations_used"] <= 4
    _, lag = mocks.run(stepped(ka, ca, kb, cb), LOOP, algorithm=algorithm, stop=0.5)
    assert lag.ok and lag.metadata["loops"][0]["method"] == "refresh"
    assert not np.allclose(lag.columns["a.y"][1:], ya[1:], rtol=1e-3)


def test_redo_step_rolls_back_every_iteration_but_the_last():
    comps = stepped(0.5, 1.0, -1.5, 2.0)
    _, res = mocks.run(comps, LOOP, stop=0.3, loops={"method": "redo-step"})
    assert res.ok, res.message
    stats = res.metadata["loops"][0]
    assert stats["solves"] == 4  # t0 (refresh, 1 iteration: the outputs do not move) + 3 steps
    for s in comps.values():
        assert s.calls.count("get_state") == s.calls.count("free_state") == 3
        # rolled back before every evaluation but the first of each step
        assert s.calls.count("set_state") == stats["iterations"] - 1 - 3


def test_redo_step_that_does_not_converge_fails_naming_the_loop_at_t_k():
    _, res = mocks.run(stepped(2.0, 1.0, 0.9, 2.0), LOOP, stop=0.3,
                       loops={"method": "redo-step", "acceleration": "none",
                              "max_iterations": 20})
    assert not res.ok and res.rows == 1  # the t0 row (its loop is solved by refresh)
    f = res.failure
    assert (f.instance, f.call, f.status, f.time) == ("master", "algebraic loop",
                                                      "not converged", 0.0)
    assert f.message.startswith("the loop of a.u did not converge in 20 iterations")


def test_redo_step_needs_every_fmu_of_the_loop_to_roll_back():
    comps = stepped(0.5, 1.0, -1.5, 2.0, can=False)
    cfg = {"components": {"a": {"fmu": "mock"}, "b": {"fmu": "mock"}}, "connections": LOOP,
           "simulation": {"stop": 0.2, "step": 0.1}, "loops": {"method": "redo-step"}}
    with pytest.raises(ConfigError, match=r"loops.method: redo-step: b, on the algebraic loop "
                                          r"of a.u, a.y, b.u, b.y, cannot roll a step back \(its "
                                          r"FMU does not declare canGetAndSetFMUstate\)"):
        load_system(cfg, models={n: s.model for n, s in comps.items()})


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_redo_step_with_real_fmus_rolled_back_by_fmi2_get_set_fmustate(fixture_fmu, algorithm):
    """Two pythonfmu FMUs (tests/fixtures/stepped_gain.py) computing y = k u + c (1 + t) in
    doStep, in a cycle: with redo-step (fmi2GetFMUstate / fmi2SetFMUstate between the
    iterations) every row after t0 is the analytic fixed point; with the default refresh
    the loop lags."""
    from orchestrator import run_system

    ka, ca, kb, cb = 2.0, 1.0, 0.9, 2.0
    path = str(fixture_fmu("stepped_gain.py"))
    cfg = {"components": {n: {"fmu": path, "validate": False, "parameters": {"k": k, "c": c}}
                          for n, k, c in (("a", ka, ca), ("b", kb, cb))},
           "connections": LOOP,
           "simulation": {"stop": 0.5, "step": 0.1, "algorithm": algorithm},
           "loops": {"method": "redo-step"}}
    res = run_system(load_system(cfg))
    assert res.ok, res.message
    t = res.columns["time"]
    ya, yb = mocks.affine_loop(ka, ca, kb, cb, t)
    np.testing.assert_allclose(res.columns["a.y"][1:], ya[1:], rtol=1e-9)
    np.testing.assert_allclose(res.columns["b.y"][1:], yb[1:], rtol=1e-9)
    assert res.metadata["loops"][0]["method"] == "redo-step"
    del cfg["loops"]
    lag = run_system(load_system(cfg))
    assert lag.ok and not np.allclose(lag.columns["a.y"][1:], ya[1:], rtol=1e-3)
