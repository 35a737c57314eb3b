"""Checks of single values against an FMU variable or the time grid: the type, finite,
32-bit Integer, the modelDescription's min/max, a built-in String parameter's choices,
and whole numbers of steps (a rational test)."""

from __future__ import annotations

import math
from fractions import Fraction

#: relative tolerance of the "whole number of steps" test for values that are not short
#: decimals (e.g. computed in Python: 0.1 + 0.2)
STEP_RTOL = 1e-9


def a(word: str) -> str:
    """A word with its indefinite article, for messages.

    Parameters
    ----------
    word : str
        A noun (``"input"``, ``"parameter"``).

    Returns
    -------
    str
        ``"an input"`` when ``word`` starts with a lower-case vowel, else ``"a parameter"``.
    """
    return ("an " if word[:1] in "aeiou" else "a ") + word


def finite(value) -> float:
    """A number as a float, without OverflowError.

    Parameters
    ----------
    value : int or float
        A number (an int may be too large for a float).

    Returns
    -------
    float
        ``float(value)``, or inf for a number too large for a float.

    Raises
    ------
    TypeError, ValueError
        As ``float(value)`` for a value that is not a number.
    """
    try:
        return float(value)
    except OverflowError:
        return math.inf


def whole_steps(span: float, h: float) -> tuple[int | None, float]:
    """The number of steps ``h`` in ``span``, when it is a whole number.

    Parameters
    ----------
    span : float
        A duration [s] (a horizon, a record interval).
    h : float
        The step [s], > 0.

    Returns
    -------
    n : int or None
        ``span / h`` when it is a whole number: exactly as decimals (e.g.
        ``Fraction('10') / Fraction('0.001')``) or within :data:`STEP_RTOL`; else None.
        A negative span gives ``(-1, -1.0)``: callers check ``span > 0`` first.
    ratio : float
        ``span / h``.
    """
    ratio = Fraction(repr(float(span))) / Fraction(repr(float(h))) if span >= 0 else Fraction(-1)
    if ratio.denominator == 1:
        return int(ratio), float(ratio)
    r = float(span) / float(h)
    n = round(r)
    if n >= 1 and abs(r - n) <= STEP_RTOL * n:
        return n, r
    return None, r


_TYPE_OK = {
    "Real": lambda v: isinstance(v, (int, float)) and not isinstance(v, bool),
    "Integer": lambda v: isinstance(v, int) and not isinstance(v, bool),
    "Boolean": lambda v: isinstance(v, bool),
    "String": lambda v: isinstance(v, str),
}


def _range_problem(var, value) -> str | None:
    lo, hi = getattr(var, "min", None), getattr(var, "max", None)
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        allowed = (f"[{lo:g}, {hi:g}]" if lo is not None and hi is not None else
                   f">= {lo:g}" if lo is not None else f"<= {hi:g}")
        return (f"{var.name}={value!r} is outside its allowed range {allowed} (the FMU's "
                f"min/max{f', unit {var.unit}' if var.unit else ''})")
    return None


def check_value(var, value, choices=None) -> str | None:
    """Why a value cannot be given to an FMU variable, if it cannot.

    Parameters
    ----------
    var : Variable
        The FMU variable (:class:`~orchestrator.system.modelinfo.Variable`).
    value : bool, int, float or str
        The value set in the system description.
    choices : tuple, optional
        The allowed values of a String variable (a built-in component's declared
        choices, :func:`orchestrator.system.builtin.builtin_choices`).

    Returns
    -------
    str or None
        The message, or None when the value is valid.
    """
    if not _TYPE_OK.get(var.type, lambda v: False)(value):
        return (f"{value!r} ({type(value).__name__}) is not a valid {var.type} value for "
                f"{var.name}")
    if var.type == "Real" and not math.isfinite(finite(value)):
        return f"{var.name}={value!r} is not a finite Real value"
    if var.type == "Integer" and not -2**31 <= value < 2**31:
        return f"{var.name}={value!r} does not fit an FMI Integer (32 bits)"
    if var.type in ("Real", "Integer"):
        return _range_problem(var, value)
    if var.type == "String" and choices is not None and value not in choices:
        return (f"{var.name}={value!r} is not one of its allowed values "
                f"{', '.join(map(repr, choices))}")
    return None
