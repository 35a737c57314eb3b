"""Controller: the tracking laws of Zarabadipour & Yaghoubi (2019) and the dynamic
feedback linearisation laws beyond the paper, kinematic and torque (docs/derivations.md
section 3, corrected forms, each erratum named where it is used; the laws' table:
README.md).

Plain functions, standard library ``math`` only (this module runs inside the FMU, in any
host Python). SI units, angles in radians. Every output channel of the second-order laws
is placed by :func:`pole_placement` with the gains of :func:`gains` (two strictly negative
poles), so its tracking error obeys ``e'' + k_d e' + k_p e = 0``; the third-order laws
:data:`TORQUE_DFL_LAWS` (3f) use :func:`pole_placement3` and :func:`gains3` (three poles),
``e''' + k_2 e'' + k_1 e' + k_0 e = 0``. Singular denominators (xi, eta, cos theta, v)
are regularised ``d -> sign(d) max(|d|, eps)``, ``sign(0) = +1``
(:func:`regularise`); the laws return whether that happened.
"""

import math

LAWS = ("fl", "fl_chaos", "torque_fl", "torque_fl_chaos", "dfl", "dfl_chaos", "torque_dfl",
        "torque_dfl_chaos")
#: the allowed values of each String parameter of the FMU: its slave declares them from
#: here (``choice``), and the master reads them without importing the slave
#: (:func:`orchestrator.system.builtin.builtin_choices`)
CHOICES = {"law": LAWS}
#: the laws that are fl_law on a desired (x, y) with the extension xi = v (3a, 3e)
XY_LAWS = ("fl", "dfl", "dfl_chaos")
#: the laws that are torque_dfl_law on a desired (x, y) with the extension a = v' (3f)
TORQUE_DFL_LAWS = ("torque_dfl", "torque_dfl_chaos")

#: inclusive range of the synchronisation ratio alpha (paper section 6: 1e-10 <= alpha <= 1)
ALPHA_MIN, ALPHA_MAX = 1e-10, 1.0
#: |start| of the extension state [m/s or rad/s] when the "auto" rule's reference value
#: (v_r(t0) or omega_r(t0)) is within eps of 0 (initial_extension)
EXT_FALLBACK = 1.0

ROBOT_INPUTS = ("x", "y", "theta", "v", "omega")
REFERENCE_INPUTS = ("x_r", "y_r", "theta_r", "v_r", "omega_r", "v_r_dot", "omega_r_dot",
                    "x_r_dot", "y_r_dot", "x_r_ddot", "y_r_ddot")
GYRO_INPUTS = ("theta_g", "theta_g_dot", "theta_g_ddot", "theta_g_dddot")
#: the reference's third derivatives and the gyroscope's fourth: the feed-forward of the
#: third-order laws (3f), last so that the older inputs keep their places
THIRD_ORDER_INPUTS = ("x_r_dddot", "y_r_dddot", "theta_g_ddddot")
INPUTS = ROBOT_INPUTS + REFERENCE_INPUTS + GYRO_INPUTS + THIRD_ORDER_INPUTS

#: the Real outputs of :func:`evaluate` (besides "ext_dot" and "regularised")
OUTPUTS = ("v_cmd", "omega_cmd", "tau1", "tau2", "e_x", "e_y", "e_theta")

#: the single source of default values (parameters and input start values)
DEFAULTS = {
    "law": "fl",
    "pole1": -100.0,      # 1/s, paper section 8.1 ("poles = -100")
    "pole2": -100.0,      # 1/s
    "pole3": -100.0,      # 1/s, third pole of the third-order laws (torque_dfl*) only
    "alpha": 0.01,        # 1, synchronisation ratio (the paper gives no value)
    "m": 10.0,            # kg, nominal mass (paper section 8.3)
    "I": 1.25,            # kg m^2, nominal moment of inertia (section 8.3)
    "b": 1.0,             # m, distance between the wheels (section 8.3)
    "r": 0.1,             # m, wheel radius (section 8.3)
    "eps": 1e-3,          # regularisation floor, in the unit of each denominator
    "xi_start": 0.0,      # m/s, 0 = auto (see initial_extension)
    "eta_start": 0.0,     # rad/s, 0 = auto
    "a_start": 0.0,       # m/s^2, 0 = auto (torque_dfl*: a(t0) = v_r'(t0))
    **dict.fromkeys(INPUTS, 0.0),
}

_ERRORS_XY = ("x", "y", "theta", "x_r", "y_r")
_ERRORS = _ERRORS_XY + ("theta_r",)
_REF_RATES = ("v_r", "omega_r", "v_r_dot", "omega_r_dot")
_FL = ("x", "y", "theta", "x_r", "y_r", "x_r_dot", "y_r_dot", "x_r_ddot", "y_r_ddot")
_TDFL = _FL + ("v", "omega", "x_r_dddot", "y_r_dddot")

#: law -> output -> the inputs the output depends on directly (given the controller
#: state); outputs not listed are constant (0) or functions of the state only
DEPENDENCIES = {
    law: {"e_x": _ERRORS_XY, "e_y": _ERRORS_XY, "e_theta": ("theta", "theta_r"), **extra}
    for law, extra in {
        "fl": {"omega_cmd": _FL}, "dfl": {"omega_cmd": _FL},
        "dfl_chaos": {"omega_cmd": _FL + GYRO_INPUTS},
        "fl_chaos": {"v_cmd": _ERRORS + _REF_RATES + GYRO_INPUTS},
        "torque_fl": dict.fromkeys(("tau1", "tau2"), ("x", "theta", "v", "omega", "x_r",
                                   "x_r_dot", "x_r_ddot", "theta_r", "omega_r", "omega_r_dot")),
        "torque_fl_chaos": dict.fromkeys(("tau1", "tau2"),
                                         _ERRORS + ("v", "omega") + _REF_RATES + GYRO_INPUTS),
        "torque_dfl": dict.fromkeys(("tau1", "tau2"), _TDFL),
        "torque_dfl_chaos": dict.fromkeys(("tau1", "tau2"),
                                          _TDFL + GYRO_INPUTS + ("theta_g_ddddot",)),
    }.items()
}


# -- parameters ----------------------------------------------------------------------------
def gains(pole1, pole2):
    """Gains of ``e'' + k_d e' + k_p e = 0`` with the given closed-loop poles.

    Parameters
    ----------
    pole1, pole2 : float
        The closed-loop poles [1/s], real and strictly negative.

    Returns
    -------
    tuple of float
        ``(k_d, k_p) = (-(pole1 + pole2) [1/s], pole1 pole2 [1/s^2])``.

    Raises
    ------
    ValueError
        Unless both poles are finite and strictly negative (naming the pole).
    """
    for name, p in (("pole1", pole1), ("pole2", pole2)):
        if not (math.isfinite(p) and p < 0.0):
            raise ValueError(f"{name}={p!r} is not allowed: a pole must be real, finite and "
                             f"strictly negative [1/s]")
    return -(pole1 + pole2), pole1 * pole2


def gains3(pole1, pole2, pole3):
    """Gains of ``e''' + k_2 e'' + k_1 e' + k_0 e = 0`` with the given closed-loop poles
    (the third-order laws :data:`TORQUE_DFL_LAWS`, 3f).

    Parameters
    ----------
    pole1, pole2, pole3 : float
        The closed-loop poles [1/s], real and strictly negative.

    Returns
    -------
    tuple of float
        ``(k_2 [1/s], k_1 [1/s^2], k_0 [1/s^3])`` = ``(-(p1 + p2 + p3),
        p1 p2 + p1 p3 + p2 p3, -p1 p2 p3)``: (s - p1)(s - p2)(s - p3) expanded.

    Raises
    ------
    ValueError
        Unless every pole is finite and strictly negative (naming the pole).
    """
    gains(pole1, pole2)
    if not (math.isfinite(pole3) and pole3 < 0.0):
        raise ValueError(f"pole3={pole3!r} is not allowed: a pole must be real, finite and "
                         f"strictly negative [1/s]")
    return (-(pole1 + pole2 + pole3), pole1 * pole2 + pole1 * pole3 + pole2 * pole3,
            -pole1 * pole2 * pole3)


def law_parameters(pole1, pole2, alpha, m, I, b, r, eps, pole3=DEFAULTS["pole3"]):
    """Validated parameters of :func:`evaluate`.

    Parameters
    ----------
    pole1, pole2, alpha, m, I, b, r, eps : float
        Closed-loop poles [1/s] (:func:`gains`); synchronisation scale [1], in
        [ALPHA_MIN, ALPHA_MAX]; nominal mass [kg], inertia [kg m^2], wheel separation [m],
        wheel radius [m]; regularisation floor, > 0, in each denominator's unit.
    pole3 : float
        The third pole [1/s] of the third-order laws (:func:`gains3`); checked for every
        law, used by :data:`TORQUE_DFL_LAWS` only.

    Returns
    -------
    dict of str to float
        ``k_d`` [1/s], ``k_p`` [1/s^2], ``k_2`` [1/s], ``k_1`` [1/s^2], ``k_0`` [1/s^3],
        ``alpha``, ``m``, ``I``, ``b``, ``r``, ``eps``.

    Raises
    ------
    ValueError
        Naming the first offending parameter and what is allowed.
    """
    k_d, k_p = gains(pole1, pole2)
    k_2, k_1, k_0 = gains3(pole1, pole2, pole3)
    if not ALPHA_MIN <= alpha <= ALPHA_MAX:
        raise ValueError(f"alpha={alpha!r} is not allowed: {ALPHA_MIN} <= alpha <= {ALPHA_MAX}")
    for name, value in (("m", m), ("I", I), ("b", b), ("r", r), ("eps", eps)):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{name}={value!r} is not allowed: it must be finite and > 0")
    return {"k_d": k_d, "k_p": k_p, "k_2": k_2, "k_1": k_1, "k_0": k_0, "alpha": alpha,
            "m": m, "I": I, "b": b, "r": r, "eps": eps}


# -- building blocks -----------------------------------------------------------------------
def regularise(d, eps):
    """Keep a denominator away from 0: ``sign(d) max(|d|, eps)``, ``sign(0) = +1``.

    Parameters
    ----------
    d, eps : float
        The denominator (any unit; -0.0 counts as +0) and the floor, in its unit.

    Returns
    -------
    tuple
        ``(d_reg, acted)``: the regularised denominator (a NaN passes through unchanged,
        so that it is detected, not hidden) and ``|d| < eps``.
    """
    if not abs(d) < eps:
        return d, False
    return (eps if d >= 0.0 else -eps), True


def frame_errors(c, s, x, y, theta, x_r, y_r, theta_r):
    """Tracking error in the robot frame (eq 7).

    Parameters
    ----------
    c, s, x, y, theta, x_r, y_r, theta_r : float
        cos theta, sin theta [1] (computed once a step); the robot pose and the reference
        pose [m, m, rad].

    Returns
    -------
    tuple of float
        ``(e_x [m], e_y [m], e_theta [rad])``; theta_r - theta is not wrapped.
    """
    dx, dy = x_r - x, y_r - y
    return c * dx + s * dy, -s * dx + c * dy, theta_r - theta


def pole_placement(yd, yd_dot, yd_ddot, y, y_dot, k_d, k_p):
    """The desired second derivative ``V = yd'' + k_d (yd' - y') + k_p (yd - y)`` of an output.

    Parameters
    ----------
    yd, yd_dot, yd_ddot, y, y_dot, k_d, k_p : float
        The desired trajectory and its derivatives [u, u/s, u/s^2] (u: the output's
        unit), the output and its derivative [u, u/s]; gains [1/s, 1/s^2] (:func:`gains`).

    Returns
    -------
    float
        V [u/s^2].
    """
    return yd_ddot + k_d * (yd_dot - y_dot) + k_p * (yd - y)


def pole_placement3(yd, yd_dot, yd_ddot, yd_dddot, y, y_dot, y_ddot, k_2, k_1, k_0):
    """The desired third derivative of an output (third-order laws, 3f)::

        U = yd''' + k_2 (yd'' - y'') + k_1 (yd' - y') + k_0 (yd - y)

    Parameters
    ----------
    yd, yd_dot, yd_ddot, yd_dddot, y, y_dot, y_ddot, k_2, k_1, k_0 : float
        The desired trajectory and its derivatives [u, u/s, u/s^2, u/s^3] (u: the
        output's unit), the output and its derivatives [u, u/s, u/s^2]; gains [1/s,
        1/s^2, 1/s^3] (:func:`gains3`).

    Returns
    -------
    float
        U [u/s^3].
    """
    return yd_dddot + k_2 * (yd_ddot - y_ddot) + k_1 * (yd_dot - y_dot) + k_0 * (yd - y)


def torques(v_dot, omega_dot, m, I, b, r):
    """Wheel torques that give the accelerations on the dynamic model (eq 9 solved for them).

    Parameters
    ----------
    v_dot, omega_dot, m, I, b, r : float
        Forward [m/s^2] and angular [rad/s^2] accelerations; nominal mass [kg], inertia
        [kg m^2], wheel separation [m], wheel radius [m].

    Returns
    -------
    tuple of float
        ``(tau1, tau2)`` [N m], ``tau1,2 = m r v'/2 +- I r w'/b``.
    """
    a, c = m * r * v_dot / 2.0, I * r * omega_dot / b
    return a + c, a - c


# -- the laws ------------------------------------------------------------------------------
def fl_law(xi, x, y, c, s, x_r, y_r, x_r_dot, y_r_dot, x_r_ddot, y_r_ddot, k_d, k_p, eps):
    """Dynamic feedback linearisation on (x, y) (docs/derivations.md 3a, eqs 20-23).

    Parameters
    ----------
    xi, x, y, c, s : float
        The extension state (= v) [m/s]; robot position [m]; cos, sin of its heading [1].
    x_r, y_r, x_r_dot, y_r_dot, x_r_ddot, y_r_ddot : float
        Desired position [m] and its derivatives [m/s, m/s^2]: the reference's (fl, dfl)
        or :func:`synchronised_desired`'s (dfl_chaos).
    k_d, k_p, eps : float
        Gains [1/s, 1/s^2] (:func:`gains`); regularisation floor (:func:`regularise`).

    Returns
    -------
    tuple
        ``(xi_dot [m/s^2], v [m/s], omega [rad/s], regularised)``:
        ``xi' = V1 cos th + V2 sin th``, ``v = xi``, ``omega = (V2 cos th - V1 sin th)/xi``
        (xi regularised); xi' = c - k_d xi with c independent of xi: linear in xi.
    """
    V1 = pole_placement(x_r, x_r_dot, x_r_ddot, x, xi * c, k_d, k_p)
    V2 = pole_placement(y_r, y_r_dot, y_r_ddot, y, xi * s, k_d, k_p)
    d, acted = regularise(xi, eps)
    return V1 * c + V2 * s, xi, (V2 * c - V1 * s) / d, acted


def synchronised_desired(x_r, y_r, x_r_dot, y_r_dot, x_r_ddot, y_r_ddot, g0, g1, g2, g3,
                         alpha):
    """dfl_chaos's desired (x, y) = (x_r, y_r) - alpha (theta_g, theta_g') (3e).

    Parameters
    ----------
    x_r, y_r, x_r_dot, y_r_dot, x_r_ddot, y_r_ddot, g0, g1, g2, g3, alpha : float
        Reference position [m] and its derivatives [m/s, m/s^2]; theta_g [rad] and its
        derivatives [rad/s, rad/s^2, rad/s^3]; the scale [1].

    Returns
    -------
    tuple of float
        fl_law's desired arguments ``(x_d, y_d, x_d', y_d', x_d'', y_d'')`` [m, m/s, m/s^2].
    """
    return (x_r - alpha * g0, y_r - alpha * g1, x_r_dot - alpha * g1, y_r_dot - alpha * g2,
            x_r_ddot - alpha * g2, y_r_ddot - alpha * g3)


def fl_chaos_law(eta, e_x, e_y, e_theta, ce, se, v_r, omega_r, v_r_dot, omega_r_dot,
                 theta_g, theta_g_dot, theta_g_ddot, theta_g_dddot, alpha, k_d, k_p, eps):
    """Feedback linearisation of the error model synchronised with the gyroscope (docs/
    derivations.md 3b, eqs 25-27): outputs (e_y, e_theta) track alpha (theta_g, theta_g').

    Parameters
    ----------
    eta, e_x, e_y, e_theta, ce, se : float
        The extension state (= omega) [rad/s]; tracking errors in the robot frame [m, m,
        rad] (eq 7); cos, sin of e_theta [1].
    v_r, omega_r, v_r_dot, omega_r_dot : float
        The reference's speed [m/s], turn rate [rad/s] and their rates [m/s^2, rad/s^2].
    theta_g, theta_g_dot, theta_g_ddot, theta_g_dddot, alpha : float
        The gyroscope's angle [rad], its derivatives [rad/s, rad/s^2, rad/s^3], and the
        scale alpha [1] mapping its rad onto the tracked error's unit.
    k_d, k_p, eps : float
        Gains [1/s, 1/s^2] (:func:`gains`); regularisation floor (:func:`regularise`).

    Returns
    -------
    tuple
        ``(eta_dot [rad/s^2], v [m/s], omega [rad/s], regularised)``; eta' = c - k_d eta.
    """
    ey_dot = -eta * e_x + v_r * se                   # y1' (eq 25)
    eth_dot = omega_r - eta                          # y2'
    V1 = pole_placement(alpha * theta_g, alpha * theta_g_dot, alpha * theta_g_ddot,
                        e_y, ey_dot, k_d, k_p)
    V2 = pole_placement(alpha * theta_g_dot, alpha * theta_g_ddot, alpha * theta_g_dddot,
                        e_theta, eth_dot, k_d, k_p)
    l1 = (v_r * omega_r - 2.0 * v_r * eta) * ce - e_y * eta * eta + v_r_dot * se   # eq 26
    d, acted = regularise(eta, eps)
    # Erratum, eq 27 (text): the control is u = J^-1 (V - l), not J^-1 (V + l) as the text
    # writes; the closed form printed in eq 27 is the (correct) J^-1 (V - l) below.
    v = (V1 - l1 - e_x * (V2 - omega_r_dot)) / d
    return omega_r_dot - V2, v, eta, acted


def torque_fl_law(x, theta, c, s, v, omega, x_r, x_r_dot, x_r_ddot, theta_r, omega_r,
                  omega_r_dot, k_d, k_p, m, I, b, r, eps):
    """Feedback linearisation of the dynamic model on (x, theta) (docs/derivations.md 3c,
    eq 28): ``v' = (V1 + v w sin th) / cos th`` (cos th regularised), ``w' = V2``.

    Parameters
    ----------
    x, theta, c, s, v, omega, x_r, x_r_dot, x_r_ddot, theta_r, omega_r, omega_r_dot : float
        Robot position [m], heading [rad], its cos and sin [1], speed [m/s], turn rate
        [rad/s]; reference position [m] and its derivatives [m/s, m/s^2]; desired heading
        [rad] and its derivatives [rad/s, rad/s^2].
    k_d, k_p, m, I, b, r, eps : float
        Gains [1/s, 1/s^2] (:func:`gains`); nominal mass [kg], inertia [kg m^2], wheel
        separation [m], wheel radius [m]; regularisation floor (:func:`regularise`).

    Returns
    -------
    tuple
        ``(tau1 [N m], tau2 [N m], regularised)``; y is not an output (not regulated).
    """
    V1 = pole_placement(x_r, x_r_dot, x_r_ddot, x, v * c, k_d, k_p)
    V2 = pole_placement(theta_r, omega_r, omega_r_dot, theta, omega, k_d, k_p)
    d, acted = regularise(c, eps)
    tau1, tau2 = torques((V1 + v * omega * s) / d, V2, m, I, b, r)
    return tau1, tau2, acted


def torque_fl_chaos_law(e_x, e_y, e_theta, ce, se, v, omega, v_r, omega_r, v_r_dot,
                        omega_r_dot, theta_g, theta_g_dot, theta_g_ddot, theta_g_dddot, alpha,
                        k_d, k_p, m, I, b, r):
    """Dynamic model, outputs (e_x, e_theta) track alpha (theta_g, theta_g')
    (docs/derivations.md 3d, eq 29). No division, so no singularity.

    Parameters
    ----------
    e_x, e_y, e_theta, ce, se : float
        Tracking errors in the robot frame [m, m, rad] (eq 7); cos, sin of e_theta [1].
    v, omega : float
        Robot speed [m/s] and turn rate [rad/s].
    v_r, omega_r, v_r_dot, omega_r_dot : float
        The reference's speed [m/s], turn rate [rad/s] and their rates [m/s^2, rad/s^2].
    theta_g, theta_g_dot, theta_g_ddot, theta_g_dddot, alpha : float
        The gyroscope's angle [rad], its derivatives [rad/s, rad/s^2, rad/s^3], and the
        scale alpha [1] mapping its rad onto the tracked error's unit.
    k_d, k_p, m, I, b, r : float
        Gains [1/s, 1/s^2] (:func:`gains`); nominal mass [kg], inertia [kg m^2], wheel
        separation [m], wheel radius [m].

    Returns
    -------
    tuple of float
        ``(tau1 [N m], tau2 [N m])``; e_y is not an output and is not regulated.
    """
    ex_dot = omega * e_y - v + v_r * ce              # y1' (eq 8)
    eth_dot = omega_r - omega                        # y2'
    V1 = pole_placement(alpha * theta_g, alpha * theta_g_dot, alpha * theta_g_ddot,
                        e_x, ex_dot, k_d, k_p)
    V2 = pole_placement(alpha * theta_g_dot, alpha * theta_g_ddot, alpha * theta_g_dddot,
                        e_theta, eth_dot, k_d, k_p)
    P = V1 - v_r_dot * ce + v_r * omega_r * se - 2.0 * v_r * omega * se + omega * omega * e_x
    W = V2 - omega_r_dot                             # = -omega'
    # Erratum, eq 29: the factor is (r I/b +- (r m/2) e_y), not (r I/b +- (r m/2) e_x), and
    # the v', w' printed inside the bracket are the reference's v_r', w_r' (v_r_dot,
    # omega_r_dot here).
    tau1 = -(r * m / 2.0) * P - (r * I / b + (r * m / 2.0) * e_y) * W
    tau2 = -(r * m / 2.0) * P + (r * I / b - (r * m / 2.0) * e_y) * W
    return tau1, tau2


def torque_dfl_law(a, x, y, c, s, v, omega, xd, yd, k_2, k_1, k_0, m, I, b, r, eps):
    """Dynamic feedback linearisation of the dynamic model (eqs 3, 9) on (x, y), with the
    extension a = v' (docs/derivations.md 3f): ``p''' = B (j, w') + q``, det B = v.

    Parameters
    ----------
    a, x, y, c, s, v, omega : float
        The extension state (= the commanded v') [m/s^2]; robot position [m]; cos, sin
        of its heading [1]; its measured speed [m/s] and turn rate [rad/s].
    xd, yd : tuple of float
        The desired x and y with their first three derivatives [m, m/s, m/s^2, m/s^3]:
        the reference's (torque_dfl) or :func:`synchronised_desired3`'s
        (torque_dfl_chaos).
    k_2, k_1, k_0, m, I, b, r, eps : float
        Gains [1/s, 1/s^2, 1/s^3] (:func:`gains3`); nominal mass [kg], inertia [kg m^2],
        wheel separation [m], wheel radius [m]; regularisation floor of v [m/s]
        (:func:`regularise`).

    Returns
    -------
    tuple
        ``(a_dot [m/s^3], tau1 [N m], tau2 [N m], regularised)``: with
        ``p' = v (c, s)``, ``p'' = a (c, s) + v w (-s, c)`` and U1, U2 of
        :func:`pole_placement3`, ``a' = j = U1 c + U2 s + v w^2``,
        ``w' = (U2 c - U1 s - 2 a w) / v`` (v regularised), and the torques of eq 9 for
        (v', w') = (a, w') with the nominal m, I, b, r. a' = c0 - k_2 a with c0
        independent of a: linear in a.
    """
    vw = v * omega
    U1 = pole_placement3(*xd, x, v * c, a * c - vw * s, k_2, k_1, k_0)
    U2 = pole_placement3(*yd, y, v * s, a * s + vw * c, k_2, k_1, k_0)
    d, acted = regularise(v, eps)
    tau1, tau2 = torques(a, (U2 * c - U1 * s - 2.0 * a * omega) / d, m, I, b, r)
    return U1 * c + U2 * s + vw * omega, tau1, tau2, acted


def synchronised_desired3(x_r, y_r, x_r_dot, y_r_dot, x_r_ddot, y_r_ddot, x_r_dddot,
                          y_r_dddot, g0, g1, g2, g3, g4, alpha):
    """torque_dfl_chaos's desired (x, y) = (x_r, y_r) - alpha (theta_g, theta_g') and their
    first three derivatives (3f).

    Parameters
    ----------
    x_r, y_r, x_r_dot, y_r_dot, x_r_ddot, y_r_ddot, x_r_dddot, y_r_dddot : float
        Reference position [m] and its derivatives [m/s, m/s^2, m/s^3].
    g0, g1, g2, g3, g4, alpha : float
        theta_g [rad] and its derivatives [rad/s .. rad/s^4]; the scale [1].

    Returns
    -------
    tuple of tuple of float
        ``(xd, yd)`` as :func:`torque_dfl_law` takes them: ``x_d^(k) = x_r^(k) - alpha
        theta_g^(k)``, ``y_d^(k) = y_r^(k) - alpha theta_g^(k+1)``, k = 0..3.
    """
    return ((x_r - alpha * g0, x_r_dot - alpha * g1, x_r_ddot - alpha * g2,
             x_r_dddot - alpha * g3),
            (y_r - alpha * g1, y_r_dot - alpha * g2, y_r_ddot - alpha * g3,
             y_r_dddot - alpha * g4))


# -- the controller as a whole -------------------------------------------------------------
def initial_extension(law, v_r, omega_r, xi_start, eta_start, eps, v_r_dot=0.0,
                      a_start=DEFAULTS["a_start"]):
    """Start value of the dynamic-extension state at t0.

    Parameters
    ----------
    law : str
        One of :data:`LAWS`.
    v_r, omega_r, xi_start, eta_start, eps : float
        The reference's speed [m/s] and turn rate [rad/s] at t0; the start of xi [m/s]
        (:data:`XY_LAWS`) and of eta [rad/s] (``fl_chaos``), 0 meaning auto; the auto start's
        threshold on |reference value| (see Notes).
    v_r_dot, a_start : float
        The reference's v_r'(t0) [m/s^2]; the start of a [m/s^2]
        (:data:`TORQUE_DFL_LAWS`), 0 meaning auto: v_r'(t0).

    Returns
    -------
    float
        xi [m/s] for :data:`XY_LAWS`, eta [rad/s] for ``fl_chaos``, a [m/s^2] for
        :data:`TORQUE_DFL_LAWS`, 0.0 for the paper's torque laws.

    Raises
    ------
    ValueError
        For a non-finite start parameter.

    Notes
    -----
    A non-zero start is used as given; 0 means auto: v_r(t0) (xi) or omega_r(t0) (eta),
    or ``+-EXT_FALLBACK`` with its sign (sign(0) = +1) if that is within eps of 0. For a,
    auto is v_r'(t0), which may be 0: a is no denominator (the third-order laws divide by
    the robot's measured v, regularised at each evaluation).
    """
    for name, value in (("xi_start", xi_start), ("eta_start", eta_start),
                        ("a_start", a_start)):
        if not math.isfinite(value):
            raise ValueError(f"{name}={value!r} is not allowed: it must be finite")
    if law in TORQUE_DFL_LAWS:
        return a_start if a_start != 0.0 else v_r_dot
    if law in XY_LAWS:
        start, ref = xi_start, v_r
    elif law == "fl_chaos":
        start, ref = eta_start, omega_r
    else:
        return 0.0
    if start != 0.0:
        return start
    if abs(ref) > eps:
        return ref
    return EXT_FALLBACK if ref >= 0.0 else -EXT_FALLBACK


def extension_gain(law, par):
    """The k of the extension state's equation ``s' = c - k s`` (:func:`advance_extension`).

    Parameters
    ----------
    law, par : str, dict
        One of :data:`LAWS`; the parameters from :func:`law_parameters`.

    Returns
    -------
    float
        ``k_2`` [1/s] for :data:`TORQUE_DFL_LAWS` (a' = j contains -k_2 a), else ``k_d``
        [1/s] (xi' and eta' contain -k_d xi, -k_d eta).
    """
    return par["k_2"] if law in TORQUE_DFL_LAWS else par["k_d"]


def advance_extension(s, s_dot, k_d, h):
    """Exact solution at t + h of the extension state's equation under held inputs.

    For :data:`XY_LAWS` and ``fl_chaos`` the state equation is ``s' = c - k_d s`` with c constant
    while the inputs are held, so ``s(t+h) = s + s'(t) (1 - exp(-k_d h)) / k_d``; for
    :data:`TORQUE_DFL_LAWS` the same with k_2 for k_d (:func:`extension_gain`).

    Parameters
    ----------
    s, s_dot, k_d, h : float
        The state at t [m/s, rad/s or m/s^2], its derivative s'(t) [its unit per s], the
        gain [1/s] (> 0) and the step [s].

    Returns
    -------
    float
        s(t + h) [the state's unit].
    """
    return s + s_dot * (-math.expm1(-k_d * h)) / k_d


def evaluate(law, ext, inp, par):
    """All outputs of the controller, by name (:func:`evaluate_values` on a mapping).

    Parameters
    ----------
    law, par : str, dict
        One of :data:`LAWS`; the parameters from :func:`law_parameters`.
    ext : float
        The extension state xi [m/s] (:data:`XY_LAWS`), eta [rad/s] (``fl_chaos``) or a
        [m/s^2] (:data:`TORQUE_DFL_LAWS`), else unused.
    inp : mapping of str to float
        Every name of :data:`INPUTS`, SI units; the :data:`THIRD_ORDER_INPUTS` may be left
        out (then their start values in :data:`DEFAULTS`, as for an FMU input left
        unconnected; only :data:`TORQUE_DFL_LAWS` read them).

    Returns
    -------
    dict
        v_cmd [m/s], omega_cmd [rad/s], tau1, tau2 [N m] (0 where the law has none), e_x,
        e_y [m], e_theta [rad] (eq 7), ext_dot (0 for the paper's torque laws),
        regularised (bool).

    Raises
    ------
    ValueError
        For an unknown law (naming the allowed ones).
    """
    values = [inp[n] if n in inp or n not in THIRD_ORDER_INPUTS else DEFAULTS[n]
              for n in INPUTS]
    out, ext_dot, acted, _ = evaluate_values(law, ext, values, par)
    return {**dict(zip(OUTPUTS, out)), "ext_dot": ext_dot, "regularised": acted}  # noqa: B905


def evaluate_values(law, ext, values, par, fr=None):
    """All outputs of the controller, in order, from its inputs in order.

    Parameters
    ----------
    law, ext, par
        As for :func:`evaluate`.
    values : sequence of float
        The inputs in :data:`INPUTS` order, SI units.
    fr : tuple, optional
        The last item an earlier call for the same law and inputs returned: what does not
        depend on ``ext`` (cos, sin theta, eq 7), reused (a step evaluates twice).

    Returns
    -------
    tuple
        ``(outputs, ext_dot, regularised, fr)``: the values of :data:`OUTPUTS` in that
        order, ext_dot and regularised as in :func:`evaluate`, and that part.

    Raises
    ------
    ValueError
        For an unknown law (naming the allowed ones).
    """
    (x, y, theta, v, omega, x_r, y_r, theta_r, v_r, omega_r, v_r_dot, omega_r_dot, x_r_dot,
     y_r_dot, x_r_ddot, y_r_ddot, g0, g1, g2, g3, x_r_dddot, y_r_dddot, g4) = values
    if fr is None:
        c, s = math.cos(theta), math.sin(theta)
        e_x, e_y, e_th = frame_errors(c, s, x, y, theta, x_r, y_r, theta_r)
        if law in ("fl_chaos", "torque_fl_chaos"):
            fr = c, s, e_x, e_y, e_th, math.cos(e_th), math.sin(e_th)
        else:
            fr = c, s, e_x, e_y, e_th, None, None
    c, s, e_x, e_y, e_th, ce, se = fr
    k_d, k_p, eps = par["k_d"], par["k_p"], par["eps"]
    if law in XY_LAWS:
        if law == "dfl_chaos":  # the desired trajectory replaces the reference (3e)
            x_r, y_r, x_r_dot, y_r_dot, x_r_ddot, y_r_ddot = synchronised_desired(
                x_r, y_r, x_r_dot, y_r_dot, x_r_ddot, y_r_ddot, g0, g1, g2, g3, par["alpha"])
        xi_dot, v_c, w_c, acted = fl_law(ext, x, y, c, s, x_r, y_r, x_r_dot, y_r_dot,
                                         x_r_ddot, y_r_ddot, k_d, k_p, eps)
        return (v_c, w_c, 0.0, 0.0, e_x, e_y, e_th), xi_dot, acted, fr
    if law == "fl_chaos":
        eta_dot, v_c, w_c, acted = fl_chaos_law(ext, e_x, e_y, e_th, ce, se, v_r, omega_r,
                                                v_r_dot, omega_r_dot, g0, g1, g2, g3,
                                                par["alpha"], k_d, k_p, eps)
        return (v_c, w_c, 0.0, 0.0, e_x, e_y, e_th), eta_dot, acted, fr
    mibr = par["m"], par["I"], par["b"], par["r"]
    if law in TORQUE_DFL_LAWS:
        if law == "torque_dfl_chaos":  # the desired trajectory replaces the reference (3f)
            xd, yd = synchronised_desired3(x_r, y_r, x_r_dot, y_r_dot, x_r_ddot, y_r_ddot,
                                           x_r_dddot, y_r_dddot, g0, g1, g2, g3, g4,
                                           par["alpha"])
        else:
            xd, yd = (x_r, x_r_dot, x_r_ddot, x_r_dddot), (y_r, y_r_dot, y_r_ddot, y_r_dddot)
        a_dot, tau1, tau2, acted = torque_dfl_law(ext, x, y, c, s, v, omega, xd, yd,
                                                  par["k_2"], par["k_1"], par["k_0"], *mibr,
                                                  eps)
        return (0.0, 0.0, tau1, tau2, e_x, e_y, e_th), a_dot, acted, fr
    if law == "torque_fl":
        tau1, tau2, acted = torque_fl_law(x, theta, c, s, v, omega, x_r, x_r_dot, x_r_ddot,
                                          theta_r, omega_r, omega_r_dot, k_d, k_p, *mibr, eps)
        return (0.0, 0.0, tau1, tau2, e_x, e_y, e_th), 0.0, acted, fr
    if law == "torque_fl_chaos":
        tau1, tau2 = torque_fl_chaos_law(e_x, e_y, e_th, ce, se, v, omega, v_r, omega_r,
                                         v_r_dot, omega_r_dot, g0, g1, g2, g3, par["alpha"],
                                         k_d, k_p, *mibr)
        return (0.0, 0.0, tau1, tau2, e_x, e_y, e_th), 0.0, False, fr
    raise ValueError(f"law={law!r} is not allowed (allowed: {', '.join(LAWS)})")
