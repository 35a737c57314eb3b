"""The output folder, checked before a run starts (docs/errors.md).

:func:`check_writable` creates the folder and writes (then removes) a temporary file in
it, so that a folder that cannot be written (its parent is a file, no permission, a
read-only file system) is refused before any time is spent running. :func:`existing`
lists the results a run would overwrite; ``gyrobot run`` refuses them unless
``--overwrite``.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

from orchestrator.errors import OutputError


def check_writable(out_dir) -> Path:
    """Create the output folder if needed and check that a file can be created in it.

    Parameters
    ----------
    out_dir : str or os.PathLike
        The output folder.

    Returns
    -------
    pathlib.Path
        ``out_dir``, existing and writable (the test file is removed again).

    Raises
    ------
    OutputError
        The folder cannot be created or written (its parent is a file, no permission, a
        read-only file system): "cannot write to the output folder <out_dir>: <reason>",
        plus the file that failed when it is not the folder itself.
    """
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".gyrobot-write-test.", dir=out)
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        reason = exc.strerror or str(exc)
        where = f" ({exc.filename})" if exc.filename and str(exc.filename) != str(out) else ""
        raise OutputError(f"cannot write to the output folder {out}: {reason}{where}") from None
    return out


def system_targets(out_dir, stem: str, fmt: str) -> list[Path]:
    """The files a run of one system writes.

    Parameters
    ----------
    out_dir : str or os.PathLike
        The output folder.
    stem : str
        The files' name without suffix.
    fmt : {"csv", "parquet", "both"}
        The format, as for :func:`orchestrator.results.writers.write_result`.

    Returns
    -------
    list of pathlib.Path
        The files ``write_result(result, out_dir, stem, fmt)`` writes, the CSV's
        ``.meta.json`` included.
    """
    out = Path(out_dir)
    paths = []
    if fmt in ("csv", "both"):
        paths += [out / f"{stem}.csv", out / f"{stem}.meta.json"]
    if fmt in ("parquet", "both"):
        paths.append(out / f"{stem}.parquet")
    return paths


#: what an experiment writes into its folder (files, and folders of per-case files)
EXPERIMENT_FILES = ("summary.csv", "summary.meta.json", "summary.parquet", "summary.md",
                    "comparison.csv", "comparison.md")
EXPERIMENT_FOLDERS = ("cases", "timeseries", "summary_parts", "plots")


def experiment_targets(out_dir) -> list[Path]:
    """The files an experiment writes into its output folder, where known.

    Parameters
    ----------
    out_dir : str or os.PathLike
        The experiment's output folder.

    Returns
    -------
    list of pathlib.Path
        :data:`EXPERIMENT_FILES` in ``out_dir`` (whether they exist or not), then every
        file now under its :data:`EXPERIMENT_FOLDERS` (sorted per folder); other files
        of the folder are not listed.
    """
    out = Path(out_dir)
    found = [out / n for n in EXPERIMENT_FILES]
    for folder in EXPERIMENT_FOLDERS:
        with contextlib.suppress(OSError):
            found += [p for p in sorted((out / folder).rglob("*")) if p.is_file()]
    return found


def existing(paths) -> list[Path]:
    """The paths of ``paths`` that exist, in their order.

    Parameters
    ----------
    paths : iterable of pathlib.Path
        Candidate files.

    Returns
    -------
    list of pathlib.Path
        Those for which :meth:`pathlib.Path.exists` is true.
    """
    return [p for p in paths if p.exists()]


def refuse_existing(paths, flag: str = "--overwrite") -> None:
    """Refuse to overwrite results: raise when any of the paths exists.

    Parameters
    ----------
    paths : iterable of pathlib.Path
        The files a run would write.
    flag : str, optional
        The command-line flag that allows replacing them, named in the message.

    Raises
    ------
    OutputError
        At least one of ``paths`` exists: the message gives their count, the first four
        ("and N more" for the rest), and says to pass ``flag`` or choose another
        ``--out``.
    """
    found = existing(paths)
    if found:
        shown = ", ".join(map(str, found[:4])) + (f" and {len(found) - 4} more"
                                                  if len(found) > 4 else "")
        raise OutputError(f"refusing to overwrite {len(found)} existing result file(s): "
                          f"{shown}; pass {flag} to replace them, or choose another --out")


def claim_system_targets(out_dir, stem: str, fmt: str, overwrite: bool):
    """Before a system's run: refuse what it must not replace, and record what it streams.

    Parameters
    ----------
    out_dir : str or os.PathLike
        The output folder (existing, locked).
    stem, fmt : str
        As for :func:`system_targets`.
    overwrite : bool
        ``--overwrite``: gyrobot's own files of those names are replaced; without it any
        existing one is refused (:func:`refuse_existing`).

    Returns
    -------
    orchestrator.results.manifest.Manifest
        The folder's manifest, open: the run's files are recorded in it as they are
        written; ``<stem>.partial.arrows`` and ``<stem>.log`` are listed already. What
        a killed run left half-written there (temporaries, a staged set of results:
        :meth:`~orchestrator.results.manifest.Manifest.leftovers`) is removed.

    Raises
    ------
    OutputError
        Without ``overwrite``: a result file exists. With it: one of the files the run
        writes exists and is not in the manifest
        (:func:`orchestrator.results.manifest.refuse_foreign`).
    """
    from orchestrator.results.manifest import open_manifest, refuse_foreign
    from orchestrator.results.partial import SUFFIX

    targets = system_targets(out_dir, stem, fmt)
    if not overwrite:
        refuse_existing(targets)
    manifest = open_manifest(out_dir)
    streams = [Path(out_dir) / f"{stem}{SUFFIX}", Path(out_dir) / f"{stem}.log"]
    refuse_foreign(manifest, [*targets, *streams])
    for path in manifest.leftovers():  # a killed run's temporaries and staged sets
        manifest.remove(path)
    for path in streams:
        manifest.expect(path)
    return manifest


_LOCKS: dict[str, int] = {}  # folder -> its open descriptor, locked (this process)


def lock(out_dir) -> None:
    """Take the output folder for this process: a second gyrobot run on it is refused.

    Parameters
    ----------
    out_dir : str or os.PathLike
        The output folder (created if needed).

    Raises
    ------
    OutputError
        Another process holds it: "another gyrobot run is writing to DIR: wait for it to
        end, or choose another --out". The lock is an ``flock`` on the folder itself (no
        file is left in it), released when this process and its children end, however
        they end.
    """
    import fcntl

    out = Path(out_dir).absolute()
    key = str(out)
    if key in _LOCKS:
        return
    out.mkdir(parents=True, exist_ok=True)
    fd = os.open(out, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        raise OutputError(f"another gyrobot run is writing to {out}: wait for it to end, "
                          f"or choose another --out") from None
    _LOCKS[key] = fd


__all__ = ["check_writable", "claim_system_targets", "existing", "experiment_targets",
           "lock", "refuse_existing", "system_targets"]
