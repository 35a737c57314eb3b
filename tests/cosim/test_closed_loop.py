"""The four gyrobot FMUs in the example system, run end to end by the master.

(The convergence test against a monolithic scipy integration is the lead's.) Here:
each FMU passes fmpy validation; the reference the controller received is the analytic
unit circle at the recorded times (so time and wiring are right); the fl law with both
poles at -100 drives the robot onto the circle under both coupling schemes.
"""

from pathlib import Path

import numpy as np
import pytest
import yaml
from fmpy.validation import validate_fmu

from orchestrator import load_system, run_system

EXAMPLE = Path(__file__).resolve().parents[2] / "experiments" / "closed_loop_circle.yaml"


@pytest.fixture(scope="module")
def circle_config(built_fmu):
    cfg = yaml.safe_load(EXAMPLE.read_text())
    for name, comp in cfg["components"].items():
        path = built_fmu(comp["fmu"])
        assert validate_fmu(str(path)) == [], name
        comp["fmu"] = str(path)
    cfg["simulation"]["stop"] = 2.0
    return cfg


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_circle_end_to_end(circle_config, algorithm):
    system = load_system(circle_config, overrides={"simulation.algorithm": algorithm})
    assert system.n_steps == 2000 and system.record_every == 10
    res = run_system(system)
    assert res.ok, res.message
    df = res.dataframe
    t = df["time"].to_numpy()
    assert len(t) == 201 and t[-1] == 2.0
    np.testing.assert_allclose(df["reference.x_r"], np.cos(t), atol=1e-12)
    np.testing.assert_allclose(df["reference.y_r"], np.sin(t), atol=1e-12)
    # initial offset 0.1 m in x and y, then convergence (closed-loop poles at -100)
    assert abs(df["robot.x"].iloc[0] - 1.1) < 1e-15 and abs(df["robot.y"].iloc[0] + 0.1) < 1e-15
    late = t >= 1.0
    err = np.hypot(df["robot.x"] - np.cos(t), df["robot.y"] - np.sin(t))[late]
    assert err.max() < 1e-6
    assert (df["controller.singular_steps"] == 0).all()
    assert np.isfinite(df.drop(columns="controller.singular_steps").to_numpy()).all()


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
