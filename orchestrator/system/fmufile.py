"""Checks of an FMU archive before anything is extracted or loaded (docs/errors.md).

- :func:`unsafe_entries`: archive entries that would land outside the extraction folder
  (``../x``, ``a/../../x``, ``/abs``, ``C:\\x``, backslashes, symbolic links). fmpy's
  ``extract`` refuses some of them (backslashes, drives, a leading ``/``) and Python's
  ``zipfile`` silently rewrites ``..`` components; gyrobot refuses all of them, before
  anything is written.
- :func:`platform_problem`: the FMU has no binary for this platform (e.g. only ``win64``).
- :func:`safe_extract`: :func:`check_archive`, then the entries a run needs
  (:func:`run_files`) extracted.
"""

from __future__ import annotations

import stat
import zipfile
from pathlib import Path, PurePosixPath

from orchestrator.errors import FMUArchiveError
from orchestrator.system.modelinfo import ModelInfo, read_model_info

#: (FMU path or None, sha256 of its bytes, what) -> the result of :func:`read_model` or
#: :func:`fmpy_problems`: each is a function of the file's content, computed once per
#: process (fmpy's validation of one FMU takes about 0.25 s); read_model's result names
#: the file, so it is kept per path too, fmpy's problems are not (the same FMU extracted
#: from an SSP archive into a new folder at each load is validated once)
_BY_CONTENT: dict[tuple[str | None, str, str], object] = {}


def _by_content(path, what: str, compute, per_path: bool = True):
    """``compute()`` once per content of the file ``path`` (and per path, if
    ``per_path``); not cached if the file is unreadable."""
    from orchestrator.system.provenance import fmu_sha256

    try:
        key = (str(Path(path).resolve()) if per_path else None, fmu_sha256(path), what)
    except OSError:
        return compute()
    if key not in _BY_CONTENT:
        _BY_CONTENT[key] = compute()
    return _BY_CONTENT[key]


def unsafe_entries(path) -> list[str]:
    """The entries of a zip archive that would land outside its folder.

    Parameters
    ----------
    path : str or pathlib.Path
        A zip archive (an FMU).

    Returns
    -------
    list of str
        The names that are not plain relative paths inside it: absolute, with a drive, a
        backslash or a ``..`` component, or symlinks.
    """
    with zipfile.ZipFile(path) as z:
        return _unsafe(z.infolist())


def _unsafe(infos) -> list[str]:
    """:func:`unsafe_entries` of an archive's directory (its ``ZipInfo`` list)."""
    bad = []
    for info in infos:
        name = info.filename
        parts = PurePosixPath(name).parts
        mode = info.external_attr >> 16
        if (name.startswith("/") or "\\" in name or ":" in name or ".." in parts
                or stat.S_ISLNK(mode)):
            bad.append(name)
    return bad


#: the largest modelDescription.xml gyrobot reads, and the most an FMU may extract to
#: [bytes, uncompressed] (gyrobot's own FMUs: 20 kB and 150 kB; a zip bomb: gigabytes)
MAX_MODEL_DESCRIPTION = 64 * 2**20
MAX_EXTRACTED = 2**30


def size_problem(path) -> str | None:
    """Whether an archive is too large once uncompressed (read from its directory).

    Parameters
    ----------
    path : str or pathlib.Path
        A zip archive (an FMU).

    Returns
    -------
    str or None
        The reason it is refused: a modelDescription.xml over
        :data:`MAX_MODEL_DESCRIPTION`, or entries over :data:`MAX_EXTRACTED` in all;
        None when neither.
    """
    with zipfile.ZipFile(path) as z:
        return _size_problem(path, z.infolist())


def _size_problem(path, infos) -> str | None:
    """:func:`size_problem` of an archive's directory (its ``ZipInfo`` list)."""
    md = sum(i.file_size for i in infos if i.filename == "modelDescription.xml")
    if md > MAX_MODEL_DESCRIPTION:
        return (f"{path}: refused, its modelDescription.xml is {md} bytes uncompressed, more "
                f"than the {MAX_MODEL_DESCRIPTION // 2**20} MiB gyrobot reads")
    total = sum(i.file_size for i in infos)
    if total > MAX_EXTRACTED:
        return (f"{path}: refused, the archive would extract to {total} bytes, more than "
                f"the {MAX_EXTRACTED // 2**30} GiB gyrobot extracts")
    return None


def check_archive(path) -> None:
    """Refuse an archive with an entry outside its folder (path traversal), or too large
    once uncompressed (:func:`size_problem`).

    Parameters
    ----------
    path : str or pathlib.Path
        A zip archive (an FMU).

    Raises
    ------
    FMUArchiveError
        Naming up to five of the entries (:func:`unsafe_entries`), or the size.
    """
    with zipfile.ZipFile(path) as z:
        _check(path, z.infolist())


def _check(path, infos) -> None:
    """:func:`check_archive` of an archive's directory (its ``ZipInfo`` list)."""
    too_large = _size_problem(path, infos)
    if too_large:
        raise FMUArchiveError(too_large)
    bad = _unsafe(infos)
    if bad:
        shown = ", ".join(map(repr, bad[:5])) + (" ..." if len(bad) > 5 else "")
        raise FMUArchiveError(f"{path}: refused, {len(bad)} archive entr"
                              f"{'y' if len(bad) == 1 else 'ies'} would be extracted "
                              f"outside the FMU's folder (path traversal): {shown}")


def fmi_version(path) -> str:
    """The FMI version of an FMU, read without extracting it.

    Parameters
    ----------
    path : str or pathlib.Path
        An FMU file.

    Returns
    -------
    str
        The ``fmiVersion`` attribute of its modelDescription.xml (``"?"`` when absent).

    Raises
    ------
    FMUArchiveError
        Not a zip archive, no modelDescription.xml at its top level, or not XML.
    """
    from xml.etree import ElementTree as ET

    try:
        with zipfile.ZipFile(path) as z:
            if "modelDescription.xml" not in z.namelist():
                raise FMUArchiveError(f"cannot read FMU {path}: not an FMU, the archive has "
                                      f"no modelDescription.xml at its top level")
            data = z.read("modelDescription.xml")
    except zipfile.BadZipFile as exc:
        raise FMUArchiveError(f"cannot read FMU {path}: not a zip archive ({exc})") from None
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise FMUArchiveError(f"cannot read FMU {path}: modelDescription.xml is not valid "
                              f"XML ({exc})") from None
    return str(root.get("fmiVersion", "?"))


def run_files(name: str) -> bool:
    """Whether an archive entry is one a run needs extracted: ``modelDescription.xml``,
    ``resources/`` and this platform's ``binaries/`` folder (FMI 2.0's ``linux64``, FMI
    3.0's ``x86_64-linux``: ``fmpy.platform``, ``fmpy.platform_tuple``).

    FMI 3.0 section 2.5 ("FMU Distribution") has ``resources/`` available unzipped (its
    absolute path is the instance's resource location) and recommends unpacking every
    item of the binary folder the library is loaded from (its own dependencies); the FMU's
    documentation, sources, icons, ``extra/`` and other platforms' binaries are not read
    by a run (gyrobot's own FMUs: 0.67 of their 0.95 MB extracted, no Windows DLL).

    Parameters
    ----------
    name : str
        An entry's name in the archive.

    Returns
    -------
    bool
    """
    import fmpy

    return name == "modelDescription.xml" or name.startswith(
        ("resources/", f"binaries/{fmpy.platform}/", f"binaries/{fmpy.platform_tuple}/"))


def safe_extract(path, unzip_dir) -> str:
    """Extract what a run needs of an FMU (:func:`run_files`) after :func:`check_archive`.

    Parameters
    ----------
    path : str or pathlib.Path
        An FMU file (a zip archive).
    unzip_dir : str or pathlib.Path
        The folder to extract it into.

    Returns
    -------
    str
        The folder (``unzip_dir``).

    Raises
    ------
    FMUArchiveError
        If an entry would land outside the folder, or it is too large
        (:func:`check_archive`, on the directory the entries are then extracted from);
        nothing is written then.
    """
    with zipfile.ZipFile(path) as z:
        infos = z.infolist()
        _check(path, infos)
        z.extractall(unzip_dir, members=[i for i in infos if run_files(i.filename)])
    return str(unzip_dir)


def _binary_platforms(path, fmi_version: str) -> set[str]:
    with zipfile.ZipFile(path) as z:
        names = z.namelist()
    found = set()
    for n in names:
        parts = n.split("/")
        if len(parts) >= 3 and parts[0] == "binaries" and parts[2]:
            found.add(parts[1])
    return found


def platform_problem(path, fmi_version: str, model_identifier: str | None) -> str | None:
    """Whether an FMU has a binary for this platform.

    Parameters
    ----------
    path : str or pathlib.Path
        An FMU file (a zip archive).
    fmi_version : str
        Its FMI version: ``"3.x"`` looks for ``fmpy.platform_tuple`` (``x86_64-linux``),
        any other for ``fmpy.platform`` (``linux64``).
    model_identifier : str or None
        The Co-Simulation model identifier, the name of the shared library.

    Returns
    -------
    str or None
        None if ``binaries/<platform>/<model_identifier><ext>`` is in the archive, else a
        message naming what is missing and the platforms the FMU has.
    """
    import fmpy

    here = fmpy.platform_tuple if str(fmi_version).startswith("3.") else fmpy.platform
    platforms = _binary_platforms(path, fmi_version)
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
    lib = f"binaries/{here}/{model_identifier}{fmpy.sharedLibraryExtension}"
    if model_identifier and lib in names:
        return None
    has = ", ".join(sorted(platforms)) or "none"
    what = f"no {lib}" if here in platforms else f"no binary for this platform ({here})"
    return (f"{Path(path).name} cannot run here: {what} (binaries in the FMU: {has})")


def _model_problem(path, info: ModelInfo) -> str | None:
    if info.fmi_version not in ("2.0", "3.0"):
        return f"{path} is an FMI {info.fmi_version} FMU; FMI 2.0 and 3.0 are supported"
    identifier = info.capabilities.get("modelIdentifier") or \
        info.model_exchange.get("modelIdentifier")
    if identifier is None and "ScheduledExecution" in info.capabilities.get("interfaces", ()):
        return (f"{path} provides FMI 3.0 Scheduled Execution only (clocked model "
                f"partitions the importer activates), which gyrobot does not support: it "
                f"runs Co-Simulation and Model Exchange FMUs")
    if identifier is None:
        return f"{path} has neither a Co-Simulation nor a Model Exchange interface"
    ident = str(identifier)
    if any(c in ident for c in "/\\\0:") or ident in ("", ".", ".."):
        return (f"{path}: refused, its modelIdentifier {ident[:80]!r} is not a file name "
                f"(a path would load a library from outside the FMU)")
    return platform_problem(path, info.fmi_version, identifier)


def read_model(path) -> tuple[ModelInfo | None, str | None]:
    """Read and check an FMU's model for running here.

    Parameters
    ----------
    path : pathlib.Path
        An FMU file (a zip archive).

    Returns
    -------
    info : ModelInfo or None
        Its model, or None when it cannot be used.
    problem : str or None
        Why not: an unsafe archive, an FMI version other than 2.0 / 3.0, no Co-Simulation
        interface, no binary for this platform, an unreadable modelDescription. Read once
        per content of the file and process (the same ModelInfo, not to be changed).
    """
    return _by_content(path, "model", lambda: _read_model(path))


def _read_model(path) -> tuple[ModelInfo | None, str | None]:
    try:
        check_archive(path)  # path traversal: refused before anything is read or extracted
        version = fmi_version(path)
        if version not in ("2.0", "3.0"):  # before fmpy parses it as FMI 1.0 or else
            raise FMUArchiveError(f"{path} is an FMI {version} FMU; FMI 2.0 and 3.0 are "
                                  f"supported")
        info = read_model_info(path)
    except FMUArchiveError as exc:
        return None, str(exc)
    except Exception as exc:
        return None, f"cannot read FMU {path}: {exc}"
    problem = _model_problem(path, info)
    return (None, problem) if problem else (info, None)


def fmpy_problems(path) -> list[str]:
    """fmpy's validation of an FMU.

    Parameters
    ----------
    path : str or pathlib.Path
        An FMU file.

    Returns
    -------
    list of str
        The problems ``fmpy.validation.validate_fmu`` reports (``[]``: valid), or the
        message of the exception it raised; computed once per content of the file and
        process, and a clean result kept between runs per content and version of the
        validating code (:mod:`orchestrator.system.validation_cache`). Never raises.
    """
    from orchestrator.system.provenance import fmu_sha256
    from orchestrator.system.validation_cache import stored_problems

    def validate() -> list[str]:
        from fmpy.validation import validate_fmu

        return [str(p) for p in validate_fmu(str(path))]

    def problems() -> list[str]:
        try:
            return stored_problems(lambda: fmu_sha256(path), validate)
        except Exception as exc:  # fmpy reports its own failures as problems: not this
            return [str(exc)]

    return list(_by_content(path, "fmpy", problems, per_path=False))
