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
    """Create ``out_dir`` if needed and check that a file can be created in it; raises
    :class:`~orchestrator.errors.OutputError` naming the folder and the reason."""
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
    """The files ``write_result(result, out_dir, stem, fmt)`` writes."""
    out = Path(out_dir)
    paths = []
    if fmt in ("csv", "both"):
        paths += [out / f"{stem}.csv", out / f"{stem}.meta.json"]
    if fmt in ("parquet", "both"):
        paths.append(out / f"{stem}.parquet")
    return paths


#: what an experiment writes into its folder (files, and folders of per-case files)
EXPERIMENT_FILES = ("summary.csv", "summary.parquet", "summary.md", "comparison.csv",
                    "comparison.md")
EXPERIMENT_FOLDERS = ("cases", "timeseries", "summary_parts", "plots")


def experiment_targets(out_dir) -> list[Path]:
    """The results of an experiment already in ``out_dir`` (summary, comparison, and any
    file under cases/, timeseries/, summary_parts/, plots/)."""
    out = Path(out_dir)
    found = [out / n for n in EXPERIMENT_FILES]
    for folder in EXPERIMENT_FOLDERS:
        with contextlib.suppress(OSError):
            found += [p for p in sorted((out / folder).rglob("*")) if p.is_file()]
    return found


def existing(paths) -> list[Path]:
    return [p for p in paths if p.exists()]


def refuse_existing(paths, flag: str = "--overwrite") -> None:
    """Raise OutputError when any of ``paths`` exists."""
    found = existing(paths)
    if found:
        shown = ", ".join(map(str, found[:4])) + (f" and {len(found) - 4} more"
                                                  if len(found) > 4 else "")
        raise OutputError(f"refusing to overwrite {len(found)} existing result file(s): "
                          f"{shown}; pass {flag} to replace them, or choose another --out")


__all__ = ["check_writable", "existing", "experiment_targets", "refuse_existing",
           "system_targets"]
