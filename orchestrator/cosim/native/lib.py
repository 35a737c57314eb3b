"""Loading the compiled library (``orchestrator.cosim.native._native``), the ctypes mirror
of its structures and its non-loop entry points (the logger proxy, the timers' bias).

The library is loaded with :class:`ctypes.PyDLL` (the GIL stays held). It is refused,
with the reason kept for :func:`unavailable_reason`, when it is not built, when its
``gyro_abi()`` is not :data:`ABI`, or when the layout of its structures differs from the
ctypes mirror below: C exports every field's offset and each structure's size
(``gyro_field``), and :func:`layout_mismatch` compares them field by field, naming the
first field that differs (a stale build: reinstall gyrobot).
"""

from __future__ import annotations

import ctypes
import importlib.util
import os

_c_ll = ctypes.c_longlong
#: GYRO_ABI of orchestrator/cosim/native/_native.h this module is written for
ABI = 7

#: gyro_call.kind: how a bound call passes its values (orchestrator/cosim/native/_stepper.c)
FMI2, FMI3, FMI3_SET_BOOLEAN, FMI3_GET_BOOLEAN = range(4)


class Call(ctypes.Structure):
    """``gyro_call``: one bound get/set call."""

    _fields_ = [("fn", ctypes.c_void_p), ("vrs", ctypes.c_void_p), ("n", ctypes.c_size_t),
                ("buf", ctypes.c_void_p), ("kind", ctypes.c_int), ("conv", ctypes.c_void_p)]


class Slot(ctypes.Structure):
    """``gyro_slot``: one FMU instance in the stepping order or the refresh list."""

    _fields_ = [("index", _c_ll), ("m", _c_ll), ("hm", ctypes.c_double),
                ("comp", ctypes.c_void_p), ("step", ctypes.c_void_p),
                ("fmi3", ctypes.c_int), ("event", ctypes.c_void_p),
                ("terminate", ctypes.c_void_p), ("early", ctypes.c_void_p),
                ("last", ctypes.c_void_p), ("messages", ctypes.py_object),
                ("n_real_in", _c_ll), ("real_in_idx", ctypes.c_void_p),
                ("real_in_buf", ctypes.c_void_p),
                ("n_int_in", _c_ll), ("int_in_idx", ctypes.c_void_p),
                ("int_in_buf", ctypes.c_void_p),
                ("n_push", _c_ll), ("push", ctypes.POINTER(Call)),
                ("n_pull", _c_ll), ("pull", ctypes.POINTER(Call)),
                ("n_rec", _c_ll), ("rec", ctypes.POINTER(Call))]


class CPlan(ctypes.Structure):
    """``gyro_plan``: the compiled plan, the recorder's buffers, the failure report and
    the second recording's buffers (a StepRecorder's)."""

    _fields_ = [("n_seq", _c_ll), ("seq", ctypes.POINTER(Slot)),
                ("n_refresh", _c_ll), ("refresh", ctypes.POINTER(Slot)),
                ("jacobi", ctypes.c_int),
                ("t0", ctypes.c_double), ("h", ctypes.c_double),
                ("rs", ctypes.c_void_p), ("n_rs", _c_ll), ("ints", ctypes.c_void_p),
                ("every", _c_ll),
                ("n_rec_real", _c_ll), ("rec_real_idx", ctypes.c_void_p),
                ("rec_real", ctypes.c_void_p),
                ("n_rec_int", _c_ll), ("rec_int_idx", ctypes.c_void_p),
                ("rec_int", ctypes.c_void_p),
                ("rows", _c_ll),
                ("fail_where", ctypes.c_int), ("fail_status", ctypes.c_int),
                ("fail_slot", _c_ll), ("fail_k", _c_ll), ("fail_seen", _c_ll),
                ("every2", _c_ll), ("n_rec2_real", _c_ll),
                ("rec2_real_idx", ctypes.c_void_p), ("rec2_real", ctypes.c_void_p),
                ("n_rec2_int", _c_ll), ("rec2_int_idx", ctypes.c_void_p),
                ("rec2_int", ctypes.c_void_p), ("rows2", _c_ll),
                ("where", ctypes.c_void_p)]


class Where(ctypes.Structure):
    """``gyro_where``: the supervision record, the call about to be made
    (:mod:`orchestrator.cosim.where`)."""

    _fields_ = [("seq", _c_ll), ("k", _c_ll), ("slot", _c_ll), ("call", _c_ll),
                ("t", ctypes.c_double)]


class Timers(ctypes.Structure):
    """``gyro_timers``: what ``gyro_run_timed`` measures (seconds, and the call count)."""

    _fields_ = [("t_step", ctypes.c_double), ("t_xfer", ctypes.c_double),
                ("n_xfer", _c_ll)]


#: the C structure each ctypes mirror stands for
MIRRORS = {"gyro_call": Call, "gyro_slot": Slot, "gyro_plan": CPlan, "gyro_timers": Timers,
           "gyro_where": Where}


def c_layout(lib) -> dict[str, dict[str, int]]:
    """The structure layout the library was compiled with, from its ``gyro_field`` table.

    Parameters
    ----------
    lib : ctypes.CDLL
        The compiled library (``gyro_field`` is prototyped here).

    Returns
    -------
    dict of str to dict of str to int
        Structure -> {field: offset [bytes], and ``"sizeof"``: its size [bytes]}.
    """
    lib.gyro_field.restype = ctypes.c_int
    lib.gyro_field.argtypes = [_c_ll, ctypes.POINTER(ctypes.c_char_p),
                               ctypes.POINTER(ctypes.c_char_p), ctypes.POINTER(_c_ll)]
    out: dict[str, dict[str, int]] = {}
    typ, name, off = ctypes.c_char_p(), ctypes.c_char_p(), _c_ll()
    i = 0
    while lib.gyro_field(i, ctypes.byref(typ), ctypes.byref(name), ctypes.byref(off)):
        out.setdefault(typ.value.decode(), {})[name.value.decode()] = off.value
        i += 1
    return out


def layout_mismatch(layout: dict[str, dict[str, int]], mirrors: dict | None = None) -> str | None:
    """The first difference between the C layout and the ctypes mirrors.

    Parameters
    ----------
    layout : dict of str to dict of str to int
        From :func:`c_layout`.
    mirrors : dict of str to ctypes.Structure subclass, optional
        C structure name -> its ctypes mirror; None: :data:`MIRRORS`.

    Returns
    -------
    str or None
        A sentence naming the structure and field (a missing structure or field, an
        offset or a size that differs); None if every field's offset and every
        structure's size agree.
    """
    for cname, mirror in (MIRRORS if mirrors is None else mirrors).items():
        fields = layout.get(cname)
        if fields is None:
            return f"{cname} is not in the library's layout table"
        ours = {f[0]: getattr(mirror, f[0]).offset for f in mirror._fields_}
        for name, offset in fields.items():
            if name == "sizeof":
                continue
            if name not in ours:
                return f"{cname}.{name} (offset {offset}) has no field in {mirror.__name__}"
            if ours[name] != offset:
                return (f"{cname}.{name} is at offset {offset} in C, {ours[name]} in "
                        f"{mirror.__name__}")
        for name in ours:
            if name not in fields:
                return f"{mirror.__name__}.{name} is not a field of {cname}"
        if fields.get("sizeof") != ctypes.sizeof(mirror):
            return (f"sizeof({cname}) is {fields.get('sizeof')} in C, "
                    f"{ctypes.sizeof(mirror)} in {mirror.__name__}")
    return None


_LIB = None
_WHY_NOT = None


def load():
    """The compiled library, its entry points typed; None if it is not built or not
    usable (the reason: :func:`unavailable_reason`)."""
    global _LIB, _WHY_NOT
    if _LIB is None and _WHY_NOT is None:
        spec = importlib.util.find_spec("orchestrator.cosim.native._native")
        if spec is None or not spec.origin or not os.path.exists(spec.origin):
            _WHY_NOT = ("orchestrator.cosim.native._native is not built (gyrobot was "
                        "installed without a C compiler)")
            return None
        try:
            lib = ctypes.PyDLL(spec.origin)
            abi = lib.gyro_abi()
            layout = c_layout(lib) if abi == ABI else None
        except (OSError, AttributeError) as exc:  # a broken or older build
            _WHY_NOT = f"cannot load {spec.origin}: {exc} (reinstall gyrobot: pip install -e .)"
            return None
        why = f"abi {abi}, expected {ABI}" if layout is None else layout_mismatch(layout)
        if why is not None:  # a build older than this source
            _WHY_NOT = (f"{spec.origin} is a stale build ({why}): reinstall gyrobot "
                        f"(pip install -e .)")
            return None
        lib.gyro_run.restype = _c_ll
        lib.gyro_run.argtypes = [ctypes.POINTER(CPlan), _c_ll, _c_ll]
        lib.gyro_run_timed.restype = _c_ll
        lib.gyro_run_timed.argtypes = [ctypes.POINTER(CPlan), ctypes.POINTER(Timers), _c_ll,
                                       _c_ll]
        lib.gyro_set_log_target.restype = None  # argtypes: log_proxy (imports fmpy)
        lib.gyro_timer_bias.restype = ctypes.c_double
        lib.gyro_timer_bias.argtypes = [_c_ll]
        _LIB = lib
    return _LIB


def available() -> bool:
    """True if the compiled library is built and loadable."""
    return load() is not None


def unavailable_reason() -> str | None:
    """Why :func:`available` is False (None when it is True)."""
    load()
    return _WHY_NOT


def enabled() -> bool:
    """Available and not switched off with ``GYROBOT_NATIVE=0``."""
    off = os.environ.get("GYROBOT_NATIVE", "1").strip().lower() in ("0", "false", "no", "off")
    return not off and available()


_PROXY = None  # (the proxy as an fmi2CallbackLoggerTYPE, the target it forwards to)


def log_proxy(target):
    """gyrobot's FMI 2.0 logger proxy (orchestrator/cosim/native/_logproxy.c).

    It formats the variadic message and calls ``target``; nobody else re-targets it
    (unlike fmpy's process-wide proxy).

    Parameters
    ----------
    target : fmpy.fmi2.fmi2CallbackLoggerTYPE
        Over a Python function; it must live as long as the process. Set at the first
        call; later calls must pass the same one.

    Returns
    -------
    fmi2CallbackLoggerTYPE or None
        The proxy, to put in an ``fmi2CallbackFunctions.logger``; None when the
        extension is not built.

    Raises
    ------
    ValueError
        ``target`` is not the target of the first call.
    """
    global _PROXY
    lib = load()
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
    """Seconds that each reading of the timed loop's timers (t_step, t_xfer) holds beyond
    the timed call: the mean of ``n`` empty timed intervals.

    Parameters
    ----------
    n : int
        How many empty intervals to time.

    Returns
    -------
    float
        The bias of one timer reading [s].

    Raises
    ------
    RuntimeError
        The extension is not usable.
    """
    lib = load()
    if lib is None:
        raise RuntimeError(unavailable_reason())
    return lib.gyro_timer_bias(n)
