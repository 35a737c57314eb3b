"""Shared base class of gyrobot's pythonfmu (FMI 2.0) slaves.

Runtime code of an FMU: standard library and ``pythonfmu`` only. At build time
``fmus/builder/build.py`` copies this file into each FMU's ``resources/`` as
``<name>_slavebase.py``, and :mod:`fmus.runtime.core` (the FMI-version-independent part,
shared with the FMI 3.0 base :mod:`fmus.runtime.fmi3`) as ``<name>_slavecore.py``, so
two gyrobot FMUs (even from different gyrobot versions) never share one copy of these
modules inside a host's single Python interpreter.

A slave declares its interface once, as a tuple of :class:`Var` in ``INTERFACE``
(name, type, causality, variability, unit, start, description, min, max, choices).
This base class (with :class:`~fmus.runtime.core.SlaveCore`)

- registers every declared variable with pythonfmu and gives it its start value;
- checks String choices and inclusive ``min``/``max`` ranges at the end of
  initialisation, then runs the subclass's ``initialise()``: a rejected value is logged
  at error level, naming the variable, its value and what is allowed, and every later
  ``fmi2DoStep`` returns ``fmi2Discard`` with that message. No exception ever reaches
  pythonfmu (its C++ layer would return fmi2Fatal without releasing the GIL state, and
  a later garbage collection in the host could crash it); ``fmi2ExitInitializationMode``
  itself returns fmi2OK, as pythonfmu offers no safe way to return fmi2Error there;
- wraps the subclass's ``step(t, h)``: a :class:`DomainError`, any other exception, or
  a non-finite output, makes ``fmi2DoStep`` return ``fmi2Discard`` (the FMI 2.0 status
  for "the slave could not complete the step", e.g. a function outside its domain)
  after logging, at error level, what happened and at which time; the outputs keep
  their last good values, so no output is ever NaN or inf.

The slave files import everything from here: the variable constructors,
:class:`DomainError`, :class:`DefaultExperiment` (re-exported from pythonfmu) and
``GyrobotSlave.warn(message)`` for warnings, so the same slave file also runs on the
FMI 3.0 base. The build step reads ``INTERFACE`` and ``OUTPUT_DEPENDENCIES`` to write
units, ranges and the ModelStructure into ``modelDescription.xml`` (pythonfmu leaves
them out).
"""

from __future__ import annotations

import importlib

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

try:  # part of the gyrobot package: fmus.runtime.core
    from . import core as _core
except ImportError:  # inside an FMU: <prefix>slavebase -> <prefix>slavecore (see core)
    _core = importlib.import_module(__name__.rsplit("slavebase", 1)[0] + "slavecore")

Var = _core.Var
DomainError = _core.DomainError
parameter, choice = _core.parameter, _core.choice
real_input, real_output, integer_output = _core.real_input, _core.real_output, _core.integer_output

__all__ = ["DefaultExperiment", "DomainError", "GyrobotSlave", "Var", "choice",
           "integer_output", "parameter", "real_input", "real_output"]

_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String}


class GyrobotSlave(_core.SlaveCore, Fmi2Slave):
    """Base of the four gyrobot slaves. Call order (FMI 2.0 CS):

    ``__init__`` (instantiate) -> ``setup_experiment`` -> ``enter_initialization_mode``
    -> parameters and inputs set by the host -> ``exit_initialization_mode`` (checks,
    then the subclass's ``initialise()``) -> repeated ``do_step`` (the subclass's
    ``step(t, h)``) -> ``terminate``. Subclass contract: see
    :class:`fmus.runtime.core.SlaveCore`.
    """

    ERROR, WARNING = Fmi2Status.error, Fmi2Status.warning

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._declare_interface(_TYPES, Fmi2Causality, Fmi2Variability)

    def log(self, msg, status=Fmi2Status.ok, category=None, debug=None):
        """Log ``msg`` with '%' escaped: an FMI 2.0 host formats the message it receives as
        a printf format (fmi2CallbackLogger is variadic, and pythonfmu passes the text as
        the format with no arguments), so a '%' in the text -- e.g. a user's String
        parameter value quoted in a rejection -- would be read as a conversion: garbled
        text, or a crash for '%s' / '%n'.

        Parameters
        ----------
        msg : object
            The message (``str(msg)``, each '%' doubled).
        status : Fmi2Status
            Its level (default ok).
        category : str or None
            Its log category; None: pythonfmu derives it from ``status``.
        debug : None
            Passed on to pythonfmu (deprecated there: not None only prints a warning).
        """
        super().log(str(msg).replace("%", "%%"), status, category, debug)

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        """Keep the start time (fmi2SetupExperiment; pythonfmu passes ``startTime`` only).

        Parameters
        ----------
        start_time : float
            The experiment's start time [s], stored as ``self.start_time``.
        stop_time, tolerance : float or None
            Ignored.
        """
        self.start_time = float(start_time)
