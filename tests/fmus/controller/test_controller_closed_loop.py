"""Controller model (fmus/controller/controller_model.py): the exact closed loop (no
co-simulation): scipy solve_ivp of plant + controller state, references and gyroscope
written here, against the analytic error decay the poles prescribe.
"""

import math
from functools import cache

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from fmus.controller import controller_model as model
from tests.fmus.controller.conftest import (
    EPS,
    I_,
    KINEMATIC,
    B,
    M,
    R,
    assert_decays_as_analytic,
    frame_errors_test,
)

# == exact closed loop (no co-simulation) ====================================================
T = sp.Symbol("t", real=True)
CURVES = {  # the paper's section 8.1 curves with their continuous headings
    "circle": (sp.cos(T), sp.sin(T), T + sp.pi / 2),
    "sine": (T, sp.sin(T), sp.atan(sp.cos(T))),
}


@cache
def reference(curve):
    """t -> the reference's signals (eq 6), derived here with sympy."""
    X, Y, TH = CURVES[curve]
    Xd, Yd, Xdd, Ydd = sp.diff(X, T), sp.diff(Y, T), sp.diff(X, T, 2), sp.diff(Y, T, 2)
    v_r = sp.sqrt(Xd ** 2 + Yd ** 2)
    w_r = (Xd * Ydd - Yd * Xdd) / (Xd ** 2 + Yd ** 2)
    exprs = {"x_r": X, "y_r": Y, "theta_r": TH, "v_r": v_r, "omega_r": w_r,
             "v_r_dot": sp.diff(v_r, T), "omega_r_dot": sp.diff(w_r, T), "x_r_dot": Xd,
             "y_r_dot": Yd, "x_r_ddot": Xdd, "y_r_ddot": Ydd, "theta_r_dot": sp.diff(TH, T)}
    f = sp.lambdify(T, list(exprs.values()), "math")
    return lambda t: dict(zip(exprs, f(t), strict=True))


@cache
def gyro_signal():
    """Analytic stand-in for the gyroscope: theta_g(t) and three derivatives."""
    g = 0.8 * sp.sin(1.7 * T) + 0.3 * sp.cos(3.1 * T + 0.4)
    return sp.lambdify(T, [sp.diff(g, T, k) for k in range(4)], "math")


@cache
def gyro_equation():
    """The paper's gyroscope (eq 2, defaults) written here: (F, theta''') along the flow."""
    th, om = sp.symbols("th om", real=True)
    a2, b1, c1, c2, w, f = 100, 1, sp.Rational(1, 2), sp.Rational(1, 20), 2, sp.Rational(71, 2)
    g = a2 * sp.tan(th / 2) / (2 * sp.cos(th / 2) ** 2) - b1 * sp.sin(th)  # = eq 1's force
    F = -g - c1 * om - c2 * om ** 3 + f * sp.sin(w * T) * sp.sin(th)
    F3 = sp.diff(F, T) + sp.diff(F, th) * om + sp.diff(F, om) * F
    return sp.lambdify((T, th, om), [F, F3], "math")


def test_reference_and_gyro_fixtures_are_consistent():
    """theta_r' = omega_r and theta_r = atan2(y_r', x_r') (mod 2 pi): the headings written
    above are right; the gyroscope's force form equals eq 1's."""
    for curve in CURVES:
        for t in np.linspace(0.1, 3.0, 7):
            r = reference(curve)(t)
            assert r["theta_r_dot"] == pytest.approx(r["omega_r"], rel=1e-12, abs=1e-12)
            diff = r["theta_r"] - math.atan2(r["y_r_dot"], r["x_r_dot"])
            assert math.remainder(diff, 2 * math.pi) == pytest.approx(0.0, abs=1e-12)
    for x in (0.3, -1.1, 2.0):
        eq1 = 100 * (1 - math.cos(x)) ** 2 / math.sin(x) ** 3
        assert 100 * math.tan(x / 2) / (2 * math.cos(x / 2) ** 2) == pytest.approx(eq1)


def frame_error_rates(x, y, th, xd, yd, thd, r):
    """d/dt of eq 7 by the chain rule, for robot velocities (xd, yd, thd)."""
    dx, dy = r["x_r"] - x, r["y_r"] - y
    dxd, dyd = r["x_r_dot"] - xd, r["y_r_dot"] - yd
    c, s = math.cos(th), math.sin(th)
    return (-s * thd * dx + c * dxd + c * thd * dy + s * dyd,
            -c * thd * dx - s * dxd - s * thd * dy + c * dyd,
            r["theta_r_dot"] - thd)


def second_order(e0, de0, p1, p2, t):
    """Solution of e'' - (p1 + p2) e' + p1 p2 e = 0 with e(0) = e0, e'(0) = de0."""
    if p1 == p2:
        return (e0 + (de0 - p1 * e0) * t) * np.exp(p1 * t)
    A = (de0 - p2 * e0) / (p1 - p2)
    return A * np.exp(p1 * t) + (e0 - A) * np.exp(p2 * t)


def closed_loop(law, curve, gyro, poles, horizon, offset, alpha=0.05):
    """Exact closed loop from the robot pose reference + offset (dx, dy, dtheta);
    returns (t, tracked errors (2, n), analytic (2, n), whether the regularisation acted)."""
    par = model.law_parameters(*poles, alpha, M, I_, B, R, EPS)
    ref = reference(curve)
    r0 = ref(0.0)
    z0 = [r0["x_r"] + offset[0], r0["y_r"] + offset[1], r0["theta_r"] + offset[2]]
    kinematic = law in KINEMATIC
    if kinematic:
        z0.append(model.initial_extension(law, r0["v_r"], r0["omega_r"], 0.0, 0.0, EPS))
    else:
        z0 += [r0["v_r"] + 0.2, r0["omega_r"] - 0.3]
    n_plant = len(z0)
    if gyro == "gyroscope":
        z0 += [1.0, -1.0]          # the paper's (theta, theta')(0)
    acted = []

    def signals(t, z):
        r = ref(t)
        if gyro == "gyroscope":
            F, F3 = gyro_equation()(t, z[n_plant], z[n_plant + 1])
            g = [z[n_plant], z[n_plant + 1], F, F3]
        else:
            g = gyro_signal()(t) if gyro else [0.0] * 4
        inp = {n: r[n] for n in model.REFERENCE_INPUTS}
        inp.update(zip(model.GYRO_INPUTS, g, strict=True))
        inp.update(x=z[0], y=z[1], theta=z[2], v=0.0 if kinematic else z[3],
                   omega=0.0 if kinematic else z[4])
        return r, g, inp

    def rhs(t, z):
        r, g, inp = signals(t, z)
        out = model.evaluate(law, z[3] if kinematic else 0.0, inp, par)
        acted.append(out["regularised"])
        if kinematic:
            v, w = out["v_cmd"], out["omega_cmd"]
            dz = [v * math.cos(z[2]), v * math.sin(z[2]), w, out["ext_dot"]]
        else:   # eq 9 with the true parameters = the nominal ones
            v, w = z[3], z[4]
            dz = [v * math.cos(z[2]), v * math.sin(z[2]), w,
                  (out["tau1"] + out["tau2"]) / (M * R),
                  B * (out["tau1"] - out["tau2"]) / (2 * I_ * R)]
        if gyro == "gyroscope":
            dz += [g[1], g[2]]
        return dz

    def tracked(t, z, dz=None):
        """(yd_i - y_i) for both channels, and their rates if dz is given."""
        r, g, _ = signals(t, z)
        e = frame_errors_test(z[0], z[1], z[2], r)
        rates = frame_error_rates(z[0], z[1], z[2], dz[0], dz[1], dz[2], r) if dz else None
        if law == "fl":
            err = (r["x_r"] - z[0], r["y_r"] - z[1])
            der = dz and (r["x_r_dot"] - dz[0], r["y_r_dot"] - dz[1])
        elif law == "torque_fl":
            err = (r["x_r"] - z[0], r["theta_r"] - z[2])
            der = dz and (r["x_r_dot"] - dz[0], r["theta_r_dot"] - dz[2])
        else:
            k = 1 if law == "fl_chaos" else 0      # e_y or e_x
            err = (alpha * g[0] - e[k], alpha * g[1] - e[2])
            der = dz and (alpha * g[1] - rates[k], alpha * g[2] - rates[2])
        return err, der

    t_eval = np.linspace(0.0, horizon, 201)
    sol = solve_ivp(rhs, (0.0, horizon), z0, method="DOP853", rtol=1e-12, atol=1e-13,
                    t_eval=t_eval)
    assert sol.success, sol.message
    err = np.array([tracked(t, z)[0] for t, z in zip(sol.t, sol.y.T, strict=True)]).T
    e0, de0 = tracked(0.0, z0, rhs(0.0, z0))
    analytic = np.array([second_order(e0[i], de0[i], *poles, sol.t) for i in range(2)])
    return sol.t, err, analytic, any(acted)


OFFSET = (0.3, -0.2, 0.25)        # initial robot pose minus the reference's [m, m, rad]
SMALL = (0.03, -0.02, 0.04)       # for the paper's fast poles (see below)


@pytest.mark.parametrize("law, curve, gyro, poles, horizon, offset", [
    ("fl", "circle", None, (-5.0, -3.0), 3.0, OFFSET),
    ("fl", "sine", None, (-4.0, -4.0), 3.0, OFFSET),
    ("fl_chaos", "circle", "analytic", (-5.0, -3.0), 3.0, OFFSET),
    ("fl_chaos", "circle", "gyroscope", (-4.0, -4.0), 3.0, OFFSET),
    ("torque_fl", "sine", None, (-5.0, -3.0), 3.0, OFFSET),
    ("torque_fl_chaos", "circle", "analytic", (-5.0, -3.0), 3.0, OFFSET),
    ("torque_fl_chaos", "sine", "gyroscope", (-4.0, -4.0), 3.0, OFFSET),
    # the paper's poles (section 8.1: -100; section 8.2: -150 with anti-control). With
    # fl_chaos the heading channel's transient e_th' peaks near |p e0| / e, and eta =
    # w_r - e_th' crosses the singularity eta = 0 unless that stays below w_r = 1, so its
    # start is close: |e0| = 0.01 rad (the test below shows the crossing for OFFSET).
    ("fl", "circle", None, (-100.0, -100.0), 0.1, OFFSET),
    ("fl_chaos", "circle", "gyroscope", (-150.0, -150.0), 0.1, SMALL),
    ("torque_fl", "sine", None, (-100.0, -100.0), 0.1, OFFSET),
    ("torque_fl_chaos", "circle", "gyroscope", (-100.0, -100.0), 0.1, OFFSET),
])
def test_closed_loop_error_decays_as_the_poles_say(law, curve, gyro, poles, horizon, offset):
    t, err, analytic, acted = closed_loop(law, curve, gyro, poles, horizon, offset)
    assert not acted, "the regularisation must not act on this non-singular run"
    assert_decays_as_analytic(err, analytic, f"{law} {curve} {gyro} {poles}")


def test_fl_chaos_with_the_papers_fast_poles_reaches_eta_zero():
    """With poles -150 (section 8.2) and a 0.3 rad start error in the heading channel,
    eta = w_r - e_th' must cross 0: predicted from the analytic error, found by the
    exact closed loop at the same time (then the regularisation takes over)."""
    p, alpha = -150.0, 0.05
    par = model.law_parameters(p, p, alpha, M, I_, B, R, EPS)
    ref, gyro = reference("circle"), gyro_signal()
    r0 = ref(0.0)
    z0 = [r0["x_r"] + OFFSET[0], r0["y_r"] + OFFSET[1], r0["theta_r"] + OFFSET[2],
          model.initial_extension("fl_chaos", r0["v_r"], r0["omega_r"], 0.0, 0.0, EPS)]

    def rhs(t, z):
        inp = {**{n: ref(t)[n] for n in model.REFERENCE_INPUTS},
               **dict(zip(model.GYRO_INPUTS, gyro(t), strict=True)),
               "x": z[0], "y": z[1], "theta": z[2], "v": 0.0, "omega": 0.0}
        out = model.evaluate("fl_chaos", z[3], inp, par)
        return [out["v_cmd"] * math.cos(z[2]), out["v_cmd"] * math.sin(z[2]),
                out["omega_cmd"], out["ext_dot"]]

    level = 0.05        # rad/s, well above eps: the law is still exact there

    def event(t, z):
        return z[3] - level
    event.terminal = True
    sol = solve_ivp(rhs, (0.0, 0.1), z0, method="DOP853", rtol=1e-12, atol=1e-13,
                    events=event)
    assert sol.status == 1, "eta must reach the singularity"
    # analytic: e2 = alpha theta_g' - e_th, e2(0) as set, e2'(0) = alpha theta_g''(0) - 0
    g0 = gyro(0.0)
    e0 = alpha * g0[1] - (r0["theta_r"] - z0[2])
    de0 = alpha * g0[2] - (r0["omega_r"] - z0[3])
    c = de0 - p * e0

    def eta_analytic(t):   # eta = w_r - e_th' = w_r - alpha theta_g'' + e2'
        e2_dot = (c + p * (e0 + c * t)) * math.exp(p * t)
        return ref(t)["omega_r"] - alpha * gyro(t)[2] + e2_dot - level
    t_cross = brentq(eta_analytic, 0.0, sol.t_events[0][0] * 1.5, xtol=1e-14)
    assert sol.t_events[0][0] == pytest.approx(t_cross, rel=1e-8)
    assert t_cross < 0.02
    print(f"fl_chaos, poles -150: eta = {level} at t = {t_cross:.6f} s (analytic), "
          f"{sol.t_events[0][0]:.6f} s (closed loop)")
