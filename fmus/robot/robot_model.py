"""Unicycle robot plant: kinematic model (paper eq 3) and dynamic model (eq 3 + eq 9).

Plain functions, standard library ``math`` only (this module runs inside the FMU in any
host Python). SI units: m, s, rad, kg, N.m. Angles are continuous (never wrapped).

Co-simulation step with zero-order-hold inputs over ``[t, t + h]``:

- kinematic: v, omega constant over the step -> the motion is a circular arc (a straight
  line for omega = 0) and is integrated exactly (:func:`arc_step`);
- dynamic: tau1, tau2 constant -> v' and omega' constant (eq 9), so v and omega are linear
  in time and theta quadratic; x and y are the integrals of v cos(theta), v sin(theta),
  evaluated with composite 8-point Gauss-Legendre quadrature (:func:`torque_step`).

Errors: bad parameters raise ``ValueError`` (naming the variable); leaving the model's
domain during a step (non-finite input or state, m <= 0, h <= 0) raises
``ArithmeticError`` with a message; the slave turns it into a ``DomainError``.
"""

from __future__ import annotations

import math

#: The single source of default values (paper section 8.3 for m, I, b, r).
DEFAULTS = {
    "model": "kinematic",
    "m": 10.0,  # kg, true mass of the robot (the uncertain parameter)
    "I": 1.25,  # kg m^2, moment of inertia about the vertical axis
    "b": 1.0,  # m, distance between the two driven wheels
    "r": 0.1,  # m, radius of the driven wheels
    "x_start": 0.0,  # m
    "y_start": 0.0,  # m
    "theta_start": 0.0,  # rad
    "v_start": 0.0,  # m/s
    "omega_start": 0.0,  # rad/s
    "v_cmd": 0.0,  # m/s, kinematic input until the master sets it
    "omega_cmd": 0.0,  # rad/s, kinematic input until the master sets it
    "tau1": 0.0,  # N.m, dynamic input until the master sets it
    "tau2": 0.0,  # N.m, dynamic input until the master sets it
}

#: Allowed values of the String parameter ``model``.
MODELS = ("kinematic", "dynamic")
#: the allowed values of each String parameter of the FMU: its slave declares them from
#: here (``choice``), and the master reads them without importing the slave
#: (:func:`orchestrator.system.builtin.builtin_choices`)
CHOICES = {"model": MODELS}

#: 8-point Gauss-Legendre rule on [-1, 1]: positive nodes and their weights (the rule is
#: symmetric). Exact for polynomials of degree <= 15.
_GL_NODES = (0.18343464249564978, 0.525532409916329, 0.7966664774136267, 0.9602898564975362)
_GL_WEIGHTS = (0.36268378337836166, 0.3137066458778869, 0.22238103445337443,
               0.10122853629037706)

#: Largest heading "phase" h_sub * max(|omega|, sqrt(|omega'|)) [rad] of one quadrature
#: sub-interval. At 0.5 rad the 8-point rule's truncation error is ~1e-28 relative.
PHASE_PER_SUBSTEP = 0.5
#: More sub-intervals than this in one step means the motion is far outside any sensible
#: communication step (tens of thousands of radians per step): refused.
MAX_SUBSTEPS = 100_000


def sinc(z):
    """sin(z)/z, well conditioned at and near z = 0 (Taylor series there).

    Parameters
    ----------
    z : float
        Angle [rad].

    Returns
    -------
    float
        sin(z)/z [1]; 1 - z^2/6 for |z| < 1e-4 (the next term is below double rounding).
    """
    if abs(z) < 1e-4:
        return 1.0 - z * z / 6.0  # next term z^4/120 < 1e-18: below double rounding
    return math.sin(z) / z


def check_parameters(m, I, b, r):
    """Check the robot's physical parameters.

    Parameters
    ----------
    m : float
        Mass [kg].
    I : float
        Moment of inertia about the vertical axis [kg m^2].
    b : float
        Distance between the driven wheels [m].
    r : float
        Radius of the driven wheels [m].

    Raises
    ------
    ValueError
        Naming the first parameter that is not finite and > 0, with its value and unit.
    """
    for name, value, unit in (("m", m, "kg"), ("I", I, "kg.m2"), ("b", b, "m"), ("r", r, "m")):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"parameter {name}={value!r} {unit} is not allowed "
                             f"(must be finite and > 0)")


def check_finite(**values):
    """Check that values are finite.

    Parameters
    ----------
    **values : float
        Name -> value (any unit).

    Raises
    ------
    ArithmeticError
        Naming every value that is NaN or +-inf.
    """
    bad = {k: v for k, v in values.items() if not math.isfinite(v)}
    if bad:
        raise ArithmeticError("non-finite value(s): "
                              + ", ".join(f"{k}={v!r}" for k, v in bad.items()))


def accelerations(tau1, tau2, m, I, b, r):
    """Eq 9: the accelerations the wheel torques give.

    Parameters
    ----------
    tau1, tau2 : float
        Torques of the two driven wheels [N.m].
    m : float
        Mass [kg].
    I : float
        Moment of inertia about the vertical axis [kg m^2].
    b : float
        Distance between the driven wheels [m].
    r : float
        Radius of the driven wheels [m].

    Returns
    -------
    v_dot : float
        ``(tau1 + tau2) / (m r)`` [m/s^2].
    omega_dot : float
        ``b (tau1 - tau2) / (2 I r)`` [rad/s^2].
    """
    return (tau1 + tau2) / (m * r), b * (tau1 - tau2) / (2.0 * I * r)


def arc_step(x, y, theta, v, omega, h):
    """Exact motion over one step with v and omega held (eq 3).

    Parameters
    ----------
    x, y : float
        Position [m].
    theta : float
        Heading [rad] (continuous, never wrapped).
    v : float
        Forward velocity [m/s].
    omega : float
        Turn rate [rad/s].
    h : float
        Step [s].

    Returns
    -------
    x1, y1, theta1 : float
        The pose after the step [m, m, rad].
    dx, dy : float
        The displacement [m].

    Notes
    -----
    Integrating eq 3 with constant v, omega gives the circular arc
    dx = v/omega (sin(theta + omega h) - sin theta), written in the midpoint-angle form
    dx = v h sinc(omega h / 2) cos(theta + omega h / 2) (same for dy with sin), which has no
    cancellation as omega h -> 0 and is the straight line v h (cos, sin)(theta) at omega = 0.
    """
    half = 0.5 * omega * h
    chord = v * h * sinc(half)
    mid = theta + half
    dx = chord * math.cos(mid)
    dy = chord * math.sin(mid)
    return x + dx, y + dy, theta + omega * h, dx, dy


def substeps(omega0, omega1, omega_dot, h):
    """Number of quadrature sub-intervals for a dynamic step.

    Parameters
    ----------
    omega0, omega1 : float
        Turn rate at the start and the end of the step [rad/s] (linear in between).
    omega_dot : float
        Its slope [rad/s^2].
    h : float
        Step [s].

    Returns
    -------
    int
        The smallest n >= 1 with ``h / n * max(|omega0|, |omega1|, sqrt(|omega_dot|))``
        <= :data:`PHASE_PER_SUBSTEP` [rad].

    Raises
    ------
    ArithmeticError
        If more than :data:`MAX_SUBSTEPS` sub-intervals would be needed.
    """
    rate = max(abs(omega0), abs(omega1), math.sqrt(abs(omega_dot)))
    n = math.ceil(h * rate / PHASE_PER_SUBSTEP)
    if n > MAX_SUBSTEPS:
        raise ArithmeticError(f"the heading turns by ~{h * rate:.3g} rad within one step of "
                              f"{h!r} s; refusing to integrate (reduce the step or the torques)")
    return max(1, n)


def torque_step(x, y, theta, v, omega, v_dot, omega_dot, h):
    """Motion over one step with the accelerations held (eq 9 with held torques).

    Parameters
    ----------
    x, y : float
        Position [m].
    theta : float
        Heading [rad] (continuous, never wrapped).
    v : float
        Forward velocity at the start [m/s].
    omega : float
        Turn rate at the start [rad/s].
    v_dot : float
        Held forward acceleration [m/s^2].
    omega_dot : float
        Held angular acceleration [rad/s^2].
    h : float
        Step [s].

    Returns
    -------
    x1, y1, theta1 : float
        The pose after the step [m, m, rad].
    v1, omega1 : float
        The velocities after the step [m/s, rad/s].
    dx, dy : float
        The displacement [m].

    Raises
    ------
    ArithmeticError
        As :func:`substeps`.

    Notes
    -----
    v, omega and theta are integrated exactly (linear, linear, quadratic in time);
    dx = int_0^h v(s) cos(theta(s)) ds and dy (with sin) by composite 8-point
    Gauss-Legendre quadrature on :func:`substeps` equal sub-intervals.
    """
    n = substeps(omega, omega + omega_dot * h, omega_dot, h)
    hs = h / n
    half = 0.5 * hs
    dx = dy = 0.0
    for k in range(n):
        centre = (k + 0.5) * hs
        sx = sy = 0.0
        for node, weight in zip(_GL_NODES, _GL_WEIGHTS, strict=True):
            for s in (centre - half * node, centre + half * node):
                vs = v + v_dot * s
                ths = theta + s * (omega + 0.5 * omega_dot * s)
                sx += weight * vs * math.cos(ths)
                sy += weight * vs * math.sin(ths)
        dx += half * sx
        dy += half * sy
    theta1 = theta + h * (omega + 0.5 * omega_dot * h)
    return x + dx, y + dy, theta1, v + v_dot * h, omega + omega_dot * h, dx, dy


def constraint_residual(dx, dy, theta0, theta1, h, v_mid=0.0, omega_mid=0.0, v_dot=0.0,
                        omega_dot=0.0):
    """Measured no-slip residual of one step (docs/derivations.md section 2, erratum eq 4).

    Parameters
    ----------
    dx, dy : float
        Displacement over the step [m].
    theta0, theta1 : float
        Heading at the start and the end of the step [rad].
    h : float
        Step [s].
    v_mid, omega_mid : float, optional
        Mid-step velocities [m/s, rad/s] (dynamic model; 0 for a kinematic step).
    v_dot, omega_dot : float, optional
        Held accelerations [m/s^2, rad/s^2] (dynamic model; 0 for a kinematic step).

    Returns
    -------
    float
        The residual [m/s]: 0 up to rounding for the exact rolling motion.

    Notes
    -----
    Erratum, eq 4: the no-slip constraint is x' sin(theta) - y' cos(theta) = 0 (the
    printed '+' is wrong). Its step form used here is the mean sideways velocity of the
    step's chord relative to the mid heading theta_m = (theta0 + theta1)/2,
    ``(dx sin(theta_m) - dy cos(theta_m)) / h``, which is exactly 0 for every rolling
    motion along a circular arc or a line (constant curvature: all kinematic steps). With
    held torques (dynamic model) the curvature changes within the step and the exact
    rolling motion's chord leaves theta_m by the clothoid term (series derived with sympy)
    ``c = D h^2 (1/12 - (h omega_mid)^2/480 + h^4 (omega_mid^4 - 8 omega_dot^2)/53760)``,
    ``D = omega_dot v_mid - v_dot omega_mid``, where v_mid, omega_mid [m/s, rad/s] are the
    mid-step velocities and v_dot, omega_dot [m/s^2, rad/s^2] the held accelerations.
    c is subtracted, so the residual of the exact motion is the series remainder
    ``D h^8 omega_mid^2 (24 omega_dot^2 - omega_mid^4) / 11612160`` + O(h^10)
    (below 1e-15 m/s for h <= 1e-2 s and moderate rates), and what remains measures the
    integration error (an Euler position update gives ~ v omega h / 2).
    """
    theta_m = 0.5 * (theta0 + theta1)
    # Erratum, eq 4: x' sin(theta) - y' cos(theta) (the paper prints '+'), in step form
    chord = (dx * math.sin(theta_m) - dy * math.cos(theta_m)) / h
    h2 = h * h
    w2 = omega_mid * omega_mid
    series = 1.0 / 12.0 - h2 * w2 / 480.0 + h2 * h2 * (w2 * w2 - 8.0 * omega_dot**2) / 53760.0
    clothoid = (omega_dot * v_mid - v_dot * omega_mid) * h2 * series
    return chord - clothoid


def step(model, x, y, theta, v, omega, u1, u2, h, m, I, b, r):
    """One co-simulation step of the robot with held inputs.

    Parameters
    ----------
    model : str
        "kinematic" (u1, u2 are the velocities applied over the step; the incoming v,
        omega are unused) or "dynamic" (u1, u2 are wheel torques, eq 9).
    x, y : float
        Position [m].
    theta : float
        Heading [rad] (continuous, never wrapped).
    v : float
        Forward velocity [m/s] (state of the dynamic model).
    omega : float
        Turn rate [rad/s] (state of the dynamic model).
    u1, u2 : float
        kinematic: v_cmd [m/s], omega_cmd [rad/s]; dynamic: tau1, tau2 [N.m].
    h : float
        Communication step [s].
    m : float
        Mass [kg].
    I : float
        Moment of inertia about the vertical axis [kg m^2].
    b : float
        Distance between the driven wheels [m].
    r : float
        Radius of the driven wheels [m].

    Returns
    -------
    x1, y1, theta1 : float
        The pose after the step [m, m, rad].
    v1, omega1 : float
        The velocities after the step [m/s, rad/s].
    constraint_residual : float
        The step's no-slip residual [m/s] (:func:`constraint_residual`).

    Raises
    ------
    ArithmeticError
        When an input or the state is not finite, h <= 0, or m <= 0.
    ValueError
        If ``model`` is not one of :data:`MODELS`.
    """
    if not (math.isfinite(h) and h > 0.0):
        raise ArithmeticError(f"communication step h={h!r} s must be finite and > 0")
    if not (math.isfinite(m) and m > 0.0):
        raise ArithmeticError(f"mass m={m!r} kg must be finite and > 0")
    if model == "kinematic":
        check_finite(v_cmd=u1, omega_cmd=u2, x=x, y=y, theta=theta)
        x1, y1, th1, dx, dy = arc_step(x, y, theta, u1, u2, h)
        v1, w1 = u1, u2
        res = constraint_residual(dx, dy, theta, th1, h)
    elif model == "dynamic":
        check_finite(tau1=u1, tau2=u2, x=x, y=y, theta=theta, v=v, omega=omega)
        v_dot, w_dot = accelerations(u1, u2, m, I, b, r)
        check_finite(v_dot=v_dot, omega_dot=w_dot)
        x1, y1, th1, v1, w1, dx, dy = torque_step(x, y, theta, v, omega, v_dot, w_dot, h)
        res = constraint_residual(dx, dy, theta, th1, h, v + 0.5 * v_dot * h,
                                  omega + 0.5 * w_dot * h, v_dot, w_dot)
    else:
        raise ValueError(f"model={model!r} is not allowed (allowed: {', '.join(MODELS)})")
    check_finite(x=x1, y=y1, theta=th1, v=v1, omega=w1, constraint_residual=res)
    return x1, y1, th1, v1, w1, res
