"""The raw FMI get/set calls of the value store's types: FMI 3.0 Float32, Int8 ... UInt64,
Enumeration (an Int64), String and Binary, and FMI 2.0 String
(:data:`~orchestrator.system.modelinfo.VALUE_TYPES`).

Values are Python objects: ``float`` (Float32, exact both ways), ``int`` (the integer
types; an Enumeration is its item's value), ``str`` (String, UTF-8 in the FMU; a NULL
pointer reads as ``""``) and ``bytes`` (Binary, NUL bytes included: its size is passed).
Each call builds its ctypes arrays (the reference loop moves these types; the compiled
loop does not run a plan that has them, docs/system.md "Types").
"""

from __future__ import annotations

import ctypes

#: FMI 3.0 value-store type -> (the fmi3Get*/fmi3Set* suffix, its ctypes element type)
FMI3_VALUE_TYPES = {
    "Float32": ("Float32", ctypes.c_float), "Int8": ("Int8", ctypes.c_int8),
    "UInt8": ("UInt8", ctypes.c_uint8), "Int16": ("Int16", ctypes.c_int16),
    "UInt16": ("UInt16", ctypes.c_uint16), "UInt32": ("UInt32", ctypes.c_uint32),
    "Int64": ("Int64", ctypes.c_int64), "UInt64": ("UInt64", ctypes.c_uint64),
    "Enumeration": ("Int64", ctypes.c_int64), "String": ("String", ctypes.c_char_p),
    "Binary": ("Binary", ctypes.POINTER(ctypes.c_uint8)),
}

_c, _P = ctypes, ctypes.POINTER


def fmi3_value_prototypes(inst, vr, status) -> dict:
    """name -> (restype, argtypes) of the fmi3Get*/fmi3Set* functions of
    :data:`FMI3_VALUE_TYPES` (fmi3FunctionTypes.h), given the instance, value-reference
    pointer and status ctypes types."""
    out = {}
    for suffix, ctype in FMI3_VALUE_TYPES.values():
        for verb in ("Get", "Set"):
            if suffix == "Binary":  # sizes, then values
                out[f"fmi3{verb}Binary"] = (status, [inst, vr, _c.c_size_t, _P(_c.c_size_t),
                                                     _P(ctype), _c.c_size_t])
            else:
                out[f"fmi3{verb}{suffix}"] = (status, [inst, vr, _c.c_size_t, _P(ctype),
                                                       _c.c_size_t])
    return out


#: the core types as elements of an FMI 3.0 array (their own calls, all values at once)
_CORE = {"Real": ("Float64", ctypes.c_double), "Integer": ("Int32", ctypes.c_int32),
         "Boolean": ("Boolean", ctypes.c_bool)}


def _suffix(fmi: str, vtype: str) -> tuple[str, object]:
    if fmi == "fmi2":  # FMI 2.0: String is the only value-store type
        return "String", ctypes.c_char_p
    return FMI3_VALUE_TYPES.get(vtype) or _CORE[vtype]


def raw_get(slave, vtype: str, vrs: list[int], n_values: int | None = None) -> tuple[int,
                                                                                   list]:
    """One fmi*Get<type> call of ``vrs`` on ``slave`` (an FMU instance, bound to its
    library).

    Parameters
    ----------
    slave : FMUInstance
        Its ``FMI`` ("fmi2" / "fmi3"), ``_raw`` and ``_handle``.
    vtype : str
        A type of :data:`FMI3_VALUE_TYPES` (FMI 2.0: String).
    vrs : list of int
        The value references.
    n_values : int, optional
        The number of values (FMI 3.0 ``nValues``: an array's size); default one per
        value reference.

    Returns
    -------
    (int, list)
        The FMI status and the values as Python objects (empty values when the status is
        above warning).
    """
    suffix, ctype = _suffix(slave.FMI, vtype)
    nvr = len(vrs)
    n = nvr if n_values is None else n_values
    refs = (ctypes.c_uint * nvr)(*vrs)
    out = (ctype * n)()
    fn = slave._raw(f"{slave.FMI}Get{suffix}")
    if suffix == "Binary":
        sizes = (ctypes.c_size_t * n)()
        st = fn(slave._handle, refs, nvr, sizes, out, n)
        if st > 1:
            return st, []
        return st, [ctypes.string_at(out[i], sizes[i]) if sizes[i] else b""
                    for i in range(n)]
    st = fn(slave._handle, refs, n, out) if slave.FMI == "fmi2" else \
        fn(slave._handle, refs, nvr, out, n)
    if st > 1:
        return st, []
    if suffix == "String":
        return st, [(x or b"").decode("utf-8") for x in out]
    return st, list(out)


def raw_set(slave, vtype: str, vrs: list[int], values) -> int:
    """One fmi*Set<type> call of ``vrs`` on ``slave`` with ``values`` (Python objects of
    the type: float, int, str, bytes); returns the FMI status. Parameters: as
    :func:`raw_get`."""
    suffix, ctype = _suffix(slave.FMI, vtype)
    nvr, n = len(vrs), len(values)  # an array: one value reference, all its values
    refs = (ctypes.c_uint * nvr)(*vrs)
    fn = slave._raw(f"{slave.FMI}Set{suffix}")
    if suffix == "Binary":
        blobs = [(ctypes.c_uint8 * max(1, len(b))).from_buffer_copy(bytes(b) or b"\0")
                 for b in values]
        sizes = (ctypes.c_size_t * n)(*[len(b) for b in values])
        arr = (ctype * n)(*[ctypes.cast(b, ctype) for b in blobs])
        return fn(slave._handle, refs, nvr, sizes, arr, n)
    if suffix == "String":
        encoded = [str(x).encode("utf-8") for x in values]  # alive during the call
        arr = (ctype * n)(*encoded)
    elif suffix in ("Float32", "Float64"):
        arr = (ctype * n)(*[float(x) for x in values])
    elif suffix == "Boolean":
        arr = (ctype * n)(*[bool(x) for x in values])
    else:
        arr = (ctype * n)(*[int(x) for x in values])
    return fn(slave._handle, refs, n, arr) if slave.FMI == "fmi2" else \
        fn(slave._handle, refs, nvr, arr, n)


def get_element(slave, var) -> tuple[int, object]:
    """``(status, value)`` of one element of an FMI 3.0 array (the whole array read)."""
    index, size = var.element
    st, values = raw_get(slave, var.type, [var.vr], size)
    return st, (values[index] if values else None)


def set_elements(slave, vtype: str, vr: int, size: int, changes: dict) -> int:
    """Set some elements of one FMI 3.0 array (index -> value): the array read, changed
    and set whole (FMI 3.0 sets an array's values together); returns the worst status."""
    st, values = raw_get(slave, vtype, [vr], size)
    if st > 1:
        return st
    for index, value in changes.items():
        values[index] = value
    return max(st, raw_set(slave, vtype, [vr], values))


def bound_value_calls(slave, pull, pull_buf, push, push_buf, rec=(), rec_buf=None) -> tuple:
    """The (pull, push, pull_recorded) calls of :meth:`Slave.bind_values
    <orchestrator.cosim.slave.Slave.bind_values>` for an FMU: per side, one raw call per
    type (its value references resolved once), each moving the values between the FMU
    and the object-array views; None for a side that moves nothing."""
    variables = slave.model.variables

    def side(names, buf, getting):
        if not names:
            return None
        groups, arrays = {}, {}
        for i, name in enumerate(names):
            v = variables[name]
            if v.element is None:  # scalars: one call per type
                groups.setdefault(v.type, []).append(i)
            else:  # elements: one call per array, all its values
                arrays.setdefault((v.type, v.vr, v.element[1]), []).append(
                    (i, v.element[0]))
        plan = [(vtype, [variables[names[i]].vr for i in pos], pos)
                for vtype, pos in groups.items()]

        def get():
            worst = 0
            for vtype, vrs, pos in plan:
                st, values = raw_get(slave, vtype, vrs)
                worst = max(worst, st)
                for i, x in zip(pos, values, strict=False):
                    buf[i] = x
            for (vtype, vr, size), where in arrays.items():
                st, values = raw_get(slave, vtype, [vr], size)
                worst = max(worst, st)
                for i, index in where if values else ():
                    buf[i] = values[index]
            return worst

        def put():
            worst = 0
            for vtype, vrs, pos in plan:
                worst = max(worst, raw_set(slave, vtype, vrs, [buf[i] for i in pos]))
            for (vtype, vr, size), where in arrays.items():
                worst = max(worst, set_elements(slave, vtype, vr, size,
                                                {index: buf[i] for i, index in where}))
            return worst

        return get if getting else put

    return side(pull, pull_buf, True), side(push, push_buf, False), side(rec, rec_buf, True)


def as_value(vtype: str, value):
    """A value set by name (a start value, ``--set``) as the raw calls take it: a Binary
    written as hexadecimal text becomes its bytes; anything else is unchanged."""
    if vtype == "Binary" and isinstance(value, str):
        return bytes.fromhex(value)
    return value
