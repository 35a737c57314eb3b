"""Robot plant model (fmus/robot/robot_model.py) against independent references (solve_ivp,
mpmath closed forms and quadrature, sympy series, finite differences)."""

import functools
import math
import random

import mpmath
import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from fmus.robot import robot_model as model
from tests.fmus.robot.conftest import B, I, M, R, dynamic_ivp


# -- independent references -----------------------------------------------------------------
def unicycle_ivp(state, v, w, h):
    """Eq 3 with constant v, w integrated by solve_ivp (DOP853, rtol 1e-12)."""
    sol = solve_ivp(lambda t, s: [v * math.cos(s[2]), v * math.sin(s[2]), w], (0.0, h),
                    state, method="DOP853", rtol=1e-12, atol=1e-14)
    return sol.y[:, -1]


def exact_increment_mp(theta, v, w, a, alpha, h, dps=40):
    """int_0^h (v + a s)(cos, sin)(theta + w s + alpha s^2/2) ds by mpmath.quad at dps."""
    with mpmath.workdps(dps):
        def ang(s):
            return theta + w * s + alpha * s * s / 2
        fx = mpmath.quad(lambda s: (v + a * s) * mpmath.cos(ang(s)), [0, h])
        fy = mpmath.quad(lambda s: (v + a * s) * mpmath.sin(ang(s)), [0, h])
        return float(fx), float(fy)


def circle_mp(x, y, theta, v, w, h, dps=50):
    """Closed-form arc, centre + radius form (or the line at w = 0), at 50 digits."""
    with mpmath.workdps(dps):
        x, y, th, v, w, h = (mpmath.mpf(q) for q in (x, y, theta, v, w, h))
        if w == 0:
            return float(x + v * h * mpmath.cos(th)), float(y + v * h * mpmath.sin(th))
        rad = v / w
        cx, cy = x - rad * mpmath.sin(th), y + rad * mpmath.cos(th)
        th1 = th + w * h
        return float(cx + rad * mpmath.sin(th1)), float(cy - rad * mpmath.cos(th1))


# -- the quadrature rule --------------------------------------------------------------------
def test_gauss_legendre_rule_matches_numpy():
    nodes, weights = np.polynomial.legendre.leggauss(8)
    ours_n = sorted([-n for n in model._GL_NODES] + list(model._GL_NODES))
    ours_w = list(reversed(model._GL_WEIGHTS)) + list(model._GL_WEIGHTS)
    assert np.allclose(ours_n, nodes, rtol=0, atol=2e-16)
    assert np.allclose(ours_w, weights, rtol=0, atol=2e-16)


@pytest.mark.parametrize("z", [0.0, 1e-300, 1e-12, 3e-5, 9.99e-5, 1.0001e-4, 0.3, -2.0, 50.0])
def test_sinc_against_mpmath(z):
    ref = float(mpmath.sinc(mpmath.mpf(z))) if z else 1.0
    assert model.sinc(z) == pytest.approx(ref, rel=2e-16, abs=1e-300)


# -- kinematic: exact arcs ------------------------------------------------------------------
ARC_CASES = [  # (v [m/s], w [rad/s], theta [rad], h [s])
    (1.0, 0.0, 0.3, 1e-3),
    (1.0, 1e-12, 0.3, 1e-3),
    (2.0, -1e-12, -2.0, 0.5),
    (1.0, 1.0, 0.0, 1e-3),
    (1.0, 1.0, math.pi / 2, 1e-3),
    (-0.7, 2.5, 1.2, 0.2),
    (3.0, 1e-6, 10.0, 1.0),
    (1.5, 40.0, 0.5, 0.5),  # 20 rad in one step
    (0.3, -300.0, 4.0, 0.1),  # -30 rad in one step
    (0.0, 5.0, 1.0, 0.1),
    (1.0, 1.0, 100.0, 2.0),
]


@pytest.mark.parametrize("v,w,theta,h", ARC_CASES)
def test_arc_step_against_solve_ivp(v, w, theta, h):
    x0, y0 = 0.4, -1.3
    x1, y1, th1, dx, dy = model.arc_step(x0, y0, theta, v, w, h)
    ref = unicycle_ivp([x0, y0, theta], v, w, h)
    scale = 1.0 + abs(v) * h
    assert abs(x1 - ref[0]) < 1e-12 * scale  # measured <= 1.3e-14
    assert abs(y1 - ref[1]) < 1e-12 * scale
    assert th1 == pytest.approx(ref[2], rel=1e-14, abs=1e-14)
    assert abs(dx - (x1 - x0)) < 1e-15 and abs(dy - (y1 - y0)) < 1e-15


@pytest.mark.parametrize("v,w,theta,h", ARC_CASES)
def test_arc_step_against_closed_form_circle(v, w, theta, h):
    """The exact circle (centre/radius, 50 digits): errors at rounding level, also for
    w = 1e-12 where the textbook v/w (sin - sin) form cancels catastrophically."""
    _, _, _, dx, dy = model.arc_step(0.0, 0.0, theta, v, w, h)
    rx, ry = circle_mp(0.0, 0.0, theta, v, w, h)
    tol = 4e-16 * abs(v) * h * (1.0 + abs(theta) + abs(w * h)) + 1e-300
    assert abs(dx - rx) <= tol
    assert abs(dy - ry) <= tol


@pytest.mark.parametrize("w", [0.5, 3.0, -7.0, 1e3])
def test_full_turn_returns_to_start(w):
    x1, y1, th1, _, _ = model.arc_step(2.0, -1.0, 0.7, 1.3, w, 2 * math.pi / abs(w))
    assert abs(x1 - 2.0) < 1e-14 and abs(y1 + 1.0) < 1e-14
    assert th1 - 0.7 == pytest.approx(math.copysign(2 * math.pi, w), rel=1e-15)


def test_tiny_omega_has_no_cancellation():
    """w h = 1e-15: the lateral offset v h^2 w / 2 (first-order arc) must be resolved to
    full relative precision, which the v/w (cos - cos) form cannot do."""
    v, w, h = 1.0, 1e-12, 1e-3
    _, _, _, dx, dy = model.arc_step(0.0, 0.0, 0.0, v, w, h)
    assert dy == pytest.approx(v * h * h * w / 2, rel=1e-12)  # 5e-19 m
    assert dx == pytest.approx(v * h, rel=1e-15)
    naive = -v / w * (math.cos(w * h) - 1.0)
    assert abs(naive - dy) > 0.5 * dy  # the cancelling form is badly wrong here


# -- constraint residual --------------------------------------------------------------------
def test_constraint_residual_zero_over_kinematic_run():
    rng = random.Random(3)
    x, y, th, v, w = 0.0, 0.0, 0.2, 0.0, 0.0
    worst, h = 0.0, 1e-3
    for k in range(2000):
        vc = rng.uniform(-2.0, 2.0)
        wc = (0.0, 1e-13, rng.uniform(-5.0, 5.0), rng.uniform(-500.0, 500.0))[k % 4]
        x, y, th, v, w, res = model.step("kinematic", x, y, th, v, w, vc, wc, h, M, I, B, R)
        worst = max(worst, abs(res))
    assert abs(th) > 1.0  # the heading really moved
    assert worst < 1e-14  # measured 1.5e-15 (rounding of theta_m)


@pytest.mark.parametrize("v,w,theta,h", [(1.0, 1.0, 0.3, 1e-3), (2.0, -4.0, 2.0, 1e-2),
                                         (0.5, 10.0, -1.0, 0.1)])
def test_constraint_residual_detects_euler_drift(v, w, theta, h):
    """An explicit Euler position update leaves the heading's chord: its residual is
    v sin(w h / 2) (analytic), far from the exact arcs' ~1e-16."""
    dx, dy = v * math.cos(theta) * h, v * math.sin(theta) * h
    res = model.constraint_residual(dx, dy, theta, theta + w * h, h)
    assert res == pytest.approx(v * math.sin(w * h / 2), rel=1e-9)
    assert abs(res) > 1e-4


@functools.lru_cache(maxsize=1)
def _clothoid_series_sympy(order=9):
    """Series in h of the exact chord residual (dx sin th_m - dy cos th_m)/h of the motion
    v(u) = v_m + a u, theta(u) - th_m = w_m u + alpha/2 (u^2 - h^2/4), u in [-h/2, h/2].

    The eps^k coefficient needs the integrand's series through eps^k: ``order`` 9 (terms
    below eps^9) gives c2 ... c8, all the tests use (order 10 gave the same four and a
    c10 that was always 0, for 0.3 s more of sympy, 2026-12-17)."""
    u, h, vm, a, wm, al, eps = sp.symbols("u h v_m a w_m alpha eps", real=True)
    phi = wm * u + al / 2 * (u**2 - h**2 / 4)
    f = ((vm + a * u) * sp.sin(phi)).subs({u: eps * u, h: eps * h})
    lateral = sp.integrate(sp.series(f, eps, 0, order).removeO(), (u, -h / 2, h / 2)) * eps
    series = sp.expand(-lateral / (eps * h))
    terms = [series.coeff(eps, k) for k in range(2, order + 1, 2)]
    return sp.lambdify((h, vm, a, wm, al), terms), terms


CLOTHOID = [  # (theta, v, w, v_dot, w_dot, h)
    (0.3, 1.0, 1.0, 4.0, -40.0, 1e-3),
    (1.0, 2.0, 5.0, 0.4, 8.0, 1e-2),
    (-2.0, 0.5, -3.0, -1.0, 20.0, 5e-3),
    (0.0, 1.0, 2.0, 2.0, 4.0, 0.05),  # constant curvature w/v: an arc, c = 0
]


@pytest.mark.parametrize("theta,v,w,a,alpha,h", CLOTHOID[:3])
def test_dynamic_residual_detects_arc_approximation(theta, v, w, a, alpha, h):
    """Approximating a held-torque step by the arc with the mid-step velocities (position
    error O(h^3)) leaves a residual -(w' v_m - v' w_m) h^2 / 12 (leading order)."""
    vm, wm = v + a * h / 2, w + alpha * h / 2
    _, _, th1, dx, dy = model.arc_step(0.0, 0.0, theta, vm, wm, h)
    assert th1 == pytest.approx(theta + h * (w + alpha * h / 2), rel=1e-14)
    res = model.constraint_residual(dx, dy, theta, th1, h, vm, wm, a, alpha)
    assert res == pytest.approx(-(alpha * vm - a * wm) * h * h / 12, rel=1e-3)
    assert abs(res) > 1e-7


@pytest.mark.parametrize("theta,v,w,a,alpha,h", CLOTHOID)
def test_dynamic_residual_correction_against_sympy_series(theta, v, w, a, alpha, h):
    fn, terms = _clothoid_series_sympy()
    vm, wm = v + a * h / 2, w + alpha * h / 2
    c2, c4, c6, c8 = fn(h, vm, a, wm, alpha)[:4]
    # with a zero displacement the residual is -c, the subtracted series
    c_model = -model.constraint_residual(0.0, 0.0, theta, theta + h * (w + alpha * h / 2), h,
                                         vm, wm, a, alpha)
    assert c_model == pytest.approx(c2 + c4 + c6, rel=1e-12, abs=1e-20)
    # the exact motion (mpmath quadrature) leaves only the O(h^8) remainder
    ex, ey = exact_increment_mp(theta, v, w, a, alpha, h)
    res = model.constraint_residual(ex, ey, theta, theta + h * (w + alpha * h / 2), h,
                                    vm, wm, a, alpha)
    assert abs(res) <= 2 * abs(c8) + 4e-16 * abs(v)
    assert abs(c2) > 1e3 * abs(res) or c2 == pytest.approx(0.0, abs=1e-15)


# -- dynamic model --------------------------------------------------------------------------
@pytest.mark.parametrize("theta,v,w,a,alpha,h,tol", [
    (0.3, 1.0, 1.0, 4.0, -40.0, 1e-3, 1e-15),
    (1.0, 2.0, 5.0, 0.4, 8.0, 1e-3, 1e-15),
    (-3.0, -1.0, -2.0, 3.0, 100.0, 1e-3, 1e-15),
    (0.3, 1.0, 1.0, 4.0, -40.0, 0.1, 1e-15),
    (2.0, 1.0, 30.0, 1.0, 100.0, 1.0, 2e-14),  # 80 rad in one step: 260 sub-intervals
])
def test_torque_step_quadrature_accuracy(theta, v, w, a, alpha, h, tol):
    """Relative error of the step's displacement against mpmath.quad at 40 digits."""
    _, _, th1, v1, w1, dx, dy = model.torque_step(0.0, 0.0, theta, v, w, a, alpha, h)
    ex, ey = exact_increment_mp(theta, v, w, a, alpha, h)
    size = math.hypot(ex, ey)
    assert math.hypot(dx - ex, dy - ey) / size < tol
    assert th1 == pytest.approx(theta + w * h + alpha * h * h / 2, rel=1e-15)
    assert (v1, w1) == pytest.approx((v + a * h, w + alpha * h), rel=1e-15)


def test_dynamic_run_against_solve_ivp():
    """40 steps of 0.01 s, torques drawn per step and held; eq 3 + 9 by solve_ivp."""
    rng = random.Random(7)
    state = [0.5, -0.2, 0.4, 1.0, 0.5]
    ours = list(state)
    worst = 0.0
    for _ in range(40):
        t1, t2 = rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)
        state = list(dynamic_ivp(state, t1, t2, 0.01))
        ours = list(model.step("dynamic", *ours, t1, t2, 0.01, M, I, B, R)[:5])
        worst = max(worst, max(abs(p - q) for p, q in zip(ours, state, strict=True)))
    assert worst < 1e-13  # measured 2.2e-16
    assert abs(ours[2] - 0.4) > 0.05 and abs(ours[3] - 1.0) > 0.01  # things moved


@pytest.mark.parametrize("tau1,tau2", [(0.3, 0.1), (-0.2, 0.5), (1.0, 1.0), (0.0, 0.0),
                                       (-2.0, 0.7)])
def test_dynamic_finite_differences_match_eq9(tau1, tau2):
    """Central differences of v, omega and the second difference of theta over held
    torques equal eq 9 with the paper's numbers; x's central difference equals v cos th."""
    h = 1e-3
    s = [0.0, 0.0, 0.7, 0.8, -0.3]
    traj = [s]
    for _ in range(3):
        s = list(model.step("dynamic", *s, tau1, tau2, h, M, I, B, R)[:5])
        traj.append(s)
    v_dot = (tau1 + tau2) / (M * R)
    w_dot = B * (tau1 - tau2) / (2 * I * R)
    k = 1
    assert (traj[k + 1][3] - traj[k - 1][3]) / (2 * h) == pytest.approx(v_dot, abs=1e-10)
    assert (traj[k + 1][4] - traj[k - 1][4]) / (2 * h) == pytest.approx(w_dot, abs=1e-10)
    th2 = (traj[k + 1][2] - 2 * traj[k][2] + traj[k - 1][2]) / h**2
    assert th2 == pytest.approx(w_dot, abs=1e-6)
    xd = (traj[k + 1][0] - traj[k - 1][0]) / (2 * h)
    xd_ref = traj[k][3] * math.cos(traj[k][2])
    assert xd == pytest.approx(xd_ref, abs=2 * h * h * (abs(v_dot) + abs(w_dot) + 1))


def test_dynamic_residual_small_over_run():
    rng = random.Random(11)
    s = [0.0, 0.0, 0.0, 1.0, 1.0]
    worst = 0.0
    for _ in range(500):
        out = model.step("dynamic", *s, rng.uniform(-2, 2), rng.uniform(-2, 2), 1e-3,
                         M, I, B, R)
        s = list(out[:5])
        worst = max(worst, abs(out[5]))
    assert worst < 2e-15  # measured 2.1e-16
