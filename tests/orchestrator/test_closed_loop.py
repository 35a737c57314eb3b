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
