"""FMI 2.0 Co-Simulation FMU instances behind the :class:`~orchestrator.cosim.slave.Slave`
protocol, and what they share with the FMI 3.0 ones (:mod:`orchestrator.cosim.fmi3`).

fmpy loads the shared library (``fmpy.fmi2.FMU2Slave``: its public ``dll``,
``instantiate``, ``component`` and ``freeLibrary``); every other call is a raw ``fmi2*``
function taken from ``dll`` with gyrobot's own ctypes prototype (:data:`FMI2_PROTOTYPES`,
as fmpy's own ``fmi1.py`` does), so nothing here depends on fmpy's private attributes.
:meth:`FMUInstance.bind` fixes the stepping side's calls on ctypes arrays sharing memory
with the master's numpy buffers (:func:`bind_calls`) and records them for the compiled
loop (:meth:`FMUInstance.native_calls`).
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import importlib
import os
import shutil
import sys
import tempfile

import numpy as np

from orchestrator.cosim import fmulog
from orchestrator.cosim.fmustate import FMUState
from orchestrator.cosim.native.lib import FMI2
from orchestrator.cosim.slave import ERROR, FATAL, OK, SIDES, WARNING, Slave, ok
from orchestrator.errors import SlaveError
from orchestrator.system.modelinfo import ModelInfo

_c, _P = ctypes, ctypes.POINTER
_comp, _vr, _st = ctypes.c_void_p, _P(ctypes.c_uint), ctypes.c_int
#: name -> (restype, argtypes) of each fmi2* function gyrobot calls (fmi2Functions.h)
FMI2_PROTOTYPES = {
    "fmi2SetupExperiment": (_st, [_comp, _c.c_int, _c.c_double, _c.c_double, _c.c_int,
                                  _c.c_double]),
    "fmi2EnterInitializationMode": (_st, [_comp]),
    "fmi2ExitInitializationMode": (_st, [_comp]),
    "fmi2Terminate": (_st, [_comp]),
    "fmi2FreeInstance": (None, [_comp]),
    "fmi2DoStep": (_st, [_comp, _c.c_double, _c.c_double, _c.c_int]),
    "fmi2GetBooleanStatus": (_st, [_comp, _c.c_int, _P(_c.c_int)]),
    "fmi2GetRealStatus": (_st, [_comp, _c.c_int, _P(_c.c_double)]),
    **{f"fmi2{verb}{typ}": (_st, [_comp, _vr, _c.c_size_t, _P(ctype)])
       for verb in ("Get", "Set")
       for typ, ctype in (("Real", _c.c_double), ("Integer", _c.c_int),
                          ("Boolean", _c.c_int), ("String", _c.c_char_p))},
}


#: fmi2StatusKind values of fmi2GetBooleanStatus / fmi2GetRealStatus (fmi2FunctionTypes.h)
FMI2_LAST_SUCCESSFUL_TIME, FMI2_TERMINATED = 2, 3


def raw_function(dll, name: str, prototypes: dict):
    """A C function of a loaded library as a fresh, prototyped ctypes function object.

    Parameters
    ----------
    dll : ctypes.CDLL
        The loaded library (fmpy's own function objects for it are left untouched).
    name : str
        The C function's name, e.g. ``"fmi2DoStep"``.
    prototypes : dict
        Function name -> ``(restype, argtypes)``, e.g. :data:`FMI2_PROTOTYPES`.

    Returns
    -------
    ctypes function
        ``dll[name]`` with ``restype`` and ``argtypes`` set.

    Raises
    ------
    AttributeError
        The library has no function ``name``.
    KeyError
        ``name`` is not in ``prototypes``.
    """
    fn = dll[name]
    fn.restype, fn.argtypes = prototypes[name]
    return fn


#: the packages of the exporters whose FMUs run Python in the host's interpreter, which
#: each such FMU ships in its ``resources/`` (pythonfmu: FMI 2.0, pythonfmu3: FMI 3.0)
EXPORTERS = ("pythonfmu", "pythonfmu3")


def import_host_exporter(unzip_dir: str) -> None:
    """Before an FMU that ships an exporter's package (:data:`EXPORTERS`) is loaded in
    this process: import this environment's copy of that package, if it has one and the
    package is not imported yet.

    The FMU's slave module imports the package from the first folder of ``sys.path``
    that has it, and the FMU puts its own ``resources/`` first: imported from there, the
    FMU's copy (which lacks the exporter's builder binaries) would be what this
    interpreter's later ``import pythonfmu`` gets, and a ``pythonfmu.FmuBuilder`` would
    then build FMUs without binaries (seen: benchmarks/bench_fmi_cost.py after a run of
    gyrobot's FMUs in its process). The FMU then runs on this environment's copy, as in
    any host that imported the exporter before it. Where the exporter is not installed,
    the FMU's own copy serves.

    Parameters
    ----------
    unzip_dir : str
        The FMU's extracted folder.
    """
    for name in EXPORTERS:
        if name not in sys.modules and os.path.isdir(os.path.join(unzip_dir, "resources",
                                                                  name)):
            with contextlib.suppress(ImportError):
                importlib.import_module(name)


class FMUInstance(FMUState, Slave):
    """What the FMI 2.0 and FMI 3.0 slaves (:class:`FMUSlave`,
    :class:`~orchestrator.cosim.fmi3.FMU3Slave`) share: loading (version check,
    extraction, the message sink), the raw functions (:meth:`_raw`),
    ``exitInitializationMode``, ``terminate``, ``free``, ``mark_fatal``, the stepping
    side's :meth:`bind` and the FMU state (:class:`~orchestrator.cosim.fmustate.FMUState`).
    A subclass sets ``FMI`` (the function-name prefix),
    ``VERSION``/``VERSION_PREFIX`` (the model descriptions it loads), ``PROTOTYPES``, and
    provides ``instantiate`` (which sets ``_fmu`` and ``_handle``), ``_check``, ``_call``
    (one bound get/set call) and ``_make_do_step``.

    Parameters
    ----------
    name : str
        The instance name.
    path : str
        The ``.fmu`` file.
    model : ModelInfo
        Its model description.
    unzip_dir : str, optional
        Where it is extracted already (shared by the instances of one file); None:
        extracted here into a folder of its own, removed by :meth:`free`.

    Raises
    ------
    SlaveError
        The FMU's FMI version is not this class's, or it has no Co-Simulation interface.
    """

    FMI = "fmi2"
    VERSION = VERSION_PREFIX = "2.0"
    PROTOTYPES = FMI2_PROTOTYPES

    def __init__(self, name: str, path: str, model: ModelInfo, unzip_dir: str | None = None):
        from orchestrator.system.fmufile import (
            safe_extract as extract,  # refuses path traversal first
        )

        if not str(model.fmi_version).startswith(self.VERSION_PREFIX):
            raise SlaveError(name, "load", ERROR,
                             f"FMI version {model.fmi_version} is not {self.VERSION}")
        if "modelIdentifier" not in model.capabilities:
            raise SlaveError(name, "load", ERROR, "the FMU has no Co-Simulation interface")
        self.name = name
        self.path = str(path)
        self.model = model
        self.messages = []
        self._own_dir = unzip_dir is None
        self.unzip_dir = extract(self.path, tempfile.mkdtemp(prefix="gyrobot_")) \
            if unzip_dir is None else unzip_dir
        self._fmu = None
        self._fns = {}
        self._handle = None
        self._key = fmulog.new_sink(self.messages)
        self._state = "loaded"
        import_host_exporter(self.unzip_dir)

    def _raw(self, fname: str):
        """The raw C function ``fname`` of this instance's library (prototyped once)."""
        fn = self._fns.get(fname)
        if fn is None:
            fn = self._fns[fname] = raw_function(self._fmu.dll, fname, self.PROTOTYPES)
        return fn

    def exit_initialization_mode(self) -> None:
        call = f"{self.FMI}ExitInitializationMode"
        seen = len(self.messages)
        self._check(call, self._raw(call)(self._handle))
        # An FMU may reject its initialisation by logging an error while still returning
        # OK (gyrobot's pythonfmu FMUs do: pythonfmu cannot return an error there safely);
        # treat an error-level message as the error status it stands for.
        if any(status >= ERROR for status, _c, _t in self.messages[seen:]):
            raise SlaveError(self.name, call, ERROR, self.last_error())
        self._state = "stepping"

    def terminate(self) -> None:
        if self._state in ("stepping", "initialization"):
            self._state = "terminated"
            call = f"{self.FMI}Terminate"
            self._check(call, self._raw(call)(self._handle))

    def free(self) -> None:
        if self._fmu is not None and self._state != "fatal":
            if self._handle is not None:
                with contextlib.suppress(Exception):
                    self._raw(f"{self.FMI}FreeInstance")(self._handle)
            with contextlib.suppress(Exception):
                self._fmu.freeLibrary()
        self._fmu = None
        self._fns = {}
        self._state = "freed"
        fmulog.drop_sink(self._key)
        if self._own_dir:
            shutil.rmtree(self.unzip_dir, ignore_errors=True)

    def mark_fatal(self) -> None:
        """After a Fatal status no further call may be made to this instance."""
        self._state = "fatal"

    # -- the stepping side ---------------------------------------------------------------------
    def bind(self, *args, **kwargs) -> None:
        """:func:`bind_calls` with this slave's ``_call``; then its ``do_step``; the bound
        calls are recorded for the compiled loop (:meth:`native_calls`)."""
        self._native = {side: [] for side in SIDES}
        bind_calls(self, self._call, *args, **kwargs)
        self.do_step = self._make_do_step()
        self._bound_fns = self._stepping_fns()

    def bind_values(self, *args) -> None:
        """As :meth:`Slave.bind_values <orchestrator.cosim.slave.Slave.bind_values>`, by
        raw calls (:func:`orchestrator.cosim.valuecalls.bound_value_calls`); the compiled
        loop then does not run this instance (its bound calls are no C calls)."""
        from orchestrator.cosim.valuecalls import bound_value_calls

        self.add_calls(*bound_value_calls(self, *args))

    def _stepping_fns(self) -> tuple:
        return (*(getattr(self, side) for side in SIDES), self.do_step)

    def _native_spec(self, side: str, fn, vrs, values: int, kind: int, conv: int = 0) -> None:
        """Record one bound call for the compiled loop (from ``_call``): ``fn`` the ctypes
        function, ``vrs`` its value-reference array, ``values`` the address of the values
        it reads or writes, ``kind``/``conv`` how (:mod:`orchestrator.cosim.native.lib`:
        FMI2, FMI3, FMI 3.0 Booleans through the bool array at ``conv``). A function that
        is not a C function (a benchmark's stand-in) leaves this instance to the
        reference loop."""
        if self._native is None:
            return
        if not isinstance(fn, ctypes._CFuncPtr):
            self._native = None
            return
        self._native[side].append((address(fn), ctypes.addressof(vrs), len(vrs), values,
                                   kind, conv))

    def native_calls(self) -> dict | None:
        """What the compiled loop needs of this instance.

        Returns
        -------
        dict or None
            ``comp`` (the instance handle), ``do_step`` (the address of its DoStep) and,
            per side (:data:`~orchestrator.cosim.slave.SIDES`), the bound calls as
            ``(fn, vrs, n, values, kind, conv)`` tuples. None if the instance is not
            stepping or its bound calls were replaced after :meth:`bind` (e.g. wrapped by
            a profiler): then the reference loop makes them.
        """
        step = self._raw(f"{self.FMI}DoStep") if self._fmu is not None else None
        if self._state != "stepping" or getattr(self, "_native", None) is None or \
                not hasattr(self, "_bound_fns") or not isinstance(step, ctypes._CFuncPtr):
            return None
        if any(a is not b for a, b in zip(self._stepping_fns(), self._bound_fns,
                                           strict=True)):
            return None
        return {"comp": getattr(self._handle, "value", self._handle), "do_step": address(step),
                **{side: list(specs) for side, specs in self._native.items()}}


class FMUSlave(FMUInstance):
    """One instance of an FMI 2.0 Co-Simulation FMU (parameters: :class:`FMUInstance`)."""

    # -- life cycle ----------------------------------------------------------------------------
    def _check(self, call: str, status) -> None:
        if status is not None and status > WARNING:
            raise SlaveError(self.name, call, status, self.last_error())

    #: the fmpy class loading the library (orchestrator.cosim.me: "FMU2Model")
    FMPY_CLASS = "FMU2Slave"

    def instantiate(self) -> None:
        import fmpy.fmi2

        try:  # loads the shared library: a missing or foreign binary fails here
            self._fmu = getattr(fmpy.fmi2, self.FMPY_CLASS)(
                guid=self.model.guid, unzipDirectory=self.unzip_dir,
                modelIdentifier=self.model.capabilities["modelIdentifier"],
                instanceName=self.name)
        except Exception as exc:
            raise SlaveError(self.name, "load the FMU's shared library", FATAL,
                             f"{type(exc).__name__}: {exc}") from None
        self._callbacks = fmulog.fmi2_callbacks(self._key)
        # fmpy's instantiate() raises a bare Exception on NULL; call it ourselves for a message
        try:
            self._fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
        except Exception as exc:
            raise SlaveError(self.name, "fmi2Instantiate", FATAL,
                             self.last_error() or str(exc)) from None
        self._handle = self._fmu.component
        self._state = "instantiated"
        self.bind([], None, [], None, [], None, [], None)

    def setup_experiment(self, start: float, stop: float) -> None:
        """fmi2SetupExperiment, without tolerance, with a stop time.

        Parameters
        ----------
        start, stop : float
            Start and stop time [s].

        Raises
        ------
        SlaveError
            The FMU returned a status above warning.
        """
        f = self._raw("fmi2SetupExperiment")
        self._check("fmi2SetupExperiment", f(self._handle, 0, 0.0, float(start), 1, float(stop)))

    def enter_initialization_mode(self) -> None:
        self._check("fmi2EnterInitializationMode",
                    self._raw("fmi2EnterInitializationMode")(self._handle))
        self._state = "initialization"

    def set_value(self, name: str, value) -> None:
        """Set one variable by name (one fmi2Set* call of its type).

        Parameters
        ----------
        name : str
            The variable's name.
        value : float, int, bool or str
            Converted to the variable's type (``float``, ``int``, UTF-8 text).

        Raises
        ------
        KeyError
            No variable ``name`` in the model description.
        SlaveError
            The FMU returned a status above warning.
        """
        var = self.model.variables[name]
        vr = (ctypes.c_uint * 1)(var.vr)
        if var.type == "Real":
            st = self._raw("fmi2SetReal")(self._handle, vr, 1, (ctypes.c_double * 1)(float(value)))
        elif var.type in ("Integer", "Boolean"):
            fn = "fmi2SetInteger" if var.type == "Integer" else "fmi2SetBoolean"
            st = self._raw(fn)(self._handle, vr, 1, (ctypes.c_int * 1)(int(value)))
        else:
            arr = (ctypes.c_char_p * 1)(str(value).encode("utf-8"))
            st = self._raw("fmi2SetString")(self._handle, vr, 1, arr)
        self._check(f"fmi2Set{var.type} ({name}={value!r})", st)

    def get_value(self, name: str):
        """Read one variable by name (one fmi2Get* call of its type).

        Parameters
        ----------
        name : str
            The variable's name.

        Returns
        -------
        float, int, bool or str
            By the variable's type (a NULL String reads as ``""``).

        Raises
        ------
        KeyError
            No variable ``name`` in the model description.
        SlaveError
            The FMU returned a status above warning.
        """
        var = self.model.variables[name]
        vr = (ctypes.c_uint * 1)(var.vr)
        if var.type == "Real":
            out = (ctypes.c_double * 1)()
            self._check(f"fmi2GetReal ({name})", self._raw("fmi2GetReal")(self._handle, vr, 1, out))
            return float(out[0])
        if var.type in ("Integer", "Boolean"):
            out = (ctypes.c_int * 1)()
            fn = "fmi2GetInteger" if var.type == "Integer" else "fmi2GetBoolean"
            self._check(f"{fn} ({name})", self._raw(fn)(self._handle, vr, 1, out))
            return int(out[0]) if var.type == "Integer" else bool(out[0])
        out = (ctypes.c_char_p * 1)()
        self._check(f"fmi2GetString ({name})", self._raw("fmi2GetString")(self._handle, vr, 1, out))
        return (out[0] or b"").decode("utf-8")

    # -- the stepping side ---------------------------------------------------------------------
    def _make_do_step(self):
        return functools.partial(self._raw("fmi2DoStep"), self._handle)

    def end_requested(self, t: float, h: float) -> float | None:
        """After fmi2DoStep returned fmi2Discard: ``fmi2LastSuccessfulTime`` [s] if
        ``fmi2GetBooleanStatus(fmi2Terminated)`` is true (the FMU asks to end the run),
        else None; a failed status query (an FMU without it) is None, and an unreadable
        last successful time is the step's end ``t + h``."""
        flag, last = ctypes.c_int(0), ctypes.c_double(t + h)
        if self._raw("fmi2GetBooleanStatus")(self._handle, FMI2_TERMINATED,
                                             ctypes.byref(flag)) > WARNING or not flag.value:
            return None
        if self._raw("fmi2GetRealStatus")(self._handle, FMI2_LAST_SUCCESSFUL_TIME,
                                          ctypes.byref(last)) > WARNING:
            return t + h
        return last.value

    def _call(self, side, verb, typ, vrs, buf, keep):
        """One bound fmi2Get*/fmi2Set* call of ``vrs`` on the numpy ``buf`` (int32 for
        Integer and Boolean: fmi2Boolean is an int)."""
        vals = np.ctypeslib.as_ctypes(buf)
        keep.append(vals)
        fn = self._raw(f"fmi2{verb}{typ}")
        self._native_spec(side, fn, vrs, ctypes.addressof(vals), FMI2)
        return functools.partial(fn, self._handle, vrs, len(vrs), vals)


def address(fn) -> int:
    """The C address of a ctypes foreign function.

    Parameters
    ----------
    fn : ctypes function
        A foreign function object, e.g. from :func:`raw_function`.

    Returns
    -------
    int
        Its address.
    """
    return ctypes.cast(fn, ctypes.c_void_p).value


def bind_calls(slave, make_call, pull_real, pull_real_buf, pull_int, pull_int_buf,
               push_real, push_real_buf, push_int, push_int_buf,
               rec_real=(), rec_real_buf=None, rec_int=(), rec_int_buf=None) -> None:
    """The part of :meth:`~orchestrator.cosim.slave.Slave.bind` shared by the FMI 2.0 and
    3.0 slaves: group the variables by side and type, resolve their value references once,
    and set ``slave.push``/``pull``/``pull_recorded`` to callables returning the worst
    status.

    Parameters
    ----------
    slave : FMUInstance
        The slave bound (its ``model.variables`` give the value references).
    make_call : callable
        ``make_call(side, verb, type, vrs, buf, keep)`` builds one raw call (``verb``
        "Get"/"Set", ``type`` "Real"/"Integer"/"Boolean", ``buf`` the numpy view it reads
        or writes) and appends to ``keep`` what must stay alive.
    pull_real, ... rec_int_buf
        As :meth:`~orchestrator.cosim.slave.Slave.bind`.

    Raises
    ------
    ValueError
        The integer-like variables are not Integers first, then Booleans.
    """
    v = slave.model.variables
    slave._bound = keep = []  # every ctypes array lives as long as the bound calls
    calls = {side: [] for side in SIDES}
    groups = (("push", "Set", push_real, push_real_buf, push_int, push_int_buf),
              ("pull", "Get", pull_real, pull_real_buf, pull_int, pull_int_buf),
              ("pull_recorded", "Get", rec_real, rec_real_buf, rec_int, rec_int_buf))
    for side, verb, reals, rbuf, ints, ibuf in groups:
        if reals:
            vrs = (ctypes.c_uint * len(reals))(*[v[n].vr for n in reals])
            keep.append(vrs)
            calls[side].append(make_call(side, verb, "Real", vrs, rbuf, keep))
        for typ in ("Integer", "Boolean"):
            pos = [i for i, n in enumerate(ints or ()) if v[n].type == typ]
            if not pos:
                continue
            if pos != list(range(pos[0], pos[0] + len(pos))):
                raise ValueError(f"{slave.name}: bind() needs the Integer variables before "
                                 f"the Boolean ones")
            vrs = (ctypes.c_uint * len(pos))(*[v[ints[i]].vr for i in pos])
            keep.append(vrs)
            calls[side].append(make_call(side, verb, typ, vrs, ibuf[pos[0]:pos[-1] + 1],
                                         keep))
    for side in SIDES:
        setattr(slave, side, combine(calls[side]))


def combine(calls):
    """One callable returning the worst status of ``calls``.

    Parameters
    ----------
    calls : list of callable
        Calls taking no argument and returning an FMI status.

    Returns
    -------
    callable
        The call itself if only one, :func:`~orchestrator.cosim.slave.ok` if none, else
        one that makes every call in order and returns the highest status.
    """
    if not calls:
        return ok
    if len(calls) == 1:
        return calls[0]
    calls = tuple(calls)

    def run():
        worst = OK
        for c in calls:
            st = c()
            if st > worst:
                worst = st
        return worst

    return run
