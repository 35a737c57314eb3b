"""Raw mappings checked into frozen msgspec Structs, with every problem located.

The schemas (:mod:`orchestrator.system.schema`, the experiment's in
:mod:`orchestrator.sweep.cases`, :mod:`orchestrator.sweep.montecarlo`,
:mod:`orchestrator.results.metrics`) are `msgspec <https://jcristharif.com/msgspec/>`_
Structs. msgspec checks a value against a type strictly (a string never becomes a
number, a number never a boolean; bounds, patterns and Literal choices from
``Annotated[..., msgspec.Meta(...)]``), but it stops at the first problem. :func:`check`
walks the schema's structure itself (Structs, mappings, lists, tuples, unions), so that
one call reports every problem at once, each at its location
(``components.robot.parameters.m``, ``connections[3]``): msgspec checks each scalar. A
Struct's ``__post_init__`` raising ``ValueError`` is a problem of the Struct's location.

Two markers, in ``Annotated[...]`` beside msgspec's ``Meta``, say what msgspec cannot:

- :class:`Choose`: which member of a union a raw value is checked as (a component: an FMU
  or a signals table; a distribution: by its ``dist`` key);
- :class:`After`: a function of the checked value that raises ``ValueError`` if it is
  still not allowed (a connection's syntax, a file stem) and returns the value kept (a
  mapping ``{a: b}`` as hashable pairs).
"""

from __future__ import annotations

import difflib
import functools
import operator
import re
import types
import typing
from typing import Annotated, Any

import msgspec

#: the most characters of a given value a problem message repeats
MAX_SHOWN = 200


def shown(value) -> str:
    """``repr(value)``, cut to :data:`MAX_SHOWN` characters (a message never prints an
    unbounded input: a YAML alias bomb expands to megabytes)."""
    text = repr(value)
    return text if len(text) <= MAX_SHOWN else \
        f"{text[:MAX_SHOWN]}... ({len(text)} characters)"


class Choose:
    """``Annotated[A | B, Choose(pick)]``: ``pick(value)`` returns the member a raw
    value is checked as (or raises ValueError with the problem's message)."""

    def __init__(self, pick):
        self.pick = pick


class After:
    """``Annotated[T, After(f)]``: once a value is a ``T``, ``f(value)`` is kept; it
    raises ValueError (its message is the problem) if the value is still not allowed."""

    def __init__(self, func):
        self.func = func


Problems = list[tuple[str, str]]


def check(value, tp, loc: str = ""):
    """Check a raw value (from YAML, JSON or SSP) against a schema type.

    Parameters
    ----------
    value : object
        The raw value: mappings, lists and scalars.
    tp : type
        A Struct class, or any type of the schemas (``dict[str, Value]``, ...).
    loc : str, optional
        The value's location, prepended to every problem's.

    Returns
    -------
    value : object or None
        The checked value (Structs built, defaults filled in, lists of tuples as tuples);
        None when there are problems.
    problems : list of (str, str)
        ``(location, message)`` for every problem found, in the order of the input; empty
        when the value is valid.
    """
    problems: Problems = []
    out = _check(value, tp, loc, problems)
    return (None if problems else out), problems


def allowed_keys(struct: type) -> list[str]:
    """The keys a Struct's mapping may hold, as written in YAML (renamed fields by their
    name there, e.g. ``validate``), in the order of its fields."""
    return [f.encode_name for f in msgspec.structs.fields(struct)]


def unknown_key(key, keys: list[str]) -> str:
    """The message of an unknown key among ``keys`` (its near matches, or the keys)."""
    msg = "unknown key (a typo?)"
    close = difflib.get_close_matches(str(key), keys, n=3)
    if close:
        return f"{msg}; did you mean {' or '.join(map(repr, close))}?"
    return f"{msg}; allowed: {', '.join(keys)}" if keys else msg


class _Bad:
    """The result of a value with problems (they are in the problems list)."""


_BAD = _Bad()


def _at(loc: str, key) -> str:
    if isinstance(key, int):
        return f"{loc}[{key}]"
    return f"{loc}.{key}" if loc else str(key)


def _is_struct(tp) -> bool:
    return isinstance(tp, type) and issubclass(tp, msgspec.Struct)


def _split(tp):
    """``(base, metas, markers)`` of a possibly ``Annotated`` type."""
    if typing.get_origin(tp) is Annotated:
        base, *extra = typing.get_args(tp)
        metas = [m for m in extra if isinstance(m, msgspec.Meta)]
        return base, metas, [m for m in extra if not isinstance(m, msgspec.Meta)]
    return tp, [], []


def _plain(base, metas):
    """``base`` with msgspec's ``Meta`` bounds and without the markers."""
    return Annotated[(base, *metas)] if metas else base


def _members(tp) -> tuple | None:
    """The members of a union type, else None."""
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        return typing.get_args(tp)
    return None


def _marked(tp) -> bool:
    """Whether a scalar type holds a marker msgspec does not know (:class:`After`, ...)."""
    base, _, markers = _split(tp)
    return bool(markers) or any(_marked(m) for m in (_members(base) or ()))


def _union_of(members):
    """The union of types (one type: itself)."""
    return functools.reduce(operator.or_, members)


def _shape(tp) -> str:
    """What raw value a type takes: ``mapping``, ``list`` or ``scalar``."""
    base = _split(tp)[0]
    if _is_struct(base) or typing.get_origin(base) is dict or base is dict:
        return "mapping"
    if typing.get_origin(base) in (list, tuple) or base in (list, tuple):
        return "list"
    members = _members(base)
    if members is not None:
        shapes = {_shape(m) for m in members}
        return shapes.pop() if len(shapes) == 1 else "mixed"
    return "scalar"


def _shallow(tp):
    """``tp`` for msgspec with every container's items as ``Any`` (its own bounds kept):
    the items are checked one by one by :func:`_check`."""
    base, metas, _ = _split(tp)
    members = _members(base)
    if members is not None:
        out = _union_of([_shallow(m) for m in members])
    elif _is_struct(base) or typing.get_origin(base) is dict:
        out = dict[Any, Any]
    elif typing.get_origin(base) in (list, tuple):
        out = list[Any]
    else:
        out = base
    return _plain(out, metas)


def _check(value, tp, loc: str, problems: Problems):
    base, metas, markers = _split(tp)
    for m in markers:
        if isinstance(m, Choose):
            try:
                member = m.pick(value)
            except ValueError as exc:
                problems.append((loc, str(exc)))
                return _BAD
            return _check(value, member, loc, problems)
    if metas and _shape(base) != "scalar" and \
            _scalar(value, _plain(_shallow(base), metas), loc, problems) is _BAD:
        return _BAD  # a container's own bounds (min_length ...)
    members = _members(base)
    if members is not None and (_shape(base) != "scalar" or _marked(base)):
        out = _union(value, members, loc, problems)
    elif _is_struct(base):
        out = _struct(value, base, loc, problems)
    elif typing.get_origin(base) is dict:
        out = _mapping(value, base, loc, problems)
    elif typing.get_origin(base) in (list, tuple):
        out = _sequence(value, base, loc, problems)
    else:
        out = _scalar(value, _plain(base, metas), loc, problems)
    for m in markers:
        if isinstance(m, After) and out is not _BAD:
            try:
                out = m.func(out)
            except ValueError as exc:
                problems.append((loc, str(exc)))
                return _BAD
    return out


def _union(value, members, loc, problems):
    """A union holding containers or markers: the member of the value's shape (a union of
    two mapping types needs :class:`Choose`)."""
    if value is None and type(None) in members:
        return None
    shape = "mapping" if isinstance(value, dict) else \
        "list" if isinstance(value, list | tuple) else "scalar"
    fits = [m for m in members if _shape(m) in (shape, "mixed") and m is not type(None)]
    if len(fits) == 1 and shape != "scalar":
        return _check(value, fits[0], loc, problems)
    scalars = [m for m in members if _shape(m) == "scalar"]
    if shape == "scalar" and scalars:
        others = [m for m in scalars if m is not type(None)]
        if len(others) == 1 and value is not None:  # its markers apply
            return _check(value, others[0], loc, problems)
        return _scalar(value, _union_of(scalars), loc, problems)
    return _scalar(value, _union_of([_shallow(m) for m in members]), loc,
                   problems)  # msgspec's message of what was expected


def _struct(value, struct, loc, problems):
    if not isinstance(value, dict):
        problems.append((loc, f"expected a mapping (got {shown(value)})"))
        return _BAD
    fields = msgspec.structs.fields(struct)
    names = [f.encode_name for f in fields]
    ok = True
    for key in value:
        if key not in names:
            problems.append((_at(loc, key), unknown_key(key, names)))
            ok = False
    kwargs = {}
    for f in fields:
        if f.encode_name in value:
            got = _check(value[f.encode_name], f.type, _at(loc, f.encode_name), problems)
            if got is _BAD:
                ok = False
            else:
                kwargs[f.name] = got
        elif f.required:
            problems.append((_at(loc, f.encode_name), "required key is missing"))
            ok = False
    if not ok:
        return _BAD
    try:
        return struct(**kwargs)  # its __post_init__ checks the whole
    except (ValueError, TypeError) as exc:
        problems.append((loc, str(exc)))
        return _BAD


def _mapping(value, tp, loc, problems):
    if not isinstance(value, dict):
        problems.append((loc, f"expected a mapping (got {shown(value)})"))
        return _BAD
    args = typing.get_args(tp)
    key_type, item_type = args if len(args) == 2 else (Any, Any)
    out, ok = {}, True
    for key, item in value.items():
        k = _scalar(key, key_type, _at(loc, key), problems)
        v = _check(item, item_type, _at(loc, key), problems)
        if k is _BAD or v is _BAD:
            ok = False
        else:
            out[k] = v
    return out if ok else _BAD


def _sequence(value, tp, loc, problems):
    if not isinstance(value, list | tuple):
        problems.append((loc, f"expected a list (got {shown(value)})"))
        return _BAD
    args = typing.get_args(tp)
    fixed = typing.get_origin(tp) is tuple and not (len(args) == 2 and args[1] is Ellipsis)
    if fixed and len(value) != len(args):
        problems.append((loc, f"expected a list of {len(args)} items (got {shown(value)})"))
        return _BAD
    out, ok = [], True
    for i, item in enumerate(value):
        item_type = args[i] if fixed else (args[0] if args else Any)
        got = _check(item, item_type, _at(loc, i), problems)
        ok = ok and got is not _BAD
        out.append(got)
    if not ok:
        return _BAD
    return tuple(out) if typing.get_origin(tp) is tuple else out


#: msgspec's words for a value's kind, as a problem message says them
_KINDS = {"int": "an integer", "float": "a number", "bool": "true or false",
          "str": "a string", "null": "null", "array": "a list", "object": "a mapping"}
_WORDS = {">": "greater than", ">=": "greater than or equal to", "<": "less than",
          "<=": "less than or equal to"}


def _kinds(text: str) -> str:
    names = [n.strip() for n in text.split("|")]
    if "float" in names and "int" in names:
        names.remove("int")
    words = [_KINDS.get(n, n) for n in names]
    return words[0] if len(words) == 1 else ", ".join(words[:-1]) + " or " + words[-1]


def _literal_choices(tp) -> list:
    base = _split(tp)[0]
    if typing.get_origin(base) is typing.Literal:
        return list(typing.get_args(base))
    return [c for m in (_members(base) or ()) for c in _literal_choices(m)]


def _bound(tp, kind: str):
    """``(operator, bound)`` of the ``Meta`` on the member ``kind`` (``int``, ``float``)
    of a type, as the schema writes it (msgspec says ``>= 1`` for an integer ``> 0``)."""
    for member in _members(_split(tp)[0]) or (tp,):
        base, metas, _ = _split(member)
        if getattr(base, "__name__", None) == kind:
            for meta in metas:
                for op, name in ((">", "gt"), (">=", "ge"), ("<", "lt"), ("<=", "le")):
                    if getattr(meta, name, None) is not None:
                        return op, str(getattr(meta, name))
    return None


def _message(text: str, value, tp) -> str:
    """A problem's message from msgspec's, in the words of the schema."""
    text = text.split(" - at `", 1)[0]
    got = f" (got {shown(value)})"
    m = re.fullmatch(r"Expected `([^`]+)`, got `[^`]+`", text)
    if m:
        return f"expected {_kinds(m.group(1))}{got}"
    m = re.fullmatch(r"Expected `(\w+)` (>=|>|<=|<) (\S+)", text)
    if m:
        op, bound = _bound(tp, m.group(1)) or (m.group(2), m.group(3))
        return f"must be {_WORDS[op]} {bound}{got}"
    m = re.fullmatch(r"Expected `str` matching regex (.+)", text)
    if m:
        return f"must match the pattern {m.group(1)}{got}"
    m = re.fullmatch(r"Expected `(array|object|str)` of length (>=|<=) (\d+)", text)
    if m:
        what = "character" if m.group(1) == "str" else "item"
        most = "at least" if m.group(2) == ">=" else "at most"
        n = int(m.group(3))
        return f"must have {most} {n} {what}{'' if n == 1 else 's'}{got}"
    if text.startswith("Invalid enum value"):
        choices = [repr(c) for c in _literal_choices(tp)]
        listed = choices[0] if len(choices) == 1 else \
            ", ".join(choices[:-1]) + " or " + choices[-1]
        return f"must be {listed}{got}"
    return f"{text}{got}"


def _scalar(value, tp, loc, problems):
    try:
        return msgspec.convert(value, tp, strict=True)
    except msgspec.ValidationError as exc:
        problems.append((loc, _message(str(exc), value, tp)))
        return _BAD
