"""gyrobot's version, in one place (standard library only: importable without pythonfmu).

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
