"""SSP 1.0 transformations (``ssc:LinearTransformation``, ``ssc:BooleanMappingTransformation``,
``ssc:IntegerMappingTransformation``) as one value type: read from a connection or an
``ssm:MappingEntry``, composed along a chain of connections, applied to a parameter value.

The standard (SSP 1.0.1, 4.5.2 "Transformation Choice"): a LinearTransformation gives
target = factor * source + offset, after any unit conversion (unless
``suppressUnitConversion``); a mapping transformation replaces each listed source value by
its target, and keeps a value it does not list unchanged (partial mappings are allowed);
its entries must be unambiguous (one entry per source value).
"""

from __future__ import annotations

from dataclasses import dataclass
from xml.etree import ElementTree as ET

from orchestrator.ssp.names import _q

#: the transformation elements applied, by the type of the values they take
KINDS = {"LinearTransformation": "Real", "BooleanMappingTransformation": "Boolean",
         "IntegerMappingTransformation": "Integer"}


@dataclass(frozen=True)
class Transform:
    """target = factor * source + offset (Real), or ``table`` applied to an Integer or
    Boolean value (a value it does not list passes unchanged).

    ``table`` is a tuple of (source, target) pairs sorted by source (Booleans as 0/1), or
    None; ``kind`` is "Boolean" or "Integer" for a table, None for a linear one."""

    factor: float = 1.0
    offset: float = 0.0
    table: tuple[tuple[int, int], ...] | None = None
    kind: str | None = None

    @property
    def identity(self) -> bool:
        """True when the value passes unchanged."""
        return self.factor == 1.0 and self.offset == 0.0 and not self.table

    def then(self, after: Transform) -> Transform:
        """``after`` applied to the result of ``self`` (a chain ``self`` then ``after``).

        Raises
        ------
        ValueError
            A linear transformation composed with a mapping (values of different types).
        """
        if self.identity:
            return after
        if after.identity:
            return self
        if self.table is None and after.table is None:
            return Transform(after.factor * self.factor,
                             after.factor * self.offset + after.offset)
        if self.table is None or after.table is None:
            raise ValueError("a LinearTransformation (Real values) and a mapping "
                             "transformation (Integer or Boolean values) on one chain")
        if self.kind != after.kind:
            raise ValueError(f"a {self.kind} and an {after.kind} mapping on one chain")
        first, second = dict(self.table), dict(after.table)
        out = {}
        for v in sorted(set(first) | set(second)):
            y = first.get(v, v)
            y = second.get(y, y)
            if y != v:
                out[v] = y
        return Transform(table=tuple(out.items()), kind=self.kind) if out else Transform()

    def apply(self, value):
        """The transformed value (a Real: float; a mapping: the mapped int or bool)."""
        if self.table is not None:
            y = dict(self.table).get(int(value), int(value))
            return bool(y) if self.kind == "Boolean" else y
        if self.identity:
            return value
        return self.factor * float(value) + self.offset

    def options(self) -> dict:
        """The keys of a YAML connection that carry it (docs/system.md): ``factor`` and
        ``offset``, or ``map`` (source -> target); empty for the identity."""
        if self.identity:
            return {}
        if self.table is not None:
            return {"map": {(bool(s) if self.kind == "Boolean" else s):
                            (bool(t) if self.kind == "Boolean" else t)
                            for s, t in self.table}}
        return {"factor": self.factor, "offset": self.offset}


def unit_transform(factor: float, offset: float) -> Transform:
    """The Transform of a unit conversion (``orchestrator.ssp.read.unit_conversion``)."""
    return Transform(factor, offset)


def _bool(text: str) -> int:
    t = (text or "").strip()
    if t not in ("true", "false", "1", "0"):
        raise ValueError(f"{text!r} is not a Boolean (true, false, 1, 0)")
    return int(t in ("true", "1"))


def _int(text: str) -> int:
    try:
        v = int((text or "").strip())
    except ValueError:
        raise ValueError(f"{text!r} is not an Integer") from None
    if not -2**31 <= v < 2**31:
        raise ValueError(f"{v} does not fit a 32-bit Integer")
    return v


def read_transform(owner: ET.Element) -> tuple[Transform | None, str | None]:
    """The transformation an ``ssd:Connection`` or ``ssm:MappingEntry`` carries.

    Parameters
    ----------
    owner : xml.etree.ElementTree.Element
        The connection or mapping entry.

    Returns
    -------
    transform : Transform or None
        None when it carries none.
    problem : str or None
        Why it cannot be read: more than one transformation, a malformed number, a
        ``ssc:MapEntry`` value that is not of the mapping's type, two entries of one source
        value (the standard: entries must be unambiguous).
    """
    found = [(c, c.tag.rpartition("}")[2]) for c in owner
             if c.tag in {_q("ssc", k) for k in KINDS}]
    if not found:
        return None, None
    if len(found) > 1:
        return None, ("more than one transformation (" + ", ".join(f"ssc:{k}" for _, k in found)
                      + "): the standard allows exactly one")
    el, name = found[0]
    if name == "LinearTransformation":
        try:
            return Transform(float(el.get("factor", 1)), float(el.get("offset", 0))), None
        except ValueError as exc:
            return None, f"ssc:LinearTransformation: not a number: {exc}"
    kind = KINDS[name]
    parse = _bool if kind == "Boolean" else _int
    table: dict[int, int] = {}
    for i, entry in enumerate(el.iterfind(_q("ssc", "MapEntry"))):
        try:
            s, t = parse(entry.get("source")), parse(entry.get("target"))
        except ValueError as exc:
            return None, f"ssc:{name}/ssc:MapEntry[{i}]: {exc}"
        if s in table:
            return None, (f"ssc:{name}/ssc:MapEntry[{i}]: a second entry for the source "
                          f"value {entry.get('source')!r} (entries must be unambiguous)")
        table[s] = t
    pairs = tuple(sorted((s, t) for s, t in table.items() if s != t))
    return Transform(table=pairs, kind=kind), None  # (an empty table keeps its kind)
