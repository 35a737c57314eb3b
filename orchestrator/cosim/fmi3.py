"""One FMI 3.0 Co-Simulation FMU instance behind the master's
:class:`~orchestrator.cosim.slave.Slave` protocol
(the FMI 2.0 one is :class:`~orchestrator.cosim.fmi2.FMUSlave`).

fmpy's :class:`fmpy.fmi3.FMU3Slave` loads the shared library (its public ``dll`` and
``freeLibrary``); this class calls the raw ``fmi3*`` functions itself, with gyrobot's own
prototypes (:data:`FMI3_PROTOTYPES`), as ``FMUSlave`` does for FMI 2.0:

- ``fmi3InstantiateCoSimulation`` with ``eventModeUsed = earlyReturnAllowed = false``, no
  intermediate-update callback and a log-message callback that keeps each instance's
  messages in :attr:`messages` (``instanceEnvironment`` is the instance's key);
- ``setup_experiment(start, stop)`` only stores the times: FMI 3.0 passes them to
  ``fmi3EnterInitializationMode`` (no tolerance, stop time defined);
- ``exit_initialization_mode`` treats an error-level message logged during
  ``fmi3ExitInitializationMode`` as ``fmi3Error`` (gyrobot's pythonfmu3 FMUs reject an
  initialisation that way while returning fmi3OK; see docs/fmu-conventions.md);
- :meth:`bind` fixes ``fmi3GetFloat64``/``fmi3SetFloat64`` (Real), ``fmi3GetInt32``/
  ``fmi3SetInt32`` (Integer) and ``fmi3GetBoolean``/``fmi3SetBoolean`` (Boolean) calls on
  ctypes arrays that share memory with the master's numpy buffers, allocated once. A
  Boolean is one byte (``fmi3Boolean`` = C ``bool``) while the master's integer buffers
  are int32, so Booleans go through one extra preallocated ``bool`` array each way (one
  numpy copy per call);
- ``do_step(t, h, 1)`` calls ``fmi3DoStep`` with preallocated output flags. The FMI 3.0
  status codes are the master's (0 ok ... 4 fatal). ``terminateSimulation = true`` ends
  the run at that step whatever the status (gyrobot's FMUs return it with fmi3Discard and
  an error-level message that names what happened); an ``earlyReturn`` (not allowed here)
  is reported as an error;
- after ``fmi3Fatal`` no further call is made, ``fmi3FreeInstance`` included (pythonfmu3
  0.3.4 releases objects twice there after a Python exception, which is always Fatal).

Model descriptions of both versions are read by
:func:`orchestrator.system.modelinfo.read_model_info`:
``Float64`` is the master's ``Real`` channel and ``Int32`` its ``Integer`` one; the
independent variable ``time`` keeps causality ``independent`` and is never connected.
"""

from __future__ import annotations

import ctypes
import functools
import os

import numpy as np

from orchestrator.cosim import fmulog
from orchestrator.cosim.fmi2 import FMUInstance
from orchestrator.cosim.native.lib import FMI3, FMI3_GET_BOOLEAN, FMI3_SET_BOOLEAN
from orchestrator.cosim.slave import DISCARD, ERROR, FATAL, WARNING
from orchestrator.cosim.valuecalls import (
    FMI3_VALUE_TYPES,
    as_value,
    fmi3_value_prototypes,
    get_element,
    raw_get,
    raw_set,
    set_elements,
)
from orchestrator.errors import SlaveError
from orchestrator.system.modelinfo import ModelInfo

#: FMI 3.0 functions of each master type: (getter/setter suffix, ctypes element type)
FMI3_TYPES = {"Real": ("Float64", ctypes.c_double), "Integer": ("Int32", ctypes.c_int32),
              "Boolean": ("Boolean", ctypes.c_bool)}

_c, _P = ctypes, ctypes.POINTER
_inst, _vr, _st, _b = ctypes.c_void_p, _P(ctypes.c_uint), ctypes.c_int, ctypes.c_bool


def _prototypes() -> dict:
    """name -> (restype, argtypes) of each fmi3* function gyrobot calls (fmi3Functions.h);
    the callback types are fmpy's public ones."""
    from fmpy.fmi3 import fmi3IntermediateUpdateCallback, fmi3LogMessageCallback

    return {
        "fmi3InstantiateCoSimulation": (_inst, [
            _c.c_char_p, _c.c_char_p, _c.c_char_p, _b, _b, _b, _b, _vr, _c.c_size_t,
            _c.c_void_p, fmi3LogMessageCallback, fmi3IntermediateUpdateCallback]),
        "fmi3EnterInitializationMode": (_st, [_inst, _b, _c.c_double, _c.c_double, _b,
                                              _c.c_double]),
        "fmi3ExitInitializationMode": (_st, [_inst]),
        "fmi3Terminate": (_st, [_inst]),
        "fmi3FreeInstance": (None, [_inst]),
        "fmi3DoStep": (_st, [_inst, _c.c_double, _c.c_double, _b, _P(_b), _P(_b), _P(_b),
                             _P(_c.c_double)]),
        **{f"fmi3{verb}{typ}": (_st, [_inst, _vr, _c.c_size_t, _P(ctype), _c.c_size_t])
           for verb in ("Get", "Set")
           for typ, ctype in (("Float64", _c.c_double), ("Int32", _c.c_int32),
                              ("Boolean", _b))},
        **fmi3_value_prototypes(_inst, _vr, _st),  # String, Binary, Float32, Int8 ...
    }


class _Prototypes(dict):
    """:func:`_prototypes`, built at the first use (fmpy imported then)."""

    def __missing__(self, name):
        self.update(_prototypes())
        return dict.__getitem__(self, name)


#: name -> (restype, argtypes) of each fmi3* function gyrobot calls
FMI3_PROTOTYPES = _Prototypes()


class FMU3Slave(FMUInstance):
    """One instance of an FMI 3.0 Co-Simulation FMU, loaded with fmpy (parameters:
    :class:`~orchestrator.cosim.fmi2.FMUInstance`)."""

    FMI, VERSION, VERSION_PREFIX = "fmi3", "3.0", "3."
    PROTOTYPES = FMI3_PROTOTYPES

    def __init__(self, name: str, path: str, model: ModelInfo, unzip_dir: str | None = None):
        super().__init__(name, path, model, unzip_dir)
        self._start, self._stop = 0.0, None

    # -- life cycle ----------------------------------------------------------------------------
    def _check(self, call: str, status) -> None:
        if status is not None and status > WARNING:
            if status == FATAL:
                self._state = "fatal"
            raise SlaveError(self.name, call, status, self.last_error())

    def instantiate(self) -> None:
        from fmpy.fmi3 import FMU3Slave as _FMU3Slave
        from fmpy.fmi3 import fmi3IntermediateUpdateCallback, fmi3ValueReference

        self._fmu = _FMU3Slave(guid=self.model.guid, unzipDirectory=self.unzip_dir,
                               modelIdentifier=self.model.capabilities["modelIdentifier"],
                               instanceName=self.name)
        self._no_update = fmi3IntermediateUpdateCallback()  # NULL: no intermediate updates
        self._no_vrs = (fmi3ValueReference * 0)()
        resources = os.path.join(self.unzip_dir, "resources") + os.path.sep
        inst = self._raw("fmi3InstantiateCoSimulation")(
            self.name.encode("utf-8"), self.model.guid.encode("utf-8"),
            resources.encode("utf-8"), False, True, False, False, self._no_vrs, 0,
            self._key, fmulog.fmi3_logger(), self._no_update)
        if not inst:
            self._state = "fatal"  # no instance to free
            raise SlaveError(self.name, "fmi3InstantiateCoSimulation", FATAL,
                             self.last_error() or "returned NULL")
        self._handle = ctypes.c_void_p(inst)
        self._state = "instantiated"
        # fmi3DoStep's output arguments, allocated once
        self._event, self._terminate, self._early = (ctypes.c_bool(), ctypes.c_bool(),
                                                     ctypes.c_bool())
        self._last_time = ctypes.c_double()
        self.bind([], None, [], None, [], None, [], None)

    def setup_experiment(self, start: float, stop: float) -> None:
        """Store the times: FMI 3.0 has no fmi2SetupExperiment, they go to
        :meth:`enter_initialization_mode` (fmi3EnterInitializationMode).

        Parameters
        ----------
        start : float
            Start time [s].
        stop : float or None
            Stop time [s]; None: no stop time defined.
        """
        self._start, self._stop = float(start), None if stop is None else float(stop)

    def enter_initialization_mode(self) -> None:
        f = self._raw("fmi3EnterInitializationMode")
        stop = self._stop
        self._check("fmi3EnterInitializationMode",
                    f(self._handle, False, 0.0, self._start, stop is not None,
                      0.0 if stop is None else stop))
        self._state = "initialization"

    def set_value(self, name: str, value) -> None:
        """Set one variable by name (one fmi3Set* call of its type).

        Parameters
        ----------
        name : str
            The variable's name.
        value : float, int, bool, str or bytes
            Converted to the variable's type (``float``, ``int``, ``bool``, UTF-8 text;
            a Binary as bytes or hexadecimal text).

        Raises
        ------
        KeyError
            No variable ``name`` in the model description.
        SlaveError
            An array or Clock, or the FMU returned a status above warning.
        """
        var = self.model.variables[name]
        vr = (ctypes.c_uint * 1)(var.vr)
        if var.element is not None:  # one element of an array: the array set whole
            suffix = FMI3_VALUE_TYPES.get(var.type, FMI3_TYPES.get(var.type, ("?",)))[0]
            self._check(f"fmi3Set{suffix} ({name}={value!r})", set_elements(
                self, var.type, var.vr, var.element[1],
                {var.element[0]: as_value(var.type, value)}))
            return
        if var.type in FMI3_TYPES:
            suffix, ctype = FMI3_TYPES[var.type]
            cast = float if var.type == "Real" else int if var.type == "Integer" else bool
            arr = (ctype * 1)(cast(value))
        elif var.type in FMI3_VALUE_TYPES:
            suffix = FMI3_VALUE_TYPES[var.type][0]
            self._check(f"fmi3Set{suffix} ({name}={value!r})",
                        raw_set(self, var.type, [var.vr], [as_value(var.type, value)]))
            return
        else:
            raise SlaveError(self.name, f"set {name}", ERROR,
                             f"{var.type} variables cannot be set by the master")
        st = self._raw(f"fmi3Set{suffix}")(self._handle, vr, 1, arr, 1)
        self._check(f"fmi3Set{suffix} ({name}={value!r})", st)

    def get_value(self, name: str):
        """Read one variable by name (one fmi3Get* call of its type).

        Parameters
        ----------
        name : str
            The variable's name.

        Returns
        -------
        float, int, bool, str or bytes
            By the variable's type (a NULL String reads as ``""``, a Binary as bytes).

        Raises
        ------
        KeyError
            No variable ``name`` in the model description.
        SlaveError
            An array or Clock, or the FMU returned a status above warning.
        """
        var = self.model.variables[name]
        vr = (ctypes.c_uint * 1)(var.vr)
        if var.element is not None:  # one element of an array: the array read whole
            suffix = FMI3_VALUE_TYPES.get(var.type, FMI3_TYPES.get(var.type, ("?",)))[0]
            st, value = get_element(self, var)
            self._check(f"fmi3Get{suffix} ({name})", st)
            return value
        if var.type in FMI3_TYPES:
            suffix, ctype = FMI3_TYPES[var.type]
            out = (ctype * 1)()
        elif var.type in FMI3_VALUE_TYPES:
            st, values = raw_get(self, var.type, [var.vr])
            self._check(f"fmi3Get{FMI3_VALUE_TYPES[var.type][0]} ({name})", st)
            return values[0]
        else:
            raise SlaveError(self.name, f"get {name}", ERROR,
                             f"{var.type} variables cannot be read by the master")
        self._check(f"fmi3Get{suffix} ({name})",
                    self._raw(f"fmi3Get{suffix}")(self._handle, vr, 1, out, 1))
        return {"Real": float, "Integer": int, "Boolean": bool}[var.type](out[0])

    # -- the stepping side ---------------------------------------------------------------------
    def _call(self, side, verb, typ, vrs, buf, keep):
        """One bound fmi3Get*/fmi3Set* call of ``vrs`` on the numpy ``buf`` (float64 or
        int32); fmi3Boolean is a C bool, copied through a bool array of its own."""
        n = len(vrs)
        fn = self._raw(f"fmi3{verb}{FMI3_TYPES[typ][0]}")
        if typ != "Boolean":  # float64 / int32 on both sides: the buffer itself
            vals = np.ctypeslib.as_ctypes(buf)
            keep.append(vals)
            self._native_spec(side, fn, vrs, ctypes.addressof(vals), FMI3)
            return functools.partial(fn, self._handle, vrs, n, vals, n)
        bools = (ctypes.c_bool * n)()
        bview = np.ctypeslib.as_array(bools)
        keep += [bools, bview, buf]
        self._native_spec(side, fn, vrs, buf.ctypes.data,
                    FMI3_SET_BOOLEAN if side == "push" else FMI3_GET_BOOLEAN,
                    ctypes.addressof(bools))
        call = functools.partial(fn, self._handle, vrs, n, bools, n)
        return _bool_push(call, bview, buf) if side == "push" else _bool_pull(call, bview, buf)

    def native_calls(self) -> dict | None:
        """As :meth:`FMUInstance.native_calls`, with fmi3DoStep's output flags and
        this instance's message list (a set terminateSimulation or earlyReturn ends the
        compiled loop's chunk, and :meth:`step_flags_status` gives the status)."""
        out = super().native_calls()
        if out is not None:
            out.update(fmi3=True, messages=self.messages,
                       flags=tuple(ctypes.addressof(x) for x in
                                   (self._event, self._terminate, self._early,
                                    self._last_time)))
        return out

    def _make_do_step(self):
        raw = self._raw("fmi3DoStep")
        inst = self._handle
        event, terminate, early, last = (self._event, self._terminate, self._early,
                                         self._last_time)
        refs = tuple(ctypes.byref(x) for x in (event, terminate, early, last))
        step = functools.partial(raw, inst)
        messages = self.messages

        def do_step(t, h, no_set_prior=1):
            seen = len(messages)
            st = step(t, h, no_set_prior, *refs)
            if terminate.value or early.value:
                return self.step_flags_status(st, t, h, seen)
            if st == FATAL:
                self._state = "fatal"
            return st

        return do_step

    def end_requested(self, t: float, h: float) -> float | None:
        """After a step that returned Discard: ``t + h`` [s] if fmi3DoStep set
        terminateSimulation (without earlyReturn), else None."""
        return t + h if self._terminate.value and not self._early.value else None

    def step_flags_status(self, st: int, t: float, h: float, seen: int) -> int:
        """The status of a step after which fmi3DoStep set terminateSimulation or
        earlyReturn: the run ends at this step.

        Parameters
        ----------
        st : int
            The status fmi3DoStep returned.
        t, h : float
            The step's communication point and size [s].
        seen : int
            The number of messages in :attr:`messages` before the step.

        Returns
        -------
        int
            ``st`` if Fatal (the instance is then marked fatal); for terminateSimulation
            at least DISCARD (a message is added if the step logged no warning or worse);
            for an earlyReturn at least ERROR, with a message naming the times.
        """
        if st == FATAL:
            self._state = "fatal"
            return st
        if self._terminate.value:
            if not any(s >= WARNING for s, _c, _t in self.messages[seen:]):
                self.messages.append((DISCARD, "gyrobot", f"fmi3DoStep at t={t!r} s set "
                                                          f"terminateSimulation"))
            return max(st, DISCARD)
        self.messages.append((ERROR, "gyrobot", f"fmi3DoStep at t={t!r} s returned early "
                                                f"(lastSuccessfulTime="
                                                f"{self._last_time.value!r} s, step to "
                                                f"{t + h!r} s) although earlyReturnAllowed "
                                                f"is false"))
        return max(st, ERROR)


def _bool_pull(call, bools, out):
    def pull():
        st = call()
        np.copyto(out, bools, casting="unsafe")
        return st

    return pull


def _bool_push(call, bools, src):
    def push():
        np.not_equal(src, 0, out=bools)
        return call()

    return push


__all__ = ["FMI3_TYPES", "FMU3Slave"]
