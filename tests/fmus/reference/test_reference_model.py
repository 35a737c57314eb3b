"""Reference trajectory model (fmus/reference/reference_model.py) against independent
references (sympy differentiation of the closed-form curves written here from the README,
50+ digit mpmath evaluation, finite differences of positions, the unicycle kinematics eq 5)."""

import math

import mpmath
import numpy as np
import pytest
import sympy as sp

from fmus.reference import reference_model as model
from tests.fmus.reference.conftest import CASES, PARAMS, ref

#: sample times; none equals a t_offset, so sin(s)/s is never evaluated symbolically at 0
TIMES = (-4.1, -1.3, 0.37, 2.2, 5.9, 13.3)


def full(pname):
    """The parameter values with the defaults filled in (read from the model's DEFAULTS,
    which the README table test ties to the FMU interface)."""
    return {**model.DEFAULTS, **PARAMS[pname]}


# -- independent symbolic reference ------------------------------------------------------
_SYMBOLIC = {}


def symbolic(shape, pname):
    """Closed-form curve of the README (local frame, rotation, centre), differentiated by
    sympy: functions of t (mpmath) for every model output except theta_r."""
    key = (shape, pname)
    if key in _SYMBOLIC:
        return _SYMBOLIC[key]
    p = {k: sp.Rational(repr(v)) for k, v in full(pname).items() if k != "shape"}
    t = sp.Symbol("t", real=True)
    tau = t - p["t_offset"]
    A, w, u = p["amplitude"], p["frequency"], p["speed"]
    s = w * tau
    X, Y = {
        "circle": (A * sp.cos(s), A * sp.sin(s)),
        "sine": (u * tau, A * sp.sin(s)),
        "sinc": (u * tau, A * sp.sin(s) / s),
        "lemniscate": (A * sp.sin(s), A / 2 * sp.sin(2 * s)),
        "line": (u * tau, sp.Integer(0)),
    }[shape]
    rho = p["rotation"]
    x = p["x_c"] + sp.cos(rho) * X - sp.sin(rho) * Y
    y = p["y_c"] + sp.sin(rho) * X + sp.cos(rho) * Y
    xd = [sp.diff(x, t, n) for n in range(4)]
    yd = [sp.diff(y, t, n) for n in range(4)]
    v = sp.sqrt(xd[1] ** 2 + yd[1] ** 2)
    om = (xd[1] * yd[2] - yd[1] * xd[2]) / (xd[1] ** 2 + yd[1] ** 2)
    exprs = {
        "x_r": x, "y_r": y, "x_r_dot": xd[1], "y_r_dot": yd[1], "x_r_ddot": xd[2],
        "y_r_ddot": yd[2], "x_r_dddot": xd[3], "y_r_dddot": yd[3], "v_r": v, "omega_r": om,
        "v_r_dot": sp.diff(v, t), "omega_r_dot": sp.diff(om, t),
    }
    funcs = {k: sp.lambdify(t, e, "mpmath") for k, e in exprs.items()}
    _SYMBOLIC[key] = funcs
    return funcs


def wrap(a):
    """a mod 2 pi, into (-pi, pi]."""
    return math.atan2(math.sin(a), math.cos(a))


def fd_weights(offsets, order):
    """Finite-difference weights for the derivative of ``order`` on integer ``offsets``
    (solve the moment (Vandermonde) equations)."""
    offsets = np.asarray(offsets, dtype=float)
    V = np.vander(offsets, increasing=True).T
    rhs = np.zeros(len(offsets))
    rhs[order] = math.factorial(order)
    return np.linalg.solve(V, rhs)


STENCILS = {  # derivative order -> (offsets, step h [s]); 4th order accurate
    1: (range(-2, 3), 1e-3),
    2: (range(-2, 3), 1e-2),
    3: (range(-3, 4), 2e-2),
}


def fd(fun, t, order):
    offsets, h = STENCILS[order]
    weights = fd_weights(list(offsets), order)
    return sum(wk * fun(t + k * h) for wk, k in zip(weights, offsets, strict=True)) / h ** order


# -- model: sympy closed forms -------------------------------------------------------------
@pytest.mark.parametrize("shape,pname", CASES)
def test_model_matches_sympy_derivation(shape, pname):
    funcs = symbolic(shape, pname)
    worst = 0.0
    with mpmath.workdps(40):
        for t in TIMES:
            got = ref(t, shape, pname)
            for name, f in funcs.items():
                exact = float(f(mpmath.mpf(t)))
                err = abs(got[name] - exact) / (1.0 + abs(exact))
                worst = max(worst, err)
                assert err < 1e-13, (name, t, got[name], exact)
            # theta_r: atan2 of the exact velocity, modulo 2 pi
            heading = math.atan2(float(funcs["y_r_dot"](mpmath.mpf(t))),
                                 float(funcs["x_r_dot"](mpmath.mpf(t))))
            assert abs(wrap(got["theta_r"] - heading)) < 1e-12, (t, got["theta_r"], heading)
    assert worst < 1e-13


# -- model: finite differences ---------------------------------------------------------------
@pytest.mark.parametrize("shape,pname", CASES)
def test_derivatives_against_finite_differences_of_positions(shape, pname):
    for t in TIMES:
        got = ref(t, shape, pname)
        for c in ("x", "y"):
            def pos(tt, c=c):
                return ref(tt, shape, pname)[f"{c}_r"]
            scale = 1.0 + abs(got[f"{c}_r"])
            assert fd(pos, t, 1) == pytest.approx(got[f"{c}_r_dot"], abs=1e-9 * scale)
            assert fd(pos, t, 2) == pytest.approx(got[f"{c}_r_ddot"], abs=1e-7 * scale)
            assert fd(pos, t, 3) == pytest.approx(got[f"{c}_r_dddot"], abs=1e-6 * scale)


@pytest.mark.parametrize("shape,pname", CASES)
def test_eq6_and_heading_from_finite_difference_velocities(shape, pname):
    """v_r, omega_r against eq 6 built from finite-difference derivatives of the positions;
    theta_r against atan2 of that velocity (mod 2 pi)."""
    for t in TIMES:
        got = ref(t, shape, pname)
        d1 = [fd(lambda tt, c=c: ref(tt, shape, pname)[c], t, 1) for c in ("x_r", "y_r")]
        d2 = [fd(lambda tt, c=c: ref(tt, shape, pname)[c], t, 2) for c in ("x_r", "y_r")]
        v = math.hypot(*d1)
        om = (d1[0] * d2[1] - d1[1] * d2[0]) / (d1[0] ** 2 + d1[1] ** 2)
        assert got["v_r"] == pytest.approx(v, rel=1e-9)
        assert got["omega_r"] == pytest.approx(om, abs=1e-6)
        assert abs(wrap(got["theta_r"] - math.atan2(d1[1], d1[0]))) < 1e-9


@pytest.mark.parametrize("shape,pname", CASES)
def test_rate_outputs_against_finite_differences(shape, pname):
    """v_r_dot, omega_r_dot against finite differences of v_r, omega_r; and
    theta_r' = omega_r (eq 5, third row) from finite differences of theta_r."""
    for t in TIMES:
        got = ref(t, shape, pname)
        for name, rate in (("v_r", "v_r_dot"), ("omega_r", "omega_r_dot"),
                           ("theta_r", "omega_r")):
            num = fd(lambda tt, n=name: ref(tt, shape, pname)[n], t, 1)
            assert got[rate] == pytest.approx(num, abs=1e-8 * (1.0 + abs(num))), (name, t)


@pytest.mark.parametrize("shape,pname", CASES)
def test_unicycle_kinematics_eq5(shape, pname):
    for t in np.linspace(-10.0, 10.0, 101):
        got = ref(float(t), shape, pname)
        assert got["x_r_dot"] == pytest.approx(got["v_r"] * math.cos(got["theta_r"]), abs=1e-12)
        assert got["y_r_dot"] == pytest.approx(got["v_r"] * math.sin(got["theta_r"]), abs=1e-12)


# -- model: continuity of theta_r over a long run ----------------------------------------------
@pytest.mark.parametrize("shape,pname", CASES)
def test_heading_is_continuous_over_50_s(shape, pname):
    dt = 0.01
    ts = np.arange(0.0, 50.0 + dt / 2, dt)
    rows = [ref(float(t), shape, pname) for t in ts]
    theta = np.array([r["theta_r"] for r in rows])
    omega = np.array([r["omega_r"] for r in rows])
    jumps = np.abs(np.diff(theta))
    # |theta(t+dt) - theta(t)| = |int omega| <= max|omega| dt: a 2 pi jump cannot hide
    assert jumps.max() <= 1.05 * np.abs(omega).max() * dt + 1e-12
    # the total change equals the integral of omega_r (trapezoid, error O(dt^2))
    integral = float(np.sum((omega[1:] + omega[:-1]) * dt / 2))
    assert theta[-1] - theta[0] == pytest.approx(integral, abs=1e-4)
    # heading agrees with atan2 of the velocity at every sample
    vel = np.array([math.atan2(r["y_r_dot"], r["x_r_dot"]) for r in rows])
    assert np.abs(np.angle(np.exp(1j * (theta - vel)))).max() < 1e-12
    if shape == "circle":
        rho = full(pname)["rotation"]
        w, t0 = full(pname)["frequency"], full(pname)["t_offset"]
        assert theta == pytest.approx(w * (ts - t0) + math.pi / 2 + rho, abs=1e-12)
    if shape == "lemniscate":
        # the lemniscate sweeps 3 pi / 2 of headings and crosses the atan2 cut at +-pi
        local = theta - full(pname)["rotation"]
        assert local.max() - local.min() == pytest.approx(1.5 * math.pi, abs=1e-3)
        assert local.min() < -math.pi


# -- model: sinc near 0 ----------------------------------------------------------------------
_Z = sp.Symbol("z")
_SINC_EXACT = [sp.diff(sp.sin(_Z) / _Z, _Z, n) for n in range(4)]
_SINC_AT_0 = [sp.limit(e, _Z, 0) for e in _SINC_EXACT]  # 1, 0, -1/3, 0
_ONE_MINUS, _ONE_PLUS = math.nextafter(1.0, 0.0), math.nextafter(1.0, 2.0)
SINC_POINTS = [0.0] + [sign * z for z in (1e-9, 1e-4, 1e-2, 0.5, 1.0 - 1e-12, _ONE_MINUS,
                                              1.0, _ONE_PLUS, 1.0 + 1e-12, 2.0, 7.5)
                       for sign in (1.0, -1.0)]


def sinc_exact(z, n):
    """n-th derivative of sin(z)/z at the double z, with 100 significant digits."""
    if z == 0.0:
        return float(_SINC_AT_0[n])
    return float(_SINC_EXACT[n].evalf(100, subs={_Z: sp.Float(z, 100)}))


@pytest.mark.parametrize("z", SINC_POINTS)
def test_sinc_and_derivatives_against_high_precision(z):
    got = model.sinc_derivatives(z)
    for n in range(4):
        exact = sinc_exact(z, n)
        assert abs(got[n] - exact) <= 2e-14 * abs(exact) + 1e-300, (n, z, got[n], exact)


@pytest.mark.parametrize("t", [0.0, 1e-9, -1e-9, 1e-4, -1e-4, 1e-2, -1e-2])
def test_sinc_reference_near_t0(t):
    """The paper's sinc wave (t, sin t / t) near t = 0: finite, and y_r and its
    derivatives equal the 100-digit values; v_r, omega_r follow from eq 6."""
    got = model.reference(t, shape="sinc")
    ys = [sinc_exact(t, n) for n in range(4)]
    for n, name in enumerate(("y_r", "y_r_dot", "y_r_ddot", "y_r_dddot")):
        assert abs(got[name] - ys[n]) <= 2e-14 * abs(ys[n]) + 1e-300, (name, t)
    assert got["x_r"] == t and got["x_r_dot"] == 1.0
    assert got["v_r"] == pytest.approx(math.sqrt(1.0 + ys[1] ** 2), rel=1e-15)
    assert got["omega_r"] == pytest.approx(ys[2] / (1.0 + ys[1] ** 2), rel=1e-14)
    assert all(math.isfinite(v) for v in got.values())


def test_sinc_switch_over_is_seamless():
    """Across |z| = 1 (series below, closed form above) the values move by no more than
    the function itself does in one ulp of z (|f^(n+1)| <= 1, ulp 2.2e-16)."""
    assert [1, 0, sp.Rational(-1, 3), 0] == _SINC_AT_0  # the limits the series must hit
    below = model.sinc_derivatives(_ONE_MINUS)
    at = model.sinc_derivatives(1.0)
    for n in range(4):
        assert abs(at[n] - below[n]) < 1e-15, n
        # both branches evaluated at the same z = 1 agree with each other and with sympy
        series = model._sinc_series(1.0, n)
        assert abs(series - at[n]) < 1e-15, n
        assert abs(series - sinc_exact(1.0, n)) < 1e-16 + 1e-15 * abs(sinc_exact(1.0, n))


# -- model: parameter and domain errors -------------------------------------------------------
def test_unknown_shape_is_a_value_error_listing_the_shapes():
    with pytest.raises(ValueError, match="spiral") as info:
        model.reference(0.0, shape="spiral")
    for shape in model.SHAPES:
        assert shape in str(info.value)
    assert set(model.SHAPES) >= {"circle", "sine", "sinc", "lemniscate", "line"}


@pytest.mark.parametrize("name", ["amplitude", "frequency", "speed"])
@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf])
def test_nonpositive_sizes_are_rejected(name, value):
    with pytest.raises(ValueError, match=name):
        model.reference(0.0, **{name: value})


def test_a_curve_that_stops_in_floating_point_is_a_domain_error():
    # A w = 1e-340 underflows: v_r = 0, omega_r undefined -> ReferenceDomainError, not NaN
    with pytest.raises(model.ReferenceDomainError, match="v_r"):
        model.reference(0.3, shape="circle", amplitude=1e-170, frequency=1e-170)
    with pytest.raises(model.ReferenceDomainError, match="non-finite"):
        model.reference(2.0, shape="line", speed=1e308)
    assert issubclass(model.ReferenceDomainError, ArithmeticError)
