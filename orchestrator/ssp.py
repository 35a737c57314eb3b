"""SSP 1.0 export and import of a system (docs/interop.md).

:func:`export_ssp` writes a resolved system as an SSP 1.0 archive (a zip file):

- ``SystemStructure.ssd`` (SSD 1.0): one ``ssd:Component`` per instance
  (``source="resources/<Model>.fmu"``, ``type="application/x-fmu-sharedlibrary"``) with an
  ``ssd:Connector`` per parameter, input and output of its FMU (``kind`` = the FMI
  causality, type ``ssc:Real`` / ``ssc:Integer`` / ``ssc:Boolean`` / ``ssc:String``, the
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

import atexit
import math
import os
import shutil
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

from .config import ConfigError

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
#: the namespace of libcosim's SSP annotations (libcosim matches the prefix ``osp:``)
OSP_NS = "http://opensimulationplatform.com/SSP/OSPAnnotations"
#: gyrobot's own annotations (coupling scheme, order, record); ignored by other tools
GYROBOT_NS = "urn:gyrobot:ssp:1"
OSP_TYPE = "com.opensimulationplatform"
GYROBOT_TYPE = "org.gyrobot"
FMU_TYPE = "application/x-fmu-sharedlibrary"
SSD_NAME = "SystemStructure.ssd"

PREFIXES = {"ssd": SSD_NS, "ssc": SSC_NS, "ssv": SSV_NS, "osp": OSP_NS, "gyrobot": GYROBOT_NS}
for _prefix, _uri in PREFIXES.items():
    ET.register_namespace(_prefix, _uri)

_BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def _q(prefix: str, tag: str) -> str:
    return f"{{{PREFIXES[prefix]}}}{tag}"


def _real(value) -> str:
    """An xs:double literal that reads back to the same float (repr round-trips)."""
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"{value!r} is not a finite number (SSP stores finite doubles)")
    return repr(x)


def _typed_value(vtype: str, value) -> str:
    if vtype == "Real":
        return _real(value)
    if vtype == "Boolean":
        return "true" if value else "false"
    if vtype == "Integer":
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


def build_ssd(system, resources: dict[str, str] | None = None,
              name: str | None = None) -> ET.Element:
    """The ``ssd:SystemStructureDescription`` element of a resolved system
    (:class:`~orchestrator.validate.ResolvedSystem`)."""
    from .execution import gyrobot_version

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
    elements = ET.SubElement(ssd_system, _q("ssd", "Elements"))
    used_units: set[str] = set()
    for inst, comp in system.components.items():
        cc = cfg.components[inst]
        el = ET.SubElement(elements, _q("ssd", "Component"), {
            "name": inst, "type": FMU_TYPE, "source": resources[inst]})
        connectors = ET.SubElement(el, _q("ssd", "Connectors"))
        for v in comp.model.variables.values():
            if v.causality not in ("parameter", "input", "output"):
                continue
            attrs = {"name": v.name, "kind": v.causality}
            if v.description:
                attrs["description"] = v.description
            conn = ET.SubElement(connectors, _q("ssd", "Connector"), attrs)
            tattrs = {}
            if v.type == "Real" and v.unit:
                tattrs["unit"] = v.unit
                used_units.add(v.unit)
            ET.SubElement(conn, _q("ssc", v.type), tattrs)
        values = {**cc.parameters, **cc.start}
        if values:
            bindings = ET.SubElement(el, _q("ssd", "ParameterBindings"))
            binding = ET.SubElement(bindings, _q("ssd", "ParameterBinding"))
            pvalues = ET.SubElement(binding, _q("ssd", "ParameterValues"))
            pset = ET.SubElement(pvalues, _q("ssv", "ParameterSet"),
                                 {"version": "1.0", "name": f"{inst}_values"})
            params = ET.SubElement(pset, _q("ssv", "Parameters"))
            for key, value in values.items():
                var = comp.model.variables[key]
                p = ET.SubElement(params, _q("ssv", "Parameter"), {"name": key})
                vattrs = {"value": _typed_value(var.type, value)}
                if var.type == "Real" and var.unit:
                    vattrs["unit"] = var.unit
                ET.SubElement(p, _q("ssv", var.type), vattrs)
        if comp.step_multiple != 1:
            ann = _annotation(el, OSP_TYPE)
            ET.SubElement(ann, _q("osp", "StepSizeHint"),
                          {"value": _real(comp.step_multiple * system.h)})
        if not cc.validate_fmu:
            ann = _annotation(el, GYROBOT_TYPE)
            ET.SubElement(ann, _q("gyrobot", "Component"), {"validate": "false"})
    conns = ET.SubElement(ssd_system, _q("ssd", "Connections"))
    for c in system.connections:
        ET.SubElement(conns, _q("ssd", "Connection"), {
            "startElement": c.src, "startConnector": c.src_var,
            "endElement": c.dst, "endConnector": c.dst_var})
    if not system.connections:
        ssd_system.remove(conns)

    if used_units:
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
    ET.indent(root)
    return root


def export_ssp(system, out, name: str | None = None) -> Path:
    """Write ``system`` (a resolved system) as the SSP 1.0 archive ``out`` (atomically:
    a temporary file in the target folder, then ``os.replace``). Returns the path."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    resources = _resources(system)
    root = build_ssd(system, resources, name or system.config.name or out.stem)
    data = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.", dir=out.parent)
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


def load_for_export(path, case: str | None = None, overrides: dict | None = None,
                    validate_fmus: bool | None = None):
    """``(resolved system, name)`` to export from ``path``: a system file (YAML, or an
    SSP), or an experiment file (orchestrator.experiment), whose case ``case`` (its id or
    name; default: the first case) is taken. Raises ConfigError."""
    from .config import read_yaml
    from .validate import load_system

    path = Path(path)
    data = read_yaml(path) if path.suffix.lower() not in (".ssp", ".ssd") else None
    from .experiment import is_experiment, load_experiment

    if data is None or not is_experiment(data):
        if case is not None:
            raise ConfigError([("--case", "a system file has no cases (an experiment file "
                                          "has)")], str(path))
        system = load_system(path, overrides=overrides, validate_fmus=validate_fmus)
        return system, system.config.name or path.stem
    exp = load_experiment(path, overrides=overrides, validate_fmus=validate_fmus)
    if case is None:
        chosen = exp.cases[0]
    else:
        found = [c for c in exp.cases if case in (c.id, c.name)]
        if not found:
            raise ConfigError([("--case", f"no case {case!r} (cases: "
                                          f"{', '.join(c.id for c in exp.cases)})")], str(path))
        chosen = found[0]
    return chosen.system, f"{exp.name}_{chosen.id}"


# -- import -------------------------------------------------------------------------------------
_EXTRACTED: list[str] = []


@atexit.register
def _remove_extracted() -> None:  # pragma: no cover - runs at interpreter exit
    for d in _EXTRACTED:
        shutil.rmtree(d, ignore_errors=True)


def extract_ssp(path) -> Path:
    """Extract the archive ``path`` into a temporary folder (removed at exit); returns
    the path of its ``SystemStructure.ssd``."""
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
    """The Python value of an ssv:Real/Integer/Boolean/String element."""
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
        if kind == "String":
            return text
    except ValueError:
        problems.append((loc, f"{text!r} is not a valid ssv:{kind} value"))
        return None
    problems.append((loc, f"ssv:{kind} parameters are not supported (Real, Integer, "
                          f"Boolean, String are)"))
    return None


def _parameter_sets(comp: ET.Element, ssd_dir: Path, loc: str, problems):
    path = f"{_q('ssd', 'ParameterBindings')}/{_q('ssd', 'ParameterBinding')}"
    for binding in comp.iterfind(path):
        if binding.find(_q("ssd", "ParameterMapping")) is not None:
            problems.append((loc, "parameter mappings (ssd:ParameterMapping) are not "
                                  "supported"))
        prefix = binding.get("prefix", "")
        source = binding.get("source")
        if source:
            try:
                pset = ET.parse(ssd_dir / source).getroot()
            except (OSError, ET.ParseError) as exc:
                problems.append((loc, f"cannot read the parameter set {source}: {exc}"))
                continue
        else:
            pset = binding.find(f"{_q('ssd', 'ParameterValues')}/{_q('ssv', 'ParameterSet')}")
            if pset is None:
                continue
        yield prefix, pset


def read_ssd(path) -> tuple[dict, Path]:
    """The system-description mapping (as from YAML) of the SSD (or ``.ssp`` archive)
    ``path``, and the folder its FMU paths are relative to. Raises ConfigError."""
    path = Path(path)
    ssd_path = extract_ssp(path) if path.suffix.lower() == ".ssp" else path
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
    problems: list[tuple[str, str]] = []
    system = root.find(_q("ssd", "System"))
    if system is None:
        raise ConfigError([("ssd:System", "missing")], src)
    data: dict = {"name": root.get("name") or path.stem}
    if system.get("description"):
        data["description"] = system.get("description")
    components: dict = {}
    kinds: dict[str, dict[str, str]] = {}
    elements = system.find(_q("ssd", "Elements"))
    for el in (list(elements) if elements is not None else []):
        tag = el.tag.rpartition("}")[2]
        name = el.get("name", "?")
        loc = f"ssd:Elements.{name}"
        if tag != "Component":
            problems.append((loc, f"ssd:{tag} elements are not supported (only FMU "
                                  f"components, no nested systems)"))
            continue
        ctype = el.get("type", FMU_TYPE)
        if ctype != FMU_TYPE:
            problems.append((loc, f"component type {ctype!r} is not supported ({FMU_TYPE})"))
            continue
        comp: dict = {"fmu": el.get("source", "")}
        kinds[name] = {c.get("name"): c.get("kind") for c in
                       el.iterfind(f"{_q('ssd', 'Connectors')}/{_q('ssd', 'Connector')}")}
        for prefix, pset in _parameter_sets(el, ssd_path.parent, loc, problems):
            for p in pset.iterfind(f"{_q('ssv', 'Parameters')}/{_q('ssv', 'Parameter')}"):
                pname = p.get("name", "")
                if prefix and pname.startswith(prefix):
                    pname = pname[len(prefix):]
                typed = [c for c in p if c.tag.startswith(f"{{{SSV_NS}}}")
                         and not c.tag.endswith("}Annotations")]
                if not typed:
                    problems.append((f"{loc}.{pname}", "parameter without a value"))
                    continue
                value = _value(typed[0], f"{loc}.{pname}", problems)
                section = "start" if kinds[name].get(pname) == "input" else "parameters"
                comp.setdefault(section, {})[pname] = value
        for ann in el.iterfind(f"{_q('ssd', 'Annotations')}/{_q('ssc', 'Annotation')}"):
            if ann.get("type") == OSP_TYPE:
                hint = ann.find(_q("osp", "StepSizeHint"))
                if hint is not None:
                    comp["_step_hint"] = float(hint.get("value"))
            elif ann.get("type") == GYROBOT_TYPE:
                g = ann.find(_q("gyrobot", "Component"))
                if g is not None and g.get("validate") == "false":
                    comp["validate"] = False
        components[name] = comp
    data["components"] = components
    connections = []
    for i, c in enumerate(system.iterfind(f"{_q('ssd', 'Connections')}/{_q('ssd', 'Connection')}")):
        start, end = c.get("startElement"), c.get("endElement")
        if not start or not end:
            problems.append((f"ssd:Connections[{i}]", "connections to the system's own "
                                                      "connectors are not supported"))
            continue
        if len(c) and any(not ch.tag.endswith(("}Annotations", "}ConnectionGeometry"))
                          for ch in c):
            problems.append((f"ssd:Connections[{i}]", "connection transformations are not "
                                                      "supported"))
        connections.append(f"{start}.{c.get('startConnector')} -> "
                           f"{end}.{c.get('endConnector')}")
    data["connections"] = connections

    sim: dict = {}
    exp = root.find(_q("ssd", "DefaultExperiment"))
    if exp is not None:
        if exp.get("startTime") is not None:
            sim["start"] = float(exp.get("startTime"))
        if exp.get("stopTime") is not None:
            sim["stop"] = float(exp.get("stopTime"))
        for ann in exp.iterfind(f"{_q('ssd', 'Annotations')}/{_q('ssc', 'Annotation')}"):
            fixed = ann.find(f"{_q('osp', 'Algorithm')}/{_q('osp', 'FixedStepAlgorithm')}")
            if ann.get("type") == OSP_TYPE and fixed is not None:
                sim["step"] = float(fixed.get("baseStepSize"))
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
                record["interval"] = float(r.get("interval"))
            names = [v.get("name") for v in r.iterfind(_q("gyrobot", "Variable"))]
            if names:
                record["variables"] = names
    for comp in components.values():  # libcosim's step-size hint -> gyrobot's decimation
        hint = comp.pop("_step_hint", None)
        if hint is not None and sim.get("step"):
            comp["step_multiple"] = max(1, round(hint / sim["step"]))
    data["simulation"] = sim
    if record:
        data["record"] = record
    if problems:
        raise ConfigError(problems, src)
    return data, ssd_path.parent
