"""Rollback of an FMU instance: save, restore and free its FMU state (FMI 2.0
``fmi2GetFMUstate`` / ``fmi2SetFMUstate`` / ``fmi2FreeFMUstate``, FMI 3.0 ``...FMUState``).

:class:`FMUState` is a mixin of :class:`~orchestrator.cosim.fmi2.FMUInstance` (so of the
FMI 2.0 and the FMI 3.0 slave). Like every other call of those classes, the functions are
taken raw from the FMU's library with gyrobot's own prototypes
(:data:`STATE_PROTOTYPES`), on the instance handle fmpy created. A state is an opaque
``ctypes.c_void_p``: :meth:`FMUState.get_state` makes one, :meth:`FMUState.set_state`
restores it (any number of times), :meth:`FMUState.free_state` releases it once.
The master's variable communication step (``simulation.step_control``) and the
algebraic-loop iteration redo a step this way.
"""

from __future__ import annotations

import ctypes

from orchestrator.cosim.slave import ERROR
from orchestrator.errors import SlaveError

_P = ctypes.POINTER
#: the FMU state functions of FMI 2.0 and FMI 3.0 (same arguments; FMI 3.0 spells "State")
STATE_PROTOTYPES = {
    f"{fmi}{verb}{noun}": (ctypes.c_int, [ctypes.c_void_p, ctypes.c_void_p if verb == "Set"
                                          else _P(ctypes.c_void_p)])
    for fmi, noun in (("fmi2", "FMUstate"), ("fmi3", "FMUState"))
    for verb in ("Get", "Set", "Free")
}


class FMUState:
    """The FMU state methods of an FMU instance (which provides ``FMI``, ``model``,
    ``name``, ``_fmu``, ``_handle``, ``_fns`` and ``_check``)."""

    @property
    def can_get_set_state(self) -> bool:
        """Whether the FMU declares canGetAndSetFMUstate (FMI 3.0: canGetAndSetFMUState)."""
        return bool(self.model.capabilities.get("canGetAndSetFMUstate", False))

    def get_state(self) -> ctypes.c_void_p:
        """Save the instance's state (fmi2GetFMUstate / fmi3GetFMUState).

        Returns
        -------
        ctypes.c_void_p
            A new FMU state: pass it to :meth:`set_state` (any number of times) and once to
            :meth:`free_state`.

        Raises
        ------
        SlaveError
            The FMU does not declare it can (:attr:`can_get_set_state`), or it returned a
            status above warning.
        """
        self._require_state("get")
        state = ctypes.c_void_p()
        self._state_call("Get", ctypes.byref(state))
        return state

    def set_state(self, state: ctypes.c_void_p) -> None:
        """Restore a state of :meth:`get_state` (fmi2SetFMUstate / fmi3SetFMUState).

        Parameters
        ----------
        state : ctypes.c_void_p
            From :meth:`get_state` of this instance, not yet freed.

        Raises
        ------
        SlaveError
            As :meth:`get_state`.
        """
        self._require_state("set")
        self._state_call("Set", state)

    def free_state(self, state: ctypes.c_void_p) -> None:
        """Release a state of :meth:`get_state` (fmi2FreeFMUstate / fmi3FreeFMUState).

        Parameters
        ----------
        state : ctypes.c_void_p
            From :meth:`get_state` of this instance; NULL afterwards (freeing a NULL state
            again is a no-op).

        Raises
        ------
        SlaveError
            The FMU returned a status above warning.
        """
        if state is not None and state.value is not None:
            self._state_call("Free", ctypes.byref(state))
            state.value = None

    def _state_call(self, verb: str, arg) -> None:
        name = f"{self.FMI}{verb}{'FMUstate' if self.FMI == 'fmi2' else 'FMUState'}"
        fn = self._fns.get(name)
        if fn is None:
            fn = self._fmu.dll[name]
            fn.restype, fn.argtypes = STATE_PROTOTYPES[name]
            self._fns[name] = fn
        self._check(name, fn(self._handle, arg))

    def _require_state(self, verb: str) -> None:
        if not self.can_get_set_state:
            raise SlaveError(self.name, f"{verb} the FMU state", ERROR,
                             "the FMU does not declare canGetAndSetFMUstate: it cannot roll "
                             "back a step")
