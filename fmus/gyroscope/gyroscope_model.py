"""Chaotic symmetric gyroscope with linear-plus-cubic damping (paper section 2, eqs 1-2).

Pure functions, standard library ``math`` only (this module runs inside the FMU in any
host Python). SI units, angles in radians. The model::

    theta'' = -g(theta) - c1 theta' - c2 theta'^3 + f sin(omega t) sin(theta)
    g(theta) = alpha1_sq (1 - cos theta)^2 / sin^3 theta - beta1 sin theta

The printed ratio ``(1 - cos x)^2 / sin^3 x`` is a 0/0 cancellation near x = 0 and loses
accuracy there (and breaks adaptive integrators over long runs). It is evaluated through
the exact identity (half-angle formulas 1 - cos x = 2 sin^2(x/2), sin x =
2 sin(x/2) cos(x/2))::

    (1 - cos x)^2 / sin^3 x = 1/2 tan(x/2) sec^2(x/2)

which is well conditioned on the whole domain (-pi, pi). The force is singular only at
x = +-pi, where the potential ``alpha1_sq/2 tan^2(theta/2) + beta1 cos(theta)`` is
infinite: a hard wall, the motion stays inside (-pi, pi).

``DEFAULTS`` is the single source of every default value (the FMU's start values).
"""

from __future__ import annotations

import math
from collections import namedtuple

#: the allowed values of each String parameter of the FMU: none (the master reads this
#: without importing the slave: :func:`orchestrator.system.builtin.builtin_choices`)
CHOICES: dict[str, tuple[str, ...]] = {}

#: Default values: the paper's (section 2) physical parameters and initial state, and the
#: integrator settings. Units: alpha1_sq, beta1, f [rad/s2]; c1 [1/s]; c2 [s/rad2];
#: omega [rad/s]; theta_start [rad]; theta_dot_start [rad/s]; tolerance [1]; wall_margin [rad].
DEFAULTS = {
    "alpha1_sq": 100.0,
    "beta1": 1.0,
    "c1": 0.5,
    "c2": 0.05,
    "f": 35.5,
    "omega": 2.0,
    "theta_start": 1.0,
    "theta_dot_start": -1.0,
    "tolerance": 1e-10,
    "wall_margin": 1e-3,
}

#: The physical parameters in the order the functions below unpack them.
Params = namedtuple("Params", "alpha1_sq beta1 c1 c2 f omega")

#: Smallest inner step [s] the integrator may take before it declares the step impossible.
MIN_SUBSTEP = 1e-13
#: Largest number of inner steps in one call of :func:`advance`.
MAX_SUBSTEPS = 200_000


class WallError(ArithmeticError):
    """The motion reached the wall at +-pi (or the state became non-finite)."""


def params(**overrides) -> Params:
    """The physical parameters: ``DEFAULTS`` with ``overrides``.

    Parameters
    ----------
    **overrides : float
        Values of fields of :class:`Params` (same names and units as ``DEFAULTS``).

    Returns
    -------
    Params

    Raises
    ------
    TypeError
        Naming the overrides that are not fields of :class:`Params`.
    """
    values = {k: float(overrides.pop(k, DEFAULTS[k])) for k in Params._fields}
    if overrides:
        raise TypeError(f"unknown gyroscope parameters: {sorted(overrides)}")
    return Params(**values)


def force(theta: float, alpha1_sq: float, beta1: float) -> float:
    """Nonlinear restoring force g(theta) of eq 1 (docs/derivations.md section 1).

    Parameters
    ----------
    theta : float
        Angle [rad], in (-pi, pi).
    alpha1_sq, beta1 : float
        Coefficients [rad/s2].

    Returns
    -------
    float
        g(theta) [rad/s2].

    Notes
    -----
    Identity used: (1 - cos x)^2 / sin^3 x = 1/2 tan(x/2) sec^2(x/2) (exact, and well
    conditioned on (-pi, pi) unlike the printed ratio, which cancels 0/0 at x = 0).
    """
    half = 0.5 * theta
    c = math.cos(half)
    return alpha1_sq * 0.5 * math.tan(half) / (c * c) - beta1 * math.sin(theta)


def force_derivative(theta: float, alpha1_sq: float, beta1: float) -> float:
    """dg/dtheta, from d/dx [1/2 tan(x/2) sec^2(x/2)] = 1/4 sec^2(x/2) (1 + 3 tan^2(x/2)).

    Parameters
    ----------
    theta : float
        Angle [rad], in (-pi, pi).
    alpha1_sq, beta1 : float
        Coefficients [rad/s2].

    Returns
    -------
    float
        g'(theta) [rad/s2 per rad].
    """
    half = 0.5 * theta
    c = math.cos(half)
    tn = math.tan(half)
    return alpha1_sq * 0.25 * (1.0 + 3.0 * tn * tn) / (c * c) - beta1 * math.cos(theta)


def force_second_derivative(theta: float, alpha1_sq: float, beta1: float) -> float:
    """d2g/dtheta2, from d/dx [1/4 sec^2(x/2) (1 + 3 tan^2(x/2))]
    = 1/2 sec^2(x/2) tan(x/2) (2 + 3 tan^2(x/2)) (with T = tan(x/2), T' = sec^2(x/2)/2).

    Parameters
    ----------
    theta : float
        Angle [rad], in (-pi, pi).
    alpha1_sq, beta1 : float
        Coefficients [rad/s2].

    Returns
    -------
    float
        g''(theta) [rad/s2 per rad^2].
    """
    half = 0.5 * theta
    c = math.cos(half)
    tn = math.tan(half)
    return alpha1_sq * 0.5 * tn * (2.0 + 3.0 * tn * tn) / (c * c) + beta1 * math.sin(theta)


def acceleration(t: float, theta: float, theta_dot: float, p: Params) -> float:
    """theta'' of eq 2.

    Parameters
    ----------
    t : float
        Absolute time [s].
    theta : float
        Angle [rad], in (-pi, pi).
    theta_dot : float
        Angular velocity [rad/s].
    p : Params
        The physical parameters (:func:`params`).

    Returns
    -------
    float
        theta'' [rad/s2].
    """
    a2, b1, c1, c2, f, w = p
    return (-force(theta, a2, b1) - (c1 + c2 * theta_dot * theta_dot) * theta_dot
            + f * math.sin(w * t) * math.sin(theta))


def rhs(t: float, state, p: Params) -> tuple[float, float]:
    """First-order form of eq 2 (for scipy's ``solve_ivp``).

    Parameters
    ----------
    t : float
        Absolute time [s].
    state : sequence of float
        (theta [rad], theta_dot [rad/s]).
    p : Params
        The physical parameters (:func:`params`).

    Returns
    -------
    tuple of float
        (theta_dot [rad/s], theta_ddot [rad/s2]).
    """
    theta, theta_dot = state
    return theta_dot, acceleration(t, theta, theta_dot, p)


def jerk(t: float, theta: float, theta_dot: float, p: Params,
         theta_ddot: float | None = None) -> float:
    """theta''' along the flow (time derivative of eq 2 along a solution)::

        theta''' = -g'(theta) theta' - (c1 + 3 c2 theta'^2) theta''
                   + f omega cos(omega t) sin(theta) + f sin(omega t) cos(theta) theta'

    Parameters
    ----------
    t : float
        Absolute time [s].
    theta : float
        Angle [rad], in (-pi, pi).
    theta_dot : float
        Angular velocity [rad/s].
    p : Params
        The physical parameters (:func:`params`).
    theta_ddot : float, optional
        :func:`acceleration` at this point [rad/s2], if known (else computed).

    Returns
    -------
    float
        theta''' [rad/s3].
    """
    a2, b1, c1, c2, f, w = p
    if theta_ddot is None:
        theta_ddot = acceleration(t, theta, theta_dot, p)
    return (-force_derivative(theta, a2, b1) * theta_dot
            - (c1 + 3.0 * c2 * theta_dot * theta_dot) * theta_ddot
            + f * w * math.cos(w * t) * math.sin(theta)
            + f * math.sin(w * t) * math.cos(theta) * theta_dot)


def snap(t: float, theta: float, theta_dot: float, p: Params,
         theta_ddot: float | None = None, theta_dddot: float | None = None) -> float:
    """theta'''' along the flow (time derivative of :func:`jerk` along a solution)::

        theta'''' = -g''(theta) theta'^2 - g'(theta) theta''
                    - 6 c2 theta' theta''^2 - (c1 + 3 c2 theta'^2) theta'''
                    - f omega^2 sin(omega t) sin(theta)
                    + 2 f omega cos(omega t) cos(theta) theta'
                    + f sin(omega t) (cos(theta) theta'' - sin(theta) theta'^2)

    Parameters
    ----------
    t : float
        Absolute time [s].
    theta : float
        Angle [rad], in (-pi, pi).
    theta_dot : float
        Angular velocity [rad/s].
    p : Params
        The physical parameters (:func:`params`).
    theta_ddot, theta_dddot : float, optional
        :func:`acceleration` [rad/s2] and :func:`jerk` [rad/s3] at this point, if known
        (else computed).

    Returns
    -------
    float
        theta'''' [rad/s4].
    """
    a2, b1, c1, c2, f, w = p
    if theta_ddot is None:
        theta_ddot = acceleration(t, theta, theta_dot, p)
    if theta_dddot is None:
        theta_dddot = jerk(t, theta, theta_dot, p, theta_ddot)
    sn, cs = math.sin(theta), math.cos(theta)
    swt, cwt = math.sin(w * t), math.cos(w * t)
    return (-force_second_derivative(theta, a2, b1) * theta_dot * theta_dot
            - force_derivative(theta, a2, b1) * theta_ddot
            - 6.0 * c2 * theta_dot * theta_ddot * theta_ddot
            - (c1 + 3.0 * c2 * theta_dot * theta_dot) * theta_dddot
            - f * w * w * swt * sn
            + 2.0 * f * w * cwt * cs * theta_dot
            + f * swt * (cs * theta_ddot - sn * theta_dot * theta_dot))


def outputs(t: float, theta: float, theta_dot: float, p: Params) -> tuple[float, float, float,
                                                                          float]:
    """The gyroscope's outputs, the last two analytic along the flow.

    Parameters
    ----------
    t : float
        Absolute time [s].
    theta : float
        Angle [rad], in (-pi, pi).
    theta_dot : float
        Angular velocity [rad/s].
    p : Params
        The physical parameters (:func:`params`).

    Returns
    -------
    tuple of float
        (theta [rad], theta_dot [rad/s], theta_ddot [rad/s2], theta_dddot [rad/s3]).
    """
    theta_ddot = acceleration(t, theta, theta_dot, p)
    return theta, theta_dot, theta_ddot, jerk(t, theta, theta_dot, p, theta_ddot)


def check_state(t: float, theta: float, theta_dot: float, wall_margin: float) -> None:
    """Check that the state is finite and away from the wall at +-pi.

    Parameters
    ----------
    t : float
        Absolute time [s].
    theta : float
        Angle [rad], in (-pi, pi).
    theta_dot : float
        Angular velocity [rad/s].
    wall_margin : float
        Distance to the wall that counts as reaching it [rad].

    Raises
    ------
    WallError
        Unless the state is finite and |theta| < pi - wall_margin (the message gives t).
    """
    if not (math.isfinite(theta) and math.isfinite(theta_dot)):
        raise WallError(f"non-finite state theta={theta!r} rad, theta_dot={theta_dot!r} rad/s "
                        f"at t={t:.9g} s")
    if abs(theta) >= math.pi - wall_margin:
        raise WallError(f"theta={theta:.12g} rad reached the wall: |theta| >= pi - wall_margin "
                        f"= {math.pi - wall_margin:.12g} rad (theta_dot={theta_dot:.6g} rad/s) "
                        f"at t={t:.9g} s; the force g(theta) is singular at +-pi")


# Dormand-Prince 5(4) tableau (Dormand & Prince 1980; the pair used by ode45 / RK45).
_C2, _C3, _C4, _C5 = 1 / 5, 3 / 10, 4 / 5, 8 / 9
_A21 = 1 / 5
_A31, _A32 = 3 / 40, 9 / 40
_A41, _A42, _A43 = 44 / 45, -56 / 15, 32 / 9
_A51, _A52, _A53, _A54 = 19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729
_A61, _A62, _A63, _A64, _A65 = 9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656
_B1, _B3, _B4, _B5, _B6 = 35 / 384, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84
# error weights: 5th-order minus embedded 4th-order weights
_E1, _E3, _E4, _E5, _E6, _E7 = (71 / 57600, -71 / 16695, 71 / 1920, -17253 / 339200,
                                22 / 525, -1 / 40)


def _trial_step(t, x, xd, k1x, k1v, dt, p, tolerance):
    """One Dormand-Prince 5(4) trial step of dt [s] from (x [rad], xd [rad/s]) at t [s]
    with the first stage (k1x, k1v) known: the 5th-order solution (xn, vn), the FSAL
    stage (k7x, k7v) at it, and the error norm err [1] (accept for err <= 1; inf, and no
    stage 7, when a stage jumped over the wall at +-pi)."""
    # stages 2..6, the 5th-order solution, and the FSAL stage 7 at the new point
    x2 = x + dt * _A21 * k1x
    v2 = xd + dt * _A21 * k1v
    k2x, k2v = v2, acceleration(t + _C2 * dt, x2, v2, p)
    x3 = x + dt * (_A31 * k1x + _A32 * k2x)
    v3 = xd + dt * (_A31 * k1v + _A32 * k2v)
    k3x, k3v = v3, acceleration(t + _C3 * dt, x3, v3, p)
    x4 = x + dt * (_A41 * k1x + _A42 * k2x + _A43 * k3x)
    v4 = xd + dt * (_A41 * k1v + _A42 * k2v + _A43 * k3v)
    k4x, k4v = v4, acceleration(t + _C4 * dt, x4, v4, p)
    x5 = x + dt * (_A51 * k1x + _A52 * k2x + _A53 * k3x + _A54 * k4x)
    v5 = xd + dt * (_A51 * k1v + _A52 * k2v + _A53 * k3v + _A54 * k4v)
    k5x, k5v = v5, acceleration(t + _C5 * dt, x5, v5, p)
    x6 = x + dt * (_A61 * k1x + _A62 * k2x + _A63 * k3x + _A64 * k4x + _A65 * k5x)
    v6 = xd + dt * (_A61 * k1v + _A62 * k2v + _A63 * k3v + _A64 * k4v + _A65 * k5v)
    k6x, k6v = v6, acceleration(t + dt, x6, v6, p)
    xn = x + dt * (_B1 * k1x + _B3 * k3x + _B4 * k4x + _B5 * k5x + _B6 * k6x)
    vn = xd + dt * (_B1 * k1v + _B3 * k3v + _B4 * k4v + _B5 * k5v + _B6 * k6v)
    if max(abs(x2), abs(x3), abs(x4), abs(x5), abs(x6), abs(xn)) < math.pi:
        k7x, k7v = vn, acceleration(t + dt, xn, vn, p)
        ex = dt * (_E1 * k1x + _E3 * k3x + _E4 * k4x + _E5 * k5x + _E6 * k6x + _E7 * k7x)
        ev = dt * (_E1 * k1v + _E3 * k3v + _E4 * k4v + _E5 * k5v + _E6 * k6v + _E7 * k7v)
        err = max(abs(ex) / (tolerance * (1.0 + max(abs(x), abs(xn)))),
                  abs(ev) / (tolerance * (1.0 + max(abs(xd), abs(vn)))))
        return xn, vn, k7x, k7v, err
    return xn, vn, None, None, math.inf  # a stage jumped over the wall: far too long


def advance(t: float, theta: float, theta_dot: float, h: float, p: Params,
            tolerance: float = DEFAULTS["tolerance"],
            wall_margin: float = DEFAULTS["wall_margin"],
            h_try: float | None = None, a_start: float | None = None,
            a_end: list | None = None) -> tuple[float, float, float]:
    """Integrate eq 2 from absolute time t [s] to t + h [s] (one communication step).

    Parameters
    ----------
    t, theta, theta_dot : float
        Start time [s], angle [rad], angular velocity [rad/s].
    h : float
        Communication step [s]; 0 returns the state unchanged.
    p : Params
        The physical parameters.
    tolerance : float, optional
        Relative and absolute tolerance [1] of the local error (see below).
    wall_margin : float, optional
        Distance to +-pi that counts as reaching the wall [rad].
    h_try : float, optional
        First inner step to try [s] (None: h).
    a_start : float, optional
        ``acceleration(t, theta, theta_dot, p)`` [rad/s2] if the caller knows it (the
        outputs of the previous step, when it ended at t exactly); else computed.
    a_end : list, optional
        If given, receives ``acceleration(t + h, theta(t + h), theta_dot(t + h), p)``
        [rad/s2] when the last inner stage was evaluated at exactly t + h (else nothing):
        see :func:`step_outputs`.

    Returns
    -------
    theta, theta_dot, h_next : float
        The state at t + h [rad, rad/s] and the inner step to try next time [s].

    Raises
    ------
    WallError
        See below.
    ValueError
        For h < 0.

    Notes
    -----
    Adaptive Dormand-Prince 5(4) with local extrapolation and per-step error control:
    a step is accepted when, for both components, |local error estimate| <= tolerance *
    (1 + max(|y_old|, |y_new|)) (tolerance [1] is both the relative and the absolute
    tolerance, the latter in rad and rad/s). The last inner step is shortened to end
    exactly at t + h.

    :class:`WallError` is raised when |theta| reaches pi - wall_margin [rad] at an accepted
    inner step, the state is non-finite, the inner step underflows :data:`MIN_SUBSTEP` or
    more than :data:`MAX_SUBSTEPS` inner steps are needed.
    """
    if h <= 0.0:
        if h == 0.0:
            return theta, theta_dot, h_try if h_try else 0.0
        raise ValueError(f"negative communication step h={h!r} s")
    return _integrate(t, theta, theta_dot, h, p, tolerance, wall_margin, h_try, a_start,
                      a_end)


def _integrate(t, theta, theta_dot, h, p, tolerance, wall_margin, h_try, a_start, a_end):
    """:func:`advance`'s adaptive Dormand-Prince loop, for h > 0 (see there)."""
    wall = math.pi - wall_margin
    t_end = t + h
    dt_prop = h if not h_try or h_try <= 0.0 else h_try
    x, xd = theta, theta_dot
    k1x, k1v = xd, acceleration(t, x, xd, p) if a_start is None else a_start
    n = 0
    while True:
        n += 1
        if n > MAX_SUBSTEPS:
            raise WallError(f"more than {MAX_SUBSTEPS} inner steps in one communication step "
                            f"at t={t:.9g} s (theta={x:.12g} rad, theta_dot={xd:.6g} rad/s)")
        remaining = t_end - t
        last = t + 1.01 * dt_prop >= t_end
        dt = remaining if last else dt_prop
        xn, vn, k7x, k7v, err = _trial_step(t, x, xd, k1x, k1v, dt, p, tolerance)
        if err <= 1.0:  # accept (a NaN error compares False: rejected)
            t_old, t = t, t_end if last else t + dt
            x, xd = xn, vn
            k1x, k1v = k7x, k7v
            if abs(x) >= wall or not math.isfinite(xd):
                check_state(t, x, xd, wall_margin)
            dt_next = dt * (5.0 if err == 0.0 else min(5.0, 0.9 * err ** -0.2))
            if last:  # a step shortened to hit t_end says nothing against dt_prop
                if a_end is not None and t_old + dt == t_end:  # stage 7 was at t_end
                    a_end.append(k1v)
                return x, xd, max(dt_next, dt_prop) if dt < dt_prop else dt_next
            dt_prop = dt_next
        else:
            dt_prop = dt * (max(0.1, 0.9 * err ** -0.2) if math.isfinite(err) else 0.1)
            if dt_prop < MIN_SUBSTEP:
                raise WallError(f"step size underflow ({dt_prop:.3g} s) at t={t:.9g} s with "
                                f"theta={x:.12g} rad, theta_dot={xd:.6g} rad/s: the motion "
                                f"cannot be resolved (approaching the wall at +-pi?)")


def step_outputs(t: float, theta: float, theta_dot: float, h: float, p: Params,
                 tolerance: float, wall_margin: float, h_try: float | None,
                 a_start: float | None = None):
    """:func:`advance` then :func:`outputs` at t + h, with the stage evaluations of eq 2
    that they share done once (the same values, bit for bit).

    Parameters
    ----------
    t, theta, theta_dot, h, p, tolerance, wall_margin, h_try
        As for :func:`advance`.
    a_start : float, optional
        ``acceleration(t, theta, theta_dot, p)`` [rad/s2], if known: the outputs' theta''
        of a previous step that ended at t exactly.

    Returns
    -------
    theta, theta_dot, h_next : float
        As :func:`advance` returns them.
    outputs : tuple of float
        :func:`outputs` at t + h.

    Raises
    ------
    WallError, ValueError
        As :func:`advance`.
    """
    a_end = []
    x, xd, h_next = advance(t, theta, theta_dot, h, p, tolerance, wall_margin, h_try,
                            a_start, a_end)
    t1 = t + h
    a = a_end[0] if a_end else acceleration(t1, x, xd, p)
    return x, xd, h_next, (x, xd, a, jerk(t1, x, xd, p, a))
