"""The builder (fmus/builder/build.py): every FMU is self-contained, carries its own copy
of the runtime, and is rebuilt only on change."""

import ast
import sys
import zipfile
from pathlib import Path

import pytest

import fmus
from fmus import COMPONENTS
from fmus.builder.build import BuildError, build_fmu, source_digest

NAMES = list(COMPONENTS)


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
    base, its version-independent core, the declarations and the FMU state travel as
    <name>_slavebase / <name>_slavecore / <name>_slavevars / <name>_slavestate."""
    with zipfile.ZipFile(built_fmu(name)) as z:
        files = {n: z.read(n) for n in z.namelist()}
    assert "resources/pythonfmu/fmi2slave.py" in files
    shipped = assert_self_contained(files, "pythonfmu")
    assert shipped == {f"{name}_{part}"
                       for part in ("model", "fmu", "slavebase", "slavecore", "slavevars",
                                    "slavestate")}
    runtime = Path(fmus.__file__).parent / "runtime"
    assert files[f"resources/{name}_slavebase.py"] == (runtime / "fmi2.py").read_bytes()
    assert files[f"resources/{name}_slavecore.py"] == (runtime / "core.py").read_bytes()
    assert files[f"resources/{name}_slavevars.py"] == (runtime / "variables.py").read_bytes()
    assert files[f"resources/{name}_slavestate.py"] == (runtime / "state.py").read_bytes()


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
