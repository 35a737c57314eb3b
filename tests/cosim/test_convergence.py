"""The 4-FMU co-simulation converges to the monolithic closed loop at the predicted order.

The reference solution (tests/monolithic.py) integrates plant + controller state (+ the
gyroscope for fl_chaos) as one ODE with scipy at rtol 1e-11, from the formulas of
docs/derivations.md, sharing no code with the FMUs. Every coupling scheme here holds each
input constant over a communication step (zero-order hold), so the global error of the
co-simulation is O(h): halving h halves the error. Gauss-Seidel and Jacobi differ in which
value an input sees (t_k or t_{k+1}), not in the order.
"""

from pathlib import Path

import numpy as np
import pytest
import yaml

from orchestrator import load_system, run_system
from tests.monolithic import fl_chaos_circle, fl_circle

EXAMPLE = Path(__file__).resolve().parents[2] / "experiments" / "closed_loop_circle.yaml"
STEPS = (4e-3, 2e-3, 1e-3)
T_END = 2.0
POLE = -10.0
X0, Y0, TH0 = 1.1, -0.1, 1.4  # initial pose [m, m, rad]; the circle starts at (1, 0, pi/2)


@pytest.fixture(scope="module")
def base_config(built_fmu):
    cfg = yaml.safe_load(EXAMPLE.read_text())
    for comp in cfg["components"].values():
        comp["fmu"] = str(built_fmu(comp["fmu"]))
    cfg["simulation"]["stop"] = T_END
    cfg["record"] = {"variables": ["robot.x", "robot.y", "robot.theta", "controller.v_cmd",
                                   "controller.singular_steps"],
                     "interval": 0.02}
    return cfg


def cosim(cfg, law, algorithm, h, alpha=None):
    overrides = {"simulation.step": h, "simulation.algorithm": algorithm,
                 "controller.law": law, "controller.pole1": POLE, "controller.pole2": POLE,
                 "robot.x_start": X0, "robot.y_start": Y0, "robot.theta_start": TH0}
    if alpha is not None:
        overrides["controller.alpha"] = alpha
    res = run_system(load_system(cfg, overrides=overrides))
    assert res.ok, res.message
    df = res.dataframe
    assert (df["controller.singular_steps"] == 0).all()
    return df["time"].to_numpy(), df[["robot.x", "robot.y", "robot.theta"]].to_numpy()


def errors_and_orders(cfg, law, algorithm, reference, alpha=None):
    """The co-simulation's max pose error against ``reference(t)`` at each of STEPS, and
    the orders between them. Every step records the same 0.02 s grid (to rounding: k
    every h), so the reference runs once, on the first step's grid."""
    errs, ref = [], None
    for h in STEPS:
        t, pose = cosim(cfg, law, algorithm, h, alpha)
        every = round(0.02 / h)
        np.testing.assert_array_equal(t, np.arange(0, round(T_END / h) + 1, every) * h)
        if ref is None:
            t_ref, ref = t, reference(t)
        np.testing.assert_allclose(t, t_ref, rtol=0, atol=1e-12)
        errs.append(np.abs(pose - ref).max())
    orders = [np.log2(a / b) for a, b in zip(errs, errs[1:], strict=False)]
    return errs, orders


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_fl_circle_converges_at_first_order(base_config, algorithm):
    def reference(t):
        y, _, _ = fl_circle(POLE, X0, Y0, TH0, 1.0, T_END, t)  # xi(0) = v_r(0) = 1 m/s
        return y[:3].T

    errs, orders = errors_and_orders(base_config, "fl", algorithm, reference)
    assert errs[-1] < 5e-3, errs
    for p in orders:
        assert 0.85 < p < 1.15, (errs, orders)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_fl_chaos_circle_with_gyroscope_converges_at_first_order(base_config, algorithm):
    """All four FMUs matter here: the gyroscope's theta, theta', theta'', theta''' drive
    the error dynamics (alpha = 0.05), eta(0) = omega_r(0) = 1 rad/s."""
    alpha = 0.05

    def reference(t):
        y, _, _ = fl_chaos_circle(POLE, alpha, X0, Y0, TH0, 1.0, (1.0, -1.0), T_END, t)
        return y[:3].T

    errs, orders = errors_and_orders(base_config, "fl_chaos", algorithm, reference, alpha)
    assert errs[-1] < 5e-3, errs
    for p in orders:
        assert 0.85 < p < 1.15, (errs, orders)
