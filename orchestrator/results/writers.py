"""Result writers: CSV and Parquet, both atomic.

Each file is written to a temporary file in the target's folder, flushed and fsync'ed,
then moved over the target with ``os.replace``: a crash leaves either the old file or
the new one, never half of one. Parquet files carry the run's metadata as JSON under
the schema-metadata key ``gyrobot``, and each column's unit (the metadata's ``units``)
also as the field metadata ``unit``; a CSV gets the metadata beside it as
``<name>.meta.json`` (docs/experiments.md, "What every result file carries").
"""

from __future__ import annotations

import contextlib
import json
import os
from pathlib import Path

from orchestrator.results import temporaries

METADATA_KEY = b"gyrobot"
#: the Parquet field-metadata key of a column's unit
UNIT_KEY = b"unit"
#: the schema-metadata key pandas (>= 2.1) reads a DataFrame's ``attrs`` from
PANDAS_ATTRS = b"PANDAS_ATTRS"

#: Parquet's dictionary encoding: off. A recorded series of floats has next to no repeated
#: values, so the dictionary is built and thrown away (pyarrow then falls back to plain
#: encoding): a 10 001-row case of 32 columns took 0.062 s to write with it, 0.023 s
#: without, and its file is 15 % smaller (docs/benchmarks.md, "What a user waits for")
DICTIONARY = False


@contextlib.contextmanager
def atomic_file(path, mode="wb"):
    """Write ``path`` atomically: a temporary file beside it, moved over it on success.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write; its folder is created if needed.
    mode : str, optional
        The mode the temporary file is opened in (``"wb"``, ``"w"``).

    Yields
    ------
    file object
        The open temporary file (``.<name>.<owner>-<random>.tmp`` in the target's
        folder). When the ``with`` block ends normally it is flushed, fsync'ed and moved
        over ``path`` with :func:`os.replace`.

    In an output folder opened by :func:`orchestrator.results.manifest.open_manifest`
    the temporary file and then ``path`` are recorded in the folder's manifest; in any
    other folder the temporaries of ``path`` that a killed gyrobot left are removed first
    (:func:`orchestrator.results.temporaries.remove_dead`).

    Raises
    ------
    OutputError
        ``path`` exists in such a folder and gyrobot did not write it
        (:func:`orchestrator.results.manifest.check_replaceable`); nothing is written.
    BaseException
        Whatever the ``with`` block raises (KeyboardInterrupt included), after the
        temporary file is removed: ``path`` keeps its old content, or stays absent.
    """
    from orchestrator.results import manifest

    path = Path(path)
    manifest.check_replaceable(path)  # a file gyrobot did not write is never replaced
    path.parent.mkdir(parents=True, exist_ok=True)
    if manifest.tracking(path) is None:  # no manifest: what a killed write of it left
        temporaries.remove_dead(path.parent, f".{path.name}.")
    fd, tmp = _listed_temporary(path, manifest)
    try:
        with os.fdopen(fd, mode) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        manifest.wrote(path, tmp)  # listed before it has the name: never unlisted there
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def _listed_temporary(path: Path, manifest) -> tuple[int, str]:
    """A new temporary file ``.<name>.<owner>-<random>.tmp`` beside ``path``
    (:func:`orchestrator.results.temporaries.file_name`), listed in the
    folder's manifest *before* it is created (so a kill at any moment leaves no unlisted
    temporary), with the umask's permissions (``os.open`` with 0666, as ``open()``).
    Returns its descriptor (open for reading and writing) and its path."""
    for _ in range(100):
        tmp = str(temporaries.file_name(path))
        manifest.expect(tmp, "tmp")
        try:
            return os.open(tmp, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o666), tmp
        except FileExistsError:  # another file has that name: not ours, try the next
            manifest.forget(tmp)
    raise FileExistsError(f"no free temporary name beside {path}")


def metadata_json(meta) -> str:
    """Metadata as the JSON gyrobot writes.

    Parameters
    ----------
    meta : dict
        The metadata.

    Returns
    -------
    str
        Indented JSON with sorted keys; a value JSON cannot hold written as its ``str``.
    """
    return json.dumps(meta, indent=2, sort_keys=True, default=str)



def write_csv(result, path) -> Path:
    """Write a run's record as CSV and its metadata as JSON beside it, both atomically.

    Parameters
    ----------
    result : RunResult
        Anything with ``dataframe`` (a pandas.DataFrame) and ``metadata`` (a dict; values
        JSON cannot hold are written as their ``str``).
    path : str or os.PathLike
        The CSV file; the metadata goes to ``<stem>.meta.json`` in the same folder.

    Returns
    -------
    pathlib.Path
        ``path``. Floats are written with ``%.17g``: they read back bit for bit; a Binary
        column's bytes as hexadecimal text.
    """
    path = Path(path)
    frame = result.dataframe
    binary = [c for c in frame.columns if frame[c].dtype == object
              and any(isinstance(x, bytes) for x in frame[c])]
    if binary:  # Binary cells as hexadecimal text (as FMI 3.0 writes Binary start values)
        frame = frame.assign(**{c: [x.hex() for x in frame[c]] for c in binary})
    with atomic_file(path, "w") as f:
        frame.to_csv(f, index=False, float_format="%.17g")
    with atomic_file(path.with_name(path.stem + ".meta.json"), "w") as f:
        f.write(metadata_json(result.metadata))
    return path


def with_metadata(table, meta: dict | None, extra: dict | None = None):
    """A pyarrow Table with gyrobot's metadata in its schema.

    Parameters
    ----------
    table : pyarrow.Table
        The table.
    meta : dict or None
        The metadata: JSON under the schema key :data:`METADATA_KEY` (values JSON cannot
        hold as their ``str``); its ``units`` (column -> unit) also become each field's
        :data:`UNIT_KEY` metadata (``""`` for a column it does not name). None: the
        table unchanged (but for ``extra``).
    extra : dict of bytes to bytes, optional
        More schema-metadata keys (e.g. a summary part's fingerprint).

    Returns
    -------
    pyarrow.Table
        The same columns; the schema's existing metadata (pandas') kept.
    """
    import pyarrow as pa

    schema_meta = {**(table.schema.metadata or {}), **(extra or {})}
    fields = list(table.schema)
    if meta is not None:
        units = meta.get("units") or {}
        fields = [f.with_metadata({**(f.metadata or {}), UNIT_KEY: str(
            units.get(f.name, "")).encode("utf-8")}) for f in fields]
        schema_meta[METADATA_KEY] = metadata_json(meta).encode("utf-8")
    return pa.Table.from_arrays(table.columns, schema=pa.schema(fields, metadata=schema_meta))


def arrow_table(df, meta: dict | None):
    """A DataFrame as a pyarrow Table carrying gyrobot's metadata (:func:`with_metadata`).

    Parameters
    ----------
    df : pandas.DataFrame
        The table; its index is not kept, the columns keep their types.
    meta : dict or None
        The metadata, as :func:`with_metadata` takes it; also the DataFrame's
        ``attrs["gyrobot"]`` (pandas keeps attrs in its own schema metadata), so that
        ``pandas.read_parquet(path).attrs["gyrobot"]`` gives it back.

    Returns
    -------
    pyarrow.Table
    """
    import pyarrow as pa

    if meta is not None:
        df = df.copy(deep=False)  # the caller's frame keeps its attrs
        df.attrs = {METADATA_KEY.decode(): json.loads(metadata_json(meta))}
    return with_metadata(pa.Table.from_pandas(df, preserve_index=False), meta)


def write_table(table, path) -> Path:
    """Write a pyarrow Table as a Parquet file, atomically.

    Parameters
    ----------
    table : pyarrow.Table
        E.g. from :func:`arrow_table`.
    path : str or os.PathLike
        The Parquet file (its folder is created).

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    import pyarrow.parquet as pq

    with atomic_file(path, "wb") as f:
        pq.write_table(table, f, use_dictionary=DICTIONARY)
    return Path(path)


def write_parquet(result, path) -> Path:
    """Write a run's record as Parquet, its metadata in the schema, atomically.

    Parameters
    ----------
    result : RunResult
        Anything with ``dataframe`` and ``metadata`` (see :func:`write_csv`). The
        columns keep their types (pandas' nullable Int32/Int64 and boolean included).
    path : str or os.PathLike
        The Parquet file.

    Returns
    -------
    pathlib.Path
        ``path``. The metadata is JSON under the schema-metadata key ``gyrobot``
        (:data:`METADATA_KEY`), beside pandas' own, and each column's unit is its
        field's ``unit`` (:func:`arrow_table`); :func:`read_parquet_metadata` reads the
        JSON back.
    """
    columns = getattr(result, "columns", None)
    if isinstance(columns, dict) and "dataframe" not in vars(result):
        # a RunResult whose frame was never made: its arrays, pandas not needed
        return write_table(columns_table(columns, result.metadata), path)
    return write_table(arrow_table(result.dataframe, result.metadata), path)


def columns_table(columns: dict, meta: dict | None):
    """Arrays by column as a pyarrow Table carrying gyrobot's metadata, as
    :func:`arrow_table` gives for the same columns as a DataFrame, without pandas.

    Parameters
    ----------
    columns : dict of str to numpy.ndarray
        The columns, in order (float64, int32, bool).
    meta : dict or None
        As :func:`with_metadata` takes it; also under the schema key ``PANDAS_ATTRS``,
        which pandas reads back as ``attrs`` (``pandas.read_parquet(path).attrs["gyrobot"]``).

    Returns
    -------
    pyarrow.Table
    """
    import pyarrow as pa

    extra = None
    if meta is not None:
        attrs = {METADATA_KEY.decode(): json.loads(metadata_json(meta))}
        extra = {PANDAS_ATTRS: json.dumps(attrs).encode("utf-8")}
    names = list(columns)
    return with_metadata(pa.Table.from_arrays([_arrow(columns[c]) for c in names], names),
                         meta, extra)


def _arrow(values):
    """A 1-D numpy array (float64, float32, an integer type, bool) as a pyarrow Array on
    the same memory (bools bit-packed, as Arrow stores them); an object array of ``str``
    (String) or ``bytes`` (Binary) as Arrow string / binary. ``pa.array`` would import pandas to
    ask whether it is a Series, which is most of a short run's start-up."""
    import numpy as np
    import pyarrow as pa

    if values.dtype == object:  # String (str) or Binary (bytes) cells
        kind = pa.binary() if any(isinstance(x, bytes) for x in values) else pa.string()
        return pa.array(values.tolist(), type=kind)
    values = np.ascontiguousarray(values)
    if not values.dtype.isnative:  # Arrow's buffers are little-endian here
        values = values.astype(values.dtype.newbyteorder("="))
    if values.dtype == np.bool_:
        bits = np.packbits(values, bitorder="little")
        return pa.Array.from_buffers(pa.bool_(), len(values), [None, pa.py_buffer(bits)])
    return pa.Array.from_buffers(pa.from_numpy_dtype(values.dtype), len(values),
                                 [None, pa.py_buffer(values)])


def read_parquet_metadata(path) -> dict:
    """Read the run's metadata back from a Parquet result.

    Parameters
    ----------
    path : str or os.PathLike
        A file written by :func:`write_parquet`.

    Returns
    -------
    dict
        The metadata, as JSON gives it back (paths as strings, tuples as lists).

    Raises
    ------
    KeyError
        The file's schema metadata has no ``gyrobot`` key (not written by gyrobot);
        TypeError when the file has no schema metadata at all.
    """
    import pyarrow.parquet as pq

    return json.loads(pq.read_schema(path).metadata[METADATA_KEY])


def prepare(fmt: str = "parquet") -> None:
    """Import what :func:`write_result` needs for ``fmt`` (pyarrow and its Parquet
    writer: about 0.05 s), e.g. from a thread while the run it will write is still
    running in its child (``gyrobot run SYSTEM``: the ``meanwhile`` of
    :func:`orchestrator.cosim.isolated.run_isolated`)."""
    import numpy  # noqa: F401
    import pyarrow  # noqa: F401

    if fmt in ("parquet", "both"):
        import pyarrow.parquet  # noqa: F401


def write_result(result, out_dir, stem: str, fmt: str = "parquet") -> list[Path]:
    """Write a run's record in the format(s) asked for.

    Parameters
    ----------
    result : RunResult
        Anything with ``dataframe`` and ``metadata``.
    out_dir : str or os.PathLike
        The folder (created if needed).
    stem : str
        The files' name without suffix.
    fmt : {"parquet", "csv", "both"}, optional
        ``csv``: ``<stem>.csv`` and ``<stem>.meta.json`` (:func:`write_csv`); ``parquet``:
        ``<stem>.parquet`` (:func:`write_parquet`); ``both``: all three. Any other value
        writes nothing (the command line allows only these three).

    Returns
    -------
    list of pathlib.Path
        The CSV and/or Parquet files written (not the ``.meta.json``).

    Raises
    ------
    OSError
        A file could not be written: then none of the set is (they are written into a
        temporary folder beside them and moved into place only when all are complete).
    """
    import shutil

    from orchestrator.results import manifest

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for name in [f"{stem}.csv", f"{stem}.meta.json"] * (fmt in ("csv", "both")) + \
            [f"{stem}.parquet"] * (fmt in ("parquet", "both")):
        manifest.check_replaceable(out / name)  # before any of the set is written
    staging = _listed_staging(out, manifest)
    try:
        staged = []
        if fmt in ("csv", "both"):
            staged.append(write_csv(result, staging / f"{stem}.csv"))
        if fmt in ("parquet", "both"):
            staged.append(write_parquet(result, staging / f"{stem}.parquet"))
        for f in sorted(staging.iterdir()):  # the whole set is written: move it in
            manifest.wrote(out / f.name, f)
            os.replace(f, out / f.name)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
        manifest.forget(staging)
    return [out / p.name for p in staged]


def _listed_staging(out: Path, manifest) -> Path:
    """A new folder ``.gyrobot-set-<owner>-<random>.tmp`` in ``out`` to stage a set of result
    files in, listed in the folder's manifest (kind ``tmp``) *before* it is created, as
    :func:`_listed_temporary` does for a file: a kill between the staging and the move
    leaves a folder that the next run (fresh, ``--overwrite``, ``--resume``) removes
    (:meth:`orchestrator.results.manifest.Manifest.leftovers`), and that no reader takes
    for a result (its name is hidden, its files are one level down)."""
    if manifest.tracking(out) is None:  # no manifest: what a killed write set left
        temporaries.remove_dead(out, temporaries.STAGING[0])
    for _ in range(100):
        folder = temporaries.staging_name(out)
        manifest.expect(folder, "tmp")
        try:
            os.mkdir(folder, 0o700)
            return folder
        except FileExistsError:  # another file has that name: not ours, try the next
            manifest.forget(folder)
    raise FileExistsError(f"no free staging folder name in {out}")
