"""Symbolic check of the dynamic-feedback-linearisation laws ``dfl`` / ``dfl_chaos``
(docs/derivations.md section 3e) and of what carries over to the dynamic robot (3f).

Usage::

    python experiments/analysis/dfl_derivation.py

Every check differentiates along the plant with sympy, substitutes the law and simplifies
the residual to 0; the script prints one line per check and exits non-zero if one fails.
``tests/fmus/controller/test_dfl_derivation.py`` runs :func:`checks`.

Checks:

- ``decoupling``: on the kinematic unicycle extended with xi = v (inputs a = xi', omega),
  the second derivative of p = (x, y) is A (a, omega) with det A = xi;
- ``closed_loop``: with the law of 3e and any synchronisation target s(t), the error
  z = p_r - s - p obeys z'' + k_d z' + k_p z = 0 in each channel (``dfl_chaos``; s = 0 is
  ``dfl``);
- ``law_is_fl``: the law's (xi', omega) with s = 0 are the paper's eqs 20-23 (3a);
- ``chaos_target``: with s = alpha (theta_g, theta_g'), the desired trajectory and its two
  derivatives are (x_r - alpha theta_g, y_r - alpha theta_g'), ..., using theta_g up to
  its third derivative;
- ``torque_decoupling``: on the dynamic robot (v, omega states, inputs v', omega') the
  second derivative of p has the singular matrix [[cos, 0], [sin, 0]] in (v', omega');
  extended once more with a = v' (input j = a'), the third derivative is B (j, omega')
  with det B = v;
- ``torque_needs``: the third-order law needs p_r''' and s''', i.e. theta_g'''' for
  s = alpha (theta_g, theta_g');
- ``torque_closed_loop``: the law of 3f (``torque_dfl_chaos``: (j, omega') from the
  state (x, y, theta, v, omega, a) and p_d = p_r - s, written in the closed form the
  controller uses), on the dynamic robot whose v' is the controller's state a and whose
  omega' is the law's (the plant's mass = the nominal one), gives the error
  z = p_r - s - p the dynamics z''' + k_2 z'' + k_1 z' + k_0 z = 0 in each channel, for
  any s(t) (``torque_closed_loop_plain``: s = 0, ``torque_dfl``);
- ``torque_law_is_inverse``: the closed form is B^-1 (U - q), q = p''' at j = omega' = 0;
- ``torque_eq9``: the torques tau1,2 = m r a/2 +- I r omega'/b fed to eq 9 with the
  same m, I, b, r give back v' = a and the law's omega';
- ``torque_mass_error``: with the plant's mass m_t the plant's v' is (m/m_t) a, and the
  residual of the third-order error equation is (1 - m/m_t) times a term in a and a'
  (so it vanishes where the law asks for no acceleration: the reason the circle, with
  a -> v_r' = 0, keeps tracking under a mass error);
- ``torque_chaos_target``: with s = alpha (theta_g, theta_g'), the desired trajectory and
  its three derivatives, using theta_g up to its fourth derivative.
"""

from __future__ import annotations

import sys

import sympy as sp

t = sp.Symbol("t", real=True)
KD, KP, ALPHA = sp.symbols("k_d k_p alpha", real=True)
#: the plant's states as symbols (derivatives along a flow: :func:`ddt`)
X, Y, TH, XI, V, W, A = sp.symbols("x y theta xi v omega a", real=True)
XR, YR, SX, SY, G = (sp.Function(n, real=True)(t) for n in ("x_r", "y_r", "s_x", "s_y",
                                                            "theta_g"))


def reduce(expr):
    """``expr`` expanded, every cos^n theta (n >= 2) reduced by cos^2 = 1 - sin^2: 0 for
    an identity of the checks here (cheaper than ``sympy.simplify``)."""
    c, s = sp.cos(TH), sp.sin(TH)
    e, before = sp.expand(expr), None
    while e != before:
        before = e
        e = sp.expand(e.replace(lambda u: u.is_Pow and u.base == c and u.exp >= 2,
                                lambda u: c ** (u.exp - 2) * (1 - s * s)))
    return e


def ddt(expr, flow):
    """Time derivative of ``expr(state, t)`` along ``flow`` (state symbol -> its rate)."""
    return expr.diff(t) + sum(expr.diff(q) * rate for q, rate in flow.items())


def kinematic_flow(a, omega):
    """The kinematic unicycle extended with xi = v: x' = xi cos th, y' = xi sin th,
    th' = omega, xi' = a."""
    return {X: XI * sp.cos(TH), Y: XI * sp.sin(TH), TH: omega, XI: a}


def dfl_law(sx=SX, sy=SY):
    """The law of 3e: (a, omega) from the state and the desired p_d = p_r - s.

    Returns
    -------
    tuple of sympy expressions
        ``(a [m/s^2], omega [rad/s])``.
    """
    c, s = sp.cos(TH), sp.sin(TH)
    xd, yd = XR - sx, YR - sy
    P1 = xd.diff(t, 2) + KD * (xd.diff(t) - XI * c) + KP * (xd - X)
    P2 = yd.diff(t, 2) + KD * (yd.diff(t) - XI * s) + KP * (yd - Y)
    return P1 * c + P2 * s, (-P1 * s + P2 * c) / XI


def check_decoupling():
    """p'' = A (a, omega), det A = xi: the residual of both and det A - xi."""
    a, w = sp.symbols("u_a u_omega", real=True)
    flow = kinematic_flow(a, w)
    p2 = [ddt(ddt(q, flow), flow) for q in (X, Y)]
    A2 = sp.Matrix([[sp.diff(e, u) for u in (a, w)] for e in p2])
    rest = sp.Matrix(p2) - A2 * sp.Matrix([a, w])
    return [reduce(r) for r in rest] + [reduce(A2.det() - XI)]


def check_closed_loop(sx=SX, sy=SY):
    """z'' + k_d z' + k_p z for z = p_r - s - p under the law: 0 in both channels."""
    flow = kinematic_flow(*dfl_law(sx, sy))
    out = []
    for q, r, s in ((X, XR, sx), (Y, YR, sy)):
        z = r - s - q
        z1 = ddt(z, flow)
        out.append(reduce(ddt(z1, flow) + KD * z1 + KP * z))
    return out


def check_law_is_fl():
    """With s = 0 the law is eqs 20-23 (3a): xi' = V1 cos + V2 sin, omega = (V2 cos -
    V1 sin) / xi with V_i = p_r,i'' + k_d (p_r,i' - xi (cos, sin)_i) + k_p (p_r,i - p_i)."""
    a, w = dfl_law(0, 0)
    c, s = sp.cos(TH), sp.sin(TH)
    V1 = XR.diff(t, 2) + KD * (XR.diff(t) - XI * c) + KP * (XR - X)
    V2 = YR.diff(t, 2) + KD * (YR.diff(t) - XI * s) + KP * (YR - Y)
    return [reduce(a - (V1 * c + V2 * s)), reduce(w - (V2 * c - V1 * s) / XI)]


def check_chaos_target():
    """Desired (x, y) for s = alpha (theta_g, theta_g') and its derivatives, against the
    closed form the controller uses (derivatives of theta_g up to the third)."""
    g = [G.diff(t, k) for k in range(4)]
    xd, yd = XR - ALPHA * g[0], YR - ALPHA * g[1]
    want = [XR - ALPHA * g[0], YR - ALPHA * g[1], XR.diff(t) - ALPHA * g[1],
            YR.diff(t) - ALPHA * g[2], XR.diff(t, 2) - ALPHA * g[2],
            YR.diff(t, 2) - ALPHA * g[3]]
    got = [xd, yd, xd.diff(t), yd.diff(t), xd.diff(t, 2), yd.diff(t, 2)]
    return [reduce(u - v) for u, v in zip(got, want, strict=True)]


def check_torque_decoupling():
    """Dynamic robot (v, omega states): p'' is singular in the inputs (v', omega'); with
    a = v' as an extra state (input j = a'), p''' = B (j, omega') + rest with det B = v.
    Residuals: det A2, the omega' column of A2, det B - v (all 0)."""
    vd, wd, j = sp.symbols("u_vdot u_omegadot u_j", real=True)
    dyn = {X: V * sp.cos(TH), Y: V * sp.sin(TH), TH: W, V: vd, W: wd}
    p2 = [ddt(ddt(q, dyn), dyn) for q in (X, Y)]
    A2 = sp.Matrix([[sp.diff(e, u) for u in (vd, wd)] for e in p2])
    # omega' is an input: hold it as a symbol (its own rate does not enter p''')
    ext = {X: V * sp.cos(TH), Y: V * sp.sin(TH), TH: W, V: A, A: j, W: wd}
    p3 = [ddt(ddt(ddt(q, ext), ext), ext) for q in (X, Y)]
    B = sp.Matrix([[sp.diff(e, u) for u in (j, wd)] for e in p3])
    return [reduce(A2.det()), reduce(A2[0, 1]), reduce(A2[1, 1]),
            reduce(B.det() - V)]


def check_torque_needs():
    """The third-order law's feed-forward is p_d''' = p_r''' - s'''; for s = alpha
    (theta_g, theta_g') the y channel's s''' is alpha theta_g'''' (residual 0), a
    derivative the gyroscope FMU does not output (it stops at theta_g''')."""
    return [reduce((ALPHA * G.diff(t)).diff(t, 3) - ALPHA * G.diff(t, 4))]


K2, K1, K0, MN, MT = sp.symbols("k_2 k_1 k_0 m m_t", positive=True)


def torque_dfl_law(sx=SX, sy=SY):
    """The law of 3f in the controller's closed form: (j, omega') from the state
    (x, y, theta, v, omega, a) and p_d = p_r - s.

    Returns
    -------
    tuple of sympy expressions
        ``(j [m/s^3], omega' [rad/s^2])``: with p' = v (c, s), p'' = a (c, s) +
        v omega (-s, c), U_i = p_d,i''' + k_2 (p_d,i'' - p_i'') + k_1 (p_d,i' - p_i') +
        k_0 (p_d,i - p_i): j = U1 c + U2 s + v omega^2, omega' = (U2 c - U1 s - 2 a omega)/v.
    """
    c, s = sp.cos(TH), sp.sin(TH)
    p1 = (V * c, V * s)
    p2 = (A * c - V * W * s, A * s + V * W * c)
    U = [pd.diff(t, 3) + K2 * (pd.diff(t, 2) - q2) + K1 * (pd.diff(t) - q1) + K0 * (pd - q)
         for pd, q, q1, q2 in ((XR - sx, X, p1[0], p2[0]), (YR - sy, Y, p1[1], p2[1]))]
    return U[0] * c + U[1] * s + V * W * W, (U[1] * c - U[0] * s - 2 * A * W) / V


def torque_flow(j, wd, mass_ratio=1):
    """The dynamic robot extended with a: x' = v cos, y' = v sin, th' = omega,
    v' = mass_ratio a (mass_ratio = m / m_t: the torques of the nominal m on the plant's
    m_t), omega' = wd, a' = j."""
    return {X: V * sp.cos(TH), Y: V * sp.sin(TH), TH: W, V: mass_ratio * A, W: wd, A: j}


def third_order_residuals(flow, sx=SX, sy=SY):
    """z''' + k_2 z'' + k_1 z' + k_0 z for z = p_r - s - p along ``flow``, per channel."""
    out = []
    for q, r, s in ((X, XR, sx), (Y, YR, sy)):
        z = r - s - q
        z1 = ddt(z, flow)
        z2 = ddt(z1, flow)
        out.append(reduce(ddt(z2, flow) + K2 * z2 + K1 * z1 + K0 * z))
    return out


def check_torque_closed_loop(sx=SX, sy=SY):
    """The third-order error equation under the law of 3f: 0 in both channels."""
    return third_order_residuals(torque_flow(*torque_dfl_law(sx, sy)), sx, sy)


def check_torque_law_is_inverse():
    """The closed form equals B^-1 (U - q) with B = d p'''/d(j, omega') and q = p''' at
    j = omega' = 0 (the drift), U the pole placement of :func:`torque_dfl_law`."""
    j, wd = sp.symbols("u_j u_omegadot", real=True)
    flow = torque_flow(j, wd)
    p3 = sp.Matrix([ddt(ddt(ddt(q, flow), flow), flow) for q in (X, Y)])
    B = p3.jacobian([j, wd])
    q = p3.subs({j: 0, wd: 0})
    c, s = sp.cos(TH), sp.sin(TH)
    law = torque_dfl_law()
    # U from the law: U = B (j, omega') + q must hold for the law's (j, omega')
    U = B * sp.Matrix(law) + q
    Binv = sp.Matrix([[c, s], [-s / V, c / V]])          # det B = v
    return ([reduce(e) for e in (Binv * B - sp.eye(2))]
            + [reduce(e) for e in (Binv * (U - q) - sp.Matrix(law))])


def check_torque_eq9():
    """tau1,2 = m r a/2 +- I r omega'/b into eq 9 (same m, I, b, r): (v', omega') = (a,
    omega')."""
    wd = sp.Symbol("u_omegadot", real=True)
    m, I_, b, r = sp.symbols("m I b r", positive=True)
    tau1, tau2 = m * r * A / 2 + I_ * r * wd / b, m * r * A / 2 - I_ * r * wd / b
    return [sp.simplify((tau1 + tau2) / (m * r) - A),
            sp.simplify(b * (tau1 - tau2) / (2 * I_ * r) - wd)]


def check_torque_mass_error():
    """Plant mass m_t: the residual of the error equation is
    (1 - m/m_t) [(k_2 a + a') (cos, sin) + 2 a omega (-sin, cos)]: the law's p'' takes
    v' = a (off by (1 - m/m_t) a (cos, sin), weighted by k_2), and p''' gets a' and the
    Coriolis term 2 v' omega from the true v'. Returned: residual - that (0 in both
    channels)."""
    mu = MN / MT
    j, wd = torque_dfl_law()
    res = third_order_residuals(torque_flow(j, wd, mu))
    c, s = sp.cos(TH), sp.sin(TH)
    want = [(1 - mu) * ((K2 * A + j) * c - 2 * A * W * s),
            (1 - mu) * ((K2 * A + j) * s + 2 * A * W * c)]
    return [reduce(sp.expand((r - w) * MT)) for r, w in zip(res, want, strict=True)]


def check_torque_chaos_target():
    """Desired (x, y) for s = alpha (theta_g, theta_g') and its three derivatives, against
    the closed form the controller uses (derivatives of theta_g up to the fourth)."""
    g = [G.diff(t, k) for k in range(5)]
    xd, yd = XR - ALPHA * g[0], YR - ALPHA * g[1]
    got = [xd.diff(t, k) for k in range(4)] + [yd.diff(t, k) for k in range(4)]
    want = ([XR.diff(t, k) - ALPHA * g[k] for k in range(4)]
            + [YR.diff(t, k) - ALPHA * g[k + 1] for k in range(4)])
    return [reduce(u - v) for u, v in zip(got, want, strict=True)]


CHECKS = {
    "decoupling": check_decoupling,
    "closed_loop": check_closed_loop,
    "closed_loop_plain": lambda: check_closed_loop(0, 0),
    "law_is_fl": check_law_is_fl,
    "chaos_target": check_chaos_target,
    "torque_decoupling": check_torque_decoupling,
    "torque_needs": check_torque_needs,
    "torque_closed_loop": check_torque_closed_loop,
    "torque_closed_loop_plain": lambda: check_torque_closed_loop(0, 0),
    "torque_law_is_inverse": check_torque_law_is_inverse,
    "torque_eq9": check_torque_eq9,
    "torque_mass_error": check_torque_mass_error,
    "torque_chaos_target": check_torque_chaos_target,
}


def checks():
    """Run every check.

    Returns
    -------
    dict of str to list
        Check name -> its residuals (sympy expressions; all 0 when the derivation holds).
    """
    return {name: fn() for name, fn in CHECKS.items()}


def main():
    """Print each check's residuals; exit status 1 if one is not 0."""
    failed = 0
    for name, residuals in checks().items():
        ok = all(r == 0 for r in residuals)
        failed += not ok
        print(f"{name:18s} {'ok' if ok else 'FAILED'}  residuals {residuals}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
