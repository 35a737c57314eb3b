"""Independent monolithic references of gyrobot's closed loops (no co-simulation).

Written directly from docs/derivations.md with numpy and scipy, sharing no code with the
FMUs' model modules, so a co-simulation can be checked against them: the plant, the
controller's extension state and the gyroscope are one ODE integrated by scipy at tight
tolerances (``solve_ivp``'s DOP853; the stiff third-order loops by LSODA, :func:`lsoda`).

The kinematic loops use the paper's circle reference: x_r = cos t, y_r = sin t, so
v_r = 1 m/s, omega_r = 1 rad/s, theta_r = t + pi/2 and v_r' = omega_r' = 0. The dynamic
robot's third-order loop (:func:`torque_dfl_loop`) runs on the circle, the sine (t, sin t)
and the sinc (t, sin t / t), with the gyroscope's theta'', theta''', theta'''' by sympy
(:func:`gyro_derivatives_function`).
"""

import functools
import math

import numpy as np
from scipy.integrate import odeint, solve_ivp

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


# == the dynamic robot under torque_dfl / torque_dfl_chaos (docs/derivations.md 3f) ==========
ROBOT = dict(m=10.0, I=1.25, b=1.0, r=0.1)   # the paper's section 8.3 values, written here
_GL = np.polynomial.legendre.leggauss(40)     # Gauss-Legendre nodes / weights on [-1, 1]


#: i times the Gauss-Legendre nodes mapped to u in [0, 1], and row n (0..3) of the
#: weights 0.5 w u^n of the n-th derivative of sin(t)/t (:func:`sinc_derivatives`),
#: complex like the exp(i u t) they multiply (no cast per call)
_GL_U = 0.5 * (_GL[0] + 1.0)
_GL_IU = 1j * _GL_U
_SINC_WEIGHTS = (0.5 * _GL[1] * _GL_U ** np.arange(4)[:, None]).astype(complex)


def sinc_derivatives(t):
    """(d^n/dt^n sin(t)/t for n = 0..3) from sin(t)/t = int_0^1 cos(u t) du, so that the
    n-th derivative is int_0^1 u^n cos(u t + n pi/2) du: cos, -sin, -cos, sin of u t for
    n = 0..3 (40-point Gauss-Legendre: exact to rounding for |t| <= 20; no series, no 0/0
    at t = 0). All four from the one exp(i u t) of the 40 nodes (its real part cos u t,
    its imaginary part sin u t)."""
    q = (_SINC_WEIGHTS @ np.exp(_GL_IU * t)).tolist()
    return (q[0].real, -q[1].imag, -q[2].real, q[3].imag)


def curve(shape, t):
    """((x_r, x_r', x_r'', x_r'''), (y_r, ...)) of the paper's curves at t [s]: circle
    (cos t, sin t), sine (t, sin t), sinc (t, sin t / t)."""
    if shape == "circle":
        c, s = math.cos(t), math.sin(t)
        return (c, -s, -c, s), (s, c, -s, -c)
    x = (t, 1.0, 0.0, 0.0)
    if shape == "sine":
        c, s = math.cos(t), math.sin(t)
        return x, (s, c, -s, -c)
    return x, sinc_derivatives(t)


def start_on(shape):
    """The reference's pose (x, y, theta) and (v_r, omega_r, v_r') at t = 0 (eq 6)."""
    (x, xd, xdd, _), (y, yd, ydd, _) = curve(shape, 0.0)
    v = np.hypot(xd, yd)
    return (x, y, np.arctan2(yd, xd)), (v, (xd * ydd - yd * xdd) / v**2,
                                        (xd * xdd + yd * ydd) / v)


@functools.cache
def gyro_derivatives_function():
    """(theta'', theta''', theta'''') of the gyroscope along the flow: eq 2 differentiated
    along (theta', theta'') by sympy here, lambdified for numpy. The force is written in
    the exact half-angle form of derivations.md section 1, a2/2 tan(x/2) sec^2(x/2) -
    b1 sin x: the printed (1 - cos x)^2 / sin^3 x differentiated twice loses every digit
    near x = 0 (the 0/0 of sin^-5), which stalls an adaptive integrator there."""
    import sympy as sp

    t, th, om = sp.symbols("t th om", real=True)
    p = {k: sp.nsimplify(v) for k, v in GYRO.items()}
    g = p["a2"] * sp.tan(th / 2) / (2 * sp.cos(th / 2) ** 2) - p["b1"] * sp.sin(th)
    F = -g - p["c1"] * om - p["c2"] * om**3 + p["f"] * sp.sin(p["w"] * t) * sp.sin(th)

    def ddt(e):
        return sp.diff(e, t) + sp.diff(e, th) * om + sp.diff(e, om) * F

    F3 = ddt(F)
    return sp.lambdify((t, th, om), [F, F3, ddt(F3)], "math", cse=True)  # scalars only


def torque_dfl_loop(shape, poles, alpha, chaos, m_true, pose0, vw0, a0, t_eval,
                    gyro0=(1.0, -1.0)):
    """Continuous-time torque_dfl (chaos False) or torque_dfl_chaos on the dynamic robot
    (eqs 3, 9), written from 3f with numpy. The controller has the nominal ROBOT m; the
    plant has m_true. State (x, y, th, v, w, a, theta_g, theta_g').

    Returns
    -------
    t, y : the solution on t_eval (8 x n); target : (2 x n) p_r - alpha (theta_g,
        theta_g') (p_r for chaos False); tau : (2 x n) the torques; vmin: min |v|.
    """
    p1, p2, p3 = poles
    k2, k1, k0 = -(p1 + p2 + p3), p1 * p2 + p1 * p3 + p2 * p3, -p1 * p2 * p3
    m, I_, b, r = ROBOT["m"], ROBOT["I"], ROBOT["b"], ROBOT["r"]
    gyro = gyro_derivatives_function()
    al = alpha if chaos else 0.0

    def law(t, z):
        x, y, th, v, w, a, tg, tgd = z.tolist()  # Python floats: math is faster on them
        g = (tg, tgd, *gyro(t, tg, tgd))
        X, Y = curve(shape, t)
        xd = [X[k] - al * g[k] for k in range(4)]
        yd = [Y[k] - al * g[k + 1] for k in range(4)]
        c, s = math.cos(th), math.sin(th)
        px = (x, v * c, a * c - v * w * s)
        py = (y, v * s, a * s + v * w * c)
        U1 = xd[3] + k2 * (xd[2] - px[2]) + k1 * (xd[1] - px[1]) + k0 * (xd[0] - px[0])
        U2 = yd[3] + k2 * (yd[2] - py[2]) + k1 * (yd[1] - py[1]) + k0 * (yd[0] - py[0])
        j = U1 * c + U2 * s + v * w * w
        wdot = (U2 * c - U1 * s - 2 * a * w) / v
        tau1 = m * r * a / 2 + I_ * r * wdot / b
        tau2 = m * r * a / 2 - I_ * r * wdot / b
        return j, tau1, tau2, g, (X[0] - al * g[0], Y[0] - al * g[1])

    def rhs(t, z):
        x, y, th, v, w, a, tg, tgd = z.tolist()
        j, tau1, tau2, g, _ = law(t, z)
        return [v * math.cos(th), v * math.sin(th), w, (tau1 + tau2) / (m_true * r),
                b * (tau1 - tau2) / (2 * I_ * r), j, tgd, g[2]]

    z0 = [*pose0, *vw0, a0, *gyro0]
    # rtol 1e-10: 100 times below the tightest bound its users assert (1e-8 m, the
    # synchronised error at the nominal mass); measured against a far tighter run in
    # :func:`lsoda`'s docstring
    t, y = lsoda(rhs, 0.0, z0, t_eval, rtol=1e-10, atol=1e-11)
    parts = [law(u, z) for u, z in zip(t, y.T, strict=True)]
    target = np.array([q[4] for q in parts]).T
    tau = np.array([q[1:3] for q in parts]).T
    return t, y, target, tau, float(np.min(np.abs(y[3])))


def lsoda(rhs, t0, z0, t_eval, rtol, atol):
    """``(t_eval, y)``: ``z' = rhs(t, z)`` from ``z(t0) = z0``, y (n_states x len(t_eval))
    at t_eval (increasing, >= t0), by ODEPACK's LSODA (``scipy.integrate.odeint``:
    Adams, or BDF where the problem is stiff; each output interpolated, no restart).

    The torque_dfl loops are stiff at tight tolerances: their closed-loop poles (-100
    to -150, three per channel) held DOP853 (``solve_ivp``) to steps of about 1 ms at
    rtol 1e-10 over the whole horizon, 35,000 evaluations over 3 s against LSODA's
    3,000. Measured 2026-12-17 against DOP853 at rtol 1e-13 on every loop of
    tests/fmus/controller/test_torque_dfl.py at rtol 1e-10, atol 1e-11: positions within
    3.4e-11 m (DOP853 at 1e-10: 1.7e-13 m), the synchronisation error p_d - p within
    1.2e-11 m, every state within 5e-8; 0.62 s of CPU for the 17 loops against 8.2 s."""
    t_eval = np.asarray(t_eval, float)
    first = t_eval[0] == t0
    t = t_eval if first else np.concatenate(([t0], t_eval))
    y, info = odeint(lambda z, u: rhs(u, z), z0, t, rtol=rtol, atol=atol, mxstep=10**6,
                     full_output=True)
    assert info["message"] == "Integration successful.", info["message"]
    return t_eval, (y if first else y[1:]).T
