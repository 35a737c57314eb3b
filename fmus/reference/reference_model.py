"""Reference trajectory generator: an analytic planar curve and the unicycle reference
it defines (paper section 3, eqs 5-6; docs/derivations.md section 2).

Standard library only (``math``): this module runs inside the FMU in any host Python.

Every shape is first written in a *local* frame (X(tau), Y(tau)) with the shifted time
``tau = t - t_offset`` [s], then rotated by ``rotation`` [rad] about the origin and
translated to the centre ``(x_c, y_c)`` [m]::

    x_r = x_c + cos(rotation) X - sin(rotation) Y
    y_r = y_c + sin(rotation) X + cos(rotation) Y

Local curves (A = ``amplitude`` [m], w = ``frequency`` [rad/s], u = ``speed`` [m/s],
s = w tau [rad]):

    circle      X = A cos s,      Y = A sin s                (paper: (cos t, sin t))
    sine        X = u tau,        Y = A sin s                (paper: (t, sin t))
    sinc        X = u tau,        Y = A sin(s) / s, = A at s = 0  (paper: (t, sin t / t))
    lemniscate  X = A sin s,      Y = (A/2) sin 2s           (lemniscate of Gerono)
    line        X = u tau,        Y = 0                      (heading = rotation)

From the derivatives of (x_r, y_r) up to the third (eq 6 and its time derivative)::

    v_r         = sqrt(x'^2 + y'^2)
    omega_r     = (x' y'' - y' x'') / (x'^2 + y'^2)
    v_r_dot     = (x' x'' + y' y'') / v_r
    omega_r_dot = ((x' y''' - y' x''') - 2 omega_r (x' x'' + y' y'')) / (x'^2 + y'^2)
    theta_r     = atan2(y', x'), continuous in time (closed forms per shape, below)

No erratum of derivations.md concerns this component (eqs 5 and 6 are right as printed).

Domain: ``amplitude``, ``frequency`` and ``speed`` must be > 0; then every shape has
v_r > 0 for all t (circle: v_r = A w; sine, sinc, line: x-speed u > 0 in the local frame;
lemniscate: X' = Y' = 0 would need cos s = 0 and cos 2s = 0 together, impossible), so
omega_r and theta_r are always defined. Should v_r^2 still be 0 in floating point
(underflow, e.g. A w ~ 1e-170), or any result be non-finite (overflow), a
:class:`ReferenceDomainError` is raised instead of returning NaN or inf.
"""

from __future__ import annotations

import math

#: allowed values of ``shape``
SHAPES = ("circle", "sine", "sinc", "lemniscate", "line")
#: the allowed values of each String parameter of the FMU: its slave declares them from
#: here (``choice``), and the master reads them without importing the slave
#: (:func:`orchestrator.system.builtin.builtin_choices`)
CHOICES = {"shape": SHAPES}

#: the single source of the default parameter values (the paper's curves: A = 1 m,
#: w = 1 rad/s, u = 1 m/s, centred at the origin, not rotated, not shifted in time)
DEFAULTS = {
    "shape": "circle",
    "amplitude": 1.0,  # m
    "frequency": 1.0,  # rad/s
    "speed": 1.0,  # m/s
    "x_c": 0.0,  # m
    "y_c": 0.0,  # m
    "rotation": 0.0,  # rad
    "t_offset": 0.0,  # s
}

#: names of the values :func:`reference` returns (the FMU's Real outputs are a subset)
OUTPUTS = (
    "x_r", "y_r", "theta_r", "v_r", "omega_r", "v_r_dot", "omega_r_dot",
    "x_r_dot", "y_r_dot", "x_r_ddot", "y_r_ddot", "x_r_dddot", "y_r_dddot",
)

#: |z| below which sin(z)/z and its derivatives are summed from their Taylor series
SINC_SERIES_BELOW = 1.0
#: number of series terms (k = 0 .. 12); the first neglected term is < 1e-21 for |z| < 1
_SINC_TERMS = 13


class ReferenceDomainError(ArithmeticError):
    """The reference is undefined (v_r = 0 in floating point) or not finite."""


def _unknown_shape(shape):
    return ValueError(f"shape={shape!r} is unknown (allowed: {', '.join(SHAPES)})")


def check_parameters(shape, amplitude, frequency, speed):
    """Check the curve's parameters.

    Parameters
    ----------
    shape : str
        One of :data:`SHAPES`.
    amplitude : float
        A [m], > 0.
    frequency : float
        w [rad/s], > 0.
    speed : float
        u [m/s], > 0 (the shapes that advance along x).

    Raises
    ------
    ValueError
        Naming the unknown shape (and the allowed ones) or the first parameter that is
        not finite and > 0.
    """
    if shape not in SHAPES:
        raise _unknown_shape(shape)
    for name, value in (("amplitude", amplitude), ("frequency", frequency), ("speed", speed)):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{name}={value!r} is not allowed (must be finite and > 0)")


def _sinc_coefficients(n):
    """Taylor coefficients of the n-th derivative of sin(z)/z, lowest power first.

    sin(z)/z = sum_k (-1)^k z^(2k) / (2k+1)!, so its n-th derivative is
    sum_{2k >= n} (-1)^k (2k)! / ((2k-n)! (2k+1)!) z^(2k-n) (exact rationals, rounded
    once)."""
    return tuple(
        (-1) ** k * math.factorial(2 * k) // math.factorial(2 * k - n)
        / math.factorial(2 * k + 1)
        for k in range((n + 1) // 2, _SINC_TERMS)
    )


_SINC_COEFFICIENTS = tuple(_sinc_coefficients(n) for n in range(4))


def _sinc_series(z, n):
    """n-th derivative (n = 0..3) of sin(z)/z at z [rad] from its Taylor series
    [1/rad^n], summed from the smallest term up (Horner in z^2)."""
    z2 = z * z
    total = 0.0
    for coeff in reversed(_SINC_COEFFICIENTS[n]):
        total = total * z2 + coeff
    # the lowest power is z^(2k0 - n), k0 = ceil(n/2): odd n leaves one factor z
    return total * z if n % 2 else total


def sinc_derivatives(z):
    """f(z) = sin(z)/z (f(0) = 1) and its first three derivatives.

    Parameters
    ----------
    z : float
        Argument [rad].

    Returns
    -------
    tuple of float
        (f, f', f'', f''') at z, in 1, 1/rad, 1/rad^2, 1/rad^3.

    Notes
    -----
    Closed forms for |z| >= SINC_SERIES_BELOW::

        f   = sin z / z
        f'  = (z cos z - sin z) / z^2
        f'' = ((2 - z^2) sin z - 2 z cos z) / z^3
        f'''= ((3 z^2 - 6) sin z + (6 z - z^3) cos z) / z^4

    and the Taylor series below it, where the closed forms lose digits by cancellation
    (the error of f''' grows like 6 eps / |z|^3); both agree to ~1e-15 at the switch."""
    if abs(z) < SINC_SERIES_BELOW:
        return tuple(_sinc_series(z, n) for n in range(4))
    s, c = math.sin(z), math.cos(z)
    z2 = z * z
    return (
        s / z,
        (z * c - s) / z2,
        ((2.0 - z2) * s - 2.0 * z * c) / (z2 * z),
        ((3.0 * z2 - 6.0) * s + (6.0 * z - z2 * z) * c) / (z2 * z2),
    )


def local_curve(shape, tau, amplitude, frequency, speed):
    """The shape in its local frame (the formulas are in the module docstring).

    Parameters
    ----------
    shape : str
        One of :data:`SHAPES`.
    tau : float
        Shifted time t - t_offset [s].
    amplitude : float
        A [m], > 0.
    frequency : float
        w [rad/s], > 0.
    speed : float
        u [m/s], > 0 (the shapes that advance along x).

    Returns
    -------
    tuple of tuple of float
        ((X, X', X'', X'''), (Y, Y', Y'', Y''')) in m, m/s, m/s2, m/s3.

    Raises
    ------
    ValueError
        For an unknown shape.
    """
    A, w, u = amplitude, frequency, speed
    s = w * tau
    if shape == "circle":
        c, n = math.cos(s), math.sin(s)
        return ((A * c, -A * w * n, -A * w * w * c, A * w ** 3 * n),
                (A * n, A * w * c, -A * w * w * n, -A * w ** 3 * c))
    if shape == "sine":
        c, n = math.cos(s), math.sin(s)
        return ((u * tau, u, 0.0, 0.0),
                (A * n, A * w * c, -A * w * w * n, -A * w ** 3 * c))
    if shape == "sinc":
        f0, f1, f2, f3 = sinc_derivatives(s)
        return ((u * tau, u, 0.0, 0.0),
                (A * f0, A * w * f1, A * w * w * f2, A * w ** 3 * f3))
    if shape == "lemniscate":
        c, n = math.cos(s), math.sin(s)
        c2, n2 = math.cos(2.0 * s), math.sin(2.0 * s)
        return ((A * n, A * w * c, -A * w * w * n, -A * w ** 3 * c),
                (0.5 * A * n2, A * w * c2, -2.0 * A * w * w * n2, -4.0 * A * w ** 3 * c2))
    if shape == "line":
        return ((u * tau, u, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0))
    raise _unknown_shape(shape)


def local_heading(shape, tau, frequency, dX, dY):
    """Heading of the local curve, atan2(Y', X') made continuous in time.

    Parameters
    ----------
    shape : str
        One of :data:`SHAPES`.
    tau : float
        Shifted time [s].
    frequency : float
        w [rad/s].
    dX, dY : float
        X', Y' at ``tau`` [m/s].

    Returns
    -------
    float
        The heading [rad] (continuous; valid for amplitude, frequency, speed > 0).

    Raises
    ------
    ValueError
        For an unknown shape.

    Notes
    -----
    A closed form per shape:

    - circle: the velocity is A w (-sin s, cos s), so the heading is s + pi/2 exactly
      (grows without bound, one turn per period);
    - sine, sinc, line: X' = u > 0, so atan2(Y', X') stays in (-pi/2, pi/2): continuous;
    - lemniscate (Gerono): the heading sweeps [-5 pi/4, pi/4] and back once per period
      (net turning 0) and crosses the atan2 branch cut; measured from -pi/2 it is
      -pi/2 + atan2(X', -Y'), and that atan2 never reaches its own cut (it would need
      X' = 0 with Y' > 0, but X' = 0 means cos s = 0, where Y' = A w cos 2s = -A w < 0).
    """
    if shape == "circle":
        return frequency * tau + 0.5 * math.pi
    if shape == "lemniscate":
        return -0.5 * math.pi + math.atan2(dX, -dY)
    if shape in ("sine", "sinc", "line"):
        return math.atan2(dY, dX)
    raise _unknown_shape(shape)


def _rotated(cr, sr, a, b):
    """(a, b) rotated by the angle whose cosine and sine are ``cr``, ``sr`` (same units)."""
    return cr * a - sr * b, sr * a + cr * b


def reference(t, shape=DEFAULTS["shape"], amplitude=DEFAULTS["amplitude"],
              frequency=DEFAULTS["frequency"], speed=DEFAULTS["speed"], x_c=DEFAULTS["x_c"],
              y_c=DEFAULTS["y_c"], rotation=DEFAULTS["rotation"],
              t_offset=DEFAULTS["t_offset"]):
    """All reference values at time ``t`` (eq 6 and its derivative, see the module docstring).

    Parameters
    ----------
    t : float
        Time [s].
    shape : str, optional
        One of :data:`SHAPES`.
    amplitude : float
        A [m], > 0.
    frequency : float
        w [rad/s], > 0.
    speed : float
        u [m/s], > 0 (the shapes that advance along x).
    x_c, y_c : float, optional
        Centre [m].
    rotation : float, optional
        Rotation of the curve about its centre [rad].
    t_offset : float, optional
        Time shift [s]: the curve is evaluated at tau = t - t_offset.

    Returns
    -------
    dict of str to float
        Keyed by :data:`OUTPUTS`: x_r, y_r [m]; theta_r [rad] (continuous); v_r [m/s];
        omega_r [rad/s]; v_r_dot [m/s2]; omega_r_dot [rad/s2]; x_r_dot, y_r_dot [m/s];
        x_r_ddot, y_r_ddot [m/s2]; x_r_dddot, y_r_dddot [m/s3].

    Raises
    ------
    ValueError
        For parameters outside their ranges (:func:`check_parameters`).
    ReferenceDomainError
        If v_r^2 is 0 (omega_r and theta_r undefined) or a value is not finite.
    """
    check_parameters(shape, amplitude, frequency, speed)
    values = reference_values(t, shape, amplitude, frequency, speed, x_c, y_c, rotation,
                              t_offset)
    return dict(zip(OUTPUTS, values))  # noqa: B905 (FMU code, 3.10-only kw)


def reference_values(t, shape, amplitude, frequency, speed, x_c, y_c, rotation, t_offset):
    """:func:`reference`'s values in :data:`OUTPUTS` order, for parameters already checked
    (:func:`check_parameters`; an FMU checks them once, at initialisation).

    Parameters
    ----------
    t, shape, amplitude, frequency, speed, x_c, y_c, rotation, t_offset
        As for :func:`reference` (all given).

    Returns
    -------
    tuple of float
        x_r, y_r, theta_r, v_r, omega_r, v_r_dot, omega_r_dot, x_r_dot, y_r_dot, x_r_ddot,
        y_r_ddot, x_r_dddot, y_r_dddot (units as in :func:`reference`).

    Raises
    ------
    ValueError
        For an unknown shape.
    ReferenceDomainError
        If v_r^2 is 0 (omega_r and theta_r undefined) or a value is not finite.
    """
    tau = t - t_offset
    (X, dX, ddX, dddX), (Y, dY, ddY, dddY) = local_curve(shape, tau, amplitude, frequency,
                                                         speed)
    cr, sr = math.cos(rotation), math.sin(rotation)
    (x, y), (xd, yd) = _rotated(cr, sr, X, Y), _rotated(cr, sr, dX, dY)
    (xdd, ydd), (xddd, yddd) = _rotated(cr, sr, ddX, ddY), _rotated(cr, sr, dddX, dddY)

    # eq 6 and its derivative; speed^2, cross and dot products are rotation invariant,
    # so they are formed from the local derivatives
    speed2 = dX * dX + dY * dY
    if not speed2 > 0.0:
        raise ReferenceDomainError(
            f"shape {shape!r} at t={t!r} s: v_r^2 = {speed2!r}, the reference stops there "
            f"and omega_r, theta_r are undefined")
    v_r = math.hypot(dX, dY)
    cross = dX * ddY - dY * ddX  # x' y'' - y' x''  [m2/s3]
    dot = dX * ddX + dY * ddY  # x' x'' + y' y''  [m2/s3]
    cross_dot = dX * dddY - dY * dddX  # d/dt of cross (the x'' y'' terms cancel)
    omega_r = cross / speed2
    values = (x_c + x, y_c + y, rotation + local_heading(shape, tau, frequency, dX, dY), v_r,
              omega_r, dot / v_r, (cross_dot - 2.0 * omega_r * dot) / speed2, xd, yd, xdd,
              ydd, xddd, yddd)                        # OUTPUTS order
    if not math.isfinite(sum(values)):  # inf, NaN propagate (an overflow: checked one by one)
        bad = {k: v for k, v in zip(OUTPUTS, values) if not math.isfinite(v)}  # noqa: B905
        if bad:
            raise ReferenceDomainError(f"shape {shape!r} at t={t!r} s: non-finite values {bad}")
    return values
