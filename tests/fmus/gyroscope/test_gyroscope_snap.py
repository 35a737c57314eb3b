"""theta'''' of the gyroscope (``gyroscope_model.snap``, the Controller's torque_dfl_chaos
feed-forward, docs/derivations.md 3f): against sympy (the printed eq 1 force
differentiated along the flow, 40 digits), against finite differences of a scipy DOP853
solution, g'' against sympy and a central difference of g'; the FMU's new output
theta_ddddot against the model, with the four older outputs unchanged."""

import mpmath
import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from fmus.gyroscope import gyroscope_model as model

_x, _a2, _b1 = sp.symbols("x alpha1_sq beta1")
_G_PRINTED = _a2 * (1 - sp.cos(_x)) ** 2 / sp.sin(_x) ** 3 - _b1 * sp.sin(_x)
_D2G = sp.lambdify((_x, _a2, _b1), sp.diff(_G_PRINTED, _x, 2), "mpmath")


@pytest.mark.parametrize("x", [-3.0, -2.2, -1.0, -0.3, 0.2, 0.7, 1.5, 2.5, 3.05])
@pytest.mark.parametrize("alpha1_sq, beta1", [(100.0, 1.0), (2.0, -3.0)])
def test_force_second_derivative_against_sympy_and_central_difference(x, alpha1_sq, beta1):
    with mpmath.workdps(40):
        ref = float(_D2G(mpmath.mpf(x), alpha1_sq, beta1))
    got = model.force_second_derivative(x, alpha1_sq, beta1)
    assert got == pytest.approx(ref, rel=1e-12)
    dx = 1e-5
    fd = (model.force_derivative(x + dx, alpha1_sq, beta1)
          - model.force_derivative(x - dx, alpha1_sq, beta1)) / (2 * dx)
    assert got == pytest.approx(fd, rel=1e-6)


def _sympy_snap():
    t, q, qd, c1, c2, f, w = sp.symbols("t q qd c1 c2 f omega")
    F = (-_G_PRINTED.subs(_x, q) - c1 * qd - c2 * qd ** 3 + f * sp.sin(w * t) * sp.sin(q))

    def ddt(e):  # along the flow: q' = qd, qd' = F
        return sp.diff(e, t) + sp.diff(e, q) * qd + sp.diff(e, qd) * F

    return sp.lambdify((t, q, qd, _a2, _b1, c1, c2, f, w), ddt(ddt(F)), "mpmath")


def test_snap_against_sympy_on_random_states():
    snap_fn = _sympy_snap()
    rng = np.random.default_rng(4)
    worst = 0.0
    for _ in range(200):
        t, q, qd = rng.uniform(-5, 20), rng.uniform(-3.0, 3.0), rng.uniform(-20, 20)
        p = model.params(alpha1_sq=rng.uniform(1, 200), beta1=rng.uniform(-2, 2),
                         c1=rng.uniform(0, 1), c2=rng.uniform(0, 0.2),
                         f=rng.uniform(-40, 40), omega=rng.uniform(0.5, 4))
        with mpmath.workdps(40):
            ref = float(snap_fn(mpmath.mpf(t), mpmath.mpf(q), mpmath.mpf(qd), *p))
        got = model.snap(t, q, qd, p)
        worst = max(worst, abs(got - ref) / max(1.0, abs(ref)))
        # the optional theta'', theta''' arguments give the same number
        a = model.acceleration(t, q, qd, p)
        assert model.snap(t, q, qd, p, a, model.jerk(t, q, qd, p, a)) == got
    print(f"snap vs sympy: worst relative error {worst:.1e}")
    assert worst < 1e-11


@pytest.mark.parametrize("f", [35.5, 31.0])
def test_snap_against_finite_differences_of_a_scipy_solution(f):
    """theta'''' = d/dt theta''' (6th-order central difference of the jerk along a DOP853
    trajectory) = d^2/dt^2 theta'' (the same of the acceleration)."""
    p = model.params(f=f)
    sol = solve_ivp(lambda t, y: model.rhs(t, y, p), (0.0, 3.0), [1.0, -1.0], method="DOP853",
                    rtol=1e-13, atol=1e-14, dense_output=True)
    d = 2e-3
    k = np.arange(-3, 4)
    w1 = np.array([-1, 9, -45, 0, 45, -9, 1]) / (60 * d)
    w2 = np.array([2, -27, 270, -490, 270, -27, 2]) / (180 * d * d)
    worst = 0.0
    for t in np.linspace(0.2, 2.8, 27):
        ts = t + k * d
        th, thd = sol.sol(ts)
        acc = np.array([model.acceleration(u, a, b, p) for u, a, b in zip(ts, th, thd,
                                                                            strict=True)])
        jerk = np.array([model.jerk(u, a, b, p) for u, a, b in zip(ts, th, thd, strict=True)])
        s4 = model.snap(t, th[3], thd[3], p)
        scale = max(1.0, abs(s4))
        worst = max(worst, abs(w1 @ jerk - s4) / scale, abs(w2 @ acc - s4) / scale)
    print(f"snap vs finite differences (f = {f}): worst relative error {worst:.1e}")
    assert worst < 1e-5


def test_fmu_outputs_theta_ddddot_and_keeps_the_older_outputs(fmu_dir, built_fmu):
    """Through fmpy: theta_ddddot = model.snap of the other outputs at every recorded step;
    theta .. theta_dddot equal model.outputs at t0 bit for bit."""
    from fmpy import simulate_fmu

    path = built_fmu("gyroscope")
    res = simulate_fmu(str(path), stop_time=0.5, step_size=1e-3, output_interval=1e-3,
                       output=["theta", "theta_dot", "theta_ddot", "theta_dddot",
                               "theta_ddddot"])
    p = model.params()
    t0 = res[0]
    assert tuple(t0)[1:5] == model.outputs(0.0, 1.0, -1.0, p)
    for row in res[::25]:
        t, th, thd, a, j, s4 = (float(v) for v in row)
        assert s4 == model.snap(t, th, thd, p, a, j)
    assert np.ptp(res["theta_ddddot"]) > 100.0   # not a constant
