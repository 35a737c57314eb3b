"""SSP 1.0 export and import of a system (docs/interop.md).

:func:`export_ssp` writes a resolved system as an SSP 1.0 archive (a zip file):

- ``SystemStructure.ssd`` (SSD 1.0): one ``ssd:Component`` per instance
  (``source="resources/<Model>.fmu"``, ``type="application/x-fmu-sharedlibrary"``) with an
  ``ssd:Connector`` per parameter, input and output of its FMU (``kind`` = the FMI
  causality, type ``ssc:Real`` / ``ssc:Integer`` / ``ssc:Boolean`` / ``ssc:String`` /
  ``ssc:Binary`` (FMI 3.0 Float32 as ``ssc:Real``, its integer types and Enumeration as
  ``ssc:Integer``: :data:`SSC_TYPE`), the
  FMU's unit, defined under ``ssd:Units``), its parameter values and input start values as
  an ``ssd:ParameterBinding`` holding an inline SSV 1.0 ``ssv:ParameterSet``, the
  ``ssd:Connections``, and ``ssd:DefaultExperiment`` (startTime, stopTime);
- the FMUs under ``resources/``.

SSP 1.0 has no step-size attribute. The communication step is written the way libcosim
(the Open Simulation Platform's master) reads it: a ``com.opensimulationplatform``
annotation of the default experiment, ``<osp:Algorithm><osp:FixedStepAlgorithm
baseStepSize="..."/></osp:Algorithm>``; a decimated component (``step_multiple``) gets
libcosim's ``<osp:StepSizeHint value="m*h"/>`` component annotation. What only gyrobot
uses (the coupling scheme, the Gauss-Seidel order, the recorded variables, a component's
``validate: false``) goes into ``org.gyrobot`` annotations (namespace :data:`GYROBOT_NS`),
which other tools ignore. libcosim's SSD parser (boost property tree) matches the
element *prefixes* literally, so the prefixes ``ssd``, ``ssc``, ``ssv`` and ``osp`` are
fixed here.

:func:`read_ssd` turns an SSD (an ``.ssp`` archive, extracted to a temporary folder, or
a ``SystemStructure.ssd`` in an extracted folder) back into the mapping of a YAML
system description, so that ``load_system("x.ssp")`` and ``gyrobot run x.ssp`` work.
Not supported on import (a ConfigError says so): nested systems, connections to the
system's own connectors, connection transformations, parameter mappings.
"""

from __future__ import annotations

import math
import os
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

from orchestrator.ssp.names import (
    FMU_TYPE,
    GYROBOT_TYPE,
    OSP_TYPE,
    SSD_NAME,
    _q,
)
from orchestrator.system.modelinfo import not_transferred

_BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def _real(value) -> str:
    """An xs:double literal that reads back to the same float (repr round-trips)."""
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"{value!r} is not a finite number (SSP stores finite doubles)")
    return repr(x)


#: the master's types that SSP 1.0 names otherwise (its connector types are ssc:Real,
#: Integer, Boolean, String, Enumeration, Binary): FMI 3.0 Float32 is an ssc:Real, the
#: integer types ssc:Integer; an FMI 3.0 Enumeration is written as ssc:Integer (its value;
#: ssc:Enumeration would need an ssd:Enumerations definition, which is not written)
SSC_TYPE = {"Float32": "Real", "Int8": "Integer", "UInt8": "Integer", "Int16": "Integer",
            "UInt16": "Integer", "UInt32": "Integer", "Int64": "Integer",
            "UInt64": "Integer", "Enumeration": "Integer"}


def _typed_value(vtype: str, value) -> str:
    if vtype == "Real":
        return _real(value)
    if vtype == "Boolean":
        return "true" if value else "false"
    if SSC_TYPE.get(vtype, vtype) == "Integer":
        return str(int(value))
    return str(value)


# -- export -------------------------------------------------------------------------------------
def _resources(system) -> dict[str, str]:
    """instance -> archive path of its FMU (one copy per distinct FMU file)."""
    by_path: dict[str, str] = {}
    used: set[str] = set()
    out = {}
    for name, comp in system.components.items():
        key = str(Path(comp.fmu).resolve())
        if key not in by_path:
            stem = Path(comp.fmu).stem
            candidate = f"resources/{stem}.fmu"
            if candidate in used:
                candidate = f"resources/{stem}_{name}.fmu"
            used.add(candidate)
            by_path[key] = candidate
        out[name] = by_path[key]
    return out


def _unit_definitions(system) -> dict[str, object]:
    """unit name -> fmpy BaseUnit (or None) over every FMU of the system."""
    from fmpy import read_model_description

    units: dict[str, object] = {}
    seen = set()
    for comp in system.components.values():
        if str(comp.fmu) in seen:
            continue
        seen.add(str(comp.fmu))
        md = read_model_description(str(comp.fmu), validate=False)
        for u in md.unitDefinitions:
            units.setdefault(u.name, u.baseUnit)
    return units


def _annotation(parent: ET.Element, ann_type: str) -> ET.Element:
    """A ``ssc:Annotation`` of ``ann_type`` inside (a new) ``ssd:Annotations`` of parent."""
    anns = parent.find(_q("ssd", "Annotations"))
    if anns is None:
        anns = ET.SubElement(parent, _q("ssd", "Annotations"))
    return ET.SubElement(anns, _q("ssc", "Annotation"), {"type": ann_type})


def _connectors(el: ET.Element, comp, used_units: set) -> None:
    connectors = ET.SubElement(el, _q("ssd", "Connectors"))
    for v in comp.model.variables.values():
        if v.causality not in ("parameter", "input", "output") or not_transferred(v):
            continue  # an FMI 3.0 array as a whole (its elements are connectors) or Clock
        attrs = {"name": v.name, "kind": v.causality}
        if v.description:
            attrs["description"] = v.description
        conn = ET.SubElement(connectors, _q("ssd", "Connector"), attrs)
        tattrs = {}
        if v.type == "Real" and v.unit:
            tattrs["unit"] = v.unit
            used_units.add(v.unit)
        ET.SubElement(conn, _q("ssc", SSC_TYPE.get(v.type, v.type)), tattrs)


#: the name of every component's ssv:ParameterSet: one name for all (a tool that applies
#: one named set, such as ecos, then applies every component's values)
PARAMETER_SET = "parameters"


def _parameter_values(el: ET.Element, inst: str, comp, values: dict) -> None:
    bindings = ET.SubElement(el, _q("ssd", "ParameterBindings"))
    binding = ET.SubElement(bindings, _q("ssd", "ParameterBinding"))
    pvalues = ET.SubElement(binding, _q("ssd", "ParameterValues"))
    pset = ET.SubElement(pvalues, _q("ssv", "ParameterSet"),
                         {"version": "1.0", "name": PARAMETER_SET})
    params = ET.SubElement(pset, _q("ssv", "Parameters"))
    for key, value in values.items():
        var = comp.model.variables[key]
        p = ET.SubElement(params, _q("ssv", "Parameter"), {"name": key})
        vattrs = {"value": _typed_value(var.type, value)}
        if var.type == "Real" and var.unit:
            vattrs["unit"] = var.unit
        ET.SubElement(p, _q("ssv", SSC_TYPE.get(var.type, var.type)), vattrs)


def _components(ssd_system: ET.Element, system, resources: dict) -> set[str]:
    """The ssd:Elements of every component; the units their connectors use."""
    cfg = system.config
    elements = ET.SubElement(ssd_system, _q("ssd", "Elements"))
    used_units: set[str] = set()
    for inst, comp in system.components.items():
        cc = cfg.components[inst]
        el = ET.SubElement(elements, _q("ssd", "Component"), {
            "name": inst, "type": FMU_TYPE, "source": resources[inst]})
        _connectors(el, comp, used_units)
        values = {**cc.parameters, **cc.start}
        if values:
            _parameter_values(el, inst, comp, values)
        if comp.step_multiple != 1:
            ann = _annotation(el, OSP_TYPE)
            ET.SubElement(ann, _q("osp", "StepSizeHint"),
                          {"value": _real(comp.step_multiple * system.h)})
        if not cc.validate_fmu:
            ann = _annotation(el, GYROBOT_TYPE)
            ET.SubElement(ann, _q("gyrobot", "Component"), {"validate": "false"})
    return used_units


def _units(root: ET.Element, system, used_units: set) -> None:
    defs = _unit_definitions(system)
    units = ET.SubElement(root, _q("ssd", "Units"))
    for uname in sorted(used_units):
        unit = ET.SubElement(units, _q("ssc", "Unit"), {"name": uname})
        base = defs.get(uname)
        battrs = {}
        if base is not None:
            battrs = {k: str(getattr(base, k)) for k in _BASE_UNITS if getattr(base, k)}
            if base.factor != 1.0:
                battrs["factor"] = _real(base.factor)
            if base.offset != 0.0:
                battrs["offset"] = _real(base.offset)
        ET.SubElement(unit, _q("ssc", "BaseUnit"), battrs)


def _settings(root: ET.Element, system) -> None:
    cfg = system.config
    exp = ET.SubElement(root, _q("ssd", "DefaultExperiment"),
                        {"startTime": _real(system.t0), "stopTime": _real(system.stop)})
    ann = _annotation(exp, OSP_TYPE)
    alg = ET.SubElement(ann, _q("osp", "Algorithm"))
    ET.SubElement(alg, _q("osp", "FixedStepAlgorithm"), {"baseStepSize": _real(system.h)})
    ann = _annotation(root, GYROBOT_TYPE)
    settings = {"algorithm": system.algorithm}
    if cfg.simulation.order is not None:
        settings["order"] = " ".join(cfg.simulation.order)
    sim = ET.SubElement(ann, _q("gyrobot", "Simulation"), settings)
    rec = cfg.record
    if rec.variables is not None or rec.interval is not None:
        rattrs = {} if rec.interval is None else {"interval": _real(rec.interval)}
        r = ET.SubElement(sim, _q("gyrobot", "Record"), rattrs)
        for pattern in rec.variables or ():
            ET.SubElement(r, _q("gyrobot", "Variable"), {"name": pattern})


def _transformation(conn: ET.Element, c) -> None:
    """A resolved connection's factor/offset as an ssc:LinearTransformation (with
    ``suppressUnitConversion="true"``: the factor already holds any unit conversion, which
    an importer would otherwise apply before it), its ``map`` as an
    ssc:Boolean/IntegerMappingTransformation."""
    if getattr(c, "scaled", False):
        conn.set("suppressUnitConversion", "true")
        ET.SubElement(conn, _q("ssc", "LinearTransformation"),
                      {"factor": _real(c.factor), "offset": _real(c.offset)})
    if getattr(c, "map", None):
        boolean = c.type == "Boolean"
        m = ET.SubElement(conn, _q("ssc", f"{'Boolean' if boolean else 'Integer'}"
                                          "MappingTransformation"))
        for source, target in c.map:
            ET.SubElement(m, _q("ssc", "MapEntry"), {
                "source": str(bool(source)).lower() if boolean else str(source),
                "target": str(bool(target)).lower() if boolean else str(target)})


def build_ssd(system, resources: dict[str, str] | None = None,
              name: str | None = None) -> ET.Element:
    """The SSP 1.0 system structure description of a resolved system.

    Parameters
    ----------
    system : ResolvedSystem
        :class:`~orchestrator.system.resolved.ResolvedSystem`.
    resources : dict, optional
        Instance -> the FMU's path inside the archive (default: ``resources/<file>``).
    name : str, optional
        The SSD's name (default: the system's name, or its file's stem).

    Returns
    -------
    xml.etree.ElementTree.Element
        The ``ssd:SystemStructureDescription`` element, indented.
    """
    from fmus.version import gyrobot_version

    cfg = system.config
    resources = resources or _resources(system)
    name = name or cfg.name or Path(system.source).stem or "system"
    root = ET.Element(_q("ssd", "SystemStructureDescription"), {
        "version": "1.0", "name": name,
        "generationTool": f"gyrobot {gyrobot_version()}"})
    sys_attrs = {"name": name}
    if cfg.description:
        sys_attrs["description"] = cfg.description.strip()
    ssd_system = ET.SubElement(root, _q("ssd", "System"), sys_attrs)
    used_units = _components(ssd_system, system, resources)
    conns = ET.SubElement(ssd_system, _q("ssd", "Connections"))
    for c in system.connections:
        conn = ET.SubElement(conns, _q("ssd", "Connection"), {
            "startElement": c.src, "startConnector": c.src_var,
            "endElement": c.dst, "endConnector": c.dst_var})
        _transformation(conn, c)
    if not system.connections:
        ssd_system.remove(conns)
    if used_units:
        _units(root, system, used_units)
    _settings(root, system)
    ET.indent(root)
    return root


def export_ssp(system, out, name: str | None = None) -> Path:
    """Write a resolved system as an SSP 1.0 archive.

    Parameters
    ----------
    system : ResolvedSystem
        The system (its FMUs go into ``resources/``).
    out : str or pathlib.Path
        The archive to write, atomically (a temporary file in the target folder, then
        ``os.replace``); its folder is created.
    name : str, optional
        The SSD's name (default: the system's name, or the archive's stem).

    Returns
    -------
    pathlib.Path
        ``out``.

    Raises
    ------
    ValueError
        The system has a signals component (SSP 1.0 describes FMUs only), or a delayed
        connection (SSP 1.0 has no delay).
    """
    signals = [n for n, c in system.components.items() if getattr(c, "signals", None)]
    if signals:
        raise ValueError(f"the signals component(s) {', '.join(signals)} cannot be "
                         f"exported (an SSP 1.0 system holds FMUs only)")
    delayed = [str(c) for c in system.connections if getattr(c, "delay", 0)]
    if delayed:
        raise ValueError(f"the delayed connection(s) {', '.join(delayed)} cannot be "
                         f"exported (SSP 1.0 has no connection delay)")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    resources = _resources(system)
    root = build_ssd(system, resources, name or system.config.name or out.stem)
    data = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.", dir=out.parent)
    mask = os.umask(0o022)  # the umask's permissions, as open() gives (mkstemp: 0600)
    os.umask(mask)
    os.fchmod(fd, 0o666 & ~mask)
    os.close(fd)
    try:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr(SSD_NAME, data)
            written = set()
            for inst, arc in resources.items():
                if arc not in written:
                    z.write(system.components[inst].fmu, arc)
                    written.add(arc)
        os.replace(tmp, out)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return out


