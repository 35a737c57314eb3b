"""An experiment's results on disk, written case by case as the cases finish.

Layout of the output folder ``DIR`` (every file written atomically,
:func:`orchestrator.results.writers.atomic_file`):

- ``DIR/timeseries/case=<case id>/part-0.parquet``: each case's time series (the columns
  of :class:`~orchestrator.cosim.execution.RunResult.dataframe`, the run's metadata under the
  schema key ``gyrobot``). The folder is a Hive-partitioned Parquet dataset: read it
  whole, with the ``case`` column taken from the folder names, by
  ``pandas.read_parquet("DIR/timeseries")``, ``pyarrow.dataset.dataset("DIR/timeseries",
  partitioning="hive")``, ``dask.dataframe.read_parquet("DIR/timeseries")`` or DuckDB's
  ``read_parquet('DIR/timeseries/*/*.parquet', hive_partitioning = true)``. A case that
  recorded no row (it failed before its first sample) has no partition: an empty file
  would give the dataset a schema of ``time`` alone.
- ``DIR/cases/<case id>.parquet``: the same file under its old name (a hard link: no
  second copy; a copy where the file system has no links), and ``<case id>.csv`` plus
  ``.meta.json`` with ``fmt`` csv|both; a case without rows gets an empty file here.
- ``DIR/summary_parts/<case id>.parquet``: the case's summary row, written LAST, after
  its time series, with the run's metadata (the row's ``units``). Its schema metadata
  ``gyrobot_fingerprint`` is the SHA-1 of the
  case's resolved configuration and metric spec. A case is *finished* when its part
  exists with the fingerprint of the case as now configured: ``--resume`` skips exactly
  those (a failed case is finished too: it is recorded, not retried, unless
  ``--retry-failed``; a case stopped by its environment -- a message starting
  ``environment error:`` -- is not finished). The fingerprint covers the FMUs' SHA-256. A subset run
  (:mod:`orchestrator.sweep.select`) resumed leaves the other cases' files alone.

:class:`ResultStore` writes them; :class:`StoredRuns` reads the runs back on demand
(a sweep of thousands of cases does not keep every time series in memory).

Every file written is recorded in the folder's manifest ``DIR/.gyrobot-manifest.jsonl``
(:mod:`orchestrator.results.manifest`); a fresh run, ``--overwrite`` and ``--resume``
remove or replace only files it lists, and refuse, by name, to replace any other.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import shutil
from collections import OrderedDict
from collections.abc import Mapping
from pathlib import Path

import msgspec

from orchestrator.results.writers import (
    with_metadata,
    write_csv,
    write_parquet,
    write_table,
)

FINGERPRINT_KEY = b"gyrobot_fingerprint"
TIMESERIES, PARTS, CASES = "timeseries", "summary_parts", "cases"
PART_FILE = "part-0.parquet"
#: the message start of a case stopped by its environment (orchestrator.sweep.runner)
ENVIRONMENT_FAILURE = "environment error: "


def fingerprint(case, spec) -> str:
    """The fingerprint that tells whether a stored case is the case as now configured.

    Parameters
    ----------
    case : Case
        The case; ``case.system`` (or None) gives its resolved configuration (defaults
        filled in, paths resolved) by ``resolved_dict()``.
    spec : MetricSpec or None
        The experiment's metric spec.

    Returns
    -------
    str
        The SHA-1, 40 hex digits, of the configuration, the spec and the SHA-256 of
        every FMU's content, as JSON with sorted keys: equal for the same
        configuration, spec and FMU files, whatever the key order; different when any
        value or any FMU's bytes change.
    """
    from orchestrator.system.provenance import fmu_digests

    payload = {"system": case.system.resolved_dict() if case.system is not None else None,
               "metrics": msgspec.to_builtins(spec) if spec is not None else None}
    if case.system is not None and hasattr(case.system, "components"):
        payload["fmu_sha256"] = fmu_digests(case.system)  # a rebuilt FMU is another case
    text = json.dumps(payload, sort_keys=True, default=str)
    return hashlib.sha1(text.encode("utf-8")).hexdigest()


def plain(value):
    """A summary value as a plain Python scalar.

    Parameters
    ----------
    value : object
        A summary value.

    Returns
    -------
    object
        A numpy scalar's Python value (``float``, ``int``, ``bool``); anything else,
        ``str`` and ``bytes`` included, unchanged.
    """
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):
        value = value.item()
    return value


def plain_row(row: dict) -> dict:
    """A summary row with every value made :func:`plain` (for Parquet and JSON).

    Parameters
    ----------
    row : dict
        Column -> value.

    Returns
    -------
    dict
        A new dict, the same keys in the same order.
    """
    return {k: plain(v) for k, v in row.items()}


class ResultStore:
    """Writes and finds the cases of one output folder (see the module docstring).

    Parameters
    ----------
    out_dir : str or os.PathLike
        The experiment's output folder.
    fmt : {"parquet", "csv", "both"}, optional
        The formats of the ``cases/`` files (the time series under ``timeseries/`` are
        always Parquet).
    """

    def __init__(self, out_dir, fmt: str = "parquet"):
        from orchestrator.results.manifest import open_manifest

        self.out = Path(out_dir)
        self.fmt = fmt
        self.manifest = open_manifest(self.out)  # what gyrobot wrote there

    def timeseries_path(self, case_id: str) -> Path:
        """Where a case's time series is stored.

        Parameters
        ----------
        case_id : str
            The case's id.

        Returns
        -------
        pathlib.Path
            ``<out>/timeseries/case=<case_id>/part-0.parquet`` (not checked to exist).
        """
        return self.out / TIMESERIES / f"case={case_id}" / PART_FILE

    def partial_path(self, case_id: str) -> Path:
        """``DIR/cases/<case id>.partial.arrows``: the case's rows while it runs (the
        folder is created; :mod:`orchestrator.results.partial`)."""
        folder = self.out / CASES
        folder.mkdir(parents=True, exist_ok=True)
        return folder / f"{case_id}.partial.arrows"

    def part_path(self, case_id: str) -> Path:
        """Where a case's summary row is stored.

        Parameters
        ----------
        case_id : str
            The case's id.

        Returns
        -------
        pathlib.Path
            ``<out>/summary_parts/<case_id>.parquet`` (not checked to exist).
        """
        return self.out / PARTS / f"{case_id}.parquet"

    # -- before the run ----------------------------------------------------------------------
    def targets(self, case_id: str) -> list[Path]:
        """Every file a run of the case may write (its time series, its ``cases/``
        files, the rows while it runs, its FMU log, its summary part)."""
        cases = self.out / CASES
        return [self.timeseries_path(case_id), cases / f"{case_id}.parquet",
                cases / f"{case_id}.csv", cases / f"{case_id}.meta.json",
                cases / f"{case_id}.partial.arrows", cases / f"{case_id}.log",
                self.part_path(case_id)]

    def prepare(self, fingerprints: dict[str, str], resume: bool,
                keep=(), retry_failed: bool = False) -> dict[str, dict]:
        """Make the folder ready for a run: drop what does not belong to it.

        Parameters
        ----------
        fingerprints : dict of str to str
            Case id -> :func:`fingerprint` of every case of the run.
        resume : bool
            Keep the finished cases: those whose summary part is readable, holds one row
            whose status is not "interrupted", and carries the case's fingerprint.
            Without it every stored case is dropped.
        keep : iterable of str, optional
            With ``resume``: ids of cases of the experiment that this (subset) run does
            not run; their stored files are left as they are (neither read nor removed).
        retry_failed : bool, optional
            With ``resume``: a failed case is not finished (it runs again). Without it
            only a case stopped by its environment (a message starting with
            ``environment error:``, :data:`orchestrator.sweep.runner.ENVIRONMENT_FAILURE`)
            is run again.

        Returns
        -------
        dict of str to dict
            Case id -> summary row of each finished case kept (empty without
            ``resume``). The summary parts and time series of every other case (not in
            ``keep``), and the temporary files a killed run left, are removed -- those
            that the folder's manifest lists as gyrobot's
            (:mod:`orchestrator.results.manifest`); no other file is touched.

        Raises
        ------
        OutputError
            A file the run would write (a pending case's, the summary's) is there and
            is not gyrobot's: named, before anything is removed
            (:func:`~orchestrator.results.manifest.refuse_foreign`).
        """
        from orchestrator.results.manifest import refuse_foreign
        from orchestrator.results.output import EXPERIMENT_FILES

        keep = set(keep) if resume else set()
        finished = self.finished(fingerprints, keep, retry_failed) if resume else {}
        drop = [path.stem for path in sorted((self.out / PARTS).glob("*.parquet"))
                if path.stem not in keep and path.stem not in finished]
        pending = [cid for cid in fingerprints if cid not in finished and cid not in keep]
        refuse_foreign(self.manifest, [*(self.out / n for n in EXPERIMENT_FILES),
                                       *(p for cid in pending for p in self.targets(cid))])
        for cid in drop:
            self._drop(cid)
        ts = self.out / TIMESERIES
        for folder in sorted(ts.glob("case=*")) if ts.is_dir() else ():
            cid = folder.name.removeprefix("case=")
            if cid not in finished and cid not in keep:
                self._remove(folder / PART_FILE)
        for tmp in self.manifest.leftovers():  # what a killed run left half-written
            self._remove(tmp)
        return finished

    def finished(self, fingerprints: dict[str, str], keep=(),
                 retry_failed: bool = False) -> dict[str, dict]:
        """The finished cases stored here, as :meth:`prepare` with ``resume`` keeps them,
        read only: nothing is removed (e.g. to draw a stored result's plots again).

        Parameters
        ----------
        fingerprints, keep, retry_failed
            As for :meth:`prepare`.

        Returns
        -------
        dict of str to dict
            Case id -> summary row of each finished case (not in ``keep``).
        """
        keep, finished = set(keep), {}
        for path in sorted((self.out / PARTS).glob("*.parquet")):
            if path.stem not in keep:
                row = self._read_part(path, fingerprints.get(path.stem), retry_failed)
                if row is not None:
                    finished[path.stem] = row
        return finished

    def _read_part(self, path: Path, expected: str | None,
                   retry_failed: bool = False) -> dict | None:
        import pyarrow.parquet as pq

        if expected is None:
            return None
        try:
            table = pq.read_table(path)
        except Exception:  # an unreadable part: run the case again
            return None
        found = (table.schema.metadata or {}).get(FINGERPRINT_KEY, b"").decode()
        if found != expected or table.num_rows != 1:
            return None
        row = table.to_pylist()[0]
        if row.get("status") == "interrupted":  # stopped by Ctrl-C/SIGTERM: not finished
            return None
        if row.get("status") != "ok" and (retry_failed or str(
                row.get("message") or "").startswith(ENVIRONMENT_FAILURE)):
            return None
        return row

    def _drop(self, cid: str) -> None:
        """Remove a case's summary part and time series -- if gyrobot wrote them."""
        self._remove(self.part_path(cid))
        self._remove(self.timeseries_path(cid))

    def _remove(self, path: Path) -> None:
        """Remove ``path`` if the manifest lists it as gyrobot's, then its folder under
        ``timeseries/`` if that is left empty."""
        self.manifest.remove(path)
        folder = path.parent
        if folder.name.startswith("case=") and folder.is_dir():
            with contextlib.suppress(OSError):
                folder.rmdir()  # only when empty

    def expect_streams(self, case_id: str) -> None:
        """Record in the manifest the files a case writes while it runs (its
        ``.partial.arrows`` rows, its ``.log``), before it starts."""
        self.manifest.expect(self.partial_path(case_id))
        self.manifest.expect(self.out / CASES / f"{case_id}.log")

    def settle_streams(self, case_id: str) -> None:
        """After the case is stored: its partial rows removed, its log (if any)
        recorded as it is."""
        self.manifest.remove(self.partial_path(case_id))
        log = self.out / CASES / f"{case_id}.log"
        if log.is_file():
            self.manifest.wrote(log)

    # -- one finished case -------------------------------------------------------------------
    def write(self, case_id: str, result, row: dict, fp: str,
              part_meta: dict | None = None) -> list[Path]:
        """Store one finished case: its time series, its ``cases/`` files, then its row.

        Parameters
        ----------
        case_id : str
            The case's id.
        result : RunResult
            The run (``dataframe``, ``metadata``).
        row : dict
            The case's summary row (numpy scalars allowed).
        fp : str
            The case's :func:`fingerprint`, stored with the row.
        part_meta : dict, optional
            The summary part's metadata (JSON under ``gyrobot``, its ``units`` as each
            column's field metadata ``unit``); None: the run's metadata.

        Returns
        -------
        list of pathlib.Path
            The files written: the time series (when the run recorded a row; a case
            without rows has no partition), ``cases/<id>.parquet`` (fmt parquet|both: a
            hard link to the time series, or an empty file), ``cases/<id>.csv`` (fmt
            csv|both; its ``.meta.json`` beside it), and last the summary part.
        """
        import pyarrow as pa

        paths = []
        ts = self.timeseries_path(case_id)
        legacy = self.out / CASES / f"{case_id}.parquet"
        rows = result.rows if hasattr(result, "rows") else len(result.dataframe)
        if rows:
            paths.append(write_parquet(result, ts))
            if self.fmt in ("parquet", "both"):
                paths.append(_link_or_copy(ts, legacy))
        else:
            self._remove(ts)  # an earlier run's rows of this case
            if self.fmt in ("parquet", "both"):
                paths.append(write_parquet(result, legacy))
        if self.fmt in ("csv", "both"):
            paths.append(write_csv(result, self.out / CASES / f"{case_id}.csv"))
        table = with_metadata(pa.Table.from_pylist([plain_row(row)]),
                              result.metadata if part_meta is None else part_meta,
                              {FINGERPRINT_KEY: fp.encode()})
        return paths + [write_table(table, self.part_path(case_id))]


def _link_or_copy(src: Path, dst: Path) -> Path:
    """``dst`` becomes the same file as ``src`` (hard link, else a copy), atomically.

    Parameters
    ----------
    src : pathlib.Path
        An existing file.
    dst : pathlib.Path
        The link (its folder is created); an existing file there is replaced.

    Returns
    -------
    pathlib.Path
        ``dst``.
    """
    import secrets

    from orchestrator.results import manifest

    manifest.check_replaceable(dst)
    dst.parent.mkdir(parents=True, exist_ok=True)
    tmp = dst.with_name(f".{dst.name}.{os.getpid()}.{secrets.token_hex(4)}.link")
    manifest.expect(tmp, "tmp")
    try:
        os.link(src, tmp)
    except OSError:
        shutil.copyfile(src, tmp)
    manifest.wrote(dst, tmp)
    os.replace(tmp, dst)
    return dst


def _read_stored(out: Path, case_id: str):
    """``(metadata, dataframe)`` of a stored case: from its Parquet file (``cases/`` or
    ``timeseries/``), else from ``cases/<id>.csv`` and ``.meta.json`` (fmt csv, a case
    without rows), else ``({}, an empty frame of time alone)``."""
    import pandas as pd

    from orchestrator.results.writers import read_parquet_metadata

    for path in (out / CASES / f"{case_id}.parquet",
                 out / TIMESERIES / f"case={case_id}" / PART_FILE):
        if path.is_file():
            return read_parquet_metadata(path), pd.read_parquet(path)
    csv = out / CASES / f"{case_id}.csv"
    meta = csv.with_name(f"{case_id}.meta.json")
    if csv.is_file() and meta.is_file():
        return json.loads(meta.read_text(encoding="utf-8")), pd.read_csv(csv)
    return {}, pd.DataFrame({"time": pd.Series(dtype=float)})


class StoredRuns(Mapping):
    """``case id -> RunResult``, read from the output folder on access.

    The last :attr:`CACHE` runs read are kept in memory; a sweep of thousands of cases
    does not hold every time series at once.

    Parameters
    ----------
    ids : iterable of str
        The case ids, in the order of iteration.
    out_dir : str or os.PathLike, optional
        The output folder the runs were stored in by :class:`ResultStore`; None: only
        ``memory`` is read.
    memory : dict of str to RunResult, optional
        Runs that were never written (no output folder, or an executor's failure).
        They are returned as they are, before the folder is looked at.

    Raises
    ------
    KeyError
        On access to an id that is not in ``memory`` and not in ``ids`` (or ``ids``
        without an output folder).
    """

    CACHE = 16

    def __init__(self, ids, out_dir=None, memory: dict | None = None):
        self._ids = list(ids)
        self._out = Path(out_dir) if out_dir is not None else None
        self._memory = dict(memory or {})
        self._cache: OrderedDict = OrderedDict()

    def __getstate__(self):  # sent to a worker (a plot): the folder, not the runs read
        return {**self.__dict__, "_cache": OrderedDict()}

    def __iter__(self):
        return iter(self._ids)

    def __len__(self):
        return len(self._ids)

    def __contains__(self, key):
        return key in self._ids

    def __getitem__(self, case_id):
        if case_id in self._memory:
            return self._memory[case_id]
        if case_id not in self._ids or self._out is None:
            raise KeyError(case_id)
        if case_id not in self._cache:
            self._cache[case_id] = self._load(case_id)
            while len(self._cache) > self.CACHE:
                self._cache.popitem(last=False)
        return self._cache[case_id]

    def _load(self, case_id):
        from orchestrator.cosim.execution import RunResult
        from orchestrator.errors import Failure

        meta, df = _read_stored(self._out, case_id)
        # the metadata is the run's ``metadata``; left in ``attrs``, pandas would deep-copy
        # it into every column and frame taken from this one (the plots take hundreds)
        df.attrs = {}
        failure = meta.get("failure")
        return RunResult.of_frame(df, status=meta.get("status", "failed" if failure else "ok"),
                                  failure=Failure(**failure) if failure else None,
                                  metadata=meta, wall_time=meta.get("wall_time_s", math.nan))


__all__ = ["FINGERPRINT_KEY", "ResultStore", "StoredRuns", "fingerprint", "plain_row"]
