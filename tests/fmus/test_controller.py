"""Controller FMU: the four laws against independent references.

- each law's closed form against a sympy derivation done here (differentiate the outputs
  twice along the plant, solve for the inputs that make the second derivatives equal V);
- the exact closed loop (scipy solve_ivp of plant + controller state, references and
  gyroscope written here) against the analytic error decay the poles prescribe;
- the exact integration of xi / eta against solve_ivp, the declared dependencies against
  perturbations, the regularisation;
- the built FMU through fmpy against the model module; the README table vs INTERFACE.
"""

import math
import random
import re
from functools import cache
from pathlib import Path

import fmpy
import numpy as np
import pytest
import sympy as sp
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from fmus.controller import controller_model as model
from fmus.controller.controller_fmu import Controller

LAWS = ("fl", "fl_chaos", "torque_fl", "torque_fl_chaos")
KINEMATIC = ("fl", "fl_chaos")
CHAOS = ("fl_chaos", "torque_fl_chaos")
M, I_, B, R = 10.0, 1.25, 1.0, 0.1      # the paper's section 8.3 values, written here
EPS = 1e-3
README = Path(model.__file__).with_name("README.md")


# == sympy derivation of the four laws =======================================================
S = {n: sp.Symbol(n, real=True) for n in model.INPUTS}
EXT, KD, KP, ALPHA, SM, SI, SB, SR, U1, U2 = sp.symbols(
    "ext k_d k_p alpha m I b r u1 u2", real=True)
ARGS = [*(S[n] for n in model.INPUTS), EXT, KD, KP, ALPHA, SM, SI, SB, SR]


def lie(expr, field):
    """Time derivative of expr along the vector field {symbol: its time derivative}."""
    return sp.expand(sum(sp.diff(expr, s) * ds for s, ds in field.items()))


def frame_errors_sym():
    """Eq 7, written from the figure: the position error rotated into the robot frame."""
    x, y, th = S["x"], S["y"], S["theta"]
    dx, dy = S["x_r"] - x, S["y_r"] - y
    return (sp.cos(th) * dx + sp.sin(th) * dy, -sp.sin(th) * dx + sp.cos(th) * dy,
            S["theta_r"] - th)


@cache
def derived_law(law):
    """(u1, u2) solving y'' = V for the law's outputs, as functions of ARGS.

    fl: u = (xi', omega); fl_chaos: u = (v, eta'); torque laws: u = (tau1, tau2)."""
    x, y, th, v, w = (S[n] for n in model.ROBOT_INPUTS)
    # the reference as a unicycle (eq 5); v_r' and w_r' are the inputs v_r_dot, omega_r_dot
    ref_field = {S["x_r"]: S["v_r"] * sp.cos(S["theta_r"]),
                 S["y_r"]: S["v_r"] * sp.sin(S["theta_r"]),
                 S["theta_r"]: S["omega_r"], S["v_r"]: S["v_r_dot"],
                 S["omega_r"]: S["omega_r_dot"]}
    g = [ALPHA * S[n] for n in model.GYRO_INPUTS]
    chaos_desired = ((g[0], g[1], g[2]), (g[1], g[2], g[3]))
    e_x, e_y, e_th = frame_errors_sym()
    if law == "fl":      # plant: unicycle with v = xi (state), xi' = u1, w = u2
        field = {x: EXT * sp.cos(th), y: EXT * sp.sin(th), th: U2, EXT: U1}
        outputs = (x, y)
        desired = ((S["x_r"], S["x_r_dot"], S["x_r_ddot"]),
                   (S["y_r"], S["y_r_dot"], S["y_r_ddot"]))
    elif law == "fl_chaos":  # plant: unicycle with v = u1, w = eta (state), eta' = u2
        field = {x: U1 * sp.cos(th), y: U1 * sp.sin(th), th: EXT, EXT: U2, **ref_field}
        outputs, desired = (e_y, e_th), chaos_desired
    else:                # plant: unicycle + eq 9, torques u1 = tau1, u2 = tau2
        field = {x: v * sp.cos(th), y: v * sp.sin(th), th: w,
                 v: (U1 + U2) / (SM * SR), w: SB * (U1 - U2) / (2 * SI * SR)}
        if law == "torque_fl":
            outputs = (x, th)
            desired = ((S["x_r"], S["x_r_dot"], S["x_r_ddot"]),
                       (S["theta_r"], S["omega_r"], S["omega_r_dot"]))
        else:
            field.update(ref_field)
            outputs, desired = (e_x, e_th), chaos_desired
    residuals = []
    for h, (yd, yd1, yd2) in zip(outputs, desired, strict=True):
        h1 = lie(h, field)
        assert not h1.has(U1, U2)  # relative degree 2
        h2 = lie(h1, field)
        residuals.append(h2 - (yd2 + KD * (yd1 - h1) + KP * (yd - h)))
    # y'' = V is linear in the inputs: A u = c; solve it (Cramer, no simplification)
    A, c = sp.linear_eq_to_matrix(residuals, [U1, U2])
    assert not (A.has(U1, U2) or c.has(U1, U2))
    det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
    u = ((c[0] * A[1, 1] - A[0, 1] * c[1]) / det, (A[0, 0] * c[1] - c[0] * A[1, 0]) / det)
    return u, sp.lambdify(ARGS, u, "math")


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


def model_u(law, out, ext):
    """The model's counterparts of (u1, u2) of derived_law."""
    return {"fl": (out["ext_dot"], out["omega_cmd"]),
            "fl_chaos": (out["v_cmd"], out["ext_dot"]),
            "torque_fl": (out["tau1"], out["tau2"]),
            "torque_fl_chaos": (out["tau1"], out["tau2"])}[law]


@pytest.mark.parametrize("law", LAWS)
def test_law_equals_sympy_derivation(law):
    _, u_sym = derived_law(law)
    rng = random.Random(f"sympy-{law}")
    worst = 0.0
    for _ in range(50):
        inp, ext, par = random_case(rng, law)
        out = model.evaluate(law, ext, inp, par)
        assert out["regularised"] is False
        expected = u_sym(*(inp[n] for n in model.INPUTS), ext, par["k_d"], par["k_p"],
                         par["alpha"], par["m"], par["I"], par["b"], par["r"])
        for got, want in zip(model_u(law, out, ext), expected, strict=True):
            assert got == pytest.approx(want, rel=1e-9, abs=1e-9)
            worst = max(worst, abs(got - want) / max(abs(want), 1.0))
        # the extension state is the other kinematic command
        if law == "fl":
            assert out["v_cmd"] == ext
        if law == "fl_chaos":
            assert out["omega_cmd"] == ext
    print(f"{law}: max relative deviation from sympy over 50 states {worst:.2e}")


def test_printed_eq29_differs_from_the_derivation():
    """Erratum, eq 29: the printed factor (r I/b +- (r m/2) e_x) is wrong. The corrected law
    equals the sympy derivation (test above); the printed one does not."""
    _, u_sym = derived_law("torque_fl_chaos")
    rng = random.Random("eq29")
    for _ in range(5):
        inp, ext, par = random_case(rng, "torque_fl_chaos")
        out = model.evaluate("torque_fl_chaos", ext, inp, par)
        e_x, e_y, _ = frame_errors_test(inp["x"], inp["y"], inp["theta"], inp)
        rm2, rIb = par["r"] * par["m"] / 2, par["r"] * par["I"] / par["b"]
        # tau1 - tau2 = -2 (rI/b) W holds for the corrected form, whatever e_y
        W = -(out["tau1"] - out["tau2"]) / (2 * rIb)
        printed = (out["tau1"] + rm2 * (e_y - e_x) * W, out["tau2"] + rm2 * (e_y - e_x) * W)
        truth = u_sym(*(inp[n] for n in model.INPUTS), ext, par["k_d"], par["k_p"],
                      par["alpha"], par["m"], par["I"], par["b"], par["r"])
        assert out["tau1"] == pytest.approx(truth[0], rel=1e-9)
        assert abs(printed[0] - truth[0]) > 1e-3 * abs(truth[0])


# == gains, linearity of the extension, exact integration, dependencies =====================
@pytest.mark.parametrize("poles, k_d, k_p", [
    ((-100.0, -100.0), 200.0, 1e4),
    ((-150.0, -150.0), 300.0, 22500.0),
    ((-5.0, -3.0), 8.0, 15.0),
    ((-0.5, -20.0), 20.5, 10.0),
])
def test_gains(poles, k_d, k_p):
    assert model.gains(*poles) == (pytest.approx(k_d), pytest.approx(k_p))
    # the characteristic polynomial s^2 + k_d s + k_p has exactly these roots
    assert sorted(np.roots([1.0, k_d, k_p]).real) == pytest.approx(sorted(poles))


@pytest.mark.parametrize("poles", [(1.0, -1.0), (0.0, -1.0), (-1.0, math.nan),
                                   (-1.0, -math.inf), (-math.inf, -1.0)])
def test_gains_reject_non_negative_or_non_finite_poles(poles):
    with pytest.raises(ValueError, match="pole"):
        model.gains(*poles)


@pytest.mark.parametrize("name, value", [("alpha", 2.0), ("alpha", 0.0), ("m", 0.0),
                                         ("I", -1.0), ("b", 0.0), ("r", math.nan),
                                         ("eps", 0.0), ("eps", -1e-3)])
def test_law_parameters_reject(name, value):
    kwargs = {"pole1": -1.0, "pole2": -2.0, "alpha": 0.5, "m": M, "I": I_, "b": B, "r": R,
              "eps": EPS, name: value}
    with pytest.raises(ValueError, match=name):
        model.law_parameters(**kwargs)


@pytest.mark.parametrize("law", KINEMATIC)
def test_extension_rate_is_linear_with_slope_minus_k_d(law):
    """Under held inputs s' = c - k_d s: the premise of the exact integration."""
    rng = random.Random(f"lin-{law}")
    for _ in range(10):
        inp, _, par = random_case(rng, law)
        s = [0.4, 1.1, -1.7]
        r = [model.evaluate(law, si, inp, par)["ext_dot"] for si in s]
        assert (r[1] - r[0]) / (s[1] - s[0]) == pytest.approx(-par["k_d"], rel=1e-9)
        assert (r[2] - r[0]) / (s[2] - s[0]) == pytest.approx(-par["k_d"], rel=1e-9)


@pytest.mark.parametrize("law", KINEMATIC)
@pytest.mark.parametrize("h", [1e-3, 0.05, 1.0])
def test_advance_extension_against_solve_ivp(law, h):
    inp, ext, par = random_case(random.Random(f"adv-{law}"), law)
    sol = solve_ivp(lambda t, s: [model.evaluate(law, s[0], inp, par)["ext_dot"]], (0.0, h),
                    [ext], method="DOP853", rtol=1e-12, atol=1e-14)
    got = model.advance_extension(ext, model.evaluate(law, ext, inp, par)["ext_dot"],
                                  par["k_d"], h)
    assert got == pytest.approx(sol.y[0, -1], rel=1e-10, abs=1e-12)


@pytest.mark.parametrize("law", LAWS)
def test_declared_dependencies_match_perturbations(law):
    """An output changes when an input is perturbed iff the input is declared for it."""
    rng = random.Random(f"dep-{law}")
    inp, ext, par = random_case(rng, law)
    base = model.evaluate(law, ext, inp, par)
    for name in model.INPUTS:
        moved = model.evaluate(law, ext, {**inp, name: inp[name] + 0.37}, par)
        for out in model.OUTPUTS:
            declared = name in model.DEPENDENCIES[law].get(out, ())
            changed = moved[out] != base[out]
            assert changed == declared, (law, out, name)
    # the slave declares the union over the laws
    for out in model.OUTPUTS:
        union = {n for d in model.DEPENDENCIES.values() for n in d.get(out, ())}
        assert set(Controller.OUTPUT_DEPENDENCIES[out]) == union


@pytest.mark.parametrize("law, v_r, omega_r, xi_start, eta_start, expected", [
    ("fl", 1.4, 0.0, 0.0, 0.0, 1.4),          # auto: v_r(t0)
    ("fl", -0.7, 0.0, 0.0, 0.0, -0.7),
    ("fl", 0.0, 0.0, 0.0, 0.0, 1.0),          # auto within eps of 0: fallback +1
    ("fl", -0.0, 0.0, 0.0, 0.0, 1.0),         # sign(0) = +1
    ("fl", -5e-4, 0.0, 0.0, 0.0, -1.0),       # fallback with the reference's sign
    ("fl", 1.4, 0.0, 0.3, 0.0, 0.3),          # explicit start
    ("fl_chaos", 1.0, -0.5, 0.0, 0.0, -0.5),  # auto: omega_r(t0)
    ("fl_chaos", 1.0, 0.0, 0.0, 0.0, 1.0),    # the sine reference: omega_r(0) = 0
    ("fl_chaos", 1.0, 0.2, 0.0, 1e-9, 1e-9),  # explicit (tiny) start is honoured
    ("torque_fl", 1.0, 1.0, 0.3, 0.3, 0.0),   # no extension state
    ("torque_fl_chaos", 1.0, 1.0, 0.3, 0.3, 0.0),
])
def test_initial_extension(law, v_r, omega_r, xi_start, eta_start, expected):
    got = model.initial_extension(law, v_r, omega_r, xi_start, eta_start, EPS)
    assert got == expected and math.copysign(1.0, got) == math.copysign(1.0, expected)


# == regularisation ============================================================================
@pytest.mark.parametrize("d, expected, acted", [
    (0.0, EPS, True), (-0.0, EPS, True), (4e-4, EPS, True), (-4e-4, -EPS, True),
    (EPS, EPS, False), (-2.0, -2.0, False), (0.5, 0.5, False),
])
def test_regularise(d, expected, acted):
    assert model.regularise(d, EPS) == (expected, acted)


def test_regularise_does_not_hide_nan():
    value, _ = model.regularise(math.nan, EPS)
    assert math.isnan(value)


def _numerator_at(law, inp, ext, par):
    """sympy: the law's divided command times its denominator, evaluated at the singular
    point (a polynomial there), i.e. what the regularised law must divide by +-eps."""
    u, _ = derived_law(law)
    if law == "fl":
        expr, denom = u[1], EXT                         # omega = N / xi
    elif law == "fl_chaos":
        expr, denom = u[0], EXT                         # v = N / eta
    else:
        expr, denom = (u[0] + u[1]) / (SM * SR), sp.cos(S["theta"])  # v' = N / cos th
    numerator = sp.cancel(sp.together(expr * denom))
    values = {**{S[n]: inp[n] for n in model.INPUTS}, EXT: ext, KD: par["k_d"],
              KP: par["k_p"], ALPHA: par["alpha"], SM: par["m"], SI: par["I"],
              SB: par["b"], SR: par["r"]}
    return float(numerator.subs(values))


@pytest.mark.parametrize("law, where", [
    ("fl", {"ext": 0.0}), ("fl", {"ext": -0.0}), ("fl", {"ext": -3e-4}),
    ("fl_chaos", {"ext": 0.0}), ("fl_chaos", {"ext": 2e-4}),
    ("torque_fl", {"theta": math.pi / 2}), ("torque_fl", {"theta": -math.pi / 2}),
    ("torque_fl", {"theta": math.pi / 2 + 2e-4}),
])
def test_singular_state_gives_finite_regularised_outputs(law, where):
    inp, ext, par = random_case(random.Random(f"sing-{law}"), law)
    ext = where.get("ext", ext)
    inp["theta"] = where.get("theta", inp["theta"])
    out = model.evaluate(law, ext, inp, par)
    assert out["regularised"] is True
    assert all(math.isfinite(out[n]) for n in model.OUTPUTS)
    d = ext if law in KINEMATIC else math.cos(inp["theta"])
    d_reg = EPS if d >= 0.0 else -EPS
    N = _numerator_at(law, inp, ext, par)
    got = {"fl": out["omega_cmd"], "fl_chaos": out["v_cmd"],
           "torque_fl": (out["tau1"] + out["tau2"]) / (par["m"] * par["r"])}[law]
    assert got == pytest.approx(N / d_reg, rel=1e-7)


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


def frame_errors_test(x, y, th, r):
    dx, dy = r["x_r"] - x, r["y_r"] - y
    return (math.cos(th) * dx + math.sin(th) * dy, -math.sin(th) * dx + math.cos(th) * dy,
            r["theta_r"] - th)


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
    for i in range(2):
        scale = np.max(np.abs(analytic[i]))
        dev = np.max(np.abs(err[i] - analytic[i])) / scale
        print(f"{law} {curve} {gyro} {poles}: channel {i + 1} |e0| {abs(err[i, 0]):.3g}, "
              f"max deviation / max|e| = {dev:.2e}")
        assert dev < 1e-6
        # and it really decays: the end error is the analytic one, far below the start
        assert abs(err[i, -1]) < 0.05 * scale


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


# == the built FMU ===========================================================================
@pytest.fixture(scope="module")
def fmu_file(built_fmu):
    return str(built_fmu("controller"))


@pytest.fixture(scope="module")
def fmu_unzipped(fmu_file, tmp_path_factory):
    return extract(fmu_file, str(tmp_path_factory.mktemp("controller_fmu")))


class Fmu:
    """A Controller instance through fmpy's FMU2Slave, initialised with given values."""

    def __init__(self, fmu_file, unzipdir, law, values, name="ctrl"):
        md = read_model_description(fmu_file)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                             modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.setString([self.vr["law"]], [law])
        self.set(values)

    def set(self, values):
        if values:
            self.fmu.setReal([self.vr[n] for n in values], list(values.values()))

    def get(self, names=model.OUTPUTS):
        return dict(zip(names, self.fmu.getReal([self.vr[n] for n in names]), strict=True))

    def singular_steps(self):
        return self.fmu.getInteger([self.vr["singular_steps"]])[0]

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def test_fmu_validates(fmu_file):
    assert validate_fmu(fmu_file) == []
    md = read_model_description(fmu_file)
    deps = {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs}
    for out in model.OUTPUTS:
        assert deps[out] == {n for d in model.DEPENDENCIES.values() for n in d.get(out, ())}
    assert deps["singular_steps"] == set()


@pytest.mark.parametrize("law", LAWS)
def test_fmu_equals_model_with_direct_feedthrough(fmu_file, fmu_unzipped, law):
    rng = random.Random(f"fmu-{law}")
    inp, _, par = random_case(rng, law)
    params = {"pole1": -4.0, "pole2": -6.0, "alpha": 0.3, "m": 12.0, "I": 1.1, "b": 0.9,
              "r": 0.12, "eps": EPS}
    par = model.law_parameters(**params)
    c = Fmu(fmu_file, fmu_unzipped, law, {**params, **inp})
    try:
        c.fmu.exitInitializationMode()
        ext = model.initial_extension(law, inp["v_r"], inp["omega_r"], 0.0, 0.0, EPS)
        want = model.evaluate(law, ext, inp, par)
        got = c.get()
        for n in model.OUTPUTS:
            assert got[n] == pytest.approx(want[n], rel=1e-14, abs=1e-14), n
        # direct feedthrough: new inputs change the outputs without a step
        inp2 = {n: v + rng.uniform(-0.3, 0.3) for n, v in inp.items()}
        c.set(inp2)
        got2 = c.get()
        want2 = model.evaluate(law, ext, inp2, par)
        for n in model.OUTPUTS:
            assert got2[n] == pytest.approx(want2[n], rel=1e-14, abs=1e-14), n
        feedthrough = {"fl": ("omega_cmd",), "fl_chaos": ("v_cmd",),
                       "torque_fl": ("tau1", "tau2"), "torque_fl_chaos": ("tau1", "tau2")}[law]
        for n in ("e_x", "e_y", "e_theta", *feedthrough):
            assert got2[n] != got[n], n
        state_only = {"fl": "v_cmd", "fl_chaos": "omega_cmd"}.get(law)
        if state_only:
            assert got2[state_only] == got[state_only] == ext
        # one step with the inputs held: the state by solve_ivp, the outputs for it
        h = 0.02
        c.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=h)
        if law in KINEMATIC:
            ext = solve_ivp(lambda t, s: [model.evaluate(law, s[0], inp2, par)["ext_dot"]],
                            (0.0, h), [ext], rtol=1e-12, atol=1e-14).y[0, -1]
        want3 = model.evaluate(law, ext, inp2, par)
        got3 = c.get()
        for n in model.OUTPUTS:
            assert got3[n] == pytest.approx(want3[n], rel=1e-9, abs=1e-12), n
        assert c.singular_steps() == 0
    finally:
        c.close()


def test_fmu_counts_regularised_steps(fmu_file, fmu_unzipped):
    # torque_fl at cos(theta) = 0
    c = Fmu(fmu_file, fmu_unzipped, "torque_fl", {"theta": math.pi / 2, "v": 1.0,
                                                   "x_r": 0.5, "x_r_ddot": 0.2})
    try:
        c.fmu.exitInitializationMode()
        for k in range(2):
            c.fmu.doStep(currentCommunicationPoint=k * 0.01, communicationStepSize=0.01)
        assert c.singular_steps() == 2
        assert all(math.isfinite(v) for v in c.get().values())
        c.set({"theta": 0.3})
        c.fmu.doStep(currentCommunicationPoint=0.02, communicationStepSize=0.01)
        assert c.singular_steps() == 2
    finally:
        c.close()
    # fl with a (tiny) explicit xi start, and fl_chaos with eta = 1e-9
    for law, start in (("fl", "xi_start"), ("fl_chaos", "eta_start")):
        c = Fmu(fmu_file, fmu_unzipped, law, {start: 1e-9, "v_r": 1.0, "x_r": 0.4,
                                               "y_r_ddot": 0.3, "theta_r": 0.2})
        try:
            c.fmu.exitInitializationMode()
            out = c.get()
            assert all(math.isfinite(v) for v in out.values())
            c.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
            assert c.singular_steps() == 1
        finally:
            c.close()


def test_fmu_refuses_a_non_finite_step_and_keeps_finite_outputs(fmu_file, fmu_unzipped):
    c = Fmu(fmu_file, fmu_unzipped, "fl", {"v_r": 1.0, "x_r": 0.4})
    try:
        c.fmu.exitInitializationMode()
        before = c.get()
        c.set({"x": math.inf})
        assert c.get() == before        # the last finite outputs, never inf/NaN
        with pytest.raises(FMICallException) as info:
            c.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
        assert info.value.status == 2   # fmi2Discard
        assert all(math.isfinite(v) for v in c.get().values())
    finally:
        c.close()


# A rejected initialisation never raises into pythonfmu (its C++ layer would return
# fmi2Fatal without releasing the GIL state, see fmus/runtime/core.py): exitInitializationMode
# returns fmi2OK after logging the rejection at error level, and every doStep is refused.
@pytest.mark.parametrize("law, values, refused", [
    ("fl", {}, None),                              # the defaults are accepted
    ("torque_fl_chaos", {"alpha": 1.0}, None),
    ("bogus", {}, "law='bogus' is not allowed (allowed: 'fl', 'fl_chaos', 'torque_fl', "
                  "'torque_fl_chaos')"),
    ("fl", {"pole1": 1.0}, "pole1=1.0 is not allowed: a pole must be real, finite and "
                           "strictly negative [1/s]"),
    ("fl", {"pole2": 0.0}, "pole2=0.0 is not allowed: a pole must be real, finite and "
                           "strictly negative [1/s]"),
    ("fl_chaos", {"alpha": 2.0}, "alpha=2.0 is above its maximum 1.0"),
    ("fl_chaos", {"alpha": 0.0}, "alpha=0.0 is below its minimum 1e-10"),
    ("torque_fl", {"m": 0.0}, "m=0.0 is not allowed: it must be finite and > 0"),
    ("torque_fl", {"r": -0.1}, "r=-0.1 is not allowed: it must be finite and > 0"),
    ("fl", {"eps": 0.0}, "eps=0.0 is not allowed: it must be finite and > 0"),
])
def test_fmu_initialisation_accepts_or_refuses(fmu_file, law, values, refused):
    calls, messages = [], []

    def logger(env, instance, status, category, message):
        messages.append((status, message.decode()))

    res = fmpy.simulate_fmu(fmu_file, stop_time=0.005, output_interval=1e-3,
                            start_values={"law": law, **values}, output=list(model.OUTPUTS),
                            logger=logger, debug_logging=True, fmi_call_logger=calls.append)
    called = [c.split("(", 1)[0] + " -> " + c.rsplit(" -> ", 1)[1] for c in calls
              if c.startswith(("fmi2ExitInitializationMode", "fmi2DoStep"))]
    assert np.isfinite(np.array(res.tolist(), dtype=float)).all()
    if refused:
        assert called == ["fmi2ExitInitializationMode -> OK", "fmi2DoStep -> DISCARD"]
        rejected = f"Controller 'Controller' at t=0 s: initialisation rejected: {refused}"
        assert messages == [(3, rejected), (3, rejected + " (no further step possible)")]
        assert list(res["time"]) == [0.0, 0.0]  # no step completed
    else:
        assert called == ["fmi2ExitInitializationMode -> OK"] + ["fmi2DoStep -> OK"] * 5
        assert messages == []
        assert res["time"][-1] == pytest.approx(0.005, abs=1e-15)


# == README ===================================================================================
def test_readme_table_matches_interface():
    lines = README.read_text().splitlines()
    start = lines.index("| name | causality | variability | unit | default | meaning |")
    rows = {}
    for line in lines[start + 2:]:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        assert len(cells) == 6 and re.fullmatch(r"`\w+`", cells[0]), line
        rows[cells[0].strip("`")] = cells
    assert set(rows) == {v.name for v in Controller.INTERFACE}
    for var in Controller.INTERFACE:
        _, causality, variability, unit, default, _ = rows[var.name]
        assert causality == var.causality, var.name
        assert variability == var.variability, var.name
        assert unit == (var.unit or "-"), var.name
        if var.start is None:
            assert default == "-", var.name
        elif isinstance(var.start, str):
            assert default == f"`{var.start}`", var.name
        else:
            assert float(default) == var.start, var.name
    # the errata are named
    text = README.read_text()
    assert "Erratum, eq 29" in text and "Erratum, eq 27" in text
