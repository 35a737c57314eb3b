"""gyrobot's compiled part (the extension module ``orchestrator.cosim.native._native``), bound with
ctypes: the native stepping loop -- :func:`orchestrator.cosim.algorithm.run_loop`'s hot loop
in C (``orchestrator/cosim/native/_stepper.c``) -- and gyrobot's own FMI 2.0 logger proxy
(``orchestrator/cosim/native/_logproxy.c``, :func:`log_proxy`).

The module is compiled when gyrobot is installed (an optional setuptools extension:
without a C compiler the install still succeeds, the master uses its Python loop and
fmpy's logger proxy). It executes exactly the steps of the Python loop -- the same calls in the
same order, the same times, the same decimation, feedthrough refreshes, recorded-only
reads and recording -- without the interpreter between the calls: no ctypes argument
conversion, no GIL hand-over (it is loaded with :class:`ctypes.PyDLL`), no Python per
connection. The results are bit-identical to the Python loop's
(``tests/orchestrator/test_native.py``); a failure is reported with the same instance,
call, time and message.

It is used when every slave is an FMU -- FMI 2.0 (:class:`~orchestrator.cosim.slave.FMUSlave`)
or FMI 3.0 (:class:`~orchestrator.cosim.fmi3.FMU3Slave`), mixed as they come -- whose bound
calls were not replaced after ``bind()``, and the coupling needs no Gauss-Seidel refresh
before a slot (:func:`compile_plan` returns None otherwise, and the Python loop runs).
Set the environment variable ``GYROBOT_NATIVE=0`` (or ``off``, ``false``, ``no``, any
case) to always use the Python loop.
"""

from __future__ import annotations

import ctypes
import importlib.util
import os

import numpy as np

from orchestrator.cosim import algorithm as _algorithm

_c_ll = ctypes.c_longlong
#: GYRO_ABI of orchestrator/cosim/native/_stepper.c this module is written for
ABI = 5


class _Call(ctypes.Structure):
    _fields_ = [("fn", ctypes.c_void_p), ("vrs", ctypes.c_void_p), ("n", ctypes.c_size_t),
                ("buf", ctypes.c_void_p), ("kind", ctypes.c_int), ("conv", ctypes.c_void_p)]


#: gyro_call.kind: how a bound call passes its values (orchestrator/cosim/native/_stepper.c)
FMI2, FMI3, FMI3_SET_BOOLEAN, FMI3_GET_BOOLEAN = range(4)


class _Slot(ctypes.Structure):
    _fields_ = [("index", _c_ll), ("m", _c_ll), ("hm", ctypes.c_double),
                ("comp", ctypes.c_void_p), ("step", ctypes.c_void_p),
                ("fmi3", ctypes.c_int), ("event", ctypes.c_void_p),
                ("terminate", ctypes.c_void_p), ("early", ctypes.c_void_p),
                ("last", ctypes.c_void_p), ("messages", ctypes.py_object),
                ("n_real_in", _c_ll), ("real_in_idx", ctypes.c_void_p),
                ("real_in_buf", ctypes.c_void_p),
                ("n_int_in", _c_ll), ("int_in_idx", ctypes.c_void_p),
                ("int_in_buf", ctypes.c_void_p),
                ("n_push", _c_ll), ("push", ctypes.POINTER(_Call)),
                ("n_pull", _c_ll), ("pull", ctypes.POINTER(_Call)),
                ("n_pullm", _c_ll), ("pullm", ctypes.POINTER(_Call)),
                ("n_rec", _c_ll), ("rec", ctypes.POINTER(_Call))]


class _Plan(ctypes.Structure):
    _fields_ = [("n_seq", _c_ll), ("seq", ctypes.POINTER(_Slot)),
                ("n_refresh", _c_ll), ("refresh", ctypes.POINTER(_Slot)),
                ("jacobi", ctypes.c_int), ("uniform", ctypes.c_int),
                ("t0", ctypes.c_double), ("h", ctypes.c_double),
                ("rs", ctypes.c_void_p), ("n_rs", _c_ll), ("is_", ctypes.c_void_p),
                ("every", _c_ll),
                ("n_rec_real", _c_ll), ("rec_real_idx", ctypes.c_void_p),
                ("rec_real", ctypes.c_void_p),
                ("n_rec_int", _c_ll), ("rec_int_idx", ctypes.c_void_p),
                ("rec_int", ctypes.c_void_p),
                ("rows", _c_ll),
                ("timing", ctypes.c_int), ("t_step", ctypes.c_double),
                ("t_xfer", ctypes.c_double), ("n_xfer", _c_ll),
                ("fail_where", ctypes.c_int), ("fail_status", ctypes.c_int),
                ("fail_slot", _c_ll), ("fail_k", _c_ll), ("fail_seen", _c_ll)]


#: gyro_plan.fail_where -> (the call as the Python loop names it, time is t_k or t_{k+1});
#: NONFINITE (a non-finite value in the store after the step) is reported by the Python
#: loop's own check, at the time that check gives
WHERE = {1: (_algorithm.SET_INPUTS, 0), 2: (_algorithm.DO_STEP, 0),
         3: (_algorithm.GET_OUTPUTS, 1), 4: (_algorithm.SET_REFRESH, 1),
         5: (_algorithm.GET_REFRESH, 1), 6: (_algorithm.GET_RECORDED, 1)}
NONFINITE = 7
STEP_FLAGS = 8  # fmi3DoStep set terminateSimulation or earlyReturn: the slave decides

_LIB = None
_WHY_NOT = None


def _load():
    """The compiled library, its entry points typed (None, with the reason kept in
    ``_WHY_NOT``, if it is not built or not usable)."""
    global _LIB, _WHY_NOT
    if _LIB is None and _WHY_NOT is None:
        spec = importlib.util.find_spec("orchestrator.cosim.native._native")
        if spec is None or not spec.origin or not os.path.exists(spec.origin):
            _WHY_NOT = ("orchestrator.cosim.native._native is not built (gyrobot was installed "
                        "without a C compiler)")
            return None
        try:
            lib = ctypes.PyDLL(spec.origin)
            layout = tuple(getattr(lib, f"gyro_{n}")() for n in
                           ("abi", "sizeof_plan", "sizeof_slot", "sizeof_call"))
        except (OSError, AttributeError) as exc:  # pragma: no cover - a broken build
            _WHY_NOT = f"cannot load {spec.origin}: {exc}"
            return None
        expected = (ABI, ctypes.sizeof(_Plan), ctypes.sizeof(_Slot), ctypes.sizeof(_Call))
        if layout != expected:  # a build older than this source: reinstall gyrobot
            _WHY_NOT = (f"{spec.origin} is a stale build (abi, sizes {layout}, expected "
                        f"{expected}): reinstall gyrobot (pip install -e .)")
            return None
        lib.gyro_run.restype = _c_ll
        lib.gyro_run.argtypes = [ctypes.POINTER(_Plan), _c_ll, _c_ll]
        lib.gyro_set_log_target.restype = None  # argtypes: log_proxy (imports fmpy)
        lib.gyro_timer_bias.restype = ctypes.c_double
        lib.gyro_timer_bias.argtypes = [_c_ll]
        _LIB = lib
    return _LIB


_PROXY = None  # (the proxy as an fmi2CallbackLoggerTYPE, the target it forwards to)


def log_proxy(target):
    """gyrobot's FMI 2.0 logger proxy, as an ``fmi2CallbackLoggerTYPE`` to put in an
    ``fmi2CallbackFunctions.logger``: it formats the variadic message and calls
    ``target`` (an ``fmi2CallbackLoggerTYPE`` over a Python function, which must live as
    long as the process), and nobody else re-targets it (unlike fmpy's process-wide
    proxy; orchestrator/cosim/native/_logproxy.c). The target is set at the first call; later calls
    must pass the same one. None when the extension is not built."""
    global _PROXY
    lib = _load()
    if lib is None:
        return None
    if _PROXY is None:
        from fmpy.fmi2 import fmi2CallbackLoggerTYPE

        lib.gyro_set_log_target.argtypes = [fmi2CallbackLoggerTYPE]
        lib.gyro_set_log_target(target)
        _PROXY = (ctypes.cast(lib.gyro_log_proxy, fmi2CallbackLoggerTYPE), target)
    elif _PROXY[1] is not target:
        raise ValueError("gyrobot's logger proxy forwards to one target for the process")
    return _PROXY[0]


def timer_bias(n: int = 200_000) -> float:
    """Seconds that each reading of the compiled loop's timers (``timing=True``: t_step,
    t_xfer) holds beyond the timed call: the mean of ``n`` empty timed intervals. Raises
    RuntimeError if the extension is not usable."""
    lib = _load()
    if lib is None:
        raise RuntimeError(unavailable_reason())
    return lib.gyro_timer_bias(n)


def available() -> bool:
    """True if the native loop is built and loadable."""
    return _load() is not None


def unavailable_reason() -> str | None:
    """Why :func:`available` is False (None when it is True)."""
    _load()
    return _WHY_NOT


def enabled() -> bool:
    """Available and not switched off with ``GYROBOT_NATIVE=0``."""
    off = os.environ.get("GYROBOT_NATIVE", "1").strip().lower() in ("0", "false", "no", "off")
    return not off and available()


class NativeLoop:
    """A compiled plan: ``run(k0, k1)`` executes steps k0 .. k1-1 (see the module
    docstring); it keeps alive every array the C structures point to."""

    def __init__(self, plan_struct, keep, fn):
        self.c = plan_struct
        self._keep = keep
        self._fn = fn

    def run(self, k0: int, k1: int) -> int:
        """Returns k1, or -1 after a failure (``self.c.fail_*``)."""
        return self._fn(ctypes.byref(self.c), k0, k1)


def _ptr(a) -> int | None:
    return None if a is None else a.ctypes.data


def compile_plan(p, timing: bool = False) -> NativeLoop | None:
    """The C plan of the :class:`~orchestrator.cosim.algorithm.Plan` ``p`` (after
    ``initialise``), or None if the native loop cannot run it (see the module docstring)."""
    lib = _load()
    if lib is None or any(p.pre.get(i) for i in p.order):
        return None
    natives = [getattr(s, "native_calls", lambda: None)() for s in p.slaves]
    if any(n is None for n in natives):
        return None
    keep = []

    def idx(a):
        if a is None:
            return 0, None
        a = np.ascontiguousarray(a, dtype=np.int64)
        keep.append(a)
        return len(a), a.ctypes.data

    def call_array(specs):
        arr = (_Call * max(1, len(specs)))(*[_Call(*spec) for spec in specs])
        keep.append(arr)
        return len(specs), arr

    def slot(i):
        sp = p.slave_plans[i]
        nat = natives[i]
        s = _Slot(index=i, m=sp.m, hm=sp.m * p.h, comp=nat["comp"], step=nat["do_step"])
        if nat.get("fmi3"):  # fmi3DoStep's output flags and the slave's messages
            s.fmi3 = 1
            s.event, s.terminate, s.early, s.last = nat["flags"]
            s.messages = nat["messages"]
        s.n_real_in, s.real_in_idx = idx(sp.in_real_idx)
        s.real_in_buf = _ptr(sp.in_real_buf)
        s.n_int_in, s.int_in_idx = idx(sp.in_int_idx)
        s.int_in_buf = _ptr(sp.in_int_buf)
        s.n_push, s.push = call_array(nat["push"])
        s.n_pull, s.pull = call_array(nat["pull"])
        s.n_pullm, s.pullm = call_array(nat["pull_merged"])
        s.n_rec, s.rec = call_array(nat["pull_recorded_rest"])
        return s

    seq = (_Slot * max(1, len(p.order)))(*[slot(i) for i in p.order])
    refresh = (_Slot * max(1, len(p.refresh)))(*[slot(i) for i in p.refresh])
    keep += [seq, refresh]
    for a in (p.real_store, p.int_store, p.rec_real, p.rec_int):
        if not (a.flags.c_contiguous and a.flags.writeable):  # pragma: no cover - by plan()
            return None
    n_rr, rr_idx = idx(p.rec_real_idx)
    n_ri, ri_idx = idx(p.rec_int_idx)
    c = _Plan(n_seq=len(p.order), seq=seq, n_refresh=len(p.refresh), refresh=refresh,
              jacobi=int(p.algorithm in ("jacobi", "jacobi-libcosim")),
              uniform=int(all(p.slave_plans[i].m == 1 for i in p.order)),
              t0=p.t0, h=p.h, rs=_ptr(p.real_store), n_rs=p.real_store.size,
              is_=_ptr(p.int_store), every=p.record_every,
              n_rec_real=n_rr, rec_real_idx=rr_idx, rec_real=_ptr(p.rec_real),
              n_rec_int=n_ri, rec_int_idx=ri_idx, rec_int=_ptr(p.rec_int),
              rows=p.rows, timing=int(timing))
    keep.append(p)  # the numpy buffers the structure points into
    return NativeLoop(c, keep, lib.gyro_run)


def run_native(p, loop: NativeLoop, progress=None, chunk: int = 0) -> None:
    """The steps of :func:`orchestrator.cosim.algorithm.run_loop` on the
    :class:`~orchestrator.cosim.algorithm.Plan` ``p`` by its compiled ``loop``
    (:func:`compile_plan`), ``chunk`` steps per call, ``progress(k)`` after each; a failure
    raises the :class:`~orchestrator.cosim.algorithm.RunFailedError` the Python loop raises."""
    N = p.n_steps
    chunk = chunk or N
    k = 0
    while k < N:
        end = min(N, k + chunk)
        reached = loop.run(k, end)
        p.rows = loop.c.rows
        if reached < 0:
            c = loop.c
            kf = c.fail_k
            if c.fail_where == NONFINITE:  # the Python loop's check: same time and message
                _algorithm._check_finite(p, p.t0 + (kf + 1) * p.h if kf + 1 < N else p.stop)
                raise RuntimeError("native loop: a non-finite value that the Python check "
                                   "does not find")
            t = p.t0 + kf * p.h
            if c.fail_where == STEP_FLAGS:  # the status the slave's do_step would return
                sp = p.slave_plans[int(c.fail_slot)]
                st = sp.slave._flags(int(c.fail_status), t, sp.m * p.h, int(c.fail_seen))
                raise _algorithm._fail(p, sp.index, _algorithm.DO_STEP, st, t)
            call, later = WHERE[c.fail_where]
            raise _algorithm._fail(p, int(c.fail_slot), call, int(c.fail_status),
                                   t + p.h if later else t)
        k = end
        if progress is not None:
            progress(k)
