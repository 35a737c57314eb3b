"""Read an SSP 1.0 system structure (an ``.ssp`` archive or a ``.ssd`` file) into the
mapping of a YAML system description (docs/interop.md)."""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree as ET

from orchestrator.errors import ConfigError
from orchestrator.ssp.flatten import (
    Edge,
    Tree,
    flat_name,
    locate,
    resolve,
    system_label,
    unconnected,
)
from orchestrator.ssp.names import (
    FMU_TYPE,
    GYROBOT_TYPE,
    NOTES_KEY,
    OSP_TYPE,
    SI_BASE,
    SSC_NS,
    SSD_NAME,
    SSD_TYPE,
    SSP_TYPE,
    SSV_NS,
    _q,
)
from orchestrator.ssp.strict import check_applied, prefixed
from orchestrator.ssp.transform import Transform, read_transform, unit_transform

# -- import -------------------------------------------------------------------------------------
_EXTRACTED: list[str] = []


@atexit.register
def _remove_extracted() -> None:  # pragma: no cover - runs at interpreter exit
    for d in _EXTRACTED:
        shutil.rmtree(d, ignore_errors=True)


def extract_ssp(path) -> Path:
    """Extract an SSP archive into a temporary folder (removed at exit).

    Parameters
    ----------
    path : str or pathlib.Path
        An ``.ssp`` file.

    Returns
    -------
    pathlib.Path
        The extracted ``SystemStructure.ssd``.

    Raises
    ------
    ConfigError
        Not a zip archive, or no ``SystemStructure.ssd`` at its root.
    """
    path = Path(path)
    if not zipfile.is_zipfile(path):
        raise ConfigError([("", "not an SSP archive (a zip file with a "
                                f"{SSD_NAME})")], str(path))
    tmp = tempfile.mkdtemp(prefix="gyrobot_ssp_")
    _EXTRACTED.append(tmp)
    with zipfile.ZipFile(path) as z:
        if SSD_NAME not in z.namelist():
            raise ConfigError([("", f"the archive has no {SSD_NAME} at its root")], str(path))
        z.extractall(tmp)  # zipfile drops absolute paths and '..' components
    return Path(tmp) / SSD_NAME


def _value(el: ET.Element, loc: str, problems):
    """The Python value of an ssv:Real/Integer/Boolean/String/Binary element."""
    kind = el.tag.rpartition("}")[2]
    text = el.get("value")
    if text is None:
        problems.append((loc, f"ssv:{kind} without a value attribute"))
        return None
    try:
        if kind == "Real":
            return float(text)
        if kind == "Integer":
            return int(text)
        if kind == "Boolean":
            if text.strip() not in ("true", "false", "1", "0"):
                raise ValueError(text)
            return text.strip() in ("true", "1")
        if kind in ("String", "Binary"):  # a Binary: its xs:hexBinary text, as YAML takes it
            return text
    except ValueError:
        problems.append((loc, f"{text!r} is not a valid ssv:{kind} value"))
        return None
    problems.append((loc, f"ssv:{kind} parameters are not supported (Real, Integer, "
                          f"Boolean, String, Binary are)"))
    return None


def _file_root(ssd_dir: Path, source: str, expected: str, loc: str, problems):
    """The root element of an .ssv/.ssm file named by ``source``, checked (None when it
    cannot be read or is not an ``expected`` element)."""
    try:
        root = ET.parse(ssd_dir / source).getroot()
    except (OSError, ET.ParseError) as exc:
        problems.append((loc, f"cannot read {source}: {exc}"))
        return None
    if root.tag != _q(*expected.split(":")):
        problems.append((loc, f"{source} is not an {expected} (its root is "
                              f"{prefixed(root.tag)})"))
        return None
    check_applied(root, source, problems)
    return root


def _mapping(binding: ET.Element, ssd_dir: Path, loc: str, problems) -> dict:
    """A binding's ssm:ParameterMapping as {name in the set: (name on the element, its
    Transform or None, suppressUnitConversion)}."""
    el = binding.find(_q("ssd", "ParameterMapping"))
    if el is None:
        return {}
    source = el.get("source")
    root = (_file_root(ssd_dir, source, "ssm:ParameterMapping", loc, problems) if source
            else el.find(_q("ssm", "ParameterMapping")))
    if root is None:
        return {}
    out = {}
    for i, e in enumerate(root.iterfind(_q("ssm", "MappingEntry"))):
        transform, msg = read_transform(e)
        if msg:
            problems.append((f"{loc}: ssm:MappingEntry[{i}]", msg))
        out[e.get("source")] = (e.get("target"), transform,
                                e.get("suppressUnitConversion") == "true")
    return out


def _parameter_sets(owner: ET.Element, ssd_dir: Path, loc: str, problems):
    """``(prefix, ssv:ParameterSet, mapping)`` of each ssd:ParameterBinding of ``owner`` (a
    component or the system), in document order."""
    path = f"{_q('ssd', 'ParameterBindings')}/{_q('ssd', 'ParameterBinding')}"
    for binding in owner.iterfind(path):
        prefix = binding.get("prefix", "")
        source = binding.get("source")
        if source:
            pset = _file_root(ssd_dir, source, "ssv:ParameterSet", loc, problems)
            if pset is None:
                continue
        else:
            pset = binding.find(f"{_q('ssd', 'ParameterValues')}/{_q('ssv', 'ParameterSet')}")
            if pset is None:
                continue
        yield prefix, pset, _mapping(binding, ssd_dir, loc, problems)


def _bound_values(owner: ET.Element, ssd_dir: Path, loc: str, problems):
    """``(name, value, unit, transform, suppress)`` of every parameter bound to ``owner``:
    the binding's prefix removed, then its mapping applied (an unmapped name stays as it
    is; a mapped one carries the entry's transformation and suppressUnitConversion)."""
    for prefix, pset, mapping in _parameter_sets(owner, ssd_dir, loc, problems):
        for p in pset.iterfind(f"{_q('ssv', 'Parameters')}/{_q('ssv', 'Parameter')}"):
            pname = p.get("name", "")
            pname, transform, suppress = mapping.get(pname, (pname, None, False))
            if prefix and pname.startswith(prefix):
                pname = pname[len(prefix):]
            typed = [c for c in p if c.tag.startswith(f"{{{SSV_NS}}}")
                     and not c.tag.endswith("}Annotations")]
            if not typed:
                problems.append((f"{loc}.{pname}", "parameter without a value"))
                continue
            yield (pname, _value(typed[0], f"{loc}.{pname}", problems), typed[0].get("unit"),
                   transform, suppress)


def _root(path: Path, ssd_path: Path):
    """The SSD's root element; a ConfigError for a file that is not one."""
    src = str(path)
    try:
        root = ET.parse(ssd_path).getroot()
    except OSError as exc:
        raise ConfigError([("", f"cannot read the file: {exc.strerror or exc}")], src) from None
    except ET.ParseError as exc:
        raise ConfigError([("", f"not valid XML: {exc}")], src) from None
    if root.tag != _q("ssd", "SystemStructureDescription"):
        raise ConfigError([("", f"not an SSP 1.0 system structure description (root "
                                f"element {root.tag})")], src)
    return root


def _connectors(el: ET.Element) -> dict:
    """Connector name -> (kind, unit or None) of a component."""
    out = {}
    for c in el.iterfind(f"{_q('ssd', 'Connectors')}/{_q('ssd', 'Connector')}"):
        real = c.find(_q("ssc", "Real"))
        out[c.get("name")] = (c.get("kind"), real.get("unit") if real is not None else None)
    return out


def _assign(comp: dict, connectors: dict, pname: str, value, unit, loc: str,
            problems, definitions: dict | None = None, transform: Transform | None = None,
            suppress: bool = False) -> None:
    """One bound value into ``comp`` (inputs under ``start``): its ssv unit converted to
    the connector's (both in ``definitions``, of one dimension; refused otherwise), then
    its mapping entry's transformation applied (SSP 1.0: unit conversion first, unless
    ``suppressUnitConversion``)."""
    kind, cunit = connectors.get(pname, (None, None))
    value = _converted(value, unit, cunit, definitions, suppress, f"{loc}.{pname}", problems)
    if value is None:
        return
    if transform is not None:
        msg = _transform_problem(transform, value)
        if msg:
            problems.append((f"{loc}.{pname}", msg))
            return
        value = transform.apply(value)
    comp.setdefault("start" if kind == "input" else "parameters", {})[pname] = value


def _converted(value, unit, cunit, definitions, suppress: bool, loc: str, problems):
    """``value`` in ``unit`` as a value in its connector's unit ``cunit`` (None, the
    problem recorded, when it cannot be converted: no connector unit, another dimension,
    a unit not defined, not a Real)."""
    if unit is None or unit == cunit or suppress or value is None:
        return value
    msg = ("its connector declares no unit: gyrobot converts a value's unit only to "
           "its connector's" if cunit is None else unit_problem(unit, cunit, definitions or {}))
    if msg or not isinstance(value, float):
        problems.append((loc, f"the value's unit {unit!r} is not the connector's "
                         f"({cunit!r}): {msg or 'not a Real value'}"))
        return None
    factor, offset = unit_conversion(unit, cunit, definitions)
    return factor * value + offset


def _transform_problem(transform: Transform, value) -> str | None:
    """Why a mapping entry's transformation cannot apply to ``value`` (its type)."""
    if transform.identity:
        return None
    want = transform.kind or "Real"
    have = ("Boolean" if isinstance(value, bool) else "Integer" if isinstance(value, int)
            else "Real" if isinstance(value, float) else "String")
    if want != have:
        name = {"Real": "LinearTransformation", "Boolean": "BooleanMappingTransformation",
                "Integer": "IntegerMappingTransformation"}[want]
        return f"an ssc:{name} applies to a {want} value; this value is {have}"
    return None


def _component(el, ssd_dir: Path, problems, loc: str | None = None,
               definitions: dict | None = None) -> dict | None:
    """One ssd:Component of an FMU as a component mapping (None when not supported)."""
    tag = el.tag.rpartition("}")[2]
    name = el.get("name", "?")
    loc = loc or f"ssd:Elements.{name}"
    if tag != "Component":
        return None  # refused by check_applied (signal dictionaries)
    ctype = el.get("type", FMU_TYPE)
    if ctype != FMU_TYPE:
        problems.append((loc, f"component type {ctype!r} is not supported ({FMU_TYPE}, "
                              f"{SSD_TYPE}, {SSP_TYPE})"))
        return None
    comp: dict = {"fmu": el.get("source", "")}
    connectors = _connectors(el)
    for pname, value, unit, transform, suppress in _bound_values(el, ssd_dir, loc, problems):
        _assign(comp, connectors, pname, value, unit, loc, problems, definitions, transform,
                suppress)
    for ann in el.iterfind(f"{_q('ssd', 'Annotations')}/{_q('ssc', 'Annotation')}"):
        if ann.get("type") == OSP_TYPE:
            hint = ann.find(_q("osp", "StepSizeHint"))
            if hint is not None:
                comp["_step_hint"] = _number(hint, "value", f"{loc}: osp:StepSizeHint",
                                             problems)
        elif ann.get("type") == GYROBOT_TYPE:
            g = ann.find(_q("gyrobot", "Component"))
            if g is not None and g.get("validate") == "false":
                comp["validate"] = False
    return comp


def unit_definitions(root, problems) -> dict:
    """The SSD's ``ssd:Units``.

    Parameters
    ----------
    root : xml.etree.ElementTree.Element
        The ``ssd:SystemStructureDescription``.
    problems : list of (str, str)
        Where an unreadable ``ssc:BaseUnit`` is reported.

    Returns
    -------
    dict
        Unit name -> ``(exponents of SI_BASE, factor, offset)``: a value v in the unit is
        ``factor * v + offset`` in SI units (SSP 1.0 ``ssc:BaseUnit``, as FMI's).
    """
    out = {}
    for u in root.iterfind(f"{_q('ssd', 'Units')}/{_q('ssc', 'Unit')}"):
        b = u.find(_q("ssc", "BaseUnit"))
        attrs = b.attrib if b is not None else {}
        try:
            out[u.get("name")] = (tuple(int(attrs.get(k, 0)) for k in SI_BASE),
                                  float(attrs.get("factor", 1)), float(attrs.get("offset", 0)))
        except ValueError as exc:
            problems.append((f"ssd:Units/ssc:Unit[{u.get('name')}]", f"not a valid "
                             f"ssc:BaseUnit: {exc}"))
    return out


def _dimension(exponents) -> str:
    """``'m s^-1'`` for the exponents of SI_BASE."""
    return " ".join(f"{k}^{e}" if e != 1 else k
                    for k, e in zip(SI_BASE, exponents, strict=True) if e) or "1"


def unit_problem(a, b, definitions: dict, where: str = "ssd:Units") -> str | None:
    """Why a connection from unit ``a`` to unit ``b`` is refused.

    Parameters
    ----------
    a, b : str or None
        The source's and the target's unit.
    definitions : dict
        Unit name -> (SI exponents, factor, offset), as :func:`unit_definitions` returns.
    where : str
        Where the units are defined (for the message).

    Returns
    -------
    str or None
        The reason: different dimensions, or a unit not defined; None for one unit, a
        side without a unit, or two units of one dimension (:func:`unit_conversion`).
    """
    if a == b or a is None or b is None:
        return None
    missing = [u for u in (a, b) if u not in definitions]
    if missing:
        return (f"the units differ and {missing[0]!r} is not defined in {where}: refused "
                "(it cannot be converted)")
    (da, _, _), (db, _, _) = definitions[a], definitions[b]
    if da != db:
        return (f"{a!r} ({_dimension(da)}) and {b!r} ({_dimension(db)}) are of different "
                "dimensions: refused")
    return None


def unit_conversion(a, b, definitions: dict) -> tuple[float, float]:
    """``(factor, offset)`` taking a value in unit ``a`` to unit ``b`` (one dimension):
    SI = factor_a * x + offset_a = factor_b * y + offset_b, so
    y = x * factor_a / factor_b + (offset_a - offset_b) / factor_b; (1, 0) when either
    has no unit."""
    if a == b or a is None or b is None:
        return 1.0, 0.0
    (_, fa, oa), (_, fb, ob) = definitions[a], definitions[b]
    return fa / fb, (oa - ob) / fb


def _connector_types(el: ET.Element) -> dict:
    """Connector name -> its declared type (``Real``, ``Integer``, ``Boolean``, ...)."""
    out = {}
    for c in el.iterfind(f"{_q('ssd', 'Connectors')}/{_q('ssd', 'Connector')}"):
        typed = [t.tag.rpartition("}")[2] for t in c if isinstance(t.tag, str)
                 and t.tag.startswith(f"{{{SSC_NS}}}")]
        if typed:
            out[c.get("name")] = typed[0]
    return out


#: a referenced .ssd/.ssp nested deeper than this is refused (a file that refers to itself)
MAX_DEPTH = 16


@dataclass
class _Walk:
    """What the walk through a hierarchy of systems collects (:func:`_system`)."""

    problems: list
    units: dict  # every file's ssd:Units, one name, one definition
    components: dict = field(default_factory=dict)  # flat name -> component mapping
    connectors: dict = field(default_factory=dict)  # flat name -> its connectors
    edges: list = field(default_factory=list)  # every ssd:Connection (flatten.Edge)
    values: dict = field(default_factory=dict)  # system connector node -> (value, where)
    top_dir: Path | None = None


def _merge_units(walk: _Walk, root, label: str) -> None:
    """A referenced file's ssd:Units into ``walk.units`` (one definition per name)."""
    for name, definition in unit_definitions(root, walk.problems).items():
        known = walk.units.setdefault(name, definition)
        if known != definition:
            walk.problems.append((f"{label}: ssd:Units/ssc:Unit[{name}]", "the unit is "
                                  "defined otherwise in another file of the system: refused"))


def _system(system_el, path: tuple, where: str, ssd_dir: Path, walk: _Walk,
            depth: int = 0) -> Tree:
    """One ssd:System and every system below it, into ``walk``: its FMU components
    under their flat names (``flatten.flat_name``), its connections as edges, then its
    ParameterBindings (after its elements': a binding higher in the hierarchy wins).

    ``where`` prefixes the locations of its problems ('' for the top-level system)."""
    tree = Tree(path, connectors=_connectors(system_el))
    declared = {None: tree.connectors}
    types = {None: _connector_types(system_el)}
    elements = system_el.find(_q("ssd", "Elements"))
    for el in (list(elements) if elements is not None else []):
        tag, name = el.tag.rpartition("}")[2], el.get("name", "?")
        loc = f"{where}ssd:Elements.{name}"
        declared[name], types[name] = _connectors(el), _connector_types(el)
        if tag == "System":
            tree.systems[name] = _system(el, (*path, name), f"{where}ssd:System[{name}]/",
                                         ssd_dir, walk, depth)
        elif tag == "Component" and el.get("type") in (SSD_TYPE, SSP_TYPE):
            sub = _referenced(el, (*path, name), ssd_dir, loc, walk, depth)
            if sub is not None:
                tree.systems[name] = sub
        elif tag == "Component":
            comp = _component(el, ssd_dir, walk.problems, loc, walk.units)
            if comp is None:
                continue
            flat = flat_name(path, name)
            if flat in walk.components:
                walk.problems.append((loc, f"its flat name {flat!r} (the path joined by "
                                      "'__') is also another component's: rename one"))
                continue
            if ssd_dir != walk.top_dir and comp["fmu"] and not os.path.isabs(comp["fmu"]):
                comp["fmu"] = str(ssd_dir / comp["fmu"])  # relative to the file naming it
            walk.components[flat] = comp
            walk.connectors[flat] = declared[name]
            tree.components[name] = flat
    _system_edges(system_el, tree, declared, types, where, walk)
    _system_parameters(system_el, tree, ssd_dir, where, walk)
    return tree


def _referenced(el, path: tuple, ssd_dir: Path, loc: str, walk: _Walk, depth: int):
    """The system of a component of type application/x-ssp-definition (an .ssd file) or
    application/x-ssp-package (an .ssp archive), walked as a subsystem; then the
    component's own ParameterBindings on it (after the file's own: the component is the
    higher level). Its connectors must be the system's (one kind; a unit given on both
    sides, the same). None when it cannot be read (the problem recorded)."""
    source = el.get("source")
    if not source:
        walk.problems.append((loc, f"a component of type {el.get('type')} needs a source"))
        return None
    if depth >= MAX_DEPTH:
        walk.problems.append((loc, f"{source}: systems nested deeper than {MAX_DEPTH} "
                              "referenced files (a file that refers to itself?): refused"))
        return None
    file = ssd_dir / source
    try:
        ssd_path = extract_ssp(file) if el.get("type") == SSP_TYPE else file
        root = _root(file, ssd_path)
    except ConfigError as exc:
        walk.problems += [(f"{loc}: {source}", m) for _, m in exc.problems]
        return None
    check_applied(root, source, walk.problems)
    _merge_units(walk, root, source)
    system = root.find(_q("ssd", "System"))
    if system is None:
        walk.problems.append((f"{loc}: {source}", "ssd:System missing"))
        return None
    inner = _connectors(system)
    for cname, (kind, unit) in _connectors(el).items():
        if cname not in inner:
            walk.problems.append((f"{loc}.{cname}", f"the connector is not a connector of "
                                  f"the system in {source} ({', '.join(inner) or 'none'})"))
        elif inner[cname][0] != kind or (None not in (unit, inner[cname][1])
                                         and unit != inner[cname][1]):
            walk.problems.append((f"{loc}.{cname}", f"the connector is {kind} [{unit}] here "
                                  f"and {inner[cname][0]} [{inner[cname][1]}] in {source}"))
    tree = _system(system, path, f"{source}: ssd:System[{system.get('name', '')}]/",
                   ssd_path.parent, walk, depth + 1)
    _apply_bindings(el, tree, ssd_dir, loc, walk)
    return tree


def _endpoint(c, ends: tuple[str, str], tree: Tree, declared: dict, where: str,
              walk: _Walk):
    """``(node, unit)`` of one end of a connection, or None (a problem recorded); an
    absent or empty element names the system itself."""
    element, connector = c.get(ends[0]) or None, c.get(ends[1])  # OMSimulator writes ""
    if element is None:
        node = ("sys", tree.path, connector)
    elif element in tree.components:
        node = ("fmu", tree.components[element], connector)
    elif element in tree.systems:
        node = ("sys", (*tree.path, element), connector)
    else:
        if element not in declared:  # (an element already refused has its problem)
            walk.problems.append((where, f"{ends[0]}={element!r}: {system_label(tree.path)} "
                                  "has no such element"))
        return None
    if node[0] == "sys" and connector not in declared.get(element, {}):
        walk.problems.append((where, f"{ends[1]}={connector!r}: {system_label(node[1])} has "
                              "no such connector"))
        return None
    return node, declared.get(element, {}).get(connector, (None, None))[1]


def _system_edges(system, tree: Tree, declared: dict, types: dict, where: str,
                  walk: _Walk) -> None:
    """The system's ssd:Connections as edges of the signal graph: the unit conversion
    between the two connectors' units (unless ``suppressUnitConversion``), then the
    connection's transformation (SSP 1.0: a LinearTransformation applies after the unit
    conversion); units of different dimensions are refused naming both."""
    path = f"{_q('ssd', 'Connections')}/{_q('ssd', 'Connection')}"
    for i, c in enumerate(system.iterfind(path)):
        loc = f"{where}ssd:Connections[{i}]"
        ends = [_endpoint(c, e, tree, declared, loc, walk)
                for e in (("startElement", "startConnector"), ("endElement", "endConnector"))]
        if None in ends:
            continue
        (src, ua), (dst, ub) = ends
        text = f"{_end_text(src)} [{ua}] -> {_end_text(dst)} [{ub}]"
        suppress = c.get("suppressUnitConversion") == "true"
        msg = None if suppress else unit_problem(ua, ub, walk.units)
        transform, tmsg = read_transform(c)
        msg = msg or tmsg or _mapping_type_problem(transform, c, types)
        if msg:
            walk.problems.append((loc, f"{text}: {msg}"))
            continue
        unit = Transform() if suppress else unit_transform(*unit_conversion(ua, ub,
                                                                            walk.units))
        walk.edges.append(Edge(src, dst, unit.then(transform or Transform()), loc))


def _end_text(node) -> str:
    kind, owner, connector = node
    return f"{owner}.{connector}" if kind == "fmu" else \
        f"{'.'.join(owner) or '<system>'}:{connector}"


def _mapping_type_problem(transform, c, types: dict) -> str | None:
    """A mapping transformation on a connector declared of another type (an Integer
    mapping also applies to Enumeration connectors, SSP 1.0.1 4.5.2.3)."""
    if transform is None or transform.kind is None:
        return None
    for ends in (("startElement", "startConnector"), ("endElement", "endConnector")):
        declared = types.get(c.get(ends[0]) or None, {}).get(c.get(ends[1]))
        allowed = ("Integer", "Enumeration") if transform.kind == "Integer" else ("Boolean",)
        if declared is not None and declared not in allowed:  # (SSP 1.0.1, 4.5.2.3)
            return (f"an ssc:{transform.kind}MappingTransformation on a connector of type "
                    f"ssc:{declared}")
    return None


def _number(el: ET.Element, attr: str, where: str, problems) -> float | None:
    """The float of ``el``'s attribute ``attr``; a malformed one is a problem naming it
    (exit 2, not an internal error)."""
    text = el.get(attr)
    try:
        return float(text)
    except (TypeError, ValueError):
        problems.append((f"{where}@{attr}", f"{str(text)[:80]!r} is not a number"))
        return None


def _system_parameters(system, tree: Tree, ssd_dir: Path, where: str,
                       walk: _Walk) -> None:
    """Apply a system's ssd:ParameterBindings to the components below it.

    A system-level parameter is named by its hierarchical name inside the system:
    ``<component>.<connector>``, through subsystems ``<subsystem>.<component>.<connector>``
    (the SSP standard's ``docs/5___ssd.adoc``, modelica/ssp-standard PR #27: a binding on
    component A names its parameter P, one on the system A.P; fmpy 0.3's
    ``fmpy/ssp/simulation.py`` ``set_parameters`` matches them so too). Within one element
    a later ParameterBinding overrides an earlier one (the standard's text, modelica/
    ssp-standard PR #10: "succeeding position in the element order taking priority over
    prior sources at the same hierarchy level"); and "bindings at a higher hierarchy
    level take precedence over lower levels" (SSP 1.0.1 and 2.0, "ParameterBindings"):
    a system's bindings are applied after those of its elements (:func:`_system` walks
    the elements first), so the outermost value wins (as OMSimulator applies top-level
    values: its issue #1305 / PR #1308).
    """
    _apply_bindings(system, tree, ssd_dir, f"{where}ssd:System/ssd:ParameterBindings"
                    if not where else f"{where}ssd:ParameterBindings", walk)


def _apply_bindings(owner, tree: Tree, ssd_dir: Path, loc: str, walk: _Walk) -> None:
    """The ParameterBindings of ``owner`` (a system, or a component that is a system),
    their names located in ``tree``."""
    for pname, value, unit, transform, suppress in _bound_values(owner, ssd_dir, loc,
                                                                walk.problems):
        found = locate(tree, pname)
        if isinstance(found, str):
            walk.problems.append((f"{loc}.{pname}", f"the parameter {found}"))
        elif found[0] == "sys":  # a system's own connector: it drives its connections
            kind, cunit = _system_connectors(tree, found[1])[found[2]]
            where = f"{loc}.{pname}"
            value = _converted(value, unit, cunit, walk.units, suppress, where, walk.problems)
            msg = value is not None and transform is not None and \
                _transform_problem(transform, value)
            if msg:
                walk.problems.append((where, msg))
            elif value is not None:
                walk.values[found] = (transform.apply(value) if transform else value, where)
        else:
            _kind, flat, var = found
            _assign(walk.components[flat], walk.connectors[flat], var, value, unit,
                    f"{loc}.{flat}", walk.problems, walk.units, transform, suppress)


def _system_connectors(tree: Tree, path: tuple) -> dict:
    """The connectors of the system at ``path`` (below ``tree``)."""
    for name in path[len(tree.path):]:
        tree = tree.systems[name]
    return tree.connectors


def _settings(root, problems) -> tuple[dict, dict]:
    """``(simulation, record)`` mappings from the DefaultExperiment and gyrobot's
    annotation; a malformed number is a problem naming its attribute."""
    sim: dict = {}
    exp = root.find(_q("ssd", "DefaultExperiment"))
    if exp is not None:
        for attr, key in (("startTime", "start"), ("stopTime", "stop")):
            if exp.get(attr) is not None:
                sim[key] = _number(exp, attr, "ssd:DefaultExperiment", problems)
        for ann in exp.iterfind(f"{_q('ssd', 'Annotations')}/{_q('ssc', 'Annotation')}"):
            fixed = ann.find(f"{_q('osp', 'Algorithm')}/{_q('osp', 'FixedStepAlgorithm')}")
            if ann.get("type") == OSP_TYPE and fixed is not None:
                sim["step"] = _number(fixed, "baseStepSize", "osp:FixedStepAlgorithm",
                                      problems)
                sim["algorithm"] = "jacobi-libcosim"  # libcosim's scheme, unless gyrobot's says
    record: dict = {}
    for ann in root.iterfind(f"{_q('ssd', 'Annotations')}/{_q('ssc', 'Annotation')}"):
        g = ann.find(_q("gyrobot", "Simulation"))
        if ann.get("type") != GYROBOT_TYPE or g is None:
            continue
        if g.get("algorithm"):
            sim["algorithm"] = g.get("algorithm")
        if g.get("order"):
            sim["order"] = g.get("order").split()
        r = g.find(_q("gyrobot", "Record"))
        if r is not None:
            if r.get("interval") is not None:
                record["interval"] = _number(r, "interval", "gyrobot:Record", problems)
            names = [v.get("name") for v in r.iterfind(_q("gyrobot", "Variable"))]
            if names:
                record["variables"] = names
    return sim, record


def read_ssd(path) -> tuple[dict, Path]:
    """Read an SSP 1.0 system structure description as a system mapping.

    Parameters
    ----------
    path : str or pathlib.Path
        An ``.ssd`` file, or an ``.ssp`` archive (extracted to a temporary folder).

    Returns
    -------
    data : dict
        The system-description mapping, as read from YAML (docs/interop.md).
    folder : pathlib.Path
        The folder its FMU paths are relative to.

    Raises
    ------
    ConfigError
        For a file that is not an SSD, any element or attribute gyrobot does not apply
        (orchestrator.ssp.strict), and what cannot be flattened or converted (connectors
        of different dimensions, an undriven system connector, a transformation of
        another type, a name that locates nothing, ...), every problem at once.

    Nested systems (an ssd:System in ssd:Elements, components of type
    application/x-ssp-definition or x-ssp-package) are flattened to one level
    (orchestrator.ssp.flatten, docs/interop.md "Nested systems, flattened"); what has no
    effect on the run (a top-level connector connected to nothing) is listed under
    ``NOTES_KEY`` (warnings).
    """
    path = Path(path)
    ssd_path = extract_ssp(path) if path.suffix.lower() == ".ssp" else path
    root = _root(path, ssd_path)
    problems: list[tuple[str, str]] = []
    system = root.find(_q("ssd", "System"))
    if system is None:
        raise ConfigError([("ssd:System", "missing")], str(path))
    data: dict = {"name": root.get("name") or path.stem}
    if system.get("description"):
        data["description"] = system.get("description")
    check_applied(root, "", problems)
    walk = _Walk(problems, unit_definitions(root, problems), top_dir=ssd_path.parent)
    _system(system, (), "", ssd_path.parent, walk)
    connections, assignments, found = resolve(walk.edges, walk.values)
    problems += found
    for flat, var, value, transform, where in assignments:  # a connection's value wins
        _assign(walk.components[flat], walk.connectors[flat], var, value, None, where,
                problems, walk.units, transform)
    components = walk.components
    data["components"] = components
    data["connections"] = [{"connection": f"{a} -> {b}", **t.options()}
                           if t.options() else f"{a} -> {b}" for a, b, t in connections]
    sim, record = _settings(root, problems)
    for comp in components.values():  # libcosim's step-size hint -> gyrobot's decimation
        hint = comp.pop("_step_hint", None)
        if hint is not None and sim.get("step"):
            comp["step_multiple"] = max(1, round(hint / sim["step"]))
    data["simulation"] = sim
    if record:
        data["record"] = record
    if not components and not problems:
        problems.append(("ssd:System", "no FMU component in the system or its subsystems: "
                         "nothing to run"))
    notes = unconnected(walk.edges, _connectors(system), walk.values)
    if notes:
        data[NOTES_KEY] = notes
    if problems:
        raise ConfigError(problems, str(path))
    return data, ssd_path.parent
