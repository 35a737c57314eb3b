"""Controller: the four feedback-linearising tracking laws of Zarabadipour & Yaghoubi (2019).

Plain functions, standard library ``math`` only (this module runs inside the FMU, in any
host Python). SI units throughout, angles in radians. The corrected forms of
``docs/derivations.md`` section 3 are implemented; each erratum is named where
its corrected form is written.

Laws (``law``):

- ``fl`` (3a, paper section 5, eqs 20-23): outputs (x, y) track (x_r, y_r); dynamic
  extension xi (= v). Kinematic commands v_cmd, omega_cmd.
- ``fl_chaos`` (3b, section 6, eqs 25-27): outputs (e_y, e_theta) track
  alpha (theta_g, theta_g'); dynamic extension eta (= omega). Kinematic commands.
- ``torque_fl`` (3c, section 7, eq 28): outputs (x, theta) track (x_r, theta_r) on the
  dynamic model (eq 9). Wheel torques tau1, tau2.
- ``torque_fl_chaos`` (3d, section 7, eq 29): outputs (e_x, e_theta) track
  alpha (theta_g, theta_g') on the dynamic model. Wheel torques.

Every output channel is placed by :func:`pole_placement` with the gains of :func:`gains`
(two strictly negative poles), so its tracking error obeys ``e'' + k_d e' + k_p e = 0``.

Singular denominators (xi, eta, cos theta) are regularised ``d -> sign(d) max(|d|, eps)``
with ``sign(0) = +1`` (see :func:`regularise`); the laws return whether that happened.
"""

import math

LAWS = ("fl", "fl_chaos", "torque_fl", "torque_fl_chaos")

#: inclusive range of the synchronisation ratio alpha (paper section 6: 1e-10 <= alpha <= 1)
ALPHA_MIN = 1e-10
ALPHA_MAX = 1.0

#: magnitude of the dynamic-extension start value when the "auto" rule finds the
#: reference's v_r(t0) (fl, in m/s) or omega_r(t0) (fl_chaos, in rad/s) within eps of 0
EXT_FALLBACK = 1.0

ROBOT_INPUTS = ("x", "y", "theta", "v", "omega")
REFERENCE_INPUTS = ("x_r", "y_r", "theta_r", "v_r", "omega_r", "v_r_dot", "omega_r_dot",
                    "x_r_dot", "y_r_dot", "x_r_ddot", "y_r_ddot")
GYRO_INPUTS = ("theta_g", "theta_g_dot", "theta_g_ddot", "theta_g_dddot")
INPUTS = ROBOT_INPUTS + REFERENCE_INPUTS + GYRO_INPUTS

#: the Real outputs of :func:`evaluate` (besides "ext_dot" and "regularised")
OUTPUTS = ("v_cmd", "omega_cmd", "tau1", "tau2", "e_x", "e_y", "e_theta")

#: the single source of default values (parameters and input start values)
DEFAULTS = {
    "law": "fl",
    "pole1": -100.0,      # 1/s, paper section 8.1 ("poles = -100")
    "pole2": -100.0,      # 1/s
    "alpha": 0.01,        # 1, synchronisation ratio (the paper gives no value)
    "m": 10.0,            # kg, nominal mass (paper section 8.3)
    "I": 1.25,            # kg m^2, nominal moment of inertia (section 8.3)
    "b": 1.0,             # m, distance between the wheels (section 8.3)
    "r": 0.1,             # m, wheel radius (section 8.3)
    "eps": 1e-3,          # regularisation floor, in the unit of each denominator
    "xi_start": 0.0,      # m/s, 0 = auto (see initial_extension)
    "eta_start": 0.0,     # rad/s, 0 = auto
    **dict.fromkeys(INPUTS, 0.0),
}

_ERRORS_XY = ("x", "y", "theta", "x_r", "y_r")
_ERRORS = _ERRORS_XY + ("theta_r",)
_REF_RATES = ("v_r", "omega_r", "v_r_dot", "omega_r_dot")

#: law -> output -> the inputs the output depends on directly (given the controller
#: state); outputs not listed are constant (0) or functions of the state only
DEPENDENCIES = {
    law: {"e_x": _ERRORS_XY, "e_y": _ERRORS_XY, "e_theta": ("theta", "theta_r"), **extra}
    for law, extra in {
        "fl": {"omega_cmd": ("x", "y", "theta", "x_r", "y_r", "x_r_dot", "y_r_dot",
                             "x_r_ddot", "y_r_ddot")},
        "fl_chaos": {"v_cmd": _ERRORS + _REF_RATES + GYRO_INPUTS},
        "torque_fl": dict.fromkeys(("tau1", "tau2"),
                                   ("x", "theta", "v", "omega", "x_r", "x_r_dot", "x_r_ddot",
                                    "theta_r", "omega_r", "omega_r_dot")),
        "torque_fl_chaos": dict.fromkeys(("tau1", "tau2"),
                                         _ERRORS + ("v", "omega") + _REF_RATES + GYRO_INPUTS),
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


def law_parameters(pole1, pole2, alpha, m, I, b, r, eps):
    """Validated parameters of :func:`evaluate`.

    Parameters
    ----------
    pole1, pole2 : float
        Closed-loop poles [1/s] (:func:`gains`).
    alpha : float
        Synchronisation scale [1], in [ALPHA_MIN, ALPHA_MAX].
    m, I, b, r : float
        Nominal mass [kg], inertia [kg m^2], wheel separation [m], wheel radius [m].
    eps : float
        Regularisation floor, > 0, in each denominator's unit (m/s, rad/s or 1).

    Returns
    -------
    dict of str to float
        ``k_d`` [1/s], ``k_p`` [1/s^2], ``alpha``, ``m``, ``I``, ``b``, ``r``, ``eps``.

    Raises
    ------
    ValueError
        Naming the first offending parameter and what is allowed.
    """
    k_d, k_p = gains(pole1, pole2)
    if not ALPHA_MIN <= alpha <= ALPHA_MAX:
        raise ValueError(f"alpha={alpha!r} is not allowed: {ALPHA_MIN} <= alpha <= {ALPHA_MAX}")
    for name, value in (("m", m), ("I", I), ("b", b), ("r", r), ("eps", eps)):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{name}={value!r} is not allowed: it must be finite and > 0")
    return {"k_d": k_d, "k_p": k_p, "alpha": alpha, "m": m, "I": I, "b": b, "r": r, "eps": eps}


# -- building blocks -----------------------------------------------------------------------
def regularise(d, eps):
    """Keep a denominator away from 0: ``sign(d) max(|d|, eps)``, ``sign(0) = +1``.

    Parameters
    ----------
    d : float
        The denominator (any unit; -0.0 counts as +0).
    eps : float
        The floor, in the unit of ``d``.

    Returns
    -------
    tuple
        ``(d_reg, acted)``: the regularised denominator (a NaN passes through unchanged,
        so that it is detected, not hidden) and ``|d| < eps``.
    """
    if not abs(d) < eps:
        return d, False
    return (eps if d >= 0.0 else -eps), True


def frame_errors(x, y, theta, x_r, y_r, theta_r):
    """Tracking error in the robot frame (eq 7).

    Parameters
    ----------
    x, y, theta : float
        Robot pose [m, m, rad].
    x_r, y_r, theta_r : float
        Reference pose [m, m, rad].

    Returns
    -------
    tuple of float
        ``(e_x [m], e_y [m], e_theta [rad])``; theta_r - theta is not wrapped.
    """
    c, s = math.cos(theta), math.sin(theta)
    dx, dy = x_r - x, y_r - y
    return c * dx + s * dy, -s * dx + c * dy, theta_r - theta


def pole_placement(yd, yd_dot, yd_ddot, y, y_dot, k_d, k_p):
    """The desired second derivative ``V = yd'' + k_d (yd' - y') + k_p (yd - y)`` of an output.

    Parameters
    ----------
    yd, yd_dot, yd_ddot : float
        The desired trajectory and its derivatives [u, u/s, u/s^2] (u: the output's unit).
    y, y_dot : float
        The output and its derivative [u, u/s].
    k_d, k_p : float
        Gains [1/s, 1/s^2] (:func:`gains`).

    Returns
    -------
    float
        V [u/s^2].
    """
    return yd_ddot + k_d * (yd_dot - y_dot) + k_p * (yd - y)


def torques(v_dot, omega_dot, m, I, b, r):
    """Wheel torques that give the accelerations on the dynamic model (eq 9 solved for them).

    Parameters
    ----------
    v_dot, omega_dot : float
        Forward [m/s^2] and angular [rad/s^2] accelerations.
    m, I, b, r : float
        Nominal mass [kg], inertia [kg m^2], wheel separation [m], wheel radius [m].

    Returns
    -------
    tuple of float
        ``(tau1, tau2)`` [N m], ``tau1,2 = m r v'/2 +- I r w'/b``.
    """
    a, c = m * r * v_dot / 2.0, I * r * omega_dot / b
    return a + c, a - c


# -- the four laws -------------------------------------------------------------------------
def fl_law(xi, x, y, theta, x_r, y_r, x_r_dot, y_r_dot, x_r_ddot, y_r_ddot, k_d, k_p, eps):
    """Dynamic feedback linearisation on (x, y) (docs/derivations.md 3a, eqs 20-23).

    Parameters
    ----------
    xi : float
        The controller's extension state (= v) [m/s].
    x, y, theta : float
        Robot pose [m, m, rad].
    x_r, y_r, x_r_dot, y_r_dot, x_r_ddot, y_r_ddot : float
        Reference position [m] and its derivatives [m/s, m/s^2].
    k_d, k_p : float
        Gains [1/s, 1/s^2] (:func:`gains`).
    eps : float
        Regularisation floor of the denominator (:func:`regularise`), in its unit.

    Returns
    -------
    tuple
        ``(xi_dot [m/s^2], v [m/s], omega [rad/s], regularised)``:
        ``xi' = V1 cos th + V2 sin th``, ``v = xi``, ``omega = (V2 cos th - V1 sin th)/xi``
        (xi regularised); xi' = c - k_d xi with c independent of xi: linear in xi.
    """
    c, s = math.cos(theta), math.sin(theta)
    V1 = pole_placement(x_r, x_r_dot, x_r_ddot, x, xi * c, k_d, k_p)
    V2 = pole_placement(y_r, y_r_dot, y_r_ddot, y, xi * s, k_d, k_p)
    d, acted = regularise(xi, eps)
    return V1 * c + V2 * s, xi, (V2 * c - V1 * s) / d, acted


def fl_chaos_law(eta, e_x, e_y, e_theta, v_r, omega_r, v_r_dot, omega_r_dot,
                 theta_g, theta_g_dot, theta_g_ddot, theta_g_dddot, alpha, k_d, k_p, eps):
    """Feedback linearisation of the error model synchronised with the gyroscope (docs/
    derivations.md 3b, eqs 25-27): outputs (e_y, e_theta) track alpha (theta_g, theta_g').

    Parameters
    ----------
    eta : float
        The extension state (= omega) [rad/s].
    e_x, e_y, e_theta : float
        Tracking errors in the robot frame [m, m, rad] (eq 7).
    v_r, omega_r, v_r_dot, omega_r_dot : float
        The reference's speed [m/s], turn rate [rad/s] and their rates [m/s^2, rad/s^2].
    theta_g, theta_g_dot, theta_g_ddot, theta_g_dddot, alpha : float
        The gyroscope's angle [rad], its derivatives [rad/s, rad/s^2, rad/s^3], and the
        scale alpha [1] mapping its rad onto the tracked error's unit.
    k_d, k_p : float
        Gains [1/s, 1/s^2] (:func:`gains`).
    eps : float
        Regularisation floor of the denominator (:func:`regularise`), in its unit.

    Returns
    -------
    tuple
        ``(eta_dot [rad/s^2], v [m/s], omega [rad/s], regularised)``; eta' is linear in
        eta (eta' = c - k_d eta).
    """
    ce, se = math.cos(e_theta), math.sin(e_theta)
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


def torque_fl_law(x, theta, v, omega, x_r, x_r_dot, x_r_ddot, theta_r, omega_r, omega_r_dot,
                  k_d, k_p, m, I, b, r, eps):
    """Feedback linearisation of the dynamic model on (x, theta) (docs/derivations.md 3c,
    eq 28): ``v' = (V1 + v w sin th) / cos th`` (cos th regularised), ``w' = V2``.

    Parameters
    ----------
    x, theta, v, omega : float
        Robot position [m], heading [rad], speed [m/s] and turn rate [rad/s].
    x_r, x_r_dot, x_r_ddot : float
        Reference position [m] and its derivatives [m/s, m/s^2].
    theta_r, omega_r, omega_r_dot : float
        Desired heading [rad] and its derivatives [rad/s, rad/s^2].
    k_d, k_p : float
        Gains [1/s, 1/s^2] (:func:`gains`).
    m, I, b, r : float
        Nominal mass [kg], inertia [kg m^2], wheel separation [m], wheel radius [m].
    eps : float
        Regularisation floor of the denominator (:func:`regularise`), in its unit.

    Returns
    -------
    tuple
        ``(tau1 [N m], tau2 [N m], regularised)``; y is not an output (not regulated).
    """
    c, s = math.cos(theta), math.sin(theta)
    V1 = pole_placement(x_r, x_r_dot, x_r_ddot, x, v * c, k_d, k_p)
    V2 = pole_placement(theta_r, omega_r, omega_r_dot, theta, omega, k_d, k_p)
    d, acted = regularise(c, eps)
    tau1, tau2 = torques((V1 + v * omega * s) / d, V2, m, I, b, r)
    return tau1, tau2, acted


def torque_fl_chaos_law(e_x, e_y, e_theta, v, omega, v_r, omega_r, v_r_dot, omega_r_dot,
                        theta_g, theta_g_dot, theta_g_ddot, theta_g_dddot, alpha, k_d, k_p,
                        m, I, b, r):
    """Dynamic model, outputs (e_x, e_theta) track alpha (theta_g, theta_g')
    (docs/derivations.md 3d, eq 29). No division, so no singularity.

    Parameters
    ----------
    e_x, e_y, e_theta : float
        Tracking errors in the robot frame [m, m, rad] (eq 7).
    v, omega : float
        Robot speed [m/s] and turn rate [rad/s].
    v_r, omega_r, v_r_dot, omega_r_dot : float
        The reference's speed [m/s], turn rate [rad/s] and their rates [m/s^2, rad/s^2].
    theta_g, theta_g_dot, theta_g_ddot, theta_g_dddot, alpha : float
        The gyroscope's angle [rad], its derivatives [rad/s, rad/s^2, rad/s^3], and the
        scale alpha [1] mapping its rad onto the tracked error's unit.
    k_d, k_p : float
        Gains [1/s, 1/s^2] (:func:`gains`).
    m, I, b, r : float
        Nominal mass [kg], inertia [kg m^2], wheel separation [m], wheel radius [m].

    Returns
    -------
    tuple of float
        ``(tau1 [N m], tau2 [N m])``; e_y is not an output and is not regulated.
    """
    ce, se = math.cos(e_theta), math.sin(e_theta)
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


# -- the controller as a whole -------------------------------------------------------------
def initial_extension(law, v_r, omega_r, xi_start, eta_start, eps):
    """Start value of the dynamic-extension state at t0.

    Parameters
    ----------
    law : str
        One of :data:`LAWS`.
    v_r, omega_r : float
        The reference's speed [m/s] and turn rate [rad/s] at t0.
    xi_start, eta_start : float
        Start of xi [m/s] (``fl``) and of eta [rad/s] (``fl_chaos``); 0 means auto.
    eps : float
        The auto start's threshold on |reference value| (see Notes).

    Returns
    -------
    float
        xi [m/s] for ``fl``, eta [rad/s] for ``fl_chaos``, 0.0 for the torque laws.

    Raises
    ------
    ValueError
        For a non-finite start parameter.

    Notes
    -----
    A non-zero start is used as given. 0 means auto: the reference's v_r(t0) (fl) or
    omega_r(t0) (fl_chaos), so the law starts on the reference's feed-forward; if that is
    within eps of 0 (|.| <= eps), then ``sign * EXT_FALLBACK`` (1 m/s or 1 rad/s) with the
    sign of the reference value (sign(0) = +1).
    """
    for name, value in (("xi_start", xi_start), ("eta_start", eta_start)):
        if not math.isfinite(value):
            raise ValueError(f"{name}={value!r} is not allowed: it must be finite")
    if law == "fl":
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


def advance_extension(s, s_dot, k_d, h):
    """Exact solution at t + h of the extension state's equation under held inputs.

    For ``fl`` and ``fl_chaos`` the state equation is ``s' = c - k_d s`` with c constant
    while the inputs are held, so ``s(t+h) = s + s'(t) (1 - exp(-k_d h)) / k_d``.

    Parameters
    ----------
    s, s_dot : float
        The state at t [m/s or rad/s] and its derivative s'(t) [(m/s or rad/s)/s].
    k_d : float
        Derivative gain [1/s], > 0.
    h : float
        Step [s].

    Returns
    -------
    float
        s(t + h) [m/s or rad/s].
    """
    return s + s_dot * (-math.expm1(-k_d * h)) / k_d


def evaluate(law, ext, inp, par):
    """All outputs of the controller.

    Parameters
    ----------
    law : str
        One of :data:`LAWS`.
    ext : float
        The extension state xi [m/s] (``fl``) or eta [rad/s] (``fl_chaos``), else unused.
    inp : mapping of str to float
        Every name of :data:`INPUTS`, SI units.
    par : dict
        From :func:`law_parameters`.

    Returns
    -------
    dict
        v_cmd [m/s], omega_cmd [rad/s] (0 for the torque laws), tau1, tau2 [N m] (0 for
        the kinematic laws), e_x, e_y [m], e_theta [rad] (eq 7), ext_dot (the extension
        state's derivative, 0 for the torque laws), regularised (bool).

    Raises
    ------
    ValueError
        For an unknown law (naming the allowed ones).
    """
    k_d, k_p, eps = par["k_d"], par["k_p"], par["eps"]
    e_x, e_y, e_th = frame_errors(inp["x"], inp["y"], inp["theta"],
                                  inp["x_r"], inp["y_r"], inp["theta_r"])
    out = {"v_cmd": 0.0, "omega_cmd": 0.0, "tau1": 0.0, "tau2": 0.0,
           "e_x": e_x, "e_y": e_y, "e_theta": e_th, "ext_dot": 0.0, "regularised": False}
    gyro = [inp[n] for n in GYRO_INPUTS]
    ref = [inp[n] for n in _REF_RATES]
    if law == "fl":
        xi_dot, v, w, acted = fl_law(
            ext, inp["x"], inp["y"], inp["theta"], inp["x_r"], inp["y_r"], inp["x_r_dot"],
            inp["y_r_dot"], inp["x_r_ddot"], inp["y_r_ddot"], k_d, k_p, eps)
        out.update(v_cmd=v, omega_cmd=w, ext_dot=xi_dot, regularised=acted)
    elif law == "fl_chaos":
        eta_dot, v, w, acted = fl_chaos_law(ext, e_x, e_y, e_th, *ref, *gyro,
                                            par["alpha"], k_d, k_p, eps)
        out.update(v_cmd=v, omega_cmd=w, ext_dot=eta_dot, regularised=acted)
    elif law == "torque_fl":
        tau1, tau2, acted = torque_fl_law(
            inp["x"], inp["theta"], inp["v"], inp["omega"], inp["x_r"], inp["x_r_dot"],
            inp["x_r_ddot"], inp["theta_r"], inp["omega_r"], inp["omega_r_dot"], k_d, k_p,
            par["m"], par["I"], par["b"], par["r"], eps)
        out.update(tau1=tau1, tau2=tau2, regularised=acted)
    elif law == "torque_fl_chaos":
        tau1, tau2 = torque_fl_chaos_law(e_x, e_y, e_th, inp["v"], inp["omega"], *ref, *gyro,
                                         par["alpha"], k_d, k_p, par["m"], par["I"],
                                         par["b"], par["r"])
        out.update(tau1=tau1, tau2=tau2)
    else:
        raise ValueError(f"law={law!r} is not allowed (allowed: {', '.join(LAWS)})")
    return out
