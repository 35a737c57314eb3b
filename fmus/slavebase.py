"""Shared base class of gyrobot's pythonfmu slaves.

Runtime code of an FMU: standard library and ``pythonfmu`` only. At build time
``fmus/build.py`` copies this file into each FMU's ``resources/`` as
``<name>_slavebase.py``, so two gyrobot FMUs (even from different gyrobot versions)
never share one copy of this module inside a host's single Python interpreter.

A slave declares its interface once, as a tuple of :class:`Var` in ``INTERFACE``
(name, type, causality, variability, unit, start, description, min, max, choices).
This base class

- registers every declared variable with pythonfmu and gives it its start value;
- checks String choices and inclusive ``min``/``max`` ranges at the end of
  initialisation (an FMI error naming the variable, its value and what is allowed);
- wraps the subclass's ``step(t, h)``: a :class:`DomainError`, or a non-finite output,
  makes ``fmi2DoStep`` return ``fmi2Discard`` (the FMI 2.0 status for "the slave could
  not complete the step", e.g. a function outside its domain) after logging, at
  error level, what happened and at which time; the outputs keep their last good
  values, so no output is ever NaN or inf.

The build step reads ``INTERFACE`` and ``OUTPUT_DEPENDENCIES`` to write units, ranges
and the ModelStructure into ``modelDescription.xml`` (pythonfmu leaves them out).
"""

from __future__ import annotations

import math
from collections import namedtuple

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

#: One declared FMU variable. ``type`` is "Real", "Integer", "Boolean" or "String";
#: ``causality`` "parameter", "input", "output" or "local"; ``variability`` "fixed",
#: "tunable", "discrete" or "continuous"; ``unit`` a key of ``fmus.build.UNITS`` (or
#: None); ``min``/``max`` inclusive bounds (or None); ``choices`` the allowed values of a
#: String parameter (or None).
Var = namedtuple(
    "Var",
    "name type causality variability unit start description min max choices",
    defaults=(None, None, None),
)

_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String}
_ZERO = {"Real": 0.0, "Integer": 0, "Boolean": False, "String": ""}


def parameter(name, unit, start, description, *, tunable=False, min=None, max=None):
    """A Real parameter (``fixed`` unless ``tunable``)."""
    variability = "tunable" if tunable else "fixed"
    return Var(name, "Real", "parameter", variability, unit, float(start), description, min, max)


def choice(name, start, choices, description):
    """A fixed String parameter restricted to ``choices``."""
    return Var(name, "String", "parameter", "fixed", None, start, description, None, None,
               tuple(choices))


def real_input(name, unit, start, description):
    """A continuous Real input with its start value (used until the master sets it)."""
    return Var(name, "Real", "input", "continuous", unit, float(start), description)


def real_output(name, unit, description):
    """A continuous Real output (initial="calculated": no start value)."""
    return Var(name, "Real", "output", "continuous", unit, None, description)


def integer_output(name, description):
    """A discrete Integer output (a counter)."""
    return Var(name, "Integer", "output", "discrete", None, None, description)


class DomainError(ArithmeticError):
    """The model left its valid domain; the step is refused with fmi2Discard."""


class GyrobotSlave(Fmi2Slave):
    """Base of the four gyrobot slaves. Call order (FMI 2.0 CS):

    ``__init__`` (instantiate) -> ``setup_experiment`` -> ``enter_initialization_mode``
    -> parameters and inputs set by the host -> ``exit_initialization_mode`` (checks,
    then the subclass's ``initialise()``) -> repeated ``do_step`` (the subclass's
    ``step(t, h)``) -> ``terminate``.

    Subclasses set ``INTERFACE`` (tuple of :class:`Var`), ``OUTPUT_DEPENDENCIES``
    (output name -> names of the inputs it depends on directly; an output not listed
    depends on no input), and implement ``initialise()`` and ``step(t, h)``.
    """

    INTERFACE: tuple = ()
    OUTPUT_DEPENDENCIES: dict = {}
    author = "gyrobot developers"
    license = "MIT"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        cls = type(self)
        for var in self.INTERFACE:
            if not isinstance(getattr(cls, var.name, None), property):
                setattr(self, var.name, _ZERO[var.type] if var.start is None else var.start)
            self.register_variable(
                _TYPES[var.type](
                    var.name,
                    causality=getattr(Fmi2Causality, var.causality),
                    variability=getattr(Fmi2Variability, var.variability),
                    description=var.description,
                )
            )
        self._real_outputs = tuple(
            v.name for v in self.INTERFACE if v.causality == "output" and v.type == "Real"
        )
        self._stored_outputs = tuple(
            n for n in self._real_outputs if not isinstance(getattr(cls, n, None), property)
        )
        self.start_time = 0.0
        self.failure = None  # message of the first refused step, if any

    # -- FMI life cycle ---------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self.start_time = float(start_time)

    def exit_initialization_mode(self):
        problems = []
        for var in self.INTERFACE:
            value = getattr(self, var.name)
            if var.choices is not None and value not in var.choices:
                allowed = ", ".join(repr(c) for c in var.choices)
                problems.append(f"{var.name}={value!r} is not allowed (allowed: {allowed})")
            if var.min is not None and not value >= var.min:
                problems.append(f"{var.name}={value!r} is below its minimum {var.min!r}")
            if var.max is not None and not value <= var.max:
                problems.append(f"{var.name}={value!r} is above its maximum {var.max!r}")
        if problems:
            raise ValueError(self._where(self.start_time) + "; ".join(problems))
        try:
            self.initialise()
        except (DomainError, ValueError) as exc:
            raise ValueError(self._where(self.start_time) + str(exc)) from None
        bad = self._non_finite_outputs()
        if bad:
            raise ValueError(self._where(self.start_time) + f"non-finite initial outputs: {bad}")

    def do_step(self, current_time, step_size):
        if self.failure is not None:
            self.log(f"{self.failure} (no further step possible)", status=Fmi2Status.error)
            return False
        saved = [(n, getattr(self, n)) for n in self._stored_outputs]
        try:
            self.step(current_time, step_size)
        except DomainError as exc:
            return self._refuse(current_time, str(exc), saved)
        bad = self._non_finite_outputs()
        if bad:
            return self._refuse(current_time, f"non-finite outputs after the step: {bad}", saved)
        return True

    # -- subclass hooks ---------------------------------------------------------------
    def initialise(self):
        """Validate parameters beyond min/max, set internal state and initial outputs."""

    def step(self, t, h):  # pragma: no cover - always overridden
        raise NotImplementedError

    # -- helpers ----------------------------------------------------------------------
    def _where(self, t):
        return f"{type(self).__name__} '{self.instance_name}' at t={t:.9g} s: "

    def _non_finite_outputs(self):
        return {n: getattr(self, n) for n in self._real_outputs
                if not math.isfinite(getattr(self, n))}

    def _refuse(self, t, message, saved):
        """Log the failure, keep the last good outputs, and make doStep return Discard."""
        for name, value in saved:
            setattr(self, name, value)
        self.failure = self._where(t) + message
        self.log(self.failure, status=Fmi2Status.error)
        return False
