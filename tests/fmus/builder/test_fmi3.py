"""The FMI 3.0 build (fmus/builder/fmi3.py, pythonfmu3): from the same model and slave files
as the FMI 2.0 FMUs, the FMUs validate, declare the same interface as FMI 2.0, and ship
their own copy of the runtime under their own module names."""

import runpy
import sys
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

from fmus import COMPONENTS
from fmus.builder.build import BuildError, build_fmu, default_out_dir, source_digest
from fmus.builder.model_description import UNITS, load_slave_class
from orchestrator.system.fmufile import fmpy_problems
from tests.fmus.builder.test_build import assert_self_contained

NAMES = list(COMPONENTS)
REPO = Path(__file__).resolve().parents[3]


@pytest.mark.parametrize("name", NAMES)
def test_fmi3_fmu_validates_clean(built_fmu3, name):
    path = built_fmu3(name)
    assert fmpy_problems(path) == []
    md = read_model_description(str(path))
    assert md.fmiVersion == "3.0" and md.coSimulation is not None
    assert md.coSimulation.modelIdentifier == md.modelName == COMPONENTS[name]
    assert path.name == f"{COMPONENTS[name]}.fmu"


@pytest.mark.parametrize("name", NAMES)
def test_model_description_declares_the_same_interface_as_fmi2(built_fmu, built_fmu3, name):
    """Same variables (plus the independent time), causality, variability, units, ranges,
    exact start values, descriptions, dependencies and default experiment as FMI 2.0."""
    md2 = read_model_description(str(built_fmu(name)), validate=True)
    md3 = read_model_description(str(built_fmu3(name)), validate=True)
    declared = {v.name: v for v in load_slave_class(name).INTERFACE}
    v2 = {v.name: v for v in md2.modelVariables}
    v3 = {v.name: v for v in md3.modelVariables}
    assert set(v3) == set(declared) | {"time"}
    assert (v3["time"].causality, v3["time"].type, v3["time"].unit) == (
        "independent", "Float64", "s")
    types = {"Real": "Float64", "Integer": "Int32", "String": "String", "Boolean": "Boolean"}
    for name_, d in declared.items():
        a, b = v2[name_], v3[name_]
        assert b.type == types[d.type] and a.type == d.type, name_
        for attr in ("causality", "variability", "unit", "description"):
            assert getattr(b, attr) == getattr(a, attr), (name_, attr)
        for attr in ("min", "max"):
            if getattr(d, attr) is not None:
                assert float(getattr(b, attr)) == getattr(d, attr), (name_, attr)
        if d.causality in ("parameter", "input"):
            got = b.start if d.type == "String" else float(b.start)
            assert got == d.start, name_  # exact: 17 significant digits written
    units3 = {u.name: u for u in md3.unitDefinitions}
    assert set(units3) == {u.name for u in md2.unitDefinitions} | {"s"}
    for unit in units3.values():
        exponents = {k: getattr(unit.baseUnit, k) for k in ("kg", "m", "s", "A", "K", "mol",
                                                            "cd", "rad")
                     if getattr(unit.baseUnit, k)}
        assert exponents == UNITS[unit.name], unit.name

    def deps(md):
        return {u.variable.name: sorted(d.name for d in (u.dependencies or []))
                for u in md.outputs}

    assert deps(md3) == deps(md2)
    assert {u.variable.name for u in md3.initialUnknowns} == set(deps(md2))
    e2, e3 = md2.defaultExperiment, md3.defaultExperiment
    assert (e3.startTime, e3.stopTime, e3.stepSize) == (e2.startTime, e2.stopTime, e2.stepSize)
    assert (md3.description, md3.author, md3.license, md3.version) == (
        md2.description, md2.author, md2.license, md2.version)
    assert md3.coSimulation.canHandleVariableCommunicationStepSize is True


@pytest.mark.parametrize("name", NAMES)
def test_fmu3_ships_its_own_runtime_and_the_unchanged_sources(built_fmu3, name):
    """resources/: the unchanged slave, model and core files, runtime/fmi3.py as
    <name>_slavebase, the entry module named in slavemodule.txt; pythonfmu3's runtime but
    not pythonfmu's (no slave file imports pythonfmu); imports only stdlib or shipped."""
    with zipfile.ZipFile(built_fmu3(name)) as z:
        files = {n: z.read(n) for n in z.namelist()}
    src = REPO / "fmus"
    assert files[f"resources/{name}_fmu.py"] == (src / name / f"{name}_fmu.py").read_bytes()
    assert files[f"resources/{name}_model.py"] == (src / name / f"{name}_model.py").read_bytes()
    assert files[f"resources/{name}_slavebase.py"] == (src / "runtime" / "fmi3.py").read_bytes()
    assert files[f"resources/{name}_slavecore.py"] == (src / "runtime" / "core.py").read_bytes()
    assert files[f"resources/{name}_slavevars.py"] == (
        src / "runtime" / "variables.py").read_bytes()
    assert files[f"resources/{name}_slavestate.py"] == (src / "runtime" / "state.py").read_bytes()
    assert files["resources/slavemodule.txt"].decode() == f"{name}_fmi3"
    assert "resources/pythonfmu3/fmi3slave.py" in files
    assert not [n for n in files if n.startswith("resources/pythonfmu/")]
    shipped = assert_self_contained(files, "pythonfmu3")
    assert shipped == {f"{name}_{part}" for part in ("fmi3", "model", "fmu", "slavebase",
                                                      "slavecore", "slavevars",
                                                      "slavestate")}


def test_fmi3_has_its_own_folder_and_digest(monkeypatch, tmp_path):
    monkeypatch.delenv("GYROBOT_FMU_DIR")  # the defaults (the session sets both)
    monkeypatch.delenv("GYROBOT_FMU3_DIR")
    assert default_out_dir(3) != default_out_dir(2)
    assert default_out_dir(3).name == "fmus3"
    monkeypatch.setenv("GYROBOT_FMU3_DIR", str(tmp_path))
    assert default_out_dir(3) == tmp_path.resolve()
    assert all(source_digest(n, 3) != source_digest(n, 2) for n in NAMES)
    with pytest.raises(BuildError, match="allowed: 2, 3"):
        build_fmu("robot", tmp_path, fmi=4)


def test_an_installed_package_builds_into_the_cache_folder(monkeypatch, tmp_path):
    """Outside a source checkout (no pyproject.toml beside the package) the FMUs go to
    gyrobot's cache folder (fmus/cache.py), fmus/ and fmus3/; a checkout's go to build/."""
    from fmus.builder import build

    monkeypatch.delenv("GYROBOT_FMU_DIR")
    monkeypatch.delenv("GYROBOT_FMU3_DIR")
    assert default_out_dir(2) == build.PACKAGE_DIR.parent / "build" / "fmus"  # checkout
    monkeypatch.setattr(build, "PACKAGE_DIR", tmp_path / "site-packages" / "fmus")
    monkeypatch.setenv("GYROBOT_CACHE_DIR", str(tmp_path / "cache"))
    assert default_out_dir(2) == tmp_path / "cache" / "fmus"
    assert default_out_dir(3) == tmp_path / "cache" / "fmus3"


def test_command_line_builds_only_the_robot(tmp_path, monkeypatch, capsys):
    """build_fmus.py run as ``__main__`` in this process (runpy: the script itself, its
    arguments, its exit status; an interpreter's start and the imports, about 0.5 s of
    CPU, saved), from another folder."""
    out = tmp_path / "out"
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "argv", [str(REPO / "build_fmus.py"), "--fmi", "3", "--only",
                                      "robot", "--out", str(out)])
    with pytest.raises(SystemExit) as done:
        runpy.run_path(str(REPO / "build_fmus.py"), run_name="__main__")
    stdout, stderr = capsys.readouterr()
    assert done.value.code == 0, stderr
    assert "FMI 3.0" in stdout
    assert sorted(p.name for p in out.iterdir()) == ["Robot.fmu", "Robot.fmu.sha256"]
    assert read_model_description(str(out / "Robot.fmu")).fmiVersion == "3.0"
    assert fmpy_problems(out / "Robot.fmu") == []
