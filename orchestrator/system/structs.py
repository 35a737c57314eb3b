"""Raw mappings checked into frozen msgspec Structs, with every problem located.

The schemas (:mod:`orchestrator.system.schema`, the experiment's in
:mod:`orchestrator.sweep.cases`, :mod:`orchestrator.sweep.montecarlo`,
:mod:`orchestrator.results.metrics`) are `msgspec <https://jcristharif.com/msgspec/>`_
Structs. msgspec checks a value against a type strictly (a string never becomes a
number, a number never a boolean; bounds, patterns and Literal choices from
``Annotated[..., msgspec.Meta(...)]``), but it stops at the first problem. :func:`check`
walks the schema's structure itself (Structs, mappings, lists, tuples, unions), so that
one call reports every problem at once, each at its location
(``components.robot.parameters.m``, ``connections[3]``). Each type is compiled once into
a checker: a part msgspec converts alone (a component, the ``simulation:`` mapping) is
one msgspec call, walked only when it holds a problem. A Struct's ``__post_init__``
raising ``ValueError`` is a problem of the Struct's location.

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


class Strict(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """The base of every mapping of the schemas: frozen, no key beside its fields. Each
    subclass is declared ``kw_only=True`` (msgspec's option holds for the fields of the
    class that sets it), so that a required field may follow an optional one."""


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
        ``(location, message)`` for every problem found (in a mapping: its unknown keys,
        then its fields in the schema's order); empty when the value is valid.
    """
    problems: Problems = []
    out = _checker(tp)(value, loc, problems)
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
        metas = tuple(m for m in extra if isinstance(m, msgspec.Meta))
        return base, metas, tuple(m for m in extra if not isinstance(m, msgspec.Meta))
    return tp, (), ()


def _plain(base, metas):
    """``base`` with msgspec's ``Meta`` bounds and without the markers."""
    return Annotated[(base, *metas)] if metas else base


def _members(tp) -> tuple | None:
    """The members of a union type, else None."""
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        return typing.get_args(tp)
    return None


def _union_of(members):
    """The union of types (one type: itself)."""
    return functools.reduce(operator.or_, members)


def _inner_types(tp) -> tuple:
    """The types a type is made of: a Struct's fields, a container's items, a union's
    members (its ``Annotated`` base included)."""
    base = _split(tp)[0]
    if _is_struct(base):
        return tuple(f.type for f in msgspec.structs.fields(base))
    return tuple(a for a in typing.get_args(base) if a is not Ellipsis)


@functools.cache
def _marked(tp) -> bool:
    """Whether a type holds, anywhere inside, a marker msgspec does not know."""
    return bool(_split(tp)[2]) or any(_marked(t) for t in _inner_types(tp))


@functools.cache
def _native(tp) -> bool:
    """Whether msgspec converts ``tp`` alone: no marker inside, no untagged union of
    Structs."""
    if _marked(tp):
        return False
    try:
        msgspec.inspect.type_info(tp)
    except TypeError:
        return False
    return True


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
    the items are checked one by one."""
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


# Each type of a schema is compiled once into a checker, ``checker(value, loc, problems)``
# -> the checked value, or _BAD with its problems appended. A type msgspec converts alone
# is converted by msgspec in one call; only a value with a problem is walked, to find every
# problem.

@functools.cache
def _checker(tp):
    base, metas, markers = _split(tp)
    for m in markers:
        if isinstance(m, Choose):
            return _choosing(m.pick)
    inner = _converting(_plain(base, metas)) if _native(tp) else _walking(base, metas)
    afters = [m.func for m in markers if isinstance(m, After)]
    return _after(inner, afters) if afters else inner


def _choosing(pick):
    chosen = {}  # id(member) -> its checker (the members are the schema's constants)

    def run(value, loc, problems):
        try:
            member = pick(value)
        except ValueError as exc:
            problems.append((loc, str(exc)))
            return _BAD
        check_member = chosen.get(id(member))
        if check_member is None:
            check_member = chosen[id(member)] = _checker(member)
        return check_member(value, loc, problems)
    return run


def _after(inner, funcs):
    def run(value, loc, problems):
        out = inner(value, loc, problems)
        if out is _BAD:
            return out
        try:
            for func in funcs:
                out = func(out)
        except ValueError as exc:
            problems.append((loc, str(exc)))
            return _BAD
        return out
    return run


def _boxed(tp):
    """``convert(value)``: msgspec's strict conversion of ``value`` to ``tp``, through a
    one-field Struct (msgspec keeps a Struct's compiled type; a bare type is analysed
    again at every call)."""
    if _is_struct(tp):
        return lambda value: msgspec.convert(value, tp, strict=True)
    box = msgspec.defstruct("Box", [("v", tp)])
    return lambda value: msgspec.convert({"v": value}, box, strict=True).v


def _converting(tp):
    """A type msgspec converts alone: one conversion; the walk only for a problem (and
    compiled only then: most runs never need it)."""
    convert = _boxed(tp)
    walk = []

    def run(value, loc, problems):
        try:
            return convert(value)
        except msgspec.ValidationError:
            if not walk:
                walk.append(_walking(*_split(tp)[:2]))
            return walk[0](value, loc, problems)
    return run


def _walking(base, metas):
    """A checker that checks a value part by part, every problem located."""
    if metas and _shape(base) != "scalar":  # a container's own bounds (min_length ...)
        bounds, inner = _scalar(_plain(_shallow(base), metas)), _walking(base, ())

        def bounded(value, loc, problems):
            if bounds(value, loc, problems) is _BAD:
                return _BAD
            return inner(value, loc, problems)
        return bounded
    members = _members(base)
    if members is not None and (_shape(base) != "scalar" or _marked(base)):
        return _union(members)
    if _is_struct(base):
        return _struct(base)
    if typing.get_origin(base) is dict:
        return _mapping(base)
    if typing.get_origin(base) in (list, tuple):
        return _sequence(base)
    return _scalar(_plain(base, metas))


def _union(members):
    """A union holding containers or markers: the member of the value's shape (a union of
    two mapping types needs :class:`Choose`)."""
    by_shape = {shape: [_checker(m) for m in members if m is not type(None)
                        and _shape(m) in (shape, "mixed")]
                for shape in ("mapping", "list")}
    scalars = [m for m in members if _shape(m) == "scalar"]
    others = [m for m in scalars if m is not type(None)]
    if len(others) == 1:  # its markers apply
        scalar = _checker(others[0])
    else:
        scalar = _scalar(_union_of(scalars)) if scalars else None
    anything = _scalar(_union_of([_shallow(m) for m in members]))  # what was expected
    nullable = type(None) in members

    def run(value, loc, problems):
        if value is None and nullable:
            return None
        if isinstance(value, dict | list | tuple):
            fits = by_shape["mapping" if isinstance(value, dict) else "list"]
            if len(fits) == 1:
                return fits[0](value, loc, problems)
        elif scalar is not None:
            return scalar(value, loc, problems)
        return anything(value, loc, problems)
    return run


def _struct(struct):
    fields = [(f.encode_name, f.name, _checker(f.type), f.required)
              for f in msgspec.structs.fields(struct)]
    names = [f[0] for f in fields]

    def run(value, loc, problems):
        if not isinstance(value, dict):
            problems.append((loc, f"expected a mapping (got {shown(value)})"))
            return _BAD
        ok = True
        for key in value:
            if key not in names:
                problems.append((_at(loc, key), unknown_key(key, names)))
                ok = False
        kwargs = {}
        for key, name, check_field, required in fields:
            if key in value:
                got = check_field(value[key], _at(loc, key), problems)
                if got is _BAD:
                    ok = False
                else:
                    kwargs[name] = got
            elif required:
                problems.append((_at(loc, key), "required key is missing"))
                ok = False
        if not ok:
            return _BAD
        try:
            return struct(**kwargs)  # its __post_init__ checks the whole
        except (ValueError, TypeError) as exc:
            problems.append((loc, str(exc)))
            return _BAD
    return run


def _mapping(tp):
    args = typing.get_args(tp)
    key_type, item_type = args if len(args) == 2 else (Any, Any)
    key_check, item_check = _checker(key_type), _checker(item_type)

    def run(value, loc, problems):
        if not isinstance(value, dict):
            problems.append((loc, f"expected a mapping (got {shown(value)})"))
            return _BAD
        out, ok = {}, True
        for key, item in value.items():
            k = key_check(key, _at(loc, key), problems)
            v = item_check(item, _at(loc, key), problems)
            if k is _BAD or v is _BAD:
                ok = False
            else:
                out[k] = v
        return out if ok else _BAD
    return run


def _sequence(tp):
    args = tuple(typing.get_args(tp))
    is_tuple = typing.get_origin(tp) is tuple
    fixed = is_tuple and not (len(args) == 2 and args[1] is Ellipsis)
    checks = [_checker(a) for a in (args if fixed else args[:1] or (Any,))]

    def run(value, loc, problems):
        if not isinstance(value, list | tuple):
            problems.append((loc, f"expected a list (got {shown(value)})"))
            return _BAD
        if fixed and len(value) != len(args):
            problems.append((loc, f"expected a list of {len(args)} items "
                                  f"(got {shown(value)})"))
            return _BAD
        out, ok = [], True
        for i, item in enumerate(value):
            got = checks[i if fixed else 0](item, _at(loc, i), problems)
            ok = ok and got is not _BAD
            out.append(got)
        if not ok:
            return _BAD
        return tuple(out) if is_tuple else out
    return run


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


def _scalar(tp):
    """A checker of a scalar type (or a container checked whole): msgspec's conversion,
    its problem in the schema's words."""
    convert = _boxed(tp)

    def run(value, loc, problems):
        try:
            return convert(value)
        except msgspec.ValidationError as exc:
            problems.append((loc, _message(str(exc), value, tp)))
            return _BAD
    return run
