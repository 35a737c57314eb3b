"""Helpers shared by the controller tests."""

import math

import numpy as np

from fmus.controller import controller_model as model

LAWS = ("fl", "fl_chaos", "torque_fl", "torque_fl_chaos")
KINEMATIC = ("fl", "fl_chaos")
DFL_LAWS = ("dfl", "dfl_chaos")          # beyond the paper (derivations.md 3e; test_dfl.py)
EPS = 1e-3
M, I_, B, R = 10.0, 1.25, 1.0, 0.1      # the paper's section 8.3 values, written here


def random_case(rng, law):
    """Random non-singular inputs, extension state and parameters."""
    inp = {n: rng.uniform(-2.0, 2.0) for n in model.INPUTS}
    if law == "torque_fl":
        while abs(math.cos(inp["theta"])) < 0.2:
            inp["theta"] = rng.uniform(-2.0, 2.0)
    ext = rng.choice((-1, 1)) * rng.uniform(0.3, 2.0)
    poles = (rng.uniform(-12.0, -0.5), rng.uniform(-12.0, -0.5))
    par = model.law_parameters(*poles, rng.uniform(0.01, 1.0), rng.uniform(1.0, 20.0),
                               rng.uniform(0.2, 3.0), rng.uniform(0.3, 2.0),
                               rng.uniform(0.05, 0.5), EPS)
    return inp, ext, par


def frame_errors_test(x, y, th, r):
    dx, dy = r["x_r"] - x, r["y_r"] - y
    return (math.cos(th) * dx + math.sin(th) * dy, -math.sin(th) * dx + math.cos(th) * dy,
            r["theta_r"] - th)


def assert_decays_as_analytic(err, analytic, label):
    """Each channel's tracked error (2, n) follows the analytic second-order solution to a
    relative 1e-6 of its peak, and really decays (end below 5 % of the peak)."""
    for i in range(2):
        scale = np.max(np.abs(analytic[i]))
        dev = np.max(np.abs(err[i] - analytic[i])) / scale
        print(f"{label}: channel {i + 1} |e0| {abs(err[i, 0]):.3g}, max|e| {scale:.3g}, "
              f"max deviation / max|e| = {dev:.2e}")
        assert dev < 1e-6
        # and it really decays: the end error is the analytic one, far below the start
        assert abs(err[i, -1]) < 0.05 * scale
