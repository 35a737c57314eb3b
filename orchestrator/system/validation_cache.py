"""fmpy's validation of an FMU file, kept between runs when it found nothing.

fmpy's ``validate_fmu`` is a function of the archive's bytes and of the validating code
(fmpy, lxml for the XML schema, lark for the variable names), and it can be slow: it
parses every variable name of an FMU with the ``structured`` naming convention with an
Earley parser (6-8 ms a name here: 0.3 s for the 44 variables of gyrobot's controller,
seconds for an FMU exported with thousands). That an FMU file passed is recorded as
``<cache>/fmpy-validation/<sha256 of the FMU>-<key of those versions>.json``
(:func:`fmus.cache.cache_home`), so that each file is validated once per version of the
validating code, not once per run.

Only a clean result is kept: an FMU with problems fails its run anyway (unless
``validate: false``), and fmpy reports a passing failure (a file that could not be read,
memory) as a problem too, which must not be remembered. A result is kept only if the
file still has the digest it had before it was validated. An entry that cannot be read
is ignored and replaced; a cache that cannot be found, read or written is not an error
(the FMU is validated, as without a cache). ``GYROBOT_CACHE_DIR=off`` validates every
time. The folder is the user's own: whoever can write to it can mark a file valid.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

from fmus.cache import cache_home, cache_off

#: the cache's subfolder
FOLDER = "fmpy-validation"
#: the distributions whose code decides fmpy's validation
VALIDATORS = ("fmpy", "lxml", "lark")
#: the layout of an entry (a change of it is a change of key)
FORMAT = 1


@functools.cache
def versions() -> str:
    """``"format 1; fmpy 0.3.32; lxml ...; lark ..."``: what an entry is valid for (read
    from the distributions' metadata, without importing them)."""
    from fmus.version import distribution_version

    found = []
    for name in VALIDATORS:
        try:
            found.append(f"{name} {distribution_version(name)}")
        except Exception:  # not installed (lark comes with fmpy): part of the key too
            found.append(f"{name} -")
    return "; ".join([f"format {FORMAT}", *found])


def entry(digest: str) -> Path:
    """The cache file of the FMU of SHA-256 ``digest`` for these :func:`versions`."""
    key = hashlib.sha256(versions().encode()).hexdigest()[:16]
    return cache_home() / FOLDER / f"{digest}-{key}.json"


def stored_problems(digest: Callable[[], str], validate: Callable[[], list[str]]) -> list[str]:
    """fmpy's problems of an FMU file: ``[]`` read from the cache, or ``validate()`` (kept
    when it is ``[]`` and the file's digest did not change meanwhile).

    Parameters
    ----------
    digest : callable
        ``digest() -> str``: the file's SHA-256 now (64 hex digits; may raise OSError).
    validate : callable
        ``validate() -> list of str``: fmpy's problems of that file (may raise: then
        nothing is kept).

    Returns
    -------
    list of str
        ``[]`` when fmpy finds none.
    """
    if cache_off():
        return validate()
    try:
        before = digest()
        file = entry(before)
    except Exception:  # no digest, no cache folder (no home): validated, nothing kept
        return validate()
    try:
        data = json.loads(file.read_text(encoding="utf-8"))
        if data == _record(before) and data["valid"] is True:  # (1 == True in a dict)
            return []
    except Exception:  # no entry, or not one of ours: validated, and kept if clean
        pass
    problems = validate()
    if not problems:
        try:
            if digest() == before:  # the bytes validated are the bytes of the key
                _write(file, _record(before))
        except OSError:
            pass
    return problems


def _record(digest: str) -> dict:
    """The entry of a clean validation of the file of SHA-256 ``digest``."""
    return {"sha256": digest, "versions": versions(), "valid": True}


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


__all__ = ["FOLDER", "FORMAT", "VALIDATORS", "entry", "stored_problems", "versions"]
