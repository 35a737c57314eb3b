"""The builder: every FMU is standard-compliant, self-contained and rebuilt only on change."""

import ast
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

import fmus
from fmus import COMPONENTS
from fmus.build import UNITS, BuildError, _load_slave_class, build_fmu, source_digest

NAMES = list(COMPONENTS)


@pytest.mark.parametrize("name", NAMES)
def test_fmu_validates_clean(built_fmu, name):
    assert validate_fmu(str(built_fmu(name))) == []


@pytest.mark.parametrize("name", NAMES)
def test_model_description_carries_the_declared_interface(built_fmu, name):
    """Units, ranges, output dependencies, default experiment and description all come
    from the slave's INTERFACE / OUTPUT_DEPENDENCIES, as fmpy reads them back."""
    md = read_model_description(str(built_fmu(name)), validate=True)
    slave = _load_slave_class(name)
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


def imported_roots(text):
    """Top-level names of the modules that Python source ``text`` imports absolutely."""
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.Import):
            yield from (a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            yield node.module.split(".")[0]


def assert_self_contained(files, runtime):
    """Every ``resources/*.py`` of ``files`` (zip name -> bytes) outside the shipped
    ``runtime`` package imports only the standard library, ``runtime`` or a shipped
    module; returns the names of the shipped modules."""
    sources = {n: t.decode() for n, t in files.items() if n.startswith("resources/")
               and n.endswith(".py") and not n.startswith(f"resources/{runtime}/")}
    shipped = {n.rsplit("/", 1)[1][:-3] for n in sources}
    for path, text in sources.items():
        for root in imported_roots(text):
            assert root in sys.stdlib_module_names or root in shipped | {runtime}, (path, root)
    return shipped


@pytest.mark.parametrize("name", NAMES)
def test_fmu_python_code_needs_only_the_standard_library(built_fmu, name):
    """An FMU must run in any host Python without gyrobot or numpy: the modules it ships
    import only the standard library, pythonfmu (shipped inside) and each other. The slave
    base and its version-independent core travel as <name>_slavebase / <name>_slavecore."""
    with zipfile.ZipFile(built_fmu(name)) as z:
        files = {n: z.read(n) for n in z.namelist()}
    assert "resources/pythonfmu/fmi2slave.py" in files
    shipped = assert_self_contained(files, "pythonfmu")
    assert shipped == {f"{name}_{part}" for part in ("model", "fmu", "slavebase", "slavecore")}
    src = Path(fmus.__file__).parent
    assert files[f"resources/{name}_slavebase.py"] == (src / "slavebase.py").read_bytes()
    assert files[f"resources/{name}_slavecore.py"] == (src / "slavecore.py").read_bytes()


def test_rebuild_only_when_sources_change(tmp_path):
    first = build_fmu("gyroscope", tmp_path)
    stamp = first.with_name(first.name + ".sha256")
    assert stamp.read_text().strip() == source_digest("gyroscope")
    mtime = first.stat().st_mtime_ns
    assert build_fmu("gyroscope", tmp_path) == first
    assert first.stat().st_mtime_ns == mtime  # skipped: sources unchanged
    stamp.write_text("stale\n")
    build_fmu("gyroscope", tmp_path)
    assert first.stat().st_mtime_ns != mtime  # rebuilt after the digest changed
    assert [p.name for p in tmp_path.iterdir() if p.is_dir()] == []  # no staging left behind


def test_unknown_component_names_the_allowed_ones(tmp_path):
    with pytest.raises(BuildError, match="allowed: gyroscope, reference, robot, controller"):
        build_fmu("gyro", tmp_path)


def test_model_description_completion_rejects_an_unknown_unit():
    from fmus.build import complete_model_description
    from fmus.slavebase import Var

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
