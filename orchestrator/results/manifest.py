"""The output folder's manifest: the files gyrobot wrote there, and nothing else is touched.

``DIR/.gyrobot-manifest.jsonl`` is JSON Lines: a first line ``{"gyrobot_manifest": 1}``,
then one object per event, appended (one ``write`` of a whole line) as the files are
written, so that a run killed at any point leaves a manifest that lists what it wrote:

- ``{"file": REL, "size": BYTES, "mtime_ns": NS, "ino": INODE, "run": RUN}``: gyrobot
  wrote the complete file ``DIR/REL`` (recorded from the temporary file just before it is
  moved into place, so that the name never holds a file of gyrobot's that is not listed);
- ``{"name": REL, "kind": "tmp"|"stream", "run": RUN}``: gyrobot is about to create
  ``DIR/REL`` and writes it while the run runs (``tmp``: the temporary file of an atomic
  write, or the folder ``.gyrobot-set-<random>.tmp`` a set of result files is staged in
  before it is moved into place; ``stream``: a case's ``.partial.arrows`` rows or its
  ``.log`` of FMU messages);
- ``{"gone": REL, "run": RUN}``: gyrobot removed it.

On compaction a ``name`` entry whose file is there becomes a ``file`` entry that keeps
its ``kind``: a ``tmp`` one is a killed run's half-written temporary, removed by the next
run (:meth:`Manifest.leftovers`).

A file is *gyrobot's* when a ``file`` entry of its name gives its present size,
modification time and inode (a file the user changed or put in its place is not), or a
``name`` entry lists it. ``--overwrite`` and ``--resume`` replace and remove gyrobot's
files only; a file gyrobot would have to replace that is not gyrobot's is refused by
name (:func:`refuse_foreign`) before anything runs. A folder without a manifest (written
by an older gyrobot, or by hand) has no file of gyrobot's: nothing in it is replaced or
removed (docs/errors.md, "The output folder").

When a run opens the folder (:func:`open_manifest`) the manifest is compacted: every
entry that no longer describes a file there is dropped, a ``name`` entry whose file exists
becomes a ``file`` entry of its present state, and the result is written atomically (a
temporary file, fsync'ed, moved over the old one). A torn last line (a kill in the middle
of an append) is ignored.

Every write in this process to a folder opened by :func:`open_manifest` is recorded:
:func:`orchestrator.results.writers.atomic_file` calls :func:`expect` and :func:`wrote`;
the sweep records the cases' streamed files.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from pathlib import Path

from orchestrator.errors import OutputError

#: the manifest's file name in the output folder
MANIFEST = ".gyrobot-manifest.jsonl"
#: the manifest format's version (its first line)
VERSION = 1
#: files named in a refusal message; the rest are counted
SHOWN = 4

_OPEN: dict[Path, Manifest] = {}  # folder (absolute) -> its manifest, in this process


def _stat_entry(st: os.stat_result) -> dict:
    return {"size": st.st_size, "mtime_ns": st.st_mtime_ns, "ino": st.st_ino}


class Manifest:
    """The manifest of one output folder (see the module docstring).

    Parameters
    ----------
    folder : pathlib.Path
        The output folder (absolute).
    run : str
        This run's id, written with every entry.
    """

    def __init__(self, folder: Path, run: str):
        self.folder = folder
        self.path = folder / MANIFEST
        self.run = run
        self.found = self.path.is_file()  # False: a new folder, or one of an older gyrobot
        self._files: dict[str, list[dict]] = {}  # rel -> the states gyrobot wrote
        self._names: dict[str, str] = {}  # rel -> kind, files known by name
        if self.found:
            self._read()
        self._compact()

    # -- reading and compacting -------------------------------------------------------------
    def _read(self) -> None:
        with open(self.path, encoding="utf-8", errors="replace") as f:
            lines = f.read().split("\n")
        for line in lines[1:]:
            try:
                entry = json.loads(line)
            except ValueError:  # a torn line: a kill during the append
                continue
            if not isinstance(entry, dict):
                continue
            self._apply(entry)

    def _apply(self, entry: dict) -> None:
        if isinstance(entry.get("file"), str):
            self._files.setdefault(entry["file"], []).append(
                {k: entry[k] for k in ("size", "mtime_ns", "ino", "run", "kind")
                 if k in entry})
            self._names.pop(entry["file"], None)
        elif isinstance(entry.get("name"), str):
            self._names[entry["name"]] = str(entry.get("kind", "stream"))
        elif isinstance(entry.get("gone"), str):
            self._files.pop(entry["gone"], None)
            self._names.pop(entry["gone"], None)

    def _compact(self) -> None:
        files: dict[str, list[dict]] = {}
        for rel in sorted({*self._files, *self._names}):
            try:
                st = (self.folder / rel).lstat()
            except OSError:
                continue
            state = _stat_entry(st)
            same = [s for s in self._files.get(rel, ())
                    if {k: s.get(k) for k in state} == state]
            if same:  # its kind kept: a killed run's temporary stays a leftover
                kind = {"kind": same[-1]["kind"]} if "kind" in same[-1] else {}
                files[rel] = [{**state, "run": same[-1].get("run"), **kind}]
            elif rel in self._names:  # written while a run ran: its state now
                files[rel] = [{**state, "run": self.run, "kind": self._names[rel]}]
        self._files, self._names = files, {}
        if not self.found and not files:
            return  # nothing of gyrobot's here: the first event writes the header
        self.folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f"{MANIFEST}.", suffix=".tmp", dir=self.folder)
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                f.write(self._header())
                for rel, states in files.items():
                    f.write(_line({"file": rel, **states[0]}))
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, self.path)
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise

    @staticmethod
    def _header() -> str:
        return _line({"gyrobot_manifest": VERSION})

    # -- events -----------------------------------------------------------------------------
    def _append(self, entry: dict) -> None:
        entry = {**entry, "run": self.run}
        self._apply(entry)
        text = _line(entry)
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
        try:
            if os.fstat(fd).st_size == 0:
                text = self._header() + text
            os.write(fd, text.encode("utf-8"))  # one write: a line is whole or torn last
        finally:
            os.close(fd)

    def rel(self, path) -> str | None:
        """``path`` relative to the folder (POSIX), or None if it is not inside it."""
        try:
            rel = Path(os.path.abspath(path)).relative_to(self.folder)
        except ValueError:
            return None
        return None if rel == Path(".") or rel.name == MANIFEST else rel.as_posix()

    def expect(self, path, kind: str = "stream") -> None:
        """Record that gyrobot is about to create ``path`` (known by its name)."""
        rel = self.rel(path)
        if rel is not None:
            self._append({"name": rel, "kind": kind})

    def wrote(self, path, stat_of=None) -> None:
        """Record that gyrobot wrote ``path``, complete: its state is that of ``stat_of``
        (the temporary file about to be moved over it; default ``path`` itself)."""
        rel = self.rel(path)
        if rel is not None:
            self._append({"file": rel, **_stat_entry(os.lstat(stat_of or path))})

    def forget(self, path) -> None:
        """Record that gyrobot removed ``path``."""
        rel = self.rel(path)
        if rel is not None and (rel in self._files or rel in self._names):
            self._append({"gone": rel})

    # -- questions --------------------------------------------------------------------------
    def owns(self, path) -> bool:
        """Whether ``path`` exists and is gyrobot's (see the module docstring)."""
        rel = self.rel(path)
        if rel is None:
            return False
        try:
            state = _stat_entry(os.lstat(self.folder / rel))
        except OSError:
            return False
        if rel in self._names:
            return True
        return any({k: s.get(k) for k in state} == state for s in self._files.get(rel, ()))

    def remove(self, path) -> bool:
        """Remove ``path`` if it is gyrobot's; True if it was removed. A folder of
        gyrobot's (the staging folder of a set of results, :func:`orchestrator.results.
        writers.write_result`) goes with gyrobot's files in it; anything else in it keeps
        the folder there (and listed)."""
        if not self.owns(path):
            return False
        if os.path.isdir(path) and not os.path.islink(path):
            rel = self.rel(path)
            inside = [r for r in {*self._files, *self._names} if r.startswith(f"{rel}/")]
            for inner in sorted(inside, reverse=True):  # the deepest first
                self.remove(self.folder / inner)
            try:
                os.rmdir(path)
            except FileNotFoundError:
                pass
            except OSError:  # not empty: a file that is not gyrobot's is in it
                return False
        else:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(path)
        self.forget(path)
        return True

    def leftovers(self) -> list[Path]:
        """The temporary files of atomic writes, and the staging folders of result sets,
        that a killed run left: listed as ``kind`` tmp and still there (after
        :meth:`_compact`, or of this run)."""
        tmp = [rel for rel, kind in self._names.items() if kind == "tmp"]
        tmp += [rel for rel, states in self._files.items()
                if any(s.get("kind") == "tmp" for s in states)]
        return [self.folder / rel for rel in sorted(set(tmp)) if self.owns(self.folder / rel)]

    def foreign(self, paths) -> list[Path]:
        """The paths of ``paths`` that exist and are not gyrobot's, in their order."""
        return [Path(p) for p in paths if os.path.lexists(p) and not self.owns(p)]


def _line(entry: dict) -> str:
    return json.dumps(entry, sort_keys=True, separators=(",", ":")) + "\n"


def open_manifest(folder, run: str | None = None) -> Manifest:
    """Open (and compact) the manifest of an output folder; this process's writes into
    the folder are recorded in it from now on.

    Parameters
    ----------
    folder : str or os.PathLike
        The output folder (created if needed when something is recorded).
    run : str, optional
        The run's id (default: the UTC time and this process's id).

    Returns
    -------
    Manifest
    """
    from orchestrator.system.provenance import utc_timestamp

    key = Path(os.path.abspath(folder))
    m = Manifest(key, run or f"{utc_timestamp()} pid {os.getpid()}")
    _OPEN[key] = m
    return m


def tracking(path) -> Manifest | None:
    """The open manifest whose folder holds ``path`` (the innermost), or None."""
    p = Path(os.path.abspath(path))
    for folder in (p, *p.parents):
        if folder in _OPEN:
            return _OPEN[folder]
    return None


def expect(path, kind: str = "stream") -> None:
    """:meth:`Manifest.expect` in the manifest tracking ``path``, if any."""
    m = tracking(path)
    if m is not None:
        m.expect(path, kind)


def wrote(path, stat_of=None) -> None:
    """:meth:`Manifest.wrote` in the manifest tracking ``path``, if any."""
    m = tracking(path)
    if m is not None:
        m.wrote(path, stat_of)


def forget(path) -> None:
    """:meth:`Manifest.forget` in the manifest tracking ``path``, if any."""
    m = tracking(path)
    if m is not None:
        m.forget(path)


def check_replaceable(path) -> None:
    """Raise :class:`OutputError` if ``path`` exists in a tracked folder and is not
    gyrobot's (the last check before a file is replaced)."""
    m = tracking(path)
    if m is not None:
        refuse_foreign(m, [path])


def refuse_foreign(manifest: Manifest, paths) -> None:
    """Refuse to replace files gyrobot did not write.

    Parameters
    ----------
    manifest : Manifest
        The folder's manifest.
    paths : iterable of path-like
        The files a run would write (or remove).

    Raises
    ------
    OutputError
        Some exist and are not gyrobot's: "refusing to replace N file(s) in DIR that
        gyrobot did not write (not in its manifest .gyrobot-manifest.jsonl): A, B and N
        more; move them away, or choose another --out", plus, for a folder without a
        manifest, that gyrobot replaces none of its files.
    """
    found = manifest.foreign(paths)
    if not found:
        return
    shown = ", ".join(str(p) for p in found[:SHOWN]) + (
        f" and {len(found) - SHOWN} more" if len(found) > SHOWN else "")
    note = "" if manifest.found else (
        f" (the folder has no {MANIFEST}: it was written by an older gyrobot or by hand, "
        f"and gyrobot replaces none of its files)")
    raise OutputError(f"refusing to replace {len(found)} file(s) in {manifest.folder} that "
                      f"gyrobot did not write (not in its manifest {MANIFEST}){note}: "
                      f"{shown}; move them away, or choose another --out")


__all__ = ["MANIFEST", "Manifest", "check_replaceable", "expect", "forget", "open_manifest",
           "refuse_foreign", "tracking", "wrote"]
