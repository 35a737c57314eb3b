"""The FMI-version-independent part of gyrobot's slave bases (standard library only).

:mod:`fmus.runtime.fmi2` (pythonfmu) and :mod:`fmus.runtime.fmi3` (pythonfmu3) each
define ``GyrobotSlave`` as ``(SlaveCore, <pythonfmu slave class>)`` and add only what
differs between the standards (variable types, enums, log statuses, the FMI 3.0 step
result). Here, once (the declarations, :class:`Var`, its constructors and
:class:`DomainError`, are in :mod:`fmus.runtime.variables`): the registration of
``INTERFACE``; the storage and the value accessors; the checks of
``exit_initialization_mode`` and the ``do_step`` wrapper.

Storage: the Real inputs live in one list, ``self._in``, the Real outputs in another,
``self._out``, each in ``INTERFACE`` order and only updated in place. Each is also an
attribute by its name (a property over its slot, made by ``__init_subclass__``), so a
step may write all its outputs at once (``self._out[:] = ...``) and a host's get/set of
consecutive outputs or inputs is one slice. Parameters, Integer/Boolean/String variables
and a Real a subclass defines as its own property stay plain attributes.

Safety contract: no exception ever leaves a slave callback into pythonfmu/pythonfmu3
(pythonfmu 0.7 turns one into fmi2Fatal without releasing the GIL state, and a later
garbage collection segfaults the host; pythonfmu3 0.3.4 frees objects twice in
``fmi3FreeInstance`` after one). ``exit_initialization_mode`` never raises: a rejected
initialisation (a String not among its choices, a value outside min/max,
``ValueError``/:class:`DomainError` or any other exception from ``initialise()``,
non-finite initial outputs) is logged at error level as ``"<Class> '<instance>' at
t=<t0> s: initialisation rejected: <problems>"`` and kept in ``self.failure``; the
outputs stay finite and every later ``do_step`` is refused (FMI Discard), logging it
again. ``do_step`` catches every exception (a :class:`DomainError` gives its message,
any other ``"internal error: ..."``) and any non-finite Real output: it logs at error
level, restores the outputs of the last good step and returns False (Discard).

Shipping: :mod:`fmus.builder.build` copies this file into each FMU as
``<name>_slavecore.py``, next to the base (``<name>_slavebase.py``), the declarations
(``<name>_slavevars.py``) and the FMU state (``<name>_slavestate.py``). In the package they
import each other as ``fmus.runtime.*``; inside an FMU by their own module names
(``robot_slavebase`` -> ``robot_slavecore`` -> ``robot_slavevars``, ``robot_slavestate``;
FMI 3.0, loaded under private names by the entry module: ``robot_fmi3_slavecore`` ...),
so each FMU uses its own copy, even with both FMI versions of one component in one host.
"""

from __future__ import annotations

import importlib
import math

try:  # part of the gyrobot package: fmus.runtime.variables and .state
    from . import state as _state
    from . import variables as _variables
except ImportError:  # inside an FMU: <prefix>slavecore -> <prefix>slavevars, ...slavestate
    _variables, _state = (importlib.import_module(__name__.rsplit("slavecore", 1)[0] + m)
                          for m in ("slavevars", "slavestate"))

#: the declarations, re-exported for the bases (see fmus.runtime.variables)
_v = _variables
Var, DomainError, parameter, choice = _v.Var, _v.DomainError, _v.parameter, _v.choice
real_input, real_output, integer_output = _v.real_input, _v.real_output, _v.integer_output

#: value-reference sequences whose names an instance keeps resolved (get_real / set_real)
_ACCESS_CACHE = 64
_ZERO = {"Real": 0.0, "Integer": 0, "Boolean": False, "String": ""}
#: where a Real variable lives: (_IN, slot), (_OUT, slot), or (_ATTR, name)
_ATTR, _IN, _OUT = 0, 1, 2


def _finite(value):
    """True for a finite number; False for inf, NaN and anything that is not a number."""
    try:
        return math.isfinite(value)
    except TypeError:
        return False


def _all_finite(values):
    """True if every value is a finite float (one sum: inf and NaN propagate through it;
    an overflow to inf only sends the caller to the exact, per-value check)."""
    try:
        return math.isfinite(sum(values))
    except TypeError:
        return False


class _Stored(property):
    """A Real input or output kept in a list slot (see the module docstring)."""


def _stored_input(slot, name):
    def get(self):
        return self._in[slot]

    def put(self, value):
        self._in[slot] = value
        self._due = self._due_on_set

    return _Stored(get, put, doc=f"Real input {name} (self._in[{slot}])")


def _stored_output(slot, name):
    def get(self):
        if self._due:
            self._refresh()
        return self._out[slot]

    def put(self, value):
        self._out[slot] = value

    return _Stored(get, put, doc=f"Real output {name} (self._out[{slot}])")


def _plain_or_stored(cls, name):
    """True if ``name`` may be a list slot: not defined on ``cls`` as anything but one."""
    return isinstance(getattr(cls, name, None), (_Stored, type(None)))


class SlaveCore(_state.FmuState):
    """Version-independent behaviour of ``GyrobotSlave`` (a mixin before the pythonfmu slave
    class; FMU state: :class:`~fmus.runtime.state.FmuState`). The base sets ``ERROR`` and
    ``WARNING`` to its log statuses and calls :meth:`_declare_interface` from ``__init__``.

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
    #: names of the Real inputs / outputs, in INTERFACE order: the slots of _in / _out
    IN_NAMES: tuple = ()
    OUT_NAMES: tuple = ()

    def __init_subclass__(cls, **kwargs):
        """Give every Real input and output of ``INTERFACE`` its list slot and a property
        by its name, unless the subclass defines that name itself (then it stays that)."""
        super().__init_subclass__(**kwargs)
        cls.IN_NAMES = tuple(v.name for v in cls.INTERFACE
                             if v.type == "Real" and v.causality == "input")
        cls.OUT_NAMES = tuple(v.name for v in cls.INTERFACE
                              if v.type == "Real" and v.causality == "output")
        for names, make in ((cls.IN_NAMES, _stored_input), (cls.OUT_NAMES, _stored_output)):
            for slot, name in enumerate(names):
                if _plain_or_stored(cls, name):
                    setattr(cls, name, make(slot, name))

    # -- set-up (called by the base's __init__) ------------------------------------------
    def _declare_interface(self, types, causalities, variabilities):
        """Give every declared variable its start value and register it with pythonfmu:
        ``types`` maps "Real"... to pythonfmu's variable classes, ``causalities`` and
        ``variabilities`` are pythonfmu's enums (looked up by name)."""
        cls = type(self)
        self._in_init = False          # between enter_ and exit_initialization_mode
        self._due = False              # outputs to recompute before the next read
        #: outputs depend directly on inputs (a set makes them due; see _refresh)
        self._feedthrough = any(self.OUTPUT_DEPENDENCIES.values())
        self._due_on_set = self._feedthrough  # what a set makes _due (True in init mode)
        self._in = [0.0] * len(self.IN_NAMES)
        self._out = [0.0] * len(self.OUT_NAMES)
        slots = {**{n: (_IN, i) for i, n in enumerate(self.IN_NAMES)},
                 **{n: (_OUT, i) for i, n in enumerate(self.OUT_NAMES)}}
        self._real_at = {}       # value reference -> (_IN or _OUT, slot) or (_ATTR, name)
        self._int_names = {}     # value reference -> name (Integer)
        self._writable = set()   # value references of the inputs and parameters
        for var in self.INTERFACE:
            stored = var.name in slots and isinstance(getattr(cls, var.name), _Stored)
            if stored:
                if var.causality == "input":
                    self._in[slots[var.name][1]] = var.start
            elif not isinstance(getattr(cls, var.name, None), property):
                setattr(self, var.name, _ZERO[var.type] if var.start is None else var.start)
            registered = types[var.type](
                var.name,
                causality=getattr(causalities, var.causality),
                variability=getattr(variabilities, var.variability),
                description=var.description,
            )
            self.register_variable(registered)
            vr = registered.value_reference
            if var.type == "Real":
                self._real_at[vr] = slots[var.name] if stored else (_ATTR, var.name)
            elif var.type == "Integer":
                self._int_names[vr] = var.name
            if var.causality != "output":
                self._writable.add(vr)
        self._real_getters, self._real_setters = {}, {}  # see get_real / set_real
        self._get_memo = (None, None)     # (value references, slice of _out)
        self._set_memo = (None, None, 0)  # (value references, slice of _in, count)
        self.start_time = 0.0
        self.failure = None  # message of the rejected initialisation or refused step

    # -- FMI life cycle -----------------------------------------------------------------
    def enter_initialization_mode(self):
        """Outputs are available in Initialization Mode (FMI 2.0 initial="calculated"): they
        are computed provisionally, by ``initialise()``, when the host reads them after
        setting parameters or inputs; the checks and errors come at exit."""
        self._in_init = self._due = self._due_on_set = True

    def exit_initialization_mode(self):
        """Check the declared choices and ranges, then run ``initialise()``; never raises
        (see the module docstring): a rejection is logged and refuses every doStep."""
        self._in_init = self._due = False
        self._due_on_set = self._feedthrough
        try:
            problems = self._declared_value_problems() or self._initialise_problems()
        except Exception as exc:  # a bug (e.g. a value of the wrong type): never raise
            problems = [f"internal error: {type(exc).__name__}: {exc}"]
        if problems:
            self._reject_initialisation(problems)

    def do_step(self, current_time, step_size):
        """Advance from ``current_time`` by ``step_size``: run the subclass's ``step``.

        Parameters
        ----------
        current_time : float
            The communication point the step starts from [s].
        step_size : float
            The communication step size [s].

        Returns
        -------
        bool
            True if the step succeeded; False (FMI Discard) after a rejected initialisation,
            an exception or a non-finite output (see the module docstring). Never raises.
        """
        if self.failure is not None:
            self.log(f"{self.failure} (no further step possible)", status=self.ERROR)
            return False
        saved = self._out[:]
        try:
            self.step(current_time, step_size)
            bad = None if _all_finite(self._out) else self._non_finite_outputs(stored=True)
        except DomainError as exc:
            return self._refuse(current_time, str(exc), saved)
        except Exception as exc:  # a bug: never raise into pythonfmu (see above)
            return self._refuse(current_time, f"internal error: {type(exc).__name__}: {exc}",
                                saved)
        if bad:
            return self._refuse(current_time, f"non-finite outputs after the step: {bad}", saved)
        return True

    # -- value access (pythonfmu calls these) ------------------------------------------
    # A host moves the same value references every step: each sequence of value references
    # is resolved once (up to _ACCESS_CACHE sequences per instance, see _resolved) into one
    # slice of _in or _out when it names consecutive slots of one list in order, else into
    # the names to get or set one by one. The last run read from _out and the last one
    # written to _in are also kept as they came: a list compare serves them. An unknown
    # value reference, or a write to an output, is a KeyError.
    def get_real(self, vrs):
        """The values of Real variables (fmi2GetReal; FMI 3.0: get_float64).

        Parameters
        ----------
        vrs : list of int
            As pythonfmu passes them (a tuple or numpy array works too); any order, repeats.

        Returns
        -------
        list of float
            Their current values (outputs brought up to date first), in that order.

        Raises
        ------
        KeyError
            For a value reference that is not a Real variable of this slave.
        """
        if self._due:
            self._refresh()
        key, part = self._get_memo
        try:
            if vrs == key:
                return self._out[part]
        except ValueError:  # not a sequence of ints (a numpy array): compared as a list
            vrs = list(vrs)
        return self._get_real(vrs)

    def set_real(self, vrs, values):
        """Set Real inputs or parameters (fmi2SetReal; FMI 3.0: set_float64).

        Parameters
        ----------
        vrs : list of int
            Value references of Real inputs or parameters, as pythonfmu passes them.
        values : list of float
            Their new values, one per value reference, in the variables' units.

        Raises
        ------
        KeyError
            For a value reference that is unknown or not writable (an output).
        ValueError
            If ``values`` and ``vrs`` differ in length (then nothing is set).
        """
        key, part, n = self._set_memo
        try:
            if vrs == key and len(values) == n:
                self._in[part] = values
                self._due = self._due_on_set
                return
        except ValueError:  # a numpy array of value references: compared as a list
            vrs = list(vrs)
        self._set_real(vrs, values)

    def _get_real(self, vrs):
        where, part = self._resolved(vrs, self._real_getters, False)
        if where == _OUT:
            self._get_memo = list(vrs), part
            return self._out[part]
        if where == _IN:
            return self._in[part]
        return [getattr(self, name) for name in part]

    def _set_real(self, vrs, values):
        where, part = self._resolved(vrs, self._real_setters, True)
        if len(values) != len(vrs):  # a slice assignment would resize the list
            raise ValueError(f"set_real: {len(vrs)} value references, {len(values)} values")
        if where == _IN:
            self._set_memo = list(vrs), part, len(vrs)
            self._in[part] = values
        else:
            for name, value in zip(part, values):  # noqa: B905 (FMU code, 3.10-only kw)
                setattr(self, name, value)
        self._due = self._due_on_set

    def get_integer(self, vrs):
        """The values of Integer variables (fmi2GetInteger; FMI 3.0: get_int32).

        Parameters
        ----------
        vrs : list of int
            Value references of Integer variables, as pythonfmu passes them.

        Returns
        -------
        list of int

        Raises
        ------
        KeyError
            For a value reference that is not an Integer variable of this slave.
        """
        if self._due:
            self._refresh()
        names = self._int_names
        return [int(getattr(self, names[vr])) for vr in vrs]

    def set_integer(self, vrs, values):
        """Set Integer parameters or inputs (fmi2SetInteger; FMI 3.0: set_int32).

        Parameters
        ----------
        vrs : list of int
            Value references of writable Integer variables, as pythonfmu passes them.
        values : list of int
            Their new values.

        Raises
        ------
        KeyError
            For a value reference that is unknown or not writable.
        """
        for vr, value in zip(vrs, values):  # noqa: B905
            setattr(self, self._int_names[self._writable_vr(vr)], value)
        self._due = self._due_on_set

    def set_string(self, vrs, values):
        """Set String parameters (pythonfmu's own setter), then mark the outputs due.

        Parameters
        ----------
        vrs : list of int
            Value references of String parameters, as pythonfmu passes them.
        values : list of str
            Their new values (checked against their choices at initialisation's end).
        """
        super().set_string(vrs, values)
        self._due = self._due_on_set

    def _writable_vr(self, vr):
        if vr not in self._writable:
            raise KeyError(vr)
        return vr

    def _resolved(self, vrs, cache, writing):
        """(_IN or _OUT, a slice) if ``vrs`` names consecutive slots of one list in order,
        else (_ATTR, the names); kept in ``cache`` while it holds < _ACCESS_CACHE."""
        key = tuple(vrs)
        if key in cache:
            return cache[key]
        at = [self._real_at[self._writable_vr(vr) if writing else vr] for vr in key]
        first = at[0] if at else (_ATTR, None)
        if first[0] != _ATTR and at == [(first[0], first[1] + i) for i in range(len(at))]:
            resolved = first[0], slice(first[1], first[1] + len(at))
        else:
            lists = {_IN: self.IN_NAMES, _OUT: self.OUT_NAMES}
            resolved = _ATTR, tuple(part if where == _ATTR else lists[where][part]
                                    for where, part in at)
        if len(cache) < _ACCESS_CACHE:
            cache[key] = resolved
        return resolved

    def _refresh(self):
        """Bring the outputs up to date before a read: in Initialization Mode the
        provisional ones, afterwards (feedthrough slaves) :meth:`update_outputs`."""
        self._due = False
        if self._in_init:
            self._provisional_outputs()
        else:
            self.update_outputs()

    def _provisional_outputs(self):
        """Initialization Mode: outputs from the current parameters and inputs. Problems
        are not reported here (exit_initialization_mode reports them); outputs that could
        not be computed stay finite placeholders."""
        try:
            if not self._declared_value_problems():
                self.initialise()
        except Exception:  # reported, with its message, at exit_initialization_mode
            pass
        self._finite_placeholders()

    # -- subclass hooks -----------------------------------------------------------------
    def initialise(self):
        """Validate parameters beyond min/max, set internal state and initial outputs."""

    def step(self, t, h):  # pragma: no cover - always overridden
        """Advance from ``t`` [s] by ``h`` [s], setting the outputs (see :meth:`do_step`)."""
        raise NotImplementedError

    def update_outputs(self):
        """Feedthrough slaves (``OUTPUT_DEPENDENCIES`` not empty): recompute the outputs
        for the inputs just set, before the host reads them (outside Initialization
        Mode). Must not raise; the default keeps the outputs as they are."""

    # -- helpers ------------------------------------------------------------------------
    def warn(self, message):
        """Log ``message`` at warning level.

        Parameters
        ----------
        message : str
            The text (FMI 2.0: '%' escaped by the base, see ``GyrobotSlave.log``).
        """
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
        self._finite_placeholders()

    def _where(self, t):
        return f"{type(self).__name__} '{self.instance_name}' at t={t:.9g} s: "

    def _finite_placeholders(self):
        """Replace every non-finite value in the output list by 0.0 (never NaN)."""
        self._out[:] = [v if _finite(v) else 0.0 for v in self._out]

    def _non_finite_outputs(self, stored=False):
        """Non-finite Real outputs, {name: value}: all of them, or (``stored``, after a
        step) those in the output list only -- an output that a subclass computes on
        demand (its own property) keeps itself finite."""
        if stored:
            return {n: v for n, v in zip(self.OUT_NAMES, self._out)  # noqa: B905
                    if not _finite(v)}
        return {n: getattr(self, n) for n in self.OUT_NAMES if not _finite(getattr(self, n))}

    def _refuse(self, t, message, saved):
        """Log the failure, keep the last good outputs, and make doStep return Discard."""
        self._out[:] = saved
        self.failure = self._where(t) + message
        self.log(self.failure, status=self.ERROR)
        return False
