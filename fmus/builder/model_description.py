"""Complete the modelDescription.xml that pythonfmu and pythonfmu3 write.

pythonfmu's own output fails ``fmpy.validation.validate_fmu``; from the slave class's
``INTERFACE`` and ``OUTPUT_DEPENDENCIES`` this adds the units (with UnitDefinitions, the
exponents of :data:`UNITS`), min/max, the start values of FMI 3.0 Reals in full
precision, gyrobot's version, and a ModelStructure with ``Outputs``/``InitialUnknowns``
(FMI 3.0: ``Output``/``InitialUnknown``) and the declared output dependencies.
"""

from __future__ import annotations

import importlib
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

from fmus import COMPONENTS
from fmus.builder.bytecode import bytecode_for
from fmus.builder.errors import BuildError
from fmus.version import gyrobot_version

#: unit name -> exponents of the SI base units (FMI 2.0 BaseUnit attributes)
UNITS = {
    "1": {},
    "s": {"s": 1},
    "1/s": {"s": -1},
    "1/s2": {"s": -2},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "m/s3": {"m": 1, "s": -3},
    "m2/s2": {"m": 2, "s": -2},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "rad/s3": {"rad": 1, "s": -3},
    "rad/s4": {"rad": 1, "s": -4},
    "rad2/s2": {"rad": 2, "s": -2},
    "s/rad2": {"s": 1, "rad": -2},
    "kg": {"kg": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
}



def load_slave_class(name: str):
    """The slave class of component ``name``, imported (freshly) from the gyrobot package.

    Parameters
    ----------
    name : str
        A key of :data:`fmus.COMPONENTS`, e.g. ``"robot"``.

    Returns
    -------
    type
        The slave class (``fmus.<name>.<name>_fmu.<ModelName>``), reloaded so that a
        rebuild in the same process sees the current sources.
    """
    module = importlib.reload(importlib.import_module(f"fmus.{name}.{name}_fmu"))
    return getattr(module, COMPONENTS[name])


def complete_model_description(root: ET.Element, slave_class) -> None:
    """Complete pythonfmu's modelDescription ``root`` in place (see the module docstring).

    Parameters
    ----------
    root : xml.etree.ElementTree.Element
        The ``fmiModelDescription`` element pythonfmu (FMI 2.0) or pythonfmu3 (FMI 3.0,
        recognised by ``fmiVersion="3.x"``) wrote; changed in place.
    slave_class : type
        The slave class: its ``INTERFACE`` (tuple of :class:`fmus.runtime.core.Var`) and
        ``OUTPUT_DEPENDENCIES`` (output name -> names of the inputs it depends on).

    Raises
    ------
    BuildError
        If a variable's unit is not a key of :data:`UNITS`, or ``OUTPUT_DEPENDENCIES``
        names a variable that ``INTERFACE`` does not declare.
    """
    spec = {v.name: v for v in slave_class.INTERFACE}
    root.set("version", gyrobot_version())
    root.set("generationTool", f"gyrobot {gyrobot_version()} ({root.get('generationTool')})")

    fmi3 = root.get("fmiVersion", "2.0").startswith("3.")
    if fmi3:  # typed elements (Float64 ...); ModelStructure refers to valueReferences
        variables = list(root.find("ModelVariables"))
        index = {v.get("name"): int(v.get("valueReference")) for v in variables}
        independent = [v for v in variables if v.get("causality") == "independent"]
        for v in independent:  # the time variable FMI 3.0 requires (not in INTERFACE)
            v.set("unit", "s")
        variables = [v for v in variables if v not in independent]
        used_units = ["s"] if independent else []
    else:
        variables = root.find("ModelVariables").findall("ScalarVariable")
        index = {sv.get("name"): i + 1 for i, sv in enumerate(variables)}
        used_units = []
    for sv in variables:
        var = spec[sv.get("name")]
        value = sv if fmi3 else sv.find(var.type)
        if var.unit is not None:
            if var.unit not in UNITS:
                raise BuildError(f"{slave_class.__name__}.{var.name}: unit {var.unit!r} is not "
                                 f"in fmus.builder.model_description.UNITS")
            value.set("unit", var.unit)
            if var.unit not in used_units:
                used_units.append(var.unit)
        for attr in ("min", "max"):
            if getattr(var, attr) is not None:
                value.set(attr, repr(float(getattr(var, attr))))
        if fmi3 and var.type == "Real" and var.start is not None:
            value.set("start", repr(float(var.start)))  # pythonfmu3 writes 16 digits only

    if used_units:
        units = ET.Element("UnitDefinitions")
        for u in used_units:
            ET.SubElement(ET.SubElement(units, "Unit", name=u), "BaseUnit",
                          {k: str(e) for k, e in UNITS[u].items()})
        children = list(root)
        at = next(i for i, c in enumerate(children) if c.tag == "CoSimulation") + 1
        root.insert(at, units)

    _write_model_structure(root.find("ModelStructure"), slave_class, spec, index, fmi3)


def _write_model_structure(structure, slave_class, spec, index, fmi3):
    """Replace the children of ``structure`` (the ModelStructure element) by the outputs,
    their declared dependencies and the initial unknowns; ``index`` maps a variable name to
    its FMI 2.0 index (FMI 3.0: its valueReference)."""
    for child in list(structure):
        structure.remove(child)
    outputs = [v.name for v in slave_class.INTERFACE if v.causality == "output"]
    unknown = [d for deps in slave_class.OUTPUT_DEPENDENCIES.items()
               for d in ([deps[0]] + list(deps[1])) if d not in spec]
    if unknown:
        raise BuildError(f"{slave_class.__name__}.OUTPUT_DEPENDENCIES names unknown "
                         f"variables: {unknown}")
    if fmi3:  # Output and InitialUnknown elements directly in ModelStructure
        out_node = init_node = structure
        tags, key = ("Output", "InitialUnknown"), "valueReference"
    else:
        out_node = ET.SubElement(structure, "Outputs")
        init_node = ET.SubElement(structure, "InitialUnknowns")
        tags, key = ("Unknown", "Unknown"), "index"
    for o in sorted(outputs, key=index.get):
        deps = sorted(index[d] for d in slave_class.OUTPUT_DEPENDENCIES.get(o, ()))
        ET.SubElement(out_node, tags[0], {key: str(index[o]),
                                          "dependencies": " ".join(map(str, deps))})
    for o in sorted(outputs, key=index.get):
        ET.SubElement(init_node, tags[1], {key: str(index[o])})


def rewrite_model_description(src: Path, dst: Path, name: str) -> None:
    """Copy the FMU archive ``src`` to ``dst`` with its modelDescription.xml completed and
    each Python module's bytecode added (:mod:`fmus.builder.bytecode`).

    Parameters
    ----------
    src, dst : pathlib.Path
        The FMU pythonfmu built, and where to write the completed one (a new file).
    name : str
        The component (a key of :data:`fmus.COMPONENTS`) whose slave class declares the
        interface.

    Raises
    ------
    BuildError
        As :func:`complete_model_description`.
    """
    slave_class = load_slave_class(name)
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                root = ET.fromstring(data)
                complete_model_description(root, slave_class)
                ET.indent(root)
                data = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
            zout.writestr(item.filename, data)
            compiled = bytecode_for(item.filename, data)
            if compiled is not None:
                zout.writestr(*compiled)
