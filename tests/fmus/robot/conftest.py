"""Helpers shared by the robot tests."""

import math

from scipy.integrate import solve_ivp

M, I, B, R = 10.0, 1.25, 1.0, 0.1  # paper section 8.3, typed here as the test's reference


def dynamic_ivp(state, tau1, tau2, h, m=M, I=I, b=B, r=R):
    """Eq 3 + eq 9 (written out here) with held torques, solve_ivp (DOP853, rtol 1e-12)."""
    def rhs(t, s):
        x, y, th, v, w = s
        return [v * math.cos(th), v * math.sin(th), w,
                (tau1 + tau2) / (m * r), b * (tau1 - tau2) / (2 * I * r)]
    sol = solve_ivp(rhs, (0.0, h), state, method="DOP853", rtol=1e-12, atol=1e-14)
    return sol.y[:, -1]
