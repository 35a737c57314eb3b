"""Build gyrobot's components into FMI 2.0 (pythonfmu) or FMI 3.0 (pythonfmu3) CS FMUs.

``build_all()`` (or the ``build_fmus.py`` script, or ``gyrobot build``) builds every
component of :data:`fmus.COMPONENTS` into ``<out>/<ModelName>.fmu``. A component is
rebuilt only when a digest of its sources (and of this builder, pythonfmu's and
gyrobot's versions) changed; the digest is kept next to the FMU as ``.sha256``.
``fmi=3`` (``build_fmus.py --fmi 3``) builds the FMI 3.0 variants from the same model
and slave files, by default into a separate folder (:func:`default_out_dir`); the
FMI 3.0 specifics are in :mod:`fmus.builder.fmi3`.

Steps for one component:

1. stage ``<name>_model.py``, ``<name>_fmu.py``, the runtime's ``runtime/fmi2.py``
   (FMI 3.0: ``runtime/fmi3.py``; renamed ``<name>_slavebase.py``), ``runtime/core.py``
   (renamed ``<name>_slavecore.py``, the part of the base shared by both FMI versions)
   ``runtime/variables.py`` (renamed ``<name>_slavevars.py``) and ``runtime/state.py``
   (renamed ``<name>_slavestate.py``) in a temporary folder, and build with pythonfmu
   (FMI 3.0: pythonfmu3, see :mod:`fmus.builder.fmi3`), declaring the FMU state
   capabilities (:data:`STATE_OPTIONS`).
   Each FMU so carries its own copy of the runtime under its own module names: two
   gyrobot FMUs (even from different gyrobot versions, or the FMI 2.0 and the FMI 3.0
   FMU of one component) never share one in a host's single Python interpreter;
2. complete the modelDescription.xml that pythonfmu writes
   (:mod:`fmus.builder.model_description`);
3. validate with ``fmpy.validation.validate_fmu``; any problem is a :class:`BuildError`;
4. move the FMU into place atomically.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import logging
import os
import shutil
import sys
import tempfile
from pathlib import Path

from fmus import COMPONENTS
from fmus.builder import fmi3
from fmus.builder.errors import BuildError
from fmus.builder.model_description import rewrite_model_description
from fmus.cache import cache_home
from fmus.version import distribution_version, gyrobot_version

#: announces each build as it starts (a build takes seconds): ``gyrobot`` shows the
#: ``gyrobot`` loggers' INFO lines on stderr
LOG = logging.getLogger("gyrobot.build")

#: the fmus package folder (components in <name>/, the shipped runtime in runtime/)
PACKAGE_DIR = Path(__file__).resolve().parents[1]
#: the builder's own files: part of every FMU's source digest
_BUILDER_FILES = (Path(__file__).resolve(),
                  Path(__file__).resolve().with_name("model_description.py"),
                  Path(__file__).resolve().with_name("bytecode.py"))

#: the FMU state capabilities every gyrobot FMU declares and honours (fmus.runtime.state),
#: by FMI major version (FMI 3.0 spells them "FMUState")
STATE_OPTIONS = {2: {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True},
                 3: {"canGetAndSetFMUState": True, "canSerializeFMUState": True}}

#: FMI major version -> (environment variable, folder name) of the default output folder
_OUT_DIRS = {2: ("GYROBOT_FMU_DIR", "fmus"), 3: ("GYROBOT_FMU3_DIR", "fmus3")}


def _check_fmi(fmi) -> int:
    if fmi not in _OUT_DIRS:
        raise BuildError(f"unknown FMI version {fmi!r}; allowed: 2, 3")
    return fmi


def default_out_dir(fmi: int = 2) -> Path:
    """Where built FMUs go by default.

    Parameters
    ----------
    fmi : int, optional
        FMI major version: 2 (pythonfmu, the default) or 3 (pythonfmu3).

    Returns
    -------
    pathlib.Path
        ``$GYROBOT_FMU_DIR``, else ``<repo>/build/fmus`` for a source checkout, else
        ``fmus`` in gyrobot's cache folder for an installed package
        (:func:`fmus.cache.cache_home`: ``~/.cache/gyrobot`` unless moved); for ``fmi=3``
        ``$GYROBOT_FMU3_DIR``, else ``.../fmus3`` in the same places.

    Raises
    ------
    BuildError
        If ``fmi`` is not 2 or 3.
    """
    variable, folder = _OUT_DIRS[_check_fmi(fmi)]
    env = os.environ.get(variable)
    if env:
        return Path(env).expanduser().resolve()
    repo = PACKAGE_DIR.parent
    if (repo / "pyproject.toml").is_file():
        return repo / "build" / folder
    return cache_home() / folder


def source_files(name: str, fmi: int = 2) -> dict[str, Path]:
    """The files staged into component ``name``'s FMU.

    Parameters
    ----------
    name : str
        A key of :data:`fmus.COMPONENTS`.
    fmi : int, optional
        FMI major version: 2 (pythonfmu, the default) or 3 (pythonfmu3).

    Returns
    -------
    dict of str to pathlib.Path
        Staged file name (``<name>_fmu.py``, ``<name>_model.py``, ``<name>_slavebase.py``,
        ``<name>_slavecore.py``, ``<name>_slavevars.py``, ``<name>_slavestate.py``,
        ``README.md``) -> its source.

    Raises
    ------
    BuildError
        If ``name`` is not a component (the message names the allowed ones), ``fmi`` is
        not 2 or 3, or a source file is missing.
    """
    if name not in COMPONENTS:
        raise BuildError(f"unknown component {name!r}; allowed: {', '.join(COMPONENTS)}")
    src = PACKAGE_DIR / name
    runtime = PACKAGE_DIR / "runtime"
    base = "fmi3.py" if _check_fmi(fmi) == 3 else "fmi2.py"
    files = {
        f"{name}_fmu.py": src / f"{name}_fmu.py",
        f"{name}_model.py": src / f"{name}_model.py",
        f"{name}_slavebase.py": runtime / base,
        f"{name}_slavecore.py": runtime / "core.py",
        f"{name}_slavevars.py": runtime / "variables.py",
        f"{name}_slavestate.py": runtime / "state.py",
        "README.md": src / "README.md",
    }
    missing = [str(p) for p in files.values() if not p.is_file()]
    if missing:
        raise BuildError(f"component {name!r} is missing source files: {', '.join(missing)}")
    return files


def source_digest(name: str, fmi: int = 2) -> str:
    """SHA-256 over the component's sources, this builder and the tool versions.

    Parameters
    ----------
    name : str
        A key of :data:`fmus.COMPONENTS`.
    fmi : int, optional
        FMI major version: 2 (pythonfmu, the default) or 3 (pythonfmu3).

    Returns
    -------
    str
        The hex digest: it changes whenever a staged file, the builder, pythonfmu's
        (FMI 3.0: also pythonfmu3's) or gyrobot's version changes.

    Raises
    ------
    BuildError
        As :func:`source_files`.
    """
    h = hashlib.sha256()
    for staged, path in sorted(source_files(name, fmi).items()):
        h.update(staged.encode() + b"\0" + path.read_bytes() + b"\0")
    for path in _BUILDER_FILES:
        h.update(path.read_bytes())
    h.update(f"pythonfmu {distribution_version('pythonfmu')} gyrobot {gyrobot_version()}".encode())
    if fmi == 3:
        h.update(Path(fmi3.__file__).read_bytes() + fmi3.tool_versions().encode())
    return h.hexdigest()


def fmu_path(name: str, out_dir: Path | str | None = None, build: bool = True,
             fmi: int = 2) -> Path:
    """Path of component ``name``'s FMU; builds it first if missing or out of date.

    Parameters
    ----------
    name : str
        A key of :data:`fmus.COMPONENTS`.
    out_dir : path-like, optional
        Folder of the FMUs (default :func:`default_out_dir`).
    build : bool, optional
        Build (if needed) before returning the path (default); if False, only the path.
    fmi : int, optional
        FMI major version: 2 (pythonfmu, the default) or 3 (pythonfmu3).

    Returns
    -------
    pathlib.Path
        ``<out_dir>/<ModelName>.fmu``.

    Raises
    ------
    BuildError
        As :func:`build_fmu` (with ``build``).
    """
    out = Path(out_dir) if out_dir is not None else default_out_dir(fmi)
    if build:
        return build_fmu(name, out, fmi=fmi)
    return out / f"{COMPONENTS[name]}.fmu"


def build_all(out_dir=None, only=None, force: bool = False, log=None,
              fmi: int = 2) -> dict[str, Path]:
    """Build several components (each only if its sources changed, see :func:`build_fmu`).

    Parameters
    ----------
    out_dir : path-like, optional
        Folder of the FMUs (default :func:`default_out_dir`).
    only : iterable of str, optional
        The components to build (default: all of :data:`fmus.COMPONENTS`).
    force : bool, optional
        Rebuild even if up to date.
    log : callable, optional
        Called with one line of text per component.
    fmi : int, optional
        FMI major version: 2 (pythonfmu, the default) or 3 (pythonfmu3).

    Returns
    -------
    dict of str to pathlib.Path
        Component name -> path of its FMU.

    Raises
    ------
    BuildError
        As :func:`build_fmu`, for the first component that fails.
    """
    names = list(COMPONENTS) if not only else list(only)
    return {n: build_fmu(n, out_dir, force=force, log=log, fmi=fmi) for n in names}


def build_fmu(name: str, out_dir=None, force: bool = False, log=None, fmi: int = 2) -> Path:
    """Build component ``name`` into an FMU, unless its sources did not change.

    Parameters
    ----------
    name : str
        A key of :data:`fmus.COMPONENTS`.
    out_dir : path-like, optional
        Folder of the FMU (default :func:`default_out_dir`); created if missing.
    force : bool, optional
        Rebuild even if the digest next to the FMU matches :func:`source_digest`.
    log : callable, optional
        Called with one line of text ("built ..." or "up to date ...").
    fmi : int, optional
        FMI major version: 2 (pythonfmu, the default) or 3 (pythonfmu3).

    Returns
    -------
    pathlib.Path
        ``<out_dir>/<ModelName>.fmu``, replaced atomically when rebuilt, with its digest
        in ``<ModelName>.fmu.sha256``.

    Raises
    ------
    BuildError
        If ``name`` is not a component, pythonfmu fails, the interface declares a unit
        not in ``UNITS``, or the built FMU fails ``fmpy.validation.validate_fmu``.
    """
    digest = source_digest(name, fmi)  # first: names the allowed components if unknown
    out = Path(out_dir) if out_dir is not None else default_out_dir(fmi)
    target = out / f"{COMPONENTS[name]}.fmu"
    stamp = target.with_name(target.name + ".sha256")
    if not force and target.is_file() and stamp.is_file() and stamp.read_text().strip() == digest:
        if log:
            log(f"{name}: up to date ({target})")
        return target
    out.mkdir(parents=True, exist_ok=True)
    LOG.info("building %s (FMI %d.0; %s) ...", target, fmi,
             "forced" if force else "sources changed" if target.is_file() else "not built yet")
    with tempfile.TemporaryDirectory(prefix=f"gyrobot_{name}_", dir=out) as tmp:
        tmp = Path(tmp)
        built = _pythonfmu_build(name, tmp, fmi)
        final = tmp / target.name
        rewrite_model_description(built, final, name)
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
    options = dict(STATE_OPTIONS[fmi])
    if fmi == 3:  # pythonfmu3 with an entry module, see fmus/builder/fmi3.py
        script, project, extra_modules = fmi3.prepare_stage(name, stage)
        modules += extra_modules
        FmuBuilder, tool = fmi3.builder(), "pythonfmu3"
        options.update(fmi3.COSIMULATION_OPTIONS)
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


def _validate(fmu: Path) -> list[str]:
    from fmpy.validation import validate_fmu

    return validate_fmu(str(fmu))


# -- command line ------------------------------------------------------------------------
def main(argv=None) -> int:
    """The command line of ``build_fmus.py`` and ``python -m fmus.builder``.

    Parameters
    ----------
    argv : list of str, optional
        The arguments (default ``sys.argv[1:]``): ``--out DIR``, ``--only NAME``
        (repeatable), ``--force``, ``--fmi 2|3``.

    Returns
    -------
    int
        The exit status: 0 if every component built (or was up to date), 1 otherwise
        (the :class:`BuildError` printed on stderr).
    """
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
