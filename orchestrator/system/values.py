"""Checks of single values against an FMU variable or the time grid: the type, finite,
in the range of its integer type (Integer 32 bits, FMI 3.0 Int8 ... UInt64), a Binary's
hexadecimal text, the modelDescription's min/max, a built-in String parameter's choices,
and whole numbers of steps (a rational test)."""

from __future__ import annotations

import math
from fractions import Fraction

from orchestrator.system.modelinfo import INT_RANGES, not_transferred

#: the largest finite FMI 3.0 Float32
FLOAT32_MAX = 3.4028234663852886e38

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


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _is_hex(v) -> bool:
    """A Binary value: hexadecimal text of whole bytes (as FMI 3.0 writes Binary starts)."""
    try:
        bytes.fromhex(v)
    except (TypeError, ValueError):
        return False
    return True


_TYPE_OK = {
    "Real": _is_number, "Float32": _is_number, "Boolean": lambda v: isinstance(v, bool),
    "String": lambda v: isinstance(v, str), "Binary": _is_hex,
    **{t: _is_int for t in INT_RANGES},
}
#: how each type's values are written in a system description, for messages
_WRITTEN = {"Binary": "hexadecimal text of whole bytes, e.g. '00ff'"}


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
    why = not_transferred(var)
    if why:
        return why
    if not _TYPE_OK[var.type](value):
        written = f" ({_WRITTEN[var.type]})" if var.type in _WRITTEN else ""
        return (f"{value!r} ({type(value).__name__}) is not a valid {var.type} value for "
                f"{var.name}{written}")
    if var.type in ("Real", "Float32") and not math.isfinite(finite(value)):
        return f"{var.name}={value!r} is not a finite {var.type} value"
    if var.type == "Float32" and abs(value) > FLOAT32_MAX:
        return f"{var.name}={value!r} does not fit an FMI 3.0 Float32 (|x| <= {FLOAT32_MAX:g})"
    if var.type in INT_RANGES and not INT_RANGES[var.type][0] <= value <= INT_RANGES[var.type][1]:
        lo, hi = INT_RANGES[var.type]
        if var.type == "Integer":
            return f"{var.name}={value!r} does not fit an FMI Integer (32 bits)"
        return f"{var.name}={value!r} does not fit an FMI {var.type} ([{lo}, {hi}])"
    if var.type in ("Real", "Integer", "Float32") or var.type in INT_RANGES:
        return _range_problem(var, value)
    if var.type == "String" and choices is not None and value not in choices:
        return (f"{var.name}={value!r} is not one of its allowed values "
                f"{', '.join(map(repr, choices))}")
    return None
