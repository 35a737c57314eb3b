"""Each FMU file extracted once per process, not once per run.

:func:`extracted_dir` keeps one extracted copy (of what a run reads: the model
description, ``resources/`` and this platform's binaries,
:func:`orchestrator.system.fmufile.run_files`) per (FMU path, SHA-256 of its bytes) in a
temporary folder of the process, removed when the process exits (or by :func:`clear`):
a run, a sweep worker's cases and a notebook's repeated runs of one FMU share it, and a
file rebuilt at the same path is extracted again. Each run still instantiates,
initialises and frees its own FMU instances (an FMU must not write into its own
extracted folder, FMI 2.0 section 2.1.7 / FMI 3.0 section 2.5.3: ``resources/`` is
read-only for it). The content's digest is
:func:`orchestrator.system.provenance.fmu_sha256`, computed once per (path, size,
modification time).
"""

from __future__ import annotations

import atexit
import contextlib
import os
import shutil
import sys
import tempfile
from pathlib import Path

_CACHE: dict[tuple[str, str], str] = {}  # (path, sha256) -> unzip dir
_ROOT: str | None = None
_CLEANUP_REGISTERED = False  # clear() at exit: registered once per process


def clear() -> None:
    """Remove this process's extracted FMUs."""
    global _ROOT
    if _ROOT is not None:
        shutil.rmtree(_ROOT, ignore_errors=True)
    _ROOT = None
    _CACHE.clear()


def extracted_dir(path) -> str:
    """The folder where this process extracted an FMU.

    Parameters
    ----------
    path : str or os.PathLike
        The FMU file.

    Returns
    -------
    str
        The folder of its extracted copy: extracted on first use, again when the file's
        content (its SHA-256) changes; removed when the process exits.

    Raises
    ------
    OSError
        If the file cannot be read.
    FMUArchiveError
        If an archive entry would land outside the folder
        (:func:`orchestrator.system.fmufile.safe_extract`).
    """
    global _ROOT, _CLEANUP_REGISTERED
    from orchestrator.system.fmufile import safe_extract
    from orchestrator.system.provenance import fmu_sha256

    path = str(Path(path).resolve())
    key = (path, fmu_sha256(path))
    if key not in _CACHE:
        if _ROOT is None:
            _ROOT = tempfile.mkdtemp(prefix=f"gyrobot_{os.getpid()}_")
        if not _CLEANUP_REGISTERED:
            _CLEANUP_REGISTERED = True
            atexit.register(clear)
            mp_util = sys.modules.get("multiprocessing.util")  # loaded in every one of its
            if mp_util is not None:  # children, which skip atexit (not imported for a run)
                with contextlib.suppress(Exception):
                    mp_util.Finalize(None, clear, exitpriority=10)
        _CACHE[key] = safe_extract(path, tempfile.mkdtemp(prefix="fmu_", dir=_ROOT))
    return _CACHE[key]
