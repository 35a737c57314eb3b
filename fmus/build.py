"""Build gyrobot's components into FMI 2.0 (pythonfmu) or FMI 3.0 (pythonfmu3) CS FMUs.

``build_all()`` (or the ``build_fmus.py`` script, or ``gyrobot build``) builds every
component of :data:`fmus.COMPONENTS` into ``<out>/<ModelName>.fmu``. A component is
rebuilt only when a digest of its sources (and of this builder, pythonfmu's and
gyrobot's versions) changed; the digest is kept next to the FMU as ``.sha256``.
``fmi=3`` (``build_fmus.py --fmi 3``) builds the FMI 3.0 variants from the same model
and slave files, by default into a separate folder (:func:`default_out_dir`); the
FMI 3.0 specifics are in :mod:`fmus.build3`.

Steps for one component:

1. stage ``<name>_model.py``, ``<name>_fmu.py``, ``slavebase.py`` (FMI 3.0:
   ``slavebase3.py``; renamed ``<name>_slavebase.py``) and ``slavecore.py`` (renamed
   ``<name>_slavecore.py``, the part of the base shared by both FMI versions) in a
   temporary folder, and build with pythonfmu (FMI 3.0: pythonfmu3, see
   :mod:`fmus.build3`);
2. complete the modelDescription.xml that pythonfmu writes: units (with
   UnitDefinitions), min/max, the version, and a ModelStructure with
   ``Outputs``/``InitialUnknowns`` (FMI 3.0: ``Output``/``InitialUnknown``) and
   declared output dependencies (pythonfmu's own output fails
   ``fmpy.validation.validate_fmu``);
3. validate with ``fmpy.validation.validate_fmu``; any problem is a :class:`BuildError`;
4. move the FMU into place atomically.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import importlib.metadata
import os
import shutil
import sys
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

from . import COMPONENTS

PACKAGE_DIR = Path(__file__).resolve().parent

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
    "rad2/s2": {"rad": 2, "s": -2},
    "s/rad2": {"s": 1, "rad": -2},
    "kg": {"kg": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
}


class BuildError(RuntimeError):
    """A component could not be built into a valid FMU."""


def gyrobot_version() -> str:
    """The installed gyrobot distribution's version (``0+unknown`` when not installed)."""
    try:
        return importlib.metadata.version("gyrobot")
    except importlib.metadata.PackageNotFoundError:
        return "0+unknown"


#: FMI major version -> (environment variable, folder name) of the default output folder
_OUT_DIRS = {2: ("GYROBOT_FMU_DIR", "fmus"), 3: ("GYROBOT_FMU3_DIR", "fmus3")}


def _check_fmi(fmi) -> int:
    if fmi not in _OUT_DIRS:
        raise BuildError(f"unknown FMI version {fmi!r}; allowed: 2, 3")
    return fmi


def default_out_dir(fmi: int = 2) -> Path:
    """Where built FMUs go: ``$GYROBOT_FMU_DIR``, else ``<repo>/build/fmus`` for a source
    checkout, else ``~/.cache/gyrobot/fmus`` for an installed package; for ``fmi=3``
    ``$GYROBOT_FMU3_DIR``, else ``.../fmus3`` in the same places."""
    variable, folder = _OUT_DIRS[_check_fmi(fmi)]
    env = os.environ.get(variable)
    if env:
        return Path(env).expanduser().resolve()
    repo = PACKAGE_DIR.parent
    if (repo / "pyproject.toml").is_file():
        return repo / "build" / folder
    return Path.home() / ".cache" / "gyrobot" / folder


def source_files(name: str, fmi: int = 2) -> dict[str, Path]:
    """Staged file name -> source path for component ``name``."""
    if name not in COMPONENTS:
        raise BuildError(f"unknown component {name!r}; allowed: {', '.join(COMPONENTS)}")
    src = PACKAGE_DIR / name
    base = "slavebase3.py" if _check_fmi(fmi) == 3 else "slavebase.py"
    files = {
        f"{name}_fmu.py": src / f"{name}_fmu.py",
        f"{name}_model.py": src / f"{name}_model.py",
        f"{name}_slavebase.py": PACKAGE_DIR / base,
        f"{name}_slavecore.py": PACKAGE_DIR / "slavecore.py",
        "README.md": src / "README.md",
    }
    missing = [str(p) for p in files.values() if not p.is_file()]
    if missing:
        raise BuildError(f"component {name!r} is missing source files: {', '.join(missing)}")
    return files


def source_digest(name: str, fmi: int = 2) -> str:
    """SHA-256 over the component's sources, this builder and the tool versions."""
    import pythonfmu

    h = hashlib.sha256()
    for staged, path in sorted(source_files(name, fmi).items()):
        h.update(staged.encode() + b"\0" + path.read_bytes() + b"\0")
    h.update(Path(__file__).read_bytes())
    h.update(f"pythonfmu {pythonfmu.__version__} gyrobot {gyrobot_version()}".encode())
    if fmi == 3:
        from . import build3

        h.update(Path(build3.__file__).read_bytes() + build3.tool_versions().encode())
    return h.hexdigest()


def fmu_path(name: str, out_dir: Path | str | None = None, build: bool = True,
             fmi: int = 2) -> Path:
    """Path of component ``name``'s FMU (FMI ``fmi``.0); builds it first if missing or
    out of date."""
    out = Path(out_dir) if out_dir is not None else default_out_dir(fmi)
    if build:
        return build_fmu(name, out, fmi=fmi)
    return out / f"{COMPONENTS[name]}.fmu"


def build_all(out_dir=None, only=None, force: bool = False, log=None,
              fmi: int = 2) -> dict[str, Path]:
    """Build the components named in ``only`` (default: all); returns name -> FMU path."""
    names = list(COMPONENTS) if not only else list(only)
    return {n: build_fmu(n, out_dir, force=force, log=log, fmi=fmi) for n in names}


def build_fmu(name: str, out_dir=None, force: bool = False, log=None, fmi: int = 2) -> Path:
    """Build component ``name`` as an FMI ``fmi``.0 FMU into ``out_dir`` (default
    :func:`default_out_dir`) unless its sources did not change."""
    digest = source_digest(name, fmi)  # first: names the allowed components if unknown
    out = Path(out_dir) if out_dir is not None else default_out_dir(fmi)
    target = out / f"{COMPONENTS[name]}.fmu"
    stamp = target.with_name(target.name + ".sha256")
    if not force and target.is_file() and stamp.is_file() and stamp.read_text().strip() == digest:
        if log:
            log(f"{name}: up to date ({target})")
        return target
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f"gyrobot_{name}_", dir=out) as tmp:
        tmp = Path(tmp)
        built = _pythonfmu_build(name, tmp, fmi)
        final = tmp / target.name
        _rewrite_model_description(built, final, name)
        problems = _validate(final)
        if problems:
            raise BuildError(f"{name}: the built FMU fails validation: " + "; ".join(problems))
        os.replace(final, target)
    stamp.write_text(digest + "\n")
    if log:
        log(f"{name}: built {target} (FMI {fmi}.0)")
    return target


# -- pythonfmu ---------------------------------------------------------------------------
@contextlib.contextmanager
def _isolated_imports(module_names):
    """pythonfmu imports the staged script as a top-level module and leaves it (and a
    sys.path entry) behind; undo both so rebuilds in one process see fresh sources."""
    saved_path = list(sys.path)
    for m in module_names:
        sys.modules.pop(m, None)
    try:
        yield
    finally:
        sys.path[:] = saved_path
        for m in module_names:
            sys.modules.pop(m, None)


def _pythonfmu_build(name: str, tmp: Path, fmi: int = 2) -> Path:
    stage = tmp / "stage"
    doc = tmp / "documentation"
    stage.mkdir()
    doc.mkdir()
    files = source_files(name, fmi)
    for staged, path in files.items():
        shutil.copy2(path, (doc if staged == "README.md" else stage) / staged)
    modules = [Path(f).stem for f in files if f.endswith(".py")]
    options = {}
    if fmi == 3:  # pythonfmu3 with an entry module, see fmus/build3.py
        from . import build3

        script, project, extra_modules = build3.prepare_stage(name, stage)
        modules += extra_modules
        FmuBuilder, tool, options = build3.builder(), "pythonfmu3", build3.COSIMULATION_OPTIONS
    else:
        from pythonfmu.builder import FmuBuilder

        script, tool = stage / f"{name}_fmu.py", "pythonfmu"
        project = [stage / f for f in files if f.endswith(".py") and f != script.name]
    with _isolated_imports(modules):
        try:
            return Path(FmuBuilder.build_FMU(script, dest=tmp / "raw", project_files=project,
                                             documentation_folder=doc, **options))
        except Exception as exc:  # pythonfmu raises bare exceptions of many kinds
            raise BuildError(f"{name}: {tool} could not build {script.name}: {exc}") from exc


# -- modelDescription.xml ----------------------------------------------------------------
def _load_slave_class(name: str):
    """The slave class of component ``name``, imported from the gyrobot package."""
    module = importlib.reload(importlib.import_module(f"fmus.{name}.{name}_fmu"))
    return getattr(module, COMPONENTS[name])


def complete_model_description(root: ET.Element, slave_class) -> None:
    """Complete pythonfmu's modelDescription ``root`` in place from the slave's
    ``INTERFACE`` and ``OUTPUT_DEPENDENCIES`` (see the module docstring)."""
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
                                 f"in fmus.build.UNITS")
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

    structure = root.find("ModelStructure")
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


def _rewrite_model_description(src: Path, dst: Path, name: str) -> None:
    slave_class = _load_slave_class(name)
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                root = ET.fromstring(data)
                complete_model_description(root, slave_class)
                ET.indent(root)
                data = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
            zout.writestr(item.filename, data)


def _validate(fmu: Path) -> list[str]:
    from fmpy.validation import validate_fmu

    return validate_fmu(str(fmu))


# -- command line ------------------------------------------------------------------------
def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="build_fmus.py", description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None,
                        help=f"output folder (default: {default_out_dir()})")
    parser.add_argument("--only", action="append", choices=list(COMPONENTS), metavar="NAME",
                        help=f"build only this component (repeatable): {', '.join(COMPONENTS)}")
    parser.add_argument("--force", action="store_true", help="rebuild even if up to date")
    parser.add_argument("--fmi", type=int, choices=sorted(_OUT_DIRS), default=2,
                        help="FMI version: 2 (pythonfmu, default) or 3 (pythonfmu3; default "
                             f"output folder {default_out_dir(3)})")
    args = parser.parse_args(argv)
    try:
        build_all(args.out, args.only, force=args.force, log=print, fmi=args.fmi)
    except BuildError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0
