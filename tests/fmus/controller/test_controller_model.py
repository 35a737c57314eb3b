"""Controller model (fmus/controller/controller_model.py): the four laws against independent
references.

- each law's closed form against a sympy derivation done here (differentiate the outputs
  twice along the plant, solve for the inputs that make the second derivatives equal V);
- the exact integration of xi / eta against solve_ivp, the declared dependencies against
  perturbations, the regularisation.

The exact closed loop (scipy solve_ivp against the analytic error decay the poles
prescribe) is in test_controller_closed_loop.py.
"""

import math
import random
from functools import cache

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from fmus.controller import controller_model as model
from fmus.controller.controller_fmu import Controller
from tests.fmus.controller.conftest import (
    DFL_LAWS,
    EPS,
    I_,
    KINEMATIC,
    LAWS,
    B,
    M,
    R,
    frame_errors_test,
    random_case,
)

CHAOS = ("fl_chaos", "torque_fl_chaos")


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


@pytest.mark.parametrize("law", LAWS + DFL_LAWS)
def test_evaluate_values_reuses_its_ext_independent_part(law):
    """evaluate_values with the part an evaluation at another ext returned gives, bit for
    bit, what it gives on its own (the slave's second evaluation of a step reuses it); and
    evaluate is evaluate_values by name."""
    rng = random.Random(f"frame-{law}")
    for _ in range(10):
        inp, ext, par = random_case(rng, law)
        values = [inp[n] for n in model.INPUTS]
        fr = model.evaluate_values(law, ext, values, par)[3]
        alone = model.evaluate_values(law, 0.7 * ext, values, par)
        assert model.evaluate_values(law, 0.7 * ext, values, par, fr) == alone
        named = model.evaluate(law, 0.7 * ext, inp, par)
        assert [named[n] for n in model.OUTPUTS] == list(alone[0])
        assert (named["ext_dot"], named["regularised"]) == alone[1:3]
        # an independent reference for e_x, e_y (eq 7): the rotation of the error
        c, s = math.cos(inp["theta"]), math.sin(inp["theta"])
        dx, dy = inp["x_r"] - inp["x"], inp["y_r"] - inp["y"]
        assert alone[0][4:6] == pytest.approx((c * dx + s * dy, c * dy - s * dx), abs=1e-12)


@pytest.mark.parametrize("law", KINEMATIC + DFL_LAWS)
def test_extension_rate_is_linear_with_slope_minus_k_d(law):
    """Under held inputs s' = c - k_d s: the premise of the exact integration."""
    rng = random.Random(f"lin-{law}")
    for _ in range(10):
        inp, _, par = random_case(rng, law)
        s = [0.4, 1.1, -1.7]
        r = [model.evaluate(law, si, inp, par)["ext_dot"] for si in s]
        assert (r[1] - r[0]) / (s[1] - s[0]) == pytest.approx(-par["k_d"], rel=1e-9)
        assert (r[2] - r[0]) / (s[2] - s[0]) == pytest.approx(-par["k_d"], rel=1e-9)


@pytest.mark.parametrize("law", KINEMATIC + DFL_LAWS)
@pytest.mark.parametrize("h", [1e-3, 0.05, 1.0])
def test_advance_extension_against_solve_ivp(law, h):
    inp, ext, par = random_case(random.Random(f"adv-{law}"), law)
    sol = solve_ivp(lambda t, s: [model.evaluate(law, s[0], inp, par)["ext_dot"]], (0.0, h),
                    [ext], method="DOP853", rtol=1e-12, atol=1e-14)
    got = model.advance_extension(ext, model.evaluate(law, ext, inp, par)["ext_dot"],
                                  par["k_d"], h)
    assert got == pytest.approx(sol.y[0, -1], rel=1e-10, abs=1e-12)


@pytest.mark.parametrize("law", LAWS + DFL_LAWS)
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


@cache  # a function of the law only: cancelled once, for each singular point of the law
def _numerator(law):
    """sympy: the law's divided command times its denominator (a polynomial at the
    singular points)."""
    u, _ = derived_law(law)
    if law == "fl":
        expr, denom = u[1], EXT                         # omega = N / xi
    elif law == "fl_chaos":
        expr, denom = u[0], EXT                         # v = N / eta
    else:
        expr, denom = (u[0] + u[1]) / (SM * SR), sp.cos(S["theta"])  # v' = N / cos th
    return sp.cancel(sp.together(expr * denom))


def _numerator_at(law, inp, ext, par):
    """:func:`_numerator` evaluated at the singular point, i.e. what the regularised law
    must divide by +-eps."""
    numerator = _numerator(law)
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

