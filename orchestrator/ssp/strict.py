"""What gyrobot's SSP import applies, element by element: every other element or attribute
of an SSD, SSV or SSM file is refused by name (docs/interop.md, "What the import applies"),
never dropped in silence.

Not walked, by design: ``ssd:Annotations`` (tool-specific; the SSP standard lets a tool
skip the annotation types it does not know; gyrobot reads its own and libcosim's) and the
graphical elements (``ssd:ElementGeometry``, ``ssd:ConnectorGeometry``,
``ssd:ConnectionGeometry``, ``ssd:SystemGeometry``, ``ssd:GraphicalElements``), which do
not change a simulation.
"""

from __future__ import annotations

from xml.etree import ElementTree as ET

from orchestrator.ssp.names import PREFIXES

#: attributes any SSP element may carry without effect on the simulation
_COMMON = {"id", "description"}
#: the top-level metadata of an SSD/SSV/SSM file (ssc:ATopLevelMetaData)
_META = {"version", "name", "generationTool", "generationDateAndTime", "author",
         "fileversion", "copyright", "license"}
_GRAPHICS = {"ssd:ElementGeometry", "ssd:ConnectorGeometry", "ssd:ConnectionGeometry",
             "ssd:SystemGeometry", "ssd:GraphicalElements"}
_SKIPPED = {"ssd:Annotations", "ssv:Annotations", "ssm:Annotations"} | _GRAPHICS
#: the transformations of a connection or a mapping entry (orchestrator.ssp.transform)
_TRANSFORMATIONS = {"ssc:LinearTransformation", "ssc:BooleanMappingTransformation",
                    "ssc:IntegerMappingTransformation"}
_BASE_UNIT = {"kg", "m", "s", "A", "K", "mol", "cd", "rad", "factor", "offset"}

#: element -> (its applied attributes, its applied children)
APPLIED: dict[str, tuple[set[str], set[str]]] = {
    "ssd:SystemStructureDescription": (_META, {"ssd:System", "ssd:Units",
                                               "ssd:DefaultExperiment"}),
    "ssd:System": ({"name"}, {"ssd:Elements", "ssd:Connections", "ssd:ParameterBindings",
                              "ssd:Connectors"}),  # nested and system connectors: flattened
    "ssd:Elements": (set(), {"ssd:Component", "ssd:System"}),
    "ssd:Component": ({"name", "type", "source", "implementation"},
                      {"ssd:Connectors", "ssd:ParameterBindings"}),
    "ssd:Connectors": (set(), {"ssd:Connector"}),
    "ssd:Connector": ({"name", "kind"}, {"ssc:Real", "ssc:Integer", "ssc:Boolean",
                                         "ssc:String", "ssc:Enumeration", "ssc:Binary"}),
    "ssc:Real": ({"unit"}, set()),
    "ssc:Integer": (set(), set()),
    "ssc:Boolean": (set(), set()),
    "ssc:String": (set(), set()),
    # the connector's type is the FMU's own (its modelDescription): these only name it
    "ssc:Enumeration": ({"name"}, set()),
    "ssc:Binary": ({"mime-type"}, set()),
    "ssd:Connections": (set(), {"ssd:Connection"}),
    "ssd:Connection": ({"startElement", "startConnector", "endElement", "endConnector",
                        "suppressUnitConversion"}, _TRANSFORMATIONS),
    "ssc:LinearTransformation": ({"factor", "offset"}, set()),
    "ssc:BooleanMappingTransformation": (set(), {"ssc:MapEntry"}),
    "ssc:IntegerMappingTransformation": (set(), {"ssc:MapEntry"}),
    "ssc:MapEntry": ({"source", "target"}, set()),
    "ssd:ParameterBindings": (set(), {"ssd:ParameterBinding"}),
    "ssd:ParameterBinding": ({"type", "source", "sourceBase", "prefix"},
                             {"ssd:ParameterValues", "ssd:ParameterMapping"}),
    "ssd:ParameterValues": (set(), {"ssv:ParameterSet"}),
    "ssd:ParameterMapping": ({"type", "source", "sourceBase"}, {"ssm:ParameterMapping"}),
    "ssv:ParameterSet": (_META, {"ssv:Parameters"}),
    "ssv:Parameters": (set(), {"ssv:Parameter"}),
    "ssv:Parameter": ({"name"}, {"ssv:Real", "ssv:Integer", "ssv:Boolean", "ssv:String",
                                 "ssv:Binary"}),
    "ssv:Real": ({"value", "unit"}, set()),
    "ssv:Integer": ({"value"}, set()),
    "ssv:Boolean": ({"value"}, set()),
    "ssv:String": ({"value"}, set()),
    "ssv:Binary": ({"value"}, set()),  # hexadecimal (an FMI 3.0 Binary start value)
    "ssm:ParameterMapping": (_META, {"ssm:MappingEntry"}),
    "ssm:MappingEntry": ({"source", "target", "suppressUnitConversion"}, _TRANSFORMATIONS),
    "ssd:Units": (set(), {"ssc:Unit"}),
    "ssc:Unit": ({"name"}, {"ssc:BaseUnit"}),
    "ssc:BaseUnit": (_BASE_UNIT, set()),
    "ssd:DefaultExperiment": ({"startTime", "stopTime"}, set()),
}

#: attribute values gyrobot applies (any other value is refused)
VALUES = {
    ("ssd:Component", "implementation"): {"CoSimulation", "any"},
    ("ssd:Connector", "kind"): {"input", "output", "parameter", "calculatedParameter"},
    ("ssd:ParameterBinding", "type"): {"application/x-ssp-parameter-set"},
    ("ssd:ParameterBinding", "sourceBase"): {"SSD"},
    ("ssd:ParameterMapping", "type"): {"application/x-ssp-parameter-mapping"},
    ("ssd:ParameterMapping", "sourceBase"): {"SSD"},
    ("ssd:Connection", "suppressUnitConversion"): {"false", "true"},
    ("ssm:MappingEntry", "suppressUnitConversion"): {"false", "true"},
}
_XSI = "{http://www.w3.org/2001/XMLSchema-instance}"
_PREFIX_OF = {uri: prefix for prefix, uri in PREFIXES.items()}


def prefixed(tag: str) -> str:
    """``{uri}Name`` as ``prefix:Name`` (the URI itself for a namespace gyrobot does not
    know)."""
    uri, _, local = tag[1:].partition("}") if tag.startswith("{") else ("", "", tag)
    return f"{_PREFIX_OF.get(uri, uri)}:{local}" if uri else local


def _label(el: ET.Element) -> str:
    """``ssd:Component[name]``, ``ssd:Connection[a.y -> b.u]``, or the bare tag."""
    name = el.get("name")
    if el.get("endConnector") is not None:
        name = (f"{el.get('startElement', '')}.{el.get('startConnector', '')} -> "
                f"{el.get('endElement', '')}.{el.get('endConnector')}")
    return f"{prefixed(el.tag)}[{name}]" if name else prefixed(el.tag)


def check_applied(root: ET.Element, where: str, problems: list) -> None:
    """Refuse every element and attribute below ``root`` that the import does not apply.

    Parameters
    ----------
    root : xml.etree.ElementTree.Element
        An SSD's, SSV's or SSM's root element (or an inline ssv:ParameterSet or
        ssm:ParameterMapping).
    where : str
        The location prefix of the messages (the file, and the element holding ``root``).
    problems : list of (str, str)
        Where the refusals are appended: (location, message naming what is supported).
    """
    _check(root, where, problems, top=True)


def _check(el: ET.Element, loc: str, problems: list, top: bool = False) -> None:
    tag = prefixed(el.tag)
    if top:  # a file's root element is not repeated in the locations below it
        here = loc or _label(el)
    else:
        here = loc = f"{loc}/{_label(el)}" if loc else _label(el)
    attrs, children = APPLIED[tag]
    for key, value in el.attrib.items():
        if key.startswith(_XSI) or key in _COMMON:
            continue
        if key not in attrs:
            problems.append((here, f"attribute {prefixed(key)}={value!r} is not supported "
                                  f"(applied: {_names(attrs)})"))
        elif (tag, key) in VALUES and value not in VALUES[tag, key]:
            problems.append((here, f"{key}={value!r} is not supported (supported: "
                                  f"{_names(VALUES[tag, key])})"))
    for child in el:
        if not isinstance(child.tag, str):
            continue  # a comment or processing instruction
        ctag = prefixed(child.tag)
        if ctag in _SKIPPED:
            continue
        if ctag not in children:
            problems.append((f"{loc}/{_label(child)}",
                             f"{ctag} is not supported in {tag} (supported: "
                             f"{_names(children)})"))
            continue
        _check(child, loc, problems)


def _names(items) -> str:
    return ", ".join(sorted(items)) or "none"
