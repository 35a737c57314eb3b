"""Independent monolithic references of gyrobot's closed loops (no co-simulation).

Written directly from docs/derivations.md with numpy and scipy, sharing no code with the
FMUs' model modules, so a co-simulation can be checked against them: the plant, the
controller's extension state and the gyroscope are one ODE integrated by
``scipy.integrate.solve_ivp`` at tight tolerances.

Only the paper's circle reference is written here: x_r = cos t, y_r = sin t, so
v_r = 1 m/s, omega_r = 1 rad/s, theta_r = t + pi/2 and v_r' = omega_r' = 0.
"""

import numpy as np
from scipy.integrate import solve_ivp

GYRO = dict(a2=100.0, b1=1.0, c1=0.5, c2=0.05, f=35.5, w=2.0)


def circle(t):
    """(x_r, y_r, x_r', y_r', x_r'', y_r'', theta_r) of the unit circle at time t [s]."""
    c, s = np.cos(t), np.sin(t)
    return c, s, -s, c, -c, -s, t + np.pi / 2


def gyro_rhs(t, th, thd, p=GYRO):
    """theta'' of the gyroscope (eq 2), with the printed nonlinear force."""
    g = p["a2"] * (1 - np.cos(th)) ** 2 / np.sin(th) ** 3 - p["b1"] * np.sin(th)
    return -g - p["c1"] * thd - p["c2"] * thd**3 + p["f"] * np.sin(p["w"] * t) * np.sin(th)


def gyro_jerk(t, th, thd, p=GYRO):
    """theta''' along the flow, by differentiating eq 2 (g' from the printed g)."""
    thdd = gyro_rhs(t, th, thd, p)
    s, c = np.sin(th), np.cos(th)
    gp = p["a2"] * (2 * (1 - c) * s * s**3 - (1 - c) ** 2 * 3 * s**2 * c) / s**6 - p["b1"] * c
    return (-gp * thd - (p["c1"] + 3 * p["c2"] * thd**2) * thdd
            + p["f"] * p["w"] * np.cos(p["w"] * t) * s + p["f"] * np.sin(p["w"] * t) * c * thd)


def fl_circle(pole, x0, y0, th0, xi0, t_end, t_eval):
    """Law ``fl`` on the kinematic robot, circle reference. State (x, y, th, xi).
    Returns the solution's y (4 x len(t_eval)) and the commands (v, w) on t_eval."""
    kd, kp = -2 * pole, pole * pole

    def law(t, s):
        x, y, th, xi = s
        xr, yr, xrd, yrd, xrdd, yrdd, _ = circle(t)
        V1 = xrdd + kd * (xrd - xi * np.cos(th)) + kp * (xr - x)
        V2 = yrdd + kd * (yrd - xi * np.sin(th)) + kp * (yr - y)
        return V1 * np.cos(th) + V2 * np.sin(th), (V2 * np.cos(th) - V1 * np.sin(th)) / xi

    def rhs(t, s):
        x, y, th, xi = s
        xidot, w = law(t, s)
        return [xi * np.cos(th), xi * np.sin(th), w, xidot]

    sol = solve_ivp(rhs, (0.0, t_end), [x0, y0, th0, xi0], method="DOP853", rtol=1e-11,
                    atol=1e-12, t_eval=t_eval)
    assert sol.success, sol.message
    w = np.array([law(t, s)[1] for t, s in zip(sol.t, sol.y.T, strict=True)])
    return sol.y, sol.y[3], w


def fl_chaos_circle(pole, alpha, x0, y0, th0, eta0, g0, t_end, t_eval):
    """Law ``fl_chaos`` on the kinematic robot, circle reference, synchronised with the
    gyroscope. State (x, y, th, eta, theta_g, theta_g'). Returns (y, v, w) on t_eval."""
    kd, kp = -2 * pole, pole * pole
    vr, wr, vrd, wrd = 1.0, 1.0, 0.0, 0.0

    def law(t, s):
        x, y, th, eta, tg, tgd = s
        xr, yr, _, _, _, _, thr = circle(t)
        ex = np.cos(th) * (xr - x) + np.sin(th) * (yr - y)
        ey = -np.sin(th) * (xr - x) + np.cos(th) * (yr - y)
        eth = thr - th
        tgdd = gyro_rhs(t, tg, tgd)
        tgddd = gyro_jerk(t, tg, tgd)
        y1d = -eta * ex + vr * np.sin(eth)
        y2d = wr - eta
        V1 = alpha * tgdd + kd * (alpha * tgd - y1d) + kp * (alpha * tg - ey)
        V2 = alpha * tgddd + kd * (alpha * tgdd - y2d) + kp * (alpha * tgd - eth)
        l1 = (vr * wr - 2 * vr * eta) * np.cos(eth) - ey * eta**2 + vrd * np.sin(eth)
        v = (V1 - l1 - ex * (V2 - wrd)) / eta
        return v, wrd - V2, (ex, ey, eth), tgdd

    def rhs(t, s):
        x, y, th, eta, tg, tgd = s
        v, etadot, _, tgdd = law(t, s)
        return [v * np.cos(th), v * np.sin(th), eta, etadot, tgd, tgdd]

    sol = solve_ivp(rhs, (0.0, t_end), [x0, y0, th0, eta0, *g0], method="DOP853",
                    rtol=1e-11, atol=1e-12, t_eval=t_eval)
    assert sol.success, sol.message
    v = np.array([law(t, s)[0] for t, s in zip(sol.t, sol.y.T, strict=True)])
    return sol.y, v, sol.y[3]
