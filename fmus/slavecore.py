"""The FMI-version-independent part of gyrobot's slave bases (standard library only).

:mod:`fmus.slavebase` (FMI 2.0, pythonfmu) and :mod:`fmus.slavebase3` (FMI 3.0,
pythonfmu3) each define ``GyrobotSlave`` as ``(SlaveCore, <pythonfmu slave class>)``
and add only what differs between the two standards (variable types, enums, log
statuses, the FMI 3.0 step result). Everything else is here, once:

- :class:`Var` and its constructors (:func:`parameter`, :func:`choice`,
  :func:`real_input`, :func:`real_output`, :func:`integer_output`), and
  :class:`DomainError`;
- the registration of ``INTERFACE`` with pythonfmu (:meth:`SlaveCore._declare_interface`);
- the checks of ``exit_initialization_mode`` and the ``do_step`` wrapper, under the
  safety contract below.

Safety contract: no exception ever leaves a slave callback into pythonfmu/pythonfmu3.
pythonfmu 0.7's C++ layer turns one into fmi2Fatal without releasing the GIL state (a
later garbage collection in the host then segfaults); pythonfmu3 0.3.4 releases
objects twice in ``fmi3FreeInstance`` after one. Hence

- ``exit_initialization_mode`` never raises. A rejected initialisation (a String value
  not among its choices, a value outside min/max, ``ValueError``/:class:`DomainError`
  from ``initialise()``, any other exception, non-finite initial outputs) is logged at
  error level as ``"<Class> '<instance>' at t=<t0> s: initialisation rejected:
  <problems>"`` and kept in ``self.failure``; the outputs stay finite, and every later
  ``do_step`` is refused (FMI Discard) and logs the failure again. Hosts that watch the
  logger (gyrobot's master) stop at once; the others stop at the first doStep.
- ``do_step`` catches every exception (a :class:`DomainError` gives its message, any
  other ``"internal error: ..."``) and any non-finite Real output: it logs at error
  level, restores the outputs of the last good step and returns False (Discard).

Shipping: ``fmus/build.py`` copies this file into each FMU as ``<name>_slavecore.py``
next to ``<name>_slavebase.py``. A base imports its core by its own module name,
``<prefix>slavebase<suffix>`` -> ``<prefix>slavecore``: in the package
``fmus.slavebase``/``fmus.slavebase3`` -> ``fmus.slavecore``, in an FMI 2.0 FMU
``robot_slavebase`` -> ``robot_slavecore``, in an FMI 3.0 FMU (loaded under private
names by its entry module, which loads the core first) ``robot_fmi3_slavebase`` ->
``robot_fmi3_slavecore``. So each FMU uses its own copy, even with an FMI 2.0 and an
FMI 3.0 FMU of one component in one interpreter.
"""

from __future__ import annotations

import math
import operator
from collections import namedtuple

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

#: value-reference sequences whose names an instance keeps resolved (get_real / set_real)
_ACCESS_CACHE = 64

_ZERO = {"Real": 0.0, "Integer": 0, "Boolean": False, "String": ""}


def _finite(value):
    """True for a finite number; False for inf, NaN and anything that is not a number."""
    try:
        return math.isfinite(value)
    except TypeError:
        return False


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
    """The model left its valid domain; the step is refused with FMI Discard."""


class SlaveCore:
    """Version-independent behaviour of ``GyrobotSlave`` (a mixin placed before the
    pythonfmu slave class). The base sets ``ERROR`` and ``WARNING`` to its pythonfmu's
    log statuses and calls :meth:`_declare_interface` from ``__init__``.

    Subclasses (the slaves) set ``INTERFACE`` (tuple of :class:`Var`),
    ``OUTPUT_DEPENDENCIES`` (output name -> names of the inputs it depends on directly;
    an output not listed depends on no input), and implement ``initialise()`` and
    ``step(t, h)``.
    """

    INTERFACE: tuple = ()
    OUTPUT_DEPENDENCIES: dict = {}
    ERROR = WARNING = None  # log statuses, set by the base
    author = "gyrobot developers"
    license = "MIT"

    # -- set-up (called by the base's __init__) ------------------------------------------
    def _declare_interface(self, types, causalities, variabilities):
        """Give every declared variable its start value and register it with pythonfmu:
        ``types`` maps "Real"... to pythonfmu's variable classes, ``causalities`` and
        ``variabilities`` are pythonfmu's enums (looked up by name)."""
        cls = type(self)
        readable = {"Real": {}, "Integer": {}}   # value reference -> attribute name
        writable = {"Real": {}, "Integer": {}}
        for var in self.INTERFACE:
            if not isinstance(getattr(cls, var.name, None), property):
                setattr(self, var.name, _ZERO[var.type] if var.start is None else var.start)
            registered = types[var.type](
                var.name,
                causality=getattr(causalities, var.causality),
                variability=getattr(variabilities, var.variability),
                description=var.description,
            )
            self.register_variable(registered)
            if var.type in readable:
                readable[var.type][registered.value_reference] = var.name
                if var.causality != "output":
                    writable[var.type][registered.value_reference] = var.name
        self._readable, self._writable = readable, writable
        self._real_getters, self._real_setters = {}, {}  # see get_real / set_real
        self._plain_inputs = not any(isinstance(getattr(cls, n, None), property)
                                     for n in writable["Real"].values())
        self._in_init = False          # between enter_ and exit_initialization_mode
        self._provisional_due = False  # outputs to recompute before the next get
        self._real_outputs = tuple(
            v.name for v in self.INTERFACE if v.causality == "output" and v.type == "Real"
        )
        self._stored_outputs = tuple(
            n for n in self._real_outputs if not isinstance(getattr(cls, n, None), property)
        )
        self.start_time = 0.0
        self.failure = None  # message of the rejected initialisation or refused step

    # -- FMI life cycle -----------------------------------------------------------------
    def enter_initialization_mode(self):
        """Outputs are available in Initialization Mode (FMI 2.0 initial="calculated"): they
        are computed provisionally, by ``initialise()``, when the host reads them after
        setting parameters or inputs; the checks and errors come at exit."""
        self._in_init = self._provisional_due = True

    def exit_initialization_mode(self):
        """Check the declared choices and ranges, then run ``initialise()``; never raises
        (see the module docstring): a rejection is logged and refuses every doStep."""
        self._in_init = self._provisional_due = False
        try:
            problems = self._declared_value_problems() or self._initialise_problems()
        except Exception as exc:  # a bug (e.g. a value of the wrong type): never raise
            problems = [f"internal error: {type(exc).__name__}: {exc}"]
        if problems:
            self._reject_initialisation(problems)

    def do_step(self, current_time, step_size):
        """Run ``step(t, h)``; True if it succeeded, False (Discard) otherwise."""
        if self.failure is not None:
            self.log(f"{self.failure} (no further step possible)", status=self.ERROR)
            return False
        saved = [(n, getattr(self, n)) for n in self._stored_outputs]
        try:
            self.step(current_time, step_size)
            bad = self._non_finite_outputs(self._stored_outputs)
        except DomainError as exc:
            return self._refuse(current_time, str(exc), saved)
        except Exception as exc:  # a bug: never raise into pythonfmu (see above)
            return self._refuse(current_time, f"internal error: {type(exc).__name__}: {exc}",
                                saved)
        if bad:
            return self._refuse(current_time, f"non-finite outputs after the step: {bad}", saved)
        return True

    # -- value access (pythonfmu calls these; a plain attribute per value reference) -----
    # A host moves the same value references every step: the names of each sequence of
    # value references are resolved once (up to _ACCESS_CACHE sequences per instance) into
    # an attrgetter (reads) or a tuple of names (writes); an unknown value reference is a
    # KeyError, as before the cache.
    def get_real(self, vrs):
        if self._provisional_due:
            self._provisional_outputs()
        key = tuple(vrs)
        if not key:
            return []
        try:
            get, one = self._real_getters[key]
        except KeyError:
            names = self._readable["Real"]
            get, one = operator.attrgetter(*[names[vr] for vr in key]), len(key) == 1
            if len(self._real_getters) < _ACCESS_CACHE:
                self._real_getters[key] = get, one
        return [get(self)] if one else list(get(self))

    def set_real(self, vrs, values):
        key = tuple(vrs)
        names = self._real_setters.get(key)
        if names is None:
            writable = self._writable["Real"]
            names = tuple(writable[vr] for vr in key)
            if len(self._real_setters) < _ACCESS_CACHE:
                self._real_setters[key] = names
        if self._plain_inputs:  # no Real input/parameter is a property: set the attributes
            self.__dict__.update(zip(names, values))  # noqa: B905 (FMU code, 3.10-only kw)
        else:
            for name, value in zip(names, values):  # noqa: B905
                setattr(self, name, value)
        self._provisional_due = self._in_init

    def get_integer(self, vrs):
        if self._provisional_due:
            self._provisional_outputs()
        names = self._readable["Integer"]
        return [int(getattr(self, names[vr])) for vr in vrs]

    def set_integer(self, vrs, values):
        names = self._writable["Integer"]
        for vr, value in zip(vrs, values):  # noqa: B905
            setattr(self, names[vr], value)
        self._provisional_due = self._in_init

    def set_string(self, vrs, values):
        super().set_string(vrs, values)
        self._provisional_due = self._in_init

    def _provisional_outputs(self):
        """Initialization Mode: outputs from the current parameters and inputs. Problems
        are not reported here (exit_initialization_mode reports them); outputs that could
        not be computed stay finite placeholders."""
        self._provisional_due = False
        try:
            if not self._declared_value_problems():
                self.initialise()
        except Exception:  # reported, with its message, at exit_initialization_mode
            pass
        for name in self._stored_outputs:
            if not _finite(getattr(self, name)):
                setattr(self, name, 0.0)

    # -- subclass hooks -----------------------------------------------------------------
    def initialise(self):
        """Validate parameters beyond min/max, set internal state and initial outputs."""

    def step(self, t, h):  # pragma: no cover - always overridden
        raise NotImplementedError

    # -- helpers ------------------------------------------------------------------------
    def warn(self, message):
        """Log ``message`` at warning level."""
        self.log(message, status=self.WARNING)

    def _declared_value_problems(self):
        """Values outside their declared choices or inclusive min/max, as messages."""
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
        return problems

    def _initialise_problems(self):
        """Run ``initialise()``; what went wrong (or non-finite outputs), as messages."""
        try:
            self.initialise()
        except (DomainError, ValueError) as exc:
            return [str(exc)]
        except Exception as exc:  # a bug: report it rather than crash the host
            return [f"internal error: {type(exc).__name__}: {exc}"]
        bad = self._non_finite_outputs()
        return [f"non-finite initial outputs: {bad}"] if bad else []

    def _reject_initialisation(self, problems):
        """Log the rejection at error level, keep it in ``failure`` (refusing every later
        step) and leave only finite outputs."""
        self.failure = (self._where(self.start_time) + "initialisation rejected: "
                        + "; ".join(problems))
        self.log(self.failure, status=self.ERROR)
        for name in self._stored_outputs:  # finite placeholders, never NaN
            if not _finite(getattr(self, name)):
                setattr(self, name, 0.0)

    def _where(self, t):
        return f"{type(self).__name__} '{self.instance_name}' at t={t:.9g} s: "

    def _non_finite_outputs(self, names=None):
        """Non-finite Real outputs among ``names`` (default: all). After a step only the
        plain attributes are checked: an output computed on demand (a property) keeps
        itself finite (see the Controller)."""
        return {n: getattr(self, n) for n in (self._real_outputs if names is None else names)
                if not _finite(getattr(self, n))}

    def _refuse(self, t, message, saved):
        """Log the failure, keep the last good outputs, and make doStep return Discard."""
        for name, value in saved:
            setattr(self, name, value)
        self.failure = self._where(t) + message
        self.log(self.failure, status=self.ERROR)
        return False
