"""FMI 3.0 flavour of :mod:`fmus.runtime.fmi2`, built on ``pythonfmu3``'s ``Fmi3Slave``.

Same public names (:class:`GyrobotSlave`, :class:`DomainError`, :class:`Var`,
:func:`parameter`, :func:`choice`, :func:`real_input`, :func:`real_output`,
:func:`integer_output`, :class:`DefaultExperiment` -- here pythonfmu3's --,
``GyrobotSlave.warn``) and the same behaviour as the FMI 2.0 base, so one slave file
(``<name>_fmu.py``) serves both standards; the version-independent part, including the
safety contract (no exception ever reaches pythonfmu3), is :mod:`fmus.runtime.core`.
Runtime code of an FMU: standard library and ``pythonfmu3`` only. ``fmus/builder/fmi3.py``
ships it inside each FMI 3.0 FMU as ``<name>_slavebase.py`` (with the core as
``<name>_slavecore.py``) and binds the slave file's ``<name>_slavebase`` import to it.

FMI 3.0 differences handled here:

- types: Real -> ``Float64``, Integer -> ``Int32`` (Boolean, String unchanged);
- the independent variable ``time`` (value reference 0) that FMI 3.0 requires; it
  holds the time of the current communication point;
- ``fmi3DoStep`` returns ``fmi3Discard`` (with ``terminateSimulation=true``: the
  refusal is final) for a :class:`DomainError`, any other exception or a non-finite
  output, after logging at error level; outputs keep their last good values. After a
  rejected initialisation (logged at error level; ``fmi3ExitInitializationMode``
  returns fmi3OK) every ``fmi3DoStep`` returns the same;
- pythonfmu3 calls ``set_float64``/``get_float64``/``set_int32``/``get_int32``; they are
  routed through ``set_real``/``get_real``/``set_integer``/``get_integer`` so a slave
  that overrides the FMI 2.0 names (the controller invalidates a cache in
  ``set_real``) behaves the same;
- pythonfmu3 (0.3.4) drops the ``startTime`` of ``fmi3EnterInitializationMode``: the
  slave initialises at ``t = 0``; if the first ``fmi3DoStep`` starts at another time
  ``t0``, the slave initialises again at ``t0`` before that step (a warning is logged;
  a rejection there is handled like one at initialisation), so every output from the
  first step on equals the FMI 2.0 FMU's. Only the outputs read between initialisation
  and the first step assume ``t0 = 0``.
"""

from __future__ import annotations

import importlib

from pythonfmu3 import (
    Boolean,
    DefaultExperiment,
    Float64,
    Fmi3Causality,
    Fmi3Slave,
    Fmi3Status,
    Fmi3StepResult,
    Fmi3Variability,
    Int32,
    String,
)

try:  # part of the gyrobot package: fmus.runtime.core
    from . import core as _core
except ImportError:  # inside an FMU: <prefix>slavebase -> <prefix>slavecore (see core)
    _core = importlib.import_module(__name__.rsplit("slavebase", 1)[0] + "slavecore")

Var = _core.Var
DomainError = _core.DomainError
parameter, choice = _core.parameter, _core.choice
real_input, real_output, integer_output = _core.real_input, _core.real_output, _core.integer_output

__all__ = ["DefaultExperiment", "DomainError", "Fmi3Slave", "GyrobotSlave", "Var", "choice",
           "integer_output", "parameter", "real_input", "real_output"]

_TYPES = {"Real": Float64, "Integer": Int32, "Boolean": Boolean, "String": String}
_CLASS_METADATA = ("author", "license", "description", "default_experiment")


class GyrobotSlave(_core.SlaveCore, Fmi3Slave):
    """Base of the four gyrobot slaves, FMI 3.0 CS. Call order:

    ``__init__`` (instantiate) -> ``enter_initialization_mode`` -> parameters and
    inputs set by the host -> ``exit_initialization_mode`` (checks, then the subclass's
    ``initialise()``) -> repeated ``do_step`` (the subclass's ``step(t, h)``) ->
    ``terminate``. Subclass contract: see :class:`fmus.runtime.core.SlaveCore`.
    """

    ERROR, WARNING = Fmi3Status.error, Fmi3Status.warning

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        cls = type(self)
        for attr in _CLASS_METADATA:  # Fmi3SlaveBase.__init__ resets them to None
            setattr(self, attr, getattr(cls, attr, None))
        self.time = 0.0
        time = Float64("time", causality=Fmi3Causality.independent,
                       variability=Fmi3Variability.continuous, description="simulation time")
        self.register_variable(time)
        self._declare_interface(_TYPES, Fmi3Causality, Fmi3Variability)
        self._real_at[time.value_reference] = (_core._ATTR, "time")  # readable, never set
        self._stepped = False

    # -- FMI life cycle ---------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        """Set the start time and ``time`` (FMI 2.0's call: pythonfmu3 never makes it
        for an FMI 3.0 FMU; tests and the FMI 2.0 interface do).

        Parameters
        ----------
        start_time : float
            The start time [s].
        stop_time, tolerance : float or None
            Ignored.
        """
        self.start_time = float(start_time)
        self.time = self.start_time

    def exit_initialization_mode(self):
        self.time = self.start_time
        super().exit_initialization_mode()

    def do_step(self, current_time, step_size):
        """fmi3DoStep: the subclass's ``step`` (re-initialising first at ``current_time``
        if the first step does not start at the assumed start time; see the module
        docstring).

        Parameters
        ----------
        current_time : float
            The communication point the step starts from [s].
        step_size : float
            The communication step size [s].

        Returns
        -------
        Fmi3StepResult
            Status ok (``time`` set to the step's end), or discard with
            ``terminateSimulation`` after a refused step or a rejected initialisation.
        """
        if self.failure is None and not self._stepped and current_time != self.start_time:
            # pythonfmu3 does not pass fmi3EnterInitializationMode's startTime on
            self.warn(self._where(current_time) + f"first step starts at {current_time!r} s, "
                      f"not at the assumed start time {self.start_time!r} s: initialising "
                      f"again at {current_time!r} s")
            self.start_time = self.time = float(current_time)
            problems = self._initialise_problems()  # never raises
            if problems:
                self._reject_initialisation(problems)
        self._stepped = True
        if super().do_step(current_time, step_size):
            self.time = current_time + step_size
            return Fmi3StepResult(status=Fmi3Status.ok)
        return Fmi3StepResult(status=Fmi3Status.discard, terminateSimulation=True)

    # -- the FMI 3.0 accessors, on the FMI 2.0-named ones of the core (a slave may
    # override those; value references and values come as lists) ----------------------
    def set_float64(self, vrs, values):
        """fmi3SetFloat64: :meth:`SlaveCore.set_real`."""
        self.set_real(vrs, values)

    def get_float64(self, vrs):
        """fmi3GetFloat64: :meth:`SlaveCore.get_real`."""
        return self.get_real(vrs)

    def set_int32(self, vrs, values):
        """fmi3SetInt32: :meth:`SlaveCore.set_integer`."""
        self.set_integer(vrs, values)

    def get_int32(self, vrs):
        """fmi3GetInt32: :meth:`SlaveCore.get_integer`."""
        return self.get_integer(vrs)

