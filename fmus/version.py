"""gyrobot's version and its FMU tools' versions, in one place (standard library only:
importable without pythonfmu).

The builder writes it into every FMU's modelDescription.xml and into each FMU's source
digest; the orchestrator records it with every result.
"""

from __future__ import annotations

import functools
import importlib.metadata


@functools.cache
def gyrobot_version() -> str:
    """The installed gyrobot distribution's version, read once per process (a metadata
    lookup scans every folder of ``sys.path``: about 10 ms).

    Returns
    -------
    str
        The version of the installed ``gyrobot`` distribution, e.g. ``"0.9.0"``, or
        ``"0+unknown"`` when gyrobot is not installed (a bare source tree on the path).
    """
    try:
        return importlib.metadata.version("gyrobot")
    except importlib.metadata.PackageNotFoundError:
        return "0+unknown"


@functools.cache
def distribution_version(name: str) -> str:
    """The installed version of distribution ``name`` (``"pythonfmu"``, ``"pythonfmu3"``),
    read from its metadata once per process: the package's own ``__version__``, without
    importing it (importing pythonfmu costs a run 20-40 ms of CPU for a string).

    Parameters
    ----------
    name : str
        A distribution name.

    Returns
    -------
    str
        Its version.

    Raises
    ------
    importlib.metadata.PackageNotFoundError
        When it is not installed.
    """
    return importlib.metadata.version(name)
