"""The completed modelDescription.xml (fmus/builder/model_description.py): every FMI 2.0
FMU validates clean and declares what the slave's INTERFACE and OUTPUT_DEPENDENCIES say,
as fmpy reads it back (FMI 3.0: tests/fmus/builder/test_fmi3.py)."""

from xml.etree import ElementTree as ET

import pytest
from fmpy import read_model_description

from fmus import COMPONENTS
from fmus.builder.errors import BuildError
from fmus.builder.model_description import UNITS, complete_model_description, load_slave_class
from fmus.runtime.core import Var
from orchestrator.system.fmufile import fmpy_problems

NAMES = list(COMPONENTS)


@pytest.mark.parametrize("name", NAMES)
def test_fmu_validates_clean(built_fmu, name):
    assert fmpy_problems(built_fmu(name)) == []


@pytest.mark.parametrize("name", NAMES)
def test_model_description_carries_the_declared_interface(built_fmu, name):
    """Units, ranges, output dependencies, default experiment and description all come
    from the slave's INTERFACE / OUTPUT_DEPENDENCIES, as fmpy reads them back."""
    md = read_model_description(str(built_fmu(name)), validate=True)
    slave = load_slave_class(name)
    declared = {v.name: v for v in slave.INTERFACE}
    assert md.modelName == COMPONENTS[name]
    assert md.description
    assert md.defaultExperiment is not None and md.defaultExperiment.stepSize is not None
    assert md.coSimulation is not None
    assert {v.name for v in md.modelVariables} == set(declared)
    defined_units = {u.name for u in md.unitDefinitions}
    for v in md.modelVariables:
        d = declared[v.name]
        assert v.causality == d.causality and v.variability == d.variability, v.name
        assert v.type == d.type, v.name
        if d.unit is not None:
            assert v.unit == d.unit and v.unit in defined_units, v.name
        if d.min is not None:
            assert float(v.min) == d.min, v.name
        if d.max is not None:
            assert float(v.max) == d.max, v.name
        if d.causality in ("parameter", "input"):
            expected = d.start if d.type != "Real" else float(d.start)
            got = v.start if d.type == "String" else type(expected)(v.start)
            assert got == expected, v.name
    for unit in md.unitDefinitions:
        base = unit.baseUnit
        exponents = {k: getattr(base, k) for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
                     if base is not None and getattr(base, k)}
        assert exponents == UNITS[unit.name], unit.name
    outputs = {u.variable.name: {d.name for d in (u.dependencies or [])} for u in md.outputs}
    assert set(outputs) == {n for n, d in declared.items() if d.causality == "output"}
    for out, deps in outputs.items():
        assert deps == set(slave.OUTPUT_DEPENDENCIES.get(out, ())), out
    assert {u.variable.name for u in md.initialUnknowns} == set(outputs)


def test_model_description_completion_rejects_an_unknown_unit():
    class Fake:
        __name__ = "Fake"
        INTERFACE = (Var("x", "Real", "output", "continuous", "furlong", None, "x"),)
        OUTPUT_DEPENDENCIES = {}

    root = ET.fromstring(
        '<fmiModelDescription generationTool="t"><CoSimulation/><ModelVariables>'
        '<ScalarVariable name="x" valueReference="0" causality="output"><Real/></ScalarVariable>'
        "</ModelVariables><ModelStructure/></fmiModelDescription>"
    )
    with pytest.raises(BuildError, match="unit 'furlong'"):
        complete_model_description(root, Fake)
