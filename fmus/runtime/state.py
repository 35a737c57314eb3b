"""The FMU state of a gyrobot slave: save, restore and serialise it (standard library only;
shipped in each FMU as ``<name>_slavestate.py``, see :mod:`fmus.runtime.core`).

pythonfmu's ``handle-state`` / ``serialize-state`` options (FMI 2.0
``canGetAndSetFMUstate`` / ``canSerializeFMUstate``; FMI 3.0 ``canGetAndSetFMUState`` /
``canSerializeFMUState``) make its C++ layer call four methods of the slave:
``_get_fmu_state()`` (fmi2GetFMUstate: the returned Python object *is* the state, kept by
reference until fmi2FreeFMUstate), ``_set_fmu_state(state)`` (fmi2SetFMUstate, possibly
several times with one state), and the static ``_fmu_state_to_bytes(state)`` /
``_fmu_state_from_bytes(data)`` (fmi2SerializeFMUstate / fmi2DeSerializeFMUstate).
pythonfmu's own versions save the registered variables only, which misses what a slave
keeps privately (the controller's extension state, the core's ``_in``/``_out`` lists are
reached only through properties, the refusal in ``failure``...).

:class:`FmuState` saves instead every instance attribute except :data:`NOT_STATE`
(pythonfmu's bookkeeping and the core's look-up caches), as a deep copy: a slave that
adds private state is covered without a line of its own. Restoring copies again, so one
state may be set any number of times, and a step after a restore repeats, bit for bit,
the step after the save. The bytes are JSON with tuples and dicts tagged (so they come
back as tuples and dicts; a namedtuple as a namedtuple of its name and fields) and every
float written by ``repr`` (exact round trip, also
inf and NaN); no code is ever run to decode them.

Safety contract (as :mod:`fmus.runtime.core`): none of these methods raises into
pythonfmu. A state that cannot be taken, set, written or read is logged at error level;
a state that cannot be set leaves the slave refusing every step (``failure``).
"""

from __future__ import annotations

import collections
import copy
import functools
import json

#: instance attributes that are not part of the state: pythonfmu's and pythonfmu3's own
#: (the variable registry, the log queue, the model metadata) and the core's caches and
#: tables derived from ``INTERFACE`` (rebuilt identically by every instance)
NOT_STATE = frozenset({
    "vars", "event_indicators", "instance_name", "resources", "visible", "log_queue", "guid",
    "author", "license", "version", "copyright", "modelName", "description",
    "default_experiment", "type_definitions", "units",
    "_real_at", "_int_names", "_writable", "_real_getters", "_real_setters", "_get_memo",
    "_set_memo", "_feedthrough",
})
_TUPLE, _DICT, _NAMED = "__tuple__", "__dict__", "__namedtuple__"


@functools.lru_cache(maxsize=64)
def _named(name, fields):
    """A namedtuple class of that name and fields (for a state read back from bytes)."""
    return collections.namedtuple(name, fields)
_ATOMIC = frozenset({float, int, bool, str, type(None)})


def _copied(value):
    """A deep copy of a state value: containers copied, immutable atoms shared (several
    times faster than ``copy.deepcopy``, which the rest falls back to)."""
    kind = type(value)
    if kind in _ATOMIC:
        return value
    if kind is list:
        return [v if type(v) in _ATOMIC else _copied(v) for v in value]
    if isinstance(value, tuple):  # a namedtuple too: immutable, shared if its items are
        if all(type(v) in _ATOMIC for v in value):
            return value
        items = [_copied(v) for v in value]
        return kind(*items) if hasattr(value, "_fields") else tuple(items)
    if kind is dict:
        return {k: v if type(v) in _ATOMIC else _copied(v) for k, v in value.items()}
    return copy.deepcopy(value)


def _tagged(value):
    """``value`` with every tuple and dict tagged, for JSON (lists stay lists; a namedtuple
    keeps its type name and fields)."""
    if isinstance(value, tuple):
        if hasattr(value, "_fields"):
            return {_NAMED: [type(value).__name__, list(value._fields),
                             [_tagged(v) for v in value]]}
        return {_TUPLE: [_tagged(v) for v in value]}
    if isinstance(value, list):
        return [_tagged(v) for v in value]
    if isinstance(value, dict):
        return {_DICT: [[_tagged(k), _tagged(v)] for k, v in value.items()]}
    return value


def _untagged(value):
    """The inverse of :func:`_tagged` on what ``json.loads`` returns."""
    if isinstance(value, list):
        return [_untagged(v) for v in value]
    if isinstance(value, dict):
        if _TUPLE in value:
            return tuple(_untagged(v) for v in value[_TUPLE])
        if _NAMED in value:
            name, fields, items = value[_NAMED]
            return _named(name, tuple(fields))(*(_untagged(v) for v in items))
        return {_untagged(k): _untagged(v) for k, v in value[_DICT]}
    return value


def state_to_bytes(state) -> bytes:
    """A state of :meth:`FmuState._get_fmu_state` as bytes (tagged JSON, UTF-8).

    Parameters
    ----------
    state : dict
        Attribute name -> value (floats, ints, bools, str, None, lists, tuples, dicts).

    Returns
    -------
    bytes

    Raises
    ------
    TypeError
        A value of another type (the slave's wrapper logs it instead).
    """
    return json.dumps(_tagged(state), allow_nan=True).encode("utf-8")


def state_from_bytes(data) -> dict:
    """The inverse of :func:`state_to_bytes`.

    Parameters
    ----------
    data : bytes
        What :func:`state_to_bytes` wrote.

    Returns
    -------
    dict
        The state, equal to the one written (tuples as tuples, floats bit for bit).

    Raises
    ------
    ValueError
        ``data`` is not such a state (the slave's wrapper logs it instead).
    """
    state = _untagged(json.loads(bytes(data).decode("utf-8")))
    if not isinstance(state, dict):
        raise ValueError("not a gyrobot FMU state")
    return state


class FmuState:
    """The FMU state methods pythonfmu and pythonfmu3 call (a mixin of the slave core,
    which provides ``log``, ``ERROR`` and ``failure``)."""

    def _get_fmu_state(self):
        """fmiGetFMUstate: a deep copy of the instance's state attributes (never raises;
        None after logging, if the state cannot be copied)."""
        try:
            return {k: _copied(v) for k, v in self.__dict__.items() if k not in NOT_STATE}
        except Exception as exc:  # never raise into pythonfmu
            self._state_error("get", exc)
            return None

    def _set_fmu_state(self, state):
        """fmiSetFMUstate: the instance as it was when ``state`` was taken (never raises;
        a state that cannot be set is logged and refuses every later step)."""
        try:
            if not isinstance(state, dict):
                raise TypeError(f"not a gyrobot FMU state: {type(state).__name__}")
            self.__dict__.update({k: _copied(v) for k, v in state.items()})
        except Exception as exc:  # never raise into pythonfmu
            self._state_error("set", exc)
            self.failure = f"{type(self).__name__} '{self.instance_name}': FMU state not set"

    @staticmethod
    def _fmu_state_to_bytes(state):
        try:
            return state_to_bytes(state)
        except Exception:  # never raise: an empty serialisation fails to deserialise
            return b""

    @staticmethod
    def _fmu_state_from_bytes(data):
        try:
            return state_from_bytes(data)
        except Exception:  # never raise: None is refused by _set_fmu_state (logged there)
            return None

    def _state_error(self, verb, exc):
        self.log(f"{type(self).__name__} '{self.instance_name}': could not {verb} the FMU "
                 f"state: {type(exc).__name__}: {exc}", status=self.ERROR)
