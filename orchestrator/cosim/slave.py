"""The master's view of one co-simulation slave: the :class:`Slave` protocol and the FMI
status codes.

The implementations: :class:`~orchestrator.cosim.fmi2.FMUSlave` (FMI 2.0 CS),
:class:`~orchestrator.cosim.fmi3.FMU3Slave` (FMI 3.0 CS) and
:class:`~orchestrator.cosim.mock.MockSlave` (plain Python, for tests of the algorithm).
"""

from __future__ import annotations

from orchestrator.errors import status_name
from orchestrator.system.modelinfo import ModelInfo

#: FMI status codes (FMI 2.0 and 3.0 share them); their names: :func:`status_name`
OK, WARNING, DISCARD, ERROR, FATAL, PENDING = range(6)

#: the bound calls of a slave, by side (:meth:`Slave.bind`)
SIDES = ("push", "pull", "pull_recorded")


def ok() -> int:
    """A bound call that moves nothing: returns :data:`OK`."""
    return OK


class Slave:
    """One instance seen by the master (libcosim's ``include/cosim/slave.hpp``).

    Call sequence::

        instantiate
        bind                          (once, before setup; again only with the same buffers)
        setup_experiment(start, stop)
        enter_initialization_mode
        set_value* get_value* push* pull* pull_recorded*
        exit_initialization_mode
        ( push | do_step | pull | pull_recorded )*     the stepping loop
        terminate
        free

    The set-up side (``instantiate`` ... ``exit_initialization_mode``, ``set_value``,
    ``get_value``, ``terminate``) may use names and be slow; it raises
    :class:`~orchestrator.errors.SlaveError` on a status above warning. The stepping side
    (``push``, ``pull``, ``pull_recorded``, ``do_step``) is set by :meth:`bind`, takes no
    names, builds nothing and returns the FMI status (0 ok ... 4 fatal): for an FMU the
    raw ``fmi2SetReal``/``fmi2DoStep``/``fmi2GetReal`` ctypes functions bound to ctypes
    arrays sharing memory with the master's numpy buffers.

    Log messages of the FMU are kept per instance in :attr:`messages` as
    ``(status, category, text)``, so that a failure names the FMU's own words.
    """

    name: str
    model: ModelInfo
    messages: list

    # -- set-up side ---------------------------------------------------------------------------
    def instantiate(self) -> None:
        """Load and instantiate. Precondition: a fresh slave (or freed: not allowed)."""

    def setup_experiment(self, start: float, stop: float) -> None:
        """Set the experiment's time span. Precondition: instantiated.

        Parameters
        ----------
        start, stop : float
            Start and stop time of the experiment [s].
        """

    def enter_initialization_mode(self) -> None:
        """Precondition: after :meth:`setup_experiment`."""

    def exit_initialization_mode(self) -> None:
        """Precondition: in initialisation mode; afterwards the slave steps."""

    def set_value(self, name: str, value) -> None:
        """Set one variable by name. Precondition: instantiated, not terminated.

        Parameters
        ----------
        name : str
            The variable's name in the model description.
        value : float, int, bool or str
            The new value, of the variable's type, in its declared unit.

        Raises
        ------
        SlaveError
            If the slave reports a status above warning.
        """

    def get_value(self, name: str):
        """Read one variable by name. Precondition: instantiated, not terminated.

        Parameters
        ----------
        name : str
            The variable's name in the model description.

        Returns
        -------
        float, int, bool or str
            Its current value, in its declared unit.

        Raises
        ------
        SlaveError
            If the slave reports a status above warning.
        """

    def terminate(self) -> None:
        """End the simulation. Precondition: initialised; no-op otherwise."""

    def free(self) -> None:
        """Release the instance (and its files). Allowed in any state, also after a
        failure; no call of the slave is allowed afterwards."""

    def bind(self, pull_real, pull_real_buf, pull_int, pull_int_buf,
             push_real, push_real_buf, push_int, push_int_buf,
             rec_real=(), rec_real_buf=None, rec_int=(), rec_int_buf=None) -> None:
        """Fix the variables moved each step. Precondition: instantiated.

        Parameters
        ----------
        pull_real, pull_int : list of str
            Connected outputs read by :meth:`pull` (Reals; Integers then Booleans).
        pull_real_buf, pull_int_buf : numpy.ndarray or None
            Where :meth:`pull` writes them (float64 / int32).
        push_real, push_int : list of str
            Inputs written by :meth:`push` from ``push_real_buf`` / ``push_int_buf``.
        rec_real, rec_int : list of str
            Recorded-only outputs (recorded, connected to nothing), read by
            :meth:`pull_recorded` into ``rec_real_buf`` / ``rec_int_buf``.
        """

    def bind_values(self, pull, pull_buf, push, push_buf, rec=(), rec_buf=None) -> None:
        """Add the variables of the value store (types other than Real, Integer, Boolean:
        :data:`~orchestrator.system.modelinfo.VALUE_TYPES`) to the calls :meth:`bind`
        fixed. Precondition: bound. This default moves them one by one with
        :meth:`get_value` / :meth:`set_value` (a :class:`~orchestrator.errors.SlaveError`
        becomes its status and message); FMUs make raw calls instead.

        Parameters
        ----------
        pull, push, rec : list of str
            Connected outputs read by :meth:`pull`, inputs written by :meth:`push`,
            recorded-only outputs read by :meth:`pull_recorded`.
        pull_buf, push_buf, rec_buf : numpy.ndarray or None
            Object arrays (views of the value store) of their Python values.
        """
        from orchestrator.errors import SlaveError

        def guarded(fn):
            def call():
                try:
                    return fn()
                except SlaveError as exc:
                    self.messages.append((exc.status, "gyrobot", exc.message))
                    return exc.status
            return call

        def getter(names, buf):
            def get():
                for i, n in enumerate(names):
                    buf[i] = self.get_value(n)
                return OK
            return guarded(get)

        def setter(names, buf):
            def put():
                for i, n in enumerate(names):
                    self.set_value(n, buf[i])
                return OK
            return guarded(put)

        self.add_calls(getter(pull, pull_buf) if pull else None,
                       setter(push, push_buf) if push else None,
                       getter(rec, rec_buf) if rec else None)

    def add_calls(self, pull=None, push=None, pull_recorded=None) -> None:
        """Append one call to each of :meth:`pull`, :meth:`push`, :meth:`pull_recorded`
        (None: that side unchanged); the side then returns the worst status of its
        calls."""
        for side, extra in (("pull", pull), ("push", push), ("pull_recorded", pull_recorded)):
            if extra is not None:
                setattr(self, side, _both(getattr(self, side), extra))

    # -- stepping side: set by bind() ----------------------------------------------------------
    def push(self) -> int:
        """Write the bound inputs from their buffers. Precondition: bound."""
        return OK

    def pull(self) -> int:
        """Read the bound connected outputs into their buffers. Precondition: bound."""
        return OK

    def pull_recorded(self) -> int:
        """Read the bound recorded-only outputs. Precondition: bound."""
        return OK

    def do_step(self, t: float, h: float, no_set_prior: int = 1) -> int:
        """One communication step. Precondition: initialised (after
        :meth:`exit_initialization_mode`).

        Parameters
        ----------
        t : float
            The current communication point [s].
        h : float
            The communication step size [s].
        no_set_prior : int
            FMI 2.0's ``noSetFMUStatePriorToCurrentPoint`` (1: no rollback).

        Returns
        -------
        int
            The FMI status (:data:`OK` ... :data:`FATAL`); never raises.
        """
        return OK

    def end_requested(self, t: float, h: float) -> float | None:
        """After a :meth:`do_step` from ``t`` over ``h`` [s] that returned :data:`DISCARD`:
        the time [s] up to which the FMU computed if it asks the run to end there (FMI
        2.0 ``fmi2Terminated``, FMI 3.0 ``terminateSimulation``), else None
        (:mod:`orchestrator.cosim.ending`). This one never asks."""
        return None

    def last_error(self) -> str:
        """The most recent message of level warning or worse, else the last message."""
        for status, _category, text in reversed(self.messages):
            if status >= WARNING:
                return text
        return self.messages[-1][2] if self.messages else ""


def _both(first, second):
    """One call making ``first`` then ``second``, returning the worse status."""
    if first is ok:
        return second

    def run():
        a = first()
        b = second()
        return a if a > b else b

    return run


__all__ = ["DISCARD", "ERROR", "FATAL", "OK", "PENDING", "SIDES", "WARNING", "Slave", "ok",
           "status_name"]

