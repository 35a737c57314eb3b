"""The plan (orchestrator/cosim/plan.py): the stores' layout and which FMUs are
refreshed, checked by hand on mock systems (ramp -> gain -> delay, gain with direct
feedthrough y = k u)."""

import numpy as np
import pytest

from orchestrator import load_system, run_system
from orchestrator.cosim.plan import plan
from tests import mocks


def _plan(algorithm, order=None, record=None):
    comps = {"ramp": mocks.Ramp("ramp"), "gain": mocks.Gain("gain"),
             "delay": mocks.Delay("delay")}
    cfg = {"components": {n: {"fmu": "mock"} for n in comps},
           "connections": ["ramp.y -> gain.u", "gain.y -> delay.u"],
           "simulation": {"stop": 1.0, "step": 0.1, "algorithm": algorithm,
                          **({"order": order} if order else {})},
           "record": {"variables": record} if record else {}}
    system = load_system(cfg, models={n: s.model for n, s in comps.items()})
    return plan(comps, system)


def test_the_store_holds_connected_then_recorded_only_outputs():
    p = _plan("gauss-seidel", record=["delay.y", "gain.y"])
    # connected: ramp.y, gain.y; recorded-only: delay.y (read only when observed)
    assert p.real_owner == [(0, "y"), (1, "y"), (2, "y")]
    assert p.real_index == {("ramp", "y"): 0, ("gain", "y"): 1, ("delay", "y"): 2}
    assert [sp.has_recorded for sp in p.slave_plans] == [False, False, True]
    gain = p.slave_plans[1]
    np.testing.assert_array_equal(gain.in_real_idx, [0])  # gain.u <- ramp.y
    assert gain.bind_args[4] == ["u"] and gain.bind_args[0] == ["y"]
    assert p.real_store.shape == (3,) and p.int_store.shape == (0,)


@pytest.mark.parametrize("algorithm, order, refresh, pre", [
    # Jacobi: every feedthrough FMU with a source is refreshed at the end of the step
    ("jacobi", None, ["gain"], {}),
    # libcosim's scheme: outputs held, no refresh
    ("jacobi-libcosim", None, [], {}),
    # GS in the derived order ramp, gain, delay: every source steps first, nothing stale
    ("gauss-seidel", None, [], {}),
    # GS with the gain before its source: stale; refreshed before the delay's slot
    ("gauss-seidel", ["gain", "ramp", "delay"], ["gain"], {"delay": ["gain"]}),
])
def test_refreshes(algorithm, order, refresh, pre):
    p = _plan(algorithm, order)
    assert [p.names[i] for i in p.refresh] == refresh
    assert {p.names[i]: [p.names[j] for j in js] for i, js in p.pre.items() if js} == pre


def test_time_grid_is_computed_not_accumulated():
    p = _plan("jacobi")
    assert p.time(0) == 0.0 and p.time(3) == 3 * 0.1 and p.time(p.n_steps) == 1.0


def test_calls_name_their_variables_in_value_reference_order(circle_config):
    """The plan sorts each fmi2Get/fmi2Set by value reference (gyrobot's FMUs then serve
    it as one slice); the connections' order in the file changes neither the calls nor
    the result."""
    from orchestrator.cosim.execution import make_slaves
    from orchestrator.cosim.plan import plan

    forward = load_system(circle_config, overrides={"simulation.stop": 0.5})
    shuffled_cfg = {**circle_config, "connections": circle_config["connections"][::-1]}
    shuffled = load_system(shuffled_cfg, overrides={"simulation.stop": 0.5})
    slaves = make_slaves(shuffled)
    try:
        p = plan(slaves, shuffled)
        for name, sp in zip(p.names, p.slave_plans, strict=True):
            vr = {n: v.vr for n, v in slaves[name].model.variables.items()}
            pulled, pushed = sp.bind_args[0], sp.bind_args[4]
            assert [vr[n] for n in pulled] == sorted(vr[n] for n in pulled), name
            assert [vr[n] for n in pushed] == sorted(vr[n] for n in pushed), name
        assert len(p.slave_plans[p.names.index("controller")].bind_args[4]) == 20
    finally:
        for s in slaves.values():
            s.free()
    a, b = run_system(forward), run_system(shuffled)
    assert a.ok and b.ok
    assert a.dataframe.equals(b.dataframe)
