"""fmpy's validation of an FMU file, kept between runs.

fmpy's ``validate_fmu`` is a function of the archive's bytes and of fmpy's version, and
it can be slow: it parses every variable name of an FMU with the ``structured`` naming
convention with an Earley parser (about 6 ms a name here: 0.3 s for the 44 variables of
gyrobot's controller, seconds for an FMU exported with thousands). Its result is stored
as ``<cache>/fmpy-validation/<sha256 of the FMU>-fmpy-<version>.json``
(:func:`fmus.cache.cache_home`), so that each file is validated once per fmpy version,
not once per run. A result that cannot be read is computed again and replaced; one that
cannot be written is only not kept. ``GYROBOT_CACHE_DIR=off`` validates every time.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

from fmus.cache import cache_home, cache_off

#: the cache's subfolder
FOLDER = "fmpy-validation"


def _fmpy_version() -> str:
    import fmpy

    return str(getattr(fmpy, "__version__", "unknown"))


def stored_problems(digest: str, validate: Callable[[], list[str]]) -> list[str]:
    """The problems fmpy finds in the FMU of SHA-256 ``digest``: read from the cache, or
    ``validate()`` (which may raise: nothing is stored then) and stored.

    Parameters
    ----------
    digest : str
        The FMU file's SHA-256 (64 hex digits).
    validate : callable
        ``validate() -> list of str``: fmpy's problems of that file.

    Returns
    -------
    list of str
        ``[]`` when fmpy finds none.
    """
    if cache_off():
        return validate()
    version = _fmpy_version()
    file = cache_home() / FOLDER / f"{digest}-fmpy-{version}.json"
    try:
        data = json.loads(file.read_text(encoding="utf-8"))
        problems = data["problems"]
        if data["sha256"] == digest and data["fmpy"] == version and \
                isinstance(problems, list) and all(isinstance(p, str) for p in problems):
            return problems
    except (OSError, ValueError, KeyError, TypeError):
        pass  # not there, or not one of ours: validated again
    problems = validate()
    _write(file, {"sha256": digest, "fmpy": version, "problems": problems})
    return problems


def _write(file: Path, data: dict) -> None:
    """Write ``data`` to ``file`` whole or not at all (a concurrent reader never sees a
    part); a cache that cannot be written is not an error."""
    try:
        file.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=file.parent, prefix=".", suffix=".tmp")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                json.dump(data, f)
            os.replace(tmp, file)
        except BaseException:
            os.unlink(tmp)
            raise
    except OSError:
        pass


__all__ = ["FOLDER", "stored_problems"]
