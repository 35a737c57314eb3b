"""Reading a run's result file (or an experiment's runs) back for plotting: the record,
its metadata and its units (a Parquet file as
:func:`orchestrator.results.writers.write_parquet` writes it, or a CSV with its
``<stem>.meta.json``); and telling the files ``gyrobot plot`` wrote from any other (it
overwrites only its own)."""

from __future__ import annotations

import json
from pathlib import Path

#: the mark ``gyrobot plot`` leaves in its files' metadata (PNG ``Software``, SVG
#: ``Creator``), by which it recognises a file it may overwrite
PLOT_SOFTWARE = "gyrobot plot"

#: the metadata key of the mark, per suffix
PLOT_MARK_KEY = {".png": "Software", ".svg": "Creator"}

#: how much of a file is searched for the mark [bytes] (the metadata comes first)
MARK_HEAD = 65536


def units_of(metadata: dict, schema=None) -> dict[str, str]:
    """The units of a run's columns.

    Parameters
    ----------
    metadata : dict
        The run's metadata; its ``units`` entry (column -> unit) comes first.
    schema : pyarrow.Schema, optional
        A Parquet file's schema: each field's ``b"unit"`` metadata fills the columns the
        ``units`` entry does not name.

    Returns
    -------
    dict of str to str
        Column -> unit, only the columns with a non-empty unit.
    """
    units = {str(k): str(v) for k, v in (metadata.get("units") or {}).items() if v}
    for f in schema or ():
        u = (f.metadata or {}).get(b"unit", b"").decode("utf-8", "replace")
        if u and f.name not in units:
            units[f.name] = u
    return units


def read_run(path) -> tuple:
    """Read one run's result file.

    Parameters
    ----------
    path : str or os.PathLike
        ``.parquet`` (metadata in the schema, as gyrobot writes it; any other Parquet
        file reads with empty metadata) or ``.csv`` (metadata from ``<stem>.meta.json``
        when it is there).

    Returns
    -------
    frame : pandas.DataFrame
        The record, with its ``time`` column.
    metadata : dict
        The run's metadata (empty when the file has none).
    units : dict of str to str
        :func:`units_of` the metadata (and the Parquet schema).

    Raises
    ------
    ValueError
        Another suffix, a file that cannot be read, or a record without a ``time``
        column; the message names the file.
    """
    import pandas as pd

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".parquet", ".csv"):
        raise ValueError(f"{path}: not a result file (.parquet or .csv, as gyrobot run "
                         f"writes them, or an experiment's output folder)")
    try:
        if suffix == ".parquet":
            import pyarrow.parquet as pq

            schema = pq.read_schema(path)
            raw = (schema.metadata or {}).get(b"gyrobot")
            metadata = json.loads(raw) if raw else {}
            frame = pd.read_parquet(path)
        else:
            schema = None
            meta = path.with_name(path.stem + ".meta.json")
            metadata = json.loads(meta.read_text(encoding="utf-8")) if meta.is_file() else {}
            frame = pd.read_csv(path)
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: cannot read the result: {exc}") from None
    if "time" not in frame:
        raise ValueError(f"{path}: no 'time' column (columns: "
                         f"{', '.join(map(str, frame.columns[:8]))}"
                         f"{', ...' if len(frame.columns) > 8 else ''})")
    return frame, metadata, units_of(metadata, schema)


def read_runs(result, cases=(), cases_dir: str = "cases") -> tuple[dict, dict]:
    """The runs of a result file or of an experiment's output folder, and their units.

    Parameters
    ----------
    result : str or os.PathLike
        A run's ``.parquet`` / ``.csv``, or an experiment's output folder, whose runs are
        ``<result>/<cases_dir>/<case id>.parquet`` (else ``.csv``).
    cases : sequence of str, optional
        The cases to read, in this order (a folder only); default every case.
    cases_dir : str, optional
        The folder's subfolder of runs (:data:`orchestrator.sweep.store.CASES`).

    Returns
    -------
    runs : dict of str to pandas.DataFrame
        Case id (or the file's stem) -> record.
    units : dict of str to str
        Column -> unit over all runs (:func:`units_of`).

    Raises
    ------
    ValueError
        RESULT missing, a folder without runs, ``cases`` for a single file, an unknown
        case (the message lists the cases and the near names), or a file :func:`read_run`
        cannot read.
    """
    import difflib

    result = Path(result)
    if result.is_dir():
        files = {}
        for f in sorted((result / cases_dir).glob("*.parquet")) + \
                sorted((result / cases_dir).glob("*.csv")):
            files.setdefault(f.stem, f)
        if not files:
            raise ValueError(f"{result}: no run in {result / cases_dir} (an experiment's "
                             f"output folder has {cases_dir}/<id>.parquet or .csv)")
        unknown = [c for c in cases if c not in files]
        if unknown:
            near = {c: difflib.get_close_matches(c, list(files), n=3) for c in unknown}
            raise ValueError("--case " + "; ".join(
                f"{c!r}: no such case" + (f" (did you mean {', '.join(near[c])}?)"
                                         if near[c] else "") for c in unknown)
                + f" (cases in {result}: {', '.join(files)})")
        files = {c: files[c] for c in cases} if cases else files
    elif result.is_file():
        if cases:
            raise ValueError(f"--case: {result} is one run's result, not an experiment's "
                             f"folder")
        files = {result.stem: result}
    else:
        raise ValueError(f"{result}: no such result file or folder")
    runs, units = {}, {}
    for label, f in files.items():
        runs[label], _, run_units = read_run(f)
        units = {**run_units, **units}
    return runs, units


def written_by_plot(path) -> bool:
    """Whether ``path`` is a file ``gyrobot plot`` wrote (its metadata has the mark).

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    bool
        False for a missing file too.
    """
    try:
        with open(path, "rb") as f:
            head = f.read(MARK_HEAD)
    except OSError:
        return False
    return PLOT_SOFTWARE.encode() in head


__all__ = ["PLOT_MARK_KEY", "PLOT_SOFTWARE", "read_run", "read_runs", "units_of",
           "written_by_plot"]
