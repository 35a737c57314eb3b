"""What a result file says about where it came from: the units of its columns, the
package versions, each FMU's SHA-256 and the time the run started (docs/experiments.md,
"What every result file carries").

Everything here is cheap after its first call in a process: the versions are read once,
an FMU's digest once per (path, size, modification time).
"""

from __future__ import annotations

import datetime as _dt
import functools
import hashlib
import os
import platform
import sys

from fmus.version import distribution_version

#: the distributions whose versions every result records (with Python's own)
PACKAGES = ("gyrobot", "fmpy", "pythonfmu", "numpy", "pandas", "pyarrow")

#: units of the override keys that are no FMU variable (the time grid and the record)
SETTING_UNITS = {"simulation.start": "s", "simulation.stop": "s", "simulation.step": "s",
                 "record.interval": "s"}

#: the unit of the ``time`` column
TIME_UNIT = "s"

_DIGESTS: dict[tuple[str, int, int], str] = {}  # (path, size, mtime_ns) -> sha256


def fmu_sha256(path) -> str:
    """The SHA-256 of a file, computed once per path, size and modification time.

    Parameters
    ----------
    path : str or os.PathLike
        A file (an FMU).

    Returns
    -------
    str
        64 hex digits; a file changed since (other size or mtime) is read again.

    Raises
    ------
    OSError
        The file cannot be read.
    """
    path = os.fspath(path)
    st = os.stat(path)
    key = (path, st.st_size, st.st_mtime_ns)
    if key not in _DIGESTS:
        h = hashlib.sha256()
        with open(path, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
        _DIGESTS[key] = h.hexdigest()
    return _DIGESTS[key]


def _version(name: str) -> str:
    module = sys.modules.get(name)  # imported already: its __version__ (no metadata scan)
    version = getattr(module, "__version__", None)
    if isinstance(version, str):
        return version
    try:
        return distribution_version(name)
    except ModuleNotFoundError:  # importlib.metadata.PackageNotFoundError
        return "not installed"


@functools.lru_cache(maxsize=1)
def _versions() -> tuple[tuple[str, str], ...]:
    return (("python", platform.python_version()), *((n, _version(n)) for n in PACKAGES))


def package_versions() -> dict[str, str]:
    """The versions of Python and of :data:`PACKAGES` in this process.

    Returns
    -------
    dict of str to str
        ``{"python": "3.11.2", "gyrobot": ..., "fmpy": ..., "pythonfmu": ..., "numpy":
        ..., "pandas": ..., "pyarrow": ...}``: an imported module's ``__version__``,
        else its distribution's metadata (:func:`fmus.version.distribution_version`, as
        ``importlib.metadata`` reads it; "not installed" for a missing one); read once
        per process.
    """
    return dict(_versions())


def utc_timestamp(seconds_ago: float = 0.0) -> str:
    """A UTC time as ISO 8601 text.

    Parameters
    ----------
    seconds_ago : float, optional
        How long before now [s] (a run's duration, to date its start).

    Returns
    -------
    str
        ``YYYY-MM-DDTHH:MM:SS.ffffff+00:00``.
    """
    now = _dt.datetime.now(_dt.timezone.utc)
    return (now - _dt.timedelta(seconds=float(seconds_ago))).isoformat()


def variable_unit(system, key: str) -> str:
    """The unit of an ``instance.variable`` key (a recorded column or a parameter).

    Parameters
    ----------
    system : ResolvedSystem
        A system whose components carry their model descriptions (``model.variables``).
    key : str
        ``instance.variable``, a key of :data:`SETTING_UNITS`, or ``time``.

    Returns
    -------
    str
        The variable's ``unit`` in its model description, ``""`` when it has none
        (dimensionless) or the key names no variable; ``s`` for ``time`` and the time
        grid's keys.
    """
    if key == "time":
        return TIME_UNIT
    if key in SETTING_UNITS:
        return SETTING_UNITS[key]
    instance, _, name = key.partition(".")
    comp = getattr(system, "components", {}).get(instance)
    variables = getattr(getattr(comp, "model", None), "variables", None) or {}
    var = variables.get(name)
    return (getattr(var, "unit", None) or "") if var is not None else ""


def column_units(system, columns) -> dict[str, str]:
    """The unit of each column of a run's record.

    Parameters
    ----------
    system : ResolvedSystem
        The system run.
    columns : iterable of str
        ``time`` and ``instance.variable`` names.

    Returns
    -------
    dict of str to str
        Column -> :func:`variable_unit`, in the columns' order.
    """
    return {c: variable_unit(system, c) for c in columns}


def fmu_digests(system) -> dict[str, str]:
    """The SHA-256 of each component's FMU file.

    Parameters
    ----------
    system : ResolvedSystem
        Its ``components`` (each with ``fmu``, a path).

    Returns
    -------
    dict of str to str
        Instance -> :func:`fmu_sha256` of its FMU (``""`` when it has no FMU file).
    """
    out = {}
    for name, comp in getattr(system, "components", {}).items():
        path = getattr(comp, "fmu", None)
        out[name] = fmu_sha256(path) if path is not None and os.path.isfile(path) else ""
    return out


__all__ = ["PACKAGES", "SETTING_UNITS", "TIME_UNIT", "column_units", "fmu_digests",
           "fmu_sha256", "package_versions", "utc_timestamp", "variable_unit"]
