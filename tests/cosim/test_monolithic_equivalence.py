"""The FMU layer adds nothing numerically: the 4-FMU co-simulation equals the plain loop.

``benchmarks/monolithic_loop.py`` steps the closed loop of
experiments/closed_loop_circle.yaml in one Python loop that calls the FMUs' model
functions directly (no FMI, no pythonfmu, no slave classes, no numpy). Here the same
system, shortened to 1 s (1000 steps of 1e-3 s), is run by the master on the four built
FMUs, and every recorded signal (robot.*, controller.*, the reference's position and
heading, gyroscope.theta) must be bit for bit the plain loop's (``np.array_equal``: the
values cross FMI as the same IEEE doubles and both sides make the same floating-point
operations in the same order, so no tolerance is needed). Besides the example's law fl
(which does not read the gyroscope), the same wiring is run with the other three laws,
so the gyroscope's outputs and its adaptive integrator's carried inner step, the dynamic
robot and the regularisation counter (torque_fl is singular on the circle) are covered
too. This equality is what makes ``benchmarks/bench_fmi_cost.py`` compare like with like.
"""

import importlib.util
from pathlib import Path

import numpy as np
import pytest
import yaml

from orchestrator import load_system, run_system
from orchestrator.system.fmufile import fmpy_problems

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "experiments" / "closed_loop_circle.yaml"


def _monolithic():
    spec = importlib.util.spec_from_file_location(
        "gyrobot_bench_monolithic_loop", ROOT / "benchmarks" / "monolithic_loop.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


ML = _monolithic()


@pytest.fixture(scope="module")
def fmu_paths(built_fmu):
    paths = {}
    for name in ("reference", "gyroscope", "robot", "controller"):
        path = built_fmu(name)
        assert fmpy_problems(path) == [], name
        paths[name] = str(path)
    return paths


#: (law, robot model, singular_steps expected at 1 s: > 0 only where the law is singular)
CASES = [
    ("fl", "kinematic", False),
    ("fl_chaos", "kinematic", False),
    ("torque_fl", "dynamic", True),
    ("torque_fl_chaos", "dynamic", False),
]


@pytest.mark.parametrize(("law", "model", "singular"), CASES)
def test_cosimulation_equals_plain_loop(fmu_paths, law, model, singular):
    cfg = yaml.safe_load(EXAMPLE.read_text())
    cfg["simulation"]["stop"] = 1.0
    cfg["components"]["controller"]["parameters"]["law"] = law
    cfg["components"]["robot"]["parameters"]["model"] = model
    plain, _ = ML.run(cfg)          # the model functions only (reads parameters, not fmu)
    for name, comp in cfg["components"].items():
        comp["fmu"] = fmu_paths[name]
    system = load_system(cfg)
    assert system.n_steps == 1000 and system.record_every == 10
    res = run_system(system)
    assert res.ok, res.message
    df = res.dataframe
    assert len(df) == 101 and df["time"].iloc[-1] == 1.0
    # every recorded signal is compared: the plain loop records exactly the master's columns
    assert list(df.columns) == ["time", *ML.RECORDED]
    for col in df.columns:
        cosim, mono = df[col].to_numpy(), np.asarray(plain[col])
        assert cosim.shape == mono.shape, col
        assert np.array_equal(cosim, mono), (
            f"{col}: max |co-simulation - plain loop| = {np.max(np.abs(cosim - mono))!r}")
    # the runs are not trivial: the robot moved, the law's regularisation counter behaves
    # as the law's singularity says, and the chaos laws do follow the gyroscope
    assert np.ptp(df["robot.x"]) > 0.5 and np.ptp(df["gyroscope.theta"]) > 0.1
    assert (df["controller.singular_steps"].iloc[-1] > 0) == singular
    used = {"v_cmd", "omega_cmd"} if model == "kinematic" else {"tau1", "tau2"}
    for n in ("v_cmd", "omega_cmd", "tau1", "tau2"):
        assert (np.ptp(df[f"controller.{n}"]) > 0) == (n in used), n


def test_plain_loop_refuses_another_wiring():
    cfg = yaml.safe_load(EXAMPLE.read_text())
    cfg["connections"] = cfg["connections"][:-1]   # controller.tau2 -> robot.tau2 dropped
    with pytest.raises(ValueError, match="wiring"):
        ML.setup(cfg)
