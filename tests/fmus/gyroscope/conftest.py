"""Helpers shared by the gyroscope tests."""


import numpy as np
from scipy.integrate import solve_ivp

from fmus.gyroscope import gyroscope_model as model

D = model.DEFAULTS


# -- helpers ---------------------------------------------------------------------------
def step_model(p, t0, h, n, theta0, theta_dot0, tolerance=D["tolerance"]):
    """Step the model module like a co-simulation master: t_k = t0 + k h."""
    rows = [(t0, *model.outputs(t0, theta0, theta_dot0, p))]
    x, xd, h_try = theta0, theta_dot0, None
    for k in range(n):
        t = t0 + k * h
        x, xd, h_try = model.advance(t, x, xd, h, p, tolerance, D["wall_margin"], h_try)
        rows.append((t + h, *model.outputs(t + h, x, xd, p)))
    return np.array(rows)


def reference(p, t0, times, theta0, theta_dot0, rtol=1e-10, atol=1e-12):
    """scipy DOP853 on eq 2 (the model's rhs), evaluated at ``times``."""
    sol = solve_ivp(lambda t, y: model.rhs(t, y, p), (t0, times[-1]), [theta0, theta_dot0],
                    method="DOP853", rtol=rtol, atol=atol, t_eval=times)
    assert sol.success
    return sol.y.T
