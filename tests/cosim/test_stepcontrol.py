"""The variable, error-controlled communication step (orchestrator/cosim/stepcontrol.py):
step doubling with rollback on the 4-FMU closed loop, against the monolithic reference of
tests/monolithic.py (scipy DOP853 at rtol 1e-11, no code shared with the FMUs)."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from orchestrator import ConfigError, load_system, run_system
from tests.monolithic import fl_circle

EXAMPLE = Path(__file__).resolve().parents[2] / "experiments" / "closed_loop_circle.yaml"
T_END, POLE = 0.5, -10.0
X0, Y0, TH0 = 1.1, 0.0, np.pi / 2 - 0.1  # 0.1 m / 0.1 rad off the circle's start


@pytest.fixture(scope="module")
def cfg(built_fmu):
    c = yaml.safe_load(EXAMPLE.read_text())
    for comp in c["components"].values():
        comp["fmu"] = str(built_fmu(comp["fmu"]))
    c["components"]["robot"]["parameters"].update(x_start=X0, y_start=Y0, theta_start=TH0)
    c["components"]["controller"]["parameters"].update(pole1=POLE, pole2=POLE)
    c["simulation"].update(stop=T_END, step=1e-2)
    c["record"] = {"variables": ["robot.x", "robot.y", "robot.theta"]}
    return c


def run(cfg, **control):
    c = yaml.safe_load(yaml.safe_dump(cfg))
    c["simulation"]["step_control"] = control
    res = run_system(load_system(c))
    assert res.ok, res.message
    return res


def pose_error(res):
    t = res.columns["time"]
    ref, _, _ = fl_circle(POLE, X0, Y0, TH0, 1.0, T_END, t)
    pose = np.stack([res.columns[f"robot.{v}"] for v in ("x", "y", "theta")])
    return np.abs(pose - ref[:3]).max()


@pytest.fixture(scope="module")
def tight(cfg):
    return run(cfg, tolerance=3e-3)


def test_the_error_follows_the_tolerance_and_the_steps_vary(cfg, tight):
    loose = run(cfg, tolerance=3e-2)
    e_loose, e_tight = pose_error(loose), pose_error(tight)
    assert e_tight < e_loose / 5, (e_tight, e_loose)
    assert e_tight < 6e-4  # measured 2.7e-4 (tolerance 3e-3, 749 steps), 2.9e-3 (3e-2, 80)
    st = tight.metadata["step_control"]
    assert st["method"] == "step doubling" and st["limited_by"] == []
    assert st["max_h"] > 10 * st["min_h"]  # small in the start transient, then larger
    t = tight.columns["time"]
    assert t[0] == 0.0 and t[-1] == T_END and np.all(np.diff(t) > 0)
    assert len(t) == st["accepted"] + 1  # rows on the actual grid
    h = np.diff(t)
    assert h[: len(h) // 10].mean() < h[-len(h) // 10:].mean()
    assert tight.metadata["loop"] == "python"


def test_a_fixed_output_grid(cfg, tight):
    res = run(cfg, tolerance=3e-2, output="grid")
    t = res.columns["time"]
    np.testing.assert_allclose(t, np.linspace(0, T_END, 51), atol=1e-12)
    assert pose_error(res) < 6e-3
    assert res.metadata["step_control"]["accepted"] > len(t)  # more steps than rows


def test_the_metrics_variables_are_recorded_at_every_accepted_step(cfg):
    """Issue 18 under a variable step: ``step_variables`` get a row at each accepted
    step (t0 included) even when the record is on a coarser grid, with the values the
    record has where both have a row."""
    c = yaml.safe_load(yaml.safe_dump(cfg))
    c["simulation"]["step_control"] = {"tolerance": 3e-2, "output": "grid"}
    res = run_system(load_system(c), step_variables=["robot.x", "robot.theta"])
    assert res.ok, res.message
    steps, st = res.steps, res.metadata["step_control"]
    assert list(steps) == ["time", "robot.x", "robot.theta"]
    assert len(steps["time"]) == st["accepted"] + 1 > len(res.columns["time"])
    assert steps["time"][0] == 0.0 and steps["time"][-1] == T_END
    assert np.all(np.diff(steps["time"]) > 0)
    both = np.isin(steps["time"], res.columns["time"])
    assert both.sum() == len(res.columns["time"])  # every grid row is an accepted step
    np.testing.assert_array_equal(steps["robot.x"][both], res.columns["robot.x"])


def test_step_control_needs_every_component_stepping_each_step(cfg):
    c = yaml.safe_load(yaml.safe_dump(cfg))
    c["simulation"]["step_control"] = {"tolerance": 1e-3}
    c["components"]["gyroscope"]["step_multiple"] = 2
    with pytest.raises(ConfigError, match=r"components\.gyroscope.*step_control needs"):
        load_system(c)


def test_an_fmu_without_rollback_limits_the_method_and_says_so(fixture_fmu, caplog):
    sysdef = {"components": {"g": {"fmu": str(fixture_fmu("gain.py")), "validate": False,
                                   "start": {"u": 2.0}}},
              "simulation": {"stop": 0.1, "step": 0.01, "step_control": {"tolerance": 1e-3}}}
    res = run_system(load_system(sysdef))
    assert res.ok, res.message
    st = res.metadata["step_control"]
    assert st["method"] == "hold error" and st["limited_by"] == ["g"] and st["rejected"] == 0
    assert "g cannot roll back (no canGetAndSetFMUstate)" in st["message"]
    assert any("cannot roll back" in r.message for r in caplog.records)


def test_a_model_exchange_fmu_rolls_back_with_its_integrator():
    """BouncingBall as ME under step control: each step is taken whole, rolled back
    (FMU state set, CVODE re-initialised there) and taken again as two halves; the
    heights still follow the analytic parabolas (a wrong restore would not)."""
    from tests.cosim.test_me import REF, ball_height

    if not REF.is_dir():
        pytest.skip("the Reference FMUs are not here")
    sysdef = {"components": {"ball": {
        "fmu": str(REF / "fmi2" / "BouncingBall.fmu"), "interface": "model-exchange",
        "solver": {"method": "cvode", "rtol": 1e-9, "atol": 1e-9}}},
        "simulation": {"stop": 1.5, "step": 0.01,
                       "step_control": {"tolerance": 1e-4, "output": "grid"}}}
    res = run_system(load_system(sysdef))
    assert res.ok, res.message
    assert res.metadata["step_control"]["method"] == "step doubling"
    t, h = res.columns["time"], res.columns["ball.h"]
    assert len(t) == 151
    assert np.abs(h - np.array([ball_height(x) for x in t])).max() < 2e-6
