"""The bytecode each FMU ships (fmus/builder/bytecode.py): one checked-hash ``.pyc`` per
Python module under resources/, valid for exactly that source, and used by the importer
of an extracted copy instead of compiling the module."""

import importlib.util
import sys
import zipfile

import pytest

from fmus.builder.bytecode import bytecode_for

#: PEP 552: the flags word of a hash-based .pyc, bit 0 "hash-based", bit 1 "checked"
CHECKED_HASH = 0b11


@pytest.mark.parametrize("fmi", [2, 3])
def test_every_module_has_checked_hash_bytecode_of_its_own_source(built_fmu, built_fmu3,
                                                                  fmi):
    path = (built_fmu if fmi == 2 else built_fmu3)("controller")
    with zipfile.ZipFile(path) as z:
        files = {n: z.read(n) for n in z.namelist()}
    sources = [n for n in files if n.startswith("resources/") and n.endswith(".py")]
    assert len(sources) >= 6
    for name in sources:
        pyc = files[importlib.util.cache_from_source(name)]
        assert pyc[:4] == importlib.util.MAGIC_NUMBER, name
        assert int.from_bytes(pyc[4:8], "little") == CHECKED_HASH, name
        assert pyc[8:16] == importlib.util.source_hash(files[name]), name


def test_the_importer_uses_the_bytecode_and_not_a_compile(tmp_path, built_fmu, monkeypatch):
    """Extract the Controller's resources, import its model module: the audit log shows
    no compile of that file (the .pyc was valid), and the module is the source's."""
    with zipfile.ZipFile(built_fmu("controller")) as z:
        z.extractall(tmp_path, [n for n in z.namelist() if n.startswith("resources/")])
    compiled = []
    sys.addaudithook(lambda ev, args: compiled.append(str(args[1]))
                     if ev == "compile" and compiled is not None else None)
    monkeypatch.syspath_prepend(str(tmp_path / "resources"))
    module = f"{'controller'}_model"
    monkeypatch.delitem(sys.modules, module, raising=False)
    imported = importlib.import_module(module)
    assert imported.__file__ == str(tmp_path / "resources" / f"{module}.py")
    assert not [f for f in compiled if f.endswith(f"{module}.py")]
    monkeypatch.delitem(sys.modules, module)


def test_no_bytecode_outside_resources_or_for_other_files():
    assert bytecode_for("binaries/linux64/x.py", b"x = 1\n") is None
    assert bytecode_for("resources/slavemodule.txt", b"controller_fmu") is None
    name, data = bytecode_for("resources/m.py", b"x = 1\n")
    assert name == f"resources/__pycache__/m.{sys.implementation.cache_tag}.pyc"
    assert data[8:16] == importlib.util.source_hash(b"x = 1\n")
