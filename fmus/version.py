"""gyrobot's version and its FMU tools' versions, in one place (standard library only:
importable without pythonfmu).

The builder writes it into every FMU's modelDescription.xml and into each FMU's source
digest; the orchestrator records it with every result.

A version is read from the ``Version:`` line of the distribution's
``<name>-<version>.dist-info/METADATA`` (:func:`distribution_version`), found on
``sys.path`` the way ``importlib.metadata`` finds it, without importing
``importlib.metadata``: its import (``email``, ``csv``, ...) cost every run 25-35 ms
before it forked the child the FMUs run in. Anything else (a zip on the path, an
``.egg-info``, a distribution finder of another package, a file without the line) is
left to ``importlib.metadata`` itself, which is then imported.
"""

from __future__ import annotations

import functools
import os
import re
import sys


@functools.cache
def gyrobot_version() -> str:
    """The installed gyrobot distribution's version, read once per process.

    Returns
    -------
    str
        The version of the installed ``gyrobot`` distribution, e.g. ``"0.9.0"``, or
        ``"0+unknown"`` when gyrobot is not installed (a bare source tree on the path).
    """
    try:
        return distribution_version("gyrobot")
    except ModuleNotFoundError:  # importlib.metadata.PackageNotFoundError, a subclass
        return "0+unknown"


@functools.cache
def distribution_version(name: str) -> str:
    """The installed version of distribution ``name`` (``"pythonfmu"``, ``"pandas"``),
    read from its metadata once per process, as ``importlib.metadata.version(name)``
    gives it: without importing the package (importing pythonfmu costs a run 20-40 ms of
    CPU for a string) and, where it can (:func:`dist_info_version`), without importing
    ``importlib.metadata``.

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
        When it is not installed (a :class:`ModuleNotFoundError`: catch that, and
        ``importlib.metadata`` need not be imported to catch it).
    """
    found = dist_info_version(name)
    if found is not None:
        return found
    import importlib.metadata

    return importlib.metadata.version(name)


def _normalized(name: str) -> str:
    """A distribution name as ``importlib.metadata`` compares it (PEP 503, dashes as
    underscores): ``"PyYAML"`` -> ``"pyyaml"``, ``"typing-extensions"`` ->
    ``"typing_extensions"``."""
    return re.sub(r"[-_.]+", "_", name).lower()


def _only_the_path_finder() -> bool:
    """Whether the standard path finder is the only distribution finder of
    ``sys.meta_path`` (``importlib.metadata`` asks every finder that has
    ``find_distributions``)."""
    from importlib.machinery import PathFinder

    return all(f is PathFinder or not hasattr(f, "find_distributions")
               for f in sys.meta_path)


def dist_info_version(name: str) -> str | None:
    """The ``Version:`` of the first ``.dist-info`` folder of distribution ``name`` on
    ``sys.path``, in ``importlib.metadata``'s order (the path's order; in a folder, its
    listing's), when that is what ``importlib.metadata`` would read.

    Parameters
    ----------
    name : str
        A distribution name.

    Returns
    -------
    str or None
        The version; None where ``importlib.metadata`` must decide: the first match is
        no ``.dist-info`` folder with a ``Version:`` line in its ``METADATA`` headers
        (an ``.egg-info``), a path entry before it is no folder (a zip archive), another
        distribution finder is installed, or nothing matches (not installed).
    """
    if not _only_the_path_finder():
        return None
    want = _normalized(name)
    for entry in sys.path:
        if not isinstance(entry, str):
            return None
        folder = entry or "."
        try:
            children = os.listdir(folder)
        except NotADirectoryError:  # a zip archive: importlib.metadata reads inside it
            return None
        except OSError:  # a missing folder: nothing there for importlib.metadata either
            continue
        if folder.lower().endswith(".egg"):  # an egg's own EGG-INFO: importlib's rules
            return None
        for child in children:
            low = child.lower()
            if not low.endswith((".dist-info", ".egg-info")):
                continue
            if _normalized(low.rpartition(".")[0].partition("-")[0]) != want:
                continue
            if not low.endswith(".dist-info"):
                return None
            return _metadata_version(os.path.join(folder, child, "METADATA"))
    return None


def _metadata_version(path: str) -> str | None:
    """The value of the first ``Version:`` header of a METADATA file (its headers end at
    the first empty line); None when it has none or cannot be read."""
    try:
        with open(path, encoding="utf-8") as f:
            for line in f:
                if not line.strip():
                    return None
                key, colon, value = line.partition(":")
                if colon and key.lower() == "version":
                    return value.strip() or None
    except (OSError, UnicodeDecodeError):
        return None
    return None
