"""The FMUs' log messages: one C callback per FMI version for all instances, dispatched to
each instance's message list (its *sink*) by the environment pointer the FMU passes back
(``componentEnvironment`` in FMI 2.0, ``instanceEnvironment`` in FMI 3.0).

An instance registers its list with :func:`new_sink` and removes it with
:func:`drop_sink`; the FMI 2.0 callbacks (:func:`fmi2_callbacks`) format the variadic
message in C before it reaches Python, by gyrobot's own proxy
(:func:`orchestrator.cosim.native.lib.log_proxy`), which no other fmpy user in the process
can re-target (fmpy's process-wide proxy is the fallback without the extension).
"""

from __future__ import annotations

import ctypes
import itertools

from orchestrator.cosim.native.lib import log_proxy
from orchestrator.errors import status_name

#: key -> the message list of an instance (both FMI versions draw keys from one counter)
SINKS: dict[int, list] = {}
_KEYS = itertools.count(1)


def new_sink(messages: list) -> int:
    """Register an instance's message list as a sink.

    Parameters
    ----------
    messages : list
        The instance's list; messages are appended as ``(status, category, text)``.

    Returns
    -------
    int
        Its key, the environment pointer to pass to the FMU (never 0).
    """
    key = next(_KEYS)
    SINKS[key] = messages
    return key


def drop_sink(key: int) -> None:
    """Forget a sink (the instance is freed); an unknown key is ignored.

    Parameters
    ----------
    key : int
        The key :func:`new_sink` returned.
    """
    SINKS.pop(key, None)


#: the caps of what an instance's message list keeps in memory (and the result's
#: metadata): characters of one message, messages of one instance in one run; the whole
#: text of a longer message and every message past the count go to the spill file
MAX_MESSAGE_CHARS, MAX_MESSAGES = 8192, 500
#: the most characters the spill file takes in one process (a flood must not fill a disk)
MAX_SPILL_CHARS = 256 * 2**20
_SPILL: dict = {"path": None, "file": None, "chars": 0}


def spill_to(path) -> None:
    """Write what the caps leave out to ``path`` (appended; None: nowhere, only counted).

    Parameters
    ----------
    path : str or os.PathLike or None
        The log file beside the result (``DIR/<name>.log``).
    """
    if _SPILL["file"] is not None:
        _SPILL["file"].close()
    _SPILL.update(path=None if path is None else str(path), file=None, chars=0)


def _spill(status, cat, text) -> None:
    if _SPILL["path"] is None or _SPILL["chars"] > MAX_SPILL_CHARS:
        return
    if _SPILL["file"] is None:
        _SPILL["file"] = open(_SPILL["path"], "a", encoding="utf-8")  # noqa: SIM115
    line = f"[{status_name(status)}] {cat}: {text}\n"
    _SPILL["chars"] += len(line)
    if _SPILL["chars"] > MAX_SPILL_CHARS:
        line = f"... (more than {MAX_SPILL_CHARS} characters: the rest is not kept)\n"
    _SPILL["file"].write(line)
    _SPILL["file"].flush()


def _capped(sink: list, status: int, cat: str, text: str) -> None:
    """Append ``(status, cat, text)`` to ``sink`` within the caps; spill the rest."""
    where = f"; all of it in {_SPILL['path']}" if _SPILL["path"] else ""
    if len(sink) >= MAX_MESSAGES:
        if len(sink) == MAX_MESSAGES:
            sink.append((status, "gyrobot", f"more than {MAX_MESSAGES} messages: the "
                                            f"further ones are not kept here{where}"))
        _spill(status, cat, text)
        return
    if len(text) > MAX_MESSAGE_CHARS:
        _spill(status, cat, text)
        text = f"{text[:MAX_MESSAGE_CHARS]}... (cut: {len(text)} characters{where})"
    sink.append((status, cat, text))


def _append(env, status, category, message, unknown=None):
    sink = SINKS.get(env or 0)
    text = message.decode("utf-8", "replace") if message else ""
    if sink is None:
        if unknown is not None:
            unknown(status, text[:MAX_MESSAGE_CHARS])
        return
    cat = category.decode("utf-8", "replace") if category else ""
    _capped(sink, int(status), cat, text)


def _print_foreign(status, text):  # an FMU instantiated by someone else (fmpy's callbacks)
    print(f"[{status_name(status).upper()}] {text}")


def fmi2_message(env, instance_name, status, category, message):
    """The FMI 2.0 logger's Python side: append the message to the sink ``env``.

    Parameters
    ----------
    env : int or None
        ``componentEnvironment``: the sink's key; a message of an unknown one (an FMU
        instantiated by someone else) is printed instead.
    instance_name : bytes
        Not used.
    status : int
        The FMI status of the message.
    category, message : bytes or None
        UTF-8 (undecodable bytes replaced); ``message`` already formatted in C.
    """
    _append(env, status, category, message, _print_foreign)


def fmi3_message(env, status, category, message):
    """The FMI 3.0 ``fmi3LogMessageCallback``: append the message to the sink ``env``.

    Parameters
    ----------
    env : int or None
        ``instanceEnvironment``: the sink's key (an unknown one: the message is dropped).
    status : int
        The FMI status of the message.
    category, message : bytes or None
        UTF-8 (undecodable bytes replaced).
    """
    _append(env, status, category, message)


_FMI2_LOGGER = None
_FMI3_LOGGER = None


def fmi2_logger():
    """The ``fmi2CallbackLoggerTYPE`` over :func:`fmi2_message` (one for the process)."""
    global _FMI2_LOGGER
    if _FMI2_LOGGER is None:
        from fmpy.fmi2 import fmi2CallbackLoggerTYPE

        _FMI2_LOGGER = fmi2CallbackLoggerTYPE(fmi2_message)
    return _FMI2_LOGGER


def fmi3_logger():
    """The ``fmi3LogMessageCallback`` over :func:`fmi3_message` (one for the process)."""
    global _FMI3_LOGGER
    if _FMI3_LOGGER is None:
        from fmpy.fmi3 import fmi3LogMessageCallback

        _FMI3_LOGGER = fmi3LogMessageCallback(fmi3_message)
    return _FMI3_LOGGER


def fmi2_callbacks(key: int):
    """A fresh ``fmi2CallbackFunctions`` whose logger appends to a sink.

    Parameters
    ----------
    key : int
        The sink's key (:func:`new_sink`), set as ``componentEnvironment``.

    Returns
    -------
    fmi2CallbackFunctions
        fmpy's structure; its logger is gyrobot's C proxy, or, without the extension,
        :func:`fmi2_logger` behind fmpy's process-wide proxy. Keep it alive as long as
        the instance.
    """
    from fmpy.fmi1 import calloc, free
    from fmpy.fmi2 import (
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
    )

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2_logger()
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    cb.componentEnvironment = key
    proxy = log_proxy(fmi2_logger())
    if proxy is not None:
        cb.logger = proxy
        return cb
    try:
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(ctypes.byref(cb))
    except Exception:  # pragma: no cover - proxy library missing on this platform
        pass
    return cb
