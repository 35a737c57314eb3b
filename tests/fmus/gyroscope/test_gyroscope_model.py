"""Gyroscope model (fmus/gyroscope/gyroscope_model.py) against independent references.

References: mpmath/sympy evaluations of the printed force (eq 1) and of the time
derivative of eq 2, scipy's DOP853 (solve_ivp), finite differences of a finely integrated
trajectory, energy conservation of the undamped unforced gyroscope, Floquet multipliers of
a periodic orbit.
"""

import math

import mpmath
import numpy as np
import pytest
import sympy as sp
from scipy.integrate import ode, solve_ivp
from scipy.optimize import brentq

from fmus.gyroscope import gyroscope_model as model
from tests.fmus.gyroscope.conftest import D, reference, step_model


def printed_ratio(x):
    """(1 - cos x)^2 / sin^3 x as printed in eq 1, in 40-digit arithmetic."""
    with mpmath.workdps(40):
        x = mpmath.mpf(x)
        return float((1 - mpmath.cos(x)) ** 2 / mpmath.sin(x) ** 3)


# -- the force g ----------------------------------------------------------------------
@pytest.mark.parametrize("alpha1_sq, beta1", [(100.0, 1.0), (1.0, 0.0), (37.5, -2.0)])
def test_force_equals_printed_form_away_from_zero(alpha1_sq, beta1):
    xs = [x for x in np.linspace(-3.1, 3.1, 621) if abs(x) > 0.05]
    worst = 0.0
    for x in xs:
        with mpmath.workdps(40):
            ref = alpha1_sq * printed_ratio(x) - beta1 * float(mpmath.sin(x))
        got = model.force(x, alpha1_sq, beta1)
        worst = max(worst, abs(got - ref) / max(abs(ref), 1.0))
        # the printed form in double precision agrees away from 0 as well
        printed = alpha1_sq * (1 - math.cos(x)) ** 2 / math.sin(x) ** 3 - beta1 * math.sin(x)
        assert printed == pytest.approx(ref, rel=1e-11, abs=1e-11)
    assert worst < 1e-14  # measured 4.1e-16


@pytest.mark.parametrize("x", [1e-8, -3e-6, 1e-5, 2e-4, -1e-3, 0.01])
def test_well_conditioned_force_is_accurate_near_zero(x):
    ref = printed_ratio(x)
    assert model.force(x, 1.0, 0.0) == pytest.approx(ref, rel=1e-14)  # measured: exact
    assert model.force(0.0, 100.0, 1.0) == 0.0


def test_printed_form_loses_accuracy_near_zero():
    """Why the identity is used: the printed 0/0 form in doubles has lost digits
    (measured relative error 1.7e-7 at x = 1e-5)."""
    x = 1e-5
    printed = (1 - math.cos(x)) ** 2 / math.sin(x) ** 3
    assert abs(printed - printed_ratio(x)) / printed_ratio(x) > 1e-8


_x = sp.symbols("x")
_a2, _b1 = sp.symbols("alpha1_sq beta1")
_G_PRINTED = _a2 * (1 - sp.cos(_x)) ** 2 / sp.sin(_x) ** 3 - _b1 * sp.sin(_x)
_DG = sp.lambdify((_x, _a2, _b1), sp.diff(_G_PRINTED, _x), "mpmath")


@pytest.mark.parametrize("x", [-3.0, -2.2, -1.0, -0.3, 0.2, 0.7, 1.5, 2.5, 3.05])
@pytest.mark.parametrize("alpha1_sq, beta1", [(100.0, 1.0), (2.0, -3.0)])
def test_force_derivative_against_sympy_and_central_difference(x, alpha1_sq, beta1):
    with mpmath.workdps(40):
        ref = float(_DG(mpmath.mpf(x), alpha1_sq, beta1))
    got = model.force_derivative(x, alpha1_sq, beta1)
    assert got == pytest.approx(ref, rel=1e-13)  # measured 3.3e-16
    dx = 1e-5
    fd = (model.force(x + dx, alpha1_sq, beta1) - model.force(x - dx, alpha1_sq, beta1)) / (2 * dx)
    assert got == pytest.approx(fd, rel=1e-6)  # measured 4.0e-8


# -- acceleration and jerk: formulas against sympy ----------------------------------
def _sympy_flow():
    t, c1, c2, f, w = sp.symbols("t c1 c2 f omega")
    th = sp.Function("theta")(t)
    F = (-_G_PRINTED.subs(_x, th) - c1 * th.diff(t) - c2 * th.diff(t) ** 3
         + f * sp.sin(w * t) * sp.sin(th))
    q, qd = sp.symbols("q qd")
    jerk = F.diff(t).subs(th.diff(t, 2), F)  # differentiate along the flow
    flat = {th.diff(t): qd, th: q}
    args = (t, q, qd, _a2, _b1, c1, c2, f, w)
    acc_fn = sp.lambdify(args, F.subs(flat), "mpmath")
    jerk_fn = sp.lambdify(args, jerk.subs(th.diff(t), qd).subs(th, q), "mpmath")
    return acc_fn, jerk_fn


def test_acceleration_and_jerk_against_sympy_on_random_states():
    # measured relative errors: 4.1e-14 (acceleration), 2.1e-14 (jerk)
    acc_fn, jerk_fn = _sympy_flow()
    rng = np.random.default_rng(3)
    for _ in range(200):
        t = rng.uniform(-5, 20)
        q = rng.uniform(-3.0, 3.0)
        qd = rng.uniform(-20, 20)
        p = model.params(alpha1_sq=rng.uniform(1, 200), beta1=rng.uniform(-2, 2),
                         c1=rng.uniform(0, 1), c2=rng.uniform(0, 0.2),
                         f=rng.uniform(-40, 40), omega=rng.uniform(0.5, 4))
        with mpmath.workdps(40):
            ref_a = float(acc_fn(mpmath.mpf(t), mpmath.mpf(q), mpmath.mpf(qd), *p))
            ref_j = float(jerk_fn(mpmath.mpf(t), mpmath.mpf(q), mpmath.mpf(qd), *p))
        assert model.acceleration(t, q, qd, p) == pytest.approx(ref_a, rel=1e-12, abs=1e-11)
        assert model.jerk(t, q, qd, p) == pytest.approx(ref_j, rel=1e-12, abs=1e-10)


# -- theta'' and theta''' against finite differences of a fine trajectory -------------
@pytest.mark.parametrize("f", [35.5, 31.0])
def test_outputs_against_finite_differences_of_trajectory(f):
    p = model.params(f=f)
    sol = solve_ivp(lambda t, y: model.rhs(t, y, p), (0.0, 3.0), [1.0, -1.0], method="DOP853",
                    rtol=1e-13, atol=1e-14, dense_output=True)
    d = 2e-3
    k = np.arange(-3, 4)
    w1 = np.array([-1, 9, -45, 0, 45, -9, 1]) / (60 * d)  # 6th-order first derivative
    w2 = np.array([2, -27, 270, -490, 270, -27, 2]) / (180 * d * d)  # 6th-order second
    worst_a = worst_j = 0.0
    for t in np.linspace(0.2, 2.8, 27):
        th, thd = sol.sol(t + k * d)
        _, _, a, j = model.outputs(t, th[3], thd[3], p)
        worst_a = max(worst_a, abs(w1 @ thd - a) / max(1.0, abs(a)),
                      abs(w2 @ th - a) / max(1.0, abs(a)))
        worst_j = max(worst_j, abs(w2 @ thd - j) / max(1.0, abs(j)))
    assert worst_a < 1e-7  # measured 2.6e-9 (f=35.5), 7.2e-9 (f=31)
    assert worst_j < 1e-6  # measured 7.6e-9 (f=35.5), 6.2e-9 (f=31)


# -- the integrator against solve_ivp -------------------------------------------------
CASES = [  # (overrides, t0, h, tolerance, n steps, bound vs rtol 1e-10, bound vs rtol 1e-13)
    # measured max |error| (loose, tight): (4.6e-10, 7.8e-13), (6.7e-10, 3.1e-12),
    # (4.7e-10, 2.2e-12), (3.5e-10, 2.6e-10), (3.0e-8, 3.0e-8); at h = 1e-3 the loose numbers
    # are the DOP853 reference's own error at rtol 1e-10
    ({}, 0.0, 1e-3, 1e-10, 2000, 5e-9, 3e-11),
    ({}, 1.3, 1e-3, 1e-10, 2000, 5e-9, 3e-11),  # absolute time in the forcing
    ({"f": 31.0, "theta_start": -0.5, "theta_dot_start": 4.0}, 0.0, 1e-3, 1e-10, 2000,
     5e-9, 3e-11),
    ({}, 0.0, 0.1, 1e-10, 20, 5e-9, 3e-9),  # long communication steps: tolerance-controlled
    ({}, 0.0, 0.1, 1e-8, 20, 3e-7, 3e-7),
]


@pytest.mark.parametrize("over, t0, h, tol, n, bound_loose, bound_tight", CASES)
def test_model_against_solve_ivp(over, t0, h, tol, n, bound_loose, bound_tight):
    start = (over.get("theta_start", D["theta_start"]),
             over.get("theta_dot_start", D["theta_dot_start"]))
    p = model.params(**{k: v for k, v in over.items() if k in model.Params._fields})
    got = step_model(p, t0, h, n, *start, tolerance=tol)
    times = got[:, 0]
    assert times[-1] - t0 == pytest.approx(2.0)
    loose = np.abs(got[:, 1:3] - reference(p, t0, times, *start)).max()
    tight = np.abs(got[:, 1:3] - reference(p, t0, times, *start, 1e-13, 1e-14)).max()
    assert loose < bound_loose
    assert tight < bound_tight


def test_a_ten_second_run_is_one_inner_step_per_communication_step(monkeypatch):
    """What a 10 s run at h = 1 ms costs, counted in evaluations of eq 2 (its seconds are
    measured by benchmarks/bench_fmi_cost.py, not here): at the default tolerance each
    communication step is ONE accepted Dormand-Prince step, none rejected: 7 evaluations
    (the first stage, unknown to ``advance`` here, and stages 2-7) and the outputs' one
    (theta'' at t + h; jerk reuses it), 8 a step, and 1 for the outputs at t0."""
    calls = [0]
    acceleration = model.acceleration

    def counted(*args):
        calls[0] += 1
        return acceleration(*args)

    monkeypatch.setattr(model, "acceleration", counted)
    step_model(model.params(), 0.0, 1e-3, 10_000, D["theta_start"], D["theta_dot_start"])
    assert calls[0] == 8 * 10_000 + 1


def test_zero_step_is_identity_and_negative_step_is_refused():
    p = model.params()
    assert model.advance(0.0, 1.0, -1.0, 0.0, p)[:2] == (1.0, -1.0)
    with pytest.raises(ValueError, match="negative"):
        model.advance(0.0, 1.0, -1.0, -1e-3, p)


# -- the wall at +-pi -----------------------------------------------------------------
WALL_CASES = [  # (theta0, theta_dot0, overrides): reaches pi - wall_margin or not
    (3.14, 1e4, {}),  # DOP853: closest approach 1.28e-3 rad, bounces
    (3.14, 3e4, {}),  # DOP853 event at t = 3.26e-8 s
    (-3.14, -3e4, {}),
    (3.1, 1e6, {}),  # the cubic damping kills the speed before the wall
    (3.1, 1e4, {"c1": 0.0, "c2": 0.0, "f": 0.0}),  # energy: closest approach 2.0e-3 rad
    (3.1, 1e5, {"c1": 0.0, "c2": 0.0, "f": 0.0}),  # energy: closest approach 2.0e-4 rad
]


@pytest.mark.parametrize("theta0, theta_dot0, over", WALL_CASES)
def test_wall_is_reported_exactly_when_solve_ivp_reaches_it(theta0, theta_dot0, over):
    p = model.params(**over)
    margin = D["wall_margin"]

    def hit(t, y):
        return math.pi - margin - abs(y[0])

    hit.terminal = True
    sol = solve_ivp(lambda t, y: model.rhs(t, y, p), (0.0, 1e-2), [theta0, theta_dot0],
                    method="DOP853", rtol=1e-10, atol=1e-12, events=hit)
    expect_wall = sol.status == 1
    if over.get("c2") == 0.0:  # undamped, unforced: closest approach from energy
        a2, b1 = p.alpha1_sq, p.beta1
        energy = 0.5 * theta_dot0**2 + 0.5 * a2 * math.tan(theta0 / 2) ** 2 + b1 * math.cos(
            theta0)
        turn = brentq(lambda x: 0.5 * a2 * math.tan(x / 2) ** 2 + b1 * math.cos(x) - energy,
                      abs(theta0), math.pi - 1e-12, xtol=1e-15)
        assert expect_wall == (math.pi - turn < margin)
    if expect_wall:
        with pytest.raises(model.WallError, match=r"reached the wall.*at t="):
            step_model(p, 0.0, 1e-3, 10, theta0, theta_dot0)
    else:
        rows = step_model(p, 0.0, 1e-3, 10, theta0, theta_dot0)
        assert np.all(np.isfinite(rows))
        assert np.abs(rows[:, 1]).max() < math.pi - margin
        ref = reference(p, 0.0, rows[:, 0], theta0, theta_dot0, 1e-13, 1e-14)
        # measured 3.4e-9 rad/s (damped) and 8.7e-5 rad/s at |theta'| ~ 1e4 (undamped)
        assert np.abs(rows[:, 1:3] - ref).max() < 1e-7 * (1.0 + np.abs(ref[:, 1]).max())
        if over.get("c2") == 0.0:  # energy conserved through ~15 bounces (measured 1.7e-8)
            e = (0.5 * rows[:, 2] ** 2 + 0.5 * p.alpha1_sq * np.tan(rows[:, 1] / 2) ** 2
                 + p.beta1 * np.cos(rows[:, 1]))
            assert np.abs(e / e[0] - 1).max() < 1e-7


def test_non_finite_state_is_a_wall_error():
    with pytest.raises(model.WallError, match="non-finite"):
        model.check_state(0.5, math.nan, 1.0, 1e-3)


# -- largest Lyapunov exponent (Benettin, variational equation) -----------------------
def lyapunov(f, n_periods, n_skip=10, rtol=1e-8):
    """Largest Lyapunov exponent [1/s]: trajectory + tangent vector by DOP853 (Hairer's
    Fortran through scipy.integrate.ode: solve_ivp's method without its per-step Python,
    0.57 s of CPU for both tests here against 1.34 s, measured 2026-12-17), renormalised
    every forcing period 2 pi / omega."""
    p = model.params(f=f)
    a2, b1, c1, c2, ff, w = p

    def rhs(t, y):
        th, thd, u, ud = y
        k = model.force_derivative(th, a2, b1) - ff * math.sin(w * t) * math.cos(th)
        return [thd, model.acceleration(t, th, thd, p), ud, -k * u - (c1 + 3 * c2 * thd**2) * ud]

    period = 2 * math.pi / w
    y = np.array([D["theta_start"], D["theta_dot_start"], 1.0, 0.0])
    total = 0.0
    solver = ode(rhs).set_integrator("dop853", rtol=rtol, atol=1e-12, nsteps=10**6)
    for k in range(n_periods):
        solver.set_initial_value(y, k * period)
        y = solver.integrate((k + 1) * period).copy()
        assert solver.successful(), solver.get_return_code()
        norm = math.hypot(y[2], y[3])
        if k >= n_skip:
            total += math.log(norm)
        y[2:] /= norm
    return total / ((n_periods - n_skip) * period)


def test_lyapunov_exponent_positive_in_the_chaotic_regime():
    lam = lyapunov(35.5, 100)
    assert 0.1 < lam < 0.4  # measured 0.227 (100 periods; solve_ivp's DOP853 0.230;
    # 300 periods: 0.231; 1000: 0.225)


def test_lyapunov_exponent_negative_on_the_periodic_orbit_at_f31():
    """f = 31: a period-pi orbit (checked: it closes after one period); its Floquet
    multipliers (monodromy matrix) give the exponent the Benettin estimate must find."""
    p = model.params(f=31.0)
    a2, b1, c1, c2, f, w = p
    period = 2 * math.pi / w
    transient = solve_ivp(lambda t, y: model.rhs(t, y, p), (0.0, 30 * period), [1.0, -1.0],
                          method="DOP853", rtol=1e-11, atol=1e-13)
    y0 = transient.y[:, -1]
    t0 = transient.t[-1]

    def rhs6(t, y):
        th, thd = y[:2]
        k = model.force_derivative(th, a2, b1) - f * math.sin(w * t) * math.cos(th)
        d = c1 + 3 * c2 * thd**2
        return [thd, model.acceleration(t, th, thd, p), y[4], y[5],
                -k * y[2] - d * y[4], -k * y[3] - d * y[5]]

    one = solve_ivp(rhs6, (t0, t0 + period), [*y0, 1.0, 0.0, 0.0, 1.0], method="DOP853",
                    rtol=1e-11, atol=1e-13)
    assert np.abs(one.y[:2, -1] - y0).max() < 1e-8  # periodic (measured 9.5e-14 after 30
    # periods of transient, 1.1e-13 after 100)
    monodromy = one.y[2:, -1].reshape(2, 2)
    floquet = max(np.log(np.abs(np.linalg.eigvals(monodromy)))) / period  # -0.33878
    lam = lyapunov(31.0, 40)
    assert floquet < -0.3
    assert lam == pytest.approx(floquet, abs=0.01)  # measured -0.3409 (40 periods; 100: -0.3393)


def test_step_outputs_equals_advance_then_outputs():
    """step_outputs shares eq 2's evaluations between the integrator and the outputs: the
    same state, next inner step and outputs as advance() then outputs(), bit for bit, on
    the slave's communication grid (t = k h); and it does share them (the last stage at
    t + h, the outputs' theta'' at the next step's start)."""
    p, tol, margin, h = model.params(), D["tolerance"], D["wall_margin"], 1e-3
    th, thd, h_try = D["theta_start"], D["theta_dot_start"], None
    g, t_g, shared = model.outputs(0.0, th, thd, p), 0.0, 0
    for k in range(400):
        t = k * h
        a_start = g[2] if t == t_g else None
        a_end = []
        want = model.advance(t, th, thd, h, p, tol, margin, h_try, None, a_end)
        want_out = model.outputs(t + h, want[0], want[1], p)
        got = model.step_outputs(t, th, thd, h, p, tol, margin, h_try, a_start)
        assert got == (*want, want_out)
        shared += bool(a_end) + (a_start is not None)
        (th, thd, h_try, g), t_g = got, t + h
    assert shared > 400  # most steps reuse both evaluations
    assert model.acceleration(0.2, 0.3, -0.4, p) == model.step_outputs(
        0.2, 0.3, -0.4, 0.0, p, tol, margin, None)[3][2]  # h = 0: no stage, computed
