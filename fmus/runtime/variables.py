"""The declarations of a gyrobot slave's interface (standard library only; shipped in
each FMU as ``<name>_slavevars.py``, see :mod:`fmus.runtime.core`).

A slave declares its interface once, as a tuple of :class:`Var` in ``INTERFACE``, built
with the constructors below; the base registers it with pythonfmu and the builder writes
units, ranges and the ModelStructure from it.
"""

from __future__ import annotations

from collections import namedtuple

#: One declared FMU variable: ``name`` (also the slave's attribute); ``type`` "Real",
#: "Integer", "Boolean" or "String"; ``causality`` "parameter", "input", "output" or
#: "local"; ``variability`` "fixed", "tunable", "discrete" or "continuous"; ``unit`` a key
#: of ``fmus.builder.model_description.UNITS`` (or None); ``start``; ``description`` (one
#: line for the modelDescription.xml); ``min``/``max`` inclusive bounds, checked at the
#: end of initialisation (or None); ``choices`` the allowed values of a String (or None).
Var = namedtuple(
    "Var",
    "name type causality variability unit start description min max choices",
    defaults=(None, None, None),
)

def parameter(name, unit, start, description, *, tunable=False, min=None, max=None):
    """A Real parameter (``fixed`` unless ``tunable``).

    Parameters
    ----------
    name, unit, description : str
        As in :data:`Var`.
    start : float
        Its start (default) value, in ``unit``.
    tunable : bool, optional
        True: the host may change it between steps (variability ``tunable``).
    min, max : float, optional
        Inclusive bounds, in ``unit`` (a value outside rejects the initialisation).

    Returns
    -------
    Var
    """
    variability = "tunable" if tunable else "fixed"
    return Var(name, "Real", "parameter", variability, unit, float(start), description, min, max)


def choice(name, start, choices, description):
    """A fixed String parameter restricted to ``choices``.

    Parameters
    ----------
    name, description : str
        As in :data:`Var`.
    start : str
        Its start value, one of ``choices``.
    choices : iterable of str
        The allowed values (any other rejects the initialisation, naming them).

    Returns
    -------
    Var
    """
    return Var(name, "String", "parameter", "fixed", None, start, description, None, None,
               tuple(choices))


def real_input(name, unit, start, description):
    """A continuous Real input.

    Parameters
    ----------
    name, unit, description : str
        As in :data:`Var`.
    start : float
        Its value, in ``unit``, until the host sets it.

    Returns
    -------
    Var
    """
    return Var(name, "Real", "input", "continuous", unit, float(start), description)


def real_output(name, unit, description):
    """A continuous Real output (initial="calculated": no start value).

    Parameters
    ----------
    name, unit, description : str
        As in :data:`Var`.

    Returns
    -------
    Var
    """
    return Var(name, "Real", "output", "continuous", unit, None, description)


def integer_output(name, description):
    """A discrete Integer output (a counter).

    Parameters
    ----------
    name, description : str
        As in :data:`Var`.

    Returns
    -------
    Var
    """
    return Var(name, "Integer", "output", "discrete", None, None, description)


class DomainError(ArithmeticError):
    """The model left its valid domain; the step is refused with FMI Discard."""
