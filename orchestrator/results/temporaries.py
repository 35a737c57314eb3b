"""The names of gyrobot's temporary files and folders, and the removal of those a killed
gyrobot left where no manifest records them.

An atomic write (:func:`orchestrator.results.writers.atomic_file`) creates
``.<name>.<owner>-<random>.tmp`` beside its target, a result set
(:func:`orchestrator.results.writers.write_result`) is staged in
``.gyrobot-set-<owner>-<random>.tmp``; ``<owner>`` is ``<host>-<pid>`` (``<host>`` the first
8 hex digits of the CRC-32 of this machine's name) of the process writing it. In an output
folder with a manifest (``gyrobot run --out DIR``) the manifest lists each before it is
created, and the next run removes what a killed one left
(:mod:`orchestrator.results.manifest`). ``gyrobot simulate -o FILE`` and ``gyrobot plot -o
FILE`` write into any folder and open no manifest there: the next write of the same target
removes the temporaries of that target whose process, on this machine, no longer runs
(:func:`remove_dead`). A file of this pattern whose process still runs, one written on
another machine (a shared folder) and any other hidden file are left alone.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import shutil
import socket
import zlib
from pathlib import Path

#: the prefix and suffix of the folder a set of result files is staged in
STAGING = (".gyrobot-set-", ".tmp")


def _host() -> str:
    return f"{zlib.crc32(socket.gethostname().encode('utf-8')):08x}"


def owner() -> str:
    """``<host>-<pid>`` of this process, as temporary names carry it."""
    return f"{_host()}-{os.getpid()}"


def file_name(path: Path) -> Path:
    """A new temporary name beside ``path``: ``.<name>.<owner>-<random>.tmp``."""
    return path.parent / f".{path.name}.{owner()}-{secrets.token_hex(6)}.tmp"


def staging_name(out: Path) -> Path:
    """A new staging folder name in ``out``: ``.gyrobot-set-<owner>-<random>.tmp``."""
    return out / f"{STAGING[0]}{owner()}-{secrets.token_hex(6)}{STAGING[1]}"


def _dead(middle: str) -> bool:
    """Whether ``<host>-<pid>-<random>`` names a process of this machine that is gone."""
    parts = middle.rsplit("-", 2)
    if len(parts) != 3 or parts[0] != _host() or not parts[1].isdigit() or \
            len(parts[2]) != 12:
        return False
    pid = int(parts[1])
    if pid == os.getpid():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except OSError:  # another user's process: it runs
        return False
    return False


def remove_dead(folder: Path, prefix: str) -> list[Path]:
    """Remove the temporaries ``<prefix><owner>-<random>.tmp`` in ``folder`` whose process
    on this machine is gone (files, or staging folders with what is in them).

    Parameters
    ----------
    folder : pathlib.Path
        Where to look (an unreadable or missing folder: nothing is removed).
    prefix : str
        ``.<name>.`` for the temporaries of the file ``name``, :data:`STAGING` [0] for
        staging folders.

    Returns
    -------
    list of pathlib.Path
        What was removed.
    """
    try:
        names = [n for n in os.listdir(folder) if n.startswith(prefix) and n.endswith(".tmp")]
    except OSError:
        return []
    removed = []
    for name in names:
        if not _dead(name[len(prefix):-len(".tmp")]):
            continue
        path = folder / name
        with contextlib.suppress(OSError):
            if path.is_dir() and not path.is_symlink():
                shutil.rmtree(path)
            else:
                path.unlink()
            removed.append(path)
    return removed


__all__ = ["STAGING", "file_name", "owner", "remove_dead", "staging_name"]
