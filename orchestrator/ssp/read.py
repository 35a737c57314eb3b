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
    SSD_NAME,
    SSV_NS,
    _q,
)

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


def _parameters(el, comp: dict, kinds: dict, ssd_dir: Path, loc: str, problems) -> None:
    """The component's parameter values into ``comp`` (inputs under ``start``)."""
    for prefix, pset in _parameter_sets(el, ssd_dir, loc, problems):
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
            section = "start" if kinds.get(pname) == "input" else "parameters"
            comp.setdefault(section, {})[pname] = value


def _component(el, ssd_dir: Path, problems) -> dict | None:
    """One ssd:Component as a component mapping (None when not supported)."""
    tag = el.tag.rpartition("}")[2]
    name = el.get("name", "?")
    loc = f"ssd:Elements.{name}"
    if tag != "Component":
        problems.append((loc, f"ssd:{tag} elements are not supported (only FMU "
                              f"components, no nested systems)"))
        return None
    ctype = el.get("type", FMU_TYPE)
    if ctype != FMU_TYPE:
        problems.append((loc, f"component type {ctype!r} is not supported ({FMU_TYPE})"))
        return None
    comp: dict = {"fmu": el.get("source", "")}
    kinds = {c.get("name"): c.get("kind") for c in
             el.iterfind(f"{_q('ssd', 'Connectors')}/{_q('ssd', 'Connector')}")}
    _parameters(el, comp, kinds, ssd_dir, loc, problems)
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


def _connections(system, problems) -> list[str]:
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
        For a file that is not an SSD, or elements gyrobot does not support (nested
        systems, connection transformations), every problem at once.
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
    components: dict = {}
    elements = system.find(_q("ssd", "Elements"))
    for el in (list(elements) if elements is not None else []):
        comp = _component(el, ssd_path.parent, problems)
        if comp is not None:
            components[el.get("name", "?")] = comp
    data["components"] = components
    data["connections"] = _connections(system, problems)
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
