"""Read an SSP 1.0 system structure (an ``.ssp`` archive or a ``.ssd`` file) into the
mapping of a YAML system description (docs/interop.md)."""

from __future__ import annotations

import atexit
import shutil
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

from orchestrator.errors import ConfigError
from orchestrator.ssp.names import (
    FMU_TYPE,
    GYROBOT_TYPE,
    OSP_TYPE,
    SI_BASE,
    SSD_NAME,
    SSV_NS,
    _q,
)
from orchestrator.ssp.strict import check_applied, prefixed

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
    """A binding's ssm:ParameterMapping as {name in the set: name on the element}."""
    el = binding.find(_q("ssd", "ParameterMapping"))
    if el is None:
        return {}
    source = el.get("source")
    root = (_file_root(ssd_dir, source, "ssm:ParameterMapping", loc, problems) if source
            else el.find(_q("ssm", "ParameterMapping")))
    if root is None:
        return {}
    return {e.get("source"): e.get("target")
            for e in root.iterfind(_q("ssm", "MappingEntry"))}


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
    """``(name, value, unit)`` of every parameter bound to ``owner``: the binding's prefix
    removed, then its mapping applied (an unmapped name stays as it is)."""
    for prefix, pset, mapping in _parameter_sets(owner, ssd_dir, loc, problems):
        for p in pset.iterfind(f"{_q('ssv', 'Parameters')}/{_q('ssv', 'Parameter')}"):
            pname = p.get("name", "")
            pname = mapping.get(pname, pname)
            if prefix and pname.startswith(prefix):
                pname = pname[len(prefix):]
            typed = [c for c in p if c.tag.startswith(f"{{{SSV_NS}}}")
                     and not c.tag.endswith("}Annotations")]
            if not typed:
                problems.append((f"{loc}.{pname}", "parameter without a value"))
                continue
            yield pname, _value(typed[0], f"{loc}.{pname}", problems), typed[0].get("unit")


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
            problems) -> None:
    """One bound value into ``comp`` (inputs under ``start``), its ssv unit checked against
    the connector's."""
    kind, cunit = connectors.get(pname, (None, None))
    if unit is not None and unit != cunit:
        problems.append((f"{loc}.{pname}", f"the value's unit {unit!r} is not the "
                         f"connector's ({cunit!r}): gyrobot applies a parameter's unit "
                         "only when it is its connector's"))
        return
    comp.setdefault("start" if kind == "input" else "parameters", {})[pname] = value


def _component(el, ssd_dir: Path, problems) -> dict | None:
    """One ssd:Component as a component mapping (None when not supported)."""
    tag = el.tag.rpartition("}")[2]
    name = el.get("name", "?")
    loc = f"ssd:Elements.{name}"
    if tag != "Component":
        return None  # refused by check_applied (nested systems, signal dictionaries)
    ctype = el.get("type", FMU_TYPE)
    if ctype != FMU_TYPE:
        problems.append((loc, f"component type {ctype!r} is not supported ({FMU_TYPE})"))
        return None
    comp: dict = {"fmu": el.get("source", "")}
    connectors = _connectors(el)
    for pname, value, unit in _bound_values(el, ssd_dir, loc, problems):
        _assign(comp, connectors, pname, value, unit, loc, problems)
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


def _transformation(c: ET.Element) -> tuple[float, float] | None:
    """The ``(factor, offset)`` of a connection's ssc:LinearTransformation, if any."""
    lin = c.find(_q("ssc", "LinearTransformation"))
    if lin is None:
        return None
    return float(lin.get("factor", 1)), float(lin.get("offset", 0))


def _connections(system, connectors: dict, definitions: dict, problems) -> list[str]:
    """The connections as ``'a.y -> b.u'``, or ``{connection, factor, offset}`` for a
    unit conversion (m -> km: factor 0.001) or an ssc:LinearTransformation; one between
    units of different dimensions is refused naming both (``suppressUnitConversion``:
    passed unconverted)."""
    connections = []
    for i, c in enumerate(system.iterfind(f"{_q('ssd', 'Connections')}/{_q('ssd', 'Connection')}")):
        start, end = c.get("startElement"), c.get("endElement")
        if not start or not end:
            problems.append((f"ssd:Connections[{i}]", "connections to the system's own "
                                                      "connectors are not supported"))
            continue
        src, dst = f"{start}.{c.get('startConnector')}", f"{end}.{c.get('endConnector')}"
        units = [connectors.get(e, {}).get(c.get(k), (None, None))[1]
                 for e, k in ((start, "startConnector"), (end, "endConnector"))]
        suppress = c.get("suppressUnitConversion") == "true"
        msg = None if suppress else unit_problem(*units, definitions)
        if msg:
            problems.append((f"ssd:Connections[{i}]", f"{src} [{units[0]}] -> {dst} "
                             f"[{units[1]}]: {msg}"))
            continue
        try:
            linear = _transformation(c)
        except ValueError as exc:
            problems.append((f"ssd:Connections[{i}]", f"ssc:LinearTransformation: {exc}"))
            continue
        factor, offset = (1.0, 0.0) if suppress else unit_conversion(*units, definitions)
        if linear is not None and (factor, offset) != (1.0, 0.0):
            problems.append((f"ssd:Connections[{i}]", f"{src} [{units[0]}] -> {dst} "
                             f"[{units[1]}]: a LinearTransformation between two units is "
                             "not supported (one of them, or units of one definition)"))
            continue
        factor, offset = linear or (factor, offset)
        text = f"{src} -> {dst}"
        connections.append(text if (factor, offset) == (1.0, 0.0) else
                           {"connection": text, "factor": factor, "offset": offset})
    return connections


def _number(el: ET.Element, attr: str, where: str, problems) -> float | None:
    """The float of ``el``'s attribute ``attr``; a malformed one is a problem naming it
    (exit 2, not an internal error)."""
    text = el.get(attr)
    try:
        return float(text)
    except (TypeError, ValueError):
        problems.append((f"{where}@{attr}", f"{str(text)[:80]!r} is not a number"))
        return None


def _system_parameters(system, components: dict, connectors: dict, ssd_dir: Path,
                       problems) -> None:
    """Apply the system-level ssd:ParameterBindings to the components.

    A system-level parameter is named ``<component>.<connector>``: its hierarchical name
    inside the system (the SSP standard's ``docs/5___ssd.adoc``, modelica/ssp-standard
    PR #27: a binding on component A names its parameter P, one on the system A.P; fmpy
    0.3's ``fmpy/ssp/simulation.py`` ``set_parameters`` matches them so too). Within one
    element a later ParameterBinding overrides an earlier one (the standard's text,
    modelica/ssp-standard PR #10: "succeeding position in the element order taking
    priority over prior sources at the same hierarchy level"); the system's bindings are
    applied after the components' own, so a value bound higher in the hierarchy wins (as
    OMSimulator issue #1305 / PR #1308 apply top-level values).
    """
    loc = "ssd:System/ssd:ParameterBindings"
    for pname, value, unit in _bound_values(system, ssd_dir, loc, problems):
        inst, _, var = pname.partition(".")
        if inst not in components or not var:
            problems.append((f"{loc}.{pname}", "a system-level parameter must name "
                             "'<component>.<connector>' of one of the components ("
                             f"{', '.join(components)}); system connectors are not "
                             "supported"))
            continue
        _assign(components[inst], connectors[inst], var, value, unit,
                f"{loc}.{inst}", problems)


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
        For a file that is not an SSD, or any element or attribute gyrobot does not
        apply (orchestrator.ssp.strict: nested systems, system connectors, connection
        transformations, connectors of different units, ...), every problem at once.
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
    components: dict = {}
    connectors: dict = {}
    elements = system.find(_q("ssd", "Elements"))
    for el in (list(elements) if elements is not None else []):
        comp = _component(el, ssd_path.parent, problems)
        if comp is not None:
            components[el.get("name", "?")] = comp
            connectors[el.get("name", "?")] = _connectors(el)
    _system_parameters(system, components, connectors, ssd_path.parent, problems)
    data["components"] = components
    data["connections"] = _connections(system, connectors, unit_definitions(root, problems),
                                       problems)
    sim, record = _settings(root, problems)
    for comp in components.values():  # libcosim's step-size hint -> gyrobot's decimation
        hint = comp.pop("_step_hint", None)
        if hint is not None and sim.get("step"):
            comp["step_multiple"] = max(1, round(hint / sim["step"]))
    data["simulation"] = sim
    if record:
        data["record"] = record
    if problems:
        raise ConfigError(problems, str(path))
    return data, ssd_path.parent
