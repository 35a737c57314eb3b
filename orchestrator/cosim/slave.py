"""One co-simulation slave: an FMI 2.0 CS FMU instance, or a mock behind the same interface
(FMI 3.0 CS FMUs: :class:`orchestrator.cosim.fmi3.FMU3Slave`).

A :class:`Slave` has a slow set-up side (life cycle calls, values set by name, metadata)
and a fast stepping side used by the master's loop. :meth:`Slave.bind` hands the slave
numpy buffers, once, before the loop: the values it must *push* (its connected inputs)
and the buffers it must *pull* into: its connected outputs, read by ``pull()`` after
every step, and its recorded-only outputs (recorded, connected to nothing), read by
``pull_recorded()`` only when the master records a row. After that, ``push()``,
``do_step(t, h, 1)``, ``pull()`` and ``pull_recorded()`` take no names and build nothing:
for an FMU they are the raw ``fmi2SetReal``/``fmi2DoStep``/``fmi2GetReal`` ctypes
functions bound to ctypes arrays that share memory with those numpy buffers. Each
returns the FMI status (0 ok, 1 warning, 2 discard, 3 error, 4 fatal).

Log messages that an FMU sends through the ``fmi2CallbackLogger`` are kept per instance
in :attr:`Slave.messages`, so a failure can be reported with the FMU's own words.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import itertools
import shutil
import tempfile

import numpy as np

from orchestrator.errors import GyrobotError
from orchestrator.system.modelinfo import ModelInfo, Variable

#: FMI 2.0 status codes
OK, WARNING, DISCARD, ERROR, FATAL, PENDING = range(6)
STATUS_NAMES = ("ok", "warning", "discard", "error", "fatal", "pending")

def status_name(status: int) -> str:
    """``fmi2Status`` as a word (``"illegal status 7"`` outside 0..5)."""
    return STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else f"illegal status {status}"


class SlaveError(GyrobotError, RuntimeError):
    """An FMI call of a set-up phase (instantiate ... exit initialisation) failed."""

    def __init__(self, instance: str, call: str, status: int, message: str = ""):
        self.instance, self.call, self.status, self.message = instance, call, status, message
        text = f"{instance}: {call} returned {status_name(status)}"
        super().__init__(text + (f": {message}" if message else ""))


class Slave:
    """Interface of one instance seen by the master (see the module docstring)."""

    name: str
    model: ModelInfo
    messages: list

    # -- set-up side (may use names, may be slow) -----------------------------------------
    def instantiate(self) -> None: ...
    def setup_experiment(self, start: float, stop: float) -> None: ...
    def enter_initialization_mode(self) -> None: ...
    def exit_initialization_mode(self) -> None: ...
    def set_value(self, name: str, value) -> None: ...
    def get_value(self, name: str): ...
    def terminate(self) -> None: ...
    def free(self) -> None: ...

    def bind(self, pull_real, pull_real_buf, pull_int, pull_int_buf,
             push_real, push_real_buf, push_int, push_int_buf,
             rec_real=(), rec_real_buf=None, rec_int=(), rec_int_buf=None,
             merged_real=(), merged_real_buf=None) -> None:
        """Fix the variables moved each step: ``pull_*`` names are read into the numpy
        ``pull_*_buf`` (float64 / int32) by :meth:`pull`; ``push_*`` names are written
        from ``push_*_buf`` by :meth:`push`; ``rec_*`` names (recorded-only outputs) are
        read into ``rec_*_buf`` by :meth:`pull_recorded`. The reads of a recorded step:
        with ``merged_real`` (``pull_real`` then ``rec_real``, read into
        ``merged_real_buf``, which spans both buffers), :meth:`pull_merged` reads those
        Reals in one call with the ``pull_int`` ones, and :meth:`pull_recorded_rest` the
        ``rec_int`` ones; without it they are :meth:`pull` and :meth:`pull_recorded`."""

    # -- stepping side: set by bind(); each returns an FMI status --------------------------
    def push(self) -> int: ...
    def pull(self) -> int: ...
    def pull_recorded(self) -> int: ...
    def pull_merged(self) -> int: ...
    def pull_recorded_rest(self) -> int: ...
    def do_step(self, t: float, h: float, no_set_prior: int = 1) -> int: ...

    def last_error(self) -> str:
        """The most recent message of level warning or worse, else the last message."""
        for status, _category, text in reversed(self.messages):
            if status >= WARNING:
                return text
        return self.messages[-1][2] if self.messages else ""


# -- the FMU logger: one C callback for all instances, dispatched by componentEnvironment ----
_SINKS: dict[int, list] = {}
_KEYS = itertools.count(1)


def _log_message(env, instance_name, status, category, message):
    sink = _SINKS.get(env or 0)
    text = message.decode("utf-8", "replace") if message else ""
    if sink is None:  # an FMU instantiated by someone else (fmpy's default callbacks)
        print(f"[{status_name(status).upper()}] {text}")
        return
    cat = category.decode("utf-8", "replace") if category else ""
    sink.append((int(status), cat, text))


_LOGGER = None


def _callbacks(key: int):
    """A fresh fmi2CallbackFunctions whose logger appends to ``_SINKS[key]``."""
    global _LOGGER
    from fmpy.fmi1 import calloc, free
    from fmpy.fmi2 import (
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
    )

    if _LOGGER is None:
        _LOGGER = fmi2CallbackLoggerTYPE(_log_message)
    cb = fmi2CallbackFunctions()
    cb.logger = _LOGGER
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    cb.componentEnvironment = key
    # the variadic message is formatted in C before it reaches Python: by gyrobot's own
    # proxy (orchestrator.cosim.native.log_proxy), which no other fmpy user in the process can
    # re-target; without the extension by fmpy's process-wide one
    from orchestrator.cosim.native import log_proxy

    proxy = log_proxy(_LOGGER)
    if proxy is not None:
        cb.logger = proxy
        return cb
    try:
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(ctypes.byref(cb))
    except Exception:  # pragma: no cover - proxy library missing on this platform
        pass
    return cb


class FMUInstance(Slave):
    """What the FMI 2.0 and FMI 3.0 slaves (:class:`FMUSlave`,
    :class:`~orchestrator.cosim.fmi3.FMU3Slave`) share: loading (version check, extraction,
    the message sink), the raw functions, ``exitInitializationMode``, ``terminate``,
    ``free``, ``mark_fatal`` and the stepping side's :meth:`bind`. A subclass sets ``FMI``
    (the function-name prefix), ``VERSION``/``VERSION_PREFIX`` (the model descriptions it
    loads), ``SINKS``/``KEYS`` (its logger's per-instance message lists), and provides
    ``instantiate`` (which sets ``_handle``, the instance handle every raw call takes),
    ``_check``, ``_call`` (one bound get/set call) and ``_make_do_step``."""

    FMI = "fmi2"
    VERSION = VERSION_PREFIX = "2.0"
    SINKS: dict[int, list]
    KEYS: itertools.count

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
        self._handle = None
        self._key = next(self.KEYS)
        self.SINKS[self._key] = self.messages
        self._state = "loaded"

    def _raw(self, fname: str):
        return self._fmu._functions[fname]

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
        self._state = "freed"
        self.SINKS.pop(self._key, None)
        if self._own_dir:
            shutil.rmtree(self.unzip_dir, ignore_errors=True)

    def mark_fatal(self) -> None:
        """After a Fatal status no further call may be made to this instance."""
        self._state = "fatal"

    # -- the stepping side ---------------------------------------------------------------------
    def bind(self, *args, **kwargs) -> None:
        """The shared skeleton :func:`bind_calls` with this slave's ``_call``; then its
        ``do_step``; the bound calls are recorded for the compiled loop
        (:meth:`native_calls`)."""
        self._native = {side: [] for side in SIDES}
        bind_calls(self, self._call, *args, **kwargs)
        self.do_step = self._make_do_step()
        self._bound_fns = self._stepping_fns()

    def _stepping_fns(self) -> tuple:
        return (*(getattr(self, side) for side in SIDES), self.do_step)

    def _native_spec(self, side: str, fn, vrs, values: int, kind: int, conv: int = 0) -> None:
        """Record one bound call for the compiled loop (from ``_call``): ``fn`` the ctypes
        function, ``vrs`` its value-reference array, ``values`` the address of the values it
        reads or writes, ``kind``/``conv`` how (orchestrator.cosim.native: FMI2, FMI3, FMI 3.0
        Booleans through the bool array at ``conv``). A function that is not a C function
        (a benchmark's stand-in) leaves this instance to the Python loop."""
        if self._native is None:
            return
        if not isinstance(fn, ctypes._CFuncPtr):
            self._native = None
            return
        self._native[side].append((_address(fn), ctypes.addressof(vrs), len(vrs), values,
                                   kind, conv))

    def native_calls(self) -> dict | None:
        """What the compiled loop (:mod:`orchestrator.cosim.native`) needs of this instance:
        ``comp`` (the instance handle), ``do_step`` (the address of its DoStep) and, per
        side (:data:`SIDES`), the :meth:`_native_spec` tuples.
        None if the instance is not stepping or its bound calls were replaced after
        :meth:`bind` (e.g. wrapped by a profiler): then the Python loop makes them."""
        step = self._raw(f"{self.FMI}DoStep") if self._fmu is not None else None
        if self._state != "stepping" or getattr(self, "_native", None) is None or \
                not hasattr(self, "_bound_fns") or not isinstance(step, ctypes._CFuncPtr):
            return None
        if any(a is not b for a, b in zip(self._stepping_fns(), self._bound_fns,
                                           strict=True)):
            return None
        return {"comp": getattr(self._handle, "value", self._handle), "do_step": _address(step),
                **{side: list(specs) for side, specs in self._native.items()}}


class FMUSlave(FMUInstance):
    """One instance of an FMI 2.0 Co-Simulation FMU, loaded with fmpy."""

    SINKS, KEYS = _SINKS, _KEYS

    # -- life cycle ----------------------------------------------------------------------------
    def _check(self, call: str, status) -> None:
        if status is not None and status > WARNING:
            raise SlaveError(self.name, call, status, self.last_error())

    def instantiate(self) -> None:
        from fmpy.fmi2 import FMU2Slave

        try:  # loads the shared library: a missing or foreign binary fails here
            self._fmu = FMU2Slave(guid=self.model.guid, unzipDirectory=self.unzip_dir,
                                  modelIdentifier=self.model.capabilities["modelIdentifier"],
                                  instanceName=self.name)
        except Exception as exc:
            raise SlaveError(self.name, "load the FMU's shared library", FATAL,
                             f"{type(exc).__name__}: {exc}") from None
        self._callbacks = _callbacks(self._key)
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
        f = self._raw("fmi2SetupExperiment")
        self._check("fmi2SetupExperiment", f(self._handle, 0, 0.0, float(start), 1, float(stop)))

    def enter_initialization_mode(self) -> None:
        self._check("fmi2EnterInitializationMode",
                    self._raw("fmi2EnterInitializationMode")(self._handle))
        self._state = "initialization"

    def set_value(self, name: str, value) -> None:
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

    def _call(self, side, verb, typ, vrs, buf, keep):
        """One bound fmi2Get*/fmi2Set* call of ``vrs`` on the numpy ``buf`` (int32 for
        Integer and Boolean: fmi2Boolean is an int)."""
        from orchestrator.cosim.native import FMI2

        vals = np.ctypeslib.as_ctypes(buf)
        keep.append(vals)
        fn = self._raw(f"fmi2{verb}{typ}")
        self._native_spec(side, fn, vrs, ctypes.addressof(vals), FMI2)
        return functools.partial(fn, self._handle, vrs, len(vrs), vals)


def _address(fn) -> int:
    """The C address of a ctypes foreign function."""
    return ctypes.cast(fn, ctypes.c_void_p).value


#: the bound calls of a slave, by side (Slave.bind)
SIDES = ("push", "pull", "pull_recorded", "pull_merged", "pull_recorded_rest")


def bind_calls(slave, make_call, pull_real, pull_real_buf, pull_int, pull_int_buf,
               push_real, push_real_buf, push_int, push_int_buf,
               rec_real=(), rec_real_buf=None, rec_int=(), rec_int_buf=None,
               merged_real=(), merged_real_buf=None) -> None:
    """The part of :meth:`Slave.bind` shared by the FMI 2.0 and 3.0 slaves: group the
    variables by side (:data:`SIDES`) and type, resolve their value references once, and
    set ``slave.push``/``pull``/... to callables returning the worst status.
    ``make_call(side, verb, type, vrs, buf, keep)`` builds one raw call (``verb``
    "Get"/"Set", ``type`` "Real"/"Integer"/"Boolean", ``buf`` the numpy view it reads or
    writes) and appends to ``keep`` what must stay alive. Without ``merged_real`` the
    reads of a recorded step make the same calls as ``pull`` and ``pull_recorded``."""
    v = slave.model.variables
    slave._bound = keep = []  # every ctypes array lives as long as the bound calls
    calls = {side: [] for side in SIDES}
    merged = (merged_real, merged_real_buf) if merged_real else (pull_real, pull_real_buf)
    rest = ((), None) if merged_real else (rec_real, rec_real_buf)
    groups = (("push", "Set", push_real, push_real_buf, push_int, push_int_buf),
              ("pull", "Get", pull_real, pull_real_buf, pull_int, pull_int_buf),
              ("pull_recorded", "Get", rec_real, rec_real_buf, rec_int, rec_int_buf),
              ("pull_merged", "Get", *merged, pull_int, pull_int_buf),
              ("pull_recorded_rest", "Get", *rest, rec_int, rec_int_buf))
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
        setattr(slave, side, _combine(calls[side]))


def _ok() -> int:
    return OK


def _combine(calls):
    """One callable returning the worst status of ``calls`` (the call itself if only one)."""
    if not calls:
        return _ok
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


class MockSlave(Slave):
    """A plain-Python slave behind the :class:`Slave` interface (libcosim's mock_slave idea).

    Subclasses declare ``VARIABLES`` as ``(name, type, causality, start)`` tuples and
    ``DEPENDENCIES`` (output -> inputs it depends on directly) and implement
    ``step(t, h)`` on the attributes named like the variables; ``compute()`` may
    recompute outputs with direct feedthrough from the inputs (called on every pull).
    """

    VARIABLES: tuple = ()
    DEPENDENCIES: dict = {}
    MODEL_NAME = "Mock"

    def __init__(self, name: str, **values):
        self.name = name
        self.messages = []
        variables = {}
        for vr, (vname, vtype, causality, start) in enumerate(self.VARIABLES):
            variability = {"parameter": "fixed"}.get(causality,
                                                      "discrete" if vtype != "Real" else
                                                      "continuous")
            variables[vname] = Variable(vname, vr, vtype, causality, variability, None, start)
            setattr(self, vname, start)
        deps = {n: tuple(self.DEPENDENCIES.get(n, ())) for n, v in variables.items()
                if v.causality == "output"}
        self.model = ModelInfo(self.MODEL_NAME, f"mock-{type(self).__name__}", "mock", "2.0",
                               variables, deps)
        for k, val in values.items():
            setattr(self, k, val)
        self.calls = []
        self.bind([], None, [], None, [], None, [], None)

    def instantiate(self):
        self.calls.append("instantiate")

    def setup_experiment(self, start, stop):
        self.calls.append(("setup_experiment", start, stop))
        self.time = start

    def enter_initialization_mode(self):
        self.calls.append("enter_initialization_mode")

    def exit_initialization_mode(self):
        self.calls.append("exit_initialization_mode")
        self.initialise()

    def initialise(self):
        """Hook run at exit_initialization_mode."""

    def set_value(self, name, value):
        if name not in self.model.variables:
            raise SlaveError(self.name, "set", ERROR, f"no variable {name!r}")
        setattr(self, name, value)

    def get_value(self, name):
        self.compute()
        return getattr(self, name)

    def terminate(self):
        self.calls.append("terminate")

    def free(self):
        self.calls.append("free")

    def compute(self):
        """Recompute direct-feedthrough outputs from the current inputs (default: none)."""

    def step(self, t, h):  # pragma: no cover - always overridden
        raise NotImplementedError

    def bind(self, pull_real, pull_real_buf, pull_int, pull_int_buf,
             push_real, push_real_buf, push_int, push_int_buf,
             rec_real=(), rec_real_buf=None, rec_int=(), rec_int_buf=None,
             merged_real=(), merged_real_buf=None):
        def pairs(reals, rbuf, ints, ibuf):
            names = list(reals or ()) + list(ints or ())
            bufs = [(rbuf, i) for i in range(len(reals or ()))] + \
                   [(ibuf, i) for i in range(len(ints or ()))]
            return names, bufs

        pull, pull_bufs = pairs(pull_real, pull_real_buf, pull_int, pull_int_buf)
        rec, rec_bufs = pairs(rec_real, rec_real_buf, rec_int, rec_int_buf)
        push, push_bufs = pairs(push_real, push_real_buf, push_int, push_int_buf)

        def reader(names, bufs):
            def do_pull():
                self.compute()
                for n, (buf, i) in zip(names, bufs, strict=True):
                    buf[i] = getattr(self, n)
                return OK

            return do_pull

        def do_push():
            for n, (buf, i) in zip(push, push_bufs, strict=True):
                setattr(self, n, buf[i].item())
            return OK

        merged = pairs(*((merged_real, merged_real_buf) if merged_real else
                         (pull_real, pull_real_buf)), pull_int, pull_int_buf)
        rest = pairs(*(((), None) if merged_real else (rec_real, rec_real_buf)), rec_int,
                     rec_int_buf)
        self.pull, self.push = reader(pull, pull_bufs), do_push
        self.pull_recorded = reader(rec, rec_bufs) if rec else _ok
        self.pull_merged = reader(*merged)
        self.pull_recorded_rest = reader(*rest) if rest[0] else _ok

    def do_step(self, t, h, no_set_prior=1):
        try:
            status = self.step(t, h)
        except Exception as exc:  # like pythonfmu: an exception is reported, not raised
            self.messages.append((ERROR, "logStatusError", f"{type(exc).__name__}: {exc}"))
            return ERROR
        self.time = t + h
        return OK if status is None else int(status)

